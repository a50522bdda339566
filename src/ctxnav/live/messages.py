"""The fields of ROS's navigation messages, filled from ctxnav objects and read into live records, for either ROS.

ROS 1 (genpy) and ROS 2 (rosidl) messages have the same fields (sensor_msgs/LaserScan, nav_msgs/Odometry,
nav_msgs/OccupancyGrid, nav_msgs/Path, diagnostic_msgs/DiagnosticArray...); they differ in the stamp
(``secs``/``nsecs`` against ``sec``/``nanosec``), in how a quaternion is built and in the container of an
array field. A transport describes those in a ``MessageTypes`` (its message classes and a few functions)
and gets a ``MessageConverter`` doing the rest; nothing here imports ROS.

The costmap's costs go through costmap_2d's OccupancyGrid translation (``to_occupancy_grid_values``), as
``costmap_2d::Costmap2DPublisher`` publishes them.
"""

from __future__ import annotations

import array
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctxnav.live.records import OCCUPANCY_GRID, CostmapInput, OdometryInput, PlanInput, ScanInput, yaw_from_quaternion
from ctxnav.nav.costmap import Costmap2D, to_occupancy_grid_values
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.bag import resolution_from_msg
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState

NS = 1_000_000_000
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
MAP_FRAME = "map"
LASER_FRAME = "base_laser"  # published without a transform: the live core does no tf lookup
METRICS_STATUS = "ctxnav observers"


def float32_values(values: Any) -> np.ndarray:
    """Return an array field's values as float32 (no copy for a float32 array or an ``array.array('f')``)."""
    if isinstance(values, array.array):
        return np.frombuffer(values, dtype=np.float32)
    return np.asarray(values, dtype=np.float32)


def int8_values(values: Any) -> np.ndarray:
    """Return an int8[] field's values as int8 (no copy for an int8 array, bytes or an ``array.array('b')``)."""
    if isinstance(values, np.ndarray):
        return values if values.dtype == np.int8 else np.asarray(values, dtype=np.int8)
    if isinstance(values, bytes | bytearray | array.array):
        return np.frombuffer(values, dtype=np.int8)
    return np.asarray(values, dtype=np.int8)


@dataclass(frozen=True, slots=True)
class MessageTypes:
    """One ROS's message classes and the few functions in which its messages differ."""

    stamp_ns: Callable[[Any], int]  # header -> integer nanoseconds
    time: Callable[[int], Any]  # integer nanoseconds -> the ROS time type
    header: type
    quaternion: Callable[[float, float, float, float], Any]  # x, y, z, w -> geometry_msgs/Quaternion
    laser_scan: Callable[..., Any]  # sensor_msgs/LaserScan from its fields
    scan_ranges: Callable[[np.ndarray], Any]  # float32 ranges -> the ranges field
    occupancy_grid: Callable[..., Any]  # nav_msgs/OccupancyGrid from its fields
    grid_cells: Callable[[np.ndarray], Any]  # int8 cells -> the data field
    odometry: type
    pose_stamped: type
    path: type
    transform_stamped: type
    tf_message: Callable[[], type]  # tf2_msgs/TFMessage, imported when first needed (ROS 2 may lack it)
    clock: type
    diagnostic_array: type
    diagnostic_status: type
    key_value: type
    string: type


def _text(value: Any) -> str:
    """Return a diagnostic value as text (floats with every digit repr keeps)."""
    if isinstance(value, float | np.floating):
        return repr(float(value))
    return str(value)


class MessageConverter:
    """ROS messages to live-core records and ctxnav objects to ROS messages, for the classes of ``types``."""

    def __init__(self, types: MessageTypes) -> None:
        """Convert with these message classes."""
        self.types = types

    # --- stamps ---------------------------------------------------------------------------------

    def msg_stamp_ns(self, header: Any) -> int:
        """Return a header's stamp as integer nanoseconds."""
        return self.types.stamp_ns(header)

    def time_msg(self, stamp_ns: int) -> Any:
        """Return the ROS time of integer nanoseconds."""
        return self.types.time(stamp_ns)

    def _header(self, stamp_ns: int, frame_id: str) -> Any:
        return self.types.header(stamp=self.types.time(stamp_ns), frame_id=frame_id)

    def quaternion(self, yaw: float) -> Any:
        """Return the quaternion of a rotation by ``yaw`` about z."""
        return self.types.quaternion(0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))

    # --- messages -> records --------------------------------------------------------------------

    def scan_record(self, msg: Any) -> ScanInput:
        """Return the record of a LaserScan (ranges as float32, as sent)."""
        return ScanInput(self.types.stamp_ns(msg.header), float32_values(msg.ranges), float(msg.angle_min),
                         float(msg.angle_increment), float(msg.range_min), float(msg.range_max), msg.header.frame_id)

    def odom_record(self, msg: Any) -> OdometryInput:
        """Return the record of an Odometry: planar pose, forward and yaw-rate twist."""
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        return OdometryInput(self.types.stamp_ns(msg.header), float(p.x), float(p.y),
                             yaw_from_quaternion(q.x, q.y, q.z, q.w), float(msg.twist.twist.linear.x),
                             float(msg.twist.twist.angular.z), msg.header.frame_id)

    def costmap_record(self, msg: Any) -> CostmapInput:
        """Return the record of an OccupancyGrid (int8 0..100, −1 unknown); the core checks its fields."""
        info = msg.info
        q = info.origin.orientation
        return CostmapInput(self.types.stamp_ns(msg.header), int8_values(msg.data), int(info.width),
                            int(info.height), resolution_from_msg(info.resolution), float(info.origin.position.x),
                            float(info.origin.position.y), yaw_from_quaternion(q.x, q.y, q.z, q.w), OCCUPANCY_GRID,
                            msg.header.frame_id)

    def plan_record(self, msg: Any) -> PlanInput:
        """Return the record of a Path: one (x, y, yaw) row per pose; empty when the path is."""
        poses = np.array([(p.pose.position.x, p.pose.position.y,
                           yaw_from_quaternion(p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                                               p.pose.orientation.w)) for p in msg.poses],
                         dtype=np.float64).reshape(-1, 3)
        return PlanInput(self.types.stamp_ns(msg.header), poses, msg.header.frame_id)

    # --- ctxnav -> messages (the simulated robot) -----------------------------------------------

    def clock_msg(self, stamp_ns: int) -> Any:
        """Return a rosgraph_msgs/Clock."""
        return self.types.clock(clock=self.types.time(stamp_ns))

    def scan_msg(self, scan: Scan, stamp_ns: int, frame_id: str = LASER_FRAME) -> Any:
        """Return a LaserScan of a ctxnav scan (REP 117 values kept: +inf no return)."""
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float32)
        n = ranges.size
        return self.types.laser_scan(
            header=self._header(stamp_ns, frame_id), angle_min=float(scan.angle_min_rad),
            angle_max=float(scan.angle_min_rad + scan.angle_increment_rad * max(n - 1, 0)),
            angle_increment=float(scan.angle_increment_rad), time_increment=0.0, scan_time=0.0,
            range_min=float(scan.range_min_m), range_max=float(scan.range_max_m),
            ranges=self.types.scan_ranges(ranges))

    def odom_msg(self, state: RobotState, stamp_ns: int) -> Any:
        """Return the Odometry of a robot state in the odom frame (body twist)."""
        msg = self.types.odometry(header=self._header(stamp_ns, ODOM_FRAME), child_frame_id=BASE_FRAME)
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(state.pose.x), float(state.pose.y)
        msg.pose.pose.orientation = self.quaternion(state.pose.yaw)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(state.v), float(state.w)
        return msg

    def tf_msg(self, state: RobotState, stamp_ns: int) -> Any:
        """Return the tf2_msgs/TFMessage with the odom → base_link transform of a robot state."""
        t = self.types.transform_stamped(header=self._header(stamp_ns, ODOM_FRAME), child_frame_id=BASE_FRAME)
        t.transform.translation.x, t.transform.translation.y = float(state.pose.x), float(state.pose.y)
        t.transform.rotation = self.quaternion(state.pose.yaw)
        return self.types.tf_message()(transforms=[t])

    def costmap_msg(self, costmap: Costmap2D, stamp_ns: int, frame_id: str = ODOM_FRAME) -> Any:
        """Return the OccupancyGrid costmap_2d publishes for these costs (row 0 at the lowest y)."""
        cells = np.ascontiguousarray(to_occupancy_grid_values(costmap.costs)).ravel()
        msg = self.types.occupancy_grid(header=self._header(stamp_ns, frame_id), data=self.types.grid_cells(cells))
        info = msg.info
        info.map_load_time = self.types.time(stamp_ns)
        info.resolution = float(costmap.resolution)
        info.width, info.height = int(costmap.costs.shape[1]), int(costmap.costs.shape[0])
        info.origin.position.x, info.origin.position.y = float(costmap.origin_x), float(costmap.origin_y)
        info.origin.orientation = self.quaternion(0.0)
        return msg

    def plan_msg(self, plan: GlobalPlan | None, stamp_ns: int, frame_id: str = MAP_FRAME) -> Any:
        """Return the Path of a global plan (an empty path for no plan)."""
        header = self._header(stamp_ns, frame_id)
        poses = []
        if plan is not None:
            for x, y, yaw in plan.poses:
                p = self.types.pose_stamped(header=header)
                p.pose.position.x, p.pose.position.y = float(x), float(y)
                p.pose.orientation = self.quaternion(float(yaw))
                poses.append(p)
        return self.types.path(header=header, poses=poses)

    # --- outputs of the live node ---------------------------------------------------------------

    def diagnostics_msg(self, row: Mapping[str, Any], stamp_ns: int) -> Any:
        """Return one row as a DiagnosticArray with one status: every column as a key/value pair."""
        t = self.types
        status = t.diagnostic_status(level=t.diagnostic_status.OK, name=METRICS_STATUS, hardware_id="ctxnav",
                                     message=str(row.get("decision") or row.get("config", "")),
                                     values=[t.key_value(key=str(k), value=_text(v)) for k, v in row.items()])
        return t.diagnostic_array(header=self._header(stamp_ns, ""), status=[status])

    def json_msg(self, data: Mapping[str, Any]) -> Any:
        """Return a std_msgs/String holding ``data`` as JSON."""
        return self.types.string(data=json.dumps(data, sort_keys=True, allow_nan=True))
