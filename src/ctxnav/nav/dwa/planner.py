"""DWAPlanner: ROS dwa_local_planner 1.16.7 behind the ``LocalPlanner`` protocol.

Per cycle, as ``dwa_planner_ros.cpp``: the global plan is cut to the points within half the local costmap's
size of the robot (``transformGlobalPlan``) and, with ``prune_plan``, pruned up to the first point within 1 m
(``prunePlan``, which also drops them from the stored plan); the goal check needs both tolerances and a
stopped robot; inside the xy tolerance ``latched_stop_rotate_controller.cpp`` brakes, then turns in place;
otherwise one
:func:`ctxnav.nav.dwa.scorer.dwa_cycle` and the oscillation flags are updated from its command.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.dwa.critics import CriticParams, OscillationFlags, new_map, new_search
from ctxnav.nav.dwa.generator import GeneratorParams
from ctxnav.nav.dwa.scorer import (
    CODE_NO_SAMPLES,
    CODE_OK,
    D_FILTERED,
    D_OSCILLATION,
    D_REJECTED,
    D_SAMPLES,
    dwa_cycle_plain,
)
from ctxnav.nav.planner import GlobalPlan, PlannerStatus, VelocityCommand
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.world.robot import RobotDescription, default_robot

__all__ = ["DEFAULT_FOOTPRINT_PADDING", "DWAParams", "DWAPlanner", "footprint_vertices"]

# costmap_2d's default footprint_padding (m)
DEFAULT_FOOTPRINT_PADDING = 0.01
# prunePlan's fixed bound: points are dropped up to the first one closer than 1 m
_PRUNE_DIST_SQ = 1.0


@numba.njit(cache=True)
def _transformed_span(pts: np.ndarray, start: int, x: float, y: float, thr_sq: float, prune: bool,
                      prune_dist_sq: float) -> tuple[int, int, int]:
    """Return (lo, hi, new start): the local plan is pts[lo:hi] (transformGlobalPlan, then prunePlan); lo -1: none.

    From the stored plan's start: the first point within the threshold, up to and including the first point
    beyond it after that (ROS's loop tests the previous point); pruning erases the points before the first
    one within 1 m, from the local plan and as many from the front of the stored plan.
    """
    n = pts.shape[0]
    first = -1
    for i in range(start, n):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        if dx * dx + dy * dy <= thr_sq:
            first = i
            break
    if first < 0:
        return -1, -1, start
    last = n - 1
    for i in range(first, n):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        if dx * dx + dy * dy > thr_sq:
            last = i
            break
    lo = first
    if prune:
        erased = last + 1 - first
        for i in range(first, last + 1):
            dx = pts[i, 0] - x
            dy = pts[i, 1] - y
            if dx * dx + dy * dy < prune_dist_sq:
                erased = i - first
                break
        start += erased
        lo += erased
    return lo, last + 1, start

class DWAParams(BaseModel):
    """dwa_local_planner parameters: ROS names, ``DWAPlanner.cfg`` (and local_planner_limits) defaults and ranges.

    Velocities in m/s and rad/s, accelerations in m/s² and rad/s², times in s, distances in m.
    ``controller_frequency`` is move_base's (``sim_period = 1/controller_frequency``). ``apply_footprint_scaling``
    is not a ROS parameter: 1.16.7 computes the speed-dependent footprint scale but never applies it (False);
    True applies it as later releases do.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    max_vel_trans: float = Field(0.55, ge=0.0)
    min_vel_trans: float = Field(0.1, ge=0.0)
    max_vel_x: float = 0.55
    min_vel_x: float = 0.0
    max_vel_theta: float = Field(1.0, ge=0.0)
    min_vel_theta: float = Field(0.4, ge=0.0)
    acc_lim_x: float = Field(2.5, ge=0.0, le=20.0)
    acc_lim_theta: float = Field(3.2, ge=0.0, le=20.0)
    acc_lim_trans: float = Field(0.1, ge=0.0)  # read by ROS, unused by the 1.16.7 generator
    prune_plan: bool = False  # local_planner_limits' default (TrajectoryPlannerROS defaults to true)
    xy_goal_tolerance: float = 0.1
    yaw_goal_tolerance: float = 0.1
    trans_stopped_vel: float = 0.1
    theta_stopped_vel: float = 0.1
    latch_xy_goal_tolerance: bool = False
    sim_time: float = Field(1.7, gt=0.0)
    sim_granularity: float = Field(0.025, gt=0.0)
    angular_sim_granularity: float = Field(0.1, gt=0.0)
    path_distance_bias: float = Field(32.0, ge=0.0)
    goal_distance_bias: float = Field(24.0, ge=0.0)
    occdist_scale: float = Field(0.01, ge=0.0)
    twirling_scale: float = Field(0.0, ge=0.0)
    stop_time_buffer: float = Field(0.2, ge=0.0)  # read by ROS, unused by 1.16.7's critics
    oscillation_reset_dist: float = Field(0.05, ge=0.0)
    oscillation_reset_angle: float = Field(0.2, ge=0.0)
    forward_point_distance: float = 0.325
    scaling_speed: float = Field(0.25, ge=0.0)
    max_scaling_factor: float = Field(0.2, ge=0.0)
    vx_samples: int = Field(3, ge=1)
    vth_samples: int = Field(20, ge=1)
    use_dwa: bool = True
    controller_frequency: float = Field(20.0, gt=0.0)
    apply_footprint_scaling: bool = False

    @model_validator(mode="after")
    def _supported(self) -> DWAParams:
        """Reject the generator mode that is not implemented (``use_dwa: false``)."""
        if not self.use_dwa:
            raise ValueError("use_dwa: false (continued-acceleration sampling) is not implemented")
        return self

    def generator_params(self) -> GeneratorParams:
        """Return the trajectory generator's parameters."""
        return GeneratorParams(self.sim_time, self.sim_granularity, self.angular_sim_granularity,
                               1.0 / self.controller_frequency, self.min_vel_x, self.max_vel_x, self.max_vel_theta,
                               self.acc_lim_x, self.acc_lim_theta, self.min_vel_trans, self.max_vel_trans,
                               self.min_vel_theta, self.vx_samples, self.vth_samples)

    def critic_params(self, resolution: float) -> CriticParams:
        """Return the critics' parameters for a local costmap resolution (DWAPlanner::reconfigure's scaling)."""
        return CriticParams(resolution * self.path_distance_bias, resolution * self.goal_distance_bias,
                            self.occdist_scale, self.twirling_scale, self.forward_point_distance,
                            self.scaling_speed, self.max_scaling_factor, self.max_vel_trans,
                            self.apply_footprint_scaling)


def footprint_vertices(robot: RobotDescription, padding: float = DEFAULT_FOOTPRINT_PADDING) -> np.ndarray:
    """Return the padded footprint (K, 2) as costmap_2d hands it to the planner: the robot file's vertex order.

    The padding is costmap_2d's ``padFootprint`` (each coordinate moved outwards by ``padding``), the same rule
    as :meth:`ctxnav.world.footprint.Footprint.padded`; the file's order is kept because the outline is
    rasterised edge by edge in that order.
    """
    raw = np.asarray(robot.footprint, dtype=np.float64)
    if raw.shape[0] > 3 and np.array_equal(raw[0], raw[-1]):
        raw = raw[:-1]
    if padding:
        raw = raw + padding * np.sign(raw)
    return np.ascontiguousarray(raw)


def _ros_yaw(yaw: float) -> float:
    """Return a yaw in (-π, π] as tf2::getYaw gives it."""
    return math.atan2(math.sin(yaw), math.cos(yaw))


def _shortest_angle(a: float, b: float) -> float:
    """Return angles::shortest_angular_distance(a, b)."""
    return math.atan2(math.sin(b - a), math.cos(b - a))


def _sign(x: float) -> float:
    """Return base_local_planner's sign (0 counts as positive)."""
    return -1.0 if x < 0.0 else 1.0


class DWAPlanner:
    """The DWA local planner (dwa_local_planner 1.16.7) behind the ``LocalPlanner`` contract.

    ``footprint_padding`` is the local costmap's (costmap_2d default 0.01 m). Deliberate differences from ROS,
    both without effect on a chosen command in a cycle where the map is unchanged:

    - The stop-and-rotate controller checks its command against maps prepared from the current plan and
      costmap; ROS scores it against the maps the last DWA cycle left (``checkTrajectory`` does not prepare).
    - Rollouts are computed in double precision (ROS: Eigen::Vector3f).
    """

    name = "dwa"

    def __init__(self, config: DWAParams, robot: RobotDescription | None = None, *,
                 footprint_padding: float = DEFAULT_FOOTPRINT_PADDING) -> None:
        if footprint_padding < 0.0:
            raise ValueError(f"footprint_padding must be ≥ 0, got {footprint_padding}")
        self.config = config
        self.robot = robot or default_robot()
        self.footprint = footprint_vertices(self.robot, footprint_padding)
        self._gp = config.generator_params()
        self._cp_plain: tuple[float, tuple] = (math.nan, ())  # (resolution, critic parameters as a plain tuple)
        self._sim_period = 1.0 / config.controller_frequency
        self._plan: GlobalPlan | None = None
        self._plan_xy = np.zeros((0, 2), dtype=np.float64)
        self._start = 0  # index of the stored plan's first point after pruning
        self._workspace: tuple[np.ndarray, ...] | None = None
        self._ws_size = -1
        self._xy_latch = False
        self._rotating = False
        self._prev_stationary = (0.0, 0.0, 0.0)
        self._reset_oscillation()
        self.last_diagnostics: np.ndarray | None = None

    # ------------------------------------------------------------------ protocol

    def set_plan(self, plan: GlobalPlan) -> None:
        """Take a new global plan; clears the oscillation flags and the stop-rotate latch (DWAPlannerROS::setPlan)."""
        self._plan = plan
        self._plan_xy = np.ascontiguousarray(plan.poses[:, :2], dtype=np.float64)
        self._start = 0
        self._xy_latch = False
        self._rotating = False
        self._reset_oscillation()

    def reset(self) -> None:
        """Forget the oscillation flags and the stop-rotate latch."""
        self._xy_latch = False
        self._rotating = False
        self._reset_oscillation()

    def compute_velocity(self, state: RobotState, plan: GlobalPlan, local_costmap: Costmap2D) -> VelocityCommand:
        """Return the velocity command of this control cycle.

        ``GOAL_REACHED`` (zero twist) inside both goal tolerances with the robot stopped; ``NO_VALID_COMMAND``
        (zero twist) when the plan has no point near the robot or every sample is rejected.
        """
        if plan is not self._plan:
            self.set_plan(plan)
        if len(plan) == 0 or self._start >= len(plan):
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND, "empty global plan")
        cfg = self.config
        pose = state.pose
        yaw = _ros_yaw(pose.yaw)
        goal = plan.poses[-1]
        goal_dist = math.hypot(goal[0] - pose.x, goal[1] - pose.y)
        position_reached = (cfg.latch_xy_goal_tolerance and self._xy_latch) or goal_dist <= cfg.xy_goal_tolerance
        if position_reached and abs(_shortest_angle(yaw, float(goal[2]))) <= cfg.yaw_goal_tolerance \
                and self._stopped(state):
            return VelocityCommand(Twist(), PlannerStatus.GOAL_REACHED, "goal reached")
        local = self._local_plan(pose.x, pose.y, local_costmap)
        if local.shape[0] == 0:
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND, "empty transformed plan")
        if position_reached:
            self._xy_latch = True
            return self._stop_and_rotate(state, yaw, float(goal[2]), local, local_costmap)
        code, v, w, _, diag = self._run(local_costmap, local, pose.x, pose.y, yaw, state.v, state.w, self._gp,
                                        self._flags())
        self.last_diagnostics = diag
        if code != CODE_OK:
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND,
                                   f"all {int(diag[D_SAMPLES])} samples failed (filtered {int(diag[D_FILTERED])}, "
                                   f"oscillation {int(diag[D_OSCILLATION])}, rejected {int(diag[D_REJECTED])})")
        self._update_oscillation(v, w, pose.x, pose.y, yaw)
        return VelocityCommand(Twist(v, w), PlannerStatus.OK)

    # ------------------------------------------------------------------ ROS pieces

    @property
    def oscillation_flags(self) -> dict[str, bool]:
        """Return the sign restrictions in force (forward_pos_only, forward_neg_only, rot_pos_only, rot_neg_only)."""
        return dict(self._flags()._asdict())

    def _flags(self) -> OscillationFlags:
        return OscillationFlags(self._fwd_pos_only, self._fwd_neg_only, self._rot_pos_only, self._rot_neg_only)

    def _stopped(self, state: RobotState) -> bool:
        """Return base_local_planner::stopped for the measured velocity."""
        return abs(state.w) <= self.config.theta_stopped_vel and abs(state.v) <= self.config.trans_stopped_vel

    def _local_plan(self, x: float, y: float, costmap: Costmap2D) -> np.ndarray:
        """Return the plan near the robot (transformGlobalPlan) and prune the stored plan (prunePlan)."""
        pts = self._plan_xy
        thr = max(costmap.size_x * costmap.resolution / 2.0, costmap.size_y * costmap.resolution / 2.0)
        lo, hi, start = _transformed_span(pts, self._start, x, y, thr * thr, self.config.prune_plan, _PRUNE_DIST_SQ)
        if lo < 0:
            return np.zeros((0, 2), dtype=np.float64)
        self._start = start
        return np.ascontiguousarray(pts[lo:hi])

    def _run(self, costmap: Costmap2D, local: np.ndarray, x: float, y: float, yaw: float, v: float, w: float,
             gp: GeneratorParams, flags: OscillationFlags) -> tuple[int, float, float, float, np.ndarray]:
        """Run the cycle kernel on this costmap with the planner's reusable map workspace."""
        costs = local_costmap_costs(costmap)
        size = costs.shape[0] * costs.shape[1]
        if self._workspace is None or self._ws_size != size:
            self._workspace = new_map(size) + new_map(size) + new_map(size) + (new_search(size), new_search(size))
            self._ws_size = size
        # plain tuples: numba types them in its compiled fast path, named tuples field by field in Python
        if self._cp_plain[0] != costmap.resolution:
            self._cp_plain = (costmap.resolution, tuple(self.config.critic_params(costmap.resolution)))
        return dwa_cycle_plain(costs, costmap.resolution, costmap.origin_x, costmap.origin_y, local, x, y, yaw, v, w,
                               tuple(gp), self._cp_plain[1], tuple(flags), self.footprint, *self._workspace)

    def _check_trajectory(self, costmap: Costmap2D, local: np.ndarray, x: float, y: float, yaw: float, v: float,
                          w: float, v_cmd: float, w_cmd: float) -> bool:
        """Return DWAPlanner::checkTrajectory: the one sample scored by every critic, oscillation flags cleared."""
        self._reset_oscillation()
        # a degenerate window holds exactly the commanded sample
        gp = self._gp._replace(min_vel_x=v_cmd, max_vel_x=v_cmd, acc_lim_x=0.0, acc_lim_theta=0.0,
                               max_vel_theta=abs(w_cmd), vx_samples=1, vth_samples=1)
        code, *_ = self._run(costmap, local, x, y, yaw, v_cmd, w_cmd, gp, self._flags())
        # a sample the generator drops leaves an empty trajectory, which every critic scores 0 (valid)
        return code in (CODE_OK, CODE_NO_SAMPLES)

    def _stop_and_rotate(self, state: RobotState, yaw: float, goal_yaw: float, local: np.ndarray,
                         costmap: Costmap2D) -> VelocityCommand:
        """Return LatchedStopRotateController::computeVelocityCommandsStopRotate's command."""
        cfg = self.config
        x, y = state.pose.x, state.pose.y
        angle = _shortest_angle(yaw, goal_yaw)
        if abs(angle) <= cfg.yaw_goal_tolerance:
            self._rotating = False
            return VelocityCommand(Twist(), PlannerStatus.OK, "at the goal yaw, waiting to stop")
        if not self._rotating and not self._stopped(state):
            vx = _sign(state.v) * max(0.0, abs(state.v) - cfg.acc_lim_x * self._sim_period)
            vth = _sign(state.w) * max(0.0, abs(state.w) - cfg.acc_lim_theta * self._sim_period)
            if self._check_trajectory(costmap, local, x, y, yaw, state.v, state.w, vx, vth):
                return VelocityCommand(Twist(vx, vth), PlannerStatus.OK, "stopping inside the xy goal tolerance")
            return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND, "stopping command in collision")
        self._rotating = True
        w = min(cfg.max_vel_theta, max(cfg.min_vel_theta, abs(angle)))
        w = min(max(abs(w), abs(state.w) - cfg.acc_lim_theta * self._sim_period),
                abs(state.w) + cfg.acc_lim_theta * self._sim_period)
        w = min(math.sqrt(2.0 * cfg.acc_lim_theta * abs(angle)), abs(w))
        w = min(cfg.max_vel_theta, max(cfg.min_vel_theta, w))
        if angle < 0.0:
            w = -w
        if self._check_trajectory(costmap, local, x, y, yaw, state.v, state.w, 0.0, w):
            return VelocityCommand(Twist(0.0, w), PlannerStatus.OK, "rotating to the goal yaw")
        return VelocityCommand(Twist(), PlannerStatus.NO_VALID_COMMAND, "rotation command in collision")

    def _reset_oscillation(self) -> None:
        """Clear every oscillation flag (OscillationCostFunction::resetOscillationFlags)."""
        self._fwd_pos = self._fwd_neg = self._rot_pos = self._rot_neg = False
        self._fwd_pos_only = self._fwd_neg_only = self._rot_pos_only = self._rot_neg_only = False

    def _update_oscillation(self, v: float, w: float, x: float, y: float, yaw: float) -> None:
        """Set flags on sign flips of the chosen command; clear them after enough motion (updateOscillationFlags)."""
        flag_set = False
        if v < 0.0:
            if self._fwd_pos:
                self._fwd_neg_only = flag_set = True
            self._fwd_pos, self._fwd_neg = False, True
        if v > 0.0:
            if self._fwd_neg:
                self._fwd_pos_only = flag_set = True
            self._fwd_neg, self._fwd_pos = False, True
        if abs(v) <= self.config.min_vel_trans:
            if w < 0.0:
                if self._rot_pos:
                    self._rot_neg_only = flag_set = True
                self._rot_pos, self._rot_neg = False, True
            if w > 0.0:
                if self._rot_neg:
                    self._rot_pos_only = flag_set = True
                self._rot_neg, self._rot_pos = False, True
        if flag_set:
            self._prev_stationary = (x, y, yaw)
        if self._fwd_pos_only or self._fwd_neg_only or self._rot_pos_only or self._rot_neg_only:
            px, py, pyaw = self._prev_stationary
            # ROS compares the raw yaw difference (no wrapping)
            if ((x - px) ** 2 + (y - py) ** 2 > self.config.oscillation_reset_dist ** 2
                    or abs(yaw - pyaw) > self.config.oscillation_reset_angle):
                self._reset_oscillation()


def local_costmap_costs(costmap: Costmap2D) -> np.ndarray:
    """Return a costmap's costs as a C-contiguous uint8 array (no copy when they already are)."""
    costs = costmap.costs
    if costs.dtype != np.uint8 or not costs.flags.c_contiguous:
        costs = np.ascontiguousarray(costs, dtype=np.uint8)
    return costs
