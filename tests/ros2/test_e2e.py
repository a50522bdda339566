"""End to end over a real DDS network: ctxnav ros2 sim (a store mission) and ctxnav ros2 node (mros_qm).

Both run as subprocesses inside ``unshare -n`` (loopback only, a random ROS_DOMAIN_ID), every wait is
bounded and each process is ended by its PID.
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (pip install 'ctxnav[ros2]')")

from ctxnav.models import train_models
from ctxnav.models.synthetic import synthetic_campaign
from ctxnav.observe import observe_bag
from ctxnav.world.store import write_store
from tests.ros2.helpers import can_isolate, cli, end, identical_share, namespace_script, running

pytestmark = [pytest.mark.ros2, pytest.mark.slow]
# dwa only: a Nav2 controller plugin cannot change kind (docs/live.md)
CONFIGS = ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "dwa_v2_a0_b1")
MISSION_TIMEOUT_S = 600.0  # a cold numba cache compiles the stack first (about 2 min on 2 cores)
IDENTICAL = 0.99  # share of the node's rows whose safety and narrowness equal observe-bag's on the MCAP bag
COVERED = 0.5  # share of the bag's scans the node observed: it starts later, and on a loaded machine it lags (ROS 1)
# or loses best-effort scans (ROS 2); the identity of the rows it has is the target
DRAIN_S = 3.0


@pytest.fixture(scope="module")
def isolated() -> None:
    reason = can_isolate()
    if reason:
        pytest.skip(reason)


def test_mros_qm_adapts_the_sim_through_parameters(isolated: None, tmp_path: Path) -> None:
    models = tmp_path / "models"
    train_models(synthetic_campaign(configs=CONFIGS, n_instances=2, steps=120, seed=1), models,
                 families=("linear", "polynomial"))
    scenario = write_store(tmp_path / "store", 1)
    run_dir, node_dir, bag = tmp_path / "run", tmp_path / "node", tmp_path / "mission_mcap"
    logs = tmp_path / "logs"
    logs.mkdir()
    argv = namespace_script({
        "sim": cli("ros2", "sim", str(scenario), "--config", CONFIGS[0], "--rate", "4", "--out", str(run_dir),
                   "--record", str(bag)),
        "node": cli("ros2", "node", "--system", "mros_qm", "--models", str(models), "--use-sim-time",
                    "--wait", str(MISSION_TIMEOUT_S), "--out", str(node_dir)),
    }, logs)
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
        time.sleep(DRAIN_S)  # the node may still be working through the mission's last messages
        end(logs, "node")
        script.wait(timeout=30)
    finally:
        for name in ("sim", "node"):
            end(logs, name)
        if script.poll() is None:
            script.kill()
            script.wait(timeout=10)
    sim_log, node_log = (logs / "sim.log").read_text(), (logs / "node.log").read_text()
    assert (run_dir / "summary.json").exists(), sim_log + node_log
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "reached", sim_log
    assert summary["transport"] == "ros2"
    applied = [a for a in summary["adaptations"] if a.get("from_parameters")]
    assert applied, sim_log + node_log
    # every swap the sim made was asked for by the node, and the node saw it applied
    assert "applied in" in node_log, node_log
    assert "stopped;" in node_log, node_log  # SIGTERM ended the node cleanly
    assert "Traceback" not in sim_log + node_log
    # the recorded MCAP bag reproduces the node's rows
    live = pd.read_parquet(node_dir / "metrics.parquet")
    live = live[live["safety"].notna()]  # rows of decisions skipped while no scan came have no metrics
    observed = observe_bag(bag, tmp_path / "observed.parquet", costmap_topic="/local_costmap/costmap",
                           plan_topic="/plan")
    assert len(live) >= COVERED * len(observed), (len(live), len(observed))
    for column in ("safety", *(c for c in observed.columns if c.startswith("narrowness"))):
        assert identical_share(live, observed, column) >= IDENTICAL, column
