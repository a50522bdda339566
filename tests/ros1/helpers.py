"""Run ROS 1 processes in a private network namespace (loopback only) around their own rosmaster."""

from __future__ import annotations

import random
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from tests.live.transports import can_isolate, child_result, namespace_script

ROSMASTER = "rosmaster"


def ros1_missing() -> str | None:
    """Return why the ROS 1 tests cannot run here (no rospy, no rosmaster, no namespace), or None."""
    from ctxnav.ros1.env import probe

    missing = probe()  # not activate: this process may hold ROS 2's message packages
    if missing:
        return f"ROS 1 Python not importable: {', '.join(missing)} (apt-get install python3-rospy ...)"
    if shutil.which(ROSMASTER) is None:
        return "rosmaster not installed (apt-get install ros-core)"
    return can_isolate()


def ros1_script(commands: dict[str, list[str]], out_dir: Path, *, master: bool = True,
                daemons: tuple[str, ...] = ()) -> list[str]:
    """Return an ``unshare -n`` command running a rosmaster on a random loopback port, then ``commands``.

    Every process has ``ROS_MASTER_URI``/``ROS_IP`` on 127.0.0.1 and its ROS logs under ``out_dir``; each
    writes ``NAME.log`` and ``NAME.pid`` there (``master`` for the rosmaster). The script ends when the
    commands other than ``daemons`` have; it then ends the daemons and the master by their PIDs.
    """
    port = random.randint(20000, 60000)  # any port is free in a fresh network namespace
    exports = {"ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
               "ROS_HOME": str(out_dir / "ros_home"), "ROS_LOG_DIR": str(out_dir / "ros_log")}
    procs = {"master": [ROSMASTER, "--core", "-p", str(port), "-w", "2"]} if master else {}
    return namespace_script({**procs, **commands}, out_dir, exports, daemons=("master", *daemons))


def ros1_child(code: str, out_dir: Path, timeout_s: float = 180.0) -> dict[str, Any]:
    """Run the Python ``code`` next to its own rosmaster; return the JSON of its ``RESULT`` line."""
    script = out_dir / "child.py"
    script.write_text(code)
    subprocess.run(ros1_script({"child": [sys.executable, str(script)]}, out_dir), timeout=timeout_s, check=True)
    return child_result((out_dir / "child.log").read_text())
