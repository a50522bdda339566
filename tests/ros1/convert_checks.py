"""ROS 1 message conversion checks, run in their own process by test_convert.py.

ROS 1's message packages (genpy) have the names of ROS 2's (``sensor_msgs``...), so they cannot be imported
in the pytest process, which may hold ROS 2's. Each ``check_*`` raises AssertionError on failure; run as a
script, this file prints one JSON object: check name -> "ok" or the failure.
"""

from __future__ import annotations

import json
import math
import sys
import traceback

import numpy as np

from ctxnav.live import LiveError
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose


def convert():
    from ctxnav.ros1 import convert as c

    return c


def wire(msg, cls):
    """Return ``msg`` after a round trip through its ROS 1 wire bytes, read as ``cls``."""
    c = convert()
    return cls().deserialize(c.serialize(msg))


def check_stamps_split_into_secs_and_nsecs() -> None:
    c = convert()
    t = c.time_msg(1_500_000_001)
    assert (t.secs, t.nsecs) == (1, 500_000_001)
    msg = wire(c.scan_msg(Scan(np.array([1.0]), 0.0, 0.1, 0.1, 10.0), 7 * 10**9 + 3), c.NumpyLaserScan)
    assert c.msg_stamp_ns(msg.header) == 7 * 10**9 + 3


def check_scan_round_trip_keeps_rep117_values() -> None:
    c = convert()
    msg = wire(c.scan_msg(Scan(np.array([0.5, np.inf, 2.25, np.nan]), -1.0, 0.5, 0.1, 10.0), 42), c.NumpyLaserScan)
    assert msg.angle_max == -1.0 + 3 * 0.5
    record = c.scan_record(msg)
    assert record.stamp_ns == 42 and record.frame_id == c.LASER_FRAME and record.ranges.dtype == np.float32
    np.testing.assert_array_equal(record.ranges[:3], [0.5, np.inf, 2.25])
    assert math.isnan(record.ranges[3])


def check_odometry_round_trip_pose_and_body_twist() -> None:
    c = convert()
    msg = wire(c.odom_msg(RobotState(Pose(1.5, -2.0, 2.5), 0.4, -0.3), 10), c.Odometry)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    record = c.odom_record(msg)
    assert (record.x_m, record.y_m, record.v_mps, record.w_radps) == (1.5, -2.0, 0.4, -0.3)
    assert abs(record.yaw_rad - 2.5) < 1e-12


def check_costmap_bytes_are_genpys_and_use_the_occupancy_translation() -> None:
    c = convert()
    # costmap_2d_publisher: 0 -> 0, 1..252 -> 1 + 97 (c - 1) // 251, 253 -> 99, 254 -> 100, 255 -> -1
    costs = np.array([[0, 1, 128], [252, 253, 254], [255, 0, 0]], dtype=np.uint8)
    msg = c.costmap_msg(Costmap2D(costs, 0.05, -1.0, 2.0), 5)
    plain = c.OccupancyGrid(header=msg.header, info=msg.info, data=msg.data.tolist())
    assert c.serialize(msg) == c.serialize(plain)  # the one-buffer writer gives genpy's bytes
    record = c.costmap_record(wire(msg, c.NumpyOccupancyGrid))
    assert (record.width, record.height, record.origin_x_m, record.origin_y_m) == (3, 3, -1.0, 2.0)
    np.testing.assert_array_equal(record.data, [0, 1, 1 + 97 * 127 // 251, 98, 99, 100, -1, 0, 0])
    assert record.to_costmap().costs[1, 2] == 100  # row 1 is the second-lowest y
    # genpy's plain class gives the same record
    np.testing.assert_array_equal(c.costmap_record(wire(msg, c.OccupancyGrid)).data, record.data)


def check_costmap_with_wrong_size_is_refused_naming_the_field() -> None:
    c = convert()
    msg = c.costmap_msg(Costmap2D(np.zeros((2, 2), np.uint8), 0.05, 0.0, 0.0), 5)
    msg.info.width = 3
    try:
        c.costmap_record(wire(msg, c.NumpyOccupancyGrid)).to_costmap()
    except LiveError as err:
        assert "field 'data': 4 cells for width 3 x height 2" in str(err)
    else:
        raise AssertionError("no error")


def check_plan_round_trip_and_empty_plan() -> None:
    c = convert()
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.7]])
    record = c.plan_record(wire(c.plan_msg(GlobalPlan(poses, 2.0), 2 * 10**9), c.Path))
    np.testing.assert_allclose(record.poses, poses, atol=1e-12)
    assert record.frame_id == "map" and record.stamp_ns == 2 * 10**9
    assert c.plan_record(wire(c.plan_msg(None, 3), c.Path)).to_plan() is None


def check_tf_carries_odom_to_base_link() -> None:
    c = convert()
    from tf2_msgs.msg import TFMessage

    msg = wire(c.tf_msg(RobotState(Pose(1.0, 2.0, math.pi / 2), 0.0, 0.0), 9), TFMessage)
    (t,) = msg.transforms
    assert (t.header.frame_id, t.child_frame_id, t.transform.translation.x) == ("odom", "base_link", 1.0)
    assert abs(t.transform.rotation.z - math.sqrt(0.5)) < 1e-12


def check_diagnostics_carry_every_column() -> None:
    c = convert()
    row = {"t": 1.25, "safety": 0.1 + 0.2, "config": "dwa_v1_a0_b0", "decision": "keep"}
    msg = wire(c.diagnostics_msg(row, 9), c.DiagnosticArray)
    (status,) = msg.status
    assert status.name == c.METRICS_STATUS and status.message == "keep"
    assert {kv.key: kv.value for kv in status.values} == {"t": "1.25", "safety": repr(0.1 + 0.2),
                                                          "config": "dwa_v1_a0_b0", "decision": "keep"}


def check_bag_of_genpy_bytes_reads_as_observe_bag_reads_it() -> None:
    import tempfile
    from pathlib import Path

    from ctxnav.live.record import BagRecorder
    from ctxnav.live.replay import bag_records

    c = convert()
    with tempfile.TemporaryDirectory() as tmp:
        bag = BagRecorder(Path(tmp) / "m.bag", 1)
        topics = {"/scan": c.LaserScan, "/odom": c.Odometry, "/move_base/local_costmap/costmap": c.OccupancyGrid,
                  "/move_base/NavfnROS/plan": c.Path}
        for topic, cls in topics.items():
            pkg, name = cls._type.split("/")
            bag.add_topic(topic, f"{pkg}/msg/{name}", msgdef=cls._full_text, md5sum=cls._md5sum)
        scan = c.scan_msg(Scan(np.array([0.5, np.inf]), 0.0, 0.1, 0.1, 10.0), 100)
        grid = c.costmap_msg(Costmap2D(np.array([[0, 254]], np.uint8), 0.05, 0.0, 0.0), 100)
        for topic, msg in (("/scan", scan), ("/odom", c.odom_msg(RobotState(Pose(1.0, 0.0, 0.0), 0.2, 0.0), 100)),
                           ("/move_base/local_costmap/costmap", grid),
                           ("/move_base/NavfnROS/plan", c.plan_msg(GlobalPlan(np.zeros((2, 3)), 0.0), 0))):
            bag.write(topic, 100, c.serialize(msg))
        bag.close()
        start, records = bag_records(Path(tmp) / "m.bag")
        got = list(records)
    assert start == 100 and [type(r).__name__ for r in got] == ["ScanInput", "OdometryInput", "CostmapInput",
                                                                  "PlanInput"]
    np.testing.assert_array_equal(got[0].ranges, [0.5, np.inf])
    np.testing.assert_array_equal(got[2].data, [0, 100])


def check_the_scan_benchmark_sends_its_inputs_unchanged() -> None:
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # this script runs outside pytest
    from tests.live.wire_checks import assert_sends_inputs_unchanged, benchmark_module

    assert_sends_inputs_unchanged(benchmark_module("bench_ros1").wire_format())


def main() -> None:
    results = {}
    for name, check in sorted(globals().items()):
        if name.startswith("check_"):
            try:
                check()
                results[name] = "ok"
            except Exception:
                results[name] = traceback.format_exc()
    print("RESULT " + json.dumps(results))
    sys.exit(0)


if __name__ == "__main__":
    main()
