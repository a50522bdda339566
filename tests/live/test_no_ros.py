"""Every module of ``ctxnav.live`` imports without ROS: no ROS 1 or ROS 2 module, no change to the import path."""

from __future__ import annotations

import subprocess
import sys

from tests.live.transports import env

ROS_PACKAGES = ("rospy", "genpy", "rosgraph", "dynamic_reconfigure", "rclpy", "rcl_interfaces", "builtin_interfaces",
                "std_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs", "diagnostic_msgs", "rosgraph_msgs", "tf2_msgs")


def test_every_live_module_imports_no_ros() -> None:
    code = ("import importlib, pkgutil, sys; before = list(sys.path)\n"
            "import ctxnav.live\n"
            "names = sorted(m.name for m in pkgutil.iter_modules(ctxnav.live.__path__, 'ctxnav.live.'))\n"
            "for name in names: importlib.import_module(name)\n"
            f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {ROS_PACKAGES!r})\n"
            "print(len(names), bad, sys.path == before)\n"
            "sys.exit(1 if bad or sys.path != before or len(names) < 10 else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env())
    assert done.returncode == 0, done.stdout + done.stderr
