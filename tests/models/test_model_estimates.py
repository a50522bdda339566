"""Static quality estimates for the knowledge base, on hand-built runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ctxnav.models import ModelFileError, QualityEstimate, TrainingResult, load_estimates
from ctxnav.models.estimates import compute_estimates, write_estimates


def _run(run_id: str, config: str, duration_s: int, safety: float, *, collided: bool = False) -> pd.DataFrame:
    """Return one run sampled at 1 s from 0 to ``duration_s`` with constant safety."""
    t = np.arange(duration_s + 1, dtype=float)
    collision = np.zeros(len(t), bool)
    collision[-1] = collided
    return pd.DataFrame({"run_id": run_id, "config": config, "t": t, "safety": safety, "collision": collision})


def _hand_built() -> pd.DataFrame:
    """Return five runs of three configurations with hand-checkable numbers."""
    return pd.concat(
        [
            _run("a1", "A", 10, 0.8),
            _run("a2", "A", 20, 0.6),
            _run("b1", "B", 30, 0.9),
            _run("b2", "B", 5, 0.2, collided=True),  # excluded from time to completion, kept for safety
            _run("c1", "C", 8, 0.1, collided=True),  # never completes
        ],
        ignore_index=True,
    ).sample(frac=1.0, random_state=0)  # row order must not matter


def test_estimates_by_hand() -> None:
    est = compute_estimates(_hand_built())
    assert list(est) == ["A", "B", "C"]
    # A: safety (0.8+0.6)/2, ttc (10+20)/2 = 15 (fastest). B: (0.9+0.2)/2, ttc 30 → 15/30. C: no completed run.
    assert est["A"] == QualityEstimate("A", pytest.approx(0.7), 1.0, 15.0, 2, 2)
    assert est["B"] == QualityEstimate("B", pytest.approx(0.55), 0.5, 30.0, 2, 1)
    assert est["C"] == QualityEstimate("C", pytest.approx(0.1), 0.0, None, 1, 0)


def test_outcome_column_takes_precedence_over_the_collision_proxy() -> None:
    df = _hand_built()
    df["outcome"] = df["run_id"].map(
        {"a1": "reached", "a2": "timeout", "b1": "reached", "b2": "collision", "c1": "collision"}
    )
    est = compute_estimates(df)
    assert est["A"].mean_time_to_completion_s == 10.0 and est["A"].n_completed_runs == 1
    assert est["A"].performance == 1.0 and est["B"].performance == pytest.approx(10 / 30)


def test_estimates_file_round_trips(tmp_path: Path) -> None:
    est = compute_estimates(_hand_built())
    write_estimates(tmp_path / "estimates.json", est, source="hand-built")
    assert load_estimates(tmp_path) == est


def test_trained_directory_has_estimates_of_the_corridor_runs(trained: TrainingResult, campaign: pd.DataFrame) -> None:
    assert trained.out_dir is not None
    loaded = load_estimates(trained.out_dir)
    corridor = campaign[campaign["env_type"].str.startswith("corridor")]
    assert loaded == compute_estimates(corridor)
    assert set(loaded) == set(trained.models)
    assert max(e.performance for e in loaded.values()) == 1.0
    for config, e in loaded.items():
        assert e.n_runs == corridor.loc[corridor["config"] == config, "run_id"].nunique()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["configs"]["A"].update(avg_safety=1.5), r"field 'configs.A.avg_safety': Input should be less"),
        (lambda d: d.update(format_version=9), r"field 'format_version'"),
        (lambda d: d["configs"]["A"].pop("n_runs"), r"field 'configs.A.n_runs': Field required"),
        (lambda d: d.update(configs={}), r"field 'configs'"),
    ],
)
def test_bad_estimates_file_fails_cleanly(tmp_path: Path, edit: object, message: str) -> None:
    write_estimates(tmp_path / "estimates.json", compute_estimates(_hand_built()), source="x")
    doc = json.loads((tmp_path / "estimates.json").read_text())
    edit(doc)  # type: ignore[operator]
    (tmp_path / "estimates.json").write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match=message):
        load_estimates(tmp_path)


def test_missing_or_broken_estimates_file(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"estimates\.json: estimates file does not exist"):
        load_estimates(tmp_path)
    (tmp_path / "estimates.json").write_text("{")
    with pytest.raises(ModelFileError, match=r"estimates\.json: invalid JSON at line 1"):
        load_estimates(tmp_path)
