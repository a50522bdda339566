"""The fault suite: store missions under sensor and odometry faults, one row per fault, nothing non-finite."""

from __future__ import annotations

import pandas as pd
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.experiments.faults import FAULTS, non_finite_observer_values, run_faults

runner = CliRunner()


def test_the_suite_runs_each_fault_and_writes_its_table(tmp_path):
    report = run_faults(tmp_path / "f", faults=["none", "dropout_nan", "odom_jump_1e6"], configs=["dwa_v1_a0_b0"],
                        missions=[1], seeds=[0])
    table = report.table
    assert list(table["fault"]) == ["none", "dropout_nan", "odom_jump_1e6"]
    assert (table[["non_finite_commands", "non_finite_observer", "crashes"]] == 0).all().all()
    assert table.loc[table["fault"] == "none", "reached"].item() == 1  # the control reaches the goal
    assert {p.name for p in (tmp_path / "f").iterdir()} >= {"runs.csv", "faults.csv", "faults.md", ".ctxnav"}
    assert len(pd.read_csv(tmp_path / "f" / "runs.csv")) == 3
    assert "| dropout_nan | 20 % of beams NaN | dwa_v1_a0_b0 | 1 |" in (tmp_path / "f" / "faults.md").read_text()


def test_non_finite_observer_values_except_nan_safety_on_an_invalid_scan():
    rows = [{"safety": float("nan"), "d_obs": float("nan"), "scan_valid": 0.0, "performance": 0.1},
            {"safety": float("nan"), "d_obs": 1.0, "scan_valid": 1.0, "performance": float("inf")}]
    assert non_finite_observer_values(rows, ["safety", "d_obs", "performance"]) == 2


def test_an_unknown_fault_is_one_line_exit_2(tmp_path):
    result = runner.invoke(app, ["faults", "--out", str(tmp_path / "f"), "--faults", "warp"])
    assert result.exit_code == 2
    assert result.output.startswith("error: --faults: unknown fault 'warp' (give some of none, ")
    assert not (tmp_path / "f").exists()
    assert len(FAULTS) >= 10
