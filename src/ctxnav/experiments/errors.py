"""Errors of the experiments subsystem."""

from __future__ import annotations


class ExperimentError(Exception):
    """An experiment cannot run or its outputs are inconsistent; the message names the file."""
