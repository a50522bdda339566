"""A plain-Python dwa_local_planner 1.16.7 cycle: the oracle of ``ctxnav.nav.dwa.scorer.dwa_cycle``.

Written straight from the ROS sources, with none of the kernel's shortcuts: the three MapGrid maps are
full BFS waves over the whole costmap (``map_grid.cpp``), every sample is generated in ROS's order
(``simple_trajectory_generator.cpp``, ``velocity_iterator.h``) and scored by the critics in ROS's order with
SimpleScoredSamplingPlanner's early stop (``simple_scored_sampling_planner.cpp``), the footprint is
rasterised edge by edge with LineIterator (``costmap_model.cpp``), and the first of the lowest totals wins.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

import numpy as np

LETHAL = 254
INSCRIBED = 253
NO_INFORMATION = 255
EPS = 1e-4


class Result(NamedTuple):
    """The reference's answer: whether a sample is valid, its (v, ω) and total cost (-1 when none)."""

    ok: bool
    v: float
    w: float
    cost: float


def velocity_samples(low: float, high: float, count: int) -> list[float]:
    """Return VelocityIterator's samples."""
    if low == high:
        return [low]
    count = max(2, count)
    step = (high - low) / max(1, count - 1)
    out = []
    nxt = low
    for _ in range(count - 1):
        current = nxt
        nxt += step
        out.append(current)
        if current < 0 < nxt:
            out.append(0.0)
    out.append(high)
    return out


def world_to_map(costs: np.ndarray, res: float, ox: float, oy: float, wx: float, wy: float) -> tuple[int, int] | None:
    """Return Costmap2D::worldToMap's (col, row), None off the map."""
    if wx < ox or wy < oy:
        return None
    col = int((wx - ox) / res)
    row = int((wy - oy) / res)
    if col < costs.shape[1] and row < costs.shape[0]:
        return col, row
    return None


def line_cells(x0: int, y0: int, x1: int, y1: int) -> list[tuple[int, int]]:
    """Return costmap_2d LineIterator's cells."""
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    xinc1 = xinc2 = 1 if x1 >= x0 else -1
    yinc1 = yinc2 = 1 if y1 >= y0 else -1
    if dx >= dy:
        xinc1, yinc2 = 0, 0
        den, num, numadd, numpixels = dx, dx // 2, dy, dx
    else:
        xinc2, yinc1 = 0, 0
        den, num, numadd, numpixels = dy, dy // 2, dx, dy
    x, y = x0, y0
    out = []
    for _ in range(numpixels + 1):
        out.append((x, y))
        num += numadd
        if num >= den:
            num -= den
            x += xinc1
            y += yinc1
        x += xinc2
        y += yinc2
    return out


def adjust_plan(plan: list[tuple[float, float]], res: float) -> list[tuple[float, float]]:
    """Return MapGrid::adjustPlanResolution."""
    if not plan:
        return []
    out = [plan[0]]
    last_x, last_y = plan[0]
    for lx, ly in plan[1:]:
        sq = (lx - last_x) ** 2 + (ly - last_y) ** 2
        if sq > res * res:
            steps = int(math.ceil(math.sqrt(sq) / res))
            dx, dy = (lx - last_x) / steps, (ly - last_y) / steps
            out.extend((last_x + j * dx, last_y + j * dy) for j in range(1, steps))
        out.append((lx, ly))
        last_x, last_y = lx, ly
    return out


def bfs_map(costs: np.ndarray, seeds: list[tuple[int, int]]) -> np.ndarray:
    """Return MapGrid's target distances [row, col] from seed cells (computeTargetDistance)."""
    ny, nx = costs.shape
    size = nx * ny
    dist = np.full((ny, nx), float(size + 1))
    mark = np.zeros((ny, nx), dtype=bool)
    queue: deque[tuple[int, int]] = deque()
    for col, row in seeds:
        dist[row, col] = 0.0
        mark[row, col] = True
        queue.append((col, row))
    while queue:
        col, row = queue.popleft()
        for nc, nr, ok in ((col - 1, row, col > 0), (col + 1, row, col < nx - 1), (col, row - 1, row > 0),
                           (col, row + 1, row < ny - 1)):
            if not ok or mark[nr, nc]:
                continue
            mark[nr, nc] = True
            if costs[nr, nc] in (LETHAL, INSCRIBED, NO_INFORMATION):
                dist[nr, nc] = float(size)
                continue
            dist[nr, nc] = min(dist[nr, nc], dist[row, col] + 1.0)
            queue.append((nc, nr))
    return dist


def _plan_seeds(costs, res, ox, oy, plan):
    """Return setTargetCells' seed cells."""
    seeds = []
    for px, py in plan:
        cell = world_to_map(costs, res, ox, oy, px, py)
        if cell is not None and costs[cell[1], cell[0]] != NO_INFORMATION:
            seeds.append(cell)
        elif seeds:
            break
    return seeds


def _local_goal(costs, res, ox, oy, plan):
    """Return setLocalGoal's seed cell list (one cell, or none)."""
    goal = None
    for px, py in plan:
        cell = world_to_map(costs, res, ox, oy, px, py)
        if cell is not None and costs[cell[1], cell[0]] != NO_INFORMATION:
            goal = cell
        elif goal is not None:
            break
    return [] if goal is None else [goal]


def reference_cycle(costs: np.ndarray, res: float, ox: float, oy: float, local_plan: np.ndarray, x: float, y: float,
                    yaw: float, v0: float, w0: float, config, footprint: np.ndarray,
                    flags: tuple[bool, bool, bool, bool] = (False, False, False, False)) -> Result:
    """Return DWAPlanner::findBestPath's choice for a transformed, pruned plan (``config`` a ``DWAParams``)."""
    cfg = config
    ny, nx = costs.shape
    size = nx * ny
    plan = [(float(p[0]), float(p[1])) for p in local_plan]
    fpd = cfg.forward_point_distance
    pdist = res * cfg.path_distance_bias
    gdist = res * cfg.goal_distance_bias
    gx, gy = plan[-1]
    align_scale = pdist if (x - gx) ** 2 + (y - gy) ** 2 > fpd * fpd else 0.0
    angle = math.atan2(gy - y, gx - x)
    front = [*plan[:-1], (gx + fpd * math.cos(angle), gy + fpd * math.sin(angle))]
    adjusted = adjust_plan(plan, res)
    path_map = bfs_map(costs, _plan_seeds(costs, res, ox, oy, adjusted))
    goal_map = bfs_map(costs, _local_goal(costs, res, ox, oy, adjusted))
    front_map = bfs_map(costs, _local_goal(costs, res, ox, oy, adjust_plan(front, res)))
    fp = [(float(a), float(b)) for a, b in footprint]

    def map_critic(points, grid, xshift, stop_on_failure):
        cost = 0.0
        for px, py, pth in points:
            if xshift:
                px, py = px + xshift * math.cos(pth), py + xshift * math.sin(pth)
            cell = world_to_map(costs, res, ox, oy, px, py)
            if cell is None:
                return -4.0
            d = grid[cell[1], cell[0]]
            if stop_on_failure:
                if d == size:
                    return -3.0
                if d == size + 1:
                    return -2.0
            cost = d
        return cost

    def footprint_cost(px, py, pth, v):
        scale = 1.0
        if cfg.apply_footprint_scaling and abs(v) > cfg.scaling_speed:
            scale = cfg.max_scaling_factor * (abs(v) - cfg.scaling_speed) / (cfg.max_vel_trans - cfg.scaling_speed) + 1
        c, s = math.cos(pth), math.sin(pth)
        world = [(px + scale * (a * c - b * s), py + scale * (a * s + b * c)) for a, b in fp]
        centre = world_to_map(costs, res, ox, oy, px, py)
        if centre is None:
            return -3.0
        best = 0.0
        edges = [(world[i], world[i + 1]) for i in range(len(world) - 1)] + [(world[-1], world[0])]
        for a, b in edges:
            ca = world_to_map(costs, res, ox, oy, *a)
            cb = world_to_map(costs, res, ox, oy, *b)
            if ca is None or cb is None:
                return -3.0
            line = 0.0
            for col, row in line_cells(ca[0], ca[1], cb[0], cb[1]):
                cost = costs[row, col]
                if cost == NO_INFORMATION:
                    return -2.0
                if cost == LETHAL:
                    return -1.0
                line = max(line, float(cost))
            best = max(best, line)
        return max(best, float(costs[centre[1], centre[0]]))

    def obstacle_critic(points, v):
        cost = 0.0
        for px, py, pth in points:
            f = footprint_cost(px, py, pth, v)
            if f < 0:
                return -6.0
            cost = max(cost, f)
        return cost

    def oscillation_critic(v, w):
        fpo, fno, rpo, rno = flags
        if (fpo and v < 0) or (fno and v > 0) or (rpo and w < 0) or (rno and w > 0):
            return -5.0
        return 0.0

    critics = [
        (1.0, lambda pts, v, w: oscillation_critic(v, w)),
        (cfg.occdist_scale, lambda pts, v, w: obstacle_critic(pts, v)),
        (gdist, lambda pts, v, w: map_critic(pts, front_map, fpd, False)),
        (align_scale, lambda pts, v, w: map_critic(pts, path_map, fpd, False)),
        (pdist, lambda pts, v, w: map_critic(pts, path_map, 0.0, True)),
        (gdist, lambda pts, v, w: map_critic(pts, goal_map, 0.0, True)),
        (cfg.twirling_scale, lambda pts, v, w: abs(w)),
    ]
    period = 1.0 / cfg.controller_frequency
    vs = velocity_samples(max(cfg.min_vel_x, v0 - cfg.acc_lim_x * period),
                          min(cfg.max_vel_x, v0 + cfg.acc_lim_x * period), cfg.vx_samples)
    ws = velocity_samples(max(-cfg.max_vel_theta, w0 - cfg.acc_lim_theta * period),
                          min(cfg.max_vel_theta, w0 + cfg.acc_lim_theta * period), cfg.vth_samples)
    best = Result(False, 0.0, 0.0, -1.0)
    for v in vs:
        for w in ws:
            vmag = abs(v)
            if (cfg.min_vel_trans >= 0 and vmag + EPS < cfg.min_vel_trans) and \
                    (cfg.min_vel_theta >= 0 and abs(w) + EPS < cfg.min_vel_theta):
                continue
            if cfg.max_vel_trans >= 0 and vmag - EPS > cfg.max_vel_trans:
                continue
            n = int(math.ceil(max(vmag * cfg.sim_time / cfg.sim_granularity,
                                  abs(w) * cfg.sim_time / cfg.angular_sim_granularity)))
            if n == 0:
                continue
            dt = cfg.sim_time / n
            pts = []
            px, py, pth = x, y, yaw
            for _ in range(n):
                pts.append((px, py, pth))
                px += v * math.cos(pth) * dt
                py += v * math.sin(pth) * dt
                pth += w * dt
            total = 0.0
            for scale, critic in critics:
                if scale == 0:
                    continue
                cost = critic(pts, v, w)
                if cost < 0:
                    total = cost
                    break
                if cost != 0:
                    cost *= scale
                total += cost
                if best.cost > 0 and total > best.cost:
                    break
            if total >= 0 and (best.cost < 0 or total < best.cost):
                best = Result(True, v, w, total)
    return best
