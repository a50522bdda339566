"""Plain input records of the live core: what a transport copies out of a ROS message, field by field.

Stamps are integer nanoseconds (``header.stamp.sec * 10**9 + header.stamp.nanosec``, sim time or wall
time); no record reads a clock. Each record turns itself into the observers' type (``Scan``,
``RobotState``, ``Costmap2D``, ``GlobalPlan``) with the checks ``ctxnav.observe.bag`` applies to the
same messages, so a live row and an ``observe-bag`` row of one message are computed from equal inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ctxnav.live.errors import LiveError
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose

OCCUPANCY_GRID = "occupancy_grid"  # nav_msgs/OccupancyGrid: int8, 0..100, -1 unknown
COSTMAP_2D = "costmap_2d"  # costmap_2d / nav2_msgs/Costmap costs: uint8, 0..255, 255 unknown
ENCODINGS = {OCCUPANCY_GRID: np.int8, COSTMAP_2D: np.uint8}
_ORIGIN_YAW_TOL_RAD = 1e-6  # as observe/bag.py: only axis-aligned grids


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Return the yaw in radians of a geometry_msgs/Quaternion (rotation about z, REP 103)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def stamp_ns(sec: int, nanosec: int) -> int:
    """Return a ROS stamp (seconds, nanoseconds) as integer nanoseconds."""
    return int(sec) * 1_000_000_000 + int(nanosec)


@dataclass(frozen=True, eq=False, slots=True)
class ScanInput:
    """A sensor_msgs/LaserScan: ranges in metres (REP 117: +inf no return, NaN invalid), angles in radians."""

    stamp_ns: int
    ranges: np.ndarray
    angle_min_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    frame_id: str = ""

    def to_scan(self) -> Scan:
        """Return the observers' ``Scan`` (float64 ranges, REP 117 values kept), as ``scan_from_msg`` does."""
        ranges = np.asarray(self.ranges, dtype=np.float64)
        if ranges.ndim != 1 or ranges.size == 0:
            raise LiveError(f"scan at {self.stamp_ns} ns: field 'ranges' must be a non-empty 1-D array, "
                            f"got shape {ranges.shape}")
        return Scan(ranges, float(self.angle_min_rad), float(self.angle_increment_rad), float(self.range_min_m),
                    float(self.range_max_m), self.stamp_ns * 1e-9)


@dataclass(frozen=True, slots=True)
class OdometryInput:
    """A nav_msgs/Odometry: pose (m, rad) and body twist (forward m/s, yaw rate rad/s)."""

    stamp_ns: int
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = 0.0
    w_radps: float = 0.0
    frame_id: str = ""

    def to_state(self) -> RobotState:
        """Return the observers' ``RobotState``, as ``state_from_msg`` does."""
        return RobotState(Pose(float(self.x_m), float(self.y_m), float(self.yaw_rad)), float(self.v_mps),
                          float(self.w_radps))


@dataclass(frozen=True, eq=False, slots=True)
class CostmapInput:
    """A local costmap: row-major cells (row 0 at the lowest y), cell size, origin of cell (0, 0).

    ``encoding`` is ``occupancy_grid`` (nav_msgs/OccupancyGrid int8 0..100, −1 unknown) or ``costmap_2d``
    (costmap_2d / nav2_msgs/Costmap uint8 0..255, 255 unknown). Both are observed as they are: the
    density observer counts a cell as occupied when its value is above 0 and never counts unknown, which
    classifies every cost exactly as its costmap_2d_publisher translation would.
    """

    stamp_ns: int
    data: np.ndarray
    width: int
    height: int
    resolution_m: float
    origin_x_m: float
    origin_y_m: float
    origin_yaw_rad: float = 0.0
    encoding: str = OCCUPANCY_GRID
    frame_id: str = ""

    def to_costmap(self) -> Costmap2D:
        """Return the observers' ``Costmap2D`` after the checks of ``costmap_from_msg``.

        Raises:
            LiveError: unknown encoding, rotated origin, data size not width × height, bad resolution.
        """
        where = f"costmap at {self.stamp_ns} ns"
        dtype = ENCODINGS.get(self.encoding)
        if dtype is None:
            raise LiveError(f"{where}: field 'encoding': unknown encoding {self.encoding!r} "
                            f"(use {OCCUPANCY_GRID} or {COSTMAP_2D})")
        if abs(self.origin_yaw_rad) > _ORIGIN_YAW_TOL_RAD:
            raise LiveError(f"{where}: field 'origin_yaw_rad': origin yaw {self.origin_yaw_rad:.6f} rad is not "
                            "supported (only axis-aligned grids)")
        width, height = int(self.width), int(self.height)
        data = np.asarray(self.data)
        if data.dtype != dtype:
            data = data.astype(dtype)
        if width <= 0 or height <= 0 or data.size != width * height:
            raise LiveError(f"{where}: field 'data': {data.size} cells for width {width} x height {height}")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0.0):
            raise LiveError(f"{where}: field 'resolution_m': must be > 0 m, got {self.resolution_m}")
        return Costmap2D(data.reshape(height, width), float(self.resolution_m), float(self.origin_x_m),
                         float(self.origin_y_m))


@dataclass(frozen=True, eq=False, slots=True)
class PlanInput:
    """A nav_msgs/Path: poses (N, 3) [x m, y m, yaw rad]; an empty path means "no plan"."""

    stamp_ns: int
    poses: np.ndarray
    frame_id: str = ""

    def to_plan(self) -> GlobalPlan | None:
        """Return the observers' ``GlobalPlan`` (None for an empty path), as ``plan_from_msg`` does."""
        poses = np.asarray(self.poses, dtype=np.float64)
        if poses.size == 0:
            return None
        if poses.ndim != 2 or poses.shape[1] != 3:
            raise LiveError(f"plan at {self.stamp_ns} ns: field 'poses' must have shape (N, 3), got {poses.shape}")
        return GlobalPlan(poses, self.stamp_ns * 1e-9)


InputRecord = ScanInput | OdometryInput | CostmapInput | PlanInput

