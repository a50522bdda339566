"""The figures behind a failed claim are measured right, and each failed claim says why with them."""

import math

import numpy as np
import pandas as pd
import pytest

from ctxnav.experiments.claims import claims_by_protocol_markdown, protocol_claims
from ctxnav.experiments.diagnosis import (
    DIAGNOSTIC_METRICS,
    explain,
    explain_validation,
    run_diagnostics,
    store_slow_shares,
)
from ctxnav.experiments.experiment import summarize_results

LIMITS = {"fast": 0.8, "slow": 0.6}


def _frame() -> tuple[pd.DataFrame, dict]:
    """Twenty 0.05 s rows: 'fast' until t = 0.5, then 'slow'; held 0.2 s from the switch."""
    t = np.round(np.arange(20) * 0.05, 3)
    v = np.full(20, 0.5)
    v[[0, 1]] = 0.0            # standing at the start: counted
    v[[10, 11, 12, 13]] = 0.0  # held by the executor (t 0.50-0.65): not standing
    v[15] = 0.01               # creeping below 0.05 m/s: counted
    safety = np.ones(20)
    safety[[3, 4, 5]] = 0.5    # below 0.6 before the switch
    safety[17] = 0.2           # below after it
    safety[6] = np.nan         # no return: not below
    config = ["fast"] * 10 + ["slow"] * 10
    frame = pd.DataFrame({"t": t, "v": v, "safety": safety, "config": config})
    summary = {"safety_threshold": 0.6, "adaptations": [{"t": 0.5, "execution_s": 0.2, "from": "fast", "to": "slow"}]}
    return frame, summary


def test_run_diagnostics_counts_each_window_by_hand():
    frame, summary = _frame()
    d = run_diagnostics(frame, summary, LIMITS)
    assert set(d) == set(DIAGNOSTIC_METRICS)
    assert d["standing_s"] == pytest.approx(3 * 0.05)  # rows 0, 1, 15; rows 10-13 are held
    assert d["first_switch_s"] == pytest.approx(0.5)
    assert d["below_before_switch_s"] == pytest.approx(3 * 0.05)
    assert d["off_start_s"] == pytest.approx(10 * 0.05)
    assert d["slower_design_s"] == pytest.approx(10 * 0.05)


def test_run_without_adaptation_has_no_first_switch_and_all_its_time_below_counts():
    frame, _ = _frame()
    frame["config"] = "slow"
    d = run_diagnostics(frame, {"adaptations": []}, LIMITS)
    assert math.isnan(d["first_switch_s"])
    assert d["off_start_s"] == 0.0 and d["slower_design_s"] == 0.0
    assert d["below_before_switch_s"] == pytest.approx(4 * 0.05)
    assert d["standing_s"] == pytest.approx(7 * 0.05)  # nothing is held now


def test_a_faster_design_after_the_first_is_not_slower():
    frame, summary = _frame()
    d = run_diagnostics(frame, summary, {"fast": 0.6, "slow": 0.8})
    assert d["off_start_s"] == pytest.approx(0.5) and d["slower_design_s"] == 0.0


def _results(qm_time: float, qm_held: float) -> pd.DataFrame:
    rows = []
    figures = {"S0": (40.0, 0.95, 2.0, 0, 0.0), "S1": (30.0, 0.80, 6.0, 0, 0.0), "MROS": (35.0, 0.90, 3.0, 1, 2.0),
               "MROS_qm": (qm_time, 0.96, 1.0, 3, qm_held)}
    for mission in (1, 2, 3):
        for system, (ttc, safety, below, n, held) in figures.items():
            rows.append({"protocol": "paper", "run": 1, "mission": mission, "system": system, "seed": 100,
                         "config": "c", "outcome": "reached", "time_to_completion_s": ttc, "avg_safety": safety,
                         "min_safety": 0.1, "time_below_threshold_s": below, "adaptations": n, "contacts": 0,
                         "execution_s": held, "standing_s": 0.5,
                         "first_switch_s": 4.0 if n else math.nan,
                         "below_before_switch_s": 0.25, "off_start_s": 20.0 if n else 0.0,
                         "slower_design_s": 12.0 if system == "MROS_qm" else 0.0})
    return pd.DataFrame(rows)


def test_a_failed_claim_says_why_with_the_measured_figures_and_a_holding_one_says_nothing():
    claims = protocol_claims(summarize_results(_results(qm_time=45.0, qm_held=6.0)), "paper")
    by = {(c["mission"], c["claim"]): c for c in claims}
    slower = by[(1, "MROS_qm completes the mission faster than S0")]
    assert slower["holds"] is False
    assert "5.00 s slower" in slower["why"] and "held 6.00 s by 3 switches" in slower["why"]
    assert "lower max_vel_x than its first for 12.00 s" in slower["why"]
    ratio = by[(1, "S1 spends 2.5-3x more time under the threshold than MROS_qm")]
    assert ratio["holds"] is False  # 6 / 1 = 6x
    assert "ratio 6.00, above 3" in ratio["why"] and "9.60 s and 3.05 s" in ratio["why"]  # the paper's mission 1
    safest = by[(1, "MROS_qm has the highest average safety")]
    assert safest["holds"] is True and safest["why"] is None
    across = by[("all", "MROS_qm is slower than MROS in two of the three missions")]
    assert across["holds"] is False and across["why"].count("MROS_qm held 6.00 s") == 3


def test_why_is_escaped_in_the_markdown_table():
    claim = {"protocol": "paper", "variant": "raw", "mission": 1, "claim": "x", "holds": False, "values": {},
             "why": "a | b"}
    row = next(line for line in claims_by_protocol_markdown([claim]) if line.startswith("| 1 |"))
    assert row.endswith("| a \\| b |")


def test_explain_leaves_holding_and_undetermined_claims_alone():
    assert explain({"claim": "S1 completes the mission fastest", "holds": True, "values": {}}, {}) is None
    assert explain({"claim": "S1 completes the mission fastest", "holds": None, "values": {}}, {}) is None


def test_store_slow_shares_average_each_configurations_store_runs_after_the_start_up():
    t = np.round(np.arange(40) * 0.1, 3)  # 4 s; rows from 1.5 s on count: 25 of them
    slow_v = np.where(t >= 3.0, 0.1, 0.8)  # 10 of the 25 below half of 0.8
    rows = []
    for run_id, config, env, v in (("a", "fast", "store_m1", slow_v), ("b", "fast", "store_m2", np.full(40, 0.8)),
                                   ("c", "fast", "corridor_w2_C4", np.zeros(40)), ("d", "slow", "store_m1", slow_v)):
        rows.append(pd.DataFrame({"run_id": run_id, "config": config, "env_type": env, "t": t, "v": v}))
    shares = store_slow_shares(pd.concat(rows), LIMITS)
    assert shares["fast"] == pytest.approx((10 / 25 + 0.0) / 2)  # the corridor run is not a store run
    assert shares["slow"] == pytest.approx(10 / 25)  # 0.1 m/s is below half of 0.6 m/s too


def test_explain_validation_names_the_weak_models_and_compares_their_speeds():
    r2 = {"a": 0.60, "b": 0.90, "c": 0.70}
    text = explain_validation(r2, {"a": 0.08, "b": 0.01, "c": 0.02})
    assert text.startswith("below 0.74: a 0.600, c 0.700")
    assert "2.0%–8.0%" in text and "the others 1.0%–1.0%" in text
    assert explain_validation({"b": 0.9}, {}) == "every configuration scores at least 0.74"
