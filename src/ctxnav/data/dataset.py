"""The dataset API: every step of every finished run of a campaign as one pandas DataFrame."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ctxnav.data.campaign import MANIFEST, RUNS
from ctxnav.data.errors import DatasetError
from ctxnav.data.rundir import SUMMARY, TIMESERIES

KEYS = ("run_id", "config", "env_type", "instance", "seed")
RUN_FIELDS = ("outcome",)  # per-run summary fields repeated on every step


def run_summaries(data_dir: str | Path) -> pd.DataFrame:
    """Return one row per finished run: its keys and summary figures."""
    root = _campaign_root(data_dir)
    rows = []
    for run_dir in sorted((root / RUNS).iterdir()):
        if run_dir.name.startswith(".") or not (run_dir / SUMMARY).exists():
            continue
        summary = _read_json(run_dir / SUMMARY)
        summary["run_id"] = run_dir.name
        summary["n_adaptations"] = len(summary.get("adaptations", []))
        rows.append({k: v for k, v in summary.items() if not isinstance(v, list | dict)})
    return pd.DataFrame(rows)


def load(data_dir: str | Path, *, configs: Iterable[str] | None = None, env_types: Iterable[str] | None = None,
         env_prefix: str | None = None, columns: Iterable[str] | None = None) -> pd.DataFrame:
    """Load the time series of every finished run with its keys as columns.

    Args:
        data_dir: a campaign directory (with ``manifest.json`` and ``runs/``).
        configs: keep only these configurations.
        env_types: keep only these environment types (e.g. ``corridor_w3_C4``).
        env_prefix: keep only environment types starting with this (e.g. ``corridor`` or ``store``).
        columns: time-series columns to read (all by default).

    Raises:
        DatasetError: not a campaign directory, no finished run, or a corrupt file.
    """
    root = _campaign_root(data_dir)
    configs = set(configs) if configs is not None else None
    env_types = set(env_types) if env_types is not None else None
    tables = []
    for run_dir in sorted((root / RUNS).iterdir()):
        if run_dir.name.startswith(".") or not (run_dir / SUMMARY).exists():
            continue  # partial runs are never data
        summary = _read_json(run_dir / SUMMARY)
        if configs is not None and summary.get("config") not in configs:
            continue
        env = summary.get("env_type", "")
        if (env_types is not None and env not in env_types) or (env_prefix and not env.startswith(env_prefix)):
            continue
        try:
            table = pq.read_table(run_dir / TIMESERIES, columns=list(columns) if columns else None)
        except (OSError, pa.ArrowInvalid) as err:
            raise DatasetError(f"{run_dir / TIMESERIES}: corrupt Parquet file ({err})") from err
        n = table.num_rows
        for key in (*KEYS, *RUN_FIELDS):
            value = run_dir.name if key == "run_id" else summary.get(key)
            if key in table.column_names:
                table = table.drop_columns([key])
            table = table.append_column(key, pa.array([value] * n))
        tables.append(table)
    if not tables:
        raise DatasetError(f"{root}: no finished run matches (configs={sorted(configs) if configs else 'all'}, "
                           f"env_types={sorted(env_types) if env_types else env_prefix or 'all'})")
    frame = pa.concat_tables(tables, promote_options="default").to_pandas()
    return frame[list(KEYS) + [c for c in frame.columns if c not in KEYS]]


def _campaign_root(data_dir: str | Path) -> Path:
    root = Path(data_dir)
    if not (root / MANIFEST).exists() or not (root / RUNS).is_dir():
        raise DatasetError(f"{root}: not a campaign directory (no {MANIFEST} and {RUNS}/); run ctxnav collect first")
    return root


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise DatasetError(f"{path}: corrupt JSON ({err})") from err


BIN_WIDTH_S = 0.1  # the paper's sampling: 100 ms bins


def successful_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """Return the rows of the runs that succeeded: outcome ``reached`` and no step in contact.

    The paper re-ran a failed run until it succeeded, so its data hold successful runs only; a run that
    reached the goal after touching an obstacle is not one of them (in Gazebo a touch is a collision).

    Raises:
        DatasetError: if the frame has no ``run_id`` or ``outcome`` column.
    """
    for column in ("run_id", "outcome"):
        if column not in frame.columns:
            raise DatasetError(f"selecting successful runs needs column '{column}'")
    ok = frame["outcome"].astype(str) == "reached"
    if "contact" in frame.columns:
        touched = frame["contact"].astype(bool).groupby(frame["run_id"]).transform("any")
        ok &= ~touched
    return frame[ok]


def bin_runs(frame: pd.DataFrame, columns: Iterable[str], *, width_s: float = BIN_WIDTH_S,
             keys: Iterable[str] = KEYS) -> pd.DataFrame:
    """Return each run resampled to bins of ``width_s``: the mean of its rows in each bin, interpolated if empty.

    A run's bins run from the one holding its first row to the one holding its last (the run's rows
    start when the goal is sent and end at the step it is reached: the mission's start and end markers,
    so trimming to them keeps every bin in between). Bin ``k`` holds ``k·w <= t < (k+1)·w`` and is
    labelled ``t = k·w``; a bin without a row (or whose rows are NaN in a column) gets the linear
    interpolation in ``t`` between the neighbouring bins' means.

    Args:
        frame: rows with ``run_id``, ``t`` and ``columns`` (and the run keys, carried per run).
        columns: numeric columns to average.
        width_s: bin width in seconds, > 0.
        keys: per-run columns copied onto every bin (those present in ``frame``).

    Returns:
        One row per (run, bin), in run then time order: the keys present, ``t``, ``columns``.

    Raises:
        DatasetError: if ``width_s`` is not positive or a column is missing.
    """
    columns = list(columns)
    if not width_s > 0.0:
        raise DatasetError(f"bin width must be > 0 s, got {width_s!r}")
    for column in ("run_id", "t", *columns):
        if column not in frame.columns:
            raise DatasetError(f"binning needs column '{column}'")
    keep = [k for k in keys if k in frame.columns and k not in ("t", *columns)]
    if "run_id" not in keep:
        keep.insert(0, "run_id")
    out = []
    for _, run in frame.groupby("run_id", sort=True):
        t = run["t"].to_numpy(dtype=float)
        # a hair of tolerance so a stamp written as 0.30000000000000004 lands in bin 3, not 2
        k = np.floor(t / width_s + 1e-9).astype(np.int64)
        means = run[columns].apply(pd.to_numeric, errors="coerce").groupby(k).mean()
        full = np.arange(k.min(), k.max() + 1)
        means = means.reindex(full)
        labels = full * width_s
        binned = pd.DataFrame({"t": labels})
        for column in columns:
            values = means[column].to_numpy(dtype=float)
            known = np.isfinite(values)
            if known.any() and not known.all():
                values = np.interp(labels, labels[known], values[known])
            binned[column] = values
        for key in reversed(keep):
            binned.insert(0, key, run[key].iloc[0])
        out.append(binned)
    if not out:
        return pd.DataFrame(columns=[*keep, "t", *columns])
    return pd.concat(out, ignore_index=True)
