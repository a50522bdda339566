"""DWA cycle time on cluttered 5 × 5 m local costmaps, against a straightforward Python/numpy reference.

The reference (:func:`reference_cycle`) scores every sample in ROS's critic order without early
termination, rasterises footprints and grows the BFS maps in plain Python; the tests use it as the
oracle of :func:`ctxnav.nav.dwa.dwa_cycle_kernel` (same chosen command).
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from ctxnav.nav.costmap import INSCRIBED, LETHAL, Costmap2D
from ctxnav.nav.dwa import DWAConfig, DWAPlanner, footprint_scale
from ctxnav.nav.planner import GlobalPlan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose
from ctxnav.world.robot import RobotDescription, default_robot

CODE_OK = 0
CODE_NO_VALID = 1


class Scene(NamedTuple):
    """A local costmap around the robot, the whole-route plan and the robot state."""

    costmap: Costmap2D
    plan: GlobalPlan
    state: RobotState


def inflate(lethal: np.ndarray, res: float, inscribed_radius: float, inflation_radius: float,
            cost_scaling_factor: float = 10.0) -> np.ndarray:
    """Return costmap_2d inflation costs (uint8) around a boolean lethal mask."""
    d = ndimage.distance_transform_edt(~lethal) * res
    costs = np.where(d <= inflation_radius, 252.0 * np.exp(-cost_scaling_factor * (d - inscribed_radius)), 0.0)
    costs = np.minimum(costs, 252.0).astype(np.uint8)
    costs[d <= inscribed_radius] = INSCRIBED
    costs[lethal] = LETHAL
    return costs


def cluttered_scene(seed: int, *, size_m: float = 5.0, res: float = 0.05, corridor_width_m: float = 3.0,
                    crates: int = 7, inflation_radius: float = 0.2) -> Scene:
    """Return a corridor window with shelves, crates (0.3–0.6 m) off a gently curving plan, robot on the plan."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * math.pi)
    rx = float(rng.uniform(-0.5, 0.5))

    def plan_y(x: np.ndarray) -> np.ndarray:
        return 0.35 * np.sin(0.7 * x + phase)

    ry = float(plan_y(np.array([rx]))[0]) + float(rng.uniform(-0.05, 0.05))
    n = int(round(size_m / res))
    ox = math.floor((rx - 0.5 * size_m) / res) * res
    oy = math.floor((ry - 0.5 * size_m) / res) * res
    xs = ox + (np.arange(n) + 0.5) * res
    ys = oy + (np.arange(n) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    lethal = np.abs(gy) >= 0.5 * corridor_width_m
    placed = 0
    for _ in range(200):
        if placed == crates:
            break
        cx = rx + rng.uniform(-2.5, 2.5)
        cy = rng.uniform(-0.5 * corridor_width_m + 0.3, 0.5 * corridor_width_m - 0.3)
        size = rng.uniform(0.3, 0.6)
        if abs(cy - plan_y(np.array([cx]))[0]) < 0.5 * size + 0.45 or math.hypot(cx - rx, cy - ry) < 0.9:
            continue
        if placed % 2 == 0:
            lethal |= (gx - cx) ** 2 + (gy - cy) ** 2 <= (0.5 * size) ** 2
        else:
            lethal |= (np.abs(gx - cx) <= 0.5 * size) & (np.abs(gy - cy) <= 0.5 * size)
        placed += 1
    costs = inflate(lethal, res, 0.2, inflation_radius)
    px = np.arange(-10.0, 15.0, 0.05)
    py = plan_y(px)
    yaw = np.arctan2(np.gradient(py), np.gradient(px))
    plan = GlobalPlan(np.column_stack([px, py, yaw]))
    heading = float(np.arctan(0.35 * 0.7 * math.cos(0.7 * rx + phase))) + float(rng.uniform(-0.2, 0.2))
    state = RobotState(Pose(rx, ry, heading), v=float(rng.uniform(0.3, 0.75)), w=float(rng.uniform(-0.3, 0.3)))
    return Scene(Costmap2D(costs, res, ox, oy), plan, state)


# ---------------------------------------------------------------------------------------------------------
# the straightforward reference


def _samples(low: float, high: float, count: int) -> list[float]:
    """Return ROS VelocityIterator samples."""
    if low == high:
        return [low]
    count = max(2, count)
    step = (high - low) / (count - 1)
    values = [low + j * step for j in range(count - 1)] + [high]
    out: list[float] = []
    for a, b in itertools.pairwise(values):
        out.append(a)
        if a < 0.0 < b:
            out.append(0.0)
    out.append(high)
    return out


def _to_cell(costs: np.ndarray, res: float, ox: float, oy: float, wx: float, wy: float) -> tuple[int, int] | None:
    """Return (col, row) or None off the map."""
    if wx < ox or wy < oy:
        return None
    fx, fy = (wx - ox) / res, (wy - oy) / res
    if fx >= costs.shape[1] or fy >= costs.shape[0]:
        return None
    return int(fx), int(fy)


def _bresenham(x0: int, y0: int, x1: int, y1: int) -> list[tuple[int, int]]:
    """Return the cells of the ROS LineIterator from (x0, y0) to (x1, y1)."""
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    sx = 1 if x1 >= x0 else -1
    sy = 1 if y1 >= y0 else -1
    cells = []
    x, y = x0, y0
    if dx >= dy:
        num = dx // 2
        for _ in range(dx + 1):
            cells.append((x, y))
            num += dy
            if num >= dx:
                num -= dx
                y += sy
            x += sx
    else:
        num = dy // 2
        for _ in range(dy + 1):
            cells.append((x, y))
            num += dx
            if num >= dy:
                num -= dy
                x += sx
            y += sy
    return cells


def _adjusted_plan(plan_xy: np.ndarray, res: float):
    """Yield plan points with points inserted so that consecutive ones are at most ``res`` apart."""
    lx, ly = float(plan_xy[0, 0]), float(plan_xy[0, 1])
    yield lx, ly
    for px, py in plan_xy[1:]:
        dist = math.hypot(px - lx, py - ly)
        if (px - lx) ** 2 + (py - ly) ** 2 > res * res:
            n = math.ceil(dist / res)
            for j in range(1, n):
                yield lx + j * ((px - lx) / n), ly + j * ((py - ly) / n)
        yield float(px), float(py)
        lx, ly = float(px), float(py)


def _bfs_map(costs: np.ndarray, sources: list[tuple[int, int]]) -> np.ndarray:
    """Return ROS MapGrid distances (cells) from the sources; blocked = size, unreached = size + 1."""
    rows, cols = costs.shape
    size = rows * cols
    dist = np.full((rows, cols), size + 1, dtype=np.int64)
    queue: deque[tuple[int, int]] = deque()
    for c, r in sources:
        if dist[r, c] == size + 1:
            dist[r, c] = 0
            queue.append((c, r))
    while queue:
        c, r = queue.popleft()
        for nc, nr in ((c - 1, r), (c + 1, r), (c, r - 1), (c, r + 1)):
            if 0 <= nc < cols and 0 <= nr < rows and dist[nr, nc] == size + 1:
                if costs[nr, nc] >= INSCRIBED:
                    dist[nr, nc] = size
                else:
                    dist[nr, nc] = dist[r, c] + 1
                    queue.append((nc, nr))
    return dist


def reference_cycle(costmap: Costmap2D, plan_xy: np.ndarray, state: RobotState, config: DWAConfig,
                    robot: RobotDescription | None = None, progress: int = 0,
                    flags: tuple[bool, bool, bool, bool] = (False, False, False, False),
                    braking: bool = False) -> tuple[int, float, float, float]:
    """Return (code, v, ω, cost) of one DWA cycle computed the straightforward way (ROS critic order).

    Total cost = ``occdist_scale·obstacle + (gdist·goal(nose) + pdist'·path(nose) + pdist·path(end) +
    gdist·goal(end) + twirling_scale·|ω| + clearance)`` with ``pdist' = 0`` within ``forward_point_distance``
    of the local goal (clearance: ``clearance_scale·(1 − d/clearance_distance)``, ``d`` the smallest distance of
    the end footprint's corners and edge midpoints to a lethal cell centre, capped); the first sample with the
    strictly lowest total wins.
    """
    robot = robot or default_robot()
    costs = costmap.costs
    res, ox, oy = costmap.resolution, costmap.origin_x, costmap.origin_y
    rows, cols = costs.shape
    size = rows * cols
    x0, y0, yaw0 = state.pose.x, state.pose.y, state.pose.yaw
    period = 1.0 / config.controller_frequency

    v_lo = max(config.min_vel_x, state.v - config.acc_lim_x * period)
    v_hi = min(config.max_vel_x, state.v + config.acc_lim_x * period)
    if v_lo > v_hi:
        v_lo = v_hi = config.max_vel_x if state.v > config.max_vel_x else config.min_vel_x
    w_lo = max(-config.max_vel_theta, state.w - config.acc_lim_theta * period)
    w_hi = min(config.max_vel_theta, state.w + config.acc_lim_theta * period)
    if w_lo > w_hi:
        w_lo = w_hi = config.max_vel_theta if state.w > config.max_vel_theta else -config.max_vel_theta

    def steps_of(v: float, w: float) -> int:
        return math.ceil(max(abs(v) * config.sim_time / config.sim_granularity,
                             abs(w) * config.sim_time / config.angular_sim_granularity))

    candidates = []
    for v in _samples(v_lo, v_hi, config.vx_samples):
        for w in _samples(w_lo, w_hi, config.vth_samples):
            if steps_of(v, w) == 0 or abs(v) - 1e-4 > config.max_vel_trans:
                continue
            slow = abs(v) + 1e-4 < config.min_vel_trans and abs(w) + 1e-4 < config.min_vel_theta
            candidates.append((v, w, slow))
    def nearness(v: float, w: float) -> float:  # how near the minimum speeds; only called for slow samples
        return max(abs(v) / config.min_vel_trans, abs(w) / config.min_vel_theta)

    fast = [c for c in candidates if not c[2]]
    if fast and any(abs(v) + 1e-4 >= config.min_vel_trans for v, _, _ in fast):
        candidates = fast
    elif fast and len(fast) < len(candidates):  # the only fast samples turn in place: slow ones that brake stay
        now = nearness(state.v, state.w)
        candidates = [c for c in candidates if not c[2] or nearness(c[0], c[1]) < now - 1e-3]
    elif candidates and config.min_vel_trans > 0.0 and config.min_vel_theta > 0.0:
        # a window of slow samples only: keep those that speed the robot up, or, while it brakes, slow it down
        now = nearness(state.v, state.w)
        if braking and now > 1e-3:
            candidates = [c for c in candidates if nearness(c[0], c[1]) < now - 1e-3]
        else:
            candidates = [c for c in candidates if nearness(c[0], c[1]) > now + 1e-3]

    # plan: prune to the first point within 1 m, crop to the map after resolution adjustment
    d2 = (plan_xy[progress:, 0] - x0) ** 2 + (plan_xy[progress:, 1] - y0) ** 2
    close = np.flatnonzero(d2 < 1.0)
    start = progress + int(close[0] if close.size else np.argmin(d2))
    plan_cells: list[tuple[int, int]] = []
    points: list[tuple[float, float]] = []
    for px, py in _adjusted_plan(plan_xy[start:], res):
        cell = _to_cell(costs, res, ox, oy, px, py)
        if cell is not None and costs[cell[1], cell[0]] != 255:
            plan_cells.append(cell)
            points.append((px, py))
        elif plan_cells:
            break
    if not plan_cells:
        return CODE_NO_VALID, 0.0, 0.0, math.inf
    # local goal: the last cropped point the BFS can enter, else the last one
    enterable = [i for i, (c, r) in enumerate(plan_cells) if costs[r, c] < INSCRIBED]
    goal_index = enterable[-1] if enterable else len(plan_cells) - 1
    goal_point = points[goal_index]
    path_map = _bfs_map(costs, plan_cells)
    goal_map = _bfs_map(costs, [plan_cells[goal_index]])
    pdist = res * config.path_distance_bias
    gdist = res * config.goal_distance_bias
    near_goal = (goal_point[0] - x0) ** 2 + (goal_point[1] - y0) ** 2 <= config.forward_point_distance ** 2
    p_nose_scale = 0.0 if near_goal else pdist
    half_l = 0.5 * robot.polygon.length_m + config.footprint_padding
    half_w = 0.5 * robot.polygon.width_m + config.footprint_padding
    line_memo: dict[tuple[int, int, int, int], int] = {}
    lethal_rows, lethal_cols = np.nonzero(costs == LETHAL)
    lethal_x = ox + (lethal_cols + 0.5) * res
    lethal_y = oy + (lethal_rows + 0.5) * res

    def clearance_cost(x: float, y: float, yaw: float, scale: float) -> float:
        cap = config.clearance_distance
        lx, ly = half_l * scale, half_w * scale
        c, s = math.cos(yaw), math.sin(yaw)
        d = cap
        for ax, ay in ((lx, ly), (0.0, ly), (-lx, ly), (-lx, 0.0), (-lx, -ly), (0.0, -ly), (lx, -ly), (lx, 0.0)):
            px, py = x + c * ax - s * ay, y + s * ax + c * ay
            sq = (lethal_x - px) ** 2 + (lethal_y - py) ** 2
            d = min(d, math.sqrt(min(float(sq.min()), cap * cap)) if sq.size else cap)
        return config.clearance_scale * (1.0 - d / cap)

    def contact_distance(x: float, y: float, yaw: float, scale: float, cap: float = 0.15) -> float:
        # signed distance of the nearest lethal cell centre to the footprint rectangle, capped
        lx, ly = half_l * scale, half_w * scale
        c, s = math.cos(yaw), math.sin(yaw)
        u = np.abs(c * (lethal_x - x) + s * (lethal_y - y))
        v = np.abs(-s * (lethal_x - x) + c * (lethal_y - y))
        inside = (u <= lx) & (v <= ly)
        d = np.where(inside, -np.minimum(lx - u, ly - v), np.hypot(np.maximum(u - lx, 0.0), np.maximum(v - ly, 0.0)))
        return min(float(d.min()), cap) if d.size else cap

    def footprint_cost(x: float, y: float, yaw: float, scale: float) -> int:
        centre = _to_cell(costs, res, ox, oy, x, y)
        if centre is None:
            return -1
        corners = _corners(x, y, yaw, half_l * scale, half_w * scale)
        cells = [_to_cell(costs, res, ox, oy, cx, cy) for cx, cy in corners]
        if any(c is None for c in cells):
            return -1
        worst = 0
        for a, b in zip(cells, cells[1:] + cells[:1], strict=True):
            key = (*a, *b)
            if key not in line_memo:
                line = [int(costs[r, c]) for c, r in _bresenham(*a, *b)]
                line_memo[key] = -1 if max(line) >= LETHAL else max(line)
            if line_memo[key] < 0:
                return -1
            worst = max(worst, line_memo[key])
        return max(worst, int(costs[centre[1], centre[0]]))

    best = (CODE_NO_VALID, 0.0, 0.0, math.inf)
    fwd_pos_only, fwd_neg_only, rot_pos_only, rot_neg_only = flags
    for v, w, _ in candidates:
        if (fwd_pos_only and v < 0) or (fwd_neg_only and v > 0) or (rot_pos_only and w < 0) or \
                (rot_neg_only and w > 0):
            continue
        n = steps_of(v, w)
        dt = config.sim_time / n
        scale = footprint_scale(v, config.scaling_speed, config.max_scaling_factor, config.max_vel_trans)
        x, y, worst, ok = x0, y0, 0, True
        # nearly stopped and every point so far on lethal cells, no nearer to a lethal cell centre than at start
        escaping = abs(state.v) <= config.trans_stopped_vel
        contact = math.inf
        for k in range(n):
            yaw = yaw0 + k * w * dt
            f = footprint_cost(x, y, yaw, scale)
            if f < 0 and escaping and k < n - 1:
                d = contact_distance(x, y, yaw, scale)
                if d < contact - 1e-3 and k > 0:
                    ok = False
                    break
                contact = d if k == 0 else max(contact, d)
                f = INSCRIBED
            elif f < 0:
                ok = False
                break
            else:
                escaping = False
                margin = config.contact_margin
                if margin > 0 and f >= INSCRIBED and k > 0:
                    d = contact_distance(x, y, yaw, scale, margin)
                    if d < margin and d < contact_distance(x0, y0, yaw0, scale, margin) - 1e-3:
                        ok = False
                        break
            worst = max(worst, f)
            if k < n - 1:
                x, y = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt
        if not ok:
            continue
        yaw_end = yaw0 + (n - 1) * w * dt
        end = _to_cell(costs, res, ox, oy, x, y)
        nose = _to_cell(costs, res, ox, oy, x + config.forward_point_distance * math.cos(yaw_end),
                        y + config.forward_point_distance * math.sin(yaw_end))
        if end is None or (nose is None and (gdist > 0 or p_nose_scale > 0)):
            continue
        nose = nose or (0, 0)
        if (pdist > 0 and path_map[end[1], end[0]] >= size) or (gdist > 0 and goal_map[end[1], end[0]] >= size):
            continue
        nose_x = x + config.forward_point_distance * math.cos(yaw_end)
        nose_y = y + config.forward_point_distance * math.sin(yaw_end)
        g_nose = _interpolated(goal_map, nose, nose_x, nose_y, res, ox, oy) if gdist > 0 else 0.0
        p_nose = _interpolated(path_map, nose, nose_x, nose_y, res, ox, oy) if p_nose_scale > 0 else 0.0
        p_end = _interpolated(path_map, end, x, y, res, ox, oy) if pdist > 0 else 0.0
        g_end = _interpolated(goal_map, end, x, y, res, ox, oy) if gdist > 0 else 0.0
        clear = clearance_cost(x, y, yaw_end, scale) if config.clearance_scale > 0 else 0.0
        total = config.occdist_scale * worst + (gdist * g_nose + p_nose_scale * p_nose + pdist * p_end
                                                + gdist * g_end + config.twirling_scale * abs(w) + clear)
        if total < best[3]:
            best = (CODE_OK, v, w, total)
    return best


def _interpolated(dist: np.ndarray, cell: tuple[int, int], wx: float, wy: float, res: float, ox: float,
                  oy: float) -> float:
    """Return the bilinear distance between the 4 cell centres around a point, the cell's own if one is not usable."""
    rows, cols = dist.shape
    fx, fy = (wx - ox) / res - 0.5, (wy - oy) / res - 0.5
    i0, j0 = math.floor(fx), math.floor(fy)
    if i0 < 0 or j0 < 0 or i0 + 1 >= cols or j0 + 1 >= rows:
        return float(dist[cell[1], cell[0]])
    quad = dist[j0:j0 + 2, i0:i0 + 2]
    if quad.max() >= rows * cols:
        return float(dist[cell[1], cell[0]])
    tx, ty = fx - math.floor(fx), fy - math.floor(fy)
    d00, d10, d01, d11 = (int(quad[0, 0]), int(quad[0, 1]), int(quad[1, 0]), int(quad[1, 1]))
    return (d00 * (1.0 - tx) + d10 * tx) * (1.0 - ty) + (d01 * (1.0 - tx) + d11 * tx) * ty


def _corners(x: float, y: float, yaw: float, half_l: float, half_w: float) -> list[tuple[float, float]]:
    """Return the footprint corners counter-clockwise from front-left."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * lx - s * ly, y + s * lx + c * ly)
            for lx, ly in ((half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w))]


# ---------------------------------------------------------------------------------------------------------


def _cycle_ms(planner: DWAPlanner, scenes: list[Scene], repeats: int) -> float:
    """Return the median cycle time in ms over the scenes, each cycle on a fresh plan."""
    from harness import median_seconds

    counter = iter(range(10**9))

    def one() -> None:
        scene = scenes[next(counter) % len(scenes)]
        planner.reset()
        planner.compute_velocity(scene.state, scene.plan, scene.costmap)

    return 1e3 * median_seconds(one, repeats=repeats, warmup=len(scenes))


def _reference_ms(config: DWAConfig, scenes: list[Scene], repeats: int) -> float:
    """Return the median reference cycle time in ms."""
    from harness import median_seconds

    counter = iter(range(10**9))

    def one() -> None:
        scene = scenes[next(counter) % len(scenes)]
        reference_cycle(scene.costmap, scene.plan.xy, scene.state, config)

    return 1e3 * median_seconds(one, repeats=repeats, warmup=1)


def run(quick: bool = False) -> list[dict]:
    """Measure DWA cycles (5 × 10 and 20 × 20 samples, sim_time 1.7 s) against the Python reference."""
    from harness import result

    scenes = [cluttered_scene(seed) for seed in range(16)]
    figures = []
    for name, vx, vth in (("dwa_cycle_5x10_ms", 5, 10), ("dwa_cycle_20x20_ms", 20, 20)):
        config = DWAConfig(max_vel_x=0.8, vx_samples=vx, vth_samples=vth, sim_time=1.7)
        planner = DWAPlanner(config)
        fast = _cycle_ms(planner, scenes, 200 if quick else 3000)
        base = _reference_ms(config, scenes, 3 if quick else (10 if vx * vth <= 50 else 4))
        figures.append(result(name, fast, "ms", baseline="python/numpy reference", baseline_value=round(base, 3),
                              ratio=round(base / fast, 1), scenes=len(scenes), samples=f"{vx}x{vth}",
                              sim_time_s=1.7, costmap="5x5 m @ 0.05 m"))
    return figures
