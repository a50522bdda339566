"""Drawing of missions: map, obstacles, the trajectory coloured by safety, adaptation points."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from ctxnav.world.plot import draw_pose, draw_scenario
from ctxnav.world.scenario import Obstacle, Scenario


def save_mission_figure(scenario: Scenario, xy: np.ndarray, out: str | Path, *, obstacles: Sequence[Obstacle] = (),
                        safety: np.ndarray | None = None, adaptations: Sequence[dict[str, Any]] = (),
                        title: str = "", crop_to_path: bool = True) -> Path:
    """Render a mission: the trajectory coloured by safety (red 0 → green 1) and where configurations changed."""
    out = Path(out)
    fig, ax = plt.subplots(figsize=(12, 6))
    draw_scenario(ax, scenario, list(obstacles))
    if len(xy) >= 2:
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        if safety is not None and np.isfinite(safety).any():
            lc = LineCollection(segments, cmap="RdYlGn", norm=plt.Normalize(0.0, 1.0), linewidths=2.5, zorder=5)
            lc.set_array(np.nan_to_num(safety[1:], nan=1.0))
            ax.add_collection(lc)
            fig.colorbar(lc, ax=ax, fraction=0.025, pad=0.01, label="safety")
        else:
            ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=2, zorder=5, label="trajectory")
    for k, a in enumerate(adaptations):
        x, y = a.get("x"), a.get("y")
        if x is None or y is None:
            continue
        ax.plot(x, y, marker="D", color="tab:purple", ms=7, zorder=6, label="adaptation" if k == 0 else None)
        ax.annotate(str(a["to"]), (x, y), xytext=(4, 6 + 9 * (k % 3)), textcoords="offset points", fontsize=6,
                    color="tab:purple", zorder=7)
    if len(xy):
        draw_pose(ax, float(xy[-1, 0]), float(xy[-1, 1]), 0.0, "tab:blue", "end")
        if crop_to_path:
            lo = np.minimum(xy.min(axis=0), [scenario.start.x, scenario.start.y]) - 3.0
            hi = np.maximum(xy.max(axis=0), [scenario.goal.x, scenario.goal.y]) + 3.0
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
    ax.set_title(title or scenario.name)
    ax.legend(loc="upper right", fontsize=7)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    tmp = out.with_name(out.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out


__all__ = ["save_mission_figure"]
