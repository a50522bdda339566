"""The dataset API: every step of every finished run of a campaign as one pandas DataFrame."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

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
