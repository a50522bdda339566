"""Train/test splits by environment dataset (paper §IV-B).

Two protocols: ``environment_splits`` (ours: seeded repetitions stratified by environment type) and
``paper_group_splits`` (the paper's: ``GroupKFold`` over run groups, each group the k-th instance of every
corridor type, so with 5 instances of 4 types each fold trains on 16 datasets and tests on 4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import GroupKFold

from ctxnav.models.errors import TrainingDataError


@dataclass(frozen=True)
class EnvironmentDataset:
    """One environment dataset: all runs of one (environment type, instance) pair."""

    env_type: str
    instance: str

    @property
    def label(self) -> str:
        """Return the dataset as ``env_type/instance``."""
        return f"{self.env_type}/{self.instance}"


@dataclass(frozen=True)
class DatasetSplit:
    """Which environment datasets train and which test one repetition of the protocol."""

    index: int
    train: tuple[EnvironmentDataset, ...]
    test: tuple[EnvironmentDataset, ...]


def environment_splits(
    datasets: Sequence[EnvironmentDataset], *, n_splits: int = 5, n_test: int = 4, seed: int = 0
) -> list[DatasetSplit]:
    """Draw ``n_splits`` seeded train/test splits of whole environment datasets.

    Each test split takes at most one instance per environment type per round (so with 4 types and
    ``n_test`` = 4 every test split holds one instance of each type), never takes every instance of a
    type, and rotates through a seeded permutation of the instances so the repetitions differ (with
    5 instances and 5 splits every instance is tested exactly once). When stratification cannot fill
    ``n_test`` the remainder is drawn at random from the unused datasets.

    Args:
        datasets: The distinct environment datasets available (order does not matter).
        n_splits: Number of repetitions.
        n_test: Environment datasets per test split.
        seed: Seed of the permutations.

    Returns:
        The splits, each with sorted, disjoint ``train`` and ``test`` tuples covering every dataset.

    Raises:
        TrainingDataError: If there are fewer than two datasets or ``n_test`` leaves no training data.
    """
    unique = sorted(set(datasets), key=lambda d: (d.env_type, d.instance))
    if len(unique) < 2:
        raise TrainingDataError(f"need at least 2 environment datasets to split, got {len(unique)}")
    if not 1 <= n_test < len(unique):
        raise TrainingDataError(f"n_test must be in [1, {len(unique) - 1}] for {len(unique)} datasets, got {n_test}")
    if n_splits < 1:
        raise TrainingDataError(f"n_splits must be >= 1, got {n_splits}")
    rng = np.random.default_rng(seed)
    by_type: dict[str, list[EnvironmentDataset]] = {}
    for dataset in unique:
        by_type.setdefault(dataset.env_type, []).append(dataset)
    permuted = {t: [members[i] for i in rng.permutation(len(members))] for t, members in sorted(by_type.items())}
    splits = []
    for index in range(n_splits):
        type_order = [sorted(permuted)[i] for i in rng.permutation(len(permuted))]
        test: list[EnvironmentDataset] = []
        for round_ in range(max(len(m) for m in permuted.values()) - 1):
            for env_type in type_order:
                members = permuted[env_type]
                # Never test every instance of a type: the model must have seen each type once.
                if len(test) < n_test and round_ < len(members) - 1:
                    test.append(members[(index + round_) % len(members)])
        if len(test) < n_test:
            rest = [d for d in unique if d not in test]
            test += [rest[i] for i in sorted(rng.choice(len(rest), n_test - len(test), replace=False))]
        test_set = set(test)
        splits.append(
            DatasetSplit(
                index=index,
                train=tuple(d for d in unique if d not in test_set),
                test=tuple(d for d in unique if d in test_set),
            )
        )
    return splits


def run_groups(datasets: Sequence[EnvironmentDataset]) -> dict[str, tuple[EnvironmentDataset, ...]]:
    """Return the paper's run groups: instance -> that instance of every environment type, sorted by type."""
    groups: dict[str, list[EnvironmentDataset]] = {}
    for dataset in sorted(set(datasets), key=lambda d: (d.instance, d.env_type)):
        groups.setdefault(dataset.instance, []).append(dataset)
    return {k: tuple(v) for k, v in sorted(groups.items(), key=lambda kv: _instance_key(kv[0]))}


def _dataset_key(dataset: EnvironmentDataset) -> tuple[str, str]:
    """Order datasets by type, then instance (the order ``environment_splits`` uses)."""
    return (dataset.env_type, dataset.instance)


def _instance_key(instance: str) -> tuple[int, str]:
    """Sort instances numerically when they are numbers ("2" before "10")."""
    return (int(instance), "") if instance.isdigit() else (1 << 62, instance)


def paper_group_splits(datasets: Sequence[EnvironmentDataset], *, n_folds: int = 5) -> list[DatasetSplit]:
    """Return the paper's ``GroupKFold`` splits over run groups (see :func:`run_groups`).

    ``GroupKFold`` (deterministic: no seed) runs over one sample per environment dataset, grouped by
    instance, with ``min(n_folds, number of groups)`` folds.

    Raises:
        TrainingDataError: If there are fewer than two run groups or ``n_folds`` < 2.
    """
    groups = run_groups(datasets)
    if len(groups) < 2:
        raise TrainingDataError(f"the paper's splits need at least 2 run groups (corridor instances), got "
                                f"{len(groups)}")
    if n_folds < 2:
        raise TrainingDataError(f"n_folds must be >= 2, got {n_folds}")
    members = [d for group in groups.values() for d in group]
    labels = np.array([d.instance for d in members])
    cv = GroupKFold(n_splits=min(n_folds, len(groups)))
    splits = []
    for index, (train, test) in enumerate(cv.split(np.zeros((len(members), 1)), groups=labels)):
        splits.append(DatasetSplit(index=index, train=tuple(sorted((members[i] for i in train), key=_dataset_key)),
                                   test=tuple(sorted((members[i] for i in test), key=_dataset_key))))
    return splits
