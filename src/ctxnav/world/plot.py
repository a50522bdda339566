"""Drawing of maps and scenarios (headless matplotlib)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import footprint_corners
from ctxnav.world.occupancy import OCCUPIED, UNKNOWN, OccupancyMap
from ctxnav.world.robot import default_robot
from ctxnav.world.scenario import FixedCylinder, Obstacle, Scenario

MAX_AREA_LABELS = 6  # more spawn areas than this are drawn without their names, which would cover the world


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


def draw_obstacles(ax: Axes, obstacles: Sequence[Obstacle]) -> None:
    """Draw the simulator's obstacles (cylinders as discs, boxes as rotated squares, segments as lines)."""
    for ob in obstacles:
        if ob.shape == "cylinder":
            ax.add_patch(Circle((ob.x, ob.y), 0.5 * ob.size, color="tab:brown", zorder=3))
        elif ob.shape == "segment":
            ends = ob.ends()
            ax.plot(ends[:, 0], ends[:, 1], color="tab:brown", lw=1.5, zorder=3)
        else:
            corners = footprint_corners(ob.x, ob.y, ob.yaw, 0.5 * ob.size, 0.5 * ob.size)
            ax.add_patch(Polygon(corners, closed=True, color="tab:brown", zorder=3))


def draw_fixed_obstacles(ax: Axes, scenario: Scenario) -> None:
    """Draw the scenario's fixed obstacles filled: sensed ones in slate, static ones (in the map) outlined."""
    spec = scenario.spec
    for ob in spec.fixed_obstacles:
        static = spec.is_static(ob)
        style = ({"fill": False, "edgecolor": "tab:purple", "lw": 1.0} if static else
                 {"facecolor": "slategray", "edgecolor": "black", "lw": 0.5})
        if isinstance(ob, FixedCylinder):
            patch = Circle((ob.x, ob.y), ob.radius, zorder=3, **style)
        else:
            patch = Polygon(ob.outline(), closed=True, zorder=3, **style)
        ax.add_patch(patch)
    if spec.fixed_obstacles:  # one legend entry per kind shown
        kinds = {spec.is_static(ob) for ob in spec.fixed_obstacles}
        if False in kinds:
            ax.add_patch(Rectangle((0, 0), 0, 0, facecolor="slategray", edgecolor="black", label="fixed obstacle"))
        if True in kinds:
            ax.add_patch(Rectangle((0, 0), 0, 0, fill=False, edgecolor="tab:purple", label="fixed, in the map"))


def draw_pose(ax: Axes, x: float, y: float, yaw: float, color: str, label: str,
              footprint: Footprint | None = None) -> None:
    """Draw a pose as the footprint outline with a heading arrow."""
    corners = (footprint or default_robot().polygon).transformed(x, y, yaw)
    ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=color, lw=1.5, zorder=4, label=label))
    ax.arrow(x, y, 0.5 * math.cos(yaw), 0.5 * math.sin(yaw), width=0.04, color=color, zorder=4)


def draw_scenario(ax: Axes, scenario: Scenario, obstacles: Sequence[Obstacle] | None = None) -> None:
    """Draw map, spawn areas (named when there are few), fixed and spawned obstacles, start and goal.

    ``obstacles`` is what the simulator held (the fixed obstacles' pieces first, as ``spawn_obstacles``
    returns them): the fixed ones are drawn from the scenario, filled, and only the rest as spawned.
    """
    draw_map(ax, scenario.grid_map)
    areas = scenario.spec.obstacles
    for i, area in enumerate(areas):
        xmin, ymin, xmax, ymax = area.area
        ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=True, alpha=0.15,
                               color="tab:orange", zorder=2, label="spawn area" if i == 0 else None))
        if len(areas) <= MAX_AREA_LABELS:
            ax.text(xmin, ymax + 0.1, f"{area.name or f'area {i + 1}'} ({area.count})", fontsize=7,
                    color="tab:orange", clip_on=True)
    draw_fixed_obstacles(ax, scenario)
    if obstacles:
        fixed = scenario.spec.sensed_fixed()
        rest = list(obstacles)
        if rest[:len(fixed)] == fixed:
            rest = rest[len(fixed):]
        draw_obstacles(ax, rest)
    s, g = scenario.start, scenario.goal
    draw_pose(ax, s.x, s.y, s.yaw, "tab:green", "start")
    draw_pose(ax, g.x, g.y, g.yaw, "tab:red", "goal")
    ax.add_patch(Circle((g.x, g.y), scenario.spec.goal_tolerance, fill=False, ls="--", color="tab:red"))


def figure_size(width_m: float, height_m: float, *, extra_w_in: float = 1.2, extra_h_in: float = 1.0,
                max_w_in: float = 12.0, max_h_in: float = 9.0, min_in: float = 3.0) -> tuple[float, float]:
    """Return a figure size (inches) whose axes keep the world's aspect ratio within the given bounds.

    ``extra_*`` is the room for axis labels, title and colour bar around the axes.
    """
    scale = min((max_w_in - extra_w_in) / max(width_m, 1e-9), (max_h_in - extra_h_in) / max(height_m, 1e-9))
    return (max(min_in, width_m * scale + extra_w_in), max(min_in, height_m * scale + extra_h_in))


def finish_figure(fig: Figure, ax: Axes, out: Path, title: str) -> Path:
    """Set the title, put the legend beside the world, and save atomically with nothing cut off."""
    ax.set_title(title, fontsize=10, wrap=True)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(out)
    return out


def save_scenario_figure(scenario: Scenario, out: str | Path, obstacles: Sequence[Obstacle] | None = None,
                         title: str | None = None) -> Path:
    """Render a scenario to a PNG file sized to the map's aspect ratio."""
    w, h = scenario.grid_map.size_m
    fig, ax = plt.subplots(figsize=figure_size(w, h))
    draw_scenario(ax, scenario, obstacles)
    x0, y0 = scenario.grid_map.origin[0], scenario.grid_map.origin[1]
    ax.set_xlim(x0, x0 + w)
    ax.set_ylim(y0, y0 + h)
    return finish_figure(fig, ax, Path(out), title or scenario.name)
