"""The paper's family: PolynomialFeatures(5) + LinearRegression, its run groups, its export and its protocol."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ctxnav.models import TrainingDataError, fit_quality_models, read_model_file, train_models
from ctxnav.models.estimators import PaperPolynomial
from ctxnav.models.splits import EnvironmentDataset, paper_group_splits, run_groups
from ctxnav.models.training import export_model

TYPES = ("corridor_w3_C4", "corridor_w3_C8", "corridor_w4_C4", "corridor_w4_C8")


def _datasets(instances: int = 5) -> list[EnvironmentDataset]:
    return [EnvironmentDataset(t, str(i)) for t in TYPES for i in range(instances)]


def test_each_run_group_holds_one_instance_of_each_corridor_type() -> None:
    groups = run_groups(_datasets())
    assert list(groups) == ["0", "1", "2", "3", "4"]
    for instance, members in groups.items():
        assert sorted(d.env_type for d in members) == sorted(TYPES)
        assert {d.instance for d in members} == {instance}


def test_group_kfold_is_16_train_4_test_five_times() -> None:
    splits = paper_group_splits(_datasets())
    assert len(splits) == 5
    tested = []
    for split in splits:
        assert len(split.train) == 16 and len(split.test) == 4
        assert sorted(d.env_type for d in split.test) == sorted(TYPES)  # one test group: one of each type
        assert len({d.instance for d in split.test}) == 1
        assert not set(split.train) & set(split.test)
        tested.append(split.test[0].instance)
    assert sorted(tested) == ["0", "1", "2", "3", "4"]  # every group tested exactly once
    # instances sort as numbers
    assert list(run_groups(_datasets(11))) == [str(i) for i in range(11)]
    with pytest.raises(TrainingDataError, match="at least 2 run groups"):
        paper_group_splits(_datasets(1))


def _known_polynomial(n: np.ndarray, od: np.ndarray) -> np.ndarray:
    return 0.3 - 0.2 * n + 0.05 * n**2 * od + 0.01 * n**5 - 0.4 * od**5 + 0.02 * n**3 * od**2


def test_degree_five_recovers_a_known_polynomial() -> None:
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0.0, 3.6, 400), rng.uniform(0.0, 1.0, 400)])
    est = PaperPolynomial().fit(X, _known_polynomial(X[:, 0], X[:, 1]))
    expected = np.zeros((6, 6))
    expected[0, 0], expected[1, 0], expected[2, 1], expected[5, 0], expected[0, 5], expected[3, 2] = (
        0.3, -0.2, 0.05, 0.01, -0.4, 0.02)
    np.testing.assert_allclose(est.coefficients_, expected, atol=1e-8)
    Xt = np.column_stack([rng.uniform(0.0, 3.6, 50), rng.uniform(0.0, 1.0, 50)])
    np.testing.assert_allclose(est.predict(Xt), _known_polynomial(Xt[:, 0], Xt[:, 1]), atol=1e-9)


def test_exported_model_predicts_as_the_sklearn_pipeline(tmp_path) -> None:
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.uniform(0.0, 3.6, 300), rng.uniform(0.0, 1.0, 300)])
    y = np.clip(0.2 + 0.25 * X[:, 0] - 0.5 * X[:, 1] + rng.normal(0, 0.05, 300), 0, 1)
    est = PaperPolynomial().fit(X, y)
    model = export_model(est, config="c", family="paper", features=("narrowness_1m", "od_front_1m"))
    Xt = np.column_stack([rng.uniform(0.0, 3.6, 200), rng.uniform(0.0, 1.0, 200)])
    # the run-time model clips to [0, 1], the pipeline does not
    np.testing.assert_allclose(model.predict_many(Xt[:, 0], Xt[:, 1]), np.clip(est.pipeline_.predict(Xt), 0, 1),
                               rtol=0, atol=1e-9)
    assert model.predict(float(Xt[0, 0]), float(Xt[0, 1])) == pytest.approx(
        float(np.clip(est.pipeline_.predict(Xt[:1])[0], 0, 1)), abs=1e-9)


def test_paper_protocol_on_a_campaign(campaign: pd.DataFrame, tmp_path) -> None:
    frame = campaign.assign(outcome="reached")
    result = train_models(frame, tmp_path / "m", families=("paper",))
    scores = pd.read_csv(tmp_path / "m" / "scores.csv")
    assert set(scores["family"]) == {"paper"} and set(scores["sampling"]) == {"bins_100ms"}
    assert scores["chosen"].all() and (scores["degree"] == 5).all()
    for config, outcome in result.outcomes.items():
        document = read_model_file(tmp_path / "m" / f"{config}.json")
        assert document.family == "paper" and document.training.sampling == "bins_100ms"
        assert document.polynomial is not None and document.polynomial.degree == 5
        # the kept split is the one with the best test R²
        fit = outcome.families["paper"]
        assert fit.best.r2 == max(fit.split_r2) and len(fit.split_r2) == 5
        assert len({d.instance for d in fit.best.split.test}) == 1  # one run group
        # runs that touched an obstacle are not successful: only the others give samples, 120 bins of 0.1 s each
        runs = frame[(frame["config"] == config) & frame["env_type"].str.startswith("corridor")]
        successful = int((~runs.groupby("run_id")["contact"].any()).sum())
        assert successful < runs["run_id"].nunique()  # the synthetic campaign has contact runs
        assert fit.best.n_train + fit.best.n_test == 120 * successful


def test_paper_family_needs_outcomes_and_stands_alone(campaign: pd.DataFrame) -> None:
    with pytest.raises(TrainingDataError, match="'outcome'"):
        fit_quality_models(campaign, families=("paper",))
    with pytest.raises(TrainingDataError, match="give it alone"):
        fit_quality_models(campaign.assign(outcome="reached"), families=("paper", "linear"))
    with pytest.raises(TrainingDataError, match="no successful corridor run"):
        fit_quality_models(campaign.assign(outcome="timeout"), families=("paper",))


class _Constant:
    def __init__(self, values: np.ndarray) -> None:
        self.values = values

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.values


def test_paper_validation_clips_predictions_and_targets_at_one() -> None:
    from ctxnav.models.training import _paper_validation_score, paper_validation_rows

    y = np.array([1.0, 0.5, -0.2])
    # predictions above 1 count as 1, a target above 1 (none here) too; nothing is clipped from below
    r2, mse = _paper_validation_score(_Constant(np.array([1.4, 0.5, -0.2])), np.zeros((3, 2)), y)
    assert r2 == 1.0 and mse == 0.0
    r2, mse = _paper_validation_score(_Constant(np.array([1.0, 0.5, 0.0])), np.zeros((3, 2)), y)
    assert mse == pytest.approx(0.04 / 3)
    assert _paper_validation_score(_Constant(np.array([1.0])), np.zeros((1, 2)), y[:1]) == (None, None)
    frame = pd.DataFrame({"env_type": ["store_m2", "store_m1", "store_m1", "store_m1"],
                          "instance": ["0", "10", "2", "2"]})
    assert paper_validation_rows(frame).tolist() == [False, False, True, True]
