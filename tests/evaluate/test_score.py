"""The BARN score, the first-motion clock, the reference path, and scenario folders and globs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ctxnav.evaluate import EvaluateError, parse_scenarios
from ctxnav.evaluate.metrics import run_metrics
from ctxnav.evaluate.score import barn_score, first_motion_s, reference_path_length_m
from ctxnav.evaluate.spec import parse_scoring
from ctxnav.evaluate.table import aggregate_runs
from ctxnav.world.occupancy import OCCUPIED
from ctxnav.world.robot import default_robot
from ctxnav.world.scenario import load_scenario
from tests.helpers import ROOM_SCENARIO, box_room, write_room_scenario

BOXER = default_robot().polygon


@pytest.mark.parametrize(("success", "time_s", "t_opt", "expected"), [
    (True, 1.0, 2.0, 0.5),       # faster than 2 T_opt: clipped up to 4 s -> 2 / 4
    (True, 4.0, 2.0, 0.5),       # exactly 2 T_opt
    (True, 10.0, 2.0, 0.2),      # 2 / 10
    (True, 16.0, 2.0, 0.125),    # 8 T_opt
    (True, 100.0, 2.0, 0.125),   # slower than 8 T_opt: clipped down to 16 s
    (False, 4.0, 2.0, 0.0),      # a failure scores 0
])
def test_barn_score(success, time_s, t_opt, expected):
    assert barn_score(success, time_s, t_opt) == pytest.approx(expected)


def test_barn_score_without_a_reference_is_nan():
    assert math.isnan(barn_score(True, 3.0, math.nan)) and math.isnan(barn_score(True, 3.0, 0.0))


def test_first_motion_is_the_first_row_0_1_m_from_the_start():
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    x = np.array([1.0, 1.0, 1.05, 1.1, 1.3])  # 0.1 m away at t = 1.5
    assert first_motion_s(t, x, np.zeros(5)) == 1.5
    assert math.isnan(first_motion_s(t, np.ones(5), np.zeros(5)))


def _frame() -> pd.DataFrame:
    # the robot waits 2 s, then drives 0.5 m/s along x; rows every 0.5 s until 10 s
    t = np.arange(0.0, 10.01, 0.5)
    x = np.where(t < 2.0, 0.0, 0.5 * (t - 2.0))
    return pd.DataFrame({"t": t, "x": x, "y": 0.0 * t, "v": np.where(t < 2.0, 0.0, 0.5), "safety": 1.0 + 0 * t,
                         "contact": False})


def test_the_first_motion_clock_and_the_score_of_a_run():
    summary = {"time_to_completion_s": 10.0, "outcome": "reached", "contacts": 0}
    start = run_metrics(_frame(), summary, 0.8)
    assert start.time_to_completion_s == 10.0 and math.isnan(start.score)
    # 0.1 m from the start first at t = 2.5 (x = 0.25); T = 7.5 s; T_opt = 2 s: 2 / clip(7.5, 4, 16)
    moved = run_metrics(_frame(), summary, 0.8, clock="first_motion", t_opt_s=2.0)
    assert (moved.clock_start_s, moved.time_to_completion_s) == (2.5, 7.5)
    assert moved.score == pytest.approx(2.0 / 7.5)
    # a contact makes it a failure of the BARN challenge, though it reached the goal
    touched = run_metrics(_frame(), {**summary, "contacts": 1}, 0.8, clock="first_motion", t_opt_s=2.0)
    assert touched.reached and not touched.success and touched.score == 0.0


def test_table_rates_and_mean_score():
    ok = {"time_to_completion_s": 10.0, "outcome": "reached", "contacts": 0}
    runs = [run_metrics(_frame(), ok, 0.8, t_opt_s=2.0),
            run_metrics(_frame(), {**ok, "contacts": 2}, 0.8, t_opt_s=2.0),
            run_metrics(_frame(), {**ok, "outcome": "timeout"}, 0.8, t_opt_s=2.0),
            run_metrics(_frame(), {**ok, "outcome": "aborted"}, 0.8, t_opt_s=2.0)]
    row = aggregate_runs(runs)
    assert (row["success_rate"], row["contact_rate"], row["timeout_rate"]) == (0.25, 0.25, 0.25)
    assert row["score"] == pytest.approx(round((2.0 / 10.0) / 4, 4))


def test_reference_path_length_straight_and_around_a_wall(tmp_path):
    sc = load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO))
    assert reference_path_length_m(sc, BOXER, "straight") == pytest.approx(4.0)
    # an empty room: the grid path between the cell centres of (1, 2) and (5, 2), 80 cells along a row
    assert reference_path_length_m(sc, BOXER) == pytest.approx(4.0)
    walled = box_room()
    walled.data[:60, 60] = OCCUPIED  # a wall at x = 3 m from the floor up to y = 3 m: go over it
    sc = load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO, walled))
    planned = reference_path_length_m(sc, BOXER)
    # at least the detour through (3, 3 + 0.275): two legs of hypot(2, 1.275)
    assert planned >= 2 * math.hypot(2.0, 1.275) - 0.1
    assert planned < 2 * math.hypot(2.0, 1.4) + 0.3


def test_scoring_options_are_checked():
    assert parse_scoring("first_motion", "straight", 2.0).speed_mps == 2.0
    for args, match in ((("later", "planned", None), "--clock: 'later'"),
                        (("start", "astar", None), "--score-path"),
                        (("start", "planned", math.nan), "--score-speed"),
                        (("start", "planned", 0.0), "--score-speed")):
        with pytest.raises(EvaluateError, match=match):
            parse_scoring(*args)


def _worlds(tmp_path, n: int):
    for i in range(n):
        folder = tmp_path / "worlds" / f"w{i}"
        folder.mkdir(parents=True)
        write_room_scenario(folder, ROOM_SCENARIO.replace("name: room", f"name: room{i}"))
    return tmp_path / "worlds"


def test_a_folder_or_a_glob_stands_for_its_scenario_files(tmp_path):
    root = _worlds(tmp_path, 3)
    specs = parse_scenarios([str(root)])
    assert [s.scenario_type for s in specs] == ["room0", "room1", "room2"]  # map.yaml files left out
    assert {s.source for s in specs} == {str(root)} and {s.family for s in specs} == {"worlds"}
    globbed = parse_scenarios([str(root / "w[12]" / "*.yaml")])
    assert [s.scenario_type for s in globbed] == ["room1", "room2"]


def test_a_folder_without_scenarios_or_with_two_of_one_type_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(EvaluateError, match="no scenario YAML there"):
        parse_scenarios([str(tmp_path / "empty")])
    root = _worlds(tmp_path, 2)
    (root / "w1" / "scenario.yaml").write_text(ROOM_SCENARIO.replace("name: room", "name: room0"))
    with pytest.raises(EvaluateError, match="are both of scenario type 'room0'"):
        parse_scenarios([str(root)])
