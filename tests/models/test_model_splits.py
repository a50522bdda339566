"""Repeated environment-dataset splits: stratified, disjoint, seeded."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.models.errors import TrainingDataError
from ctxnav.models.splits import EnvironmentDataset, environment_splits
from ctxnav.models.synthetic import CORRIDOR_TYPES

PAPER_DATASETS = [EnvironmentDataset(e, str(i)) for e in CORRIDOR_TYPES for i in range(5)]


def test_paper_layout_16_train_4_test_one_instance_per_type() -> None:
    splits = environment_splits(PAPER_DATASETS, n_splits=5, n_test=4, seed=0)
    assert len(splits) == 5
    for split in splits:
        assert len(split.train) == 16 and len(split.test) == 4
        assert set(split.train).isdisjoint(split.test)
        assert set(split.train) | set(split.test) == set(PAPER_DATASETS)
        assert sorted(d.env_type for d in split.test) == sorted(CORRIDOR_TYPES)


def test_each_instance_is_tested_exactly_once_over_five_repetitions() -> None:
    splits = environment_splits(PAPER_DATASETS, n_splits=5, n_test=4, seed=7)
    tested = [d for s in splits for d in s.test]
    assert sorted(tested, key=lambda d: d.label) == sorted(PAPER_DATASETS, key=lambda d: d.label)


def test_splits_are_seeded() -> None:
    a = environment_splits(PAPER_DATASETS, seed=1)
    assert a == environment_splits(list(reversed(PAPER_DATASETS)), seed=1)
    assert [s.test for s in a] != [s.test for s in environment_splits(PAPER_DATASETS, seed=2)]


@settings(max_examples=60, deadline=None)
@given(
    counts=st.lists(st.integers(min_value=1, max_value=6), min_size=1, max_size=5),
    n_splits=st.integers(min_value=1, max_value=6),
    seed=st.integers(min_value=0, max_value=10_000),
    data=st.data(),
)
def test_splits_never_leak_and_keep_every_type_in_training_when_possible(
    counts: list[int], n_splits: int, seed: int, data: st.DataObject
) -> None:
    datasets = [EnvironmentDataset(f"corridor_t{k}", str(i)) for k, c in enumerate(counts) for i in range(c)]
    if len(datasets) < 2:
        with pytest.raises(TrainingDataError, match="at least 2 environment datasets"):
            environment_splits(datasets)
        return
    n_test = data.draw(st.integers(min_value=1, max_value=len(datasets) - 1))
    splits = environment_splits(datasets, n_splits=n_splits, n_test=n_test, seed=seed)
    stratifiable = sum(c - 1 for c in counts)
    for split in splits:
        assert set(split.train).isdisjoint(split.test)
        assert set(split.train) | set(split.test) == set(datasets)
        assert len(split.test) == n_test
        if n_test <= stratifiable:
            assert {d.env_type for d in split.train} == {d.env_type for d in datasets}


def test_split_errors_name_the_problem() -> None:
    with pytest.raises(TrainingDataError, match="n_test must be in"):
        environment_splits(PAPER_DATASETS, n_test=20)
    with pytest.raises(TrainingDataError, match="n_splits must be"):
        environment_splits(PAPER_DATASETS, n_splits=0)
    with pytest.raises(TrainingDataError, match="got 1"):
        environment_splits(PAPER_DATASETS[:1])
