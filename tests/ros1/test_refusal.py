"""Over a ROS 1 master: a set the robot's dynamic_reconfigure server does not take is logged as refused, and the
node falls back to the safest design, switching move_base's planner kind if it must."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from tests.ros1.helpers import ros1_child, ros1_missing

pytestmark = pytest.mark.ros1

CHILD = textwrap.dedent('''
    import json, time
    from ctxnav.adapt import KnowledgeBase, MetacontrollerSettings, make_supervisor
    from ctxnav.live import LiveCore, ReconfigurationRequest, load_reconfiguration_map
    from ctxnav.observe import ObserverSuite
    from ctxnav.ros1.node import LiveNode, NodeSettings, connect_master
    from ctxnav.ros1.sim import MoveBaseParameters, SimRobot

    connect_master(30)
    import rospy

    rospy.init_node("ctxnav", disable_signals=True)
    move_base = load_reconfiguration_map("move_base")
    robot_params = MoveBaseParameters(move_base, "dwa_v1_a0_b0")
    robot = SimRobot(robot_params, ObserverSuite(), log=lambda line: None)  # the servers, in this process
    kb = KnowledgeBase.from_estimates({"dwa_v1_a0_b0": {"safety": 0.3, "performance": 1.0},
                                       "dwa_v2_a1_b0": {"safety": 0.9, "performance": 0.5},
                                       "teb_v2_a1_b1": {"safety": 0.95, "performance": 0.4}})
    core = LiveCore(start_config="dwa_v1_a0_b0", reconfiguration_map=move_base, supervisor=make_supervisor(
        "mros", knowledge=kb, start_config="dwa_v1_a0_b0", settings=MetacontrollerSettings()))
    logs = []
    live = LiveNode(core, NodeSettings(set_timeout_s=10.0), knowledge=kb, log=logs.append)
    live.expect_servers(time.monotonic() + 30)
    # dwa_v2_a1_b0's parameters with a maximum speed no configuration has: the server keeps its own
    params = dict(move_base.resolve("dwa_v2_a1_b0").parameters.parameters, max_vel_x=5.0)
    core.running = "dwa_v2_a1_b0"  # what the core assumes once it has emitted the switch
    live.send([ReconfigurationRequest(0, 1.0, "dwa_v2_a1_b0", "dwa_v1_a0_b0", "/move_base/DWAPlannerROS",
                                      params, "safety", 0, 1)])
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(live.outcomes) < 3:
        time.sleep(0.02)
        live.tick()
    robot_params.take_switch(1.0)
    print("RESULT " + json.dumps({"outcomes": [[o["config"], o["node"], o["result"], o["fallback"], o["robot_reason"]]
                                               for o in live.outcomes],
                                  "core": core.running, "sim": robot_params.running, "logs": logs}))
    rospy.signal_shutdown("done")
''')


def test_refused_set_falls_back_to_the_safest_design(tmp_path: Path) -> None:
    reason = ros1_missing()
    if reason:
        pytest.skip(reason)
    data = ros1_child(CHILD, tmp_path)
    (dwa, _, dwa_result, dwa_fallback, why), *fallback = data["outcomes"]
    assert (dwa, dwa_result, dwa_fallback) == ("dwa_v2_a1_b0", "refused", False)
    assert "the server kept max_vel_x=0.8 (asked 5.0)" in why
    # the safest design left is TEB: its parameters, then move_base's base_local_planner
    assert [o[:4] for o in fallback] == [["teb_v2_a1_b1", "/move_base/TebLocalPlannerROS", "applied", True],
                                         ["teb_v2_a1_b1", "/move_base", "applied", True]]
    assert data["core"] == data["sim"] == "teb_v2_a1_b1"
    assert any("fallback: teb_v2_a1_b1" in line for line in data["logs"])
