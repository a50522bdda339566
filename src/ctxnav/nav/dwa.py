"""The DWA local planner (ROS dwa_local_planner + base_local_planner behaviour) on numba kernels.

One control cycle = one call of :func:`dwa_cycle_kernel`: dynamic window and samples, rollouts, plan
crop and 4-connected BFS distance maps (stopped as soon as every cell the critics will read is known),
then the obstacle critic with early termination in order of increasing partial cost. The chosen sample
is exactly the one a straightforward scoring of every sample picks (``benchmarks/bench_dwa.reference_cycle``,
the tests' oracle): the first, in ROS's sample order, of the valid trajectories with the lowest total cost.
:class:`DWAPlanner` lists where the critics deliberately differ from ROS.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan, PlannerStatus, VelocityCommand
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.world.geometry import wrap_angle
from ctxnav.world.robot import RobotDescription, default_robot

__all__ = ["DWAConfig", "DWAPlanner", "dwa_cycle_kernel", "dynamic_window", "footprint_scale",
           "rollout", "rollout_steps", "velocity_samples"]

# ROS SimpleTrajectoryGenerator tolerance on the speed filters
_EPS = 1e-4
# obstacle score of the points of a trajectory that leaves lethal cells the robot's footprint is already on
# (ROS rejects every trajectory then and leaves the robot stuck until a recovery moves it)
_ESCAPE_COST = 253
# an escaping trajectory may bring the outline no closer than this to a lethal cell centre than it started
_ESCAPE_SLACK = 1e-3
# in a window of slow samples only, a kept one must be nearer the minimum speeds than this, in their units
_SPEED_UP = 1e-3
# lethal cells farther than this from the footprint cannot be in contact with it
_CONTACT_REACH = 0.15
# ROS prune_plan drops plan points until the first one within 1 m of the robot
_PRUNE_DIST_SQ = 1.0

# layout of the float64 parameter vector handed to the kernel
(P_SIM_TIME, P_SIM_GRAN, P_ANG_GRAN, P_PATH_BIAS, P_GOAL_BIAS, P_OCC, P_TWIRL, P_FPD, P_SCALING_SPEED,
 P_MAX_SCALING, P_MAX_VEL_TRANS, P_MIN_VEL_TRANS, P_MIN_VEL_THETA, P_HALF_L, P_HALF_W, P_MIN_VEL_X,
 P_MAX_VEL_X, P_MAX_VEL_THETA, P_ACC_X, P_ACC_TH, P_SIM_PERIOD, P_VX_SAMPLES, P_VTH_SAMPLES,
 P_TRANS_STOPPED, P_CLEAR_SCALE, P_CLEAR_DIST, P_MARGIN) = range(27)
N_PARAMS = 27

# kernel result codes
CODE_OK = 0
CODE_NO_SAMPLES = 1  # every sample was filtered out before scoring (speed limits, oscillation)
CODE_ALL_REJECTED = 2  # every scored trajectory was rejected by a critic
CODE_NO_PLAN = 3  # no plan point lies inside the known part of the local costmap

# indices of the kernel's diagnostic counters
(D_SAMPLES, D_FILTERED, D_OSCILLATION, D_OBSTACLE, D_PATH, D_GOAL, D_SCANNED, D_PROGRESS) = range(8)
N_DIAG = 8


class DWAConfig(BaseModel):
    """DWA parameters with ROS dwa_local_planner names and defaults (SPEC §5 overrides where named).

    Velocities in m/s and rad/s, accelerations in m/s² and rad/s², times in s, distances in m.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    max_vel_x: float = 0.55
    min_vel_x: float = 0.0
    max_vel_trans: float = Field(1.0, gt=0.0)
    min_vel_trans: float = Field(0.1, ge=0.0)
    max_vel_theta: float = Field(1.0, gt=0.0)
    min_vel_theta: float = Field(0.4, ge=0.0)
    acc_lim_x: float = Field(1.0, gt=0.0)
    acc_lim_theta: float = Field(1.0, gt=0.0)
    sim_time: float = Field(1.7, gt=0.0)
    sim_granularity: float = Field(0.025, gt=0.0)
    angular_sim_granularity: float = Field(0.1, gt=0.0)
    vx_samples: int = Field(5, ge=1, le=1000)
    vth_samples: int = Field(10, ge=1, le=1000)
    path_distance_bias: float = Field(32.0, ge=0.0)
    goal_distance_bias: float = Field(24.0, ge=0.0)
    occdist_scale: float = Field(0.01, ge=0.0)
    twirling_scale: float = Field(0.0, ge=0.0)
    forward_point_distance: float = Field(0.325, ge=0.0)
    scaling_speed: float = Field(0.25, ge=0.0)
    max_scaling_factor: float = Field(0.2, ge=0.0)
    oscillation_reset_dist: float = Field(0.05, ge=0.0)
    oscillation_reset_angle: float = Field(0.2, ge=0.0)
    xy_goal_tolerance: float = Field(0.1, gt=0.0)
    yaw_goal_tolerance: float = Field(0.1, gt=0.0)
    trans_stopped_vel: float = Field(0.1, ge=0.0)
    theta_stopped_vel: float = Field(0.1, ge=0.0)
    controller_frequency: float = Field(20.0, gt=0.0)
    # costmap_2d's footprint_padding, added to the footprint's half sizes in the obstacle critic. Default 0:
    # measured over the 416-mission sweep, one cell of padding (0.05 m) cut the reach rate from 80 % to 49 %
    # (the padded outline sits on lethal cells next to every gap, so the escape rule fires far more often).
    footprint_padding: float = Field(0.0, ge=0.0)
    # clearance critic (not in ROS): ``clearance_scale·(1 − d/clearance_distance)`` for the end pose's outline
    # closer than ``clearance_distance`` to a lethal cell centre; 0 turns it off. Measured over the 416-mission
    # sweep (reached/collisions; 298/4 without): 1.5 & 0.4 m 317/5 (2 in the CI matrix); 1.5 & 0.25 m 330/5 but 5
    # in the CI matrix; 0.75: 309/4, 2: 307/3, 3: 316/6, 8: 267/22 (all at 0.25 m)
    clearance_scale: float = Field(1.5, ge=0.0)
    clearance_distance: float = Field(0.4, gt=0.0)
    # ctxnav (not in ROS): a lethal cell only says that an obstacle surface lies somewhere in it, up to half a
    # cell diagonal (0.035 m) nearer than its centre, so the outline test let the footprint graze obstacles.
    # Trajectories may not bring a lethal cell centre nearer than this to the outline (nor, when one already is,
    # nearer than at the start). Measured over the 416-mission sweep and 320 held-out corridor missions
    # (reached, collisions): 0 → 369/1 and 293/4; 0.025 → 388/0, 304/0; 0.035 → 398/1, 308/0;
    # 0.05 → 399/0, 316/0; 0.07 → 390/0, 311/0. Rasterised footprint_padding 0.05 instead halves the reach rate.
    contact_margin: float = Field(0.05, ge=0.0)

    @model_validator(mode="after")
    def _check_ordering(self) -> DWAConfig:
        """Reject limits that are not ordered."""
        pairs = (("min_vel_x", "max_vel_x"), ("min_vel_trans", "max_vel_trans"),
                 ("min_vel_theta", "max_vel_theta"))
        for low, high in pairs:
            if getattr(self, low) > getattr(self, high):
                raise ValueError(f"{low} ({getattr(self, low)}) must not exceed {high} ({getattr(self, high)})")
        return self

    def kernel_params(self, robot: RobotDescription) -> np.ndarray:
        """Return the float64 parameter vector of :func:`dwa_cycle_kernel` for a robot footprint."""
        p = np.zeros(N_PARAMS, dtype=np.float64)
        p[P_SIM_TIME] = self.sim_time
        p[P_SIM_GRAN] = self.sim_granularity
        p[P_ANG_GRAN] = self.angular_sim_granularity
        p[P_PATH_BIAS] = self.path_distance_bias
        p[P_GOAL_BIAS] = self.goal_distance_bias
        p[P_OCC] = self.occdist_scale
        p[P_TWIRL] = self.twirling_scale
        p[P_FPD] = self.forward_point_distance
        p[P_SCALING_SPEED] = self.scaling_speed
        p[P_MAX_SCALING] = self.max_scaling_factor
        p[P_MAX_VEL_TRANS] = self.max_vel_trans
        p[P_MIN_VEL_TRANS] = self.min_vel_trans
        p[P_MIN_VEL_THETA] = self.min_vel_theta
        p[P_HALF_L] = 0.5 * robot.polygon.length_m + self.footprint_padding
        p[P_HALF_W] = 0.5 * robot.polygon.width_m + self.footprint_padding
        p[P_MIN_VEL_X] = self.min_vel_x
        p[P_MAX_VEL_X] = self.max_vel_x
        p[P_MAX_VEL_THETA] = self.max_vel_theta
        p[P_ACC_X] = self.acc_lim_x
        p[P_ACC_TH] = self.acc_lim_theta
        p[P_SIM_PERIOD] = 1.0 / self.controller_frequency
        p[P_VX_SAMPLES] = self.vx_samples
        p[P_VTH_SAMPLES] = self.vth_samples
        p[P_TRANS_STOPPED] = self.trans_stopped_vel
        p[P_CLEAR_SCALE] = self.clearance_scale
        p[P_CLEAR_DIST] = self.clearance_distance
        p[P_MARGIN] = self.contact_margin
        return p


# ---------------------------------------------------------------------------------------------------------
# pure functions (compiled; also callable from Python)


@numba.njit(cache=True)
def footprint_scale(v: float, scaling_speed: float, max_scaling_factor: float, max_vel_trans: float) -> float:
    """Return the footprint scale factor of a trajectory at translational speed ``v`` (m/s).

    ``1 + max_scaling_factor·(|v| − scaling_speed)/(max_vel_trans − scaling_speed)`` above
    ``scaling_speed``, else 1; when ``scaling_speed >= max_vel_trans`` the footprint never grows.
    """
    speed = abs(v)
    span = max_vel_trans - scaling_speed
    if speed > scaling_speed and span > 0.0:
        return 1.0 + max_scaling_factor * (speed - scaling_speed) / span
    return 1.0


@numba.njit(cache=True)
def dynamic_window(v: float, w: float, params: np.ndarray) -> tuple[float, float, float, float]:
    """Return (v_min, v_max, w_min, w_max): the speeds reachable in one controller period, clipped to limits.

    When the current speed is outside the limits (e.g. just after a hot swap to a slower configuration)
    the window collapses onto the nearest limit.
    """
    dv = params[P_ACC_X] * params[P_SIM_PERIOD]
    dw = params[P_ACC_TH] * params[P_SIM_PERIOD]
    v_lo = max(params[P_MIN_VEL_X], v - dv)
    v_hi = min(params[P_MAX_VEL_X], v + dv)
    if v_lo > v_hi:
        v_lo = v_hi = params[P_MAX_VEL_X] if v > params[P_MAX_VEL_X] else params[P_MIN_VEL_X]
    w_lo = max(-params[P_MAX_VEL_THETA], w - dw)
    w_hi = min(params[P_MAX_VEL_THETA], w + dw)
    if w_lo > w_hi:
        w_lo = w_hi = params[P_MAX_VEL_THETA] if w > params[P_MAX_VEL_THETA] else -params[P_MAX_VEL_THETA]
    return v_lo, v_hi, w_lo, w_hi


@numba.njit(cache=True)
def velocity_samples(low: float, high: float, count: int) -> np.ndarray:
    """Return ROS VelocityIterator samples: ``max(2, count)`` evenly spaced incl. both ends, 0 added when crossed."""
    if low == high:
        out = np.empty(1, dtype=np.float64)
        out[0] = low
        return out
    count = max(2, count)
    step = (high - low) / (count - 1)
    out = np.empty(count + 1, dtype=np.float64)
    k = 0
    for j in range(count - 1):
        current = low + j * step
        nxt = low + (j + 1) * step if j + 1 < count - 1 else high
        out[k] = current
        k += 1
        if current < 0.0 < nxt:
            out[k] = 0.0
            k += 1
    out[k] = high
    k += 1
    return out[:k].copy()


@numba.njit(cache=True)
def rollout_steps(v: float, w: float, sim_time: float, sim_granularity: float,
                  angular_sim_granularity: float) -> int:
    """Return the number of rollout points ``ceil(max(|v|·T/sim_granularity, |ω|·T/angular_sim_granularity))``."""
    return int(math.ceil(max(abs(v) * sim_time / sim_granularity, abs(w) * sim_time / angular_sim_granularity)))


@numba.njit(cache=True)
def rollout(x: float, y: float, yaw: float, v: float, w: float, sim_time: float, sim_granularity: float,
            angular_sim_granularity: float) -> np.ndarray:
    """Return the rollout points (n, 3) [x, y, yaw] of a constant (v, ω) held for ``sim_time``.

    Point 0 is the current pose; each next point is one Euler step of ``sim_time / n`` (ROS keeps n points,
    so the last one is at ``(n − 1)/n · sim_time``). The heading uses the same rotation recurrence as the
    cycle kernel.
    """
    n = rollout_steps(v, w, sim_time, sim_granularity, angular_sim_granularity)
    out = np.empty((n, 3), dtype=np.float64)
    if n == 0:
        return out
    dt = sim_time / n
    c, s = math.cos(yaw), math.sin(yaw)
    cw, sw = math.cos(w * dt), math.sin(w * dt)
    for k in range(n):
        out[k, 0] = x
        out[k, 1] = y
        out[k, 2] = yaw + k * w * dt
        x += v * c * dt
        y += v * s * dt
        c, s = c * cw - s * sw, s * cw + c * sw
    return out


# ---------------------------------------------------------------------------------------------------------
# cycle kernel helpers


@numba.njit(cache=True)
def _cell(wx: float, wy: float, ox: float, oy: float, res: float, size_x: int, size_y: int) -> tuple[int, int]:
    """Return (col, row) of a world point, or (-1, -1) off the map (ROS worldToMap)."""
    if wx < ox or wy < oy:
        return -1, -1
    fx = (wx - ox) / res
    fy = (wy - oy) / res
    if fx >= size_x or fy >= size_y:
        return -1, -1
    return int(fx), int(fy)


@numba.njit(cache=True)
def _line_cost(costs: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> int:
    """Return the max cost along a Bresenham line (ROS LineIterator), -1 on a lethal or unknown cell."""
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    sx = 1 if x1 >= x0 else -1
    sy = 1 if y1 >= y0 else -1
    if dx >= dy:
        xinc1, xinc2, yinc1, yinc2 = 0, sx, sy, 0
        den, num, numadd, numpixels = dx, dx // 2, dy, dx
    else:
        xinc1, xinc2, yinc1, yinc2 = sx, 0, 0, sy
        den, num, numadd, numpixels = dy, dy // 2, dx, dy
    x, y = x0, y0
    best = 0
    for _ in range(numpixels + 1):
        c = costs[y, x]
        if c >= 254:
            return -1
        if c > best:
            best = c
        num += numadd
        if num >= den:
            num -= den
            x += xinc1
            y += yinc1
        x += xinc2
        y += yinc2
    return best


@numba.njit(cache=True)
def _box_is_free(sat: np.ndarray, c0: int, r0: int, c1: int, r1: int) -> bool:
    """Return whether the cell box spanned by two cells holds only free cells (summed-area table query)."""
    lo_c = min(c0, c1)
    hi_c = max(c0, c1)
    lo_r = min(r0, r1)
    hi_r = max(r0, r1)
    return sat[hi_r + 1, hi_c + 1] - sat[lo_r, hi_c + 1] - sat[hi_r + 1, lo_c] + sat[lo_r, lo_c] == 0


@numba.njit(cache=True)
def _outline_cost(costs: np.ndarray, sat: np.ndarray, c0: int, r0: int, c1: int, r1: int, c2: int, r2: int,
                  c3: int, r3: int) -> int:
    """Return the max cost over the four rasterised edges of a quadrilateral of cells, -1 on lethal/unknown."""
    # Bresenham cells stay inside the box of their end cells: free boxes need no rasterising
    if _box_is_free(sat, min(min(c0, c1), min(c2, c3)), min(min(r0, r1), min(r2, r3)),
                    max(max(c0, c1), max(c2, c3)), max(max(r0, r1), max(r2, r3))):
        return 0
    best = 0
    for a_c, a_r, b_c, b_r in ((c0, r0, c1, r1), (c1, r1, c2, r2), (c2, r2, c3, r3), (c3, r3, c0, r0)):
        if _box_is_free(sat, a_c, a_r, b_c, b_r):
            continue
        line = _line_cost(costs, a_c, a_r, b_c, b_r)
        if line < 0:
            return -1
        if line > best:
            best = line
    return best


@numba.njit(cache=True)
def _footprint_cost(costs: np.ndarray, sat: np.ndarray, res: float, ox: float, oy: float, x: float, y: float,
                    c: float, s: float, lx: float, ly: float) -> int:
    """Return the cost of the footprint outline at a pose (ROS footprintCost), -1 if it hits lethal/unknown/off-map."""
    size_y, size_x = costs.shape
    cc, cr = _cell(x, y, ox, oy, res, size_x, size_y)
    if cc < 0:
        return -1
    # corners counter-clockwise from front-left, as Footprint.corners
    c0, r0 = _cell(x + c * lx - s * ly, y + s * lx + c * ly, ox, oy, res, size_x, size_y)
    c1, r1 = _cell(x - c * lx - s * ly, y - s * lx + c * ly, ox, oy, res, size_x, size_y)
    c2, r2 = _cell(x - c * lx + s * ly, y - s * lx - c * ly, ox, oy, res, size_x, size_y)
    c3, r3 = _cell(x + c * lx + s * ly, y + s * lx - c * ly, ox, oy, res, size_x, size_y)
    if c0 < 0 or c1 < 0 or c2 < 0 or c3 < 0:
        return -1
    best = _outline_cost(costs, sat, c0, r0, c1, r1, c2, r2, c3, r3)
    if best < 0:
        return -1
    centre = costs[cr, cc]
    return best if best > centre else centre


@numba.njit(cache=True)
def _nearness(v: float, w: float, min_trans: float, min_theta: float) -> float:
    """Return how near a velocity is to the minimum speeds (≥ 1: not slow); both minimums must be > 0."""
    return max(abs(v) / min_trans, abs(w) / min_theta)


@numba.njit(cache=True)
def _breaks_margin(costs: np.ndarray, res: float, ox: float, oy: float, x: float, y: float, c: float, s: float,
                   x0: float, y0: float, c0: float, s0: float, lx: float, ly: float, margin: float,
                   start_contact: float) -> tuple[bool, float]:
    """Return whether a pose brings a lethal cell centre within ``margin`` and nearer than the start pose does.

    A lethal cell only says that the surface is somewhere in it, so its centre is kept ``margin`` off the
    outline; a robot already nearer may not get nearer. ``start_contact`` is the start pose's distance if
    known (``inf`` otherwise); the second value returned is it, computed when it was needed.
    """
    d = _contact_distance(costs, res, ox, oy, x, y, c, s, lx, ly, margin)
    if d >= margin:
        return False, start_contact
    if start_contact == math.inf:
        start_contact = _contact_distance(costs, res, ox, oy, x0, y0, c0, s0, lx, ly, margin)
    return d < start_contact - _ESCAPE_SLACK, start_contact


@numba.njit(cache=True)
def _obstacle_scan(costs: np.ndarray, sat: np.ndarray, res: float, ox: float, oy: float, x: float, y: float,
                   yaw: float, v: float, w: float, n: int, dt: float, lx: float, ly: float, occ: float,
                   cheap: float, best_cost: float, index: int, best_index: int,
                   probe: int, may_escape: bool, margin: float = 0.0) -> tuple[int, int, int]:
    """Return (status, max cost, index of the max point) of a rollout's footprints.

    Status 0 valid, 1 rejected (a footprint on lethal/unknown cells or off the map), 2 cannot beat the best
    (``occ·max + cheap`` already above ``best_cost``, or equal with a later sample index). When the current
    pose's footprint is already on lethal cells and ``may_escape`` (the robot is nearly stopped), the
    trajectory may still leave them: points up to the first free one score :data:`_ESCAPE_COST` as long as
    no lethal cell centre comes nearer to the outline than at the start (:func:`_contact_distance`, so that a
    turn cannot swing the footprint deeper into what the cells cannot resolve); a nearer contact, any later hit
    and a last point still on lethal cells reject.
    Otherwise point ``probe`` (if in range) is scored right after the current pose: where the best trajectory
    so far had its maximum, a similar one usually has its own, so losers stop after two points.
    With ``margin`` > 0 a point whose outline is near lethal cells (cost ≥ 253) is also rejected when a lethal
    cell centre lies closer than ``margin`` to the outline and closer than it is at the start.
    """
    c0, s0 = math.cos(yaw), math.sin(yaw)
    cw, sw = math.cos(w * dt), math.sin(w * dt)
    start_contact = math.inf  # computed when first needed
    worst = _footprint_cost(costs, sat, res, ox, oy, x, y, c0, s0, lx, ly)
    worst_k = 0
    escaping = worst < 0
    contact = 0.0
    if escaping:
        if n == 1 or not may_escape:
            return 1, 0, 0
        # the cells cannot tell how deep the outline is in the obstacle: an escape may only move it away
        contact = _contact_distance(costs, res, ox, oy, x, y, c0, s0, lx, ly)
        worst = _ESCAPE_COST
        probe = -1  # the scan must run in order to find where the trajectory leaves the lethal cells
    bound = occ * worst + cheap
    if bound > best_cost or (bound == best_cost and index > best_index):
        return 2, worst, worst_k
    # poses of the rollout, by the same recurrence the trajectory generator uses
    xs = np.empty(n)
    ys = np.empty(n)
    cs = np.empty(n)
    ss = np.empty(n)
    xs[0], ys[0], cs[0], ss[0] = x, y, c0, s0
    for k in range(1, n):
        xs[k] = xs[k - 1] + v * cs[k - 1] * dt
        ys[k] = ys[k - 1] + v * ss[k - 1] * dt
        cs[k] = cs[k - 1] * cw - ss[k - 1] * sw
        ss[k] = ss[k - 1] * cw + cs[k - 1] * sw
    first = 0 if 0 < probe < n else 1  # step 0 visits the probe point, later steps the rest in order
    for step in range(first, n):
        if step == 0:
            k = probe
        elif step == probe:
            continue
        else:
            k = step
        f = _footprint_cost(costs, sat, res, ox, oy, xs[k], ys[k], cs[k], ss[k], lx, ly)
        if f < 0:
            if escaping and k < n - 1:
                d = _contact_distance(costs, res, ox, oy, xs[k], ys[k], cs[k], ss[k], lx, ly)
                if d < contact - _ESCAPE_SLACK:
                    return 1, worst, k
                contact = max(contact, d)
                continue
            return 1, worst, k
        escaping = False
        if margin > 0.0 and f >= 253:
            near, start_contact = _breaks_margin(costs, res, ox, oy, xs[k], ys[k], cs[k], ss[k], x, y, c0, s0,
                                                 lx, ly, margin, start_contact)
            if near:
                return 1, worst, k
        if f > worst:
            worst = f
            worst_k = k
            bound = occ * worst + cheap
            if bound > best_cost or (bound == best_cost and index > best_index):
                return 2, worst, worst_k
    return 0, worst, worst_k


@numba.njit(cache=True)
def _contact_distance(costs: np.ndarray, res: float, ox: float, oy: float, x: float, y: float, c: float,
                      s: float, lx: float, ly: float, cap: float = _CONTACT_REACH) -> float:
    """Return the signed distance of the nearest lethal cell centre to the footprint rectangle (< 0 inside).

    Distances beyond ``cap`` are reported as ``cap``.
    """
    size_y, size_x = costs.shape
    ex = abs(c) * lx + abs(s) * ly + cap  # half extents of the rotated rectangle's bounding box, plus the cap
    ey = abs(s) * lx + abs(c) * ly + cap
    c_lo = max(int(math.floor((x - ex - ox) / res)), 0)
    c_hi = min(int(math.floor((x + ex - ox) / res)) + 1, size_x)
    r_lo = max(int(math.floor((y - ey - oy) / res)), 0)
    r_hi = min(int(math.floor((y + ey - oy) / res)) + 1, size_y)
    best = cap
    for r in range(r_lo, r_hi):
        dy = oy + (r + 0.5) * res - y
        for col in range(c_lo, c_hi):
            if costs[r, col] != 254:
                continue
            dx = ox + (col + 0.5) * res - x
            u = abs(c * dx + s * dy)
            v = abs(-s * dx + c * dy)
            inside = u <= lx and v <= ly
            d = -min(lx - u, ly - v) if inside else math.hypot(max(u - lx, 0.0), max(v - ly, 0.0))
            if d < best:
                best = d
    return best


@numba.njit(cache=True)
def _lethal_rows(costs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the lethal cells row by row (CSR): row start offsets and column indices."""
    size_y, size_x = costs.shape
    start = np.zeros(size_y + 1, dtype=np.int64)
    cols = np.empty(size_y * size_x, dtype=np.int64)
    n = 0
    for r in range(size_y):
        for col in range(size_x):
            if costs[r, col] == 254:
                cols[n] = col
                n += 1
        start[r + 1] = n
    return start, cols


@numba.njit(cache=True)
def _clearance_cost(start: np.ndarray, cols: np.ndarray, size_x: int, size_y: int, res: float, ox: float,
                    oy: float, x: float, y: float, c: float, s: float, lx: float, ly: float, cap: float) -> float:
    """Return ``1 − d/cap`` for the smallest lethal distance ``d`` of the footprint's corners and edge midpoints.

    The lethal cells come row by row from :func:`_lethal_rows`; only those in the window of rows and columns
    within ``cap`` of the eight points are visited.
    """
    pts = np.empty((8, 2), dtype=np.float64)
    corners = ((lx, ly), (0.0, ly), (-lx, ly), (-lx, 0.0), (-lx, -ly), (0.0, -ly), (lx, -ly), (lx, 0.0))
    for k, (ax, ay) in enumerate(corners):
        pts[k, 0] = x + c * ax - s * ay
        pts[k, 1] = y + s * ax + c * ay
    reach = int(math.ceil(cap / res)) + 1
    c_lo = max(int(math.floor((pts[:, 0].min() - ox) / res)) - reach, 0)
    c_hi = min(int(math.floor((pts[:, 0].max() - ox) / res)) + reach + 1, size_x)
    r_lo = max(int(math.floor((pts[:, 1].min() - oy) / res)) - reach, 0)
    r_hi = min(int(math.floor((pts[:, 1].max() - oy) / res)) + reach + 1, size_y)
    best = cap * cap
    for r in range(r_lo, r_hi):
        cy = oy + (r + 0.5) * res
        for i in range(start[r], start[r + 1]):
            col = cols[i]
            if col < c_lo:
                continue
            if col >= c_hi:
                break
            cx = ox + (col + 0.5) * res
            for k in range(8):
                d = (cx - pts[k, 0]) ** 2 + (cy - pts[k, 1]) ** 2
                if d < best:
                    best = d
    return 1.0 - math.sqrt(best) / cap


@numba.njit(cache=True)
def _prepare_grid(costs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the padded BFS-blocked mask (flat) and the summed-area table of non-free cells."""
    size_y, size_x = costs.shape
    wp = size_x + 2
    blocked = np.ones((size_y + 2) * wp, dtype=np.uint8)
    sat = np.zeros((size_y + 1, size_x + 1), dtype=np.int32)
    for r in range(size_y):
        run = 0
        base = (r + 1) * wp + 1
        for col in range(size_x):
            cost = costs[r, col]
            blocked[base + col] = 1 if cost >= 253 else 0
            if cost > 0:
                run += 1
            sat[r + 1, col + 1] = sat[r, col + 1] + run
    return blocked, sat


@numba.njit(cache=True)
def _new_distance_map(size_x: int, size_y: int, unreached: int) -> np.ndarray:
    """Return a flat padded distance map: inner cells unreached, border -1 (never visited)."""
    wp = size_x + 2
    hp = size_y + 2
    dist = np.full(hp * wp, unreached, dtype=np.int32)
    for col in range(wp):
        dist[col] = -1
        dist[(hp - 1) * wp + col] = -1
    for r in range(hp):
        dist[r * wp] = -1
        dist[r * wp + wp - 1] = -1
    return dist


@numba.njit(cache=True)
def _bfs(dist: np.ndarray, queue: np.ndarray, tail: int, blocked: np.ndarray, need: np.ndarray, bit: int,
         remaining: int, wp: int, unreached: int, obstacle: int) -> None:
    """Grow 4-connected BFS distances (+1 per cell) from the queued seeds until every needed cell is known."""
    head = 0
    while head < tail and remaining > 0:
        idx = queue[head]
        head += 1
        d = dist[idx] + 1
        for k in range(4):
            if k == 0:
                nb = idx - 1
            elif k == 1:
                nb = idx + 1
            elif k == 2:
                nb = idx - wp
            else:
                nb = idx + wp
            if dist[nb] == unreached:
                if blocked[nb]:
                    dist[nb] = obstacle
                else:
                    dist[nb] = d
                    queue[tail] = nb
                    tail += 1
                if need[nb] & bit:
                    remaining -= 1


@numba.njit(cache=True)
def _seed(dist: np.ndarray, queue: np.ndarray, tail: int, idx: int, need: np.ndarray, bit: int,
          remaining: int, unreached: int) -> tuple[int, int]:
    """Mark one BFS source cell; return the new queue tail and remaining count."""
    if dist[idx] == unreached:
        dist[idx] = 0
        queue[tail] = idx
        tail += 1
        if need[idx] & bit:
            remaining -= 1
    return tail, remaining


@numba.njit(cache=True)
def _corner_cell(fx: float, fy: float, wp: int, size_x: int, size_y: int) -> int:
    """Return the padded index of the lower-left of the 2 × 2 cell centres around a point, -1 at the map edge."""
    i0 = int(math.floor(fx))
    j0 = int(math.floor(fy))
    if i0 < 0 or j0 < 0 or i0 + 1 >= size_x or j0 + 1 >= size_y:
        return -1
    return (j0 + 1) * wp + i0 + 1


@numba.njit(cache=True)
def _read_distance(dist: np.ndarray, idx: int, fx: float, fy: float, wp: int, size_x: int, size_y: int,
                   obstacle: int) -> float:
    """Return a BFS distance (cells) at a point: bilinear between the 4 surrounding cell centres, else its cell's.

    The cell value (ROS) is used when a surrounding cell is blocked or unreached, or at the map edge.
    """
    base = _corner_cell(fx, fy, wp, size_x, size_y)
    if base < 0:
        return float(dist[idx])
    d00 = dist[base]
    d10 = dist[base + 1]
    d01 = dist[base + wp]
    d11 = dist[base + wp + 1]
    if max(max(d00, d10), max(d01, d11)) >= obstacle or min(min(d00, d10), min(d01, d11)) < 0:
        return float(dist[idx])
    tx = fx - math.floor(fx)
    ty = fy - math.floor(fy)
    return (d00 * (1.0 - tx) + d10 * tx) * (1.0 - ty) + (d01 * (1.0 - tx) + d11 * tx) * ty


@numba.njit(cache=True)
def _plan_start(plan_xy: np.ndarray, progress: int, x: float, y: float) -> int:
    """Return the first plan index from ``progress`` within 1 m of the robot, else the nearest one (ROS prune)."""
    n = plan_xy.shape[0]
    best = progress
    best_d = np.inf
    for i in range(progress, n):
        d = (plan_xy[i, 0] - x) ** 2 + (plan_xy[i, 1] - y) ** 2
        if d < _PRUNE_DIST_SQ:
            return i
        if d < best_d:
            best_d = d
            best = i
    return best


@numba.njit(cache=True)
def _crop_plan(plan_xy: np.ndarray, start: int, costs: np.ndarray, res: float, ox: float,
               oy: float) -> tuple[np.ndarray, int, float, float, int]:
    """Return the plan cells inside the local costmap (padded indices), their count, the local goal point and cell.

    Points are interpolated so that consecutive ones are at most one cell apart (ROS adjustPlanResolution);
    leading points outside the map are skipped, the first exit ends the crop; unknown cells do not count.
    The local goal is the last cropped point on a cell the BFS can enter (cost below inscribed), the last
    point if there is none; the returned goal cell is its index in the cell list.
    """
    size_y, size_x = costs.shape
    wp = size_x + 2
    n = plan_xy.shape[0]
    cap = 64
    cells = np.empty(cap, dtype=np.int64)
    count = 0
    started = False
    goal_x = np.nan
    goal_y = np.nan
    goal_i = -1
    free_x = np.nan
    free_y = np.nan
    last_x = plan_xy[start, 0]
    last_y = plan_xy[start, 1]
    i = start
    j = 0
    steps = 1
    dx = 0.0
    dy = 0.0
    while i < n:
        if j == 0:
            px = plan_xy[i, 0]
            py = plan_xy[i, 1]
            if i > start:
                sq = (px - last_x) ** 2 + (py - last_y) ** 2
                steps = int(math.ceil(math.sqrt(sq) / res)) if sq > res * res else 1
                dx = (px - last_x) / steps
                dy = (py - last_y) / steps
        if j < steps - 1:
            px = last_x + (j + 1) * dx
            py = last_y + (j + 1) * dy
            j += 1
        else:
            px = plan_xy[i, 0]
            py = plan_xy[i, 1]
            last_x = px
            last_y = py
            i += 1
            j = 0
        col, row = _cell(px, py, ox, oy, res, size_x, size_y)
        if col >= 0 and costs[row, col] != 255:
            if count == cap:
                cap *= 2
                grown = np.empty(cap, dtype=np.int64)
                grown[:count] = cells[:count]
                cells = grown
            cells[count] = (row + 1) * wp + col + 1
            if costs[row, col] < 253:
                goal_i = count
                free_x = px
                free_y = py
            count += 1
            started = True
            goal_x = px
            goal_y = py
        elif started:
            break
    if goal_i < 0:
        return cells, count, goal_x, goal_y, count - 1
    return cells, count, free_x, free_y, goal_i


@numba.njit(cache=True)
def dwa_cycle_kernel(costs: np.ndarray, res: float, ox: float, oy: float, plan_xy: np.ndarray, progress: int,
                     x: float, y: float, yaw: float, v0: float, w0: float, params: np.ndarray,
                     forward_pos_only: bool, forward_neg_only: bool, rot_pos_only: bool,
                     rot_neg_only: bool, braking: bool = False) -> tuple[int, float, float, float, np.ndarray]:
    """Run one DWA cycle; return (code, v, ω, total cost, diagnostics).

    Total = ``occdist_scale·obstacle + (gdist·goal(nose) + pdist'·path(nose) + pdist·path(end) +
    gdist·goal(end) + twirling_scale·|ω| + clearance)``, ``pdist = resolution·path_distance_bias``, ``gdist =
    resolution·goal_distance_bias``, ``pdist' = 0`` within ``forward_point_distance`` of the local goal;
    path/goal distances in cells, read bilinearly (:func:`_read_distance`); clearance of the end footprint
    from :func:`_clearance_cost` times ``clearance_scale``.

    ``costs`` is the local costmap (uint8 [row, col]); ``plan_xy`` the global plan (N, 2) in the world
    frame, searched from index ``progress``. ``braking`` says that the last command slowed a slow robot
    towards rest (see :meth:`DWAPlanner.compute_velocity`). Diagnostics hold the counters ``D_*``
    (``D_PROGRESS`` is the plan index used this cycle).
    """
    diag = np.zeros(N_DIAG, dtype=np.int64)
    size_y, size_x = costs.shape
    wp = size_x + 2
    unreached = size_x * size_y + 1
    obstacle = size_x * size_y
    sim_time = params[P_SIM_TIME]
    gran = params[P_SIM_GRAN]
    ang_gran = params[P_ANG_GRAN]
    pdist = res * params[P_PATH_BIAS]
    gdist = res * params[P_GOAL_BIAS]
    occ = params[P_OCC]
    twirl = params[P_TWIRL]
    fpd = params[P_FPD]
    min_trans = params[P_MIN_VEL_TRANS]
    min_theta = params[P_MIN_VEL_THETA]
    max_trans = params[P_MAX_VEL_TRANS]

    # --- samples (ROS order: v outer, ω inner) and the speed filters
    v_lo, v_hi, w_lo, w_hi = dynamic_window(v0, w0, params)
    vs = velocity_samples(v_lo, v_hi, int(params[P_VX_SAMPLES]))
    ws = velocity_samples(w_lo, w_hi, int(params[P_VTH_SAMPLES]))
    m = vs.shape[0] * ws.shape[0]
    diag[D_SAMPLES] = m
    sv = np.empty(m, dtype=np.float64)
    sw = np.empty(m, dtype=np.float64)
    alive = np.zeros(m, dtype=np.bool_)
    slow = np.zeros(m, dtype=np.bool_)
    any_fast_enough = False
    fast_translation = False
    k = 0
    for a in range(vs.shape[0]):
        for b in range(ws.shape[0]):
            sv[k] = vs[a]
            sw[k] = ws[b]
            vmag = abs(vs[a])
            n = rollout_steps(vs[a], ws[b], sim_time, gran, ang_gran)
            if n > 0 and vmag - _EPS <= max_trans:
                alive[k] = True
                slow[k] = vmag + _EPS < min_trans and abs(ws[b]) + _EPS < min_theta
                if not slow[k]:
                    any_fast_enough = True
                    if vmag + _EPS >= min_trans:
                        fast_translation = True
            k += 1
    # how near the robot is to the minimum speeds (≥ 1: not slow); only read for slow samples, and then both
    # minimums are > 0
    now = 0.0
    if min_trans > 0.0 and min_theta > 0.0:
        now = _nearness(v0, w0, min_trans, min_theta)
    for k in range(m):
        # deliberate: ROS drops the slow samples whenever the window holds a faster one, and with SPEC's
        # accelerations a robot at rest could then never start, nor one turning in place stop turning (no
        # translation reaches min_vel_trans within the window). An all-slow window keeps the samples that bring
        # the robot nearer the minimum speeds, or, while it brakes, nearer rest; a window whose only fast samples
        # turn in place also keeps the slow ones that brake. So the robot starts and stops, and cannot creep.
        if alive[k] and slow[k]:
            nearness = _nearness(sv[k], sw[k], min_trans, min_theta)
            if any_fast_enough:
                keep = not fast_translation and nearness < now - _SPEED_UP
            elif braking and now > _SPEED_UP:
                keep = nearness < now - _SPEED_UP
            else:
                keep = nearness > now + _SPEED_UP
            if not keep:
                alive[k] = False
        if not alive[k]:
            diag[D_FILTERED] += 1
            continue
        if (forward_pos_only and sv[k] < 0.0) or (forward_neg_only and sv[k] > 0.0) or \
                (rot_pos_only and sw[k] < 0.0) or (rot_neg_only and sw[k] > 0.0):
            alive[k] = False
            diag[D_OSCILLATION] += 1

    # --- plan crop, local goal
    start = _plan_start(plan_xy, progress, x, y)
    diag[D_PROGRESS] = start
    cells, n_cells, goal_x, goal_y, goal_cell = _crop_plan(plan_xy, start, costs, res, ox, oy)
    if n_cells == 0:
        return CODE_NO_PLAN, 0.0, 0.0, np.inf, diag
    align = (goal_x - x) ** 2 + (goal_y - y) ** 2 > fpd * fpd
    p_nose_scale = pdist if align else 0.0

    # --- rollout ends and noses: the cells the path/goal critics will read
    end_idx = np.full(m, -1, dtype=np.int64)
    nose_idx = np.full(m, -1, dtype=np.int64)
    # continuous cell coordinates (cell centres at integers) of the ends and noses, for the interpolated reads
    end_f = np.zeros((m, 2), dtype=np.float64)
    nose_f = np.zeros((m, 2), dtype=np.float64)
    steps = np.zeros(m, dtype=np.int64)
    clear = np.zeros(m, dtype=np.float64)
    clear_scale = params[P_CLEAR_SCALE]
    if clear_scale > 0.0:
        l_start, l_cols = _lethal_rows(costs)
    else:
        l_start = np.zeros(size_y + 1, dtype=np.int64)
        l_cols = np.zeros(0, dtype=np.int64)
    need = np.zeros((size_y + 2) * wp, dtype=np.uint8)
    need_path = 0
    need_goal = 0
    c0, s0 = math.cos(yaw), math.sin(yaw)
    for k in range(m):
        if not alive[k]:
            continue
        v = sv[k]
        w = sw[k]
        n = rollout_steps(v, w, sim_time, gran, ang_gran)
        steps[k] = n
        dt = sim_time / n
        px, py, c, s = x, y, c0, s0
        cw, swd = math.cos(w * dt), math.sin(w * dt)
        for _ in range(n - 1):
            px += v * c * dt
            py += v * s * dt
            c, s = c * cw - s * swd, s * cw + c * swd
        col, row = _cell(px, py, ox, oy, res, size_x, size_y)
        if col >= 0:
            end_idx[k] = (row + 1) * wp + col + 1
        end_f[k, 0] = (px - ox) / res - 0.5
        end_f[k, 1] = (py - oy) / res - 0.5
        col, row = _cell(px + fpd * c, py + fpd * s, ox, oy, res, size_x, size_y)
        if col >= 0:
            nose_idx[k] = (row + 1) * wp + col + 1
        nose_f[k, 0] = (px + fpd * c - ox) / res - 0.5
        nose_f[k, 1] = (py + fpd * s - oy) / res - 0.5
        if clear_scale > 0.0:
            grow = footprint_scale(v, params[P_SCALING_SPEED], params[P_MAX_SCALING], max_trans)
            clear[k] = clear_scale * _clearance_cost(
                l_start, l_cols, size_x, size_y, res, ox, oy, px, py, c, s, params[P_HALF_L] * grow,
                params[P_HALF_W] * grow, params[P_CLEAR_DIST])
        if (pdist > 0.0 or gdist > 0.0) and end_idx[k] < 0:
            alive[k] = False
            diag[D_PATH] += 1
            continue
        if (p_nose_scale > 0.0 or gdist > 0.0) and nose_idx[k] < 0:
            alive[k] = False
            diag[D_PATH] += 1
            continue
        for idx, fx, fy, want_path, want_goal in (
                (end_idx[k], end_f[k, 0], end_f[k, 1], pdist > 0.0, gdist > 0.0),
                (nose_idx[k], nose_f[k, 0], nose_f[k, 1], p_nose_scale > 0.0, gdist > 0.0)):
            base = _corner_cell(fx, fy, wp, size_x, size_y)
            for q in range(5):
                if q == 0:
                    cell = idx
                elif base < 0:
                    break
                else:
                    cell = base + (q - 1) % 2 + ((q - 1) // 2) * wp
                if want_path and not need[cell] & 1:
                    need[cell] |= 1
                    need_path += 1
                if want_goal and not need[cell] & 2:
                    need[cell] |= 2
                    need_goal += 1

    # --- distance maps: from the plan cells and from the local goal
    blocked, sat = _prepare_grid(costs)
    queue = np.empty((size_y + 2) * wp, dtype=np.int32)
    path_map = _new_distance_map(size_x, size_y, unreached)
    goal_map = _new_distance_map(size_x, size_y, unreached)
    if need_path > 0:
        tail = 0
        remaining = need_path
        for i in range(n_cells):
            tail, remaining = _seed(path_map, queue, tail, cells[i], need, 1, remaining, unreached)
        _bfs(path_map, queue, tail, blocked, need, 1, remaining, wp, unreached, obstacle)
    if need_goal > 0:
        tail, remaining = _seed(goal_map, queue, 0, cells[goal_cell], need, 2, need_goal, unreached)
        _bfs(goal_map, queue, tail, blocked, need, 2, remaining, wp, unreached, obstacle)

    # --- cheap critics (path/goal at the end and at the nose, twirling)
    cheap = np.full(m, np.inf, dtype=np.float64)
    for k in range(m):
        if not alive[k]:
            continue
        p_end = 0.0
        g_end = 0.0
        p_nose = 0.0
        g_nose = 0.0
        if pdist > 0.0:
            if path_map[end_idx[k]] >= obstacle:
                alive[k] = False
                diag[D_PATH] += 1
                continue
            p_end = _read_distance(path_map, end_idx[k], end_f[k, 0], end_f[k, 1], wp, size_x, size_y, obstacle)
        if gdist > 0.0:
            if goal_map[end_idx[k]] >= obstacle:
                alive[k] = False
                diag[D_GOAL] += 1
                continue
            g_end = _read_distance(goal_map, end_idx[k], end_f[k, 0], end_f[k, 1], wp, size_x, size_y, obstacle)
            g_nose = _read_distance(goal_map, nose_idx[k], nose_f[k, 0], nose_f[k, 1], wp, size_x, size_y,
                                    obstacle)
        if p_nose_scale > 0.0:
            p_nose = _read_distance(path_map, nose_idx[k], nose_f[k, 0], nose_f[k, 1], wp, size_x, size_y,
                                    obstacle)
        cheap[k] = (gdist * g_nose + p_nose_scale * p_nose + pdist * p_end + gdist * g_end
                    + twirl * abs(sw[k]) + clear[k])

    # --- obstacle critic in order of increasing partial cost, stopping once nothing can win
    order = np.argsort(cheap, kind="mergesort")
    # a moving robot whose footprint reaches lethal cells must stop, not drive on through them
    may_escape = abs(v0) <= params[P_TRANS_STOPPED]
    best = -1
    best_cost = np.inf
    lx_base = params[P_HALF_L]
    ly_base = params[P_HALF_W]
    probe_frac = -1.0
    for oi in range(m):
        k = order[oi]
        if not alive[k]:
            break  # dead samples sort last (cost inf)
        if best >= 0 and (cheap[k] > best_cost or (cheap[k] == best_cost and k > best)):
            if cheap[k] > best_cost:
                break
            continue
        scale = footprint_scale(sv[k], params[P_SCALING_SPEED], params[P_MAX_SCALING], max_trans)
        n = steps[k]
        diag[D_SCANNED] += 1
        probe = int(round(probe_frac * (n - 1)))
        status, worst, worst_k = _obstacle_scan(costs, sat, res, ox, oy, x, y, yaw, sv[k], sw[k], n,
                                                sim_time / n, lx_base * scale, ly_base * scale, occ, cheap[k],
                                                best_cost, k, best, probe, may_escape, params[P_MARGIN])
        if status == 1:
            diag[D_OBSTACLE] += 1
            continue
        if status == 2:
            continue
        total = occ * worst + cheap[k]
        if total < best_cost or (total == best_cost and k < best):
            best = k
            best_cost = total
            if worst > 0:
                probe_frac = worst_k / max(n - 1, 1)
    if best < 0:
        alive_any = diag[D_FILTERED] + diag[D_OSCILLATION] < m
        return (CODE_ALL_REJECTED if alive_any else CODE_NO_SAMPLES), 0.0, 0.0, np.inf, diag
    return CODE_OK, sv[best], sw[best], best_cost, diag


# ---------------------------------------------------------------------------------------------------------
# planner object


class DWAPlanner:
    """The DWA local planner behind the ``LocalPlanner`` contract (ROS dwa_local_planner behaviour).

    Where we deliberately differ from ROS:

    - Slow samples (below ``min_vel_trans`` and ``min_vel_theta`` at once) are dropped if the window holds
      a faster one that translates. ROS drops them always, so with ``acc_lim_x / controller_frequency <
      min_vel_trans`` (SPEC §5: 1.0 / 20 < 0.1) a robot at rest could never start, and one turning in place
      at ``min_vel_theta`` could never stop turning. With ``nearness = max(|v|/min_vel_trans,
      |ω|/min_vel_theta)`` (≥ 1: not slow) we keep, in a window of slow samples only, those that raise the
      robot's nearness, or, once it has begun to brake, those that lower it; in a window whose only fast
      samples turn in place, the slow ones that lower it. So the robot starts, and comes to rest, and cannot
      creep: keeping every slow sample let it creep beside an obstacle at 0.017 m/s, or turn at 0.05 rad/s,
      for 10–20 s, and forcing every slow window to speed up spun it in place for 25 s. Over 1,696 sweep
      missions (seeds 0–49) the reach rate went from 97.4 % to 97.8 % (no collision either way).
    - Slow samples that were dropped for faster ones are scored after all when every faster sample is
      rejected (a second kernel run without the slow filter): ROS stops the robot instead, and near an
      obstacle (the window holds 0.1 m/s, which hits it, beside slower samples that do not) the robot then
      alternated stop and creep commands and timed out in front of gaps.
    - Path and goal distances are read bilinearly between the four cell centres around the trajectory end
      and the nose (the cell's own value, as ROS, when one of them is blocked, unreached or off the map).
      ROS reads the cell: with SPEC §5's ±0.05 rad/s window and 1 s rollouts, samples that turn more or less
      land on the same cells, ties go to the first sample, and the robot turns too late to follow a plan
      round an obstacle (it brakes into the obstacle instead).
    - The local goal (goal-distance BFS source) is the last cropped plan point on a cell the BFS can enter:
      ROS takes the last point even inside an obstacle seen after the plan was made, and then every
      trajectory is rejected until the next replan.
    - A nearly stopped robot (``|v| <= trans_stopped_vel``) whose current footprint is on lethal cells
      (marked after it got there, or grazed between cells) may leave them: points up to the first free one
      score inscribed cost while the signed distance of the nearest lethal cell centre to the outline does not
      shrink (so a turn may swing the footprint off the contact, never over it), and a later hit, a nearer
      contact or a last point still on lethal cells rejects. ROS rejects every trajectory and leaves the robot
      to the recovery behaviours. A one-point rollout is still rejected, and so is everything while the robot
      moves faster. Measured over the 416-mission sweep: 336 reached and 1 collision, against 317 and 5 with
      straight escapes only (turning escapes without the contact rule: 332 and 5 in the CI matrix).
    - A trajectory may not bring a lethal cell centre nearer than ``contact_margin`` (0.05 m) to the footprint
      outline, nor, when one already is nearer, nearer than at the start: ROS's outline test only looks at
      the cells the outline crosses, and an obstacle surface can lie up to half a cell diagonal nearer than
      the centre of the lethal cell it marks, so the robot grazed box corners and cylinders.
    - A clearance critic (not in ROS) adds ``clearance_scale·(1 − d/clearance_distance)``, ``d`` the smallest
      distance of the end footprint's corners and edge midpoints to a lethal cell centre (capped at
      ``clearance_distance``). The local costmap's inflation radius equals the inscribed radius, so every
      cell near an obstacle costs 253 and ROS's obstacle critic has no gradient: the robot cut corners of
      boxes, ended with a corner on their inflation in front of gaps and stalled. Scored with the cheap
      critics (end pose only), so the early termination of the obstacle scan is unchanged. Raising
      ``occdist_scale`` instead (0.05) made it worse (252 of 416 reached, 31 collisions).
    - The footprint grows with speed as SPEC §4 says; ROS noetic computes the scale but never applies it.
    - The goal distance at the forward point is read from the same map as at the trajectory end (the
      local goal); ROS shifts the goal by ``forward_point_distance`` for that critic.
    - The obstacle critic runs even with ``occdist_scale`` 0 (ROS would then skip collision checks).
    - The plan is cropped to the local costmap (first exit ends it), not to a circle of half its size.
    - Scoring stops early once nothing can beat the best (critics evaluated cheapest first); the chosen
      sample is unchanged: the first in ROS's sample order among the lowest totals.
    - Stopping inside the xy tolerance decelerates without a collision check; the in-place rotation is
      checked against the obstacle critic only.
    - A speed outside the limits (after a hot swap) collapses the window onto the nearest limit.

    Defaults follow dwa_local_planner's DWAPlanner.cfg (``path_distance_bias`` 32, ``goal_distance_bias``
    24, ``occdist_scale`` 0.01): 0.6/0.8 are base_local_planner's TrajectoryPlanner scales, which multiply
    distances in cells, not ``resolution ×`` them; with them the obstacle term (0.01 · 253) outweighed 80
    cells of progress and the robot stopped short of every inflated cell. The packaged sim_time 1.0
    configurations use 48/16 instead (``configs/configurations.yaml`` gives the measurements): the goal
    critic cuts the plan's bends, and with a 0.55 m wide footprint that ends beside the obstacle the plan bends
    round. The sim_time 1.7 ones use 40/20: their rollout ends lie further ahead, and a stronger path
    critic then penalises speed in every bend and leaves the robot crawling.
    """

    name = "dwa"

    def __init__(self, config: DWAConfig, robot: RobotDescription | None = None) -> None:
        self.config = config
        self.robot = robot or default_robot()
        self._params = config.kernel_params(self.robot)
        # the same parameters without the slow-sample filter, for the retry when every faster sample fails
        self._params_slow = self._params.copy()
        self._params_slow[P_MIN_VEL_TRANS] = 0.0
        self._params_slow[P_MIN_VEL_THETA] = 0.0
        self._sim_period = 1.0 / config.controller_frequency
        self._plan: GlobalPlan | None = None
        self._plan_xy = np.zeros((0, 2), dtype=np.float64)
        self._progress = 0
        self._rotating = False
        self._braking = False
        self._reset_oscillation()
        self._prev_stationary: tuple[float, float, float] | None = None
        self.last_diagnostics: np.ndarray | None = None

    def set_plan(self, plan: GlobalPlan) -> None:
        """Take a new global plan; clears the oscillation flags and the goal-rotation latch."""
        self._plan = plan
        self._plan_xy = np.ascontiguousarray(plan.poses[:, :2], dtype=np.float64)
        self._progress = 0
        self._rotating = False
        self._reset_oscillation()

    def reset(self) -> None:
        """Forget the plan progress, oscillation flags and goal-rotation latch."""
        self._progress = 0
        self._rotating = False
        self._braking = False
        self._reset_oscillation()

    def compute_velocity(self, state: RobotState, plan: GlobalPlan, local_costmap: Costmap2D) -> VelocityCommand:
        """Return the velocity command for this control cycle.

        Args:
            state: robot pose (world frame) and measured velocity.
            plan: global plan in the world frame (the whole route); a new object counts as a new plan.
            local_costmap: the rolling local costmap.

        Returns:
            The command; ``NO_VALID_COMMAND`` with a zero twist when every sample is rejected,
            ``GOAL_REACHED`` with a zero twist inside both goal tolerances of the final plan pose.
        """
        if plan is not self._plan:
            self.set_plan(plan)
        if len(plan) == 0:
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND, "empty global plan")
        pose = state.pose
        goal = plan.poses[-1]
        if math.hypot(goal[0] - pose.x, goal[1] - pose.y) <= self.config.xy_goal_tolerance:
            return self._stop_and_rotate(state, float(goal[2]), local_costmap)
        costs = local_costmap.costs
        if costs.dtype != np.uint8 or not costs.flags.c_contiguous:
            costs = np.ascontiguousarray(costs, dtype=np.uint8)
        flags = (self._fwd_pos_only, self._fwd_neg_only, self._rot_pos_only, self._rot_neg_only)
        args = (costs, local_costmap.resolution, local_costmap.origin_x, local_costmap.origin_y, self._plan_xy,
                self._progress, pose.x, pose.y, pose.yaw, state.v, state.w)
        code, v, w, _, diag = dwa_cycle_kernel(*args, self._params, *flags, self._braking)
        if code == CODE_ALL_REJECTED and diag[D_FILTERED] > 0:
            # the slow samples were dropped for faster ones that all failed: score the slow ones too
            code, v, w, _, diag = dwa_cycle_kernel(*args, self._params_slow, *flags)
        self.last_diagnostics = diag
        self._progress = int(diag[D_PROGRESS])
        if code != CODE_OK:
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND, _failure_reason(code, diag))
        self._braking = self._brakes(state.v, state.w, v, w)
        self._update_oscillation(v, w, pose.x, pose.y, pose.yaw)
        return VelocityCommand(Twist(v, w), PlannerStatus.OK)

    @property
    def oscillation_flags(self) -> dict[str, bool]:
        """Return the sign restrictions currently in force (forward_pos_only, ..., rot_neg_only)."""
        return {"forward_pos_only": self._fwd_pos_only, "forward_neg_only": self._fwd_neg_only,
                "rot_pos_only": self._rot_pos_only, "rot_neg_only": self._rot_neg_only}

    def _brakes(self, v0: float, w0: float, v: float, w: float) -> bool:
        """Return whether the next cycle brakes: a slow command nearer rest than the robot is, or a held brake."""
        cfg = self.config
        if abs(v) + _EPS >= cfg.min_vel_trans or abs(w) + _EPS >= cfg.min_vel_theta:
            return False  # not slow (also when a minimum is 0)
        nearness = _nearness(v, w, cfg.min_vel_trans, cfg.min_vel_theta)
        now = _nearness(v0, w0, cfg.min_vel_trans, cfg.min_vel_theta)
        if nearness < now - _SPEED_UP:
            return True
        return self._braking and nearness <= now + _SPEED_UP

    def _reset_oscillation(self) -> None:
        """Clear every oscillation flag (ROS resetOscillationFlags)."""
        self._fwd_pos = self._fwd_neg = self._rot_pos = self._rot_neg = False
        self._fwd_pos_only = self._fwd_neg_only = self._rot_pos_only = self._rot_neg_only = False

    def _update_oscillation(self, v: float, w: float, x: float, y: float, yaw: float) -> None:
        """Flag sign flips of the chosen command; clear the flags after enough motion (ROS oscillation critic)."""
        flag_set = False
        if v < 0.0:
            if self._fwd_pos:
                self._fwd_neg_only = flag_set = True
            self._fwd_pos, self._fwd_neg = False, True
        elif v > 0.0:
            if self._fwd_neg:
                self._fwd_pos_only = flag_set = True
            self._fwd_neg, self._fwd_pos = False, True
        if abs(v) <= self.config.min_vel_trans:
            if w < 0.0:
                if self._rot_pos:
                    self._rot_neg_only = flag_set = True
                self._rot_pos, self._rot_neg = False, True
            elif w > 0.0:
                if self._rot_neg:
                    self._rot_pos_only = flag_set = True
                self._rot_neg, self._rot_pos = False, True
        if flag_set or self._prev_stationary is None:
            self._prev_stationary = (x, y, yaw)
        if self._fwd_pos_only or self._fwd_neg_only or self._rot_pos_only or self._rot_neg_only:
            px, py, pyaw = self._prev_stationary
            if (math.hypot(x - px, y - py) > self.config.oscillation_reset_dist
                    or abs(wrap_angle(yaw - pyaw)) > self.config.oscillation_reset_angle):
                self._reset_oscillation()

    def _stop_and_rotate(self, state: RobotState, goal_yaw: float, costmap: Costmap2D) -> VelocityCommand:
        """Inside the xy tolerance: report the goal, else stop, then turn in place to the goal yaw."""
        cfg = self.config
        angle = wrap_angle(goal_yaw - state.pose.yaw)
        if abs(angle) <= cfg.yaw_goal_tolerance:
            self._rotating = False
            return VelocityCommand(Twist(), PlannerStatus.GOAL_REACHED, "goal reached")
        stopped = abs(state.v) <= cfg.trans_stopped_vel and abs(state.w) <= cfg.theta_stopped_vel
        if not self._rotating and not stopped:
            dv = cfg.acc_lim_x * self._sim_period
            dw = cfg.acc_lim_theta * self._sim_period
            v = math.copysign(max(0.0, abs(state.v) - dv), state.v)
            w = math.copysign(max(0.0, abs(state.w) - dw), state.w)
            return VelocityCommand(Twist(v, w), PlannerStatus.OK, "stopping inside the xy goal tolerance")
        self._rotating = True
        w = self._rotation_speed(angle, state.w)
        costs = np.ascontiguousarray(costmap.costs, dtype=np.uint8)
        n = rollout_steps(0.0, w, cfg.sim_time, cfg.sim_granularity, cfg.angular_sim_granularity)
        _, sat = _prepare_grid(costs)
        status, _, _ = _obstacle_scan(costs, sat, costmap.resolution, costmap.origin_x, costmap.origin_y,
                                      state.pose.x, state.pose.y, state.pose.yaw, 0.0, w, max(n, 1),
                                      cfg.sim_time / max(n, 1), self._params[P_HALF_L], self._params[P_HALF_W],
                                      1.0, 0.0, np.inf, 0, -1, -1, True, cfg.contact_margin)
        if status != 0:
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND,
                                   "in-place rotation to the goal yaw collides")
        return VelocityCommand(Twist(0.0, w), PlannerStatus.OK, "rotating to the goal yaw")

    def _rotation_speed(self, angle: float, w0: float) -> float:
        """Return the in-place turn rate towards a yaw error (ROS LatchedStopRotateController.rotateToGoal)."""
        cfg = self.config
        lo, hi = cfg.min_vel_theta, cfg.max_vel_theta
        w = min(hi, max(lo, abs(angle)))
        dw = cfg.acc_lim_theta * self._sim_period
        w = min(max(w, abs(w0) - dw), abs(w0) + dw)
        w = min(w, math.sqrt(2.0 * cfg.acc_lim_theta * abs(angle)))
        # ROS re-enforces the minimum in-place speed over the acceleration limits
        w = min(hi, max(lo, w))
        return math.copysign(w, angle)


def _failure_reason(code: int, diag: np.ndarray) -> str:
    """Return the log line of a failed cycle."""
    if code == CODE_NO_PLAN:
        return "no global plan point inside the known local costmap"
    return (f"all {int(diag[D_SAMPLES])} samples rejected (filtered {int(diag[D_FILTERED])}, "
            f"oscillation {int(diag[D_OSCILLATION])}, obstacle {int(diag[D_OBSTACLE])}, "
            f"path {int(diag[D_PATH])}, goal {int(diag[D_GOAL])})")
