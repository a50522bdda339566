"""The paper's training corridor: 21 m of shelves on both sides, obstacles spawned inside."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ctxnav.world.errors import ScenarioError
from ctxnav.world.occupancy import FREE, OCCUPIED, OccupancyMap, save_map
from ctxnav.world.scenario import ScenarioFile, SpawnArea, max_spawn_count, save_scenario

CORRIDOR_LENGTH_M = 21.0
SHELF_DEPTH_M = 0.6
ENTRY_M = 2.5  # open floor before and after the shelves
HALL_MARGIN_M = 1.0  # the halls at both ends are this much wider than the corridor on each side
RESOLUTION_M = 0.05


def corridor_obstacle_count(width_m: float, clutter_m2: float) -> int:
    """Return the paper's obstacle count int(w * 21 / C)."""
    return int(width_m * CORRIDOR_LENGTH_M / clutter_m2)


def check_corridor(width_m: float, clutter_m2: float) -> None:
    """Check a corridor's width and clutter.

    Raises:
        ScenarioError: a width that is not a finite number above 0.6 m, a clutter that is not a finite
            positive number, or more obstacles than the corridor can hold.
    """
    if not (math.isfinite(width_m) and width_m > 0.6):
        raise ScenarioError(f"--width: must be a finite number > 0.6 m, got {width_m}")
    if not (math.isfinite(clutter_m2) and clutter_m2 > 0):
        raise ScenarioError(f"--clutter: must be a finite number > 0 m² per obstacle, got {clutter_m2}")
    area = corridor_scenario_area(width_m)
    count, most = corridor_obstacle_count(width_m, clutter_m2), max_spawn_count(area, 0.3, 1.4)
    if count > most:
        raise ScenarioError(f"--clutter: {clutter_m2:g} m² per obstacle gives {count} obstacles, more than the "
                            f"{width_m:g} m corridor holds 1.4 m apart ({most}; use a larger --clutter)")


def corridor_scenario_area(width_m: float) -> tuple[float, float, float, float]:
    """Return the spawn area (xmin, ymin, xmax, ymax) of a corridor."""
    margin = 0.35
    return (ENTRY_M + 0.5, -0.5 * width_m + margin, ENTRY_M + CORRIDOR_LENGTH_M - 0.5, 0.5 * width_m - margin)


def corridor_env_type(width_m: float, clutter_m2: float) -> str:
    """Return the environment-type key of a corridor, e.g. ``corridor_w3_C4``."""
    return f"corridor_w{width_m:g}_C{clutter_m2:g}"


def build_corridor_map(width_m: float, resolution: float = RESOLUTION_M) -> OccupancyMap:
    """Build the corridor map: halls at both ends, shelves along y = ±w/2 for 21 m, outer walls."""
    hall_half = 0.5 * width_m + HALL_MARGIN_M
    x0, x1 = -ENTRY_M - 1.0, CORRIDOR_LENGTH_M + 2 * ENTRY_M + 1.0
    y0, y1 = -hall_half - SHELF_DEPTH_M - 0.5, hall_half + SHELF_DEPTH_M + 0.5
    cols = int(round((x1 - x0) / resolution))
    rows = int(round((y1 - y0) / resolution))
    data = np.full((rows, cols), FREE, dtype=np.int8)
    xs = x0 + (np.arange(cols) + 0.5) * resolution
    ys = y0 + (np.arange(rows) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    wall = 0.2
    outer = (gx < x0 + wall) | (gx > x1 - wall) | (gy < -hall_half - wall) | (gy > hall_half + wall)
    in_shelf_x = (gx >= ENTRY_M) & (gx <= ENTRY_M + CORRIDOR_LENGTH_M)
    shelf = in_shelf_x & (np.abs(gy) >= 0.5 * width_m)
    data[outer | shelf] = OCCUPIED
    return OccupancyMap(data=data, resolution=resolution, origin=(x0, y0, 0.0))


def corridor_scenario(width_m: float, clutter_m2: float, *, instance: int = 0, map_name: str = "map.yaml",
                      name: str | None = None) -> ScenarioFile:
    """Describe the corridor mission: start at the entrance, goal 26 m ahead, 60 s, 1 m tolerance."""
    area = SpawnArea(area=corridor_scenario_area(width_m),
                     count=corridor_obstacle_count(width_m, clutter_m2), shapes=["cylinder", "box"],
                     size=(0.3, 0.6), min_separation=1.4)
    env = corridor_env_type(width_m, clutter_m2)
    return ScenarioFile(version=1, name=name or f"{env}_i{instance}", map=map_name, start=(0.0, 0.0, 0.0),
                        goal=(26.0, 0.0, 0.0), goal_tolerance=1.0, timeout_s=60.0, obstacles=[area],
                        env_type=env)


def write_corridor(out_dir: str | Path, width_m: float, clutter_m2: float, *, instance: int = 0) -> Path:
    """Write ``scenario.yaml`` and ``map.yaml``/``map.pgm`` of a corridor into ``out_dir``."""
    out = Path(out_dir)
    save_map(build_corridor_map(width_m), out / "map.yaml")
    return save_scenario(corridor_scenario(width_m, clutter_m2, instance=instance), out / "scenario.yaml")
