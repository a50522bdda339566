"""ctxnav and its ROS 2 package import without rclpy; the commands say in one line what is missing."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.live.transports import env

pytestmark = pytest.mark.ros2


def test_importing_ctxnav_never_imports_rclpy() -> None:
    code = ("import sys, ctxnav, ctxnav.cli, ctxnav.live, ctxnav.ros2, ctxnav.ros2.sim; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'sensor_msgs')); "
            "print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env())
    assert done.returncode == 0, done.stdout + done.stderr


def test_without_rclpy_the_commands_say_what_to_install() -> None:
    import importlib.util

    if importlib.util.find_spec("rclpy") is not None:
        pytest.skip("rclpy is installed")
    done = subprocess.run([sys.executable, "-m", "ctxnav.cli", "ros2", "node", "--system", "fixed:dwa_v1_a0_b0"],
                          capture_output=True, text=True, timeout=120, env=env())
    assert done.returncode == 2
    assert done.stderr.strip() == "error: ctxnav ros2: rclpy is not installed (pip install 'ctxnav[ros2]' -c " \
        "constraints.txt)"
