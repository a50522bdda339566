"""Markdown report of a training: per-configuration scores and validation averages next to the paper's."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ctxnav.models.modelfile import write_text_atomic

if TYPE_CHECKING:
    from ctxnav.models.training import TrainingResult


@dataclass(frozen=True)
class ValidationSummary:
    """Average, minimum and maximum of R² and MSE over configurations on the store runs."""

    n_configs: int
    r2_avg: float
    r2_min: float
    r2_max: float
    mse_avg: float
    mse_min: float
    mse_max: float


PAPER_VALIDATION = ValidationSummary(
    n_configs=16, r2_avg=0.85, r2_min=0.74, r2_max=0.92, mse_avg=0.0071, mse_min=0.0045, mse_max=0.0114
)


def summarize(r2: Sequence[float | None], mse: Sequence[float | None]) -> ValidationSummary | None:
    """Return the summary of the configurations that have validation scores, or None if none has."""
    pairs = [(a, b) for a, b in zip(r2, mse, strict=True) if a is not None and b is not None]
    if not pairs:
        return None
    rs, ms = [a for a, _ in pairs], [b for _, b in pairs]
    return ValidationSummary(len(pairs), sum(rs) / len(rs), min(rs), max(rs), sum(ms) / len(ms), min(ms), max(ms))


def _fmt(value: float | None, digits: int = 3) -> str:
    """Return a table cell for a possibly missing number."""
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def render_report(result: TrainingResult, plots: Sequence[Path]) -> str:
    """Return the Markdown report of a training result."""
    lines = [
        "# Safety quality models",
        "",
        f"Features: `{result.features[0]}`, `{result.features[1]}`; target `safety`; seed {result.seed}. "
        "Trained on corridor runs (split by environment dataset, best test split kept), "
        "validated on store runs. Predictions are clipped to [0, 1].",
        "",
        "## Per configuration (chosen family)",
        "",
        "| config | family | degree | CV R² | test R² | test MSE | validation R² | validation MSE | n_train | n_val |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for config, outcome in result.outcomes.items():
        o = outcome.families[outcome.chosen]
        degree = "" if o.best.degree is None else str(o.best.degree)
        lines.append(
            f"| {config} | {outcome.chosen} | {degree} | {_fmt(o.cv_r2)} | {_fmt(o.best.r2)} | "
            f"{_fmt(o.best.mse, 4)} | {_fmt(o.validation_r2)} | {_fmt(o.validation_mse, 4)} | "
            f"{o.best.n_train} | {o.n_validation} |"
        )
    lines += ["", "## Validation on store runs vs the paper", ""]
    lines += [
        "| models | n | avg R² | min R² | max R² | avg MSE | min MSE | max MSE |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows: list[tuple[str, ValidationSummary | None]] = [("paper (§IV-B)", PAPER_VALIDATION)]
    chosen = [o.families[o.chosen] for o in result.outcomes.values()]
    rows.append(("chosen family", summarize([c.validation_r2 for c in chosen], [c.validation_mse for c in chosen])))
    families = list(dict.fromkeys(f for o in result.outcomes.values() for f in o.families))
    for family in families:
        fo = [o.families[family] for o in result.outcomes.values() if family in o.families]
        rows.append((family, summarize([f.validation_r2 for f in fo], [f.validation_mse for f in fo])))
    for name, s in rows:
        if s is None:
            lines.append(f"| {name} | 0 | – | – | – | – | – | – |")
        else:
            lines.append(
                f"| {name} | {s.n_configs} | {s.r2_avg:.3f} | {s.r2_min:.3f} | {s.r2_max:.3f} | "
                f"{s.mse_avg:.4f} | {s.mse_min:.4f} | {s.mse_max:.4f} |"
            )
    if plots:
        lines += ["", "## Predicted vs measured safety (validation runs)", ""]
        lines += [f"![{p.stem}]({p.name})" for p in plots]
    else:
        lines += ["", "No validation (store) runs: no validation scores or plots."]
    return "\n".join(lines) + "\n"


def write_report(path: Path, result: TrainingResult, plots: Sequence[Path]) -> None:
    """Write ``report.md`` atomically."""
    write_text_atomic(path, render_report(result, plots))
