"""ctxnav ros1 node against real ROS 1 in ``unshare -n``: one line and exit code 2 on no master, a silent topic
or a wrong message type, each after a bounded wait."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.ros1.helpers import ros1_missing, ros1_script
from tests.ros2.helpers import cli

pytestmark = pytest.mark.ros1
NODE = ("ros1", "node", "--system", "fixed:dwa_v1_a0_b0")


@pytest.fixture(scope="module")
def ros1() -> None:
    reason = ros1_missing()
    if reason:
        pytest.skip(reason)


def node_error(tmp_path: Path, commands: dict[str, list[str]], *, master: bool = True,
               daemons: tuple[str, ...] = ()) -> tuple[str, str]:
    """Run the commands (``node`` among them) in a namespace; return the node's one error line and its log."""
    subprocess.run(ros1_script(commands, tmp_path, master=master, daemons=daemons), timeout=120, check=True)
    log = (tmp_path / "node.log").read_text()
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in log, log
    return " ".join(errors[0].split()), log


def test_no_master_is_named_after_the_wait(ros1: None, tmp_path: Path) -> None:
    # node.sh's exit status is the node's: check it is 2
    line, _ = node_error(tmp_path, {"node": ["bash", "-c", " ".join(cli(*NODE, "--wait", "1")) + "; echo rc=$?"]},
                         master=False)
    assert line.startswith("error: ROS_MASTER_URI=http://127.0.0.1:") and "no master within 1 s" in line, line
    assert "rc=2" in (tmp_path / "node.log").read_text()


def test_a_silent_topic_is_named(ros1: None, tmp_path: Path) -> None:
    line, _ = node_error(tmp_path, {"node": cli(*NODE, "--wait", "2")})
    assert "error: --scan-topic /scan: no publisher within 2 s at ROS_MASTER_URI=http://127.0.0.1:" in line, line


def test_a_wrong_message_type_is_named(ros1: None, tmp_path: Path) -> None:
    talker = ("from ctxnav.ros1.env import activate; activate()\n"
              "import time, rospy; from std_msgs.msg import String\n"
              "rospy.init_node('talker'); p = rospy.Publisher('/scan', String, queue_size=1)\n"
              "end = time.monotonic() + 60\n"
              "while not rospy.is_shutdown() and time.monotonic() < end: p.publish(String(data='x')); time.sleep(0.05)")
    line, _ = node_error(tmp_path, {"talker": [sys.executable, "-c", talker], "node": cli(*NODE, "--wait", "4")},
                         daemons=("talker",))
    assert "error: --scan-topic /scan: published as std_msgs/String, expected sensor_msgs/LaserScan" in line, line
