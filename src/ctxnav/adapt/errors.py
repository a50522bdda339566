"""Errors of the adaptation subsystem (knowledge base, metacontroller, system strings)."""

from __future__ import annotations


class AdaptError(Exception):
    """Base error of the adaptation subsystem; the message names the file and field."""
