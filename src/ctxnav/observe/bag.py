"""The observers offline: read a recorded ROS 1 ``.bag`` or ROS 2 bag directory and write the metric table.

Messages are read with ``rosbags`` (no ROS install). Time base: the bag's record timestamps; ``t`` is
seconds since the bag's first message. One row per scan, using the latest odometry, costmap and plan
recorded at or before the scan (messages recorded in the same nanosecond count as "before"); scans
before all four topics have arrived are dropped. The obstacle densities of a costmap message are computed
on the first row that uses it and held until the next message, as ``ctxnav.live`` does.

Frames: there is no tf lookup. The odometry pose, the costmap and the plan are taken to be in one frame
(true in simulation and when map→odom is the identity); the local costmap's own frame is normally the
odometry frame, so obstacle density is unaffected, while a map→odom offset shifts the plan projection
of performance (an arc-length difference, so a constant offset mostly cancels).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.costmap_publisher import PublishedCostmap
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.errors import BagError, ObserverError
from ctxnav.observe.suite import ObserverSettings, ObserverSuite
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose

SCAN_TYPE = "sensor_msgs/msg/LaserScan"
ODOM_TYPE = "nav_msgs/msg/Odometry"
GRID_TYPE = "nav_msgs/msg/OccupancyGrid"
PATH_TYPE = "nav_msgs/msg/Path"
_ORIGIN_YAW_TOL_RAD = 1e-6


def _yaw(q: Any) -> float:
    """Return the yaw of a geometry_msgs/Quaternion (rotation about z, REP 103)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def scan_from_msg(msg: Any) -> Scan:
    """Convert a sensor_msgs/LaserScan into a ``Scan`` (ranges as float64, REP 117 values kept)."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    return Scan(ranges, float(msg.angle_min), float(msg.angle_increment), float(msg.range_min),
                float(msg.range_max), _stamp_s(msg.header))


def state_from_msg(msg: Any) -> RobotState:
    """Convert a nav_msgs/Odometry into a ``RobotState`` (pose; v, w from the twist)."""
    p = msg.pose.pose
    return RobotState(Pose(float(p.position.x), float(p.position.y), _yaw(p.orientation)),
                      float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z))


def resolution_from_msg(value: float) -> float:
    """Return an OccupancyGrid's float32 resolution as the decimal it was configured as (0.01, not 0.0099999998).

    nav_msgs/MapMetaData carries the resolution as float32; costmap_2d's parameter was a double. The
    shortest decimal that rounds to the same float32 recovers it (within float32 precision, 6e-8 relative),
    so a grid at 0.01 m lines up with observer windows of whole centimetres as ctxnav's own costmaps do.
    """
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        return value
    return float(str(np.float32(value)))


def costmap_from_msg(msg: Any) -> Costmap2D:
    """Convert a nav_msgs/OccupancyGrid (0..100, -1 unknown) into a ``Costmap2D`` with int8 costs.

    Raises:
        ObserverError: if the origin is rotated, the data size does not match, or the geometry is bad.
    """
    info = msg.info
    yaw = _yaw(info.origin.orientation)
    if abs(yaw) > _ORIGIN_YAW_TOL_RAD:
        raise ObserverError(f"costmap origin yaw {yaw:.6f} rad is not supported (only axis-aligned grids)")
    width, height = int(info.width), int(info.height)
    data = np.asarray(msg.data, dtype=np.int8)
    if width <= 0 or height <= 0 or data.size != width * height:
        raise ObserverError(f"costmap data has {data.size} cells for width {width} x height {height}")
    if not (math.isfinite(info.resolution) and info.resolution > 0.0):
        raise ObserverError(f"costmap resolution must be > 0 m, got {info.resolution}")
    return Costmap2D(data.reshape(height, width), resolution_from_msg(info.resolution), float(info.origin.position.x),
                     float(info.origin.position.y))


def _published_from_msg(msg: Any) -> PublishedCostmap:
    """Convert a nav_msgs/OccupancyGrid into the publication the observers hold (stamped by its header)."""
    grid = costmap_from_msg(msg)
    return PublishedCostmap(grid.costs, grid.resolution, grid.origin_x, grid.origin_y, _stamp_s(msg.header))


def plan_from_msg(msg: Any) -> GlobalPlan | None:
    """Convert a nav_msgs/Path into a ``GlobalPlan`` (None for an empty path)."""
    if not msg.poses:
        return None
    poses = np.array([(p.pose.position.x, p.pose.position.y, _yaw(p.pose.orientation)) for p in msg.poses],
                     dtype=np.float64)
    return GlobalPlan(poses, _stamp_s(msg.header))


def _stamp_s(header: Any) -> float:
    """Return a std_msgs/Header stamp in seconds."""
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


class _Latest:
    """The latest message of a topic, deserialised and converted only when a scan needs it."""

    def __init__(self, topic: str, convert: Callable[[Any], Any]) -> None:
        """Start with no message; ``convert`` turns a deserialised message into the observer's type."""
        self.topic = topic
        self.convert = convert
        self.raw: tuple[bytes, str, int] | None = None  # rawdata, msgtype, timestamp ns
        self.value: Any = None
        self.fresh = False

    def set(self, raw: bytes, msgtype: str, stamp_ns: int) -> None:
        """Remember a newer message."""
        self.raw = (raw, msgtype, stamp_ns)
        self.fresh = False

    def get(self, deserialize: Callable[[bytes, str], Any]) -> Any:
        """Return the converted latest message."""
        if not self.fresh:
            assert self.raw is not None
            self.value = self.convert(deserialize(self.raw[0], self.raw[1]))
            self.fresh = True
        return self.value


def _resolve(bag_path: Path) -> Path:
    """Return the path AnyReader should open: a ``.bag`` file or a rosbag2 directory."""
    if not bag_path.exists():
        raise BagError(f"{bag_path}: no such bag file or directory")
    if bag_path.is_file() and bag_path.suffix != ".bag" and (bag_path.parent / "metadata.yaml").is_file():
        # a rosbag2 storage file (.db3/.mcap) given directly: open its bag directory
        return bag_path.parent
    if bag_path.is_file() and bag_path.suffix != ".bag":
        raise BagError(f"{bag_path}: not a ROS 1 bag (.bag) nor a ROS 2 bag directory (with metadata.yaml)")
    return bag_path


def _write_parquet_atomic(df: pd.DataFrame, out: Path) -> None:
    """Write ``df`` to ``out`` through a temporary file in the same directory and an atomic rename."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        df.to_parquet(tmp, index=False)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def observe_bag(bag_path: str | os.PathLike, out_parquet: str | os.PathLike, *, scan_topic: str = "/scan",
                odom_topic: str = "/odom", costmap_topic: str = "/move_base/local_costmap/costmap",
                plan_topic: str = "/move_base/NavfnROS/plan",
                settings: ObserverSettings | None = None) -> pd.DataFrame:
    """Run the observers over a recorded bag and write one row per scan to a Parquet file.

    Args:
        bag_path: a ROS 1 ``.bag`` file or a ROS 2 bag directory.
        out_parquet: the Parquet file to write (atomically; parent directories are created).
        scan_topic: sensor_msgs/LaserScan topic.
        odom_topic: nav_msgs/Odometry topic.
        costmap_topic: nav_msgs/OccupancyGrid topic of the local costmap.
        plan_topic: nav_msgs/Path topic of the global plan.
        settings: observer settings (default ``ObserverSettings()``).

    Returns:
        The table written: ``t, x, y, yaw, v, w``, the observer columns, and ``stamp_ns`` (record time).

    Raises:
        BagError: one line naming the bag if it is missing, unreadable, empty, lacks a topic, holds an
            unexpected message type or a malformed message, or gives no row.
    """
    path = _resolve(Path(bag_path))
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
    except ImportError as err:
        raise BagError(f"{path}: reading bags needs the 'rosbags' package "
                       "(pip install ctxnav[bags])") from err
    suite = ObserverSuite(settings)
    wanted = {scan_topic: SCAN_TYPE, odom_topic: ODOM_TYPE, costmap_topic: GRID_TYPE, plan_topic: PATH_TYPE}
    try:
        with AnyReader([path]) as reader:
            _check_topics(path, reader, wanted)
            rows = _rows(path, reader, suite, scan_topic, odom_topic, costmap_topic, plan_topic)
    except BagError:
        raise
    except (AnyReaderError, OSError, ValueError, KeyError, EOFError) as err:
        raise BagError(f"{path}: cannot read bag: {err}") from err
    if not rows:
        raise BagError(f"{path}: no scan on {scan_topic} comes after a message on each of {odom_topic}, "
                       f"{costmap_topic} and {plan_topic}")
    columns = ["t", "x", "y", "yaw", "v", "w", *suite.columns, "stamp_ns"]
    df = pd.DataFrame.from_records(rows, columns=columns)
    df["stamp_ns"] = df["stamp_ns"].astype(np.int64)
    out = Path(out_parquet)
    try:
        _write_parquet_atomic(df, out)
    except OSError as err:
        raise BagError(f"{path}: cannot write {out}: {err.strerror or err}") from err
    return df


def _check_topics(path: Path, reader: Any, wanted: dict[str, str]) -> None:
    """Raise BagError unless every wanted topic exists with its message type and has messages."""
    topics = reader.topics
    if not topics or reader.message_count == 0:
        raise BagError(f"{path}: bag is empty (no messages)")
    listing = ", ".join(f"{name} [{info.msgtype}]" for name, info in sorted(topics.items()))
    for topic, msgtype in wanted.items():
        info = topics.get(topic)
        if info is None:
            raise BagError(f"{path}: topic {topic} not in bag; it has: {listing}")
        if info.msgtype != msgtype:
            raise BagError(f"{path}: topic {topic} has type {info.msgtype}, expected {msgtype}")
        if info.msgcount == 0:
            raise BagError(f"{path}: topic {topic} has no messages")


def _rows(path: Path, reader: Any, suite: ObserverSuite, scan_topic: str, odom_topic: str,
          costmap_topic: str, plan_topic: str) -> list[tuple]:
    """Return one row per scan that has odometry, a costmap and a plan at or before it."""
    latest = {odom_topic: _Latest(odom_topic, state_from_msg),
              costmap_topic: _Latest(costmap_topic, _published_from_msg),
              plan_topic: _Latest(plan_topic, plan_from_msg)}
    odom, grid, plan = latest[odom_topic], latest[costmap_topic], latest[plan_topic]
    connections = [c for c in reader.connections if c.topic in latest or c.topic == scan_topic]
    start_ns = reader.start_time
    rows: list[tuple] = []
    pending: list[tuple[bytes, str, int]] = []  # scans of the current timestamp, observed once it is complete

    def deserialize(raw: bytes, msgtype: str) -> Any:
        """Deserialise one raw message with the bag's own type definitions."""
        return reader.deserialize(raw, msgtype)

    def flush() -> None:
        """Observe the scans of the timestamp just completed (their same-stamp odometry already read)."""
        for raw, msgtype, stamp_ns in pending:
            if odom.raw is None or grid.raw is None or plan.raw is None:
                continue
            topic = scan_topic
            try:
                scan = scan_from_msg(deserialize(raw, msgtype))
                topic = odom_topic
                state = odom.get(deserialize)
                topic = costmap_topic
                costmap = grid.get(deserialize)
                topic = plan_topic
                gplan = plan.get(deserialize)
                topic = scan_topic
                t = (stamp_ns - start_ns) * 1e-9
                metrics = suite.observe(t, state, scan, gplan, costmap)
            except ObserverError as err:
                raise BagError(f"{path}: {topic} at t={(stamp_ns - start_ns) * 1e-9:.3f} s: {err}") from err
            except (AttributeError, TypeError, ValueError) as err:
                raise BagError(f"{path}: malformed message on {topic}: {err}") from err
            p = state.pose
            values = (metrics[c] for c in suite.columns)
            rows.append((t, p.x, p.y, p.yaw, state.v, state.w, *values, stamp_ns))
        pending.clear()

    current_ns = None
    for conn, stamp_ns, raw in reader.messages(connections=connections):
        if stamp_ns != current_ns:
            flush()
            current_ns = stamp_ns
        if conn.topic == scan_topic:
            pending.append((raw, conn.msgtype, stamp_ns))
        else:
            latest[conn.topic].set(raw, conn.msgtype, stamp_ns)
    flush()
    return rows
