"""Errors of the experiments subsystem."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class ExperimentError(CtxnavError):
    """An experiment cannot run or its outputs are inconsistent; the message names the file."""
