"""The paper's figure: three bar plots (average safety, time under threshold, time to completion)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

PANELS = (("avg_safety", "Average safety level"), ("time_below_threshold_s", "Time under safety threshold 0.6 [s]"),
          ("time_to_completion_s", "Time to completion [s]"))
COLORS = {"S0": "tab:blue", "S1": "tab:orange", "MROS": "tab:green", "MROS_qm": "tab:red", "random": "tab:gray",
          "oracle": "tab:purple"}


def save_experiment_figure(summary: pd.DataFrame, results: pd.DataFrame, out: str | Path) -> Path:
    """Draw grouped bars (missions on x, one bar per system, std as error bars) and the seeds as dots."""
    out = Path(out)
    missions = sorted(summary["mission"].unique())
    systems = list(dict.fromkeys(summary["system"]))
    width = 0.8 / max(1, len(systems))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, (metric, title) in zip(axes, PANELS, strict=True):
        for k, system in enumerate(systems):
            rows = summary[summary["system"] == system].set_index("mission").reindex(missions)
            x = np.arange(len(missions)) + (k - (len(systems) - 1) / 2) * width
            ax.bar(x, rows[f"{metric}_mean"], width, yerr=rows[f"{metric}_std"].fillna(0.0), capsize=3,
                   label=system, color=COLORS.get(system), alpha=0.85)
            for j, m in enumerate(missions):
                pts = results[(results["system"] == system) & (results["mission"] == m)][metric]
                ax.scatter(np.full(len(pts), x[j]), pts, s=8, color="black", zorder=3)
        ax.set_xticks(range(len(missions)), [f"Mission {m}" for m in missions])
        ax.set_title(title)
        if metric == "avg_safety":
            ax.set_ylim(max(0.0, float(results[metric].min()) - 0.05) if len(results) else 0.0, 1.0)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    from ctxnav.data.atomic import atomic_path

    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(out, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=120)
    finally:
        plt.close(fig)
    return out
