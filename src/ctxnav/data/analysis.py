"""Environment-metric analysis (paper §III-B): which narrowness range and OD window track safety."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import stats

from ctxnav.data.atomic import atomic_path, write_text
from ctxnav.data.errors import DatasetError
from ctxnav.data.outdir import prepare_output_dir

NARROWNESS = ("narrowness_1m", "narrowness_2m", "narrowness_3m", "narrowness_4m")
DENSITY = ("od_1m", "od_2m", "od_3m", "od_4m", "od_front_1m", "od_front_2m")
TARGETS = ("safety", "performance")
ANALYSIS_JSON = "analysis.json"


@dataclass(frozen=True)
class AnalysisResult:
    """The correlation table and the metric variants picked for the safety model."""

    table: pd.DataFrame  # config, metric, target, pearson, spearman, n
    best_narrowness: str
    best_density: str
    ranking: pd.DataFrame  # metric, target, mean |pearson|, mean |spearman| over configurations


def correlations(frame: pd.DataFrame) -> pd.DataFrame:
    """Return Pearson and Spearman correlations of every metric variant with safety and performance per config."""
    missing = [c for c in (*NARROWNESS, *DENSITY, *TARGETS, "config") if c not in frame.columns]
    if missing:
        raise DatasetError(f"dataset lacks columns {missing}")
    rows = []
    for config, group in frame.groupby("config", sort=True):
        for target in TARGETS:
            y = group[target].to_numpy(dtype=float)
            for metric in (*NARROWNESS, *DENSITY):
                x = group[metric].to_numpy(dtype=float)
                ok = np.isfinite(x) & np.isfinite(y)
                if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
                    pearson = spearman = np.nan
                else:
                    pearson = float(stats.pearsonr(x[ok], y[ok]).statistic)
                    spearman = float(stats.spearmanr(x[ok], y[ok]).statistic)
                rows.append({"config": config, "metric": metric, "target": target, "pearson": pearson,
                             "spearman": spearman, "n": int(ok.sum())})
    return pd.DataFrame(rows)


def analyze(frame: pd.DataFrame) -> AnalysisResult:
    """Correlate every variant and pick, for safety, the narrowness range and OD window of highest mean |r|."""
    table = correlations(frame)
    ranking = (table.assign(abs_pearson=table["pearson"].abs(), abs_spearman=table["spearman"].abs())
               .groupby(["target", "metric"], sort=False)[["abs_pearson", "abs_spearman"]].mean().reset_index())
    safety = ranking[ranking["target"] == "safety"].set_index("metric")
    best_n = str(safety.loc[list(NARROWNESS), "abs_pearson"].idxmax())
    best_od = str(safety.loc[list(DENSITY), "abs_pearson"].idxmax())
    return AnalysisResult(table=table, best_narrowness=best_n, best_density=best_od, ranking=ranking)


def write_report(result: AnalysisResult, out_dir: str | Path) -> Path:
    """Write correlations.csv, correlations.md, heatmap PNGs and analysis.json (the picks) to ``out_dir``.

    Raises:
        OutputDirError: ``out_dir`` exists and is not a ctxnav analysis directory.
    """
    out = prepare_output_dir(out_dir, "analysis")
    write_text(out / "correlations.csv", result.table.to_csv(index=False, float_format="%.6f", lineterminator="\n"))
    lines = ["# Environment-metric analysis", "",
             f"Best narrowness range for safety: **{result.best_narrowness}**; best obstacle-density window for "
             f"safety: **{result.best_density}** (highest mean |Pearson r| over configurations).",
             "The paper found 1 m narrowness and a 1 × 1 m window best for safety and no clear correlation with "
             "performance.", ""]
    for target in TARGETS:
        rank = result.ranking[result.ranking["target"] == target].sort_values("abs_pearson", ascending=False)
        lines += [f"## Mean |r| with {target} over configurations", "", "| metric | mean abs Pearson | "
                  "mean abs Spearman |", "|---|---|---|"]
        lines += [f"| {r.metric} | {r.abs_pearson:.3f} | {r.abs_spearman:.3f} |" for r in rank.itertuples()]
        lines.append("")
    for target in TARGETS:
        pivot = result.table[result.table["target"] == target].pivot(index="config", columns="metric",
                                                                        values="pearson")
        pivot = pivot[[*NARROWNESS, *DENSITY]]
        lines += [f"## Pearson r with {target} per configuration", "",
                  "| config | " + " | ".join(pivot.columns) + " |", "|---" * (len(pivot.columns) + 1) + "|"]
        lines += [f"| {cfg} | " + " | ".join(f"{v:.2f}" for v in row) + " |" for cfg, row in pivot.iterrows()]
        lines.append("")
        _heatmap(pivot, out / f"heatmap_{target}.png", f"Pearson r with {target}")
    write_text(out / "correlations.md", "\n".join(lines))
    write_text(out / ANALYSIS_JSON, json.dumps({"best_narrowness": result.best_narrowness,
                                                "best_density": result.best_density}, indent=2) + "\n")
    return out


def _heatmap(pivot: pd.DataFrame, path: Path, title: str) -> None:
    fig, ax = plt.subplots(figsize=(9, 0.35 * len(pivot) + 1.8))
    im = ax.imshow(pivot.to_numpy(dtype=float), cmap="coolwarm", vmin=-1, vmax=1, aspect="auto")
    ax.set_xticks(range(len(pivot.columns)), pivot.columns, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(pivot.index)), pivot.index, fontsize=8)
    for (i, j), v in np.ndenumerate(pivot.to_numpy(dtype=float)):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6)
    fig.colorbar(im, ax=ax, fraction=0.03)
    ax.set_title(title)
    fig.tight_layout()
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)


def read_picks(report_dir: str | Path) -> tuple[str, str]:
    """Return (narrowness column, OD column) picked by a previous analysis.

    Raises:
        DatasetError: no readable analysis.json in the directory.
    """
    path = Path(report_dir) / ANALYSIS_JSON
    try:
        data = json.loads(path.read_text())
        return str(data["best_narrowness"]), str(data["best_density"])
    except (OSError, ValueError, KeyError) as err:
        raise DatasetError(f"{path}: no readable analysis picks ({err})") from err
