"""A synthetic supermarket in the spirit of the paper's store (the original floorplan is proprietary).

Layout (metres): the robot drives from (0, 0) to (21, 0) along the main aisle at y = 0. Shelf blocks
line the main aisle; side aisles branch off between them; a cross aisle runs at x = 11; the checkout
zone with its counters sits at the far end. The main aisle is wide near the entrance, narrows between
the middle blocks and widens again at the checkouts. Area1 (x 4-9) lies in the wide part, Area2
(x 13-18) in the narrow part.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ctxnav.world.occupancy import FREE, OCCUPIED, OccupancyMap, save_map
from ctxnav.world.scenario import ScenarioFile, SpawnArea, save_scenario

RESOLUTION_M = 0.05
EXTENT = (-4.0, -12.0, 28.0, 12.0)  # xmin, ymin, xmax, ymax
AREA1 = (4.0, -1.6, 9.0, 1.6)
AREA2 = (13.0, -1.05, 18.0, 1.05)
MISSION_AREAS = {1: (AREA1,), 2: (AREA2,), 3: (AREA1, AREA2)}
AREA_NAMES = {AREA1: "Area1", AREA2: "Area2"}
OBSTACLES_PER_AREA = {AREA1: 6, AREA2: 5}


def _shelves() -> list[tuple[float, float, float, float]]:
    """Return the shelf rectangles (xmin, ymin, xmax, ymax)."""
    rects: list[tuple[float, float, float, float]] = []
    # wide section near the entrance: main aisle 4 m (y in [-2, 2]); side aisles 1.8 m between blocks
    for x in (2.0, 6.0):
        rects += [(x, 2.1, x + 2.2, 10.0), (x, -10.0, x + 2.2, -2.1)]
    # narrow section between the cross aisle and the checkouts: main aisle 2.5 m
    for x in (12.5, 16.3):
        rects += [(x, 1.45, x + 2.0, 10.0), (x, -10.0, x + 2.0, -1.45)]
    # wall shelves along the outer walls
    rects += [(-3.0, 10.8, 26.0, 11.4), (-3.0, -11.4, 26.0, -10.8)]
    # back-wall shelves facing the entrance side
    rects += [(-3.4, 3.0, -2.8, 10.0), (-3.4, -10.0, -2.8, -3.0)]
    # checkout counters beyond the goal: lanes 1.5 m wide, the main lane at y in [-1.5, 1.5] kept open
    for y in (2.3, 4.6, 6.9, -3.2, -5.5, -7.8):
        rects.append((23.0, y, 25.2, y + 0.8))
    # an end-cap display and a promotional stand in the wide section
    rects += [(9.4, 3.0, 10.4, 4.0), (9.4, -4.0, 10.4, -3.0)]
    return rects


def build_store_map(resolution: float = RESOLUTION_M) -> OccupancyMap:
    """Build the synthetic store map."""
    x0, y0, x1, y1 = EXTENT
    cols = int(round((x1 - x0) / resolution))
    rows = int(round((y1 - y0) / resolution))
    xs = x0 + (np.arange(cols) + 0.5) * resolution
    ys = y0 + (np.arange(rows) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    wall = 0.25
    occ = (gx < x0 + wall) | (gx > x1 - wall) | (gy < y0 + wall) | (gy > y1 - wall)
    for xa, ya, xb, yb in _shelves():
        occ |= (gx >= xa) & (gx <= xb) & (gy >= ya) & (gy <= yb)
    data = np.where(occ, OCCUPIED, FREE).astype(np.int8)
    return OccupancyMap(data=data, resolution=resolution, origin=(x0, y0, 0.0))


def store_scenario(mission: int, *, map_name: str = "map.yaml", obstacles_per_area: int | None = None
                   ) -> ScenarioFile:
    """Describe store mission 1 (Area1 cluttered), 2 (Area2) or 3 (both)."""
    if mission not in MISSION_AREAS:
        raise ValueError(f"mission must be 1, 2 or 3, got {mission}")
    areas = [SpawnArea(area=a, name=AREA_NAMES[a], count=obstacles_per_area or OBSTACLES_PER_AREA[a],
                       shapes=["cylinder", "box"],
                       size=(0.3, 0.6), min_separation=1.4) for a in MISSION_AREAS[mission]]
    return ScenarioFile(version=1, name=f"store_mission_{mission}", map=map_name, start=(0.0, 0.0, 0.0),
                        goal=(21.0, 0.0, 0.0), goal_tolerance=1.0, timeout_s=180.0, obstacles=areas,
                        env_type=f"store_m{mission}")


def write_store(out_dir: str | Path, mission: int) -> Path:
    """Write ``scenario.yaml`` and the store map into ``out_dir``."""
    out = Path(out_dir)
    save_map(build_store_map(), out / "map.yaml")
    return save_scenario(store_scenario(mission), out / "scenario.yaml")
