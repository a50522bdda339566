"""Errors of the data subsystem (runs, campaigns, datasets)."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class DatasetError(CtxnavError):
    """A run directory, campaign or dataset is missing, corrupt or inconsistent; names the file."""


class OutputDirError(DatasetError):
    """An output directory cannot be used without destroying something ctxnav did not write; names it."""
