"""Timed Elastic Band local planner with the behaviour of ROS teb_local_planner (melodic; docs/teb.md).

The band is a sequence of poses (x, y, θ) with one Δt per pair; the first pose is the robot, the last
the local goal taken from the global plan. Every cycle the previous band is pruned to the robot pose
(warm start), resized around ``dt_ref`` and optimised by Levenberg–Marquardt on squared hinge penalties
with analytic Jacobians and a banded Cholesky solve (``teb_kernels``).

Deliberate differences from teb_local_planner, for speed at the same meaning:

- obstacle distances come from a signed Euclidean distance field of the local costmap's lethal cells
  (bilinear, with gradient) instead of one edge per point obstacle; each inner pose gets one obstacle
  row (min distance of the footprint model) and one inflation row;
- each segment's midpoint gets an obstacle row too: the local costmap holds only the lidar-lit rims of
  obstacles, and without it two poses could sit on either side of a thin rim;
- no homotopy-class graph (``enable_homotopy_class_planning`` must be false, as the Boxer's configurations
  set it): one band is optimised, warm-started from the last cycle; an infeasible band is dropped and the
  next cycle starts from the plan. The named option ``explore_alternative_bands`` (off by default) adds,
  when the warm band is infeasible or runs through an obstacle, and every ``EXPLORE_EVERY`` cycles while
  obstacles are closer than ``min_obstacle_dist`` or the robot has not moved for ``STALL_CYCLES``, a band
  from the plan and bands from the plan bent round the obstacles closer to it than ``min_obstacle_dist``
  on the left and on the right; the cheapest clear band is kept, with a selection hysteresis that a
  stalled robot drops (:meth:`TEBPlanner.compute_velocity`);
- a pruned band's second pose lying on the robot is merged away (its zero segment has no speed gradient);
- LM stops early once a step gains less than ``teb_kernels.CONVERGED_REL`` of the cost, and the passage
  bounds are searched in the first outer pass only (later passes take the nearest pose's bound);
- with the named option ``carry_obstacle_weights`` (off by default: every cycle runs all
  ``no_outer_iterations`` from weight_obstacle, as teb) a warm-started band runs only the last
  ``WARM_OUTER_PASSES`` outer passes, at their raised obstacle weights; the band is already near that
  optimum, so this keeps teb's final weighting at a quarter of the work;
- the line and polygon footprint models are sampled every ``vertex_spacing`` metres (teb measures the
  exact point-to-segment / point-to-polygon distance); the polygon model has a circle at ``base_link``
  with the inscribed radius besides the boundary samples, so an obstacle inside the outline is not read
  as clear;
- the feasibility check tests lethal cell centres inside the (padded) footprint polygon along the first
  ``feasibility_check_no_poses`` poses (teb: costmap_2d's footprint outline cost);
- with the named option ``relax_min_obstacle_dist_in_passages`` (off by default), in passages narrower
  than the footprint plus twice ``min_obstacle_dist`` the obstacle bound is capped at what the passage
  allows (see ``TEBPlanner._optimize``);
- the acceleration-to-standstill penalty at the band's end is only used when the band ends at the final
  plan pose (teb applies it at every local goal unless ``free_goal_vel``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ctxnav.nav import teb_kernels as tk
from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.nav.planner import GlobalPlan, PlannerStatus, VelocityCommand
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import wrap_angle
from ctxnav.world.robot import RobotDescription, default_robot

LOCAL_GOAL_CUTOFF = 0.85  # share of the local costmap's half size the band's goal may lie at (as teb)
PRUNE_LOOKAHEAD = 10  # poses searched for the one nearest the robot when pruning (as teb)
DT_MIN_S = 0.01  # lower bound of every Δt during optimisation
PASSAGE_HALF_RANGE_M = 1.5  # sideways search for the best clearance of a passage
PASSAGE_WINDOW_M = 1.0  # along the band: a pose's bound follows the narrowest passage this close
PASSAGE_MARGIN_M = 0.03  # bound below the passage's best clearance
EXPLORE_EVERY = 5  # cycles between searches for a cheaper band while obstacles press on the band
STALL_SPEED = 0.05  # m/s: slower than this (and not turning) counts as not progressing
STALL_CYCLES = 20  # cycles without progress after which the running band loses its selection bonus
MERGE_M = 0.01  # a pruned band's second pose this close to the robot (and MERGE_RAD in heading) is dropped
MERGE_RAD = 0.05
PASS_CHECK_FROM_M = 0.3  # a bent path must keep pass_m from obstacles from this far along it (robot may be close)
WARM_OUTER_PASSES = 1  # outer passes of a warm-started band, at the last passes' obstacle weights
SWITCH_HYSTERESIS = 0.8  # an alternative band must cost less than this share of the running one
FOOTPRINT_PADDING_M = 0.01  # costmap_2d's default footprint_padding


class TEBFootprintModel(BaseModel):
    """The robot shape the obstacle penalties measure distances from (teb's ``footprint_model``).

    ``line`` (default: the segment from ``line_start`` to ``line_end``, ``[-0.1, 0]`` to ``[0.4, 0]``, as
    the Boxer's TEB configurations used it) is sampled every ``vertex_spacing`` metres, so
    ``min_obstacle_dist`` is kept from that segment, not from the body outline (sampling error below
    5 mm at 0.3 m). ``polygon`` samples the robot description's footprint polygon (or ``vertices``) the
    same way and adds a circle at ``base_link`` with the polygon's inscribed radius, so that an obstacle
    inside the outline reads as a negative distance. ``circular`` and ``two_circles`` are teb's circles.
    """

    model_config = ConfigDict(extra="forbid")

    type: Literal["point", "circular", "two_circles", "line", "polygon"] = "line"
    radius: float | None = Field(default=None, gt=0, description="circular: m; None = circumscribed radius")
    front_offset: float = Field(default=0.2, ge=0, description="two_circles: m ahead of the base")
    front_radius: float = Field(default=0.2, gt=0)
    rear_offset: float = Field(default=0.2, ge=0, description="two_circles: m behind the base")
    rear_radius: float = Field(default=0.2, gt=0)
    line_start: tuple[float, float] = Field(default=(-0.1, 0.0), description="line: robot-frame start, m")
    line_end: tuple[float, float] = Field(default=(0.4, 0.0), description="line: robot-frame end, m")
    vertices: list[tuple[float, float]] | None = Field(
        default=None, description="polygon: robot-frame vertices in m; None = the robot's footprint polygon")
    vertex_spacing: float = Field(default=0.1, gt=0, le=0.5, description="polygon: boundary sample step, m")

    @model_validator(mode="after")
    def _polygon_has_area(self) -> TEBFootprintModel:
        if self.vertices is not None and len(self.vertices) < 3:
            raise ValueError("footprint_model.vertices: a polygon needs at least 3 vertices")
        return self


class TEBParams(BaseModel):
    """TEB parameters with teb_local_planner's names.

    Defaults are teb_local_planner melodic's (``cfg/TebLocalPlannerReconfigure.cfg``) except where the
    Boxer's configurations set a value for every configuration: the line footprint model, ``max_vel_theta``,
    ``acc_lim_x`` and ``acc_lim_theta`` 1, ``min_obstacle_dist`` 0.3 and no homotopy-class planning.
    ``max_vel_x``, ``weight_obstacle`` and ``inflation_dist`` come from the configuration files.
    """

    model_config = ConfigDict(extra="forbid")

    # trajectory
    dt_ref: float = Field(default=0.3, gt=0, description="desired Δt between poses, s")
    dt_hysteresis: float = Field(default=0.1, ge=0, description="resize when Δt leaves dt_ref ± this, s")
    min_samples: int = Field(default=3, ge=3)
    max_samples: int = Field(default=500, ge=3)
    max_global_plan_lookahead_dist: float = Field(default=3.0, gt=0, description="m along the plan")
    global_plan_viapoint_sep: float = Field(default=-0.1, description="m between via-points; ≤ 0 disables")
    force_reinit_new_goal_dist: float = Field(default=1.0, gt=0, description="m")
    force_reinit_new_goal_angular: float = Field(default=0.5 * math.pi, gt=0, description="rad")
    feasibility_check_no_poses: int = Field(default=5, ge=1)
    free_goal_vel: bool = False
    # robot
    max_vel_x: float = Field(default=0.4, gt=0, description="m/s")
    max_vel_x_backwards: float = Field(default=0.2, ge=0, description="m/s")
    max_vel_theta: float = Field(default=1.0, gt=0, description="rad/s (teb: 0.3)")
    acc_lim_x: float = Field(default=1.0, gt=0, description="m/s² (teb: 0.5)")
    acc_lim_theta: float = Field(default=1.0, gt=0, description="rad/s² (teb: 0.5)")
    footprint_model: TEBFootprintModel = Field(default_factory=TEBFootprintModel)
    # goal tolerance
    xy_goal_tolerance: float = Field(default=0.2, gt=0, description="m")
    yaw_goal_tolerance: float = Field(default=0.1, gt=0, description="rad")
    # obstacles
    min_obstacle_dist: float = Field(default=0.3, ge=0, description="m from the footprint model (teb: 0.5)")
    inflation_dist: float = Field(default=0.6, ge=0, description="m; only used above min_obstacle_dist")
    # optimisation
    no_inner_iterations: int = Field(default=5, ge=1)
    no_outer_iterations: int = Field(default=4, ge=1)
    penalty_epsilon: float = Field(default=0.1, ge=0)
    weight_max_vel_x: float = Field(default=2.0, ge=0)
    weight_max_vel_theta: float = Field(default=1.0, ge=0)
    weight_acc_lim_x: float = Field(default=1.0, ge=0)
    weight_acc_lim_theta: float = Field(default=1.0, ge=0)
    weight_kinematics_nh: float = Field(default=1000.0, ge=0)
    weight_kinematics_forward_drive: float = Field(default=1.0, ge=0)
    weight_optimaltime: float = Field(default=1.0, ge=0)
    weight_obstacle: float = Field(default=50.0, ge=0)
    weight_inflation: float = Field(default=0.1, ge=0)
    weight_viapoint: float = Field(default=1.0, ge=0)
    weight_adapt_factor: float = Field(default=2.0, ge=1.0)
    # homotopy classes
    enable_homotopy_class_planning: bool = Field(
        default=False, description="teb's parallel bands in distinct homotopy classes: not supported (false)")
    # ctxnav deviations from teb_local_planner, off by default (docs/ros-deviations.md)
    relax_min_obstacle_dist_in_passages: bool = Field(
        default=False, description="ctxnav: cap the obstacle bound at what a narrow passage allows (teb: no)")
    carry_obstacle_weights: bool = Field(
        default=False, description="ctxnav: a warm band runs only the last outer pass at its raised obstacle "
                                   "weight (teb: all passes from weight_obstacle every cycle)")
    explore_alternative_bands: bool = Field(
        default=False, description="ctxnav: also optimise bands from the plan and bent round obstacles when the "
                                   "warm band is blocked, keep the cheapest clear one (teb: one band)")

    @model_validator(mode="after")
    def _consistent(self) -> TEBParams:
        if self.enable_homotopy_class_planning:
            raise ValueError("enable_homotopy_class_planning: true is not supported (ctxnav's TEB optimises one "
                             "band, as teb_local_planner does with false)")
        if self.dt_hysteresis >= self.dt_ref:
            raise ValueError(f"dt_hysteresis ({self.dt_hysteresis}) must be smaller than dt_ref ({self.dt_ref})")
        if self.max_samples < self.min_samples:
            raise ValueError(f"max_samples ({self.max_samples}) must be at least min_samples ({self.min_samples})")
        if self.penalty_epsilon >= self.max_vel_x:
            raise ValueError(f"penalty_epsilon ({self.penalty_epsilon}) must be smaller than max_vel_x "
                             f"({self.max_vel_x})")
        return self


@dataclass(frozen=True, slots=True, eq=False)
class TEBBand:
    """A timed elastic band: poses (n, 3) [x, y, yaw] and time steps (n - 1,) in seconds."""

    poses: np.ndarray
    dts: np.ndarray

    @property
    def duration_s(self) -> float:
        """Total time of the band."""
        return float(self.dts.sum())

    def __len__(self) -> int:
        return int(self.poses.shape[0])


def footprint_model_points(model: TEBFootprintModel, footprint: Footprint) -> np.ndarray:
    """Return the model as rows (lx, ly, radius) in the robot frame; distance = field(point) − radius."""
    if model.type == "point":
        return np.zeros((1, 3))
    if model.type == "circular":
        radius = model.radius if model.radius is not None else footprint.circumscribed_radius_m
        return np.array([[0.0, 0.0, radius]])
    if model.type == "two_circles":
        return np.array([[model.front_offset, 0.0, model.front_radius],
                         [-model.rear_offset, 0.0, model.rear_radius]])
    if model.type == "line":
        a, b = np.asarray(model.line_start, dtype=np.float64), np.asarray(model.line_end, dtype=np.float64)
        k = max(1, math.ceil(float(np.hypot(*(b - a))) / model.vertex_spacing))
        return np.column_stack([a + np.outer(np.arange(k + 1) / k, b - a), np.zeros(k + 1)])
    verts = (np.asarray(model.vertices, dtype=np.float64) if model.vertices is not None
             else np.asarray(footprint.vertices, dtype=np.float64))
    points = []
    for a, b in zip(verts, np.roll(verts, -1, axis=0), strict=True):
        k = max(1, math.ceil(float(np.hypot(*(b - a))) / model.vertex_spacing))
        points.extend(a + (b - a) * (j / k) for j in range(k))
    pts = np.column_stack([np.asarray(points), np.zeros(len(points))])
    # boundary samples alone read an obstacle lying wholly inside the outline as clear (small positive
    # distance): a circle at the base centre with the polygon's inscribed radius makes it read negative
    # and never over-states the distance of an obstacle outside the outline
    inscribed = min(_point_segment_distance(np.zeros(2), a, b) for a, b in zip(verts, np.roll(verts, -1, axis=0),
                                                                               strict=True))
    return np.vstack([pts, [[0.0, 0.0, inscribed]]])


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Return the distance from point p to the segment a–b."""
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-18), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - p)))


def pack_band(poses: np.ndarray, dts: np.ndarray) -> np.ndarray:
    """Return the interleaved optimisation vector [x0, y0, θ0, Δt0, x1, ...] of a band."""
    n = poses.shape[0]
    x = np.empty(4 * n - 1)
    x[0::4] = poses[:, 0]
    x[1::4] = poses[:, 1]
    x[2::4] = poses[:, 2]
    x[3::4] = dts
    return x


def unpack_band(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (poses, dts) of an interleaved optimisation vector."""
    poses = np.column_stack([x[0::4], x[1::4], x[2::4]])
    return poses, x[3::4].copy()


def fixed_mask(n: int) -> np.ndarray:
    """Return the mask of the fixed variables (first and last pose) of an n-pose band."""
    fixed = np.zeros(4 * n - 1, dtype=np.bool_)
    fixed[0:3] = True
    fixed[4 * (n - 1):4 * (n - 1) + 3] = True
    return fixed


# from this many cells (the 0.01 m local costmap: 250 000) a cycle's field computes only the rows it reads
LAZY_FIELD_MIN_CELLS = 100_000


@dataclass(frozen=True, slots=True, eq=False)
class DistanceField:
    """A signed distance field in metres on the cells of a costmap (see ``teb_kernels``).

    ``grid`` is what the kernels take as ``field``: a (rows, cols) value array, or (``from_costmap`` on a grid of
    at least ``LAZY_FIELD_MIN_CELLS``) a lazy field, one (planes, rows, cols) array whose rows are computed when
    first sampled, with the same values (``values`` computes every row).
    """

    grid: np.ndarray
    origin_x: float
    origin_y: float
    resolution: float

    @classmethod
    def from_costmap(cls, costmap: Costmap2D, buffer: np.ndarray | None = None) -> DistanceField:
        """Build the field of the costmap's lethal cells (inflated and unknown cells are free, as in TEB).

        ``buffer``: a float64 array of shape ``teb_kernels.lazy_field_shape(rows, cols)`` to hold the field (it is
        valid until the buffer is reused); a new one by default (or when its shape is not that).
        """
        costs = np.ascontiguousarray(costmap.costs, dtype=np.uint8)
        if costs.size < LAZY_FIELD_MIN_CELLS:
            # a small grid costs less to fill than the lazy field's checks cost the optimiser; the eager column
            # sweeps fill a whole grid faster than the lazy field's rim lists (about 20 % at 100 x 100)
            grid = tk.signed_distance_field(costs == LETHAL, costmap.resolution)
            return cls(grid, costmap.origin_x, costmap.origin_y, costmap.resolution)
        shape = tk.lazy_field_shape(*costs.shape)
        if buffer is None or buffer.shape != shape:
            buffer = np.empty(shape)
        grid = tk.lazy_field_of_costs(costs, LETHAL, costmap.resolution, buffer)
        return cls(grid, costmap.origin_x, costmap.origin_y, costmap.resolution)

    @property
    def values(self) -> np.ndarray:
        """The whole value grid (rows [row, col], metres)."""
        return tk.complete_field(self.grid, self.resolution)

    def at(self, x: float, y: float) -> tuple[float, float, float]:
        """Return the distance at a world point and its gradient (d/dx, d/dy)."""
        return tk.sample_field(self.grid, self.origin_x, self.origin_y, self.resolution, x, y)

    def values_at(self, pts: np.ndarray) -> np.ndarray:
        """Return the distance at world points (k, 2)."""
        pts = np.ascontiguousarray(pts, dtype=np.float64).reshape(-1, 2)
        return tk.sample_points(self.grid, self.origin_x, self.origin_y, self.resolution, pts)

    def band_clearance(self, band: TEBBand, footprint: np.ndarray, step_m: float = 0.1) -> float:
        """Return the smallest footprint-model distance along the band after the robot's pose."""
        return tk.band_min_clearance(band.poses, footprint, self.grid, self.origin_x, self.origin_y,
                                     self.resolution, step_m)


@dataclass(frozen=True, slots=True, eq=False)
class BandProblem:
    """Everything but the band itself that defines the TEB objective of one cycle."""

    params: np.ndarray
    footprint: np.ndarray
    field: DistanceField
    via: np.ndarray  # (k, 2) via-points in the world frame
    obstacle_bound: np.ndarray | None = None  # per pose; None = min_obstacle_dist + penalty_epsilon

    def bounds(self, n: int) -> np.ndarray:
        """Return the per-pose distance below which the obstacle penalty acts."""
        if self.obstacle_bound is not None:
            return self.obstacle_bound
        return np.full(n, self.params[tk.P_MIN_OBSTACLE_DIST] + self.params[tk.P_EPS])

    def rows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the residual vector and the dense Jacobian (reference path for tests and baselines)."""
        n = (x.size + 1) // 4
        via_pose = attach_via_points(unpack_band(x)[0], self.via)
        mmax = tk.count_rows(n, self.via.shape[0])
        R, S, J = np.zeros(mmax), np.zeros(mmax, dtype=np.int64), np.zeros((mmax, tk.WINDOW))
        m = tk.build_rows(x, n, self.params, self.footprint, self.field.grid, self.field.origin_x,
                          self.field.origin_y, self.field.resolution, self.via, via_pose, self.bounds(n), R, S, J)
        dense = np.zeros((m, x.size))
        for row in range(m):
            width = min(tk.WINDOW, x.size - S[row])
            dense[row, S[row]:S[row] + width] = J[row, :width]
        return R[:m].copy(), dense

    def cost(self, x: np.ndarray) -> float:
        """Return the objective ‖r‖² of an interleaved band."""
        n = (x.size + 1) // 4
        via_pose = attach_via_points(unpack_band(x)[0], self.via)
        return tk.band_cost(x, n, self.params, self.footprint, self.field.grid, self.field.origin_x,
                            self.field.origin_y, self.field.resolution, self.via, via_pose, self.bounds(n))

    def optimize(self, x: np.ndarray, iterations: int) -> float:
        """Run LM iterations on ``x`` in place (first and last pose fixed); return the final ‖r‖²."""
        n = (x.size + 1) // 4
        via_pose = attach_via_points(unpack_band(x)[0], self.via)
        return tk.lm_optimize(x, n, fixed_mask(n), self.params, self.footprint, self.field.grid,
                              self.field.origin_x, self.field.origin_y, self.field.resolution, self.via,
                              via_pose, self.bounds(n), iterations)


def attach_via_points(poses: np.ndarray, via: np.ndarray) -> np.ndarray:
    """Return, for each via-point, the index of the nearest inner pose (monotonic along the band, as teb)."""
    return tk.attach_via(np.ascontiguousarray(poses, dtype=np.float64), np.ascontiguousarray(via, dtype=np.float64))


def make_params(config: TEBParams, *, start_v: float = 0.0, start_w: float = 0.0, goal_acc: bool = False,
                obstacle_multiplier: float = 1.0) -> np.ndarray:
    """Return the kernel parameter vector of a configuration for one optimisation pass."""
    p = np.zeros(tk.N_PARAMS)
    p[tk.P_MAX_VEL_X] = config.max_vel_x
    p[tk.P_MAX_VEL_X_BACKWARDS] = config.max_vel_x_backwards
    p[tk.P_MAX_VEL_THETA] = config.max_vel_theta
    p[tk.P_ACC_LIM_X] = config.acc_lim_x
    p[tk.P_ACC_LIM_THETA] = config.acc_lim_theta
    p[tk.P_EPS] = config.penalty_epsilon
    p[tk.P_W_VEL_X] = config.weight_max_vel_x
    p[tk.P_W_VEL_THETA] = config.weight_max_vel_theta
    p[tk.P_W_ACC_X] = config.weight_acc_lim_x
    p[tk.P_W_ACC_THETA] = config.weight_acc_lim_theta
    p[tk.P_W_NH] = config.weight_kinematics_nh
    p[tk.P_W_FORWARD] = config.weight_kinematics_forward_drive
    p[tk.P_W_TIME] = config.weight_optimaltime
    p[tk.P_W_OBSTACLE] = config.weight_obstacle * obstacle_multiplier
    p[tk.P_W_INFLATION] = config.weight_inflation
    p[tk.P_MIN_OBSTACLE_DIST] = config.min_obstacle_dist
    p[tk.P_INFLATION_DIST] = config.inflation_dist
    p[tk.P_W_VIAPOINT] = config.weight_viapoint
    p[tk.P_START_V] = start_v
    p[tk.P_START_W] = start_w
    p[tk.P_START_ACC] = 1.0
    p[tk.P_GOAL_ACC] = 1.0 if goal_acc else 0.0
    p[tk.P_DT_MIN] = DT_MIN_S
    return p


def estimate_dt(poses: np.ndarray, max_vel_x: float, max_vel_theta: float) -> np.ndarray:
    """Return the time each segment takes at full speed (teb's estimateDeltaT), at least DT_MIN_S."""
    dist = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    turn = np.abs((np.diff(poses[:, 2]) + np.pi) % (2 * np.pi) - np.pi)
    return np.maximum(np.maximum(dist / max_vel_x, turn / max_vel_theta), DT_MIN_S)


def ensure_min_samples(poses: np.ndarray, dts: np.ndarray, min_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Split the longest segment until the band has ``min_samples`` poses (total time kept)."""
    while poses.shape[0] < min_samples:
        i = int(np.argmax(dts))
        a, b = poses[i], poses[i + 1]
        mid = np.array([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), wrap_angle(a[2] + 0.5 * wrap_angle(b[2] - a[2]))])
        poses = np.insert(poses, i + 1, mid, axis=0)
        dts = np.insert(dts, i + 1, 0.5 * dts[i])
        dts[i] *= 0.5
    return poses, dts


def init_band(start: np.ndarray, path_xy: np.ndarray, goal: np.ndarray, config: TEBParams) -> TEBBand:
    """Return a band from the start pose along ``path_xy`` to the goal pose, headings along the path.

    Path points closer than half a reference step to the previous kept point are skipped; the resize
    of the first optimisation pass then sets the final density.
    """
    spacing = 0.5 * config.max_vel_x * config.dt_ref
    kept = [start[:2]]
    for pt in path_xy:
        if np.hypot(*(pt - kept[-1])) >= spacing and np.hypot(*(goal[:2] - pt)) >= spacing:
            kept.append(pt)
    kept.append(goal[:2])
    xy = np.asarray(kept, dtype=np.float64)
    yaw = np.empty(len(xy))
    yaw[0] = start[2]
    yaw[-1] = goal[2]
    if len(xy) > 2:
        d = xy[2:] - xy[1:-1]
        yaw[1:-1] = np.arctan2(d[:, 1], d[:, 0])
    poses = np.column_stack([xy, yaw])
    dts = estimate_dt(poses, config.max_vel_x, config.max_vel_theta)
    poses, dts = ensure_min_samples(poses, dts, config.min_samples)
    return TEBBand(poses, dts)


def prune_band(band: TEBBand, start: np.ndarray, goal: np.ndarray, min_samples: int) -> TEBBand:
    """Return the band warm-started at a new start and goal: poses passed by the robot dropped (teb)."""
    poses, dts = band.poses.copy(), band.dts.copy()
    n = poses.shape[0]
    lookahead = min(n - min_samples, PRUNE_LOOKAHEAD)
    nearest = 0
    best = math.hypot(poses[0, 0] - start[0], poses[0, 1] - start[1])
    for i in range(1, lookahead + 1):
        d = math.hypot(poses[i, 0] - start[0], poses[i, 1] - start[1])
        if d >= best:
            break
        best, nearest = d, i
    if nearest > 0:
        # the same arrays as np.delete(poses, np.s_[1:nearest + 1], axis=0), without its index bookkeeping
        poses = np.concatenate((poses[:1], poses[nearest + 1:]))
        dts = np.concatenate((dts[:1], dts[nearest + 1:]))
    poses[0] = start
    poses[-1] = goal
    # a pose left on top of the robot gives a zero first segment: its speed has no gradient (sigmoid sign),
    # so the band would keep commanding standstill; merge such poses into the next segment
    while poses.shape[0] > min_samples and math.hypot(poses[1, 0] - start[0], poses[1, 1] - start[1]) < MERGE_M \
            and abs(wrap_angle(float(poses[1, 2] - start[2]))) < MERGE_RAD:
        dts[1] += dts[0]
        poses = np.delete(poses, 1, axis=0)
        dts = np.delete(dts, 0)
    poses, dts = ensure_min_samples(poses, dts, min_samples)
    return TEBBand(poses, dts)


def deflected_paths(start: np.ndarray, path_xy: np.ndarray, goal: np.ndarray, field: DistanceField,
                    need_m: float, *, pass_m: float = 0.0, max_offset_m: float = 1.5, slope: float = 0.8
                    ) -> list[np.ndarray]:
    """Return the local path bent to the left and to the right around the obstacles it runs through.

    Points of the path (resampled every 0.1 m) whose distance to the nearest obstacle is below
    ``need_m`` are moved sideways just far enough to reach it; the offsets are spread with a ramp of
    ``slope`` m/m so the bent path is smooth and starts at the robot. A side is dropped when some point
    finds no free space within ``max_offset_m``, or when the bent path comes closer than ``pass_m`` to an
    obstacle anywhere from ``PASS_CHECK_FROM_M`` after the start on. Returns at most two paths (without start and goal).
    """
    poly = np.vstack([start[None, :2], path_xy.reshape(-1, 2), goal[None, :2]])
    seg = np.hypot(*np.diff(poly, axis=0).T)
    s_poly = np.concatenate([[0.0], np.cumsum(seg)])
    if s_poly[-1] < 0.2:
        return []
    s = np.linspace(0.0, s_poly[-1], max(3, int(math.ceil(s_poly[-1] / 0.1)) + 1))
    pts = np.column_stack([np.interp(s, s_poly, poly[:, 0]), np.interp(s, s_poly, poly[:, 1])])
    tangent = np.gradient(pts, axis=0)
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    blocked = field.values_at(pts) < need_m
    blocked[0] = False
    if not blocked.any():
        return []
    steps = np.arange(0.05, max_offset_m + 1e-9, 0.05)
    ramp_in = slope * s
    out = []
    for side in (1.0, -1.0):
        cand = pts[blocked, None, :] + side * steps[None, :, None] * normal[blocked, None, :]
        ok = (field.values_at(cand.reshape(-1, 2)) >= need_m).reshape(cand.shape[:2])
        if not ok.any(axis=1).all():
            continue
        offset = np.zeros(len(pts))
        offset[blocked] = steps[np.argmax(ok, axis=1)]
        offset = np.max(offset[None, :] - slope * np.abs(s[:, None] - s[None, :]), axis=1)
        offset = np.clip(np.minimum(offset, ramp_in), 0.0, None)
        bent = pts + side * offset[:, None] * normal
        # the local costmap only holds the lidar-lit rims of obstacles: a sideways shift may have jumped a
        # rim (a shelf) into the unseen space behind it, which the bent path then crosses
        if (field.values_at(bent[s >= PASS_CHECK_FROM_M]) < pass_m).any():
            continue
        out.append(bent[1:-1])
    return out


def band_command(band: TEBBand) -> tuple[float, float]:
    """Return (v, ω) of the first segment: v = signed |Δp|/Δt along the start heading, ω = Δθ/Δt."""
    p0, p1, dt = band.poses[0], band.poses[1], float(band.dts[0])
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    v = math.hypot(dx, dy) / dt
    if dx * math.cos(p0[2]) + dy * math.sin(p0[2]) < 0.0:
        v = -v
    return float(v), float(wrap_angle(float(p1[2] - p0[2])) / dt)


class TEBPlanner:
    """Timed Elastic Band local planner (implements ``ctxnav.nav.planner.LocalPlanner``).

    Args:
        config: the TEB parameters.
        robot: the robot description (the default robot when None); its footprint polygon is used for the
            polygon footprint model, the feasibility check and the pass widths of the alternative bands.
    """

    def __init__(self, config: TEBParams, robot: RobotDescription | None = None, *,
                 footprint_padding: float = FOOTPRINT_PADDING_M) -> None:
        if footprint_padding < 0.0:
            raise ValueError(f"footprint_padding must be ≥ 0, got {footprint_padding}")
        self.name = "teb"
        self.config = config
        self.robot = robot or default_robot()
        self._footprint = footprint_model_points(config.footprint_model, self.robot.polygon)
        # teb checks feasibility with the costmap's footprint, which costmap_2d pads by footprint_padding
        self._feasibility_polygon = self.robot.polygon.padded(footprint_padding)
        # the polygon's radii and half width, computed once (the polygon properties compute them per call)
        self._feasibility_radii = (self._feasibility_polygon.inscribed_radius_m,
                                   self._feasibility_polygon.circumscribed_radius_m)
        self._half_width = 0.5 * self.robot.polygon.width_m
        self._params = make_params(config)
        self._plan: GlobalPlan | None = None
        self._plan_s = np.zeros(0)
        self._plan_index = 0
        self._band: TEBBand | None = None
        self._cycle = 0
        self._stalled = 0
        self.last_cost = math.nan
        self._field_buffer: np.ndarray | None = None

    @property
    def band(self) -> TEBBand | None:
        """The band of the last successful cycle (None before the first or after a reset)."""
        return self._band

    def set_plan(self, plan: GlobalPlan) -> None:
        """Take a new global plan (world frame, robot to goal); the band stays warm if its goal is close."""
        self._plan = plan
        seg = np.hypot(np.diff(plan.poses[:, 0]), np.diff(plan.poses[:, 1])) if len(plan) > 1 else np.zeros(0)
        self._plan_s = np.concatenate([[0.0], np.cumsum(seg)])
        self._plan_index = 0

    def reset(self) -> None:
        """Drop the band and the progress along the plan."""
        self._band = None
        self._plan_index = 0
        self._stalled = 0
        self.last_cost = math.nan

    def compute_velocity(self, state: RobotState, plan: GlobalPlan, local_costmap: Costmap2D) -> VelocityCommand:
        """Optimise the band for this cycle and return the command of its first segment.

        Args:
            state: robot pose (world frame) and measured velocity.
            plan: the global plan; a different object than the last one is taken as a new plan.
            local_costmap: the rolling local costmap (world frame); only lethal cells are obstacles.

        Returns:
            OK with the command; GOAL_REACHED (zero twist) inside both goal tolerances; NO_VALID_COMMAND
            (zero twist) for an empty plan, a band that collides along its first poses, makes no progress
            or turned non-finite.
        """
        if plan is not self._plan:
            self.set_plan(plan)
        if len(plan) == 0 or not tk.all_finite(plan.poses):
            return self._fail("the global plan is empty or not finite")
        cfg = self.config
        robot = state.pose.as_array()
        final = plan.poses[-1]
        if math.hypot(final[0] - robot[0], final[1] - robot[1]) <= cfg.xy_goal_tolerance:
            return self._at_goal(robot, final)
        shape = tk.lazy_field_shape(*local_costmap.costs.shape)
        if self._field_buffer is None or self._field_buffer.shape != shape:
            self._field_buffer = np.empty(shape)
        # this cycle's field lives in the planner's buffers (no field is kept past the cycle)
        field = DistanceField.from_costmap(local_costmap, self._field_buffer)
        goal_idx = self._local_goal_index(robot, local_costmap, field)
        goal = self._goal_pose(goal_idx)
        reach = math.hypot(local_costmap.size_x, local_costmap.size_y) * local_costmap.resolution
        if math.hypot(goal[0] - robot[0], goal[1] - robot[1]) > reach:
            # the plan does not pass through the local costmap (an odometry jump): a band to a goal that far
            # would need millions of poses; fail so that move_base replans from where the robot now is
            return self._fail("the global plan does not pass near the robot; replanning")
        goal_acc = goal_idx == len(plan) - 1 and not cfg.free_goal_vel
        path_xy = plan.poses[self._plan_index + 1:goal_idx, :2]
        via = self._via_points(path_xy)
        # (band, cost, clearance, why infeasible or '', its first segment's (v, ω))
        tried: list[tuple[TEBBand, float, float, str, tuple[float, float]]] = []
        if self._band is not None and self._warm_startable(goal):
            tried.append(self._attempt(prune_band(self._band, robot, goal, cfg.min_samples), state, field, via,
                                       goal_acc, local_costmap, warm=True))
        self._cycle += 1
        self._stalled = self._stalled + 1 if abs(state.v) < STALL_SPEED else 0
        stalled = self._stalled >= STALL_CYCLES
        warm = tried[0] if tried else None
        due = self._cycle % EXPLORE_EVERY == 0 and warm is not None and (warm[2] < cfg.min_obstacle_dist or stalled)
        if not cfg.explore_alternative_bands:
            # teb without homotopy classes: the warm band, or a band from the plan when there is none (an
            # infeasible band is dropped below, so the next cycle starts from the plan, as teb's clearPlanner)
            if warm is None:
                tried.append(self._attempt(init_band(robot, path_xy, goal, cfg), state, field, via, goal_acc,
                                           local_costmap))
        elif warm is None or warm[3] or warm[2] < 0.0 or due:
            # no usable warm band, or obstacles press on it, or the robot is stuck: start from the plan and
            # from the plan bent round the obstacles that are closer to it than min_obstacle_dist on either
            # side (a stand-in for teb's homotopy classes)
            tried.append(self._attempt(init_band(robot, path_xy, goal, cfg), state, field, via, goal_acc,
                                       local_costmap))
            need = self._half_width + cfg.min_obstacle_dist
            for bent in deflected_paths(robot, path_xy, goal, field, need,
                                        pass_m=self._half_width):
                tried.append(self._attempt(init_band(robot, bent, goal, cfg), state, field, via, goal_acc,
                                           local_costmap))
        feasible = [t for t in tried if not t[3]]
        if not feasible:
            return self._fail(tried[0][3])
        clear = [t for t in feasible if t[2] >= 0.0]
        band, cost, _, _, command = min(clear or feasible, key=lambda t: t[1])
        keep = warm is not None and not warm[3] and warm[2] >= 0.0 and not stalled
        if keep and cost > SWITCH_HYSTERESIS * warm[1]:
            # keep the running band unless an alternative is clearly cheaper (teb's selection hysteresis)
            band, cost, command = warm[0], warm[1], warm[4]
        self._band = band
        self.last_cost = cost
        v, w = command
        v = min(max(v, -cfg.max_vel_x_backwards), cfg.max_vel_x)
        w = min(max(w, -cfg.max_vel_theta), cfg.max_vel_theta)
        return VelocityCommand(Twist(v, w), PlannerStatus.OK)

    def _attempt(self, band: TEBBand, state: RobotState, field: DistanceField, via: np.ndarray, goal_acc: bool,
                 costmap: Costmap2D, *, warm: bool = False) -> tuple[TEBBand, float, float, str, tuple[float, float]]:
        """Optimise one initial band; return (band, cost, clearance along it, why infeasible or '', command).

        The command is ``band_command(band)`` of a feasible band ((nan, nan) otherwise).
        """
        band, cost = self._optimize(band, state, field, via, goal_acc=goal_acc, warm=warm)
        reason, command = self._infeasible(band, costmap, field)
        clearance = field.band_clearance(band, self._footprint) if not reason else -math.inf
        return band, cost, clearance, reason, command

    def _fail(self, reason: str) -> VelocityCommand:
        self._band = None
        return VelocityCommand(Twist(0.0, 0.0), PlannerStatus.NO_VALID_COMMAND, reason)

    def _at_goal(self, robot: np.ndarray, final: np.ndarray) -> VelocityCommand:
        """Stop inside the xy tolerance, then rotate in place to the goal yaw (decelerating profile)."""
        self._band = None
        err = wrap_angle(float(final[2] - robot[2]))
        if abs(err) <= self.config.yaw_goal_tolerance:
            return VelocityCommand(Twist(0.0, 0.0), PlannerStatus.GOAL_REACHED, "inside xy and yaw tolerance")
        w = min(self.config.max_vel_theta, math.sqrt(2.0 * self.config.acc_lim_theta * abs(err)))
        return VelocityCommand(Twist(0.0, math.copysign(w, err)), PlannerStatus.OK, "rotate to the goal yaw")

    def _local_goal_index(self, robot: np.ndarray, costmap: Costmap2D, field: DistanceField) -> int:
        """Advance the progress index to the plan pose nearest the robot; return the band's goal index.

        The goal is the last plan pose within ``max_global_plan_lookahead_dist`` along the plan that
        stays inside the local costmap (and within 85 % of its half size of the robot, as teb).
        """
        assert self._plan is not None
        res = costmap.resolution
        cutoff = LOCAL_GOAL_CUTOFF * 0.5 * min(costmap.size_x, costmap.size_y) * res
        # one compiled call: the numpy version's dozen small array operations cost more than the search
        self._plan_index, goal = tk.local_goal_index(
            self._plan.poses, self._plan_s, self._plan_index, float(self.config.max_global_plan_lookahead_dist),
            float(robot[0]), float(robot[1]), cutoff, costmap.origin_x, costmap.origin_x + costmap.size_x * res,
            costmap.origin_y, costmap.origin_y + costmap.size_y * res, self._half_width, field.grid,
            field.origin_x, field.origin_y, field.resolution)
        return goal

    def _goal_pose(self, idx: int) -> np.ndarray:
        """Return the band's goal: the plan pose, heading along the plan unless it is the final pose."""
        assert self._plan is not None
        poses = self._plan.poses
        if idx >= len(poses) - 1:
            return poses[-1].astype(np.float64).copy()
        a, b = poses[max(idx - 1, 0)], poses[idx + 1]
        return np.array([poses[idx, 0], poses[idx, 1], math.atan2(b[1] - a[1], b[0] - a[0])])

    def _warm_startable(self, goal: np.ndarray) -> bool:
        """Return whether the previous band's goal is close enough to the new goal to keep the band (teb)."""
        assert self._band is not None
        last = self._band.poses[-1]
        return (math.hypot(goal[0] - last[0], goal[1] - last[1]) < self.config.force_reinit_new_goal_dist
                and abs(wrap_angle(float(goal[2] - last[2]))) < self.config.force_reinit_new_goal_angular)

    def _via_points(self, path_xy: np.ndarray) -> np.ndarray:
        """Return via-points every ``global_plan_viapoint_sep`` metres of the local plan (none if ≤ 0)."""
        sep = self.config.global_plan_viapoint_sep
        if sep <= 0 or len(path_xy) == 0:
            return np.zeros((0, 2))
        kept = [path_xy[0]]
        for pt in path_xy[1:]:
            if np.hypot(*(pt - kept[-1])) >= sep:
                kept.append(pt)
        return np.asarray(kept, dtype=np.float64)

    def _optimize(self, band: TEBBand, state: RobotState, field: DistanceField, via: np.ndarray, *,
                  goal_acc: bool, warm: bool = False) -> tuple[TEBBand, float]:
        """Run the outer loop: resize, LM inner iterations, then raise the obstacle weight (teb).

        With ``carry_obstacle_weights`` a ``warm`` (pruned, previous-cycle) band runs only the last
        ``WARM_OUTER_PASSES`` passes, at their raised obstacle weights (see the module docstring).

        In passages narrower than the footprint plus twice ``min_obstacle_dist`` teb's penalty cannot be
        met anywhere, and its gradient slides the poses back out of the passage along the band, so the
        robot stalls at the entrance (a known teb behaviour). With ``relax_min_obstacle_dist_in_passages``
        each pose's bound is therefore capped at the best clearance a sideways shift could reach within
        ``PASSAGE_WINDOW_M`` along the band, minus ``PASSAGE_MARGIN_M``: poses are still centred in the
        passage but no longer pushed out of it (``teb_kernels.passage_bounds``).
        """
        cfg = self.config
        params = self._params.copy()
        params[tk.P_START_V] = state.v
        params[tk.P_START_W] = state.w
        params[tk.P_GOAL_ACC] = 1.0 if goal_acc else 0.0
        first = cfg.no_outer_iterations - WARM_OUTER_PASSES if warm and cfg.carry_obstacle_weights else 0
        poses, dts, cost = tk.optimize_band(
            band.poses, band.dts, params, self._footprint, field.grid, field.origin_x, field.origin_y,
            field.resolution, via, cfg.dt_ref, cfg.dt_hysteresis, cfg.min_samples, cfg.max_samples,
            cfg.no_outer_iterations, cfg.no_inner_iterations, cfg.weight_adapt_factor,
            cfg.relax_min_obstacle_dist_in_passages, PASSAGE_MARGIN_M, PASSAGE_HALF_RANGE_M, PASSAGE_WINDOW_M,
            first)
        return TEBBand(poses, dts), float(cost)

    def _infeasible(self, band: TEBBand, costmap: Costmap2D, field: DistanceField) -> tuple[str, tuple[float, float]]:
        """Return why the band cannot be followed ('' when it can) and, if it is checked that far, its command.

        ``field`` is the costmap's; the command is ``band_command(band)`` ((nan, nan) before it is computed).
        """
        unchecked = (math.nan, math.nan)
        if not (tk.all_finite(band.poses) and tk.all_finite(band.dts)):
            return "the band is not finite", unchecked
        inscribed, circumscribed = self._feasibility_radii
        step = max(inscribed, costmap.resolution)
        if tk.band_collides(band.poses, self.config.feasibility_check_no_poses, costmap.costs, costmap.origin_x,
                            costmap.origin_y, costmap.resolution, self._feasibility_polygon.vertices, circumscribed,
                            step, LETHAL, field.grid):
            return "the band's first poses collide with lethal cells", unchecked
        v, w = band_command(band)
        if abs(v) < 1e-3 and abs(w) < 1e-3:
            return "the band makes no progress", (v, w)
        return "", (v, w)
