"""Run ROS 2 processes in a private network namespace (loopback only) with a random domain id."""

from __future__ import annotations

import contextlib
import os
import random
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[2]


def can_isolate() -> str | None:
    """Return why ROS processes cannot run in their own network namespace here, or None."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "needs unshare and ip (util-linux, iproute2)"
    probe = subprocess.run(["unshare", "-n", "ip", "link", "set", "lo", "up"], capture_output=True, timeout=20)
    if probe.returncode != 0:
        return f"unshare -n failed: {probe.stderr.decode(errors='replace').strip()} (needs root)"
    return None


def namespace_script(commands: dict[str, list[str]], out_dir: Path,
                     exports: dict[str, str] | None = None, daemons: tuple[str, ...] = ()) -> list[str]:
    """Return an ``unshare -n`` command starting each command in the background, loopback up, one domain.

    Each process writes ``NAME.log`` and its PID to ``NAME.pid`` in ``out_dir``; the script waits for all
    but the ``daemons`` (a ROS master, a talker), which it ends by their PIDs when the others have ended.
    ``exports`` are set for every process (default: a random ``ROS_DOMAIN_ID``).
    """
    exports = {"ROS_DOMAIN_ID": str(random.randint(1, 200))} if exports is None else exports
    lines = ["set -u", "ip link set lo up", *(f"export {k}={_quote(v)}" for k, v in exports.items()),
             f"export PYTHONPATH={ROOT / 'src'}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"]
    waited: list[str] = []
    ended: list[str] = []
    for i, (name, argv) in enumerate(commands.items()):
        quoted = " ".join(_quote(a) for a in argv)
        lines.append(f"{quoted} > {_quote(str(out_dir / (name + '.log')))} 2>&1 &")
        lines.append(f"pid_{i}=$!; echo $pid_{i} > {_quote(str(out_dir / (name + '.pid')))}")
        (ended if name in daemons else waited).append(f"$pid_{i}")
    if ended:
        lines.append(f"wait {' '.join(waited)}" if waited else "true")
        lines.append(f"kill {' '.join(ended)} 2>/dev/null")
    lines.append("wait")
    return ["unshare", "-n", "bash", "-c", "\n".join(lines)]


def cli(*args: str) -> list[str]:
    """Return the argv of ``ctxnav ARGS`` with this interpreter and this checkout's sources."""
    return [sys.executable, "-m", "ctxnav.cli", *args]


def end(out_dir: Path, name: str) -> None:
    """Send SIGTERM to a process started by ``namespace_script``, by its PID, if it still runs."""
    pid_file = out_dir / f"{name}.pid"
    if not pid_file.exists():
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(int(pid_file.read_text().strip()), signal.SIGTERM)


def env() -> dict[str, str]:
    """Return the environment with this checkout's sources first on PYTHONPATH."""
    return {**os.environ, "PYTHONPATH": f"{ROOT / 'src'}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def running(out_dir: Path, name: str) -> bool:
    """Return whether a process started by ``namespace_script`` still runs (False before it has started)."""
    pid_file = out_dir / f"{name}.pid"
    if not pid_file.exists() or not pid_file.read_text().strip():
        return False
    try:
        os.kill(int(pid_file.read_text().strip()), 0)
    except ProcessLookupError:
        return False
    return True


def _quote(s: str) -> str:
    return "'" + s.replace("'", "'\\''") + "'"


def identical_share(live: pd.DataFrame, bag: pd.DataFrame, column: str) -> float:
    """Return the share of the live rows whose ``column`` equals the bag row of the same scan stamp."""
    merged = live[["stamp_ns", column]].merge(bag[["stamp_ns", column]], on="stamp_ns", how="left",
                                              suffixes=("_live", "_bag"), indicator=True)
    a, b = merged[f"{column}_live"].to_numpy(), merged[f"{column}_bag"].to_numpy()
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    return float((same & (merged["_merge"] == "both").to_numpy()).mean()) if len(merged) else 0.0
