"""ROS 1 messages to live-core records and back: genpy message classes only, no master.

Incoming (``ctxnav ros1 node``): sensor_msgs/LaserScan, nav_msgs/Odometry, nav_msgs/OccupancyGrid and
nav_msgs/Path become ``ctxnav.live`` records, stamped ``header.stamp.secs · 10⁹ + header.stamp.nsecs``.
Outgoing (``ctxnav ros1 sim``): ctxnav's scan, robot state, local costmap and plan become those messages;
the costmap's costs go through costmap_2d's OccupancyGrid translation (``to_occupancy_grid_values``), as
``costmap_2d::Costmap2DPublisher`` publishes them.

The scan and grid classes here deserialise their arrays with numpy (genpy's ``deserialize_numpy``) and the
grid serialises its cells as one buffer: genpy's plain code packs a 500 × 500 grid cell by cell (about
10 ms) and rospy's ``numpy_msg`` calls ``ndarray.tostring``, which NumPy 2.3 removed. The wire format is
genpy's, byte for byte.
"""

from __future__ import annotations

import io
import json
import math
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np

from ctxnav.live import OCCUPANCY_GRID, CostmapInput, OdometryInput, PlanInput, ScanInput, yaw_from_quaternion
from ctxnav.nav.costmap import Costmap2D, to_occupancy_grid_values
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.bag import resolution_from_msg
from ctxnav.ros1.env import activate
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState

activate()

# after activate: Debian's ROS 1 Python
import genpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PoseStamped, Quaternion, TransformStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry, Path  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402
from std_msgs.msg import Header, String  # noqa: E402

NS = 1_000_000_000
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
MAP_FRAME = "map"
LASER_FRAME = "base_laser"  # published without a transform: the live core does no tf lookup
METRICS_STATUS = "ctxnav observers"
_UINT32 = struct.Struct("<I")


class NumpyLaserScan(LaserScan):
    """sensor_msgs/LaserScan whose ranges deserialise into a float32 array."""

    def deserialize(self, str: bytes) -> NumpyLaserScan:
        """Deserialise with numpy arrays."""
        return self.deserialize_numpy(str, np)


class NumpyOccupancyGrid(OccupancyGrid):
    """nav_msgs/OccupancyGrid whose cells (de)serialise as one int8 buffer."""

    def deserialize(self, str: bytes) -> NumpyOccupancyGrid:
        """Deserialise with an int8 array."""
        return self.deserialize_numpy(str, np)

    def serialize(self, buff: Any) -> None:
        """Write genpy's bytes: the header and info as genpy writes them, then the cells in one piece."""
        cells = np.ascontiguousarray(self.data, dtype=np.int8)
        data, self.data = self.data, ()
        try:
            head = io.BytesIO()
            OccupancyGrid.serialize(self, head)
        finally:
            self.data = data
        raw = head.getbuffer()
        buff.write(raw[:-4])  # genpy's data field is last: drop its zero length
        buff.write(_UINT32.pack(cells.size))
        buff.write(cells.tobytes())


# --- stamps ---------------------------------------------------------------------------------------


def msg_stamp_ns(header: Any) -> int:
    """Return a header's stamp as integer nanoseconds."""
    return int(header.stamp.secs) * NS + int(header.stamp.nsecs)


def time_msg(stamp_ns: int) -> genpy.Time:
    """Return a ROS 1 time for integer nanoseconds."""
    secs, nsecs = divmod(int(stamp_ns), NS)
    return genpy.Time(secs, nsecs)


def _header(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=time_msg(stamp_ns), frame_id=frame_id)


def quaternion(yaw: float) -> Quaternion:
    """Return the quaternion of a rotation by ``yaw`` about z."""
    return Quaternion(0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def serialize(msg: Any) -> bytes:
    """Return a message's ROS 1 wire bytes."""
    buff = io.BytesIO()
    msg.serialize(buff)
    return buff.getvalue()


# --- messages -> records ----------------------------------------------------------------------------


def scan_record(msg: LaserScan) -> ScanInput:
    """Return the record of a LaserScan (ranges as float32, as sent)."""
    return ScanInput(msg_stamp_ns(msg.header), np.asarray(msg.ranges, dtype=np.float32), float(msg.angle_min),
                     float(msg.angle_increment), float(msg.range_min), float(msg.range_max), msg.header.frame_id)


def odom_record(msg: Odometry) -> OdometryInput:
    """Return the record of an Odometry: planar pose, forward and yaw-rate twist."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return OdometryInput(msg_stamp_ns(msg.header), float(p.x), float(p.y), yaw_from_quaternion(q.x, q.y, q.z, q.w),
                         float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z), msg.header.frame_id)


def costmap_record(msg: OccupancyGrid) -> CostmapInput:
    """Return the record of an OccupancyGrid (int8 0..100, −1 unknown); the core checks its fields."""
    info = msg.info
    q = info.origin.orientation
    data = msg.data
    values = data if isinstance(data, np.ndarray) else np.frombuffer(bytes(data), dtype=np.int8) if isinstance(
        data, bytes | bytearray) else np.asarray(data, dtype=np.int8)
    return CostmapInput(msg_stamp_ns(msg.header), values, int(info.width), int(info.height),
                       resolution_from_msg(info.resolution),
                        float(info.origin.position.x), float(info.origin.position.y),
                        yaw_from_quaternion(q.x, q.y, q.z, q.w), OCCUPANCY_GRID, msg.header.frame_id)


def plan_record(msg: Path) -> PlanInput:
    """Return the record of a Path: one (x, y, yaw) row per pose; empty when the path is."""
    poses = np.array([(p.pose.position.x, p.pose.position.y,
                       yaw_from_quaternion(p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                                           p.pose.orientation.w)) for p in msg.poses],
                     dtype=np.float64).reshape(-1, 3)
    return PlanInput(msg_stamp_ns(msg.header), poses, msg.header.frame_id)


# --- ctxnav -> messages (the simulated robot) -----------------------------------------------------


def clock_msg(stamp_ns: int) -> Clock:
    """Return a rosgraph_msgs/Clock."""
    return Clock(clock=time_msg(stamp_ns))


def scan_msg(scan: Scan, stamp_ns: int, frame_id: str = LASER_FRAME) -> NumpyLaserScan:
    """Return a LaserScan of a ctxnav scan (REP 117 values kept: +inf no return)."""
    ranges = np.ascontiguousarray(scan.ranges, dtype=np.float32)
    n = ranges.size
    return NumpyLaserScan(header=_header(stamp_ns, frame_id), angle_min=float(scan.angle_min_rad),
                          angle_max=float(scan.angle_min_rad + scan.angle_increment_rad * max(n - 1, 0)),
                          angle_increment=float(scan.angle_increment_rad), time_increment=0.0, scan_time=0.0,
                          range_min=float(scan.range_min_m), range_max=float(scan.range_max_m),
                          ranges=ranges.tolist(), intensities=[])


def odom_msg(state: RobotState, stamp_ns: int) -> Odometry:
    """Return the Odometry of a robot state in the odom frame (body twist)."""
    msg = Odometry(header=_header(stamp_ns, ODOM_FRAME), child_frame_id=BASE_FRAME)
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(state.pose.x), float(state.pose.y)
    msg.pose.pose.orientation = quaternion(state.pose.yaw)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(state.v), float(state.w)
    return msg


def tf_msg(state: RobotState, stamp_ns: int) -> Any:
    """Return the tf2_msgs/TFMessage with the odom → base_link transform of a robot state."""
    from tf2_msgs.msg import TFMessage

    t = TransformStamped(header=_header(stamp_ns, ODOM_FRAME), child_frame_id=BASE_FRAME)
    t.transform.translation.x, t.transform.translation.y = float(state.pose.x), float(state.pose.y)
    t.transform.rotation = quaternion(state.pose.yaw)
    return TFMessage(transforms=[t])


def costmap_msg(costmap: Costmap2D, stamp_ns: int, frame_id: str = ODOM_FRAME) -> NumpyOccupancyGrid:
    """Return the OccupancyGrid costmap_2d publishes for these costs (row 0 at the lowest y)."""
    msg = NumpyOccupancyGrid(header=_header(stamp_ns, frame_id),
                             data=np.ascontiguousarray(to_occupancy_grid_values(costmap.costs)).ravel())
    info = msg.info
    info.map_load_time = time_msg(stamp_ns)
    info.resolution = float(costmap.resolution)
    info.width, info.height = int(costmap.costs.shape[1]), int(costmap.costs.shape[0])
    info.origin.position.x, info.origin.position.y = float(costmap.origin_x), float(costmap.origin_y)
    info.origin.orientation = quaternion(0.0)
    return msg


def plan_msg(plan: GlobalPlan | None, stamp_ns: int, frame_id: str = MAP_FRAME) -> Path:
    """Return the Path of a global plan (an empty path for no plan)."""
    header = _header(stamp_ns, frame_id)
    poses = []
    if plan is not None:
        for x, y, yaw in plan.poses:
            p = PoseStamped(header=header)
            p.pose.position.x, p.pose.position.y = float(x), float(y)
            p.pose.orientation = quaternion(float(yaw))
            poses.append(p)
    return Path(header=header, poses=poses)


# --- outputs of the live node -----------------------------------------------------------------------


def _text(value: Any) -> str:
    """Return a diagnostic value as text (floats with every digit repr keeps)."""
    if isinstance(value, float | np.floating):
        return repr(float(value))
    return str(value)


def diagnostics_msg(row: Mapping[str, Any], stamp_ns: int) -> DiagnosticArray:
    """Return one row as a DiagnosticArray with one status: every column as a key/value pair."""
    status = DiagnosticStatus(level=DiagnosticStatus.OK, name=METRICS_STATUS, hardware_id="ctxnav",
                              message=str(row.get("decision") or row.get("config", "")),
                              values=[KeyValue(key=str(k), value=_text(v)) for k, v in row.items()])
    return DiagnosticArray(header=_header(stamp_ns, ""), status=[status])


def json_msg(data: Mapping[str, Any]) -> String:
    """Return a std_msgs/String holding ``data`` as JSON."""
    return String(data=json.dumps(data, sort_keys=True, allow_nan=True))
