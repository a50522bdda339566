"""The scan benchmarks' wire formats (``benchmarks/scan_timing.py``), checked the same way for ROS 1 and ROS 2."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def benchmark_module(name: str) -> Any:
    """Import a module of ``benchmarks/`` (not a package: its folder goes on the path)."""
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    return __import__(name)


def assert_sends_inputs_unchanged(wire_format: Any) -> None:
    """Assert that a wire format's bytes come back as the records its ``bench_live`` steps were built from."""
    for step in benchmark_module("bench_live").scenes(2):
        scan, odom, grid = wire_format.records(wire_format.encode(step), 123)
        assert [r.stamp_ns for r in (scan, odom, grid)] == [123, 123, 123]
        np.testing.assert_array_equal(scan.ranges, step.scan.ranges)
        assert (odom.x_m, odom.y_m) == (step.odom.x_m, step.odom.y_m)
        np.testing.assert_array_equal(grid.data, step.costmap.data)
        assert (grid.width, grid.origin_x_m) == (step.costmap.width, step.costmap.origin_x_m)
