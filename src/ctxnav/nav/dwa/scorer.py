"""One DWA cycle: generate the samples, score them with the critics, keep the cheapest (SimpleScoredSamplingPlanner).

ROS scores the samples in order (v outer, ω inner) with the critics in order, skips critics of scale 0,
rejects on a negative critic, stops a sample once its partial sum exceeds the best so far, and keeps the
first of the lowest totals. :func:`dwa_cycle` picks exactly that sample with less work: it computes a lower
bound of every sample's total first (the obstacle critic's centre cells and the current pose's footprint,
where every rollout starts; the Manhattan distance to the BFS targets, which no 4-connected distance can
beat) and scores the samples exactly in order of increasing bound, stopping once no bound can beat the best
total; each exact total is summed in ROS's critic order, so ties and rounding are ROS's. The distance maps
grow only as far as the scored samples need (``critics.settle``); a goal or goal_front value that no free
staircase gives comes from one A* search per map and cycle (``critics.search_value``), and the waves and
searches grown so far raise the bounds of the samples not scored yet.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ctxnav.nav.dwa.critics import (
    SEARCH_STATE,
    UNSET,
    CriticParams,
    OscillationFlags,
    _blocked,
    _monotone_path,
    adjusted_plan,
    clear_map,
    exact_value,
    footprint_cost,
    footprint_scale,
    free_link,
    local_goal_cell,
    map_value,
    monotone_reach,
    oscillation_rejects,
    outline_cost_flat,
    query_box,
    search_floor,
    search_value,
    seed_local_goal,
    seed_plan,
    settle,
    start_search,
    vertex_cost_at,
    world_to_map,
)
from ctxnav.nav.dwa.generator import GeneratorParams, rollout_steps, sample_passes_filters, samples

__all__ = ["CODE_ALL_REJECTED", "CODE_NO_SAMPLES", "CODE_OK", "D_FILTERED", "D_OSCILLATION", "D_REJECTED",
           "D_SAMPLES", "D_SCORED", "N_DIAG", "dwa_cycle", "dwa_cycle_plain"]

CODE_OK = 0
CODE_NO_SAMPLES = 1  # the generator or the oscillation critic dropped every sample
CODE_ALL_REJECTED = 2  # a critic rejected every generated sample

D_SAMPLES, D_FILTERED, D_OSCILLATION, D_REJECTED, D_SCORED = range(5)
N_DIAG = 5
# relative slack of the lower-bound pruning, so that a bound summed in another order than the total never prunes
# a sample whose total ties the best
_SLACK = 1e-9
# staircase scans a one-target map answers one by one before it builds its reach table over every alive
# sample's cell: a cycle that scores a few samples pays what it did, one that scores many reads the table
_SCANS_BEFORE_TABLE = 3
# expansions of a cycle's one-target search before the wave takes over (the waves it replaces settle 17-37k cells)
_SEARCH_BUDGET = 40000


@numba.njit(cache=True)
def _manhattan_min(col: int, row: int, seed_cols: np.ndarray, seed_rows: np.ndarray) -> float:
    """Return the smallest Manhattan distance (cells) from a cell to the seeds: a lower bound of the BFS value."""
    best = 1 << 60
    for i in range(seed_cols.shape[0]):
        d = abs(seed_cols[i] - col) + abs(seed_rows[i] - row)
        if d < best:
            best = d
    return float(best)


@numba.njit(cache=True)
def _manhattan_min_sorted(col: int, row: int, cols: np.ndarray, rows: np.ndarray) -> float:
    """Return :func:`_manhattan_min` from seeds sorted by column, looking only at columns that can still win.

    From the query's column outwards on both sides; a seed whose column alone is as far as the best so far
    cannot beat it, nor can any seed beyond it.
    """
    n = cols.shape[0]
    best = 1 << 60
    j = np.searchsorted(cols, col)
    i = j
    while i < n and cols[i] - col < best:
        d = cols[i] - col + abs(rows[i] - row)
        if d < best:
            best = d
        i += 1
    i = j - 1
    while i >= 0 and col - cols[i] < best:
        d = col - cols[i] + abs(rows[i] - row)
        if d < best:
            best = d
        i -= 1
    return float(best)


@numba.njit(cache=True)
def _one_target_value(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int,
                      idx: int, tcols: np.ndarray, trows: np.ndarray, queries: np.ndarray, alive: np.ndarray,
                      reach: np.ndarray, box: np.ndarray, state: np.ndarray,
                      search: np.ndarray) -> tuple[int, np.ndarray]:
    """Return (exact_value of a cell, the reach table) for the goal or goal_front map (at most one target).

    The first few cells that need a staircase scan get one each; then one table from the target over the
    box of every alive sample's query cell (``queries``) answers the rest (the same answers, one scan). A free
    cell without a staircase gets its value from :func:`_far_value` (``state``: its search). ``box`` holds
    [row low, col low, scans so far]; an empty ``reach`` is not built yet.
    """
    if tcols.shape[0] != 1 or dist[idx] != UNSET or _blocked(flat[idx]):
        return exact_value(dist, queue, ht, flat, nx, ny, idx, tcols, trows), reach
    sc = tcols[0]
    sr = trows[0]
    if state[0] != 0:
        # a staircase failed this cycle: the search, already drawn to the query cells, answers the next ones for
        # a fraction of a scan over the rectangle between the target and the cell
        return _far_value(dist, queue, ht, flat, nx, ny, idx, sr * nx + sc, queries, alive, state, search), reach
    col = idx % nx
    row = idx // nx
    if box[2] < _SCANS_BEFORE_TABLE:
        box[2] += 1
        stair = _monotone_path(flat, nx, sc, sr, col, row)
    else:
        if reach.shape[0] == 0:
            c_lo, c_hi, r_lo, r_hi = query_box(queries, alive, nx)
            c_lo, c_hi, r_lo, r_hi = min(c_lo, sc), max(c_hi, sc), min(r_lo, sr), max(r_hi, sr)  # and the start
            reach = monotone_reach(flat, nx, sc, sr, c_lo, c_hi, r_lo, r_hi)
            box[0] = r_lo
            box[1] = c_lo
        stair = reach[row - box[0], col - box[1]]
    if stair:
        return abs(sc - col) + abs(sr - row), reach
    return _far_value(dist, queue, ht, flat, nx, ny, idx, sr * nx + sc, queries, alive, state, search), reach


@numba.njit(cache=True)
def _far_value(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int, idx: int,
               target: int, queries: np.ndarray, alive: np.ndarray, state: np.ndarray, search: np.ndarray) -> int:
    """Return the one-target map value of a free untouched cell that no staircase joins to the target.

    Why: when a shelf blocks the staircase at 0.01 m the wave has to settle every cell nearer than the cell
    (17-37k); the cycle's A* search towards the query cells (:func:`critics.search_value`, started here)
    finds the same distances looking at a fraction of them. Past its budget, the wave.
    """
    if state[0] == 0:
        start_search(search, state, nx, target, queries, alive, min(_SEARCH_BUDGET, (nx * ny) // 4))
    v = search_value(search, state, flat, nx, ny, idx)
    if v >= 0:
        return v
    return settle(dist, queue, ht, flat, nx, ny, idx)


@numba.njit(cache=True)
def _wave_floor(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, idx: int, manhattan: int) -> int:
    """Return a lower bound of a cell's map value from the wave's state without growing it.

    A touched cell's value is final; an untouched one lies beyond the wave's front (the BFS has touched every
    cell as near as the next cell it expands, whose neighbours are one farther), and never nearer than its
    Manhattan distance to the target.
    """
    v = dist[idx]
    if v != UNSET:
        return v
    if ht[0] < ht[1]:
        return max(manhattan, dist[queue[ht[0]]] + 1)
    return manhattan


@numba.njit(cache=True)
def _outline_point(j: int, n: int, hint: int) -> int:
    """Return the j-th rollout point the outline pass costs: 0, then ``hint`` (if > 0), then the rest from the end."""
    if j == 0:
        return 0
    if hint <= 0:
        return n - j
    if j == 1:
        return hint
    i = n - j + 1
    return i - 1 if i <= hint else i


@numba.njit(cache=True)
def _points_reachable(dist: np.ndarray, queue: np.ndarray, ht: np.ndarray, flat: np.ndarray, nx: int, ny: int,
                      cells: np.ndarray, n: int) -> bool:
    """Return whether no point of a trajectory is an obstacle or unreachable in a map (its end known reachable).

    Walks back from the end: a free point one free L-step away from a point known reachable is reachable too;
    any other point is read from the map.
    """
    obstacle = nx * ny
    known = cells[n - 1]
    for k in range(n - 2, -1, -1):
        c = cells[k]
        if c == known:
            continue
        if not _blocked(flat[c]) and not _blocked(flat[known]) and free_link(flat, nx, c, known):
            known = c
            continue
        if map_value(dist, queue, ht, flat, nx, ny, c) >= obstacle:
            return False
        known = c
    return True


@numba.njit(cache=True)
def heading_tables(yaw: float, sw: np.ndarray, steps: np.ndarray, alive: np.ndarray,
                   sim_time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (table row of each sample, cosines, sines) of the alive samples' rollout headings.

    A rollout's i-th heading is yaw plus i times its step ω·(sim_time / n), added one step at a time, so two
    samples with the same step (the same float: every v of one ω when ω sets n, every ω = 0 sample) have the
    same headings; they share a row, filled as far as the longest of them goes (point i: ``cos[row, i]``).
    """
    m = sw.shape[0]
    n_max = 1
    for k in range(m):
        if alive[k]:
            n_max = max(n_max, steps[k])
    head = np.full(m, -1, dtype=np.int64)
    row_step = np.empty(m)
    row_len = np.zeros(m, dtype=np.int64)
    n_rows = 0
    for k in range(m):
        if not alive[k]:
            continue
        dt = sim_time / steps[k]
        inc = sw[k] * dt
        r = 0
        # the same bits: a step of -0.0 keeps a heading of -0.0 where +0.0 would make it +0.0
        while r < n_rows and not (row_step[r] == inc and math.copysign(1.0, row_step[r]) == math.copysign(1.0, inc)):
            r += 1
        if r == n_rows:
            row_step[r] = inc
            n_rows += 1
        head[k] = r
        row_len[r] = max(row_len[r], steps[k])
    cos_t = np.empty((max(n_rows, 1), n_max))
    sin_t = np.empty((max(n_rows, 1), n_max))
    for r in range(n_rows):
        ct = yaw
        for i in range(row_len[r]):
            # libm per point, as the rollout computes them
            cos_t[r, i] = math.cos(ct)
            sin_t[r, i] = math.sin(ct)
            ct += row_step[r]
    return head, cos_t, sin_t


@numba.njit(cache=True)
def dwa_cycle(costs: np.ndarray, res: float, ox: float, oy: float, plan_xy: np.ndarray, x: float, y: float,
              yaw: float, v0: float, w0: float, gp: GeneratorParams, cp: CriticParams, flags: OscillationFlags,
              verts: np.ndarray, path_d: np.ndarray, path_q: np.ndarray, path_ht: np.ndarray, goal_d: np.ndarray,
              goal_q: np.ndarray, goal_ht: np.ndarray, front_d: np.ndarray, front_q: np.ndarray,
              front_ht: np.ndarray, goal_search: np.ndarray,
              front_search: np.ndarray) -> tuple[int, float, float, float, np.ndarray]:
    """Run one cycle of DWAPlanner::findBestPath; return (code, v, ω, total cost, diagnostics).

    ``costs`` is the local costmap (uint8 [row, col]); ``plan_xy`` the transformed, pruned plan (N ≥ 1, 2) in
    the costmap's frame; ``verts`` the footprint (K, 2) about base_link; the three map workspaces (distances,
    queue, [head, tail], each of cells × rows) are cleared here and left grown for the caller to reuse;
    ``goal_search`` and ``front_search`` are :func:`critics.new_search` workspaces (kept between cycles).
    """
    diag = np.zeros(N_DIAG, dtype=np.int64)
    ny, nx = costs.shape
    size = nx * ny
    obstacle = size
    flat = costs.ravel()
    fpd = cp.forward_point_distance
    occ = cp.occdist_scale
    pdist = cp.pdist
    gdist = cp.gdist
    twirl = cp.twirling_scale

    # --- maps (DWAPlanner::updatePlanAndLocalCosts, then the critics' prepare())
    gx = plan_xy[-1, 0]
    gy = plan_xy[-1, 1]
    align = pdist if (x - gx) ** 2 + (y - gy) ** 2 > fpd * fpd else 0.0
    front = plan_xy.copy()
    angle_to_goal = math.atan2(gy - y, gx - x)
    front[-1, 0] = gx + fpd * math.cos(angle_to_goal)
    front[-1, 1] = gy + fpd * math.sin(angle_to_goal)
    adjusted = adjusted_plan(plan_xy, res)
    clear_map(path_d, path_q, path_ht, nx, ny)
    clear_map(goal_d, goal_q, goal_ht, nx, ny)
    clear_map(front_d, front_q, front_ht, nx, ny)
    n_seeds = seed_plan(path_d, path_q, path_ht, costs, res, ox, oy, adjusted)
    seed_cols = np.empty(n_seeds, dtype=np.int64)
    seed_rows = np.empty(n_seeds, dtype=np.int64)
    for i in range(n_seeds):
        seed_cols[i] = path_q[i] % nx
        seed_rows[i] = path_q[i] // nx
    by_col = np.argsort(seed_cols, kind="mergesort")
    sorted_cols = seed_cols[by_col]
    sorted_rows = seed_rows[by_col]
    goal_cell = local_goal_cell(costs, res, ox, oy, adjusted)
    seed_local_goal(goal_d, goal_q, goal_ht, goal_cell)
    front_cell = local_goal_cell(costs, res, ox, oy, adjusted_plan(front, res))
    if front_cell >= 0 and front_cell == goal_cell:
        # the same single target on the same costmap: the goal_front map is the goal map (one wave for both;
        # at 0.01 m the forward point usually leaves the window where the plan does)
        front_d, front_q, front_ht = goal_d, goal_q, goal_ht
    else:
        seed_local_goal(front_d, front_q, front_ht, front_cell)
    n_goal = 1 if goal_cell >= 0 else 0
    goal_cols = np.full(n_goal, goal_cell % nx, dtype=np.int64)
    goal_rows = np.full(n_goal, goal_cell // nx, dtype=np.int64)
    n_front = 1 if front_cell >= 0 else 0
    front_cols = np.full(n_front, front_cell % nx, dtype=np.int64)
    front_rows = np.full(n_front, front_cell // nx, dtype=np.int64)

    # --- samples and rollouts (SimpleTrajectoryGenerator)
    sv, sw = samples(v0, w0, gp)
    m = sv.shape[0]
    diag[D_SAMPLES] = m
    steps = np.zeros(m, dtype=np.int64)
    alive = np.zeros(m, dtype=np.bool_)
    n_max = 1
    for k in range(m):
        if not sample_passes_filters(sv[k], sw[k], gp):
            diag[D_FILTERED] += 1
            continue
        if oscillation_rejects(sv[k], sw[k], flags):
            diag[D_OSCILLATION] += 1
            continue
        alive[k] = True
        steps[k] = rollout_steps(sv[k], sw[k], gp)
        n_max = max(n_max, steps[k])
    if not alive.any():
        return CODE_NO_SAMPLES, 0.0, 0.0, -1.0, diag
    px = np.empty((m, n_max))
    py = np.empty((m, n_max))
    cells = np.full((m, n_max), -1, dtype=np.int64)
    # each point's heading cosine and sine, for the step, the nose and the footprint's vertices (the same values)
    head, pcos, psin = heading_tables(yaw, sw, steps, alive, gp.sim_time)
    nose_cell = np.full(m, -1, dtype=np.int64)
    bound = np.full(m, np.inf)
    obs_lb = np.zeros(m)
    # the bound's map terms: path and alignment (scaled), the Manhattan distances to the goal and front targets
    lb_path = np.zeros(m)
    lb_nose = np.zeros(m)
    goal_man = np.zeros(m, dtype=np.int64)
    front_man = np.zeros(m, dtype=np.int64)
    check_map = occ != 0.0 or pdist != 0.0 or gdist != 0.0
    check_nose = gdist != 0.0 or align != 0.0
    # every rollout starts at the current pose, so its footprint cost (unscaled) is a point of every unscaled
    # sample's obstacle cost: a lower bound of them all (near shelves at 0.01 m it is INSCRIBED, which the
    # centre cells alone rarely show); computed once, only where the obstacle critic counts
    start_cost = footprint_cost(costs, res, ox, oy, x, y, yaw, verts) if occ != 0.0 else -100
    for k in range(m):
        if not alive[k]:
            continue
        n = steps[k]
        dt = gp.sim_time / n
        v = sv[k]
        w = sw[k]
        cx, cy = x, y
        hk = head[k]
        ok = True
        centre_max = 0
        for i in range(n):
            px[k, i] = cx
            py[k, i] = cy
            col, row = world_to_map(cx, cy, ox, oy, res, nx, ny)
            if col < 0:
                if check_map:
                    ok = False
                    break
            else:
                idx = row * nx + col
                cells[k, i] = idx
                c = flat[idx]
                if c > centre_max:
                    centre_max = c
                # path/goal (stop_on_failure): a blocked cell other than a target is an obstacle or unreachable
                if _blocked(c) and ((pdist != 0.0 and path_d[idx] != 0) or (gdist != 0.0 and goal_d[idx] != 0)):
                    ok = False
                    break
            cos_t = pcos[hk, i]
            sin_t = psin[hk, i]
            if check_nose:
                ncol, _ = world_to_map(cx + fpd * cos_t, cy + fpd * sin_t, ox, oy, res, nx, ny)
                if ncol < 0:
                    ok = False
                    break
            cx += v * cos_t * dt
            cy += v * sin_t * dt
        if not ok:
            alive[k] = False
            diag[D_REJECTED] += 1
            continue
        # lower bound of the total
        lb_obs = centre_max
        if occ != 0.0 and not (cp.apply_footprint_scaling and footprint_scale(v, cp) != 1.0):
            if start_cost < 0:
                # the obstacle critic rejects the first point of this sample whatever comes before it
                alive[k] = False
                diag[D_REJECTED] += 1
                continue
            lb_obs = max(lb_obs, start_cost)
        obs_lb[k] = lb_obs
        lb = occ * lb_obs + twirl * abs(w)
        e = cells[k, n - 1]
        if e >= 0:
            ecol = e % nx
            erow = e // nx
            if pdist != 0.0:
                lb_path[k] = pdist * _manhattan_min_sorted(ecol, erow, sorted_cols, sorted_rows)
                lb += lb_path[k]
            if gdist != 0.0 and goal_cell >= 0:
                goal_man[k] = abs(goal_cell % nx - ecol) + abs(goal_cell // nx - erow)
                lb += gdist * float(goal_man[k])
        if check_nose:
            ncol, nrow = world_to_map(px[k, n - 1] + fpd * pcos[hk, n - 1], py[k, n - 1] + fpd * psin[hk, n - 1],
                                      ox, oy, res, nx, ny)
            nose_cell[k] = nrow * nx + ncol
            if align != 0.0:
                lb_nose[k] = align * _manhattan_min_sorted(ncol, nrow, sorted_cols, sorted_rows)
                lb += lb_nose[k]
            if gdist != 0.0 and front_cell >= 0:
                front_man[k] = abs(front_cell % nx - ncol) + abs(front_cell // nx - nrow)
                lb += gdist * float(front_man[k])
        bound[k] = lb

    # --- exact scores in order of increasing bound
    order = np.argsort(bound, kind="mergesort")
    vcells = np.empty((n_max, verts.shape[0], 2), dtype=np.int64)
    ends = np.empty(m, dtype=np.int64)
    for k in range(m):
        ends[k] = cells[k, steps[k] - 1] if alive[k] else -1
    goal_reach = np.zeros((0, 0), dtype=np.bool_)
    goal_box = np.zeros(3, dtype=np.int64)
    goal_state = np.zeros(SEARCH_STATE, dtype=np.int64)
    front_reach = np.zeros((0, 0), dtype=np.bool_)
    front_box = np.zeros(3, dtype=np.int64)
    front_state = np.zeros(SEARCH_STATE, dtype=np.int64)
    best = -1
    best_cost = np.inf
    # the rollout point whose outline last rejected a sample (0: none yet)
    reject_hint = 0
    for oi in range(m):
        k = order[oi]
        if not alive[k]:
            break  # dead samples sort last (bound inf)
        if best >= 0 and bound[k] > best_cost + _SLACK * (1.0 + best_cost):
            break
        n = steps[k]
        e = cells[k, n - 1]
        slack = _SLACK * (1.0 + best_cost)
        # the goal waves grown for the samples scored so far raise the bound of the others: a sample whose
        # goal or front cell the wave has not touched lies farther than the wave's front (no wave grows for it)
        fixed = occ * obs_lb[k] + twirl * abs(sw[k]) + lb_path[k] + lb_nose[k]
        goal_lb = 0
        front_lb = 0
        if gdist != 0.0 and goal_cell >= 0:
            goal_lb = max(_wave_floor(goal_d, goal_q, goal_ht, e, goal_man[k]),
                          search_floor(goal_search, goal_state, nx, e))
        if gdist != 0.0 and front_cell >= 0:
            front_lb = max(_wave_floor(front_d, front_q, front_ht, nose_cell[k], front_man[k]),
                           search_floor(front_search, front_state, nx, nose_cell[k]))
        if best >= 0 and fixed + gdist * float(goal_lb) + gdist * float(front_lb) > best_cost + slack:
            continue
        diag[D_SCORED] += 1
        if occ != 0.0 and 0 < reject_hint < n:
            # the point whose outline rejected the last rejected sample, before any map value: in a cycle beside
            # a shelf the obstacle critic rejects nearly every sample there, which discards it whatever the
            # other critics say (the same vertex and outline costs as the passes below)
            scale = footprint_scale(sv[k], cp) if cp.apply_footprint_scaling else 1.0
            fverts = verts * scale if scale != 1.0 else verts
            i = reject_hint
            f = vertex_cost_at(costs, res, ox, oy, px[k, i], py[k, i], pcos[head[k], i], psin[head[k], i], fverts,
                               vcells[i])
            if f >= 0:
                f = outline_cost_flat(flat, nx, vcells[i], flat[cells[k, i]])
            if f < 0:
                diag[D_REJECTED] += 1
                continue
        gf = 0.0
        al = 0.0
        pa = 0.0
        go = 0.0
        if gdist != 0.0:
            value, front_reach = _one_target_value(front_d, front_q, front_ht, flat, nx, ny, nose_cell[k], front_cols,
                                                   front_rows, nose_cell, alive, front_reach, front_box,
                                                   front_state, front_search)
            gf = float(value)
        if align != 0.0:
            al = float(exact_value(path_d, path_q, path_ht, flat, nx, ny, nose_cell[k], seed_cols, seed_rows))
        if pdist != 0.0:
            pa = float(exact_value(path_d, path_q, path_ht, flat, nx, ny, e, seed_cols, seed_rows))
            if pa >= obstacle:
                diag[D_REJECTED] += 1
                continue
        if best >= 0 and (gdist * gf + align * al + pdist * pa + gdist * float(goal_lb) + twirl * abs(sw[k])
                          + occ * obs_lb[k]) > best_cost + slack:
            continue
        if gdist != 0.0:
            value, goal_reach = _one_target_value(goal_d, goal_q, goal_ht, flat, nx, ny, e, goal_cols, goal_rows, ends,
                                                  alive, goal_reach, goal_box, goal_state, goal_search)
            go = float(value)
            if go >= obstacle:
                diag[D_REJECTED] += 1
                continue
        cheap = gdist * gf + align * al + pdist * pa + gdist * go + twirl * abs(sw[k])
        if best >= 0 and cheap + occ * obs_lb[k] > best_cost + _SLACK * (1.0 + best_cost):
            continue
        if pdist != 0.0 and not _points_reachable(path_d, path_q, path_ht, flat, nx, ny, cells[k], n):
            diag[D_REJECTED] += 1
            continue
        if gdist != 0.0 and not _points_reachable(goal_d, goal_q, goal_ht, flat, nx, ny, cells[k], n):
            diag[D_REJECTED] += 1
            continue
        obs = 0.0
        if occ != 0.0:
            scale = footprint_scale(sv[k], cp) if cp.apply_footprint_scaling else 1.0
            fverts = verts * scale if scale != 1.0 else verts
            worst = int(obs_lb[k])  # the centre cells and the start pose: part of the max either way
            rejected = False
            loses = False
            # first the vertex and centre cells of every point (a few reads per point): a lethal/unknown vertex
            # or one off the map rejects, and their max bounds the footprint cost from below, so most rejected
            # or losing samples are settled before any outline is rasterised
            for j in range(n):
                i = 0 if j == 0 else n - j
                f = vertex_cost_at(costs, res, ox, oy, px[k, i], py[k, i], pcos[head[k], i], psin[head[k], i], fverts,
                                   vcells[i])
                if f < 0:
                    rejected = True
                    break
                if f > worst:
                    worst = f
            if not rejected and best >= 0 and occ * worst + cheap > best_cost + _SLACK * (1.0 + best_cost):
                loses = True
            # every rollout starts at the current pose: its footprint is costed once, first; then the point
            # whose outline rejected the last rejected sample (neighbouring samples meet the same obstacle
            # after as many steps: beside a shelf at 0.01 m whole cycles are rejected there), then the others
            # from the end, where a trajectory usually meets what rejects it (the max and any rejection do
            # not depend on the order)
            hint = reject_hint if reject_hint < n else 0
            for j in range(n if not (rejected or loses) else 0):
                i = _outline_point(j, n, hint)
                # the start pose's cost is known; elsewhere footprint_cost from the vertex cells of the pass above
                f = start_cost if i == 0 and scale == 1.0 else outline_cost_flat(flat, nx, vcells[i], flat[cells[k, i]])
                if f < 0:
                    rejected = True
                    reject_hint = i
                    break
                if f > worst:
                    worst = f
                    if best >= 0 and occ * worst + cheap > best_cost + _SLACK * (1.0 + best_cost):
                        loses = True
                        break
            if rejected:
                diag[D_REJECTED] += 1
                continue
            if loses:
                continue
            obs = float(worst)
        # the total in ROS's critic order (obstacle, goal_front, alignment, path, goal, twirling)
        total = 0.0
        total += obs * occ
        total += gf * gdist
        total += al * align
        total += pa * pdist
        total += go * gdist
        total += abs(sw[k]) * twirl
        if best < 0 or total < best_cost or (total == best_cost and k < best):
            best = k
            best_cost = total
    if best < 0:
        return CODE_ALL_REJECTED, 0.0, 0.0, -1.0, diag
    return CODE_OK, sv[best], sw[best], best_cost, diag


@numba.njit(cache=True)
def dwa_cycle_plain(costs: np.ndarray, res: float, ox: float, oy: float, plan_xy: np.ndarray, x: float, y: float,
                    yaw: float, v0: float, w0: float, gp: tuple, cp: tuple, flags: tuple, verts: np.ndarray,
                    path_d: np.ndarray, path_q: np.ndarray, path_ht: np.ndarray, goal_d: np.ndarray,
                    goal_q: np.ndarray, goal_ht: np.ndarray, front_d: np.ndarray, front_q: np.ndarray,
                    front_ht: np.ndarray, goal_search: np.ndarray,
                    front_search: np.ndarray) -> tuple[int, float, float, float, np.ndarray]:
    """Run :func:`dwa_cycle` with its three parameter sets given as plain tuples (the named tuples' fields).

    Why: numba types a named-tuple argument field by field in Python on every call (~50-180 us for the three),
    a plain tuple in its compiled fast path; the named tuples are rebuilt here, so the kernel is the same.
    """
    return dwa_cycle(costs, res, ox, oy, plan_xy, x, y, yaw, v0, w0, GeneratorParams(*gp), CriticParams(*cp),
                     OscillationFlags(*flags), verts, path_d, path_q, path_ht, goal_d, goal_q, goal_ht, front_d,
                     front_q, front_ht, goal_search, front_search)
