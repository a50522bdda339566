"""ctxnav and its ROS 1 package import without ROS and leave sys.path alone; activate appends Debian's at the end."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.live.transports import env

pytestmark = pytest.mark.ros1


def run(code: str, **extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**env(), **extra})


def test_importing_ctxnav_never_imports_ros1_nor_changes_the_path() -> None:
    code = ("import sys; before = list(sys.path); n = len(sys.meta_path)\n"
            "import ctxnav, ctxnav.cli, ctxnav.live, ctxnav.ros1, ctxnav.ros1.sim, ctxnav.ros1.node\n"
            "import ctxnav.live.record\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rospy', 'genpy', 'rosgraph', "
            "'dynamic_reconfigure', 'std_msgs', 'sensor_msgs'))\n"
            "debian = [p for p in sys.path if 'dist-packages' in p and p not in before]\n"
            "print(bad, debian, len(sys.meta_path) - n)\n"
            "sys.exit(1 if bad or debian or len(sys.meta_path) != n else 0)")
    done = run(code)
    assert done.returncode == 0, done.stdout + done.stderr


def test_activate_appends_ros1_after_everything_pip_installed(tmp_path) -> None:
    fake = tmp_path / "ros1"
    for pkg in ("std_msgs/msg", "numpy"):
        (fake / pkg).mkdir(parents=True)
    (fake / "std_msgs" / "__init__.py").write_text("")
    (fake / "std_msgs" / "msg" / "__init__.py").write_text("ROS1 = True\n")
    (fake / "numpy" / "__init__.py").write_text("raise ImportError('the ROS 1 directory must come last')\n")
    code = ("import sys, json\nfrom ctxnav.ros1.env import activate\nactivate(); activate()\n"
            "import numpy, std_msgs.msg\n"
            "print(json.dumps([sys.path[-1], sys.path.count(sys.path[-1]), numpy.__file__, std_msgs.msg.ROS1]))")
    done = run(code, CTXNAV_ROS1_PYTHONPATH=str(fake))
    assert done.returncode == 0, done.stderr
    last, count, numpy_file, ros1 = json.loads(done.stdout)
    # the ROS 1 directory is last, once; pip's numpy wins; ROS 1's message package wins over any other std_msgs
    assert (last, count, ros1) == (str(fake), 1, True)
    assert not numpy_file.startswith(str(fake))


def test_ros1_and_ros2_messages_cannot_share_a_process(tmp_path) -> None:
    fake = tmp_path / "ros1"
    (fake / "std_msgs" / "msg").mkdir(parents=True)
    (fake / "std_msgs" / "__init__.py").write_text("")
    (fake / "std_msgs" / "msg" / "__init__.py").write_text("")
    other = tmp_path / "ros2"
    (other / "std_msgs").mkdir(parents=True)
    (other / "std_msgs" / "__init__.py").write_text("")
    code = (f"import sys; sys.path.insert(0, {str(other)!r}); import std_msgs\n"
            "from ctxnav.ros1.env import missing_packages; print(missing_packages()[0])")
    done = run(code, CTXNAV_ROS1_PYTHONPATH=str(fake))
    assert done.returncode == 0, done.stderr
    assert "std_msgs already imported from elsewhere (ROS 2 and ROS 1 in one process)" in done.stdout


def test_without_ros1_the_commands_say_what_to_install(tmp_path) -> None:
    done = subprocess.run([sys.executable, "-m", "ctxnav.cli", "ros1", "node", "--system", "fixed:dwa_v1_a0_b0"],
                          capture_output=True, text=True, timeout=120,
                          env={**env(), "CTXNAV_ROS1_PYTHONPATH": str(tmp_path)})
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ctxnav ros1: rospy, rosgraph, genpy"), done.stderr
    assert "apt-get install --no-install-recommends python3-rosmaster python3-rospy" in lines[0]
