"""Training in worker processes: the same files as in one process, whatever order configurations finish in."""

from __future__ import annotations

import pickle
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import pandas as pd
import pytest

from ctxnav.data.backends import JobFn, OnDone
from ctxnav.data.errors import DatasetError
from ctxnav.models import train_models, training
from ctxnav.models.synthetic import synthetic_campaign

# three configurations: with two workers one finishes alone, so the pool's order differs from the sorted one
CONFIGS = ("dwa_v1_a0_b0", "teb_v1_a0_b0", "dwa_v2_a1_b1")


@pytest.fixture(scope="module")
def campaign3() -> pd.DataFrame:
    """Return 3 configs × (20 corridor datasets + 3 store missions) × 80 steps."""
    return synthetic_campaign(configs=CONFIGS, steps=80, seed=5)


def _files(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


@pytest.mark.parametrize("families", [("linear", "polynomial", "random_forest"), ("paper",)])
def test_parallel_and_serial_training_write_identical_files(
    campaign3: pd.DataFrame, tmp_path: Path, families: tuple[str, ...]
) -> None:
    # the paper's family trains on successful runs only: one run in seven times out
    runs = campaign3["run_id"].astype("category").cat.codes
    frame = campaign3.assign(outcome=["timeout" if r % 7 == 3 else "reached" for r in runs])
    serial = train_models(frame, tmp_path / "serial", families=families, n_splits=2, workers=1)
    parallel = train_models(frame, tmp_path / "parallel", families=families, n_splits=2, workers=2)
    assert serial.out_dir is not None and parallel.out_dir is not None
    expected = _files(serial.out_dir)
    assert {f"{c}.json" for c in CONFIGS} <= set(expected)
    assert _files(parallel.out_dir) == expected
    assert list(parallel.outcomes) == sorted(CONFIGS)


class _ReversedBackend:
    """A pool stand-in finishing the jobs in reverse order, each pickled as a worker process receives it."""

    jobs: ClassVar[list[Any]] = []

    def __init__(self, workers: int | None = None, **_: Any) -> None:
        self.workers = workers or 2

    def run(self, fn: JobFn, jobs: Sequence[Any], on_done: OnDone) -> None:
        for job in reversed(jobs):
            sent = pickle.loads(pickle.dumps(job))
            _ReversedBackend.jobs.append(sent)
            worker_fn = pickle.loads(pickle.dumps(fn))
            on_done(pickle.loads(pickle.dumps(worker_fn(sent))))


def test_finishing_order_changes_no_file_and_each_job_carries_its_rows(
    campaign3: pd.DataFrame, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    serial = train_models(campaign3, tmp_path / "serial", families=("linear", "random_forest"), n_splits=2,
                          workers=1)
    monkeypatch.setattr(training, "LocalBackend", _ReversedBackend)
    _ReversedBackend.jobs = []
    reversed_ = train_models(campaign3, tmp_path / "reversed", families=("linear", "random_forest"), n_splits=2,
                             workers=2)
    assert serial.out_dir is not None and reversed_.out_dir is not None
    assert _files(reversed_.out_dir) == _files(serial.out_dir)
    assert [job.config for job in _ReversedBackend.jobs] == sorted(CONFIGS)[::-1]
    for job in _ReversedBackend.jobs:  # only its own configuration's rows travel to a worker
        assert set(job.pool["config"]) == {job.config} and set(job.validation["config"]) == {job.config}
        assert job.pool["env_type"].str.startswith("corridor").all()
        assert job.validation["env_type"].str.startswith("store").all()


def test_progress_bar_counts_every_fit_with_workers(
    campaign3: pd.DataFrame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    train_models(campaign3, tmp_path, families=("linear",), n_splits=2, progress=True, workers=2)
    out = capsys.readouterr().out
    assert "training models" in out and "6/6" in out  # 3 configurations × 1 family × 2 splits


def test_zero_workers_is_refused(campaign3: pd.DataFrame, tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="--workers: 0"):
        train_models(campaign3, tmp_path, families=("linear",), n_splits=2, workers=0)
