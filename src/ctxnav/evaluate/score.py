"""The BARN challenge's navigation score and the reference path it needs.

The Benchmark Autonomous Robot Navigation (BARN) challenge (Xiao et al., "Autonomous Ground Navigation in
Highly Constrained Spaces: Lessons Learned From the BARN Challenge at ICRA 2022", IEEE Robotics &
Automation Magazine 29(4), 2022; its evaluation script ``run.py`` in the ``the-barn-challenge``
repository) scores one run as

    score = 1_success · T_opt / clip(T, 2 · T_opt, 8 · T_opt),    T_opt = reference path length / reference speed

where a success reaches the goal without a collision before the timeout, ``T`` is the time from the
robot's first motion (0.1 m from its start) to the goal, and the reference path is the shortest path on
the world's grid (BARN: A* path files, at the Jackal's 2 m/s). The score lies in [0, 0.5]: 0.5 for a run
at least twice as fast as driving the reference path at the reference speed, falling as 1/T to 1/8 of
that at 8 · T_opt, and 0 for a failure. ``docs/evaluate.md`` explains the choices made here.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from ctxnav.world.footprint import Footprint
from ctxnav.world.scenario import Scenario

FIRST_MOTION_M = 0.1  # BARN's run.py starts the clock once the robot is this far from its start
LOWER_FACTOR = 2.0  # times at or below 2 · T_opt score the most, 0.5
UPPER_FACTOR = 8.0  # times at or above 8 · T_opt score the least, 1/8
PathKind = Literal["planned", "straight"]
Clock = Literal["start", "first_motion"]


def barn_score(success: bool, time_s: float, t_opt_s: float) -> float:
    """Return ``success · T_opt / clip(T, 2 T_opt, 8 T_opt)`` (NaN without a finite positive T_opt)."""
    if not (math.isfinite(t_opt_s) and t_opt_s > 0):
        return math.nan
    if not success:
        return 0.0
    return t_opt_s / min(max(time_s, LOWER_FACTOR * t_opt_s), UPPER_FACTOR * t_opt_s)


def first_motion_s(t: np.ndarray, x: np.ndarray, y: np.ndarray, *, distance_m: float = FIRST_MOTION_M) -> float:
    """Return the time of the first row at least ``distance_m`` from the first row's position (NaN if none)."""
    if t.size == 0:
        return math.nan
    moved = np.flatnonzero(np.hypot(x - x[0], y - y[0]) >= distance_m)
    return float(t[moved[0]]) if moved.size else math.nan


def reference_path_length_m(scenario: Scenario, footprint: Footprint, kind: PathKind = "planned") -> float:
    """Return the reference path's length from start to goal in metres (NaN if the goal cannot be reached).

    ``straight``: the distance between start and goal. ``planned``: the shortest 8-connected path between
    cell centres through the cells whose clearance from the static map and the fixed obstacles is at
    least half the footprint's width (the cells where ``path_exists`` lets the robot pass; spawned
    obstacles, which change with the seed, are left out), from the start's cell to the goal's cell.
    """
    s, g = scenario.start, scenario.goal
    if kind == "straight":
        return math.hypot(g.x - s.x, g.y - s.y)
    grid = scenario.grid_map
    free = scenario.fixed_clearance_m >= 0.5 * footprint.width_m
    sc, sr = (int(v) for v in grid.world_to_cell(s.x, s.y))
    gc, gr = (int(v) for v in grid.world_to_cell(g.x, g.y))
    if not (grid.in_bounds(sc, sr) and grid.in_bounds(gc, gr) and free[sr, sc] and free[gr, gc]):
        return math.nan
    rows, cols = free.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    heads, tails, weights = [], [], []
    res = grid.resolution
    for dr, dc, w in ((0, 1, res), (1, 0, res), (1, 1, res * math.sqrt(2.0)), (1, -1, res * math.sqrt(2.0))):
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = free[r0:r1, c0:c1] & free[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        heads.append(index[r0:r1, c0:c1][a])
        tails.append(index[r0 + dr:r1 + dr, c0 + dc:c1 + dc][a])
        weights.append(np.full(int(a.sum()), w))
    graph = sparse.coo_matrix((np.concatenate(weights), (np.concatenate(heads), np.concatenate(tails))),
                              shape=(rows * cols, rows * cols)).tocsr()
    dist = dijkstra(graph, directed=False, indices=int(index[sr, sc]))
    length = float(dist[index[gr, gc]])
    return length if math.isfinite(length) else math.nan


__all__ = ["FIRST_MOTION_M", "barn_score", "first_motion_s", "reference_path_length_m"]
