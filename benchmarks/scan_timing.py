"""One scan through a ROS node's deserialisation, conversion and live core, against the observers alone.

Shared by ``bench_ros1`` and ``bench_ros2``: each gives its wire format (how a scan, its odometry and a
500 × 500 local costmap at 0.01 m become bytes and come back as messages) and its record conversions; the
inputs, the core (``bench_live``'s mros_qm over the 16 configurations) and the interleaved timing are the
same for both. Every scan brings a costmap (an upper bound: costmap_2d publishes at half the scan rate).
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np


@dataclass(frozen=True)
class WireFormat:
    """A ROS's messages and their bytes: its ``convert`` module, its OccupancyGrid, (de)serialisation."""

    convert: ModuleType  # ctxnav.ros1.convert or ctxnav.ros2.convert (the same functions)
    occupancy_grid: Callable[[np.ndarray], Any]  # int8 cell values -> an OccupancyGrid message holding them
    serialize: Callable[[Any], bytes]
    deserialize: tuple[Callable[[bytes], Any], Callable[[bytes], Any], Callable[[bytes], Any]]  # scan, odom, grid

    def encode(self, step: Any) -> tuple[bytes, bytes, bytes]:
        """Return the scan, odometry and costmap bytes of one ``bench_live`` step."""
        c = self.convert
        record = step.costmap
        # the wire costmap holds the OccupancyGrid values as they are (no second translation)
        grid = self.occupancy_grid(np.asarray(record.data, np.int8).ravel())
        info = grid.info
        info.width, info.height, info.resolution = record.width, record.height, record.resolution_m
        info.origin.position.x, info.origin.position.y = record.origin_x_m, record.origin_y_m
        info.origin.orientation.w = 1.0
        return (self.serialize(c.scan_msg(step.scan.to_scan(), 0)),
                self.serialize(c.odom_msg(step.odom.to_state(), 0)), self.serialize(grid))

    def records(self, wire: tuple[bytes, bytes, bytes], stamp_ns: int) -> tuple[Any, Any, Any]:
        """Deserialise a step's bytes, stamp the messages and return the node's records of them."""
        c = self.convert
        scan, odom, grid = (read(data) for read, data in zip(self.deserialize, wire, strict=True))
        for msg in (scan, odom, grid):
            msg.header.stamp = c.time_msg(stamp_ns)
        return c.scan_record(scan), c.odom_record(odom), c.costmap_record(grid)


def measure_scan(wire_format: WireFormat, repeats: int) -> dict[str, float]:
    """Return the medians (s) of one scan through bytes + messages + records + core, and of the observers."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_live import STEP_NS, T0, live_core, scenes
    from ctxnav.live import PlanInput
    from ctxnav.observe import ObserverSuite

    steps = scenes()
    xs = np.linspace(0.0, 30.0, 601)
    plan_poses = np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])
    wire = [wire_format.encode(s) for s in steps]
    core = live_core()
    core.push(PlanInput(T0, plan_poses))
    clock = {"k": 0, "rows": 0}

    def live() -> None:
        k = clock["k"] = clock["k"] + 1
        scan, odom, grid = wire_format.records(wire[k % len(wire)], T0 + k * STEP_NS)
        out = core.push(scan)
        core.push(odom)
        core.push(grid)
        clock["rows"] += len(out.rows)

    suite = ObserverSuite()
    converted = [(st.scan.to_scan(), st.odom.to_state(), st.costmap.to_costmap()) for st in steps]
    plan = PlanInput(T0, plan_poses).to_plan()
    base = {"k": 0}

    def baseline() -> None:
        k = base["k"] = base["k"] + 1
        scan, state, costmap = converted[k % len(converted)]
        suite.observe(0.05 * k, state, scan, plan, costmap)

    for _ in range(50):
        live()
        baseline()
    live_t, base_t = [], []
    for _ in range(repeats):  # interleaved: both see the same load of a shared machine
        t0 = time.perf_counter()
        live()
        t1 = time.perf_counter()
        baseline()
        live_t.append(t1 - t0)
        base_t.append(time.perf_counter() - t1)
    assert clock["rows"] >= repeats, "every scan must give a row"
    return {"scan_s": statistics.median(live_t), "observe_s": statistics.median(base_t)}


def scan_figure(name: str, data: dict[str, float], **fields: Any) -> dict:
    """Return the per-scan figure of ``measure_scan``'s medians, with the observers alone as the baseline."""
    from harness import result

    scan_ms, observe_ms = data["scan_s"] * 1e3, data["observe_s"] * 1e3
    return result(name, scan_ms, "ms", baseline="ObserverSuite.observe alone", baseline_value=round(observe_ms, 4),
                  ratio=round(scan_ms / observe_ms, 2), budget_ms=2.0, costmap="500x500 @ 0.01 m", system="mros_qm",
                  configurations=16, **fields)
