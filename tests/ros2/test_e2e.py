"""End to end over a real DDS network: ctxnav ros2 sim (a store mission, recorded) and ctxnav ros2 node (mros_qm).

Both run as subprocesses inside ``unshare -n`` (loopback only, a random ROS_DOMAIN_ID), every wait is
bounded and each process is ended by its PID. The node's rows must be what ``observe-bag`` computes from
the sim's MCAP bag.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (pip install 'ctxnav[ros2]')")

from ctxnav.observe import observe_bag
from tests.live.transports import can_isolate, check_mission, mission_commands, namespace_script, run_mission

pytestmark = [pytest.mark.ros2, pytest.mark.slow]
# dwa only: a Nav2 controller plugin cannot change kind (docs/live.md)
CONFIGS = ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "dwa_v2_a0_b1")
DRAIN_S = 3.0


@pytest.fixture(scope="module")
def isolated() -> None:
    reason = can_isolate()
    if reason:
        pytest.skip(reason)


def test_mros_qm_adapts_the_sim_through_parameters(isolated: None, tmp_path: Path) -> None:
    bag, logs = tmp_path / "mission_mcap", tmp_path / "logs"
    logs.mkdir()
    argv = namespace_script(mission_commands("ros2", tmp_path, CONFIGS, bag), logs)
    sim_log, node_log = run_mission(argv, logs, tmp_path / "run", drain_s=DRAIN_S, end_wait_s=30)
    check_mission("ros2", tmp_path, sim_log, node_log, lambda out: observe_bag(
        bag, out, costmap_topic="/local_costmap/costmap", plan_topic="/plan"))
    # every swap the sim made was asked for by the node, and the node saw it applied
    assert "applied in" in node_log, node_log
