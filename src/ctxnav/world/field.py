"""Fields of fixed cylinders between two walls: many small worlds for a batch evaluation.

Each world is a version 2 scenario: free floor, walls along both long sides of a ``length × width`` field,
cylinders at fixed positions drawn from the world's seed, the start before the field and the goal past it.
A layout that leaves no footprint-wide path is drawn again, so every written world can be driven through.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ctxnav.world.errors import ScenarioError
from ctxnav.world.occupancy import FREE, OCCUPIED, OccupancyMap, save_map
from ctxnav.world.scenario import FixedCylinder, Scenario, ScenarioFile, save_scenario, validate_mission

RESOLUTION_M = 0.05
ENTRY_M = 2.0  # free floor before and after the field
WALL_M = 0.2
MAX_DRAWS = 100


def field_map(length_m: float, width_m: float, resolution: float = RESOLUTION_M) -> OccupancyMap:
    """Return the map: walls along y = ±(width/2 + wall) from the start area to the goal area, closed at the ends."""
    x0, x1 = -ENTRY_M - WALL_M, length_m + ENTRY_M + WALL_M
    half = 0.5 * width_m + WALL_M
    cols, rows = int(round((x1 - x0) / resolution)), int(round(2 * half / resolution))
    xs = x0 + (np.arange(cols) + 0.5) * resolution
    ys = -half + (np.arange(rows) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    wall = (np.abs(gy) > 0.5 * width_m) | (gx < x0 + WALL_M) | (gx > x1 - WALL_M)
    return OccupancyMap(data=np.where(wall, OCCUPIED, FREE).astype(np.int8), resolution=resolution,
                        origin=(x0, -half, 0.0))


def field_scenario(index: int, seed: int, *, length_m: float, width_m: float, obstacles: int,
                   radius_m: tuple[float, float], grid: OccupancyMap) -> Scenario:
    """Return world ``index``: ``obstacles`` cylinders drawn from (seed, index) until the goal is reachable.

    Raises:
        ScenarioError: no draw out of ``MAX_DRAWS`` leaves a path.
    """
    rng = np.random.default_rng([seed, index])
    name = f"field_{index:03d}"
    last: ScenarioError | None = None
    for _ in range(MAX_DRAWS):
        r = rng.uniform(radius_m[0], radius_m[1], obstacles)
        x = rng.uniform(0.0, length_m, obstacles)
        y = rng.uniform(-0.5 * width_m + r, 0.5 * width_m - r)
        fixed = [FixedCylinder(shape="cylinder", x=round(float(a), 3), y=round(float(b), 3),
                               radius=round(float(c), 3)) for a, b, c in zip(x, y, r, strict=True)]
        spec = ScenarioFile(version=2, name=name, map="map.yaml", start=(-ENTRY_M + 0.8, 0.0, 0.0),
                            goal=(length_m + ENTRY_M - 0.8, 0.0, 0.0), goal_tolerance=0.5,
                            timeout_s=max(30.0, 4.0 * (length_m + 2 * ENTRY_M)), fixed_obstacles=fixed,
                            env_type=name)
        scenario = Scenario(spec=spec, grid_map=grid)
        try:
            validate_mission(scenario)
        except ScenarioError as err:
            last = err
            continue
        return scenario
    raise ScenarioError(f"{name}: no draw out of {MAX_DRAWS} of {obstacles} cylinders leaves a path ({last}; "
                        "lower --obstacles or widen --width)")


def write_fields(out_dir: str | Path, count: int, *, seed: int = 0, length_m: float = 10.0, width_m: float = 5.0,
                 obstacles: int = 25, radius_m: tuple[float, float] = (0.1, 0.25)) -> list[Path]:
    """Write ``count`` worlds as ``out_dir/field_NNN/scenario.yaml`` (+ map); return the scenario paths.

    Raises:
        ScenarioError: a size that is not a finite positive number, or a field no draw can cross.
    """
    for option, value in (("--length", length_m), ("--width", width_m), ("--radius", radius_m[0]),
                          ("--radius", radius_m[1])):
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{option}: must be a finite number > 0, got {value}")
    if radius_m[0] > radius_m[1] or 2 * radius_m[1] >= width_m:
        raise ScenarioError(f"--radius: {radius_m[0]:g},{radius_m[1]:g} must be MIN,MAX with MIN <= MAX and 2·MAX "
                            f"below the width {width_m:g} m")
    if count < 1 or obstacles < 0:
        raise ScenarioError(f"--count must be >= 1 and --obstacles >= 0, got {count} and {obstacles}")
    grid = field_map(length_m, width_m)
    scenarios = [field_scenario(i, seed, length_m=length_m, width_m=width_m, obstacles=obstacles,
                                radius_m=radius_m, grid=grid) for i in range(count)]
    out = Path(out_dir)
    paths = []
    for sc in scenarios:  # every world validated before the first is written
        folder = out / sc.name
        save_map(grid, folder / "map.yaml")
        paths.append(save_scenario(sc.spec, folder / "scenario.yaml"))
    return paths


__all__ = ["field_map", "field_scenario", "write_fields"]
