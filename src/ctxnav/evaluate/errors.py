"""Errors of the evaluation command (what to run, where to write it)."""

from __future__ import annotations


class EvaluateError(Exception):
    """An evaluation was asked for with a bad option or output directory; the message names the option or file."""
