"""The experiment: every system on the same seeds, identical tables for identical seeds, run with --system."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.data.backends import LocalBackend
from ctxnav.experiments.experiment import DEFAULT_SYSTEMS, run_experiment
from ctxnav.models import train_models
from ctxnav.models.synthetic import synthetic_campaign
from ctxnav.world.store import write_store

CONFIGS = ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "dwa_v2_a0_b1", "teb_v2_a1_b1")


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    train_models(synthetic_campaign(configs=CONFIGS, n_instances=2, steps=120, seed=1), out,
                 families=("linear", "polynomial"))
    return out


@pytest.mark.slow
def test_same_seeds_give_the_same_table(models_dir, tmp_path):
    tables = []
    for name in ("a", "b"):
        run_experiment(tmp_path / name, models_dir=models_dir, runs=1, missions=(2,), systems=DEFAULT_SYSTEMS,
                       backend=LocalBackend(2), progress=False, warn=lambda _m: None)
        tables.append((tmp_path / name / "results.csv").read_text())
    assert tables[0] == tables[1]
    lines = tables[0].splitlines()
    assert lines[0] == ("mission,system,seed,outcome,time_to_completion_s,avg_safety,min_safety,"
                        "time_below_threshold_s,adaptations,contacts")
    assert sorted(line.split(",")[1] for line in lines[1:]) == ["MROS", "MROS_qm", "S0", "S1"]
    assert len({line.split(",")[2] for line in lines[1:]}) == 1  # one seed shared by every system
    assert (tmp_path / "a" / "figure.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_run_with_a_system_logs_adaptations(models_dir, tmp_path):
    write_store(tmp_path / "s", 3)
    result = CliRunner().invoke(app, ["run", str(tmp_path / "s" / "scenario.yaml"), "--system", "mros_qm",
                                      "--models", str(models_dir), "--seed", "3", "--out", str(tmp_path / "r")])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["system"] == "mros_qm" and summary["configs_used"][0] == "dwa_v1_a0_b0"
    for a in summary["adaptations"]:
        assert {"t", "from", "to", "reason", "x", "y"} <= set(a)
        assert a["to"] in CONFIGS
    assert len(summary["configs_used"]) == len({a["to"] for a in summary["adaptations"]} | {"dwa_v1_a0_b0"})


def test_unknown_system_and_missing_models_are_clear_errors(tmp_path):
    write_store(tmp_path / "s", 1)
    scenario = str(tmp_path / "s" / "scenario.yaml")
    result = CliRunner().invoke(app, ["run", scenario, "--system", "magic", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "magic" in result.output
    result = CliRunner().invoke(app, ["run", scenario, "--system", "mros", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "needs --models" in result.output
    result = CliRunner().invoke(app, ["experiment", "--models", str(tmp_path / "none"), "--out", str(tmp_path / "e")])
    assert result.exit_code == 2 and "models directory not found" in result.output
