"""Errors of the evaluation command (what to run, where to write it)."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class EvaluateError(CtxnavError):
    """An evaluation was asked for with a bad option or output directory; the message names the option or file."""
