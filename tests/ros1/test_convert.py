"""ROS 1 message conversion (genpy classes, no master), checked in a process of its own (see convert_checks.py)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.live.transports import child_result, env

pytestmark = pytest.mark.ros1
CHECKS = Path(__file__).with_name("convert_checks.py")
NAMES = [n.name for n in ast.parse(CHECKS.read_text()).body
         if isinstance(n, ast.FunctionDef) and n.name.startswith("check_")]


@pytest.fixture(scope="module")
def results() -> dict[str, str]:
    from ctxnav.ros1.env import probe

    missing = probe()
    if missing:
        pytest.skip(f"ROS 1 Python not installed: {', '.join(missing)} (apt-get install python3-rospy ...)")
    done = subprocess.run([sys.executable, str(CHECKS)], capture_output=True, text=True, timeout=180, env=env())
    return child_result(done.stdout + done.stderr)


@pytest.mark.parametrize("name", NAMES)
def test_conversion(results: dict[str, str], name: str) -> None:
    assert results[name] == "ok", results[name]
