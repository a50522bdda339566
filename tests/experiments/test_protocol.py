"""The two protocols: their settings, the paper's post-processing, claims per protocol as data."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from ctxnav.experiments.claims import protocol_claims, write_claims
from ctxnav.experiments.errors import ExperimentError
from ctxnav.experiments.experiment import ExperimentJob, postprocess, protocol_settings, summarize_results


def test_protocol_settings_are_the_papers_and_todays():
    paper = protocol_settings("paper")
    assert (paper.runs, paper.executor, paper.reasoning_period_s, paper.relaunch_s) == (5, "relaunch", 0.6, 2.0)
    assert [paper.seed(k) for k in range(5)] == [100] * 5  # one layout for every run
    assert [paper.averaged(k) for k in range(5)] == [False, True, True, True, True]
    seeded = protocol_settings("seeded", runs=3)
    assert (seeded.runs, seeded.executor, seeded.reasoning_period_s) == (3, "hot", 1.0)
    assert [seeded.seed(k) for k in range(3)] == [100, 101, 102] and all(seeded.averaged(k) for k in range(3))
    assert protocol_settings("paper", relaunch_s=0.0).relaunch_s == 0.0
    with pytest.raises(ExperimentError, match="--protocol: unknown protocol 'warp'"):
        protocol_settings("warp")
    with pytest.raises(ExperimentError, match=r"--relaunch-time: -1\.0 is not a finite number >= 0"):
        protocol_settings("paper", relaunch_s=-1.0)
    with pytest.raises(ExperimentError, match="--runs: the paper protocol averages runs 1-0"):
        protocol_settings("paper", runs=1)


def test_run_directories_one_per_layout_for_deterministic_systems():
    job = ExperimentJob(1, "mros", 100, "s.yaml", None, "o", protocol="paper", run=3)
    assert job.run_id == "paper__m1__mros__layout100"
    assert ExperimentJob(1, "random", 100, "s.yaml", None, "o", protocol="paper", run=3).run_id == \
        "paper__m1__random__layout100__r3"
    assert ExperimentJob(2, "fixed:dwa_v1_a0_b0", 101, "s.yaml", None, "o", run=1).run_id == \
        "m2__fixed-dwa_v1_a0_b0__s101"
    # a fixed run depends on its seed alone: the paper protocol's is the seeded protocol's run on that seed
    assert ExperimentJob(2, "fixed:dwa_v1_a0_b0", 100, "s.yaml", None, "o", protocol="paper", run=4).run_id == \
        "m2__fixed-dwa_v1_a0_b0__s100"


def test_postprocessing_drops_the_execution_windows_and_subtracts_the_held_time():
    t = np.round(np.arange(0, 10.0, 0.5), 3)  # 20 rows, 0.5 s apart
    safety = np.full(t.size, 0.5)
    safety[(t >= 2.0) & (t < 4.0)] = 1.0  # held still during the relaunch: safety 1
    safety[(t >= 6.0) & (t < 8.0)] = 1.0
    frame = pd.DataFrame({"t": t, "safety": safety})
    summary = {"time_to_completion_s": 10.0, "safety_threshold": 0.6,
               "adaptations": [{"t": 2.0, "execution_s": 2.0}, {"t": 6.0, "execution_s": 2.0}]}
    pp = postprocess(frame, summary)
    # 8 rows dropped (2.0-3.5 and 6.0-7.5); the 12 left are 0.5, all below 0.6: 12 × 0.5 s
    assert pp == {"execution_s": 4.0, "pp_time_to_completion_s": 6.0, "pp_avg_safety": 0.5,
                  "pp_time_below_threshold_s": 6.0}
    hot = postprocess(frame, {**summary, "adaptations": [{"t": 2.0}]})
    assert hot["pp_time_to_completion_s"] == 10.0 and hot["pp_avg_safety"] == pytest.approx(0.7)


def summary_of(rows: list[tuple]) -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=["protocol", "run", "mission", "system", "averaged", "outcome",
                                        "time_to_completion_s", "avg_safety", "min_safety", "time_below_threshold_s",
                                        "adaptations", "contacts"])
    return summarize_results(frame)


def test_claims_per_mission_as_data_judged_on_the_averaged_runs_only(tmp_path):
    rows = []
    for run in range(5):
        averaged = run >= 1
        for m in (1, 2, 3):
            rows += [("paper", run, m, "S0", averaged, "reached", 46.0, 0.91, 0.5, 4.5, 0, 0),
                     ("paper", run, m, "S1", averaged, "reached", 35.0, 0.80, 0.2, 9.0, 0, 0),
                     ("paper", run, m, "MROS", averaged, "reached", 40.0 if m == 1 else 38.0, 0.90, 0.3, 4.0, 2, 0),
                     # run 0 (dropped) would make MROS_qm the least safe
                     ("paper", run, m, "MROS_qm", averaged, "reached", 39.0 if m == 1 else 43.0,
                      0.93 if averaged else 0.1, 0.5, 3.0 if averaged else 30.0, 3, 0),
                     ("paper", run, m, "random", averaged, "reached", 90.0, 0.85, 0.2, 5.0, 40, 0),
                     ("paper", run, m, "oracle", averaged, "reached", 46.0, 0.95, 0.5, 2.0, 0, 0)]
    summary = summary_of(rows)
    assert set(summary["runs"]) == {4}
    claims = protocol_claims(summary, "paper")
    assert {c["variant"] for c in claims} == {"raw"}  # no post-processed columns in this table
    by = {(c["mission"], c["claim"]): c for c in claims}
    assert by[(1, "MROS_qm has the highest average safety")]["holds"] is True
    ratio = by[(2, "S1 spends 2.5-3x more time under the threshold than MROS_qm")]
    assert ratio["holds"] is True and ratio["values"]["ratio"] == 3.0 and ratio["values"]["at_least_2x"] is True
    assert by[(1, "MROS_qm completes mission 1 faster than MROS")]["holds"] is True
    assert by[("all", "MROS_qm is slower than MROS in two of the three missions")]["values"]["slower_in"] == [2, 3]
    share = by[(3, "(baseline) MROS_qm is safer on average than the random baseline")]
    # oracle gain over S1: 0.15; MROS_qm's: 0.13 -> 0.8667; time below: S1 9, oracle 2, MROS_qm 3 -> 6/7
    assert share["holds"] is True and share["values"]["share_of_safety_gain"] == pytest.approx(0.8667)
    assert share["values"]["share_of_time_below_cut"] == pytest.approx(0.8571)
    write_claims(tmp_path / "claims.json", claims)
    data = json.loads((tmp_path / "claims.json").read_text())
    assert data == json.loads(json.dumps(claims))
    assert all(set(c) == {"protocol", "variant", "mission", "claim", "holds", "values", "why"} for c in data)
    assert all((c["why"] is None) == (c["holds"] is not False) for c in data)  # a failed claim says why


def test_a_claim_whose_systems_were_not_run_is_undetermined():
    summary = summary_of([("seeded", 0, 1, "S1", True, "reached", 35.0, 0.8, 0.2, 9.0, 0, 0),
                          ("seeded", 0, 1, "MROS_qm", True, "reached", 40.0, 0.9, 0.2, 0.0, 0, 0)])
    claims = {c["claim"]: c for c in protocol_claims(summary, "seeded")}
    assert claims["MROS_qm has the highest average safety"]["holds"] is None
    ratio = claims["S1 spends 2.5-3x more time under the threshold than MROS_qm"]
    assert ratio["holds"] is False and ratio["values"]["ratio"] is None  # infinite: no time below at all


def test_run_oracle_runs_every_design_and_keeps_the_one_chosen_in_hindsight(tmp_path):
    from typer.testing import CliRunner

    from ctxnav.cli import app
    from ctxnav.models.estimates import QualityEstimate, write_estimates
    from tests.helpers import ROOM_SCENARIO, write_room_scenario

    scenario = write_room_scenario(tmp_path, ROOM_SCENARIO)
    models = tmp_path / "m"
    models.mkdir()
    write_estimates(models / "estimates.json", {c: QualityEstimate(c, 0.7, p, 30.0, 4, 4) for c, p in
                                                (("dwa_v1_a0_b0", 0.9), ("dwa_v2_a1_b0", 0.6))}, source="test")
    result = CliRunner().invoke(app, ["run", str(scenario), "--system", "oracle", "--models", str(models),
                                      "--out", str(tmp_path / "r")])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    oracle = summary["oracle"]
    assert set(oracle["candidates"]) == {"dwa_v1_a0_b0", "dwa_v2_a1_b0"}
    # in an empty room both reach the goal cleanly: the one with the higher measured average safety wins
    best = max(oracle["candidates"], key=lambda c: oracle["candidates"][c]["safety"])
    assert oracle["chosen"] == best == summary["config"] and summary["system"] == "oracle"
    assert summary["avg_safety"] == pytest.approx(oracle["candidates"][best]["safety"], abs=1e-6)
