"""All observers behind the mission's ``StepObserver`` protocol: one call per control step.

Two modes (``ObserverSettings.mode``) decide what the plain columns (``d_obs``, ``safety``,
``narrowness_<r>m``, ``od_*``), which the metacontroller and the models read, hold:

- ``paper`` (default): the paper's own nodes — ``d_obs`` from its body model over the raw ranges in the
  lidar frame, safety ``min(1, d_obs / d_brake)`` with the signed odometry ``v_x`` (may be negative),
  narrowness from the raw ±90° beams over 0.55 m, obstacle density counting every non-zero cell
  (unknown included) at the heading rounded to bins of ``od_yaw_bin_rad``;
- ``exact``: REP 117 filtering, the exact distance to the footprint polygon, ``|v|``, the footprint
  width, unknown cells free, the exact heading.

The exact values are always recorded as well, in the same columns with the suffix ``_exact``
(``d_obs_exact``, ``safety_exact``, ...); in exact mode they equal the plain columns. Every window sits
on ``base_link`` (the state's pose, on the Boxer's axle) in both modes. See ``docs/observers.md``.

Rates: safety, narrowness and performance are computed on every call (every control step, every scan).
The obstacle densities follow the local costmap's topic, as the paper's density node subscribed to it: on a
``PublishedCostmap`` (what ``MissionRunner``, ``ctxnav.live`` and ``observe-bag`` pass) they are computed
once per publication, at the pose of the first call that sees it, and the calls that pass the same
publication again repeat those values; on a plain ``Costmap2D`` they are computed on every call.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.costmap_publisher import PublishedCostmap
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.density import DensitySampler, DensityWindow
from ctxnav.observe.narrowness import PAPER_WIDTH_M, beam_distance, paper_beam_distance, perpendicular_beams
from ctxnav.observe.performance import PlanProgress, ProgressWindow, check_window
from ctxnav.observe.safety import paper_body_distances, paper_safety, safety, scan_clearances
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.footprint import Footprint
from ctxnav.world.robot import RobotDescription, default_robot

_PositiveTuple = tuple[float, ...]


class ObserverSettings(BaseModel):
    """Observer parameters (the paper's defaults); column names follow from the ranges and windows."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["paper", "exact"] = Field("paper", description="what the plain columns hold (see module doc)")
    od_yaw_bin_rad: float = Field(0.1, gt=0.0, le=math.pi, description="paper mode: density heading bin, rad")
    robot: RobotDescription = Field(default_factory=default_robot,
                                    description="footprint polygon and lidar mount (safety, narrowness)")
    r_width_m: float | None = Field(None, gt=0.0, description="narrowness divisor, m; None: the footprint width")
    a_max: float = Field(0.5, gt=0.0, description="braking deceleration, m/s²")
    v_max: float = Field(1.0, gt=0.0, description="speed that normalises performance, m/s")
    performance_window_s: float = Field(2.0, gt=0.0, description="window of column 'performance'")
    performance_short_window_s: float = Field(1.0, gt=0.0, description="window of 'performance_<T>s'")
    narrowness_ranges_m: _PositiveTuple = (1.0, 2.0, 3.0, 4.0)
    od_sizes_m: _PositiveTuple = (1.0, 2.0, 3.0, 4.0)
    od_front_sizes_m: _PositiveTuple = (1.0, 2.0)

    @model_validator(mode="after")
    def _check(self) -> ObserverSettings:
        """Reject empty, non-positive or duplicate metric variants (they name the columns)."""
        for name in ("narrowness_ranges_m", "od_sizes_m", "od_front_sizes_m"):
            values = getattr(self, name)
            if not values or not all(math.isfinite(v) and v > 0.0 for v in values):
                raise ValueError(f"{name} must be a non-empty list of positive numbers, got {list(values)}")
            if len({f"{v:g}" for v in values}) != len(values):
                raise ValueError(f"{name} has duplicate entries: {list(values)}")
        if f"{self.performance_short_window_s:g}" == f"{self.performance_window_s:g}":
            raise ValueError("performance_short_window_s must differ from performance_window_s")
        return self

    @property
    def footprint(self) -> Footprint:
        """The robot's footprint polygon."""
        return self.robot.polygon

    @property
    def narrowness_width_m(self) -> float:
        """The width that normalises narrowness: ``r_width_m``, else the footprint's width."""
        return self.r_width_m if self.r_width_m is not None else self.robot.polygon.width_m

    def density_windows(self) -> tuple[DensityWindow, ...]:
        """Return the obstacle-density windows: centred ones, then forward ones."""
        return (tuple(DensityWindow(s) for s in self.od_sizes_m)
                + tuple(DensityWindow(s, forward=True) for s in self.od_front_sizes_m))

    def mode_columns(self) -> tuple[str, ...]:
        """Return the plain columns whose value depends on the mode (each also has an ``_exact`` twin)."""
        return ("d_obs", "safety", *(f"narrowness_{r:g}m" for r in self.narrowness_ranges_m),
                *(w.name for w in self.density_windows()))

    def columns(self) -> tuple[str, ...]:
        """Return the metric column names, in the order ``ObserverSuite.observe`` returns them."""
        return ("d_obs", "safety", "scan_valid", "performance", f"performance_{self.performance_short_window_s:g}s",
                *(f"narrowness_{r:g}m" for r in self.narrowness_ranges_m),
                *(w.name for w in self.density_windows()),
                *(f"{c}_exact" for c in self.mode_columns()))


class ObserverSuite:
    """Compute the metrics of a control step (implements ``ctxnav.nav.mission.StepObserver``; rates: module doc)."""

    def __init__(self, settings: ObserverSettings | None = None) -> None:
        """Prepare the observers for ``settings`` (defaults: the paper's)."""
        self.settings = settings or ObserverSettings()
        st = self.settings
        self.columns = st.columns()
        self._polygon = np.ascontiguousarray(st.robot.polygon.vertices)
        self._lidar_pose = st.robot.lidar.pose
        self._windows = st.density_windows()
        self._narrow_ranges = st.narrowness_ranges_m
        self._paper = st.mode == "paper"
        self._yaw_bin = st.od_yaw_bin_rad
        # what depends on the scan geometry only (angle_min, increment, beams): the ±90° beams, the paper's body
        self._geometry_key: tuple[float, float, int] | None = None
        self._beams = (0, 0)
        self._body = np.zeros(0)
        self._no_body = np.zeros(0)  # exact mode: no paper clearance
        self._sampler: DensitySampler | None = None
        # the publication the held densities were computed on (kept, so its identity cannot be reused)
        self._held_costmap: PublishedCostmap | None = None
        self._held_od: tuple[list[float], list[float]] = ([], [])
        for window_s in (st.performance_window_s, st.performance_short_window_s):
            check_window(window_s, st.v_max)
        # one projection onto the plan per step feeds both performance windows
        self._progress = PlanProgress()
        self._perf = (ProgressWindow(float(st.performance_window_s), float(st.v_max)),
                      ProgressWindow(float(st.performance_short_window_s), float(st.v_max)))
        self._inv_width = 1.0 / st.narrowness_width_m

    def reset(self) -> None:
        """Forget the performance history and the held densities (start of a new run)."""
        self._progress.reset()
        self._held_costmap = None
        self._held_od = ([], [])
        for p in self._perf:
            p.reset()

    def _scan_geometry(self, scan: Scan) -> None:
        """Recompute the ±90° beam indices and the paper's body distance of every beam if the scan geometry changed."""
        key = (scan.angle_min_rad, scan.angle_increment_rad, scan.ranges.shape[0])
        if key != self._geometry_key:
            self._beams = perpendicular_beams(*key)
            self._body = paper_body_distances(*key)
            self._geometry_key = key

    def _density_sampler(self, resolution: float) -> DensitySampler:
        """Return the sampler for this costmap resolution, rebuilt only when the resolution changes."""
        sampler = self._sampler
        if sampler is None or abs(sampler.resolution - resolution) > 1e-9 * resolution:
            sampler = self._sampler = DensitySampler(self._windows, resolution)
        return sampler

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None,
                local_costmap: Costmap2D, *, contact: bool = False) -> dict[str, float]:
        """Return every metric of this step, keyed by column name.

        Args:
            t: time in seconds since the start of the run.
            state: robot pose (world frame) and measured velocity (``v`` forward m/s).
            scan: the lidar scan of this step (REP 117 ranges, lidar at the robot's lidar mount pose).
            plan: the global plan being followed, or None before the first plan.
            local_costmap: the local costmap (uint8 costmap_2d costs or int8 OccupancyGrid values); a
                ``PublishedCostmap`` seen before gives the densities held since its first call.
            contact: the footprint touches an obstacle this step (safety is then 0).

        Returns:
            ``{column: value}`` with exactly ``settings.columns()``. ``scan_valid`` is 1.0 when the scan
            has at least one return (``scan_has_return``), else 0.0; on such a scan ``d_obs`` and
            ``safety`` are NaN, not the 1.0 of an empty world (in contact safety stays 0: the contact is
            known without the lidar). Narrowness then reads the missing beams as open space, as ever.

        Raises:
            ObserverError: on a scan without ±90° beams, a malformed costmap or time going backwards.
        """
        pose = state.pose
        x = pose.x
        y = pose.y
        ranges = scan.ranges
        r_min = scan.range_min_m
        r_max = scan.range_max_m
        a_max = self.settings.a_max
        paper = self._paper

        lx, ly, lyaw = self._lidar_pose
        self._scan_geometry(scan)
        body = self._body if paper else self._no_body
        valid, d_exact, d_obs = scan_clearances(ranges, scan.angle_min_rad, scan.angle_increment_rad, r_min, r_max,
                                                self._polygon, lx, ly, lyaw, body)
        if valid:
            s_exact = 0.0 if contact else safety(state.v, d_exact, a_max)
            if paper:
                step_safety = 0.0 if contact else paper_safety(state.v, d_obs, a_max)
        else:
            # a blind lidar is not an empty world: no clearance, no safety from this scan (both modes)
            s_exact = step_safety = 0.0 if contact else math.nan
        if not paper:
            d_obs, step_safety = d_exact, s_exact
        values = [d_obs, step_safety, 1.0 if valid else 0.0]

        start, advance = self._progress.step(t, x, y, plan)
        values.append(self._perf[0].record(t, start, advance))
        values.append(self._perf[1].record(t, start, advance))

        left, right = self._beams
        r_left = float(ranges[left])
        r_right = float(ranges[right])
        d_left = beam_distance(r_left, r_min, r_max)
        d_right = beam_distance(r_right, r_min, r_max)
        inv_width = self._inv_width
        # `b if b < a else a` is min(a, b), NaN included (min keeps the first unless the second is smaller)
        narrow_exact = [((r if r < d_left else d_left) + (r if r < d_right else d_right)) * inv_width
                        for r in self._narrow_ranges]
        if paper:
            p_left = paper_beam_distance(r_left, r_min)
            p_right = paper_beam_distance(r_right, r_min)
            values += [((r if r < p_left else p_left) + (r if r < p_right else p_right)) / PAPER_WIDTH_M
                       for r in self._narrow_ranges]
        else:
            values += narrow_exact

        if local_costmap is self._held_costmap:
            # the publication of an earlier call: a subscriber's values until the next one
            od, od_exact = self._held_od
        else:
            od, od_exact = self._densities(local_costmap, x, y, pose.yaw)
            if isinstance(local_costmap, PublishedCostmap):
                self._held_costmap = local_costmap
                self._held_od = (od, od_exact)
        values += od
        values.append(d_exact)
        values.append(s_exact)
        values += narrow_exact
        values += od_exact
        return dict(zip(self.columns, values, strict=True))

    def _densities(self, costmap: Costmap2D, x: float, y: float, yaw: float) -> tuple[list[float], list[float]]:
        """Return the plain and the exact obstacle densities of the windows at (x, y, yaw)."""
        sampler = self._density_sampler(costmap.resolution)
        costs, ox, oy = costmap.costs, costmap.origin_x, costmap.origin_y
        if self._paper:
            yaw_b = round(yaw / self._yaw_bin) * self._yaw_bin
            exact_arr, paper_arr = sampler.densities_pair(costs, ox, oy, x, y, yaw, yaw_b)
            return paper_arr.tolist(), exact_arr.tolist()
        od = sampler.densities(costs, ox, oy, x, y, yaw).tolist()
        return od, od
