"""Errors of the live core: bad reconfiguration maps, bad input records, bad replay arguments."""

from __future__ import annotations


# TODO: derive from ctxnav.errors.CtxnavError once the root error type is on main.
class LiveError(Exception):
    """Base error of the live core; the message names the file or record and the field."""
