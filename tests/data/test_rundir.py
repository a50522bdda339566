"""Run directories: files, summary figures, byte-for-byte determinism, nothing half-written."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from ctxnav.data.rundir import COLUMNS, RunRequest, execute_run_into, summarize
from ctxnav.nav.mission import ContactEvent, MissionResult
from ctxnav.world.scenario import Scenario, ScenarioFile
from tests.helpers import box_room


def room() -> Scenario:
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(1.0, 2.0, 0.0), goal=(5.0, 2.0, 0.0),
                        goal_tolerance=0.5, timeout_s=30.0)
    return Scenario(spec=spec, grid_map=box_room(6.0, 4.0))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for name in ("a", "b"):
        execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=4), root / name)
    return root


def test_run_directory_holds_the_three_files(runs):
    assert sorted(p.name for p in (runs / "a").iterdir()) == [".ctxnav", "summary.json", "timeseries.parquet",
                                                              "trajectory.png"]
    frame = pd.read_parquet(runs / "a" / "timeseries.parquet")
    assert list(frame.columns) == list(COLUMNS)
    assert frame["t"].diff().dropna().max() <= 0.1 + 1e-9  # logged at >= 10 Hz
    summary = json.loads((runs / "a" / "summary.json").read_text())
    for key in ("outcome", "time_to_completion_s", "avg_safety", "min_safety", "time_below_threshold_s",
                "path_length_m", "contacts", "contact_time_s", "contact_events", "adaptations", "configs_used", "seed",
                "scenario", "wall_time_s"):
        assert key in summary
    assert summary["outcome"] == "reached" and summary["rows"] == len(frame)
    assert summary["path_length_m"] == pytest.approx(3.5, abs=0.6)


def test_same_seed_same_bytes(runs):
    for name in ("timeseries.parquet", "trajectory.png"):
        assert (runs / "a" / name).read_bytes() == (runs / "b" / name).read_bytes()
    a, b = (json.loads((runs / n / "summary.json").read_text()) for n in ("a", "b"))
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b


def test_summary_figures_from_a_hand_made_series():
    frame = pd.DataFrame({"t": [0.0, 0.05, 0.10, 0.15], "x": [0.0, 0.3, 0.3, 0.3], "y": [0.0, 0.0, 0.4, 0.4],
                          "safety": [1.0, 0.5, 0.7, 0.2]})
    result = MissionResult(outcome="reached", time_s=0.15, rows=[], adaptations=[], recoveries=[],
                           configs_used=["c"], obstacles=[], replans=1,
                           contacts=[ContactEvent(0.05, 0.1, 0.3, 0.0), ContactEvent(0.15, 0.05, 0.3, 0.4)],
                           contact_time_s=0.15)
    s = summarize(result, frame, threshold=0.6)
    assert s["contacts"] == 2 and s["contact_time_s"] == pytest.approx(0.15)
    assert s["contact_events"][0] == {"t": 0.05, "duration_s": 0.1, "x": 0.3, "y": 0.0}
    assert s["avg_safety"] == pytest.approx(0.6) and s["min_safety"] == 0.2
    assert s["time_below_threshold_s"] == pytest.approx(0.1)  # two samples below 0.6, 0.05 s each
    assert s["path_length_m"] == pytest.approx(0.7)
    assert s["invalid_scan_rows"] == 0


def test_summary_leaves_rows_without_a_scan_return_out_of_the_safety_figures():
    frame = pd.DataFrame({"t": [0.0, 0.05, 0.10, 0.15, 0.20], "x": [0.0] * 5, "y": [0.0] * 5,
                          "safety": [1.0, math.nan, 0.5, math.nan, 0.3],
                          "scan_valid": [1.0, 0.0, 1.0, 0.0, 1.0]})
    result = MissionResult(outcome="timeout", time_s=0.2, rows=[], adaptations=[], recoveries=[],
                           configs_used=["c"], obstacles=[], replans=0)
    s = summarize(result, frame, threshold=0.6)
    assert s["invalid_scan_rows"] == 2
    assert s["avg_safety"] == pytest.approx(0.6)  # (1.0 + 0.5 + 0.3) / 3, not NaN
    assert s["min_safety"] == 0.3
    assert s["time_below_threshold_s"] == pytest.approx(0.1)  # 0.5 and 0.3: two valid rows, 0.05 s each
    blind = summarize(result, frame.assign(safety=math.nan, scan_valid=0.0), threshold=0.6)
    assert blind["invalid_scan_rows"] == 5 and math.isnan(blind["avg_safety"]) and math.isnan(blind["min_safety"])


def test_failed_run_leaves_nothing(tmp_path, monkeypatch):
    from ctxnav.nav import mission

    def boom(self, config, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(mission.MissionRunner, "run", boom)
    with pytest.raises(RuntimeError):
        execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=0), tmp_path / "r")
    assert list(tmp_path.iterdir()) == []


def test_resolve_stack_reads_a_settings_file_again_after_it_changed(tmp_path: Path) -> None:
    from ctxnav.data.rundir import resolve_stack

    path = tmp_path / "nav.yaml"
    path.write_text("DWAPlannerROS:\n  max_vel_x: 0.5\n")
    _, first = resolve_stack(None, ("paper", str(path)))
    path.write_text("DWAPlannerROS:\n  max_vel_x: 0.7\n")  # same size, written within the same tick
    _, second = resolve_stack(None, ("paper", str(path)))
    assert first.planner_overrides["dwa"]["max_vel_x"] == 0.5
    assert second.planner_overrides["dwa"]["max_vel_x"] == 0.7
