"""LiveCore rates: a costmap message's densities are computed once, on its first row, and held until the next."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxnav.live import CostmapInput, LiveCore, OdometryInput, PlanInput, ScanInput
from ctxnav.nav.costmap import LETHAL

S = 1_000_000_000
T0 = 1_700_000_000 * S
MS = 1_000_000
START = "dwa_v1_a0_b0"


def scan(stamp: int) -> ScanInput:
    """A 360-beam scan with every return at 2 m."""
    return ScanInput(stamp, np.full(360, 2.0), -math.pi, 2 * math.pi / 360, 0.1, 10.0)


def odom(stamp: int, x: float) -> OdometryInput:
    return OdometryInput(stamp, x, 0.0, 0.0, 0.5, 0.0)


def wall(stamp: int, from_x: float) -> CostmapInput:
    """A 4 x 4 m costmap_2d grid at 0.05 m about the origin, lethal from ``from_x`` on."""
    costs = np.zeros((80, 80), np.uint8)
    costs[:, round((from_x + 2.0) / 0.05):] = LETHAL
    return CostmapInput(stamp, costs.ravel(), 80, 80, 0.05, -2.0, -2.0, encoding="costmap_2d")


def plan(stamp: int) -> PlanInput:
    xs = np.linspace(-1.0, 5.0, 61)
    return PlanInput(stamp, np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)]))


def test_densities_follow_the_costmap_messages_and_the_rest_every_scan() -> None:
    core = LiveCore(start_config=START, time_origin_ns=T0)
    calls = []
    densities = core.suite._densities

    def counted(costmap, x, y, yaw):
        calls.append(round(x, 3))
        return densities(costmap, x, y, yaw)

    core.suite._densities = counted
    # scans at 20 Hz with the robot at x = 0, 0.1, 0.2, 0.3; costmaps at 10 Hz (t = 0 and 0.1 s)
    records = [wall(T0, 0.0), plan(T0)]
    for k in range(4):
        stamp = T0 + 50 * MS * k
        if k == 2:
            records.append(wall(stamp, 0.25))
        records += [scan(stamp), odom(stamp, 0.1 * k)]
    rows = core.push_all(records).rows
    assert [round(r["x"], 3) for r in rows] == [0.0, 0.1, 0.2, 0.3]
    # one density computation per costmap message, on the first scan that sees it
    assert calls == [0.0, 0.2]
    # the 1 m window at x = 0 over a wall from x = 0: half; held on the next scan although the robot moved
    assert rows[0]["od_1m_exact"] == rows[1]["od_1m_exact"] == pytest.approx(0.5)
    # the second message, at x = 0.2 over a wall from x = 0.25: [-0.3, 0.7) has 0.45 m occupied; then held
    assert rows[2]["od_1m_exact"] == rows[3]["od_1m_exact"] == pytest.approx(0.45)
    assert rows[2]["od_front_1m_exact"] == pytest.approx(0.95)
    # performance is every scan's own: 0 on the first, then 0.1 m per 0.05 s along the plan (v_max 1 m/s)
    assert rows[0]["performance"] == 0.0
    assert [r["performance"] for r in rows[1:]] == pytest.approx([2.0, 2.0, 2.0])


def test_a_costmap_message_is_converted_once_when_it_arrives() -> None:
    core = LiveCore(start_config=START, time_origin_ns=T0)
    converted = []
    message = wall(T0, 0.0)

    class Counting(CostmapInput):
        def to_costmap(self):
            converted.append(self.stamp_ns)
            return super().to_costmap()

    counting = Counting(message.stamp_ns, message.data, message.width, message.height, message.resolution_m,
                        message.origin_x_m, message.origin_y_m, encoding=message.encoding)
    rows = core.push_all([counting, plan(T0), *(r for k in range(4) for r in (scan(T0 + 50 * MS * k),
                                                                           odom(T0 + 50 * MS * k, 0.0)))]).rows
    assert len(rows) == 4 and converted == [T0]
