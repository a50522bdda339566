"""ROS 1 messages to live-core records and back: genpy message classes only, no master.

Incoming (``ctxnav ros1 node``): sensor_msgs/LaserScan, nav_msgs/Odometry, nav_msgs/OccupancyGrid and
nav_msgs/Path become ``ctxnav.live`` records, stamped ``header.stamp.secs · 10⁹ + header.stamp.nsecs``.
Outgoing (``ctxnav ros1 sim``): ctxnav's scan, robot state, local costmap and plan become those messages.
The fields are filled and read by ``ctxnav.live.messages`` (as for ROS 2); this module gives it genpy's
classes, stamps and arrays.

The scan and grid classes here deserialise their arrays with numpy (genpy's ``deserialize_numpy``) and the
grid serialises its cells as one buffer: genpy's plain code packs a 500 × 500 grid cell by cell (about
10 ms) and rospy's ``numpy_msg`` calls ``ndarray.tostring``, which NumPy 2.3 removed. The wire format is
genpy's, byte for byte.
"""

from __future__ import annotations

import functools
import io
import struct
from typing import Any

import numpy as np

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
from ctxnav.ros1.env import activate

activate()

# after activate: Debian's ROS 1 Python
import genpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PoseStamped, Quaternion, TransformStamped  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry, Path  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402
from std_msgs.msg import Header, String  # noqa: E402

__all__ = ["BASE_FRAME", "LASER_FRAME", "MAP_FRAME", "METRICS_STATUS", "NS", "ODOM_FRAME", "Clock", "DiagnosticArray",
           "LaserScan", "NumpyLaserScan", "NumpyOccupancyGrid", "OccupancyGrid", "Odometry", "Path", "String",
           "clock_msg", "costmap_msg", "costmap_record", "diagnostics_msg", "json_msg", "msg_stamp_ns", "odom_msg",
           "odom_record", "plan_msg", "plan_record", "quaternion", "scan_msg", "scan_record", "serialize", "tf_msg",
           "time_msg"]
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


# --- what differs from ROS 2: the stamp, the ranges as a list, the cells as one buffer ------------------


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.secs) * NS + int(header.stamp.nsecs)


def _time(stamp_ns: int) -> genpy.Time:
    secs, nsecs = divmod(int(stamp_ns), NS)
    return genpy.Time(secs, nsecs)


def _tf_message() -> type:
    from tf2_msgs.msg import TFMessage

    return TFMessage


def _ranges(ranges: np.ndarray) -> list[float]:
    return ranges.tolist()


def _cells(cells: np.ndarray) -> np.ndarray:
    return cells  # NumpyOccupancyGrid writes the array in one piece


_CONVERTER = MessageConverter(MessageTypes(
    stamp_ns=_stamp_ns, time=_time, header=Header, quaternion=Quaternion,
    laser_scan=functools.partial(NumpyLaserScan, intensities=[]), scan_ranges=_ranges,
    occupancy_grid=NumpyOccupancyGrid, grid_cells=_cells, odometry=Odometry, pose_stamped=PoseStamped, path=Path,
    transform_stamped=TransformStamped, tf_message=_tf_message, clock=Clock, diagnostic_array=DiagnosticArray,
    diagnostic_status=DiagnosticStatus, key_value=KeyValue, string=String))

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


def serialize(msg: Any) -> bytes:
    """Return a message's ROS 1 wire bytes."""
    buff = io.BytesIO()
    msg.serialize(buff)
    return buff.getvalue()
