"""Over a ROS 1 master with /use_sim_time: scans that lag the robot's clock never cause a reconfiguration;
the same loop on fresh scans does."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from tests.ros1.helpers import ros1_child, ros1_missing

pytestmark = pytest.mark.ros1
LAG_S = 0.8  # the lidar's stamps trail odometry, costmap and /clock by this much (limit 0.5 s)

CHILD = textwrap.dedent(f'''
    import json, time
    import numpy as np
    from ctxnav.adapt import NFR, KnowledgeBase, MetacontrollerSettings, make_supervisor
    from ctxnav.live import LiveCore, load_reconfiguration_map
    from ctxnav.nav.costmap import Costmap2D
    from ctxnav.nav.planner import GlobalPlan
    from ctxnav.ros1 import convert as c
    from ctxnav.ros1.node import LiveNode, NodeSettings, connect_master
    from ctxnav.sim.lidar import Scan
    from ctxnav.sim.robot import RobotState
    from ctxnav.world.geometry import Pose

    connect_master(30)
    import rosgraph, rospy

    rosgraph.Master("/ctxnav").setParam("/use_sim_time", True)
    rospy.init_node("ctxnav", disable_signals=True)
    # a requirement no design meets, with the safest-design rule (MROS itself would adapt nothing): every
    # fresh decision switches
    kb = KnowledgeBase.from_estimates({{"dwa_v1_a0_b0": {{"safety": 0.6, "performance": 1.0}},
                                       "dwa_v2_a1_b0": {{"safety": 0.9, "performance": 0.5}}}},
                                      nfrs=(NFR("safety", 1.5),))
    core = LiveCore(start_config="dwa_v1_a0_b0", reconfiguration_map=load_reconfiguration_map("move_base"),
                    supervisor=make_supervisor("mros", knowledge=kb, start_config="dwa_v1_a0_b0",
                                               settings=MetacontrollerSettings(no_candidate="safest")))
    logs = []
    live = LiveNode(core, NodeSettings(reorder_window_s=0.0), knowledge=kb, log=logs.append)
    pubs = {{"clock": rospy.Publisher("/clock", c.Clock, queue_size=10),
            "scan": rospy.Publisher("/scan", c.LaserScan, queue_size=10),
            "odom": rospy.Publisher("/odom", c.Odometry, queue_size=10),
            "grid": rospy.Publisher("/move_base/local_costmap/costmap", c.OccupancyGrid, queue_size=10),
            "plan": rospy.Publisher("/move_base/NavfnROS/plan", c.Path, queue_size=10, latch=True)}}
    time.sleep(1.0)  # the subscriptions connect
    state = RobotState(Pose(1.0, 1.0, 0.0), 0.3, 0.0)
    scan = Scan(np.full(360, 2.0), -np.pi, 2 * np.pi / 360, 0.1, 10.0)
    grid = Costmap2D(np.zeros((60, 60), np.uint8), 0.05, -0.5, -0.5)
    plan = GlobalPlan(np.array([[1.0, 1.0, 0.0], [3.0, 1.0, 0.0]]), 0.0)
    pubs["plan"].publish(c.plan_msg(plan, 10**9))
    def publish(ks, lag_ns):
        for k in ks:  # 20 Hz, paced at twice wall clock
            stamp = k * 50_000_000
            pubs["clock"].publish(c.clock_msg(stamp))
            pubs["odom"].publish(c.odom_msg(state, stamp))
            pubs["grid"].publish(c.costmap_msg(grid, stamp))
            pubs["scan"].publish(c.scan_msg(scan, stamp - lag_ns))
            end = time.monotonic() + 0.025
            while time.monotonic() < end:
                live.process(0.005)
                live.tick()

    publish(range(20, 100), round({LAG_S} * 1e9))  # sim time 1 s .. 5 s, scans lagging
    stale = {{"rows": len(live.rows), "requests": len(core.requests_sent), "outcomes": len(live.outcomes)}}
    skipped = [r for r in live.rows if r["decision"] == "skipped"]
    publish(range(100, 140), 0)  # then 2 s of fresh scans: the loop adapts at its next slot
    print("RESULT " + json.dumps({{**stale, "skipped": len(skipped),
                                  "reasons": sorted({{r["skip_reason"] for r in skipped}}),
                                  "fresh_requests": len(core.requests_sent), "logs": logs}}))
    rospy.signal_shutdown("done")
''')


def test_scans_older_than_half_a_second_never_adapt(tmp_path: Path) -> None:
    reason = ros1_missing()
    if reason:
        pytest.skip(reason)
    data = ros1_child(CHILD, tmp_path)
    # rows are computed and published, but every reasoning slot (1 s) is skipped with the reason
    assert data["rows"] > 20 and data["skipped"] >= 2, data
    # the scan's age against the newest stamp: the lag, or one cycle more when the next odometry came first
    ages = [float(re.fullmatch(r"scan (\S+) s old \(> 0\.5 s\)", r).group(1)) for r in data["reasons"]]
    assert ages and all(LAG_S <= a <= LAG_S + 0.1 for a in ages), data["reasons"]
    assert data["requests"] == 0 and data["outcomes"] == 0, data
    assert data["fresh_requests"] >= 1, data  # the same loop on fresh scans does switch
    assert any("decision skipped: scan 0.8" in line for line in data["logs"]), data["logs"]
