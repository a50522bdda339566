"""ctxnav ros1 node against real ROS 1 in ``unshare -n``: one line and exit code 2 on no master, a silent topic
or a wrong message type, each after a bounded wait (three nodes in one namespace, one master)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.live.transports import cli
from tests.ros1.helpers import ros1_missing, ros1_script

pytestmark = pytest.mark.ros1
NODE = ("ros1", "node", "--system", "fixed:dwa_v1_a0_b0")
TALKER = ("from ctxnav.ros1.env import activate; activate()\n"
          "import time, rospy; from std_msgs.msg import String\n"
          "rospy.init_node('talker'); p = rospy.Publisher('/scan', String, queue_size=1)\n"
          "end = time.monotonic() + 60\n"
          "while not rospy.is_shutdown() and time.monotonic() < end: p.publish(String(data='x')); time.sleep(0.05)")


def with_status(argv: list[str]) -> list[str]:
    """Return a command that runs ``argv`` and then prints its exit status into its log."""
    return ["bash", "-c", '"$@"; echo "status=$?"', "bash", *argv]


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    reason = ros1_missing()
    if reason:
        pytest.skip(reason)
    out = tmp_path_factory.mktemp("ros1_errors")
    subprocess.run(ros1_script({
        "talker": [sys.executable, "-c", TALKER],
        # a node whose master is not there
        "nomaster": with_status(["env", "ROS_MASTER_URI=http://127.0.0.1:9", *cli(*NODE, "--wait", "1")]),
        "wrongtype": with_status(cli(*NODE, "--wait", "4", "--node-name", "ctxnav_a")),
        "silent": with_status(cli(*NODE, "--wait", "4", "--node-name", "ctxnav_b", "--scan-topic", "/nothing")),
    }, out, daemons=("talker",)), timeout=120, check=True)
    return out


def error_line(logs: Path, name: str) -> str:
    """Return the node's one error line (after checking it is alone, without a traceback, exit status 2)."""
    log = (logs / f"{name}.log").read_text()
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in log and "status=2" in log, log
    return " ".join(errors[0].split())


def test_no_master_is_named_after_the_wait(logs: Path) -> None:
    line = error_line(logs, "nomaster")
    assert line.startswith("error: ROS_MASTER_URI=http://127.0.0.1:9: no master within 1 s"), line


def test_a_silent_topic_is_named(logs: Path) -> None:
    line = error_line(logs, "silent")
    assert "error: --scan-topic /nothing: no publisher within 4 s at ROS_MASTER_URI=http://127.0.0.1:" in line, line


def test_a_wrong_message_type_is_named(logs: Path) -> None:
    line = error_line(logs, "wrongtype")
    assert "error: --scan-topic /scan: published as std_msgs/String, expected sensor_msgs/LaserScan" in line, line
