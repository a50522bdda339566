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

from ctxnav.world.plot import draw_pose, draw_scenario, figure_size, finish_figure
from ctxnav.world.scenario import Obstacle, Scenario


def save_mission_figure(scenario: Scenario, xy: np.ndarray, out: str | Path, *, obstacles: Sequence[Obstacle] = (),
                        safety: np.ndarray | None = None, adaptations: Sequence[dict[str, Any]] = (),
                        title: str = "", crop_to_path: bool = True) -> Path:
    """Render a mission: the trajectory coloured by safety (red 0 → green 1) and where configurations changed.

    The picture shows the map (or, with ``crop_to_path``, the part around start, goal and path, 3 m wide
    margins, never beyond the map) at its own aspect ratio.
    """
    grid = scenario.grid_map
    w, h = grid.size_m
    x0, y0 = grid.origin[0], grid.origin[1]
    lo, hi = np.array([x0, y0]), np.array([x0 + w, y0 + h])
    if crop_to_path and len(xy):
        points = np.vstack([xy[:, :2], [[scenario.start.x, scenario.start.y], [scenario.goal.x, scenario.goal.y]]])
        lo = np.maximum(points.min(axis=0) - 3.0, lo)
        hi = np.minimum(points.max(axis=0) + 3.0, hi)
    coloured = len(xy) >= 2 and safety is not None and np.isfinite(safety).any()
    # the colour bar sits below the world so that a tall map keeps its width
    fig, ax = plt.subplots(figsize=figure_size(*(hi - lo), extra_h_in=1.6 if coloured else 1.0))
    draw_scenario(ax, scenario, list(obstacles))
    if len(xy) >= 2:
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        if coloured:
            lc = LineCollection(segments, cmap="RdYlGn", norm=plt.Normalize(0.0, 1.0), linewidths=2.5, zorder=5)
            lc.set_array(np.nan_to_num(safety[1:], nan=1.0))
            ax.add_collection(lc)
            fig.colorbar(lc, ax=ax, orientation="horizontal", fraction=0.05, pad=0.12, aspect=40, label="safety")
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
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    return finish_figure(fig, ax, Path(out), title or scenario.name)


__all__ = ["save_mission_figure"]
