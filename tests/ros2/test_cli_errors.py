"""ctxnav ros2 commands: one line and exit code 2 on a missing topic, a bad configuration or map."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (pip install 'ctxnav[ros2]')")

from ctxnav.world.store import write_store
from tests.live.transports import can_isolate, cli, env, namespace_script

pytestmark = pytest.mark.ros2


def test_no_robot_names_the_missing_topic(tmp_path: Path) -> None:
    reason = can_isolate()
    if reason:
        pytest.skip(reason)
    script = namespace_script({"node": cli("ros2", "node", "--system", "fixed:dwa_v1_a0_b0", "--wait", "1")},
                              tmp_path)
    subprocess.run(script, timeout=120, check=True)
    log = (tmp_path / "node.log").read_text()
    assert log.count("error:") == 1 and "Traceback" not in log, log
    assert "--scan-topic /scan: no publisher within 1 s on ROS_DOMAIN_ID=" in " ".join(log.split())


@pytest.mark.parametrize(("args", "message"), [
    (["--config", "nope"], "nope"),
    (["--config", "dwa_v1_a0_b0", "--map-file", "missing.yaml"], "missing.yaml"),
])
def test_sim_refuses_bad_options_before_starting(tmp_path: Path, args: list[str], message: str) -> None:
    scenario = write_store(tmp_path / "store", 1)
    done = subprocess.run(cli("ros2", "sim", str(scenario), *args), capture_output=True, text=True, timeout=120,
                          cwd=tmp_path, env=env())
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.count("error:") == 1 and message in done.stderr and "Traceback" not in done.stderr
