"""Errors of the adaptation subsystem (knowledge base, metacontroller, system strings)."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class AdaptError(CtxnavError):
    """Base error of the adaptation subsystem; the message names the file and field."""
