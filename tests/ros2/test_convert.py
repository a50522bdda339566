"""Message conversion without a DDS network: ctxnav objects to ROS 2 messages and back to live records."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (pip install 'ctxnav[ros2]')")

from ctxnav.live import LiveError
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.ros2 import convert
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose
from tests.live.wire_checks import assert_sends_inputs_unchanged, benchmark_module

pytestmark = pytest.mark.ros2


def test_stamps_split_into_sec_and_nanosec() -> None:
    t = convert.time_msg(1_500_000_001)
    assert (t.sec, t.nanosec) == (1, 500_000_001)
    msg = convert.scan_msg(Scan(np.array([1.0]), 0.0, 0.1, 0.1, 10.0), 7 * 10**9 + 3)
    assert convert.msg_stamp_ns(msg.header) == 7 * 10**9 + 3


def test_scan_round_trip_keeps_rep117_values() -> None:
    scan = Scan(np.array([0.5, np.inf, 2.25, np.nan]), -1.0, 0.5, 0.1, 10.0)
    msg = convert.scan_msg(scan, 42)
    assert msg.angle_max == pytest.approx(-1.0 + 3 * 0.5)
    record = convert.scan_record(msg)
    assert record.stamp_ns == 42 and record.frame_id == convert.LASER_FRAME
    np.testing.assert_array_equal(record.ranges[:3], [0.5, np.inf, 2.25])
    assert math.isnan(record.ranges[3])
    assert (record.angle_min_rad, record.angle_increment_rad, record.range_min_m, record.range_max_m) == \
        (-1.0, 0.5, pytest.approx(0.1), 10.0)


def test_odometry_round_trip_pose_and_body_twist() -> None:
    msg = convert.odom_msg(RobotState(Pose(1.5, -2.0, 2.5), 0.4, -0.3), 10)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    record = convert.odom_record(msg)
    assert (record.x_m, record.y_m, record.v_mps, record.w_radps) == (1.5, -2.0, 0.4, -0.3)
    assert record.yaw_rad == pytest.approx(2.5, abs=1e-12)


def test_costmap_uses_costmap_2d_occupancy_translation() -> None:
    # costmap_2d_publisher: 0 -> 0, 1..252 -> 1 + 97 (c - 1) // 251, 253 -> 99, 254 -> 100, 255 -> -1
    costs = np.array([[0, 1, 128], [252, 253, 254], [255, 0, 0]], dtype=np.uint8)
    msg = convert.costmap_msg(Costmap2D(costs, 0.05, -1.0, 2.0), 5)
    record = convert.costmap_record(msg)
    assert (record.width, record.height, record.resolution_m) == (3, 3, pytest.approx(0.05))
    assert (record.origin_x_m, record.origin_y_m, record.origin_yaw_rad) == (-1.0, 2.0, 0.0)
    np.testing.assert_array_equal(record.data, [0, 1, 1 + 97 * 127 // 251, 98, 99, 100, -1, 0, 0])
    grid = record.to_costmap()
    assert grid.costs[1, 2] == 100  # row 1 is the second-lowest y, as OccupancyGrid's row-major data


def test_costmap_with_wrong_size_is_refused_naming_the_field() -> None:
    msg = convert.costmap_msg(Costmap2D(np.zeros((2, 2), np.uint8), 0.05, 0.0, 0.0), 5)
    msg.info.width = 3
    with pytest.raises(LiveError, match="field 'data': 4 cells for width 3 x height 2"):
        convert.costmap_record(msg).to_costmap()


def test_plan_round_trip_and_empty_plan() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.7]])
    record = convert.plan_record(convert.plan_msg(GlobalPlan(poses, 2.0), 2 * 10**9))
    np.testing.assert_allclose(record.poses, poses, atol=1e-12)
    assert record.frame_id == "map"
    empty = convert.plan_record(convert.plan_msg(None, 3))
    assert empty.to_plan() is None


def test_diagnostics_carry_every_column() -> None:
    row = {"t": 1.25, "safety": 0.1 + 0.2, "config": "dwa_v1_a0_b0", "decision": "keep"}
    msg = convert.diagnostics_msg(row, 9)
    assert len(msg.status) == 1 and msg.status[0].message == "keep"
    back = convert.row_from_diagnostics(msg)
    assert back == {"t": "1.25", "safety": repr(0.1 + 0.2), "config": "dwa_v1_a0_b0", "decision": "keep"}
    assert float(back["safety"]) == 0.1 + 0.2


@pytest.mark.parametrize(("value", "kind", "field"), [(True, 1, "bool_value"), (3, 2, "integer_value"),
                                                     (0.5, 3, "double_value"), ("x", 4, "string_value")])
def test_parameter_values_keep_their_ros_type(value: object, kind: int, field: str) -> None:
    msg = convert.parameter_msg("FollowPath.max_vel_x", value)
    assert msg.value.type == kind and getattr(msg.value, field) == value


def test_the_scan_benchmark_sends_its_inputs_unchanged() -> None:
    """``bench_ros2``'s CDR round trip gives the records it was built from (the per-scan timing's inputs)."""
    assert_sends_inputs_unchanged(benchmark_module("bench_ros2").wire_format())
