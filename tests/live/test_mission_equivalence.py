"""The live core fed a mission's inputs gives the mission's observer values and the mission's switches."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from rosbags.typesys import Stores

from ctxnav.live import LiveCore, load_reconfiguration_map
from ctxnav.live.replay import bag_records, replay, rows_frame
from ctxnav.observe import ObserverSuite, observe_bag
from tests.live.conftest import BASE_NS, START, Mission, cycle_records, strict_supervisor, write_mission_bag

COLUMNS = ObserverSuite().columns


def test_rows_equal_the_missions_observer_values(mission: Mission) -> None:
    core = LiveCore(start_config=START)
    out = core.push_all(cycle_records(mission.cycles))
    # as observe-bag, no row before the first plan: the mission plans in its first cycle, after observing
    planned = [c for c in mission.cycles if c.plan is not None]
    assert planned[0].k == 1 and len(out.rows) == len(planned) == len(mission.cycles) - 1
    for row, cycle in zip(out.rows, planned, strict=True):
        assert row["t"] == pytest.approx(cycle.t, abs=1e-9)
        for column in COLUMNS:
            if column.startswith("performance"):
                # the mission's window opened one cycle earlier, without a plan; full windows agree (t from
                # stamps differs from the mission's sum of 0.05 s steps in the last bit)
                if cycle.t >= 2.0 + 0.05:
                    assert row[column] == pytest.approx(cycle.metrics[column], rel=1e-12), f"{column} at t={cycle.t}"
                continue
            np.testing.assert_equal(row[column], cycle.metrics[column], err_msg=f"{column} at t={cycle.t}")


def test_switches_equal_the_missions(mission: Mission) -> None:
    core = LiveCore(start_config=START, supervisor=strict_supervisor(),
                    reconfiguration_map=load_reconfiguration_map("move_base"))
    out = core.push_all(cycle_records(mission.cycles))
    switches = [(r.t, r.from_config, r.config) for r in out.requests if r.step == 0]
    # the mission's loop started one cycle earlier (its first cycle had no plan, which gives no live row),
    # so each reasoning slot, and each switch, comes one 50 ms cycle later live
    assert switches == [(pytest.approx(a.t + 0.05, abs=1e-9), a.from_config, a.to_config)
                        for a in mission.adaptations]
    assert len(switches) >= 2 and any(r.node == "/move_base" for r in out.requests)
    decided = [row for row in out.rows if row["decision"] == "switch"]
    assert [row["t"] for row in decided] == [s[0] for s in switches]
    # every row names the configuration the robot ran when the row was computed
    assert out.rows[0]["config"] == START


@pytest.mark.parametrize("store", [pytest.param(Stores.ROS1_NOETIC, id="ros1"),
                                   pytest.param(Stores.ROS2_HUMBLE, id="ros2")])
def test_replayed_bag_gives_observe_bags_rows(mission: Mission, mission_bag, tmp_path, store: Stores) -> None:
    bag = mission_bag if store == Stores.ROS1_NOETIC else write_mission_bag(
        tmp_path / "mission_ros2", store, cycle_records(mission.cycles, costmap_every=2))
    expected = observe_bag(bag, tmp_path / "observed.parquet")
    start, records = bag_records(bag)
    assert start == BASE_NS
    core = LiveCore(start_config=START, time_origin_ns=start)
    live = rows_frame(core, replay(core, records))
    assert len(live) == len(expected) == len(mission.cycles) - 1
    pd.testing.assert_frame_equal(live[list(expected.columns)], expected)
    # the share of identical safety and narrowness values the live node is held to: all of them
    for column in ("safety", *(c for c in COLUMNS if c.startswith("narrowness"))):
        a, b = live[column].to_numpy(), expected[column].to_numpy()
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        assert same.mean() == 1.0, column
