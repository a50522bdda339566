"""Static quality estimates per configuration for the metacontroller's knowledge base (``estimates.json``).

Average safety is the mean over runs of each run's mean step safety. Performance follows the paper
(§IV-B: "obtained through the time to completion ... normalized"): a run's time to completion is
``max(t) - min(t)``; only completed runs count — those whose ``outcome`` is ``reached`` when the frame
has an ``outcome`` column, otherwise those whose last row is not a collision (a timed-out run then
counts with its full duration, which under-rates it rather than dropping it). The performance of a
configuration is ``min_c(mean ttc_c) / mean ttc``, so the fastest configuration has 1; a configuration
with no completed run gets 0.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ctxnav.models.errors import ModelFileError
from ctxnav.models.modelfile import ESTIMATES_FILE, read_json, write_json_atomic
from ctxnav.validation import first_error

ESTIMATES_FORMAT_VERSION = 1
PERFORMANCE_DEFINITION = "min over configs of mean time to completion / this config's mean time to completion"


@dataclass(frozen=True)
class QualityEstimate:
    """Static quality-attribute estimates of one configuration."""

    config: str
    avg_safety: float
    performance: float
    mean_time_to_completion_s: float | None
    n_runs: int
    n_completed_runs: int


class _EstimateEntry(BaseModel):
    """Schema of one configuration's estimates."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    avg_safety: float = Field(ge=0.0, le=1.0)
    performance: float = Field(ge=0.0, le=1.0)
    mean_time_to_completion_s: float | None = Field(default=None, gt=0.0)
    n_runs: int = Field(ge=1)
    n_completed_runs: int = Field(ge=0)


class _EstimatesFile(BaseModel):
    """Schema of ``estimates.json``, format version 1."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    format: str = Field(pattern=r"^ctxnav-quality-estimates$")
    format_version: int = Field(ge=ESTIMATES_FORMAT_VERSION, le=ESTIMATES_FORMAT_VERSION)
    source: str
    performance_definition: str
    configs: dict[str, _EstimateEntry] = Field(min_length=1)


def compute_estimates(runs: pd.DataFrame) -> dict[str, QualityEstimate]:
    """Return per-configuration estimates from the time series of the (training) runs.

    Args:
        runs: Rows of the runs to summarise with at least ``run_id, config, t, safety, collision``
            (and optionally ``outcome``).

    Returns:
        Mapping configuration → estimate, sorted by configuration name.
    """
    ordered = runs.sort_values(["run_id", "t"], kind="mergesort")
    grouped = ordered.groupby("run_id", sort=True)
    per_run = pd.DataFrame(
        {
            "config": grouped["config"].first(),
            "mean_safety": grouped["safety"].mean(),
            "ttc": grouped["t"].max() - grouped["t"].min(),
            "completed": (grouped["outcome"].last() == "reached")
            if "outcome" in ordered.columns
            else ~grouped["contact" if "contact" in ordered.columns else "collision"].last().astype(bool),
        }
    )
    mean_ttc: dict[str, float | None] = {}
    for config, rows in per_run.groupby("config", sort=True):
        done = rows.loc[rows["completed"], "ttc"]
        mean_ttc[str(config)] = float(done.mean()) if len(done) and done.mean() > 0 else None
    fastest = min((v for v in mean_ttc.values() if v is not None), default=None)
    estimates = {}
    for config, rows in per_run.groupby("config", sort=True):
        ttc = mean_ttc[str(config)]
        estimates[str(config)] = QualityEstimate(
            config=str(config),
            avg_safety=float(rows["mean_safety"].mean()),
            performance=0.0 if ttc is None or fastest is None else fastest / ttc,
            mean_time_to_completion_s=ttc,
            n_runs=len(rows),
            n_completed_runs=int(rows["completed"].sum()),
        )
    return estimates


def write_estimates(path: Path, estimates: dict[str, QualityEstimate], *, source: str) -> None:
    """Write ``estimates.json`` atomically."""
    payload = {
        "format": "ctxnav-quality-estimates",
        "format_version": ESTIMATES_FORMAT_VERSION,
        "source": source,
        "performance_definition": PERFORMANCE_DEFINITION,
        "configs": {
            name: {
                "avg_safety": e.avg_safety,
                "performance": e.performance,
                "mean_time_to_completion_s": e.mean_time_to_completion_s,
                "n_runs": e.n_runs,
                "n_completed_runs": e.n_completed_runs,
            }
            for name, e in sorted(estimates.items())
        },
    }
    write_json_atomic(path, payload)


def load_estimates(models_dir: str | os.PathLike[str]) -> dict[str, QualityEstimate]:
    """Load the static quality estimates of a models directory.

    Args:
        models_dir: The directory written by ``train_models``.

    Returns:
        Mapping configuration → estimate.

    Raises:
        ModelFileError: If ``estimates.json`` is missing, not JSON, or fails the schema.
    """
    path = Path(models_dir) / ESTIMATES_FILE
    if not path.is_file():
        raise ModelFileError(f"{path}: estimates file does not exist")
    raw = read_json(path)
    try:
        document = _EstimatesFile.model_validate(raw)
    except ValidationError as err:
        loc, msg = first_error(err)
        raise ModelFileError(f"{path}: field '{loc}': {msg}") from err
    return {
        name: QualityEstimate(config=name, **entry.model_dump()) for name, entry in sorted(document.configs.items())
    }
