"""Training protocol: the best split is kept, splits never leak, store runs never train."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from ctxnav.models import TrainingDataError, TrainingResult, fit_quality_models
from ctxnav.models.splits import DatasetSplit, EnvironmentDataset
from ctxnav.models.synthetic import CORRIDOR_TYPES, synthetic_campaign
from ctxnav.models.training import _check_frame, run_family_protocol

FEATURES = ("narrowness_1m", "od_front_1m")
DATASETS = [EnvironmentDataset(e, str(i)) for e in CORRIDOR_TYPES for i in range(5)]
NOISY = DATASETS[0:20:5]  # instance 0 of every type


def _planted_pool() -> pd.DataFrame:
    """Return one config's corridor rows where instance 0 of every type has pure-noise safety."""
    df = synthetic_campaign(configs=("dwa_v1_a0_b0",), store_missions=(), steps=120, noise=0.01, seed=5)
    frame = _check_frame(df, FEATURES)
    noisy = frame["instance"] == "0"
    frame.loc[noisy, "safety"] = np.random.default_rng(0).random(int(noisy.sum()))
    return frame


def _split(index: int, test: list[EnvironmentDataset]) -> DatasetSplit:
    """Return split ``index`` testing on ``test`` and training on the rest."""
    return DatasetSplit(index, tuple(d for d in DATASETS if d not in test), tuple(test))


@pytest.mark.parametrize("family", ["linear", "polynomial", "random_forest"])
def test_protocol_keeps_the_best_split_not_the_last(family: str) -> None:
    pool = _planted_pool()
    clean = [d for d in DATASETS if d not in NOISY]
    # Split 2 tests on clean data (best); the last one tests on the noisy datasets (worst).
    splits = [
        _split(0, [NOISY[0], clean[1], clean[6], clean[11]]),
        _split(1, [NOISY[1], NOISY[2], clean[2], clean[12]]),
        _split(2, [clean[0], clean[4], clean[8], clean[12]]),
        _split(3, [NOISY[3], clean[3], clean[7], clean[9]]),
        _split(4, list(NOISY)),
    ]
    fits = run_family_protocol(family, pool, splits, config="dwa_v1_a0_b0", features=FEATURES, seed=0)
    by_index = {f.split.index: f for f in fits}
    assert fits[0].split.index == 2
    assert fits[0].r2 == max(f.r2 for f in fits) > 0.4
    assert by_index[4].r2 < 0.2
    for fit in fits:
        assert fit.n_train + fit.n_test == len(pool)


def test_training_rows_never_cross_the_split(trained: TrainingResult, campaign: pd.DataFrame) -> None:
    for config, outcome in trained.outcomes.items():
        pool = campaign[(campaign["config"] == config) & campaign["env_type"].str.startswith("corridor")]
        for family in outcome.families.values():
            split = family.best.split
            assert {d.label for d in split.train}.isdisjoint(d.label for d in split.test)
            assert family.best.n_train + family.best.n_test == len(pool)


def test_kept_model_is_the_best_of_its_family_and_is_recorded(trained: TrainingResult) -> None:
    assert trained.out_dir is not None
    for config, outcome in trained.outcomes.items():
        chosen = outcome.families[outcome.chosen]
        assert chosen.best.r2 == max(chosen.split_r2)
        assert outcome.chosen == max(outcome.families, key=lambda f: outcome.families[f].cv_r2)
        document = json.loads((trained.out_dir / f"{config}.json").read_text())
        assert document["training"]["split_index"] == int(np.argmax(chosen.split_r2))
        assert document["training"]["test_datasets"] == [d.label for d in chosen.best.split.test]


def test_store_runs_never_train(campaign: pd.DataFrame) -> None:
    changed = campaign.copy()
    store = changed["env_type"].str.startswith("store")
    changed.loc[store, "safety"] = 1.0 - changed.loc[store, "safety"]
    a = fit_quality_models(campaign, families=("linear",))
    b = fit_quality_models(changed, families=("linear",))
    for config in a.outcomes:
        da, db = a.outcomes[config].document, b.outcomes[config].document
        assert da.polynomial == db.polynomial
        assert da.training == db.training
        assert da.scores["linear"].validation != db.scores["linear"].validation


def test_custom_features_are_used_and_recorded(campaign: pd.DataFrame) -> None:
    result = fit_quality_models(campaign, features=("narrowness_2m", "od_2m"), families=("linear",))
    for model in result.models.values():
        assert model.features == ("narrowness_2m", "od_2m")


@pytest.mark.parametrize(
    ("mutate", "options", "message"),
    [
        (lambda df: df.drop(columns=["od_front_1m"]), {}, "column 'od_front_1m' is missing"),
        (
            lambda df: df.assign(safety=df["safety"].where(df.index != 7, np.nan)),
            {},
            "column 'safety' has 1 non-finite",
        ),
        (lambda df: df[df["env_type"].str.startswith("store")], {}, "no corridor runs"),
        (lambda df: df, {"families": ("svm",)}, r"unknown model families \['svm'\]"),
        (lambda df: df, {"features": ("od_1m", "narrowness_1m")}, r"features must be \(narrowness_\*, od_\*\)"),
        (
            lambda df: df[(df["instance"] == 0) & (df["env_type"] == "corridor_w4_C8")],
            {},
            "needs corridor runs in at least 3 environment datasets .*, got 1",
        ),
        (
            lambda df: df[(df["instance"].isin([0, 1])) & (df["env_type"] == "corridor_w4_C8")],
            {},
            "needs corridor runs in at least 3 environment datasets .*, got 2",
        ),
    ],
)
def test_bad_training_data_fails_with_a_clear_message(
    campaign: pd.DataFrame, mutate: object, options: dict[str, object], message: str
) -> None:
    frame = mutate(campaign)  # type: ignore[operator]
    with pytest.raises(TrainingDataError, match=message):
        fit_quality_models(frame, **options)  # type: ignore[arg-type]


def test_rows_flagged_without_a_scan_return_are_left_out_of_training(campaign: pd.DataFrame) -> None:
    flagged = campaign.assign(scan_valid=1.0)
    blind = flagged.index % 10 == 3
    flagged.loc[blind, "safety"] = np.nan
    flagged.loc[blind, "scan_valid"] = 0.0
    kept = flagged[~blind].drop(columns=["scan_valid"])
    a = fit_quality_models(flagged, families=("linear",))
    b = fit_quality_models(kept, families=("linear",))
    # the same models as on the valid rows alone, where an unflagged NaN would be refused
    grid_n, grid_od = np.meshgrid(np.linspace(0.5, 6.0, 5), np.linspace(0.0, 0.5, 5))
    assert a.models.keys() == b.models.keys()
    for name in a.models:
        np.testing.assert_array_equal(a.models[name].predict_many(grid_n.ravel(), grid_od.ravel()),
                                      b.models[name].predict_many(grid_n.ravel(), grid_od.ravel()))
