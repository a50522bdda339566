"""Model files ``MODELS_DIR/<config>.json``: plain-data schema, writing, validated loading.

Loading only parses JSON and checks it against a strict schema; nothing in a file is ever executed.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ctxnav.models.errors import ModelFileError
from ctxnav.models.quality_model import QualityModel, forest_model, polynomial_model
from ctxnav.validation import first_error

FORMAT = "ctxnav-quality-model"
FORMAT_VERSION = 1
ESTIMATES_FILE = "estimates.json"  # lives next to the model files but is not one


class _Strict(BaseModel):
    """Base of every schema node: unknown fields and NaN/inf are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class PolynomialParameters(_Strict):
    """Standardisation and coefficient triangle of a linear or polynomial model."""

    degree: int = Field(ge=1, le=6)
    center: tuple[float, float]
    scale: tuple[float, float]
    coefficients: list[list[float]]

    @model_validator(mode="after")
    def _shapes(self) -> PolynomialParameters:
        """Check the scale and the coefficient triangle against the degree."""
        if any(s <= 0.0 for s in self.scale):
            raise ValueError(f"scale must be positive, got {list(self.scale)}")
        if len(self.coefficients) != self.degree + 1:
            raise ValueError(f"coefficients has {len(self.coefficients)} rows, expected degree + 1 = {self.degree + 1}")
        for i, row in enumerate(self.coefficients):
            if len(row) != self.degree - i + 1:
                raise ValueError(f"coefficients row {i} has {len(row)} entries, expected {self.degree - i + 1}")
        return self


class ForestParameters(_Strict):
    """Concatenated node arrays of a random forest (global child indices, -1 at leaves)."""

    roots: list[int] = Field(min_length=1)
    feature: list[int]
    threshold: list[float]
    left: list[int]
    right: list[int]
    value: list[float]

    @model_validator(mode="after")
    def _shapes(self) -> ForestParameters:
        """Check array lengths, node kinds and that every tree walk ends at a leaf."""
        n = len(self.feature)
        for name in ("threshold", "left", "right", "value"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} has {len(getattr(self, name))} entries, feature has {n}")
        roots = np.asarray(self.roots)
        if roots[0] != 0 or np.any(np.diff(roots) <= 0) or roots[-1] >= n:
            raise ValueError("roots must start at 0 and increase strictly within the node arrays")
        ends = np.append(roots[1:], n)
        tree_end = np.repeat(ends, np.diff(np.append(roots, n)))
        index = np.arange(n)
        feature, left, right = (np.asarray(a) for a in (self.feature, self.left, self.right))
        leaf = left < 0
        if np.any(leaf != (right < 0)) or np.any(leaf != (feature < 0)):
            raise ValueError("a node must be a leaf (feature, left, right all -1) or a split (all >= 0)")
        if np.any(feature[~leaf] > 1) or np.any(feature[leaf] != -1) or np.any(left[leaf] != -1):
            raise ValueError("feature must be 0 (narrowness), 1 (od) or -1 at leaves")
        # Children strictly after their parent and inside its tree: every walk ends at a leaf.
        for name, child in (("left", left), ("right", right)):
            bad = ~leaf & ((child <= index) | (child >= tree_end))
            if np.any(bad):
                raise ValueError(f"{name}[{int(np.argmax(bad))}] does not point forward inside its tree")
        return self


class TrainingInfo(_Strict):
    """Provenance of the fitted model."""

    data_sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    target: Literal["safety"]
    n_rows: int = Field(ge=0)
    seed: int
    split_index: int = Field(ge=0)
    train_datasets: list[str]
    test_datasets: list[str]
    sampling: Literal["rows", "bins_100ms"] = "rows"  # every logged step, or the paper's 100 ms bins


class Score(_Strict):
    """R² and MSE of one model on one set of rows (absent when there were no rows)."""

    r2: float | None
    mse: float | None
    n_rows: int = Field(ge=0)


class FamilyScores(_Strict):
    """Scores of the kept model of one family."""

    cv_r2: float
    cv_mse: float
    test: Score
    validation: Score
    degree: int | None = None


class ModelFile(_Strict):
    """The whole model file, format version 1."""

    format: Literal["ctxnav-quality-model"]
    format_version: int
    config: str = Field(min_length=1)
    family: Literal["linear", "polynomial", "random_forest", "paper"]
    features: tuple[str, str]
    output_clip: tuple[float, float]
    polynomial: PolynomialParameters | None = None
    forest: ForestParameters | None = None
    training: TrainingInfo
    scores: dict[str, FamilyScores]
    versions: dict[str, str]

    @model_validator(mode="after")
    def _consistent(self) -> ModelFile:
        """Check version, features, clip range and that the parameters match the family."""
        if self.format_version != FORMAT_VERSION:
            raise ValueError(f"unsupported format_version {self.format_version} (this ctxnav reads {FORMAT_VERSION})")
        if not (self.features[0].startswith("narrowness_") and self.features[1].startswith("od_")):
            raise ValueError(f"features must be [narrowness_*, od_*], got {list(self.features)}")
        if self.output_clip != (0.0, 1.0):
            raise ValueError(f"output_clip must be [0.0, 1.0], got {list(self.output_clip)}")
        wants_forest = self.family == "random_forest"
        if wants_forest and (self.forest is None or self.polynomial is not None):
            raise ValueError("family random_forest needs 'forest' parameters and no 'polynomial'")
        if not wants_forest and (self.polynomial is None or self.forest is not None):
            raise ValueError(f"family {self.family} needs 'polynomial' parameters and no 'forest'")
        if self.family == "linear" and self.polynomial is not None and self.polynomial.degree != 1:
            raise ValueError(f"family linear needs degree 1, got {self.polynomial.degree}")
        if self.family == "paper" and self.polynomial is not None and self.polynomial.degree != 5:
            raise ValueError(f"family paper needs degree 5, got {self.polynomial.degree}")
        return self


def _error_line(path: Path, err: ValidationError) -> str:
    """Return one line naming the file and the first invalid field."""
    loc, msg = first_error(err)
    return f"{path}: field '{loc}': {msg}"


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write a file via a temporary file and rename, so a crash never leaves half a file.

    Raises:
        WriteError: the file cannot be written (the temporary file is removed).
    """
    from ctxnav.data.atomic import write_bytes

    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, data)


def write_text_atomic(path: Path, text: str) -> None:
    """Write a UTF-8 text file atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` as canonical JSON (sorted keys, no NaN) atomically."""
    write_text_atomic(path, json.dumps(payload, indent=1, sort_keys=True, allow_nan=False) + "\n")


def read_json(path: Path) -> Any:
    """Return the parsed JSON of ``path``, rejecting NaN/Infinity literals.

    Raises:
        ModelFileError: If the file cannot be read or is not valid JSON.
    """

    def _reject(literal: str) -> float:
        """Refuse the NaN/Infinity literals Python's json accepts by default."""
        raise ValueError(f"non-finite number {literal}")

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ModelFileError(f"{path}: cannot read file: {err}") from err
    try:
        return json.loads(text, parse_constant=_reject)
    except json.JSONDecodeError as err:
        raise ModelFileError(f"{path}: invalid JSON at line {err.lineno} column {err.colno}: {err.msg}") from err
    except ValueError as err:
        raise ModelFileError(f"{path}: invalid JSON: {err}") from err


def write_model_file(path: Path, document: ModelFile) -> None:
    """Write one model file atomically."""
    write_json_atomic(path, document.model_dump(mode="json"))


def read_model_file(path: str | os.PathLike[str]) -> ModelFile:
    """Read and validate one model file.

    Args:
        path: The ``<config>.json`` file.

    Returns:
        The validated document.

    Raises:
        ModelFileError: If the file is unreadable, not JSON, fails the schema, or its ``config`` does not
            match its file name.
    """
    path = Path(path)
    raw = read_json(path)
    if not isinstance(raw, dict):
        raise ModelFileError(f"{path}: field '<root>': expected a JSON object, got {type(raw).__name__}")
    if "format_version" in raw and raw["format_version"] != FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: field 'format_version': unsupported version {raw['format_version']!r} "
            f"(this ctxnav reads {FORMAT_VERSION})"
        )
    try:
        document = ModelFile.model_validate(raw)
    except ValidationError as err:
        raise ModelFileError(_error_line(path, err)) from err
    if document.config != path.stem:
        raise ModelFileError(f"{path}: field 'config': {document.config!r} does not match the file name")
    return document


def build_model(document: ModelFile) -> QualityModel:
    """Return the run-time model described by a validated document."""
    if document.forest is not None:
        f = document.forest
        return forest_model(
            document.config,
            document.features,
            roots=f.roots,
            feature=f.feature,
            threshold=f.threshold,
            left=f.left,
            right=f.right,
            value=f.value,
        )
    assert document.polynomial is not None  # guaranteed by ModelFile._consistent
    p = document.polynomial
    return polynomial_model(
        document.config,
        document.family,
        document.features,
        center=p.center,
        scale=p.scale,
        coefficients=p.coefficients,
    )


def load(models_dir: str | os.PathLike[str]) -> dict[str, QualityModel]:
    """Load every model file of a models directory.

    Every ``*.json`` except ``estimates.json`` is a model file; loading only parses and validates data.

    Args:
        models_dir: The directory written by ``train_models``.

    Returns:
        Mapping configuration name → model, sorted by name.

    Raises:
        ModelFileError: If the directory is missing, holds no model file, or any file is invalid.
    """
    directory = Path(models_dir)
    if not directory.is_dir():
        raise ModelFileError(f"{directory}: models directory does not exist")
    paths = sorted(p for p in directory.glob("*.json") if p.name != ESTIMATES_FILE)
    if not paths:
        raise ModelFileError(f"{directory}: no model files (<config>.json) found")
    models = {}
    for path in paths:
        document = read_model_file(path)
        models[document.config] = build_model(document)
    return models
