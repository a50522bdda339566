"""Record a mission's messages as a bag: a ROS 1 ``.bag`` or a ROS 2 bag directory (MCAP), with rosbags.

A transport hands over each message already serialised (genpy's bytes for ROS 1, CDR for ROS 2) with
the record time it should carry: the simulated robots record every message at the stamp of the control
cycle that published it, which is the order ``observe-bag`` and ``ctxnav live replay`` read it in. A bag
is complete only after ``close``: one that did not finish (an error, SIGINT) is removed, so nothing
half-written stays.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from ctxnav.live.errors import LiveError

ROS2_STORE = "ROS2_KILTED"
ADAPTATIONS_FILE = "adaptations.jsonl"  # the typestore giving message definitions and hashes of ROS 2 connections


def check_record_path(path: str | Path) -> Path:
    """Return the bag path if nothing is there yet and its directory exists.

    Raises:
        LiveError: the path exists or its parent directory does not.
    """
    out = Path(path)
    if out.exists():
        raise LiveError(f"{out}: --record: exists already (choose a new path; a bag is never overwritten)")
    if not out.parent.is_dir():
        raise LiveError(f"{out}: --record: directory {out.parent} does not exist")
    return out


class BagRecorder:
    """A bag being written: connections by topic, raw messages with their record times."""

    def __init__(self, path: str | Path, ros: Literal[1, 2]) -> None:
        """Open a new bag (``ros`` 1: a ``.bag`` file; 2: a bag directory with one MCAP file).

        Raises:
            LiveError: the path exists, or the bag cannot be created.
        """
        self.path = check_record_path(path)
        self.ros = ros
        self._connections: dict[str, Any] = {}
        self.count = 0
        try:
            if ros == 1:
                from rosbags.rosbag1 import Writer as Writer1

                self._writer: Any = Writer1(self.path)
            else:
                from rosbags.rosbag2 import StoragePlugin
                from rosbags.rosbag2 import Writer as Writer2
                from rosbags.typesys import Stores, get_typestore

                self._writer = Writer2(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
                self._typestore = get_typestore(getattr(Stores, ROS2_STORE))
            self._writer.open()
        except ImportError as err:
            raise LiveError(f"{self.path}: --record needs the 'rosbags' package (pip install ctxnav[bags])") from err
        except Exception as err:  # rosbags raises its own writer errors
            self._remove()
            raise LiveError(f"{self.path}: --record: cannot create the bag: {err}") from err

    def add_topic(self, topic: str, msgtype: str, *, msgdef: str | None = None, md5sum: str | None = None) -> None:
        """Declare a topic (``msgtype`` as ``pkg/msg/Name``; ROS 1: the message's text and MD5 from genpy)."""
        if topic in self._connections:
            return
        if self.ros == 1:
            self._connections[topic] = self._writer.add_connection(topic, msgtype, msgdef=msgdef, md5sum=md5sum)
        else:
            self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=self._typestore)

    def write(self, topic: str, stamp_ns: int, raw: bytes) -> None:
        """Write one serialised message at record time ``stamp_ns``."""
        self._writer.write(self._connections[topic], int(stamp_ns), raw)
        self.count += 1

    def close(self, keep: bool = True) -> None:
        """Finish the bag; with ``keep`` False (the mission did not end), remove it."""
        try:
            self._writer.close()
        finally:
            if not keep:
                self._remove()

    def _remove(self) -> None:
        if self.path.is_dir():
            shutil.rmtree(self.path, ignore_errors=True)
        else:
            self.path.unlink(missing_ok=True)


def write_node_outputs(out_dir: str | os.PathLike[str], live: Any) -> None:
    """Write a live node's rows, requests and log as ``ctxnav live replay`` does, plus ``adaptations.jsonl``.

    ``live`` is a ROS node of ``ctxnav.ros1.node`` or ``ctxnav.ros2.node``: ``core``, ``rows``,
    ``log_lines`` and ``outcomes`` (one per parameter set, with its result).
    """
    from ctxnav.live.core import LiveOutput
    from ctxnav.live.replay import _atomic, write_replay

    output = LiveOutput(tuple(live.rows), tuple(live.core.requests_sent), tuple(live.log_lines))
    write_replay(out_dir, live.core, output)
    outcomes: Sequence[dict[str, Any]] = live.outcomes
    lines = "".join(json.dumps(o, sort_keys=True) + "\n" for o in outcomes)
    _atomic(Path(out_dir) / ADAPTATIONS_FILE, lambda p: p.write_text(lines))
