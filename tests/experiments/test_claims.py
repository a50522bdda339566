"""The paper's claims are judged correctly from hand-built result tables."""

from __future__ import annotations

import pandas as pd

from ctxnav.experiments.claims import analysis_claims, experiment_claims, model_claims
from ctxnav.experiments.experiment import summarize_results


def results(rows):
    return pd.DataFrame(rows, columns=["mission", "system", "seed", "outcome", "time_to_completion_s",
                                       "avg_safety", "min_safety", "time_below_threshold_s", "adaptations"])


def paper_like():
    # per mission: S0 safe+slow, S1 fast+unsafe, MROS in between, MROS_qm safest and faster than S0
    rows = []
    for m in (1, 2, 3):
        for seed in (1, 2):
            rows += [(m, "S0", seed, "reached", 60.0, 0.90, 0.5, 2.0, 0),
                     (m, "S1", seed, "reached", 30.0, 0.80, 0.2, 6.0, 0),
                     (m, "MROS", seed, "reached", 40.0 if m != 1 else 50.0, 0.85, 0.3, 4.0, 2),
                     (m, "MROS_qm", seed, "reached", 45.0, 0.95, 0.5, 2.2 if seed == 1 else 2.0, 3)]
    return results(rows)


def test_paper_like_results_are_judged_claim_by_claim():
    claims = experiment_claims(summarize_results(paper_like()))
    assert [c.supported for c in claims] == [True, False, True, True, True, True]
    # MROS_qm below-threshold time 2.1 s vs S0 2.0 s: it is not the least; S1/MROS_qm = 6/2.1 = 2.86
    assert "M1: 2.86" in claims[3].evidence


def test_claims_fail_when_mros_qm_is_not_safest():
    frame = paper_like()
    frame.loc[frame["system"] == "MROS_qm", "time_below_threshold_s"] = 1.0
    claims = experiment_claims(summarize_results(frame))
    assert claims[0].supported and claims[1].supported
    assert claims[3].supported is False  # 6 / 1 = 6x, outside 2.5-3x
    frame.loc[(frame["system"] == "MROS_qm") & (frame["mission"] == 2), "avg_safety"] = 0.5
    assert experiment_claims(summarize_results(frame))[0].supported is False


def test_missing_systems_are_undetermined():
    frame = paper_like()
    claims = experiment_claims(summarize_results(frame[frame["system"] != "MROS"]))
    assert len(claims) == 1 and claims[0].supported is None


def test_model_and_analysis_claims():
    scores = pd.DataFrame({"config": ["a", "b"], "family": ["poly", "poly"], "split": ["validation"] * 2,
                           "r2": [0.9, 0.8], "mse": [0.005, 0.009], "n_train": [1, 1], "n_test": [1, 1]})
    r2_claim, mse_claim = model_claims(scores)
    assert r2_claim.supported is True and "mean 0.850" in r2_claim.evidence
    assert mse_claim.supported is True
    scores.loc[1, "r2"] = 0.7
    assert model_claims(scores)[0].supported is False
    assert [c.supported for c in analysis_claims("narrowness_1m", "od_front_2m")] == [True, False]


def test_summary_means_and_order():
    summary = summarize_results(paper_like())
    assert list(summary["system"][:4]) == ["S0", "S1", "MROS", "MROS_qm"]
    row = summary[(summary["mission"] == 1) & (summary["system"] == "MROS_qm")].iloc[0]
    assert row["time_below_threshold_s_mean"] == 2.1 and row["runs"] == 2 and row["reached"] == 2
