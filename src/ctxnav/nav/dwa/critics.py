"""The critics of dwa_local_planner 1.16.7 (``dwa_local_planner/src/dwa_planner.cpp``) and their maps.

Critics in ROS's order, each with its ROS scale: oscillation (1, rejects a flagged sign), obstacle
(``occdist_scale``), goal_front (``gdist``), alignment (``pdist``, 0 within ``forward_point_distance`` of the
local goal), path (``pdist``), goal (``gdist``), twirling (``twirling_scale``), where ``pdist =
resolution·path_distance_bias`` and ``gdist = resolution·goal_distance_bias``.

Path and goal distances are base_local_planner's ``MapGrid`` (``map_grid.cpp``): a 4-connected BFS (+1 per
cell) from the plan cells (up to the plan's first exit from the local costmap, unknown cells skipped) or from
the local goal (the last such cell); lethal, inscribed and unknown cells take the value ``obstacle`` (cells
× rows) when the wave touches them and are not expanded; cells never reached keep ``unreachable`` (obstacle
+ 1). The path and goal critics (``stop_on_failure``) reject a trajectory with any point on an obstacle or
unreachable cell, and every map critic rejects a point off the map; each scores its last point.

The BFS maps are computed lazily: the wave grows only until the cell asked for is known (cells are settled
in order of distance, so a value read early is final), and a point is known reachable without any wave when a
free 4-connected step links it to a point already known reachable. A one-target map's value of a free cell
can also come from an A* search towards the cycle's query cells (``search_value``): the same distance from
fewer cells. The obstacle critic is
``costmap_model.cpp``'s: every footprint edge rasterised with ``LineIterator`` (Bresenham), a lethal or
unknown cell on the outline or a vertex off the map rejects, the cost is the max of the outline's cells and
the centre cell's, and the trajectory's cost the max over its points.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

__all__ = ["CriticParams", "adjusted_plan", "exact_value_reach", "footprint_cost", "line_cost", "line_cost_flat",
           "map_value", "monotone_reach", "new_map", "new_search", "outline_cost", "outline_cost_flat",
           "search_floor", "search_value", "seed_local_goal", "seed_plan", "settle", "start_search", "vertex_cost",
           "vertex_cost_at"]

INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255
UNSET = -1  # a map cell the wave has not touched yet


class CriticParams(NamedTuple):
    """Critic scales and shapes (ROS names; the distance scales already times the resolution)."""

    pdist: float  # resolution · path_distance_bias: path critic (and alignment away from the goal)
    gdist: float  # resolution · goal_distance_bias: goal and goal_front critics
    occdist_scale: float
    twirling_scale: float
    forward_point_distance: float
    scaling_speed: float
    max_scaling_factor: float
    max_vel_trans: float
    apply_footprint_scaling: bool


class OscillationFlags(NamedTuple):
    """The sign restrictions of base_local_planner's OscillationCostFunction."""

    forward_pos_only: bool
    forward_neg_only: bool
    rot_pos_only: bool
    rot_neg_only: bool


@numba.njit(cache=True)
def oscillation_rejects(v: float, w: float, flags: OscillationFlags) -> bool:
    """Return whether the oscillation critic rejects a sample (a sign the flags forbid)."""
    return ((flags.forward_pos_only and v < 0.0) or (flags.forward_neg_only and v > 0.0)
            or (flags.rot_pos_only and w < 0.0) or (flags.rot_neg_only and w > 0.0))


@numba.njit(cache=True)
def footprint_scale(v: float, p: CriticParams) -> float:
    """Return ObstacleCostFunction::getScalingFactor: ``1 + max_scaling_factor·(|v| − s)/(max_vel_trans − s)``."""
    vmag = abs(v)
    if vmag > p.scaling_speed:
        return p.max_scaling_factor * (vmag - p.scaling_speed) / (p.max_vel_trans - p.scaling_speed) + 1.0
    return 1.0


@numba.njit(cache=True)
def world_to_map(wx: float, wy: float, ox: float, oy: float, res: float, nx: int, ny: int) -> tuple[int, int]:
    """Return (col, row) of a world point, (-1, -1) off the map (Costmap2D::worldToMap)."""
    if wx < ox or wy < oy:
        return -1, -1
    col = int((wx - ox) / res)
    row = int((wy - oy) / res)
    if col < nx and row < ny:
        return col, row
    return -1, -1


# ---------------------------------------------------------------------------------------------------------
# obstacle critic


@numba.njit(cache=True)
def line_cost(costs: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> int:
    """Return the max cost along costmap_2d's LineIterator from (x0, y0) to (x1, y1); -1 lethal, -2 unknown."""
    return line_cost_flat(costs.ravel(), costs.shape[1], x0, y0, x1, y1)


@numba.njit(cache=True)
def footprint_cost(costs: np.ndarray, res: float, ox: float, oy: float, x: float, y: float, th: float,
                   verts: np.ndarray) -> int:
    """Return ObstacleCostFunction::footprintCost at a pose: max(outline, centre) cost, negative = reject."""
    ny, nx = costs.shape
    cc, cr = world_to_map(x, y, ox, oy, res, nx, ny)
    if cc < 0:
        return -3
    flat = costs.ravel()
    c = np.cos(th)
    s = np.sin(th)
    n = verts.shape[0]
    best = 0
    # edges i -> i+1, then the closing edge last -> first, as CostmapModel::footprintCost
    lx = x + verts[n - 1, 0] * c - verts[n - 1, 1] * s
    ly = y + verts[n - 1, 0] * s + verts[n - 1, 1] * c
    lc, lr = world_to_map(lx, ly, ox, oy, res, nx, ny)
    if lc < 0:
        return -3
    px = x + verts[0, 0] * c - verts[0, 1] * s
    py = y + verts[0, 0] * s + verts[0, 1] * c
    pc, pr = world_to_map(px, py, ox, oy, res, nx, ny)
    if pc < 0:
        return -3
    fc, fr = pc, pr
    for i in range(n - 1):
        qx = x + verts[i + 1, 0] * c - verts[i + 1, 1] * s
        qy = y + verts[i + 1, 0] * s + verts[i + 1, 1] * c
        qc, qr = world_to_map(qx, qy, ox, oy, res, nx, ny)
        if qc < 0:
            return -3
        line = line_cost_flat(flat, nx, pc, pr, qc, qr)
        if line < 0:
            return line
        if line > best:
            best = line
        pc, pr = qc, qr
    line = line_cost_flat(flat, nx, lc, lr, fc, fr)
    if line < 0:
        return line
    if line > best:
        best = line
    centre = costs[cr, cc]
    return best if best > centre else centre


@numba.njit(cache=True)
def vertex_cost(costs: np.ndarray, res: float, ox: float, oy: float, x: float, y: float, th: float,
                verts: np.ndarray, out: np.ndarray) -> int:
    """Return max(vertex cells, centre cell) of a pose's footprint, negative where footprint_cost rejects for sure.

    The vertex cells and the centre cell are among the cells footprint_cost reads (every edge's line starts
    and ends on a vertex cell), computed with the same expressions, so this is a lower bound of its cost, and
    a vertex off the map or a lethal/unknown vertex cell means footprint_cost rejects the pose. The vertex
    cells go to ``out`` (K, 2: col, row) for :func:`outline_cost`.
    """
    return vertex_cost_at(costs, res, ox, oy, x, y, np.cos(th), np.sin(th), verts, out)


@numba.njit(cache=True)
def vertex_cost_at(costs: np.ndarray, res: float, ox: float, oy: float, x: float, y: float, c: float, s: float,
                   verts: np.ndarray, out: np.ndarray) -> int:
    """Return :func:`vertex_cost` of a pose given its heading's cosine ``c`` and sine ``s``.

    Why: the scorer has both from the rollout, which computed them for the same heading.
    """
    ny, nx = costs.shape
    cc, cr = world_to_map(x, y, ox, oy, res, nx, ny)
    if cc < 0:
        return -3
    best = 0
    for i in range(verts.shape[0]):
        qx = x + verts[i, 0] * c - verts[i, 1] * s
        qy = y + verts[i, 0] * s + verts[i, 1] * c
        qc, qr = world_to_map(qx, qy, ox, oy, res, nx, ny)
        if qc < 0:
            return -3
        out[i, 0] = qc
        out[i, 1] = qr
        v = costs[qr, qc]
        if v == NO_INFORMATION:
            return -2
        if v == LETHAL:
            return -1
        if v > best:
            best = v
    # the centre cell only raises the cost (footprint_cost does not reject on it)
    centre = costs[cr, cc]
    return best if best > centre else centre


@numba.njit(cache=True)
def outline_cost(costs: np.ndarray, vcells: np.ndarray, centre: int) -> int:
    """Return footprint_cost from a pose's vertex cells (all on the map) and its centre cell's cost.

    The lines of footprint_cost (edges i -> i+1, then the closing edge last -> first) between the cells
    :func:`vertex_cost` found, so the result is footprint_cost's without transforming the vertices again.
    """
    return outline_cost_flat(costs.ravel(), costs.shape[1], vcells, centre)


@numba.njit(cache=True)
def line_cost_flat(flat: np.ndarray, nx: int, x0: int, y0: int, x1: int, y1: int) -> int:
    """Return :func:`line_cost` on the costmap's flat cells (row-major, ``nx`` columns): the one line walk.

    Why flat: the outline pass is the cycle's hot loop; a flat index moved by one precomputed step per pixel
    (plus the minor step when Bresenham's sum overflows) replaces two coordinates and a 2-D index, and one test
    per cell where the cost does not rise replaces three (lethal and unknown are the two largest costs, above
    any best so far, since a line returns on them). The pixels are costmap_2d LineIterator's, in its order.
    """
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    sx = 1 if x1 >= x0 else -1
    sy = nx if y1 >= y0 else -nx
    if dx >= dy:
        major, minor, den, numadd = sx, sy, dx, dy
    else:
        major, minor, den, numadd = sy, sx, dy, dx
    num = den // 2
    idx = y0 * nx + x0
    best = 0
    for _ in range(den + 1):
        c = flat[idx]
        if c > best:
            if c == NO_INFORMATION:
                return -2
            if c == LETHAL:
                return -1
            best = c
        num += numadd
        if num >= den:
            num -= den
            idx += minor
        idx += major
    return best


@numba.njit(cache=True)
def outline_cost_flat(flat: np.ndarray, nx: int, vcells: np.ndarray, centre: int) -> int:
    """Return :func:`outline_cost` with the lines of :func:`line_cost_flat` (same edges, same order)."""
    n = vcells.shape[0]
    best = 0
    for i in range(n):
        j = i + 1 if i < n - 1 else 0
        line = line_cost_flat(flat, nx, vcells[i, 0], vcells[i, 1], vcells[j, 0], vcells[j, 1])
        if line < 0:
            return line
        if line > best:
            best = line
    return best if best > centre else centre


# ---------------------------------------------------------------------------------------------------------
# map grids (lazy BFS)


@numba.njit(cache=True)
def adjusted_plan(plan_xy: np.ndarray, res: float) -> np.ndarray:
    """Return MapGrid::adjustPlanResolution: points added so that consecutive ones are at most a cell apart."""
    n = plan_xy.shape[0]
    if n == 0:
        return np.zeros((0, 2), dtype=np.float64)
    total = 1
    for i in range(1, n):
        sq = (plan_xy[i, 0] - plan_xy[i - 1, 0]) ** 2 + (plan_xy[i, 1] - plan_xy[i - 1, 1]) ** 2
        total += (int(np.ceil(np.sqrt(sq) / res)) if sq > res * res else 1)
    out = np.empty((total, 2), dtype=np.float64)
    out[0, 0] = plan_xy[0, 0]
    out[0, 1] = plan_xy[0, 1]
    k = 1
    last_x = plan_xy[0, 0]
    last_y = plan_xy[0, 1]
    for i in range(1, n):
        lx = plan_xy[i, 0]
        ly = plan_xy[i, 1]
        sq = (lx - last_x) ** 2 + (ly - last_y) ** 2
        if sq > res * res:
            steps = int(np.ceil(np.sqrt(sq) / res))
            dx = (lx - last_x) / steps
            dy = (ly - last_y) / steps
            for j in range(1, steps):
                out[k, 0] = last_x + j * dx
                out[k, 1] = last_y + j * dy
                k += 1
        out[k, 0] = lx
        out[k, 1] = ly
        k += 1
        last_x = lx
        last_y = ly
    return out[:k]


@numba.njit(cache=True)
def new_map(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return an empty lazy map: distances (all unset), BFS queue, [head, tail, obstacle cells marked].

    The queue holds the queued cells from the front and the blocked cells the wave marked from the back (a
    cell is set once, so the two never meet), which is all :func:`clear_map` has to reset.
    """
    return np.full(size, UNSET, dtype=np.int32), np.empty(size, dtype=np.int32), np.zeros(3, dtype=np.int64)


@numba.njit(cache=True)
def clear_map(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, nx: int, ny: int) -> None:
    """Reset a lazy map to unset, touching only the cells its wave set (queued or marked as obstacles)."""
    size = nx * ny
    for i in range(ht[1]):
        dist[queue[i]] = UNSET
    for i in range(ht[2]):
        dist[queue[size - 1 - i]] = UNSET
    ht[0] = 0
    ht[1] = 0
    ht[2] = 0


@numba.njit(cache=True)
def _push_seed(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, idx: int) -> None:
    """Queue a target cell with distance 0."""
    dist[idx] = 0
    queue[ht[1]] = idx
    ht[1] += 1


@numba.njit(cache=True)
def seed_plan(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, costs: np.ndarray, res: float, ox: float,
              oy: float, plan: np.ndarray) -> int:
    """Seed the plan cells (MapGrid::setTargetCells) of an adjusted plan; return the number of distinct seeds."""
    ny, nx = costs.shape
    started = False
    count = 0
    for i in range(plan.shape[0]):
        col, row = world_to_map(plan[i, 0], plan[i, 1], ox, oy, res, nx, ny)
        if col >= 0 and costs[row, col] != NO_INFORMATION:
            idx = row * nx + col
            # ROS queues a repeated cell again; popping it twice changes nothing, and queueing it once keeps
            # the queue within one slot per cell
            if dist[idx] != 0:
                _push_seed(dist, queue, ht, idx)
                count += 1
            started = True
        elif started:
            break
    return count


@numba.njit(cache=True)
def local_goal_cell(costs: np.ndarray, res: float, ox: float, oy: float, plan: np.ndarray) -> int:
    """Return the flat index of MapGrid::setLocalGoal's cell (last plan cell before the first exit), -1 if none."""
    ny, nx = costs.shape
    goal = -1
    for i in range(plan.shape[0]):
        col, row = world_to_map(plan[i, 0], plan[i, 1], ox, oy, res, nx, ny)
        if col >= 0 and costs[row, col] != NO_INFORMATION:
            goal = row * nx + col
        elif goal >= 0:
            break
    return goal


@numba.njit(cache=True)
def seed_local_goal(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, goal: int) -> None:
    """Seed the local goal cell (nothing when there is none: every cell stays unreachable)."""
    if goal >= 0:
        _push_seed(dist, queue, ht, goal)


@numba.njit(cache=True)
def _blocked(c: int) -> bool:
    """Return whether a cost blocks the wave (lethal, inscribed, unknown)."""
    return c in (LETHAL, INSCRIBED, NO_INFORMATION)


@numba.njit(cache=True)
def settle(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int,
           idx: int) -> int:
    """Grow the wave until cell ``idx`` is touched or the wave ends; return its map value.

    The wave is MapGrid::computeTargetDistance: left, right, down, up; a blocked neighbour takes the obstacle
    value and stops there (and is noted at the back of the queue for :func:`clear_map`), a free one the
    current distance + 1.
    """
    size = nx * ny
    obstacle = size
    head = ht[0]
    tail = ht[1]
    back = size - 1 - ht[2]  # the next free slot at the back of the queue
    inv_nx = 1.0 / nx
    while dist[idx] == UNSET and head < tail:
        cur = queue[head]
        head += 1
        d = dist[cur] + 1
        # the column without an integer division (the wave's hot spot): the float quotient is off by at most one
        col = cur - int(cur * inv_nx) * nx
        if col < 0:
            col += nx
        elif col >= nx:
            col -= nx
        # left, right, down, up, written out (a loop over the four costs the wave about a tenth)
        if col > 0:
            nb = cur - 1
            if dist[nb] == UNSET:
                if _blocked(flat[nb]):
                    dist[nb] = obstacle
                    queue[back] = nb
                    back -= 1
                else:
                    dist[nb] = d
                    queue[tail] = nb
                    tail += 1
        if col < nx - 1:
            nb = cur + 1
            if dist[nb] == UNSET:
                if _blocked(flat[nb]):
                    dist[nb] = obstacle
                    queue[back] = nb
                    back -= 1
                else:
                    dist[nb] = d
                    queue[tail] = nb
                    tail += 1
        if cur >= nx:
            nb = cur - nx
            if dist[nb] == UNSET:
                if _blocked(flat[nb]):
                    dist[nb] = obstacle
                    queue[back] = nb
                    back -= 1
                else:
                    dist[nb] = d
                    queue[tail] = nb
                    tail += 1
        if cur + nx < size:
            nb = cur + nx
            if dist[nb] == UNSET:
                if _blocked(flat[nb]):
                    dist[nb] = obstacle
                    queue[back] = nb
                    back -= 1
                else:
                    dist[nb] = d
                    queue[tail] = nb
                    tail += 1
    ht[0] = head
    ht[1] = tail
    ht[2] = size - 1 - back
    if dist[idx] == UNSET:
        return size + 1
    return dist[idx]


@numba.njit(cache=True)
def map_value(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int,
              idx: int) -> int:
    """Return the map value of a cell; a blocked cell no wave can touch is unreachable without growing the wave."""
    v = dist[idx]
    if v != UNSET:
        return v
    if _blocked(flat[idx]):
        # only a queued neighbour (free, or a target cell) can touch it
        size = nx * ny
        col = idx % nx
        touchable = ((col > 0 and (not _blocked(flat[idx - 1]) or dist[idx - 1] == 0))
                     or (col < nx - 1 and (not _blocked(flat[idx + 1]) or dist[idx + 1] == 0))
                     or (idx >= nx and (not _blocked(flat[idx - nx]) or dist[idx - nx] == 0))
                     or (idx + nx < size and (not _blocked(flat[idx + nx]) or dist[idx + nx] == 0)))
        if not touchable:
            return size + 1
    return settle(dist, queue, ht, flat, nx, ny, idx)


@numba.njit(cache=True)
def free_link(flat: np.ndarray, nx: int, a: int, b: int) -> bool:
    """Return whether an L-shaped 4-connected walk of free cells joins cells a and b (either corner)."""
    ac = a % nx
    ar = a // nx
    bc = b % nx
    br = b // nx
    for corner in range(2):
        ok = True
        # corner 0: along the row of a, then the column of b; corner 1: the other way round
        c = ac
        r = ar
        for leg in range(2):
            horizontal = (leg == 0) == (corner == 0)
            if horizontal:
                step = 1 if bc > c else -1
                while c != bc:
                    c += step
                    if _blocked(flat[r * nx + c]):
                        ok = False
                        break
            else:
                step = 1 if br > r else -1
                while r != br:
                    r += step
                    if _blocked(flat[r * nx + c]):
                        ok = False
                        break
            if not ok:
                break
        if ok:
            return True
    return False


@numba.njit(cache=True)
def _monotone_path(flat: np.ndarray, nx: int, sc: int, sr: int, ec: int, er: int) -> bool:
    """Return whether a staircase of free cells leads from seed (sc, sr) to (ec, er), each step towards the end.

    Such a path has exactly the Manhattan length, so the wave's distance is the Manhattan distance. The seed
    itself may be blocked (target cells are expanded whatever their cost).
    """
    width = abs(ec - sc) + 1
    height = abs(er - sr) + 1
    dc = 1 if ec >= sc else -1
    dr = 1 if er >= sr else -1
    reach = np.zeros(width, dtype=np.bool_)
    for j in range(height):
        r = sr + j * dr
        base = r * nx
        any_row = False
        for i in range(width):
            if j == 0 and i == 0:
                reach[0] = True
                any_row = True
                continue
            c = sc + i * dc
            ok = (reach[i] or (i > 0 and reach[i - 1])) and not _blocked(flat[base + c])
            reach[i] = ok
            any_row = any_row or ok
        if not any_row:
            return False
    return reach[width - 1]


@numba.njit(cache=True)
def monotone_reach(flat: np.ndarray, nx: int, sc: int, sr: int, c_lo: int, c_hi: int, r_lo: int,
                   r_hi: int) -> np.ndarray:
    """Return :func:`_monotone_path` from seed (sc, sr) to every cell of the box [r_lo, r_hi] × [c_lo, c_hi] at once.

    The box holds the seed; ``out[row - r_lo, col - c_lo]``. Each quadrant about the seed is swept as
    :func:`_monotone_path` sweeps its rectangle (a cell is reached from the reached cell before it in its row
    or column, towards the seed), so every cell gets that function's answer; the seed's own row and column
    are swept by two quadrants, which agree (a cell there depends on that row or column alone).
    """
    out = np.zeros((r_hi - r_lo + 1, c_hi - c_lo + 1), dtype=np.bool_)
    reach = np.empty(c_hi - c_lo + 1, dtype=np.bool_)
    for dr in (-1, 1):
        height = (sr - r_lo if dr < 0 else r_hi - sr) + 1
        for dc in (-1, 1):
            width = (sc - c_lo if dc < 0 else c_hi - sc) + 1
            reach[:width] = False
            for j in range(height):
                r = sr + j * dr
                base = r * nx
                any_row = False
                for i in range(width):
                    c = sc + i * dc
                    if j == 0 and i == 0:
                        ok = True
                    else:
                        ok = (reach[i] or (i > 0 and reach[i - 1])) and not _blocked(flat[base + c])
                    reach[i] = ok
                    if ok:
                        out[r - r_lo, c - c_lo] = True
                        any_row = True
                if not any_row:
                    break  # no cell of a later row can be reached either
    return out


@numba.njit(cache=True)
def exact_value_reach(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int,
                      idx: int, sc: int, sr: int, reach: np.ndarray, r_lo: int, c_lo: int) -> int:
    """Return :func:`exact_value` for a map with one target (sc, sr), the staircase read from its reach table.

    ``reach`` is :func:`monotone_reach` from the target over a box with corner (r_lo, c_lo) holding ``idx``.
    """
    v = dist[idx]
    if v != UNSET:
        return v
    if _blocked(flat[idx]):
        return map_value(dist, queue, ht, flat, nx, ny, idx)
    col = idx % nx
    row = idx // nx
    if reach[row - r_lo, col - c_lo]:
        return abs(sc - col) + abs(sr - row)
    return settle(dist, queue, ht, flat, nx, ny, idx)


# a one-target search's state: [search number (0: not started), current estimate, cells on the three stacks,
# expansions, expansion budget, status (0 running, 1 exhausted, 2 over budget), heuristic box c_lo, c_hi, r_lo, r_hi]
SEARCH_STATE = 14


@numba.njit(cache=True)
def new_search(size: int) -> np.ndarray:
    """Return the workspace of :func:`search_value` on a map of ``size`` cells (int64, 4 × (size + 1)).

    Row 0: each cell's search stamp and distance (``search << 32 | distance << 1 | expanded``; a stamp of an
    older search reads as unvisited, so nothing is cleared between searches), then the last search's number;
    rows 1-3: the stacks of open cells by estimate modulo 3.
    """
    return np.zeros((4, size + 1), dtype=np.int64)


@numba.njit(cache=True)
def _box_h(col: int, row: int, state: np.ndarray) -> int:
    """Return the Manhattan distance from a cell to the search's heuristic box (0 inside)."""
    hx = state[10] - col if col < state[10] else (col - state[11] if col > state[11] else 0)
    hy = state[12] - row if row < state[12] else (row - state[13] if row > state[13] else 0)
    return hx + hy


@numba.njit(cache=True)
def query_box(queries: np.ndarray, alive: np.ndarray, nx: int) -> tuple[int, int, int, int]:
    """Return (c_lo, c_hi, r_lo, r_hi) of the alive query cells (an empty box, lo > hi, without any)."""
    c_lo = r_lo = 1 << 60
    c_hi = r_hi = -1
    for k in range(queries.shape[0]):
        q = queries[k]
        if alive[k] and q >= 0:
            c_lo = min(c_lo, q % nx)
            c_hi = max(c_hi, q % nx)
            r_lo = min(r_lo, q // nx)
            r_hi = max(r_hi, q // nx)
    return c_lo, c_hi, r_lo, r_hi


@numba.njit(cache=True)
def start_search(search: np.ndarray, state: np.ndarray, nx: int, target: int, queries: np.ndarray,
                 alive: np.ndarray, budget: int) -> None:
    """Start a one-target search from ``target`` towards the box of the alive ``queries`` (cells, -1 none).

    ``budget`` (expansions, at most cells / 4 so that the stacks fit: at most four pushes per expansion) ends
    the search (status 2); the caller falls back to the wave.
    """
    keys = search[0]
    size = search.shape[1] - 1
    epoch = keys[size] + 1
    if epoch >= 1 << 30:
        keys[:] = 0
        epoch = 1
    keys[size] = epoch
    state[:] = 0
    state[0] = epoch
    c_lo, c_hi, r_lo, r_hi = query_box(queries, alive, nx)
    if c_hi < 0:
        c_lo = c_hi = target % nx
        r_lo = r_hi = target // nx
    state[10] = c_lo
    state[11] = c_hi
    state[12] = r_lo
    state[13] = r_hi
    f = _box_h(target % nx, target // nx, state)
    state[1] = f
    keys[target] = epoch << 32
    search[1 + f % 3, 0] = target
    state[2 + f % 3] = 1
    state[6] = budget


@numba.njit(cache=True)
def search_value(search: np.ndarray, state: np.ndarray, flat: np.ndarray, nx: int, ny: int, idx: int) -> int:
    """Return the one-target wave's value of a free cell of the query box; -1 once the search is over budget.

    The wave's value of a free cell is its 4-connected distance from the target through free cells (the
    target is expanded whatever its cost), or ``unreachable`` (cells + 1) without such a path. The search is
    A* from the target with the Manhattan distance to the box of the cycle's query cells (consistent, so an
    expanded cell's distance is final and cells are expanded in order of distance plus estimate): it expands
    what the wave would only where that sum stays below the cells' distances, and resumes where it stopped
    for the next query. A step changes the estimate by -1, 0 or 1, so three stacks (by the sum modulo 3) hold
    the open cells.
    """
    size = nx * ny
    keys = search[0]
    epoch = state[0]
    tag = epoch << 32
    key = keys[idx]
    if key >> 32 == epoch and key & 1:
        return (key & 0xFFFFFFFF) >> 1
    if state[7] == 1:
        return size + 1
    if state[7] == 2:
        return -1
    # the current estimate f, its stack b = f mod 3 and the three stacks' sizes, in locals while the search runs
    f = state[1]
    b = f % 3
    n0 = state[2]
    n1 = state[3]
    n2 = state[4]
    expanded = state[5]
    budget = state[6]
    c_lo = state[10]
    c_hi = state[11]
    r_lo = state[12]
    r_hi = state[13]
    inv_nx = 1.0 / nx
    found = -1
    while found < 0:
        n = n0 if b == 0 else (n1 if b == 1 else n2)
        if n == 0:
            if n0 + n1 + n2 == 0:
                state[7] = 1
                found = size + 1
                break
            f += 1
            b = 0 if b == 2 else b + 1
            continue
        n -= 1
        if b == 0:
            n0 = n
        elif b == 1:
            n1 = n
        else:
            n2 = n
        c = search[1 + b, n]
        key = keys[c]
        if key & 1:
            continue  # expanded already (a stale entry of a cell that got nearer while open)
        keys[c] = key | 1
        expanded += 1
        if expanded > budget:
            state[7] = 2
            break
        gc = (key & 0xFFFFFFFF) >> 1
        d = gc + 1
        # the row without an integer division: the float quotient is off by at most one
        row = int(c * inv_nx)
        col = c - row * nx
        if col < 0:
            col += nx
            row -= 1
        elif col >= nx:
            col -= nx
            row += 1
        # the estimate's parts along the row and the column; a step changes one of them by -1, 0 or 1
        hx = c_lo - col if col < c_lo else (col - c_hi if col > c_hi else 0)
        hy = r_lo - row if row < r_lo else (row - r_hi if row > r_hi else 0)
        for k in range(4):
            if k == 0:
                if col == 0:
                    continue
                nb = c - 1
                h = hy + (c_lo - col + 1 if col - 1 < c_lo else (col - 1 - c_hi if col - 1 > c_hi else 0))
            elif k == 1:
                if col == nx - 1:
                    continue
                nb = c + 1
                h = hy + (c_lo - col - 1 if col + 1 < c_lo else (col + 1 - c_hi if col + 1 > c_hi else 0))
            elif k == 2:
                if row == 0:
                    continue
                nb = c - nx
                h = hx + (r_lo - row + 1 if row - 1 < r_lo else (row - 1 - r_hi if row - 1 > r_hi else 0))
            else:
                if row == ny - 1:
                    continue
                nb = c + nx
                h = hx + (r_lo - row - 1 if row + 1 < r_lo else (row + 1 - r_hi if row + 1 > r_hi else 0))
            if _blocked(flat[nb]):
                continue
            old = keys[nb]
            # a cell of this search: an expanded one is final, an open one only gets nearer
            if old >> 32 == epoch and (old & 1 or (old & 0xFFFFFFFF) >> 1 <= d):
                continue
            keys[nb] = tag | (d << 1)
            # its estimate is f, f + 1 or f + 2 (consistent): the stack that many after b
            bb = b + (d + h - f)
            if bb >= 3:
                bb -= 3
            if bb == 0:
                search[1, n0] = nb
                n0 += 1
            elif bb == 1:
                search[2, n1] = nb
                n1 += 1
            else:
                search[3, n2] = nb
                n2 += 1
        if c == idx:
            found = gc
    state[1] = f
    state[2] = n0
    state[3] = n1
    state[4] = n2
    state[5] = expanded
    return found


@numba.njit(cache=True)
def search_floor(search: np.ndarray, state: np.ndarray, nx: int, idx: int) -> int:
    """Return a lower bound of a cell's one-target map value from the search so far (0 before it starts).

    Every cell whose distance plus estimate is below the current estimate is expanded, so an unexpanded
    cell's distance is at least the current estimate minus its own; after an exhausted search it is
    unreachable or blocked (at least the obstacle value, cells).
    """
    epoch = state[0]
    if epoch == 0 or state[7] == 2:
        return 0
    key = search[0, idx]
    if key >> 32 == epoch and key & 1:
        return (key & 0xFFFFFFFF) >> 1
    if state[7] == 1:
        return search.shape[1] - 1
    return max(0, state[1] - _box_h(idx % nx, idx // nx, state))


@numba.njit(cache=True)
def exact_value(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int, idx: int,
                seed_cols: np.ndarray, seed_rows: np.ndarray) -> int:
    """Return a map value without the wave when a staircase of free cells joins the cell to a nearest target.

    The Manhattan distance to the nearest target bounds every 4-connected distance from below, and such a
    staircase attains it; otherwise (or for blocked cells) the value comes from the wave.
    """
    v = dist[idx]
    if v != UNSET:
        return v
    if _blocked(flat[idx]) or seed_cols.shape[0] == 0:
        return map_value(dist, queue, ht, flat, nx, ny, idx)
    col = idx % nx
    row = idx // nx
    best = 1 << 60
    for i in range(seed_cols.shape[0]):
        d = abs(seed_cols[i] - col) + abs(seed_rows[i] - row)
        if d < best:
            best = d
    tried = 0
    for i in range(seed_cols.shape[0]):
        if abs(seed_cols[i] - col) + abs(seed_rows[i] - row) == best:
            if _monotone_path(flat, nx, seed_cols[i], seed_rows[i], col, row):
                return best
            tried += 1
            if tried == 4:
                break
    return settle(dist, queue, ht, flat, nx, ny, idx)
