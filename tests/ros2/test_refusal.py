"""Over DDS: a parameter set the robot refuses is logged, and the node falls back to the safest design."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (pip install 'ctxnav[ros2]')")

from tests.live.transports import ROOT, can_isolate, child_result, cli, env, namespace_script

pytestmark = pytest.mark.ros2

CHILD = textwrap.dedent('''
    import json, time
    import rclpy
    from ctxnav.adapt import KnowledgeBase, MetacontrollerSettings, make_supervisor
    from ctxnav.live import LiveCore, ReconfigurationRequest, load_reconfiguration_map
    from ctxnav.observe import ObserverSuite
    from ctxnav.ros2.node import LiveNode, NodeSettings
    from ctxnav.ros2.sim import ControllerParameters, SimRobot

    rclpy.init()
    nav2 = load_reconfiguration_map("nav2")
    controller = ControllerParameters(nav2, "dwa_v1_a0_b0")
    robot = SimRobot(controller, ObserverSuite())
    kb = KnowledgeBase.from_estimates({"dwa_v1_a0_b0": {"safety": 0.3, "performance": 1.0},
                                       "dwa_v2_a1_b0": {"safety": 0.9, "performance": 0.5},
                                       "dwa_v2_a0_b1": {"safety": 0.8, "performance": 0.6},
                                       "teb_v2_a1_b1": {"safety": 0.95, "performance": 0.4}})
    core = LiveCore(start_config="dwa_v1_a0_b0", reconfiguration_map=nav2, supervisor=make_supervisor(
        "mros", knowledge=kb, start_config="dwa_v1_a0_b0", settings=MetacontrollerSettings()))
    logs = []
    live = LiveNode(core, NodeSettings(set_timeout_s=5.0), knowledge=kb, log=logs.append)
    robot.executor.add_node(live.node)
    assert live.wait_for_services(["/controller_server"], time.monotonic() + 20) is None
    step = nav2.steps("teb_v2_a1_b1", "dwa_v1_a0_b0")[0]
    core.running = "teb_v2_a1_b1"  # what the core assumes once it has emitted the switch
    live.send([ReconfigurationRequest(0, 1.0, "teb_v2_a1_b1", "dwa_v1_a0_b0", step.node, step.parameters,
                                      "safety", 0, 1)])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and len(live.outcomes) < 2:
        robot.executor.spin_once(timeout_sec=0.05)
        controller.take_switch(1.0)
    print("RESULT " + json.dumps({"outcomes": [[o["config"], o["result"], o["fallback"], o["robot_reason"]]
                                               for o in live.outcomes],
                                  "core": core.running, "sim": controller.running, "logs": logs}))
''')


def test_refused_set_falls_back_to_the_safest_applicable_design(tmp_path: Path) -> None:
    reason = can_isolate()
    if reason:
        pytest.skip(reason)
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    done = subprocess.run(["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "bash", sys.executable,
                           str(script)], capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env={**env(), "ROS_DOMAIN_ID": "17"})
    assert done.returncode == 0, done.stdout + done.stderr
    data = child_result(done.stdout + done.stderr)
    (teb, teb_result, teb_fallback, why), (safe, safe_result, safe_fallback, _) = data["outcomes"]
    assert (teb, teb_result, teb_fallback) == ("teb_v2_a1_b1", "refused", False)
    assert "undeclared parameter" in why  # rclpy refuses it before our callback, as Nav2 does
    # the safest dwa design: teb is the robot's other kind, which it cannot load
    assert (safe, safe_result, safe_fallback) == ("dwa_v2_a1_b0", "applied", True)
    assert data["core"] == data["sim"] == "dwa_v2_a1_b0"
    assert any("fallback: dwa_v2_a1_b0" in line for line in data["logs"])


def test_wrong_message_type_is_named(tmp_path: Path) -> None:
    reason = can_isolate()
    if reason:
        pytest.skip(reason)
    talker = ("import rclpy, time; from std_msgs.msg import String; rclpy.init(); n = rclpy.create_node('talker'); "
              "p = n.create_publisher(String, '/scan', 10); end = time.monotonic() + 20\n"
              "while time.monotonic() < end: p.publish(String(data='x')); time.sleep(0.05)")
    script = namespace_script({"talker": [sys.executable, "-c", talker],
                               "node": cli("ros2", "node", "--system", "fixed:dwa_v1_a0_b0", "--wait", "4")},
                              tmp_path)
    subprocess.run(script, timeout=120, check=True)
    log = " ".join((tmp_path / "node.log").read_text().split())
    assert "error: --scan-topic /scan: published as std_msgs/msg/String, expected sensor_msgs/msg/LaserScan" in log
