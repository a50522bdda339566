"""Shared test helpers: small maps and scenarios built in tmp_path."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ctxnav.world.occupancy import FREE, OCCUPIED, OccupancyMap, save_map


def box_room(width_m: float = 6.0, height_m: float = 4.0, res: float = 0.05,
             origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> OccupancyMap:
    """Return a room with one-cell walls on its border."""
    cols, rows = int(round(width_m / res)), int(round(height_m / res))
    data = np.full((rows, cols), FREE, dtype=np.int8)
    data[0, :] = data[-1, :] = OCCUPIED
    data[:, 0] = data[:, -1] = OCCUPIED
    return OccupancyMap(data=data, resolution=res, origin=origin)


def write_room_scenario(tmp_path: Path, body: str, grid_map: OccupancyMap | None = None) -> Path:
    """Write map.yaml for a room and a scenario YAML with the given body; return the scenario path."""
    save_map(grid_map or box_room(), tmp_path / "map.yaml")
    path = tmp_path / "scenario.yaml"
    path.write_text(body)
    return path


ROOM_SCENARIO = """version: 1
name: room
map: map.yaml
start: [1.0, 2.0, 0.0]
goal: [5.0, 2.0, 0.0]
goal_tolerance: 0.5
timeout_s: 30
obstacles: []
"""


def record_local_costmaps(runner) -> list:
    """Make ``runner`` note the local costmap of every move_base it starts (each relaunch builds fresh ones).

    Returns the list it appends to: its last item is the running move_base's local costmap.
    """
    made: list = []
    build = runner._costmaps

    def costmaps():
        pair = build()
        made.append(pair[0])
        return pair

    runner._costmaps = costmaps
    return made
