"""Errors of the models subsystem (training data, model files, quality estimates)."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class ModelError(CtxnavError):
    """Base error of the models subsystem; the message names the file or column and field."""


class ModelFileError(ModelError):
    """A model or estimates file is missing, malformed, tampered with or of an incompatible version."""


class TrainingDataError(ModelError):
    """The campaign DataFrame cannot be used for training (missing columns, non-finite values, too few runs)."""
