"""What the ROS 1 and ROS 2 tests share: processes in a private network namespace, the end-to-end mission, results.

A test here starts ROS processes inside ``unshare -n`` (loopback only), bounds every wait and ends each
process by its PID; ``tests/ros1`` adds a rosmaster on a random port, ``tests/ros2`` a random domain id.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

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


def child_result(output: str) -> dict[str, Any]:
    """Return the JSON of a child's last ``RESULT`` line (failing with its whole output when it printed none)."""
    lines = [x for x in output.splitlines() if x.startswith("RESULT ")]
    assert lines, output
    return json.loads(lines[-1].removeprefix("RESULT "))


# --- the end-to-end mission: a sim and a node adapting it, in one namespace ---------------------------------

MISSION_TIMEOUT_S = 600.0  # a cold numba cache compiles the stack first (about 2 min on 2 cores)
IDENTICAL = 0.99  # share of the node's rows whose safety and narrowness equal observe-bag's on the sim's bag
COVERED = 0.5  # share of the bag's scans the node observed: it starts later, and on a loaded machine it lags (ROS 1)
# or loses best-effort scans (ROS 2); the identity of the rows it has is the target


def mission_commands(transport: str, tmp_path: Path, configs: tuple[str, ...], bag: Path,
                     sim_options: tuple[str, ...] = ()) -> dict[str, list[str]]:
    """Return the sim (a store mission at 4x, recorded) and the node (mros_qm on models of ``configs``)."""
    from ctxnav.models import train_models
    from ctxnav.models.synthetic import synthetic_campaign
    from ctxnav.world.store import write_store

    models = tmp_path / "models"
    train_models(synthetic_campaign(configs=configs, n_instances=2, steps=120, seed=1), models,
                 families=("linear", "polynomial"))
    scenario = write_store(tmp_path / "store", 1)
    return {"sim": cli(transport, "sim", str(scenario), "--config", configs[0], "--rate", "4", "--out",
                       str(tmp_path / "run"), "--record", str(bag), *sim_options),
            "node": cli(transport, "node", "--system", "mros_qm", "--models", str(models), "--use-sim-time",
                        "--wait", str(MISSION_TIMEOUT_S), "--out", str(tmp_path / "node"))}


def run_mission(argv: list[str], logs: Path, run_dir: Path, *, drain_s: float, end_wait_s: float,
                daemons: tuple[str, ...] = ()) -> tuple[str, str]:
    """Run the namespace script until the sim has written ``run_dir`` (or ended), then end the node; return the logs.

    The node may still be working through the mission's last messages: it gets ``drain_s`` before SIGTERM.
    """
    script = subprocess.Popen(argv)
    deadline = time.monotonic() + MISSION_TIMEOUT_S
    try:
        started = False
        while time.monotonic() < deadline and script.poll() is None and not (run_dir / "summary.json").exists():
            alive = running(logs, "sim")
            if started and not alive:
                break  # the sim ended without a run directory: no need to wait for the node
            started = started or alive
            time.sleep(0.5)
        time.sleep(drain_s)
        end(logs, "node")
        script.wait(timeout=end_wait_s)
    finally:
        for name in ("sim", "node", *daemons):
            end(logs, name)
        if script.poll() is None:
            script.kill()
            script.wait(timeout=10)
    return (logs / "sim.log").read_text(), (logs / "node.log").read_text()


def check_mission(transport: str, tmp_path: Path, sim_log: str, node_log: str,
                  observe: Callable[[Path], pd.DataFrame]) -> list[dict[str, Any]]:
    """Check the mission reached its goal adapted by the node, and the node's rows are ``observe``'s of the bag.

    Returns the swaps the sim made on the node's requests.
    """
    run_dir, node_dir = tmp_path / "run", tmp_path / "node"
    assert (run_dir / "summary.json").exists(), sim_log + node_log
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "reached", sim_log
    assert summary["transport"] == transport
    applied = [a for a in summary["adaptations"] if a.get("from_parameters")]
    assert applied, sim_log + node_log
    assert "stopped;" in node_log, node_log  # SIGTERM ended the node cleanly
    assert "Traceback" not in sim_log + node_log
    # the recorded bag reproduces the node's rows
    live = pd.read_parquet(node_dir / "metrics.parquet")
    live = live[live["safety"].notna()]  # rows of decisions skipped while no scan came have no metrics
    observed = observe(tmp_path / "observed.parquet")
    assert len(live) >= COVERED * len(observed), (len(live), len(observed))
    for column in ("safety", *(c for c in observed.columns if c.startswith("narrowness"))):
        assert identical_share(live, observed, column) >= IDENTICAL, column
    return applied
