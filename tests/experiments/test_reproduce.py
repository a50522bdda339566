"""`ctxnav reproduce` end to end on a reduced matrix: every stage's outputs and a complete report."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from ctxnav.data.backends import LocalBackend
from ctxnav.data.campaign import CampaignSpec, CorridorMatrix, StoreMatrix
from ctxnav.experiments.experiment import PAPER_SYSTEMS
from ctxnav.experiments.reproduce import ReproduceSettings, reproduce

TINY = ReproduceSettings(
    campaign=CampaignSpec(configs=["dwa_v1_a0_b0", "dwa_v2_a1_b0", "teb_v1_a0_b0", "teb_v2_a1_b1"],
                          corridors=CorridorMatrix(widths=[4.0, 3.0], clutters=[8.0], instances=2),
                          store=StoreMatrix(missions=[1], seeds=1)),
    experiment_runs=1, quick=True, missions=(1,), paper_runs=2, paper_systems=PAPER_SYSTEMS,
    seeded_systems=PAPER_SYSTEMS)  # the baselines have their own test (test_experiment.py)


@pytest.mark.slow
def test_reduced_reproduction_writes_every_stage(tmp_path):
    report = reproduce(tmp_path, TINY, backend=LocalBackend(2), progress=False, say=lambda _m: None)
    for rel in ("data/manifest.json", "analysis/correlations.csv", "analysis/correlations.md",
                "analysis/heatmap_safety.png", "analysis/analysis.json", "models/scores.csv", "models/estimates.json",
                "models/report.md", "models_paper/scores.csv", "experiment/results.csv", "experiment/summary.csv",
                "experiment/figure.png", "experiment/figure_paper.png", "experiment/figure_seeded.png",
                "experiment/results.md", "experiment/claims.json"):
        assert (tmp_path / rel).stat().st_size > 0, rel
    for config in TINY.campaign.configs:
        assert (tmp_path / "models" / f"{config}.json").exists()
        assert json.loads((tmp_path / "models_paper" / f"{config}.json").read_text())["family"] == "paper"
    # analyze output: one row per config x metric variant x target, and the picks named
    corr = pd.read_csv(tmp_path / "analysis" / "correlations.csv")
    assert corr.shape == (4 * 10 * 2, 6)
    assert set(corr["metric"]) == {"narrowness_1m", "narrowness_2m", "narrowness_3m", "narrowness_4m", "od_1m",
                                   "od_2m", "od_3m", "od_4m", "od_front_1m", "od_front_2m"}
    results = pd.read_csv(tmp_path / "experiment" / "results.csv")
    assert list(results.columns)[:4] == ["protocol", "run", "mission", "system"]
    assert sorted(results[results["protocol"] == "seeded"]["system"]) == ["MROS", "MROS_qm", "S0", "S1"]
    paper = results[results["protocol"] == "paper"]
    assert sorted(paper["system"]) == ["MROS", "MROS", "MROS_qm", "MROS_qm", "S0", "S0", "S1", "S1"]  # runs 0, 1
    claims = json.loads((tmp_path / "experiment" / "claims.json").read_text())
    assert {c["protocol"] for c in claims} == {"paper", "seeded"}
    text = report.read_text()
    for heading in ("## Environment metrics", "## Quality models", "## Experiment"):
        assert heading in text
    for claim in ("MROS_qm has the highest average safety", "S1 completes the mission fastest",
                  "paper protocol, post-processed as the paper did",
                  "validation R² in the store", "narrowness with a 1 m range"):
        assert claim in text
    assert "undetermined" not in text.split("## Experiment")[1].split("Table:")[0]
    assert "CPU time" in text
