"""The environment-metric analysis on a hand-built dataset with a known answer."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from ctxnav.data.analysis import DENSITY, NARROWNESS, analyze, correlations, read_picks, write_report
from ctxnav.data.errors import DatasetError


def synthetic(n: int = 400, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    frames = []
    for config in ("dwa_a", "teb_b"):
        data = {m: rng.random(n) for m in (*NARROWNESS, *DENSITY)}
        # safety follows 2 m narrowness and the 2 m forward window; performance is noise
        data["safety"] = 0.5 * data["narrowness_2m"] - 0.4 * data["od_front_2m"] + 0.05 * rng.random(n)
        data["performance"] = rng.random(n)
        frames.append(pd.DataFrame({**data, "config": config}))
    return pd.concat(frames, ignore_index=True)


def test_picks_the_variants_that_drive_safety():
    result = analyze(synthetic())
    assert (result.best_narrowness, result.best_density) == ("narrowness_2m", "od_front_2m")
    assert result.table.shape == (2 * 2 * 10, 6)
    row = result.table.query("config == 'dwa_a' and metric == 'od_front_2m' and target == 'safety'").iloc[0]
    assert row.pearson < -0.5 and row.spearman < -0.5


def test_pearson_matches_hand_computation():
    frame = pd.DataFrame({m: [1.0, 2.0, 3.0, 4.0] for m in (*NARROWNESS, *DENSITY)})
    frame["safety"] = [2.0, 4.0, 6.0, 8.5]
    frame["performance"] = [4.0, 3.0, 2.0, 1.0]
    frame["config"] = "c"
    table = correlations(frame)
    x, y = np.array([1, 2, 3, 4.0]), np.array([2, 4, 6, 8.5])
    dx, dy = x - x.mean(), y - y.mean()
    expected = np.sum(dx * dy) / np.sqrt(np.sum(dx**2) * np.sum(dy**2))
    got = table.query("metric == 'od_1m' and target == 'safety'").iloc[0]
    assert got.pearson == pytest.approx(expected) and got.spearman == pytest.approx(1.0)
    assert table.query("target == 'performance'")["spearman"].eq(-1.0).all()


def test_constant_metric_gives_nan_not_an_error():
    frame = synthetic(50)
    frame["od_4m"] = 0.0
    table = correlations(frame)
    assert table.query("metric == 'od_4m'")["pearson"].isna().all()


def test_report_files(tmp_path):
    write_report(analyze(synthetic()), tmp_path)
    for name in ("correlations.csv", "correlations.md", "heatmap_safety.png", "heatmap_performance.png",
                 "analysis.json"):
        assert (tmp_path / name).stat().st_size > 0
    csv = pd.read_csv(tmp_path / "correlations.csv")
    assert list(csv.columns) == ["config", "metric", "target", "pearson", "spearman", "n"]
    assert read_picks(tmp_path) == ("narrowness_2m", "od_front_2m")
    assert json.loads((tmp_path / "analysis.json").read_text())["best_density"] == "od_front_2m"
    assert "Best narrowness range for safety: **narrowness_2m**" in (tmp_path / "correlations.md").read_text()


def test_missing_columns_and_picks_are_clear_errors(tmp_path):
    with pytest.raises(DatasetError, match="dataset lacks columns"):
        correlations(pd.DataFrame({"config": ["a"], "safety": [1.0]}))
    with pytest.raises(DatasetError, match="no readable analysis picks"):
        read_picks(tmp_path)
