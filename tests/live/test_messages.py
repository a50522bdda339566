"""The message field logic both transports share, on stand-in message classes (no ROS)."""

from __future__ import annotations

import array
import json
import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.live.messages import (
    LASER_FRAME,
    METRICS_STATUS,
    MessageConverter,
    MessageTypes,
    float32_values,
    int8_values,
)
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose

Fields = dict[str, Callable[[], Any]]  # a field's name -> its default's factory


class Msg(SimpleNamespace):
    """A message: its fields as keyword arguments, nested fields as their defaults."""

    defaults: ClassVar[Fields] = {}

    def __init__(self, **fields: Any) -> None:
        super().__init__(**{**{k: make() for k, make in type(self).defaults.items()}, **fields})


def _vector() -> Msg:
    return Msg(x=0.0, y=0.0, z=0.0)


def _pose() -> Msg:
    return Msg(position=_vector(), orientation=Msg(x=0.0, y=0.0, z=0.0, w=1.0))


def _twist() -> Msg:
    return Msg(twist=Msg(linear=_vector(), angular=_vector()))


def _info() -> Msg:
    return Msg(map_load_time=None, resolution=0.0, width=0, height=0, origin=_pose())


class Odometry(Msg):
    defaults: ClassVar[Fields] = {"pose": lambda: Msg(pose=_pose()), "twist": _twist}


class OccupancyGrid(Msg):
    defaults: ClassVar[Fields] = {"info": _info}


class PoseStamped(Msg):
    defaults: ClassVar[Fields] = {"pose": _pose}


class TransformStamped(Msg):
    defaults: ClassVar[Fields] = {"transform": lambda: Msg(translation=_vector(), rotation=Msg())}


class DiagnosticStatus(Msg):
    OK = b"\x00"


TYPES = MessageTypes(
    stamp_ns=lambda header: header.stamp.ns, time=lambda ns: Msg(ns=ns), header=Msg,
    quaternion=lambda x, y, z, w: Msg(x=x, y=y, z=z, w=w), laser_scan=Msg, scan_ranges=lambda r: r.tolist(),
    occupancy_grid=OccupancyGrid, grid_cells=lambda cells: array.array("b", cells.tobytes()), odometry=Odometry,
    pose_stamped=PoseStamped, path=Msg, transform_stamped=TransformStamped, tf_message=lambda: Msg, clock=Msg,
    diagnostic_array=Msg, diagnostic_status=DiagnosticStatus, key_value=Msg, string=Msg)
C = MessageConverter(TYPES)


def test_scan_message_and_back_keep_rep117_values() -> None:
    msg = C.scan_msg(Scan(np.array([0.5, np.inf, 2.25, np.nan]), -1.0, 0.5, 0.1, 10.0), 42)
    assert (msg.angle_min, msg.angle_max, msg.angle_increment) == (-1.0, -1.0 + 3 * 0.5, 0.5)
    assert (msg.header.stamp.ns, msg.header.frame_id, msg.time_increment, msg.scan_time) == (42, LASER_FRAME, 0.0, 0.0)
    record = C.scan_record(msg)
    assert record.stamp_ns == 42 and record.ranges.dtype == np.float32 and record.frame_id == LASER_FRAME
    np.testing.assert_array_equal(record.ranges[:3], [0.5, np.inf, 2.25])
    assert math.isnan(record.ranges[3])


def test_costmap_goes_through_the_occupancy_translation_row_by_row() -> None:
    # costmap_2d_publisher: 0 -> 0, 1..252 -> 1 + 97 (c - 1) // 251, 253 -> 99, 254 -> 100, 255 -> -1
    costs = np.array([[0, 1, 128], [252, 253, 254], [255, 0, 0]], dtype=np.uint8)
    msg = C.costmap_msg(Costmap2D(costs, 0.05, -1.0, 2.0), 5)
    assert list(msg.data) == [0, 1, 1 + 97 * 127 // 251, 98, 99, 100, -1, 0, 0]
    info = msg.info
    assert (info.width, info.height, info.resolution, info.map_load_time.ns) == (3, 3, 0.05, 5)
    assert (info.origin.position.x, info.origin.position.y, info.origin.orientation.w) == (-1.0, 2.0, 1.0)
    record = C.costmap_record(msg)
    assert (record.width, record.height, record.origin_x_m, record.origin_y_m, record.origin_yaw_rad) == \
        (3, 3, -1.0, 2.0, 0.0)
    assert record.to_costmap().costs[1, 2] == 100  # row 1 is the second-lowest y


def test_odometry_carries_the_planar_pose_and_body_twist() -> None:
    msg = C.odom_msg(RobotState(Pose(1.5, -2.0, math.pi / 2), 0.4, -0.3), 10)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    q = msg.pose.pose.orientation
    assert (q.x, q.y) == (0.0, 0.0) and math.isclose(q.z, math.sqrt(0.5)) and math.isclose(q.w, math.sqrt(0.5))
    record = C.odom_record(msg)
    assert (record.stamp_ns, record.x_m, record.y_m, record.v_mps, record.w_radps) == (10, 1.5, -2.0, 0.4, -0.3)


@given(st.floats(-3.1, 3.1))
def test_odometry_yaw_survives_the_quaternion(yaw: float) -> None:
    record = C.odom_record(C.odom_msg(RobotState(Pose(0.0, 0.0, yaw), 0.0, 0.0), 0))
    assert abs(record.yaw_rad - yaw) < 1e-12


def test_tf_is_odom_to_base_link() -> None:
    (t,) = C.tf_msg(RobotState(Pose(1.0, 2.0, 0.0), 0.0, 0.0), 9).transforms
    assert (t.header.frame_id, t.child_frame_id, t.transform.translation.x, t.transform.translation.y) == \
        ("odom", "base_link", 1.0, 2.0)


def test_plan_poses_and_the_empty_plan() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.7]])
    msg = C.plan_msg(GlobalPlan(poses, 2.0), 2 * 10**9)
    assert msg.header.frame_id == "map" and [p.header for p in msg.poses] == [msg.header] * 2
    record = C.plan_record(msg)
    np.testing.assert_allclose(record.poses, poses, atol=1e-12)
    empty = C.plan_record(C.plan_msg(None, 3))
    assert empty.poses.shape == (0, 3) and empty.to_plan() is None


def test_diagnostics_hold_every_column_as_text() -> None:
    row = {"t": 1.25, "safety": np.float32(0.1), "config": "dwa_v1_a0_b0", "decision": None}
    msg = C.diagnostics_msg(row, 9)
    (status,) = msg.status
    # no decision: the message is the configuration; floats keep every digit repr gives
    assert (status.name, status.message, status.level, status.hardware_id) == \
        (METRICS_STATUS, "dwa_v1_a0_b0", b"\x00", "ctxnav")
    assert {kv.key: kv.value for kv in status.values} == {"t": "1.25", "safety": repr(float(np.float32(0.1))),
                                                          "config": "dwa_v1_a0_b0", "decision": "None"}
    assert msg.header.frame_id == "" and msg.header.stamp.ns == 9


def test_json_is_sorted() -> None:
    assert json.loads(C.json_msg({"b": 1, "a": math.inf}).data) == {"a": math.inf, "b": 1}
    assert C.json_msg({"b": 1, "a": 2}).data == '{"a": 2, "b": 1}'


def test_array_fields_become_arrays_without_a_copy_when_they_can() -> None:
    cells = np.array([1, -1], dtype=np.int8)
    assert int8_values(cells) is cells
    np.testing.assert_array_equal(int8_values(b"\x01\xff"), [1, -1])
    np.testing.assert_array_equal(int8_values(array.array("b", [1, -1])), [1, -1])
    np.testing.assert_array_equal(int8_values((1, -1)), [1, -1])
    ranges = array.array("f", [0.5, 2.0])
    assert float32_values(ranges).dtype == np.float32 and np.shares_memory(float32_values(ranges), ranges)
    np.testing.assert_array_equal(float32_values([0.5, 2.0]), [0.5, 2.0])
