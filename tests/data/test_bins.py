"""The paper's sampling: successful runs only, 100 ms mean bins with linear interpolation of empty bins."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ctxnav.data.dataset import bin_runs, successful_runs
from ctxnav.data.errors import DatasetError


def _frame() -> pd.DataFrame:
    return pd.DataFrame({
        "run_id": ["a"] * 6 + ["b"] * 2,
        "config": ["c"] * 8,
        "t": [0.00, 0.05, 0.10, 0.15, 0.42, 0.47, 1.02, 1.11],
        "safety": [1.0, 0.8, 0.6, 0.4, 0.1, 0.3, 0.5, 0.7],
    })


def test_bins_by_hand() -> None:
    binned = bin_runs(_frame(), ["safety"], keys=("run_id", "config"))
    a = binned[binned["run_id"] == "a"]
    # bins 0..4 of run a: means 0.9, 0.5, (empty), (empty), 0.2; the empty ones on the line from 0.5 to 0.2
    assert a["t"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert a["safety"].tolist() == pytest.approx([0.9, 0.5, 0.4, 0.3, 0.2])
    b = binned[binned["run_id"] == "b"]
    # run b: trimmed to its own first and last rows, bins 10 and 11
    assert b["t"].tolist() == pytest.approx([1.0, 1.1]) and b["safety"].tolist() == pytest.approx([0.5, 0.7])
    assert list(binned.columns) == ["run_id", "config", "t", "safety"] and (binned["config"] == "c").all()


def test_a_bin_whose_only_row_is_nan_is_interpolated() -> None:
    frame = pd.DataFrame({"run_id": ["a"] * 3, "t": [0.0, 0.1, 0.2], "safety": [0.2, np.nan, 0.6]})
    assert bin_runs(frame, ["safety"])["safety"].tolist() == pytest.approx([0.2, 0.4, 0.6])
    assert math.isnan(bin_runs(frame.assign(safety=np.nan), ["safety"])["safety"].iloc[0])


def test_bad_input() -> None:
    with pytest.raises(DatasetError, match="bin width"):
        bin_runs(_frame(), ["safety"], width_s=0.0)
    with pytest.raises(DatasetError, match="'od'"):
        bin_runs(_frame(), ["od"])
    with pytest.raises(DatasetError, match="'outcome'"):
        successful_runs(_frame())


def test_successful_runs_reached_without_contact() -> None:
    frame = pd.DataFrame({"run_id": ["a", "a", "b", "b", "c"], "outcome": ["reached"] * 4 + ["timeout"],
                          "contact": [False, False, False, True, False]})
    assert successful_runs(frame)["run_id"].tolist() == ["a", "a"]
