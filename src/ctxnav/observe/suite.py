"""All observers behind the mission's ``StepObserver`` protocol: one call per control step."""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.density import DensitySampler, DensityWindow
from ctxnav.observe.narrowness import beam_distance, perpendicular_beams
from ctxnav.observe.performance import PlanProgress, ProgressWindow, check_window
from ctxnav.observe.safety import clearance_kernel, safety, scan_has_return
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.footprint import Footprint
from ctxnav.world.robot import RobotDescription, default_robot

_PositiveTuple = tuple[float, ...]


class ObserverSettings(BaseModel):
    """Observer parameters (the paper's defaults); column names follow from the ranges and windows."""

    model_config = ConfigDict(extra="forbid", frozen=True)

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

    def columns(self) -> tuple[str, ...]:
        """Return the metric column names, in the order ``ObserverSuite.observe`` returns them."""
        return ("d_obs", "safety", "scan_valid", "performance", f"performance_{self.performance_short_window_s:g}s",
                *(f"narrowness_{r:g}m" for r in self.narrowness_ranges_m),
                *(w.name for w in self.density_windows()))


class ObserverSuite:
    """Compute every metric once per control step (implements ``ctxnav.nav.mission.StepObserver``)."""

    def __init__(self, settings: ObserverSettings | None = None) -> None:
        """Prepare the observers for ``settings`` (defaults: the paper's)."""
        self.settings = settings or ObserverSettings()
        st = self.settings
        self.columns = st.columns()
        self._polygon = np.ascontiguousarray(st.robot.polygon.vertices)
        self._lidar_pose = st.robot.lidar.pose
        self._windows = st.density_windows()
        self._narrow_ranges = st.narrowness_ranges_m
        self._narrow_names = tuple(f"narrowness_{r:g}m" for r in st.narrowness_ranges_m)
        self._od_names = tuple(w.name for w in self._windows)
        self._perf_names = ("performance", f"performance_{st.performance_short_window_s:g}s")
        self._beam_key: tuple[float, float, int] | None = None
        self._beams = (0, 0)
        self._sampler: DensitySampler | None = None
        for window_s in (st.performance_window_s, st.performance_short_window_s):
            check_window(window_s, st.v_max)
        # one projection onto the plan per step feeds both performance windows
        self._progress = PlanProgress()
        self._perf = (ProgressWindow(float(st.performance_window_s), float(st.v_max)),
                      ProgressWindow(float(st.performance_short_window_s), float(st.v_max)))
        self._inv_width = 1.0 / st.narrowness_width_m

    def reset(self) -> None:
        """Forget the performance history (start of a new run)."""
        self._progress.reset()
        for p in self._perf:
            p.reset()

    def _perpendicular(self, scan: Scan) -> tuple[int, int]:
        """Return the ±90° beam indices, recomputed only when the scan geometry changes."""
        key = (scan.angle_min_rad, scan.angle_increment_rad, scan.ranges.shape[0])
        if key != self._beam_key:
            self._beams = perpendicular_beams(*key)
            self._beam_key = key
        return self._beams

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
            local_costmap: the local costmap (uint8 costmap_2d costs or int8 OccupancyGrid values).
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

        lx, ly, lyaw = self._lidar_pose
        if scan_has_return(ranges, r_min, r_max):
            d_obs = clearance_kernel(ranges, scan.angle_min_rad, scan.angle_increment_rad, r_min, r_max,
                                     self._polygon, lx, ly, lyaw)
            step_safety = 0.0 if contact else safety(state.v, d_obs, self.settings.a_max)
            valid = 1.0
        else:
            # a blind lidar is not an empty world: no clearance, no safety from this scan
            d_obs = math.nan
            step_safety = 0.0 if contact else math.nan
            valid = 0.0
        out: dict[str, float] = {"d_obs": d_obs, "safety": step_safety, "scan_valid": valid}

        start, advance = self._progress.step(t, x, y, plan)
        out[self._perf_names[0]] = self._perf[0].record(t, start, advance)
        out[self._perf_names[1]] = self._perf[1].record(t, start, advance)

        left, right = self._perpendicular(scan)
        d_left = beam_distance(float(ranges[left]), r_min, r_max)
        d_right = beam_distance(float(ranges[right]), r_min, r_max)
        inv_width = self._inv_width
        for name, r in zip(self._narrow_names, self._narrow_ranges, strict=True):
            out[name] = (min(d_left, r) + min(d_right, r)) * inv_width

        sampler = self._density_sampler(local_costmap.resolution)
        od = sampler.densities(local_costmap.costs, local_costmap.origin_x, local_costmap.origin_y, x, y, pose.yaw)
        out.update(zip(self._od_names, od.tolist(), strict=True))
        return out
