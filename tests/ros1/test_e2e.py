"""End to end over a real ROS 1 master: ctxnav ros1 sim (a store mission, recorded) and ctxnav ros1 node (mros_qm).

The master, the sim and the node run as subprocesses inside ``unshare -n`` (loopback only, a random master
port), every wait is bounded and each process is ended by its PID. The node's rows must be what
``observe-bag`` computes from the sim's bag.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ctxnav.observe import observe_bag
from tests.live.transports import check_mission, identical_share, mission_commands, run_mission
from tests.ros1.helpers import ros1_missing, ros1_script

pytestmark = [pytest.mark.ros1, pytest.mark.slow]
# both planner kinds: move_base switches between them through base_local_planner
CONFIGS = ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "teb_v2_a1_b1")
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
    bag, logs = tmp_path / "mission.bag", tmp_path / "logs"
    logs.mkdir()
    argv = ros1_script(mission_commands("ros1", tmp_path, CONFIGS, bag, ("--wait", "60")), logs)
    sim_log, node_log = run_mission(argv, logs, tmp_path / "run", drain_s=DRAIN_S, end_wait_s=60,
                                    daemons=("master",))
    applied = check_mission("ros1", tmp_path, sim_log, node_log, lambda out: observe_bag(bag, out))
    outcomes = [json.loads(x) for x in (tmp_path / "node" / "adaptations.jsonl").read_text().splitlines()]
    assert outcomes and all(o["result"] == "applied" for o in outcomes), node_log
    # every swap the sim made was asked for by the node, in order
    asked = [o["config"] for o in outcomes if o["step"] == o["steps"] - 1]
    assert [a["to"] for a in applied] == asked[:len(applied)], (applied, asked)
