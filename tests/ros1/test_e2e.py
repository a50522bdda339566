"""End to end over a real ROS 1 master: ctxnav ros1 sim (a store mission, recorded) and ctxnav ros1 node (mros_qm).

The master, the sim and the node run as subprocesses inside ``unshare -n`` (loopback only, a random master
port), every wait is bounded and each process is ended by its PID. The node's rows must be what
``observe-bag`` computes from the sim's bag.
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ctxnav.models import train_models
from ctxnav.models.synthetic import synthetic_campaign
from ctxnav.observe import observe_bag
from ctxnav.world.store import write_store
from tests.ros1.helpers import ros1_missing, ros1_script
from tests.ros2.helpers import cli, end, identical_share, running

pytestmark = [pytest.mark.ros1, pytest.mark.slow]
# both planner kinds: move_base switches between them through base_local_planner
CONFIGS = ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "teb_v2_a1_b1")
MISSION_TIMEOUT_S = 600.0  # a cold numba cache compiles the stack first (about 2 min on 2 cores)
IDENTICAL = 0.99  # share of the node's rows whose safety and narrowness equal observe-bag's
COVERED = 0.5  # share of the bag's scans the node observed: it starts later, and on a loaded machine it lags (ROS 1)
# or loses best-effort scans (ROS 2); the identity of the rows it has is the target
DRAIN_S = 2.0


def test_identical_share_compares_rows_by_stamp() -> None:
    live = pd.DataFrame({"stamp_ns": [1, 2, 3, 4], "safety": [0.5, np.nan, 0.7, 0.9]})
    bag = pd.DataFrame({"stamp_ns": [2, 1, 3], "safety": [np.nan, 0.5, 0.71]})
    # stamp 1 equal, 2 both NaN, 3 differs, 4 has no bag row
    assert identical_share(live, bag, "safety") == 0.5


def test_mros_qm_adapts_the_sim_through_dynamic_reconfigure(tmp_path: Path) -> None:
    reason = ros1_missing()
    if reason:
        pytest.skip(reason)
    models = tmp_path / "models"
    train_models(synthetic_campaign(configs=CONFIGS, n_instances=2, steps=120, seed=1), models,
                 families=("linear", "polynomial"))
    scenario = write_store(tmp_path / "store", 1)
    run_dir, node_dir, bag = tmp_path / "run", tmp_path / "node", tmp_path / "mission.bag"
    logs = tmp_path / "logs"
    logs.mkdir()
    argv = ros1_script({
        "sim": cli("ros1", "sim", str(scenario), "--config", CONFIGS[0], "--rate", "4", "--out", str(run_dir),
                   "--record", str(bag), "--wait", "60"),
        "node": cli("ros1", "node", "--system", "mros_qm", "--models", str(models), "--use-sim-time",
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
        script.wait(timeout=60)
    finally:
        for name in ("sim", "node", "master"):
            end(logs, name)
        if script.poll() is None:
            script.kill()
            script.wait(timeout=10)
    sim_log, node_log = (logs / "sim.log").read_text(), (logs / "node.log").read_text()
    assert (run_dir / "summary.json").exists(), sim_log + node_log
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "reached", sim_log
    assert summary["transport"] == "ros1"
    applied = [a for a in summary["adaptations"] if a.get("from_parameters")]
    assert applied, sim_log + node_log
    outcomes = [json.loads(x) for x in (node_dir / "adaptations.jsonl").read_text().splitlines()]
    assert outcomes and all(o["result"] == "applied" for o in outcomes), node_log
    # every swap the sim made was asked for by the node, in order
    asked = [o["config"] for o in outcomes if o["step"] == o["steps"] - 1]
    assert [a["to"] for a in applied] == asked[:len(applied)], (applied, asked)
    assert "stopped;" in node_log, node_log  # SIGTERM ended the node cleanly
    assert "Traceback" not in sim_log + node_log
    # the recorded bag reproduces the node's rows
    live = pd.read_parquet(node_dir / "metrics.parquet")
    live = live[live["safety"].notna()]  # rows of decisions skipped while no scan came have no metrics
    observed = observe_bag(bag, tmp_path / "observed.parquet")
    assert len(live) >= COVERED * len(observed), (len(live), len(observed))
    for column in ("safety", *(c for c in observed.columns if c.startswith("narrowness"))):
        assert identical_share(live, observed, column) >= IDENTICAL, column
