"""Turn pydantic validation errors into the one-line ``field 'x.y': why`` the CLI prints."""

from __future__ import annotations

from pydantic import ValidationError


def first_error(err: ValidationError) -> tuple[str, str]:
    """Return (dotted field location or ``<root>``, message) of the first error of a validation failure."""
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "<root>"
    return loc, str(first["msg"]).removeprefix("Value error, ")
