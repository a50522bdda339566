"""Errors of the live core: bad reconfiguration maps, bad input records, bad replay arguments."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class LiveError(CtxnavError):
    """Base error of the live core; the message names the file or record and the field."""
