"""ROS 2 messages to live-core records and back: no DDS, only the message classes.

Incoming (``ctxnav ros2 node``): sensor_msgs/LaserScan, nav_msgs/Odometry, nav_msgs/OccupancyGrid and
nav_msgs/Path become ``ctxnav.live`` records, stamped ``header.stamp.sec · 10⁹ + header.stamp.nanosec``.
Outgoing (``ctxnav ros2 sim``): ctxnav's scan, robot state, local costmap and plan become those messages
(the local costmap as Nav2's ``Costmap2DPublisher`` publishes it). The fields are filled and read by
``ctxnav.live.messages`` (as for ROS 1); this module gives it rosidl's classes, stamps and arrays.
"""

from __future__ import annotations

import array
import importlib.util

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Quaternion, TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Header, String

from ctxnav.live.messages import (
    BASE_FRAME,
    LASER_FRAME,
    MAP_FRAME,
    METRICS_STATUS,
    NS,
    ODOM_FRAME,
    MessageConverter,
    MessageTypes,
)
from ctxnav.live.reconfig_map import ParameterValue as Value
from ctxnav.ros2 import Ros2Error

__all__ = ["BASE_FRAME", "LASER_FRAME", "MAP_FRAME", "METRICS_STATUS", "NS", "ODOM_FRAME", "Clock", "DiagnosticArray",
           "LaserScan", "OccupancyGrid", "Odometry", "Path", "String", "clock_msg", "costmap_msg", "costmap_record",
           "diagnostics_msg", "json_msg", "msg_stamp_ns", "odom_msg", "odom_record", "parameter_msg", "plan_msg",
           "plan_record", "quaternion", "row_from_diagnostics", "scan_msg", "scan_record", "tf_available", "tf_msg",
           "time_msg"]


# --- what differs from ROS 1: the stamp, keyword-only quaternions, arrays as array.array ----------------


def _stamp_ns(header: Header) -> int:
    return int(header.stamp.sec) * NS + int(header.stamp.nanosec)


def _time(stamp_ns: int) -> Time:
    sec, nanosec = divmod(int(stamp_ns), NS)
    return Time(sec=sec, nanosec=nanosec)


def _quaternion(x: float, y: float, z: float, w: float) -> Quaternion:
    return Quaternion(x=x, y=y, z=z, w=w)


def _tf_message() -> type:
    from tf2_msgs.msg import TFMessage

    return TFMessage


def _ranges(ranges: np.ndarray) -> array.array:
    values = array.array("f")
    values.frombytes(ranges.tobytes())
    return values


def _cells(cells: np.ndarray) -> array.array:
    values = array.array("b")
    values.frombytes(cells.tobytes())
    return values


_CONVERTER = MessageConverter(MessageTypes(
    stamp_ns=_stamp_ns, time=_time, header=Header, quaternion=_quaternion, laser_scan=LaserScan,
    scan_ranges=_ranges, occupancy_grid=OccupancyGrid, grid_cells=_cells, odometry=Odometry,
    pose_stamped=PoseStamped, path=Path, transform_stamped=TransformStamped, tf_message=_tf_message, clock=Clock,
    diagnostic_array=DiagnosticArray, diagnostic_status=DiagnosticStatus, key_value=KeyValue, string=String))

msg_stamp_ns = _CONVERTER.msg_stamp_ns
time_msg = _CONVERTER.time_msg
quaternion = _CONVERTER.quaternion
scan_record = _CONVERTER.scan_record
odom_record = _CONVERTER.odom_record
costmap_record = _CONVERTER.costmap_record
plan_record = _CONVERTER.plan_record
clock_msg = _CONVERTER.clock_msg
scan_msg = _CONVERTER.scan_msg
odom_msg = _CONVERTER.odom_msg
tf_msg = _CONVERTER.tf_msg
costmap_msg = _CONVERTER.costmap_msg
plan_msg = _CONVERTER.plan_msg
diagnostics_msg = _CONVERTER.diagnostics_msg
json_msg = _CONVERTER.json_msg


def tf_available() -> bool:
    """Return whether tf2_msgs is installed (it has no PyPI wheel; a ROS installation provides it)."""
    return importlib.util.find_spec("tf2_msgs") is not None


def row_from_diagnostics(msg: DiagnosticArray) -> dict[str, str]:
    """Return the key/value pairs of the ctxnav status in a DiagnosticArray (values as text)."""
    for status in msg.status:
        if status.name == METRICS_STATUS:
            return {kv.key: kv.value for kv in status.values}
    raise Ros2Error(f"diagnostics: no status named {METRICS_STATUS!r}")


def parameter_msg(name: str, value: Value) -> Parameter:
    """Return an rcl_interfaces/Parameter for a bool, int, float or str value."""
    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    else:
        raise Ros2Error(f"parameter {name}: unsupported value type {type(value).__name__}")
    return Parameter(name=name, value=v)
