"""The one root of every error a user can cause; the command line prints it as one line and exits with 2."""

from __future__ import annotations


class CtxnavError(Exception):
    """A user-caused failure (a bad file, option or environment); the message names the file or option.

    Messages read ``<file or option>: <what is wrong> (<what to do>)``; the command line prefixes ``error:``.
    Anything that is not a ``CtxnavError`` is an internal bug and keeps its traceback.
    """


class OptionError(CtxnavError):
    """A command-line option has a value no command can use (``--workers 0``, ``--a-max -1``, ...)."""


class WriteError(CtxnavError):
    """An output file cannot be written (disk full, read-only, no permission); the partial output is removed."""


def with_advice(message: str) -> str:
    """Return a one-line error message that ends with what to do (a generic hint when it names none)."""
    line = " ".join(message.split())
    if line.endswith(")"):
        return line
    if "field '" in line:
        return f"{line} (correct that field and rerun)"
    return f"{line} (correct the file or option named and rerun)"

