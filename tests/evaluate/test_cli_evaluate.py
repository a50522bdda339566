"""``ctxnav evaluate``: one-line errors with exit code 2, and a small end-to-end run that resumes."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.evaluate import TABLE_COLUMNS

runner = CliRunner()


@pytest.mark.parametrize(("args", "start"), [
    (["--configs", "dwa_v9"], "error: --configs: unknown configuration 'dwa_v9'"),
    (["--scenarios", "store:7"], "error: --scenarios: no store mission '7'"),
    (["--scenarios", "mall"], "error: --scenarios: unknown scenario 'mall'"),
    (["--scenarios", "{tmp}/missing.yaml"], "error: --scenarios: {tmp}/missing.yaml: no such scenario file"),
    (["--seeds", "3-1"], "error: --seeds: range '3-1' runs backwards"),
    (["--seeds", "x"], "error: --seeds: 'x' is not a seed"),
    (["--seeds", "-1"], "error: --seeds: negative seed"),
    (["--workers", "0"], "error: --workers: must be at least 1, got 0"),
    (["--backend", "slurm"], "error: --backend: unknown backend 'slurm'"),
    (["--config-file", "{tmp}/none.yaml"], "error: {tmp}/none.yaml: cannot read configuration file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, start):
    out = tmp_path / "out"
    result = runner.invoke(app, ["evaluate", "--out", str(out), *(a.format(tmp=tmp_path) for a in args)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(start.format(tmp=tmp_path)), result.output
    assert lines[0].endswith(")"), "the message says what to do"
    assert not out.exists()


def test_refuses_a_directory_of_another_command(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "ctxnav-campaign/1"}))
    result = runner.invoke(app, ["evaluate", "--out", str(tmp_path), "--configs", "dwa_v1_a0_b0", "--scenarios",
                                 "store:1", "--seeds", "0"])
    assert result.exit_code == 2
    assert "holds ctxnav-campaign/1, not an evaluation (use a new --out)" in result.output
    assert not (tmp_path / "runs").exists()


def test_refuses_a_directory_holding_user_files(tmp_path):
    (tmp_path / "thesis.txt").write_text("x")
    result = runner.invoke(app, ["evaluate", "--out", str(tmp_path), "--configs", "dwa_v1_a0_b0", "--scenarios",
                                 "store:1", "--seeds", "0"])
    assert result.exit_code == 2
    assert "thesis.txt" in result.output and "nothing was deleted" in result.output
    assert (tmp_path / "thesis.txt").read_text() == "x" and not (tmp_path / "runs").exists()


def _summaries(out):
    return {p: p.stat().st_mtime_ns for p in sorted((out / "runs").rglob("summary.json"))}


@pytest.mark.slow
def test_evaluate_end_to_end_resumes_without_rerunning(tmp_path):
    out = tmp_path / "eval"
    args = ["evaluate", "--configs", "dwa_v1_a0_b0,teb_v1_a0_b0", "--scenarios", "store:1", "--seeds", "0",
            "--workers", "1", "--out", str(out)]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    assert "2 runs: 0 reused, 2 ran, 0 failed" in first.output
    for config in ("dwa_v1_a0_b0", "teb_v1_a0_b0"):
        run = out / "runs" / config / "store_m1" / "seed_0"
        # hidden entries (markers of the output-directory checks) are not run files
        assert sorted(p.name for p in run.iterdir() if not p.name.startswith(".")) == ["summary.json",
                                                                                        "timeseries.parquet"]
    assert (out / "scenarios" / "store_m1" / "scenario.yaml").is_file()
    assert (out / "evaluate.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["format"] == "ctxnav-evaluate/1" and manifest["status"]["complete"]
    assert manifest["resolved"]["scenarios"] == [{"scenario_type": "store_m1", "source": "store:1",
                                                  "path": "scenarios/store_m1/scenario.yaml"}]
    table = pd.read_csv(out / "table.csv")
    assert list(table.columns) == list(TABLE_COLUMNS)
    assert table[["config", "planner", "scenario_type", "runs"]].values.tolist() == [
        ["dwa_v1_a0_b0", "dwa", "store_m1", 1], ["teb_v1_a0_b0", "teb", "store_m1", 1]]
    assert table["mean_speed_share"].between(0.0, 1.0).all() and table["avg_safety"].between(0.0, 1.0).all()
    assert "| dwa_v1_a0_b0 | dwa | store_m1 | 1 |" in (out / "table.md").read_text()
    csv = (out / "table.csv").read_bytes()
    mtimes = _summaries(out)

    second = runner.invoke(app, args)
    assert second.exit_code == 0, second.output
    assert "2 runs: 2 reused, 0 ran, 0 failed" in second.output
    assert _summaries(out) == mtimes
    assert (out / "table.csv").read_bytes() == csv

    # a run made with other parameters of its configuration is not reused; run again, it gives the same figures
    stale = out / "runs" / "teb_v1_a0_b0" / "store_m1" / "seed_0" / "summary.json"
    summary = json.loads(stale.read_text())
    summary["config_params"]["max_vel_x"] = 0.5
    stale.write_text(json.dumps(summary))
    third = runner.invoke(app, args)
    assert third.exit_code == 0, third.output
    assert "the run used other parameters of teb_v1_a0_b0; it will be run again" in third.output
    assert "2 runs: 1 reused, 1 ran, 0 failed" in third.output
    assert (out / "table.csv").read_bytes() == csv


def test_failing_runs_are_recorded_and_exit_1(tmp_path, monkeypatch):
    import ctxnav.data.rundir

    def explode(*_args, **_kwargs):
        raise RuntimeError("planner blew up")

    monkeypatch.setattr(ctxnav.data.rundir, "execute_run_into", explode)
    out = tmp_path / "eval"
    result = runner.invoke(app, ["evaluate", "--configs", "dwa_v1_a0_b0", "--scenarios", "store:1", "--seeds", "0,1",
                                 "--workers", "1", "--out", str(out)])
    assert result.exit_code == 1, result.output
    assert "run dwa_v1_a0_b0__store_m1__seed_0 failed: RuntimeError: planner blew up" in result.output
    assert "2 runs: 0 reused, 0 ran, 2 failed" in result.output
    failure = json.loads((out / "failures" / "dwa_v1_a0_b0__store_m1__seed_1.json").read_text())
    assert failure["seed"] == 1 and failure["error"] == "RuntimeError: planner blew up"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"]["failed"] == 2 and not manifest["status"]["complete"]
    assert (out / "table.csv").read_text().strip() == ",".join(TABLE_COLUMNS)
    assert not (out / "evaluate.png").exists()


@pytest.mark.slow
def test_robot_and_nav_settings_are_recorded_and_part_of_the_reuse_check(tmp_path):
    from tests.helpers import ROOM_SCENARIO, write_room_scenario

    scenario = write_room_scenario(tmp_path, ROOM_SCENARIO)
    params = tmp_path / "dwa_local_planner_params.yaml"
    params.write_text("DWAPlannerROS:\n  max_vel_x: 1.2\n  max_vel_trans: 1.2\n")
    out = tmp_path / "eval"
    base = ["evaluate", "--configs", "dwa_v1_a0_b0", "--scenarios", str(scenario), "--seeds", "0", "--workers", "1",
            "--backend", "serial", "--out", str(out)]
    compact = [*base, "--robot", "compact", "--nav-settings", "paper", "--nav-settings", str(params)]
    first = runner.invoke(app, compact)
    assert first.exit_code == 0, first.output
    assert "1 run: 0 reused, 1 ran, 0 failed" in first.output
    run = out / "runs" / "dwa_v1_a0_b0" / "room" / "seed_0"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["robot"] == "compact" and summary["nav_settings"] == ["paper", str(params)]
    assert len(summary["stack_digest"]) == 16
    speeds = pd.read_parquet(run / "timeseries.parquet")["v"]
    assert 0.8 + 0.1 < speeds.max() <= 1.2 + 1e-9  # the file's max_vel_x, not the configuration's 0.8
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["asked"]["robot"] == "compact" and manifest["asked"]["nav_settings"] == ["paper", str(params)]
    resolved = manifest["resolved"]
    assert (resolved["robot"], resolved["nav_settings"], resolved["stack_digest"]) == (
        "compact", ["paper", str(params)], summary["stack_digest"])
    # the speed share is of the file's 1.2 m/s: the robot cannot exceed it, so the share stays ≤ 1
    assert pd.read_csv(out / "table.csv")["mean_speed_share"].between(0.0, 1.0).all()

    again = runner.invoke(app, compact)
    assert again.exit_code == 0, again.output
    assert "1 run: 1 reused, 0 ran, 0 failed" in again.output

    # the same file with another value: same names, other digest, so the run is not reused
    params.write_text("DWAPlannerROS:\n  max_vel_x: 1.0\n  max_vel_trans: 1.0\n")
    # in the same process: the edited file is read again, not served from a cache keyed by its name
    changed = runner.invoke(app, compact)
    assert changed.exit_code == 0, changed.output
    assert "the run used another robot or nav-stack settings (stack_digest=" in changed.output
    assert "1 run: 0 reused, 1 ran, 0 failed" in changed.output

    # the default robot and settings: not the compact run either
    default = runner.invoke(app, base)
    assert default.exit_code == 0, default.output
    assert "(robot='compact', not 'boxer')" in default.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["robot"] == "boxer" and summary["nav_settings"] == []


def test_evaluate_refuses_a_bad_robot_or_settings_file_before_running(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("DWAPlannerROS:\n  max_vel_xx: 1.0\n")
    out = tmp_path / "eval"
    cases = ((["--robot", "no-such-robot"], "no such robot file"),
             (["--nav-settings", "paper", "--nav-settings", str(bad)], "'DWAPlannerROS.max_vel_xx'"))
    for extra, needle in cases:
        result = runner.invoke(app, ["evaluate", "--configs", "dwa_v1_a0_b0", "--scenarios", "store:1", "--seeds",
                                     "0", "--out", str(out), *extra])
        assert result.exit_code == 2, result.output
        lines = [line for line in result.output.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], lines
        assert not out.exists()


def test_evaluate_a_folder_of_generated_worlds_gives_the_table_and_figure(tmp_path):
    worlds = tmp_path / "fields"
    made = runner.invoke(app, ["scenario", "field", "--out", str(worlds), "--count", "3", "--length", "2",
                               "--width", "3", "--obstacles", "1"])
    assert made.exit_code == 0, made.output
    assert sorted(p.name for p in worlds.iterdir()) == ["field_000", "field_001", "field_002"]
    out = tmp_path / "eval"
    res = runner.invoke(app, ["evaluate", "--configs", "dwa_v1_a0_b0", "--scenarios", str(worlds), "--seeds", "0",
                              "--workers", "1", "--clock", "first_motion", "--score-path", "straight",
                              "--score-speed", "1.0", "--out", str(out)])
    assert res.exit_code in (0, 1), res.output
    assert "3 runs: 0 reused, 3 ran, 0 failed" in res.output
    table = pd.read_csv(out / "table.csv")
    # one row per world, then the folder's pooled row
    assert table["scenario_type"].tolist() == ["field_000", "field_001", "field_002", "fields"]
    pooled = table.iloc[-1]
    assert pooled["runs"] == 3
    assert pooled["success_rate"] + pooled["timeout_rate"] <= 1.0 and 0.0 <= pooled["score"] <= 0.5
    # straight reference: 4.4 m from start to goal at 1 m/s, so a success scores 4.4 / clip(T, 8.8, 35.2)
    for r in table.iloc[:3].itertuples():
        if r.success_rate == 1.0:
            assert r.score == pytest.approx(4.4 / min(max(r.time_to_completion_s, 8.8), 35.2), abs=1e-3)
    assert (out / "evaluate.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["resolved"]["scoring"] == {"clock": "first_motion", "path": "straight", "speed_mps": 1.0}
    assert "Times run from the first motion" in (out / "table.md").read_text()
