"""Drawing of maps and scenarios (headless matplotlib)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon, Rectangle

from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import footprint_corners
from ctxnav.world.occupancy import OCCUPIED, UNKNOWN, OccupancyMap
from ctxnav.world.robot import default_robot
from ctxnav.world.scenario import Obstacle, Scenario


def draw_map(ax: Axes, grid_map: OccupancyMap) -> None:
    """Draw an occupancy map in world coordinates (occupied black, unknown grey, free white)."""
    shade = (grid_map.data == OCCUPIED) * 1.0 + (grid_map.data == UNKNOWN) * 0.35
    w, h = grid_map.size_m
    x0, y0 = grid_map.origin[0], grid_map.origin[1]
    ax.imshow(shade, origin="lower", cmap="Greys", vmin=0, vmax=1, extent=(x0, x0 + w, y0, y0 + h),
              interpolation="nearest")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_obstacles(ax: Axes, obstacles: list[Obstacle]) -> None:
    """Draw spawned obstacles (cylinders as discs, boxes as rotated squares)."""
    for ob in obstacles:
        if ob.shape == "cylinder":
            ax.add_patch(Circle((ob.x, ob.y), 0.5 * ob.size, color="tab:brown", zorder=3))
        else:
            corners = footprint_corners(ob.x, ob.y, ob.yaw, 0.5 * ob.size, 0.5 * ob.size)
            ax.add_patch(Polygon(corners, closed=True, color="tab:brown", zorder=3))


def draw_pose(ax: Axes, x: float, y: float, yaw: float, color: str, label: str,
              footprint: Footprint | None = None) -> None:
    """Draw a pose as the footprint outline with a heading arrow."""
    corners = (footprint or default_robot().polygon).transformed(x, y, yaw)
    ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=color, lw=1.5, zorder=4, label=label))
    ax.arrow(x, y, 0.5 * math.cos(yaw), 0.5 * math.sin(yaw), width=0.04, color=color, zorder=4)


def draw_scenario(ax: Axes, scenario: Scenario, obstacles: list[Obstacle] | None = None) -> None:
    """Draw map, spawn areas, obstacles, start and goal."""
    draw_map(ax, scenario.grid_map)
    for i, area in enumerate(scenario.spec.obstacles):
        xmin, ymin, xmax, ymax = area.area
        ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=True, alpha=0.15,
                               color="tab:orange", zorder=2, label="spawn area" if i == 0 else None))
        ax.text(xmin, ymax + 0.1, f"{area.name or f'area {i + 1}'} ({area.count})", fontsize=7, color="tab:orange")
    if obstacles:
        draw_obstacles(ax, obstacles)
    s, g = scenario.start, scenario.goal
    draw_pose(ax, s.x, s.y, s.yaw, "tab:green", "start")
    draw_pose(ax, g.x, g.y, g.yaw, "tab:red", "goal")
    ax.add_patch(Circle((g.x, g.y), scenario.spec.goal_tolerance, fill=False, ls="--", color="tab:red"))


def save_scenario_figure(scenario: Scenario, out: str | Path, obstacles: list[Obstacle] | None = None,
                         title: str | None = None) -> Path:
    """Render a scenario to a PNG file."""
    out = Path(out)
    w, h = scenario.grid_map.size_m
    fig, ax = plt.subplots(figsize=(min(14.0, 2 + w / 2.5), min(10.0, 1.5 + h / 2.5)))
    draw_scenario(ax, scenario, obstacles)
    ax.set_title(title or scenario.name)
    ax.legend(loc="upper right", fontsize=7)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
