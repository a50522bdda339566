"""Load YAML files into pydantic models; turn validation errors into one ``field 'x.y': why`` line."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)


def first_error(err: ValidationError) -> tuple[str, str]:
    """Return (dotted field location or ``<root>``, message) of the first error of a validation failure."""
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "<root>"
    return loc, str(first["msg"]).removeprefix("Value error, ")


def yaml_error_where(err: yaml.YAMLError) -> str:
    """Describe where a YAML parse error happened (``line L, column C: problem``)."""
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or "parse error"
    if mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return str(problem)


def load_yaml_model(path: str | Path, model: type[M], error: type[Exception], *, what: str,
                    mapping_hint: str, allow_empty: bool = False) -> M:
    """Read a YAML file and validate it as ``model``.

    Args:
        path: the file.
        model: the pydantic model of its contents.
        error: the subsystem's error type to raise.
        what: what the file is, for "cannot read <what>".
        mapping_hint: what the top-level mapping should hold, for "expected a mapping <hint>".
        allow_empty: an empty file validates as an empty mapping.

    Raises:
        error: unreadable file, malformed YAML, not a mapping, or a bad field; one line naming the file.
    """
    path = Path(path)
    try:
        raw: Any = yaml.safe_load(path.read_text())
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror or err})") from err
    except yaml.YAMLError as err:
        raise error(f"{path}: malformed YAML ({yaml_error_where(err)})") from err
    if raw is None and allow_empty:
        raw = {}
    if not isinstance(raw, dict):
        raise error(f"{path}: expected a mapping {mapping_hint}")
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        loc, msg = first_error(err)
        raise error(f"{path}: field '{loc}': {msg}") from err
