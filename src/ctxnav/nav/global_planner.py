"""Global planner on the global costmap: A* (or Dijkstra) with navfn's cell costs, 8-connected.

A cell of cost c < 253 costs ``neutral_cost + cost_factor·c`` to enter (navfn: 50 + 0.8·c), times √2
on a diagonal step; inscribed (253) and lethal (254) cells are blocked; unknown cells (255) cost as
much as navfn gives them (253) when ``allow_unknown``. Diagonal steps never cut the corner of a
blocked cell. The start cell is always allowed, and inscribed cells close to the start are allowed
at the unknown-cell price, so that a robot grazing a wall can still leave it (navfn fails there).
The cell path is resampled to ``path_spacing_m``, smoothed (points pulled towards their neighbours,
never onto a cell costlier than the one they came from) and given yaws along the path; the first
pose is the robot position, the last the goal with its yaw. Deliberate difference to navfn: the
path follows the search's parents instead of a gradient descent over the potential, and the smoother
removes the 8-connected steps.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ctxnav.nav.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap2D
from ctxnav.nav.errors import PlannerError
from ctxnav.nav.planner import GlobalPlan
from ctxnav.world.geometry import Pose

_SQRT2 = math.sqrt(2.0)


class GlobalPlannerSettings(BaseModel):
    """Global planner settings (navfn defaults where navfn has them)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    use_dijkstra: bool = False
    allow_unknown: bool = True
    neutral_cost: float = Field(50.0, gt=0.0)
    cost_factor: float = Field(0.8, ge=0.0)
    unknown_cost: float = Field(253.0, gt=0.0, description="cost of entering an unknown cell (navfn: 253)")
    goal_tolerance_m: float = Field(0.0, ge=0.0, description="search a free goal cell this close if blocked")
    escape_radius_m: float = Field(0.3, ge=0.0, description="inscribed cells this close to the start allowed")
    path_spacing_m: float = Field(0.05, gt=0.0)
    smoothing_iterations: int = Field(60, ge=0)
    smooth_weight: float = Field(0.3, ge=0.0, le=0.5)
    data_weight: float = Field(0.1, ge=0.0, le=1.0)


class GlobalPlanner:
    """Plan from the robot to the goal on a global costmap (A* by default, Dijkstra as a flag)."""

    def __init__(self, config: GlobalPlannerSettings | None = None) -> None:
        """Store the configuration; search buffers are allocated at the first plan and reused."""
        self.config = config or GlobalPlannerSettings()
        cfg = self.config
        lut = np.full(256, np.inf)
        lut[:INSCRIBED] = cfg.neutral_cost + cfg.cost_factor * np.arange(INSCRIBED)
        if cfg.allow_unknown:
            lut[NO_INFORMATION] = cfg.unknown_cost
        self._lut = lut
        self._g = np.zeros(0)
        self._parent = np.zeros(0, dtype=np.int64)
        self._stamp = np.zeros(0, dtype=np.int64)
        self._generation = 0
        self.last_expanded = 0

    def plan(self, start: Pose, goal: Pose, costmap: Costmap2D, *, stamp_s: float = 0.0) -> GlobalPlan:
        """Return a plan from ``start`` to ``goal`` on ``costmap``.

        Args:
            start: robot pose (world frame).
            goal: goal pose; its yaw becomes the last pose's yaw.
            costmap: the global costmap (costmap_2d values).
            stamp_s: time stamp stored in the plan.

        Returns:
            Poses (N, 3) about ``path_spacing_m`` apart, N ≥ 2, first = start position, last = goal
            (or, when the goal is blocked, the nearest free cell within ``goal_tolerance_m``) with the
            goal yaw.

        Raises:
            PlannerError: start or goal off the map, goal inside an obstacle, or no path.
        """
        cfg = self.config
        s_col, s_row = _cell_of(costmap, start, "start")
        g_col, g_row = _cell_of(costmap, goal, "goal")
        costs = costmap.costs
        goal_cost = int(costs[g_row, g_col])
        goal_xy = (goal.x, goal.y)
        if not math.isfinite(self._lut[goal_cost]) and (g_col, g_row) != (s_col, s_row):
            found = _nearest_free(costs, self._lut, g_row, g_col,
                                  int(cfg.goal_tolerance_m / costmap.resolution + 1e-9))
            if found < 0:
                raise PlannerError(f"goal ({goal.x:.2f}, {goal.y:.2f}) lies in an obstacle or its inscribed zone "
                                   f"(cost {goal_cost}) and no free cell is within goal_tolerance_m "
                                   f"{cfg.goal_tolerance_m}")
            g_row, g_col = divmod(found, costmap.size_x)
            gx, gy = costmap.cell_to_world(g_col, g_row)
            goal_xy = (float(gx), float(gy))
        self._prepare(costs.size)
        escape = cfg.escape_radius_m / costmap.resolution
        weight = 0.0 if cfg.use_dijkstra else cfg.neutral_cost
        expanded = _search(costs, self._lut, s_row, s_col, g_row, g_col, weight, escape * escape,
                           cfg.unknown_cost, self._g, self._parent, self._stamp, self._generation)
        self.last_expanded = abs(expanded)
        if expanded < 0:
            raise PlannerError(f"no path from start ({start.x:.2f}, {start.y:.2f}) to goal ({goal.x:.2f}, "
                               f"{goal.y:.2f}): the goal is walled off by obstacles "
                               f"({abs(expanded)} cells explored)")
        cells = _trace_back(self._parent, s_row * costmap.size_x + s_col, g_row * costmap.size_x + g_col,
                            costmap.size_x)
        return GlobalPlan(self._to_poses(cells, start, goal_xy, goal.yaw, costmap), stamp_s)

    def _prepare(self, n: int) -> None:
        """Size the reusable search buffers; a new generation makes old entries stale without clearing."""
        if self._g.size != n:
            self._g = np.zeros(n)
            self._parent = np.zeros(n, dtype=np.int64)
            self._stamp = np.zeros(n, dtype=np.int64)
            self._generation = 0
        # two stamps per search: reached (generation) and closed (generation + 1)
        self._generation += 2

    def _to_poses(self, cells: np.ndarray, start: Pose, goal_xy: tuple[float, float], goal_yaw: float,
                  costmap: Costmap2D) -> np.ndarray:
        """Turn a cell path into smoothed, evenly spaced poses with yaw along the path."""
        cfg = self.config
        xs, ys = costmap.cell_to_world(cells[:, 1], cells[:, 0])
        pts = np.column_stack([xs, ys])
        pts[0] = (start.x, start.y)
        if len(pts) == 1:
            pts = np.vstack([pts, goal_xy])
        else:
            pts[-1] = goal_xy
        pts = _resample(pts, cfg.path_spacing_m)
        if cfg.smoothing_iterations > 0 and len(pts) > 2:
            # not resampled again: interpolating the smoothed points could cut a costly corner
            _smooth(pts, costmap.costs, costmap.origin_x, costmap.origin_y, costmap.resolution,
                    cfg.smoothing_iterations, cfg.smooth_weight, cfg.data_weight)
        poses = np.empty((len(pts), 3))
        poses[:, :2] = pts
        d = np.diff(pts, axis=0)
        poses[:-1, 2] = np.arctan2(d[:, 1], d[:, 0])
        poses[-1, 2] = goal_yaw
        return poses


def plan_is_blocked(plan: GlobalPlan, costmap: Costmap2D, lookahead_m: float, *,
                    robot_xy: tuple[float, float] | None = None) -> bool:
    """Return whether a plan pose within ``lookahead_m`` ahead of the robot lies on a cell ≥ INSCRIBED.

    Args:
        plan: the plan being followed.
        costmap: costmap to check against (poses off it are ignored; unknown cells do not block).
        lookahead_m: arc length to check, metres.
        robot_xy: robot position; the check starts at the nearest plan pose (default: the first pose).

    Returns:
        True when a lethal cell, or an inscribed cell past the stretch of inscribed cells the robot is
        leaving, lies ahead.
    """
    # the kernel reads columns 0 and 1 of the (N, 3) poses: no copy of the positions every control cycle
    poses = np.ascontiguousarray(plan.poses, dtype=np.float64)
    if len(poses) == 0:
        return False
    rx, ry = robot_xy if robot_xy is not None else (math.nan, math.nan)
    return bool(_blocked_ahead(poses, costmap.costs, costmap.resolution, costmap.origin_x, costmap.origin_y,
                               float(rx), float(ry), float(lookahead_m)))


@nb.njit(cache=True)
def _blocked_ahead(xy, costs, res, ox, oy, rx, ry, lookahead):
    """Walk the plan (x, y in columns 0, 1) from the pose nearest (rx, ry) (or the first) for ``lookahead`` m."""
    n = xy.shape[0]
    rows, cols = costs.shape
    first = 0
    if not math.isnan(rx):
        best = math.inf
        for i in range(n):
            d = (xy[i, 0] - rx) ** 2 + (xy[i, 1] - ry) ** 2
            if d < best:
                best = d
                first = i
    arc = 0.0
    leaving = True  # still inside the inscribed stretch the robot starts in
    for i in range(first, n):
        if i > first:
            arc += math.hypot(xy[i, 0] - xy[i - 1, 0], xy[i, 1] - xy[i - 1, 1])
            if arc > lookahead:
                break
        col = int(math.floor((xy[i, 0] - ox) / res))
        row = int(math.floor((xy[i, 1] - oy) / res))
        cost = 0
        if 0 <= col < cols and 0 <= row < rows:
            cost = costs[row, col]
            if cost == NO_INFORMATION:
                cost = 0
        if cost == LETHAL:
            return True
        if cost >= INSCRIBED:
            if not leaving:
                return True
        else:
            leaving = False
    return False


def _cell_of(costmap: Costmap2D, pose: Pose, what: str) -> tuple[int, int]:
    """Return (col, row) of a pose's cell, or raise PlannerError when it is off the costmap."""
    if not (math.isfinite(pose.x) and math.isfinite(pose.y)):
        raise PlannerError(f"{what} ({pose.x}, {pose.y}) is not a finite position")
    col, row = costmap.world_to_cell(pose.x, pose.y)
    if not costmap.in_bounds(col, row):
        x0, y0, x1, y1 = costmap.bounds_world()
        raise PlannerError(f"{what} ({pose.x:.2f}, {pose.y:.2f}) is outside the costmap "
                           f"(x in [{x0:.2f}, {x1:.2f}], y in [{y0:.2f}, {y1:.2f}])")
    return int(col), int(row)


@nb.njit(cache=True)
def _nearest_free(costs, lut, row, col, radius):
    """Return the flat index of the nearest traversable cell within ``radius`` cells, or -1."""
    rows, cols = costs.shape
    best = -1
    best_d = radius * radius + 1
    for r in range(max(row - radius, 0), min(row + radius + 1, rows)):
        for c in range(max(col - radius, 0), min(col + radius + 1, cols)):
            d = (r - row) * (r - row) + (c - col) * (c - col)
            if d < best_d and math.isfinite(lut[costs[r, c]]):
                best_d = d
                best = r * cols + c
    return best


@nb.njit(cache=True)
def _enter_cost(costs, lut, r, c, start_r, start_c, escape_r2, escape_cost):
    """Return the cost of entering a cell (inf when blocked)."""
    v = costs[r, c]
    cost = lut[v]
    if cost == math.inf and v == 253 and (r - start_r) ** 2 + (c - start_c) ** 2 <= escape_r2:
        return escape_cost
    return cost


@nb.njit(cache=True)
def _search(costs, lut, start_r, start_c, goal_r, goal_c, h_weight, escape_r2, escape_cost, g, parent, stamp,
            generation):
    """A* (``h_weight`` > 0, octile heuristic) or Dijkstra from start to goal on 8 neighbours.

    Fills ``g``/``parent`` (flat indices) of the cells it reaches. Returns the number of expanded
    cells, negated when the goal is unreachable.
    """
    rows, cols = costs.shape
    d_r = np.array([-1, 1, 0, 0, -1, -1, 1, 1])
    d_c = np.array([0, 0, -1, 1, -1, 1, -1, 1])
    step = np.array([1.0, 1.0, 1.0, 1.0, math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0)])
    diag_extra = math.sqrt(2.0) - 1.0
    cap = 4096
    heap_k = np.empty(cap)
    heap_v = np.empty(cap, dtype=np.int64)
    s = start_r * cols + start_c
    goal = goal_r * cols + goal_c
    # stamp == generation: g/parent valid; generation + 1: closed; anything else: never reached
    stamp[s] = generation
    g[s] = 0.0
    parent[s] = -1
    heap_k[0] = 0.0
    heap_v[0] = s
    size = 1
    expanded = 0
    while size > 0:
        u = heap_v[0]
        # pop the root of the binary heap
        size -= 1
        k_last = heap_k[size]
        v_last = heap_v[size]
        i = 0
        while True:
            child = 2 * i + 1
            if child >= size:
                break
            if child + 1 < size and heap_k[child + 1] < heap_k[child]:
                child += 1
            if heap_k[child] < k_last:
                heap_k[i] = heap_k[child]
                heap_v[i] = heap_v[child]
                i = child
            else:
                break
        heap_k[i] = k_last
        heap_v[i] = v_last
        if stamp[u] == generation + 1:
            continue
        stamp[u] = generation + 1
        expanded += 1
        if u == goal:
            return expanded
        ur = u // cols
        uc = u - ur * cols
        gu = g[u]
        for n in range(8):
            vr = ur + d_r[n]
            vc = uc + d_c[n]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                continue
            v = vr * cols + vc
            if stamp[v] == generation + 1:
                continue
            enter = _enter_cost(costs, lut, vr, vc, start_r, start_c, escape_r2, escape_cost)
            if enter == math.inf:
                continue
            if n >= 4:
                # no corner cutting: both cells beside a diagonal step must be open
                if _enter_cost(costs, lut, ur + d_r[n], uc, start_r, start_c, escape_r2, escape_cost) == math.inf:
                    continue
                if _enter_cost(costs, lut, ur, uc + d_c[n], start_r, start_c, escape_r2, escape_cost) == math.inf:
                    continue
            gv = gu + enter * step[n]
            if stamp[v] == generation and g[v] <= gv:
                continue
            stamp[v] = generation
            g[v] = gv
            parent[v] = u
            dr = abs(goal_r - vr)
            dc = abs(goal_c - vc)
            h = h_weight * (max(dr, dc) + diag_extra * min(dr, dc))
            # ties broken towards the goal (smaller h) so that A* does not widen over equal-cost fronts
            key = gv + h * (1.0 + 1e-7)
            if size == cap:
                cap *= 2
                new_k = np.empty(cap)
                new_v = np.empty(cap, dtype=np.int64)
                new_k[:size] = heap_k[:size]
                new_v[:size] = heap_v[:size]
                heap_k = new_k
                heap_v = new_v
            i = size
            size += 1
            while i > 0:
                up = (i - 1) // 2
                if heap_k[up] <= key:
                    break
                heap_k[i] = heap_k[up]
                heap_v[i] = heap_v[up]
                i = up
            heap_k[i] = key
            heap_v[i] = v
    return -expanded


@nb.njit(cache=True)
def _trace_back(parent: np.ndarray, start: int, goal: int, cols: int) -> np.ndarray:
    """Return the (row, col) cells from start to goal following the search parents."""
    n = 1
    node = goal
    while node != start:
        node = parent[node]
        n += 1
    out = np.empty((n, 2), dtype=np.int64)
    node = goal
    for i in range(n - 1, -1, -1):
        out[i, 0] = node // cols
        out[i, 1] = node % cols
        node = parent[node]
    return out


def _resample(pts: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a polyline at even arc-length steps close to ``spacing``, keeping both end points."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])
    pts = pts[keep]
    if len(pts) < 2:
        return np.vstack([pts, pts])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    n = max(int(round(arc[-1] / spacing)), 1)
    s = np.linspace(0.0, arc[-1], n + 1)
    return np.column_stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])])


@nb.njit(cache=True)
def _smooth(pts, costs, origin_x, origin_y, res, iterations, w_smooth, w_data):
    """Pull inner points towards their neighbours and their original place, never onto a costlier cell."""
    rows, cols = costs.shape
    orig = pts.copy()
    n = pts.shape[0]
    # the searched path chose its cells for their cost: smoothing may only make them cheaper. The cost of each
    # point's original cell and the cell of its current position are kept, so that a move looks up one cell.
    limit = np.empty(n, dtype=np.uint8)
    cell = np.empty((n, 2), dtype=np.int64)
    for i in range(n):
        c = int(math.floor((pts[i, 0] - origin_x) / res))
        r = int(math.floor((pts[i, 1] - origin_y) / res))
        cell[i, 0] = c
        cell[i, 1] = r
        # the original point is inside the grid whenever it is checked: a point that left the grid never moves
        limit[i] = costs[r, c] if 0 <= c < cols and 0 <= r < rows else 0
    for _ in range(iterations):
        for i in range(1, n - 1):
            for k in range(2):
                new = pts[i, k] + w_data * (orig[i, k] - pts[i, k]) + w_smooth * (
                    pts[i - 1, k] + pts[i + 1, k] - 2.0 * pts[i, k])
                origin = origin_x if k == 0 else origin_y
                moved = int(math.floor((new - origin) / res))
                c = moved if k == 0 else cell[i, 0]
                r = moved if k == 1 else cell[i, 1]
                if c < 0 or c >= cols or r < 0 or r >= rows or costs[r, c] > limit[i]:
                    continue
                pts[i, k] = new
                cell[i, k] = moved
