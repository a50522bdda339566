"""The evaluation figure: heat maps of reach rate, speed share, time with low safety and score per table row."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ctxnav.evaluate.spec import FAMILIES

# (column, title, colour map, fixed range or None for 0..max, format of the cell labels)
PANELS = (("reach_rate", "Reach rate", "RdYlGn", (0.0, 1.0), "{:.0%}"),
          ("mean_speed_share", "Mean speed / max_vel_x", "viridis", (0.0, 1.0), "{:.2f}"),
          ("time_safety_below_0_6_s", "Time with safety < 0.6 [s]", "magma_r", None, "{:.1f}"),
          ("score", "BARN score (at most 0.5)", "viridis", (0.0, 0.5), "{:.2f}"))


def _grid(table: pd.DataFrame, column: str, configs: list[str], types: list[str]) -> np.ndarray:
    """Return the column as a configs × scenario types array (NaN where the table has no row)."""
    pivot = table.pivot(index="config", columns="scenario_type", values=column)
    return pivot.reindex(index=configs, columns=types).to_numpy(dtype=float)


def _count(n: int, noun: str) -> str:
    """Return ``n noun`` with the plural when needed."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def save_evaluation_figure(table: pd.DataFrame, out: str | Path) -> Path:
    """Draw one heat map per panel metric: configurations down, scenario types (then families) across."""
    out = Path(out)
    configs = list(dict.fromkeys(table["config"]))
    types = list(dict.fromkeys(table["scenario_type"]))  # the table's order: a family after its types
    pooled = set(FAMILIES) | set(table.attrs.get("pooled", ()))
    cell_w, cell_h = 0.7, 0.36
    # many scenario types: stack the panels so the figure stays about a page wide
    stacked = len(types) > 5
    if stacked:
        shape = (len(PANELS), 1)
        size = (cell_w * len(types) + 3.6, len(PANELS) * (cell_h * len(configs) + 0.7) + 1.8)
    else:
        shape = (1, len(PANELS))
        size = (len(PANELS) * (cell_w * len(types) + 1.0) + 1.8, cell_h * len(configs) + 2.4)
    fig, axes = plt.subplots(*shape, figsize=size, squeeze=False)
    panels = axes.ravel()
    for ax, (column, title, cmap, limits, fmt) in zip(panels, PANELS, strict=True):
        data = _grid(table, column, configs, types)
        finite = data[np.isfinite(data)]
        lo, hi = limits if limits else (0.0, max(1.0, float(finite.max()) if finite.size else 1.0))
        image = ax.imshow(np.ma.masked_invalid(data), cmap=cmap, vmin=lo, vmax=hi, aspect="auto")
        colour_map = image.get_cmap()
        for (i, j), value in np.ndenumerate(data):
            if not math.isfinite(value):
                ax.text(j, i, "—", ha="center", va="center", fontsize=8, color="grey")
                continue
            r, g, b, _ = colour_map((value - lo) / (hi - lo) if hi > lo else 0.0)
            # dark text on light cells, white on dark ones
            ink = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
            ax.text(j, i, fmt.format(value), ha="center", va="center", fontsize=8, color=ink)
        labelled_x = not stacked or ax is panels[-1]
        labelled_y = stacked or ax is panels[0]
        ax.set_xticks(range(len(types)), types if labelled_x else [""] * len(types), rotation=35, ha="right",
                      fontsize=9)
        ax.set_yticks(range(len(configs)), configs if labelled_y else [""] * len(configs), fontsize=9)
        for label in ax.get_xticklabels():
            if label.get_text() in pooled:  # the pooled rows of a family
                label.set_fontweight("bold")
        ax.set_title(title, fontsize=11)
        fig.colorbar(image, ax=ax, fraction=0.05, pad=0.02)
    fig.suptitle(f"ctxnav evaluate: {_count(len(configs), 'configuration')} × {_count(len(types), 'scenario type')}",
                 fontsize=12)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
