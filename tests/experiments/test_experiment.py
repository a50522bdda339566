"""The experiment: every system on the same seeds, identical tables for identical seeds, run with --system."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.data.backends import LocalBackend
from ctxnav.experiments.experiment import (
    DEFAULT_SYSTEMS,
    ExperimentPlan,
    protocol_settings,
    run_experiment,
    run_plans,
)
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
    assert lines[0] == ("protocol,run,mission,system,seed,config,outcome,time_to_completion_s,avg_safety,min_safety,"
                        "time_below_threshold_s,adaptations,contacts,execution_s,pp_time_to_completion_s,"
                        "pp_avg_safety,pp_time_below_threshold_s,standing_s,first_switch_s,"
                        "below_before_switch_s,off_start_s,slower_design_s")
    assert sorted(line.split(",")[3] for line in lines[1:]) == ["MROS", "MROS_qm", "S0", "S1"]
    assert len({line.split(",")[4] for line in lines[1:]}) == 1  # one seed shared by every system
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


@pytest.mark.slow
def test_both_protocols_with_the_baselines_in_one_directory(tmp_path):
    two = tmp_path / "models2"  # a two-design knowledge base keeps the oracle's hindsight runs few
    train_models(synthetic_campaign(configs=CONFIGS[:2], n_instances=2, steps=120, seed=1).assign(outcome="reached"),
                 two, families=("paper",))
    systems = ("fixed:dwa_v1_a0_b0", "mros_qm", "random", "oracle")
    plans = [ExperimentPlan(protocol_settings("paper", runs=2), str(two), systems),
             ExperimentPlan(protocol_settings("seeded", runs=1), str(two), systems)]
    result = run_plans(tmp_path / "e", plans, missions=(2,), backend=LocalBackend(2), progress=False,
                       warn=lambda _m: None)
    runs = sorted(p.name for p in (tmp_path / "e" / "runs").iterdir())
    # the paper protocol: one directory per deterministic system on its layout, one per run of random
    # (the fixed runs depend on the seed alone: the paper protocol's layout is the seeded protocol's run 0)
    assert runs == ["m2__fixed-dwa_v1_a0_b0__s100", "m2__fixed-dwa_v2_a1_b0__s100", "m2__mros_qm__s100",
                    "m2__random__s100", "paper__m2__mros_qm__layout100", "paper__m2__random__layout100__r0",
                    "paper__m2__random__layout100__r1"]
    res = result.results
    assert sorted(res[res["protocol"] == "paper"]["run"]) == [0] * 4 + [1] * 4
    qm = json.loads((tmp_path / "e" / "runs" / "paper__m2__mros_qm__layout100" / "summary.json").read_text())
    assert all(a["executor"] == "relaunch" and a["execution_s"] == 2.0 for a in qm["adaptations"])
    paper_qm = res[(res["protocol"] == "paper") & (res["system"] == "MROS_qm")].iloc[0]
    assert paper_qm["pp_time_to_completion_s"] == pytest.approx(paper_qm["time_to_completion_s"]
                                                                 - 2.0 * paper_qm["adaptations"], abs=1e-6)
    hindsight = pd.read_csv(tmp_path / "e" / "hindsight.csv")
    for protocol in ("paper", "seeded"):
        oracle = res[(res["protocol"] == protocol) & (res["system"] == "oracle")]
        picked = hindsight[(hindsight["protocol"] == protocol) & hindsight["chosen"]]
        assert len(picked) == 1 and set(oracle["config"]) == {picked["config"].iloc[0]}
    claims = json.loads((tmp_path / "e" / "claims.json").read_text())
    assert {(c["protocol"], c["variant"]) for c in claims} == {("paper", "raw"), ("paper", "postprocessed"),
                                                                ("seeded", "raw")}
    before = (tmp_path / "e" / "results.csv").read_text()
    again = run_plans(tmp_path / "e", plans, missions=(2,), backend=LocalBackend(2), progress=False,
                      warn=lambda _m: None)  # a resume runs nothing and writes the same table
    assert (tmp_path / "e" / "results.csv").read_text() == before and len(again.results) == len(res)
