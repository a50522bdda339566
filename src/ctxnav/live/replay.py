"""Offline replay: feed a recorded ROS bag through the live core; write its rows and the requests it would send.

Messages are read with ``rosbags`` and converted with ``ctxnav.observe.bag``'s converters; each record is
stamped with the bag's record time and ``t = 0`` is the bag's first message, as ``observe-bag`` does, so the
observer columns of the two tables are computed from the same inputs.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ctxnav.live.core import LiveCore, LiveOutput
from ctxnav.live.errors import LiveError
from ctxnav.live.records import CostmapInput, InputRecord, OdometryInput, PlanInput, ScanInput
from ctxnav.observe.bag import (
    GRID_TYPE,
    ODOM_TYPE,
    PATH_TYPE,
    SCAN_TYPE,
    costmap_from_msg,
    plan_from_msg,
    scan_from_msg,
    state_from_msg,
)
from ctxnav.observe.bag import _resolve as resolve_bag_path  # the same paths observe-bag opens
from ctxnav.observe.errors import BagError, ObserverError

ROWS_FILE = "metrics.parquet"
REQUESTS_FILE = "requests.jsonl"
LOG_FILE = "log.txt"
DEFAULT_TOPICS = {"scan": "/scan", "odom": "/odom", "costmap": "/move_base/local_costmap/costmap",
                  "plan": "/move_base/NavfnROS/plan"}


def scan_record(msg: Any, stamp_ns: int) -> ScanInput:
    """Return the record of a sensor_msgs/LaserScan."""
    s = scan_from_msg(msg)
    return ScanInput(stamp_ns, s.ranges, s.angle_min_rad, s.angle_increment_rad, s.range_min_m, s.range_max_m,
                     str(msg.header.frame_id))


def odometry_record(msg: Any, stamp_ns: int) -> OdometryInput:
    """Return the record of a nav_msgs/Odometry."""
    st = state_from_msg(msg)
    return OdometryInput(stamp_ns, st.pose.x, st.pose.y, st.pose.yaw, st.v, st.w, str(msg.header.frame_id))


def costmap_record(msg: Any, stamp_ns: int) -> CostmapInput:
    """Return the record of a nav_msgs/OccupancyGrid (checked by ``costmap_from_msg``)."""
    cm = costmap_from_msg(msg)
    return CostmapInput(stamp_ns, cm.costs.ravel(), cm.size_x, cm.size_y, cm.resolution, cm.origin_x, cm.origin_y,
                        frame_id=str(msg.header.frame_id))


def plan_record(msg: Any, stamp_ns: int) -> PlanInput:
    """Return the record of a nav_msgs/Path (no poses: an empty plan)."""
    plan = plan_from_msg(msg)
    poses = plan.poses if plan is not None else np.zeros((0, 3))
    return PlanInput(stamp_ns, poses, str(msg.header.frame_id))


_CONVERTERS = {"scan": (SCAN_TYPE, scan_record), "odom": (ODOM_TYPE, odometry_record),
               "costmap": (GRID_TYPE, costmap_record), "plan": (PATH_TYPE, plan_record)}


def bag_records(bag_path: str | os.PathLike[str], topics: dict[str, str] | None = None
                ) -> tuple[int, Iterator[InputRecord]]:
    """Return the bag's start time (ns) and an iterator of its records in record order.

    Raises:
        LiveError: one line naming the bag: missing, unreadable, a topic missing or of another type.
    """
    try:
        path = resolve_bag_path(Path(bag_path))
    except BagError as err:
        raise LiveError(str(err)) from None
    names = {**DEFAULT_TOPICS, **(topics or {})}
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as err:
        raise LiveError(f"{path}: reading bags needs the 'rosbags' package (pip install ctxnav[bags])") from err
    reader = AnyReader([path])
    try:
        reader.open()
    except Exception as err:  # rosbags raises several reader errors for a bad file
        raise LiveError(f"{path}: cannot read bag: {err}") from err
    by_topic = {}
    present = reader.topics
    for kind, topic in names.items():
        info = present.get(topic)
        msgtype, convert = _CONVERTERS[kind]
        if info is None:
            reader.close()
            raise LiveError(f"{path}: topic {topic} not in bag; it has: "
                            + ", ".join(f"{n} [{i.msgtype}]" for n, i in sorted(present.items())))
        if info.msgtype != msgtype:
            reader.close()
            raise LiveError(f"{path}: topic {topic} has type {info.msgtype}, expected {msgtype}")
        by_topic[topic] = convert
    start = int(reader.start_time)

    def records() -> Iterator[InputRecord]:
        try:
            connections = [c for c in reader.connections if c.topic in by_topic]
            for conn, stamp, raw in reader.messages(connections=connections):
                try:
                    yield by_topic[conn.topic](reader.deserialize(raw, conn.msgtype), int(stamp))
                except ObserverError as err:
                    raise LiveError(f"{path}: {conn.topic} at t={(stamp - start) * 1e-9:.3f} s: {err}") from err
                except (AttributeError, TypeError, ValueError) as err:
                    raise LiveError(f"{path}: malformed message on {conn.topic}: {err}") from err
        finally:
            reader.close()

    return start, records()


def replay(core: LiveCore, records: Iterator[InputRecord]) -> LiveOutput:
    """Push every record through the core, then flush; return everything it produced."""
    return core.push_all(records)


def rows_frame(core: LiveCore, output: LiveOutput) -> pd.DataFrame:
    """Return the rows as a table with the core's columns (``stamp_ns`` as int64)."""
    df = pd.DataFrame.from_records(list(output.rows), columns=list(core.columns))
    df["stamp_ns"] = df["stamp_ns"].astype(np.int64)
    return df


def write_replay(out_dir: str | os.PathLike[str], core: LiveCore, output: LiveOutput) -> pd.DataFrame:
    """Write ``metrics.parquet``, ``requests.jsonl`` and ``log.txt`` into a new or empty directory.

    Raises:
        LiveError: ``out_dir`` exists and is not an empty directory, or cannot be written.
    """
    out = check_out_dir(out_dir)
    df = rows_frame(core, output)
    try:
        out.mkdir(parents=True, exist_ok=True)
        _atomic(out / ROWS_FILE, lambda p: df.to_parquet(p, index=False))
        lines = "".join(json.dumps(r.to_dict(), sort_keys=True) + "\n" for r in output.requests)
        _atomic(out / REQUESTS_FILE, lambda p: p.write_text(lines))
        _atomic(out / LOG_FILE, lambda p: p.write_text("".join(f"{line}\n" for line in output.log)))
    except OSError as err:
        raise LiveError(f"{out}: cannot write ({err.strerror or err})") from err
    return df


def check_out_dir(out_dir: str | os.PathLike[str]) -> Path:
    """Return ``out_dir`` as a path if it is new or an empty directory.

    Raises:
        LiveError: it exists and is a file or a directory with entries.
    """
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise LiveError(f"{out}: output directory exists and is not empty (choose a new or empty directory)")
    return out


def read_requests(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a ``requests.jsonl`` file back as plain records."""
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def _atomic(path: Path, write: Any) -> None:
    """Write ``path`` through a temporary file and an atomic rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise

