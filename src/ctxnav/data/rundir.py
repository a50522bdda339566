"""One run on disk: ``timeseries.parquet`` + ``summary.json`` + a trajectory PNG, written atomically."""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ctxnav.data.atomic import atomic_path, write_json
from ctxnav.data.errors import DatasetError
from ctxnav.data.outdir import (
    check_output_dir,
    discard_own_dir,
    prepare_output_dir,
    remove_own_dir,
    replace_dir_atomically,
)
from ctxnav.errors import WriteError
from ctxnav.nav.configs import PlannerConfiguration, load_configurations
from ctxnav.nav.mission import MissionResult, MissionRunner, MissionSettings, Supervisor
from ctxnav.observe import ObserverSettings, ObserverSuite
from ctxnav.world.robot import RobotDescription
from ctxnav.world.scenario import Scenario

TIMESERIES = "timeseries.parquet"
SUMMARY = "summary.json"
FIGURE = "trajectory.png"
SAFETY_THRESHOLD = 0.6
COLUMNS = ("t", "x", "y", "yaw", "v", "w", "config", "d_obs", "safety", "scan_valid", "performance", "performance_1s",
           "narrowness_1m", "narrowness_2m", "narrowness_3m", "narrowness_4m", "od_1m", "od_2m", "od_3m", "od_4m",
           "od_front_1m", "od_front_2m", "contact", "nav_state",
           # the exact geometry beside the paper's observers (ctxnav.observe.suite)
           "d_obs_exact", "safety_exact", "narrowness_1m_exact", "narrowness_2m_exact", "narrowness_3m_exact",
           "narrowness_4m_exact", "od_1m_exact", "od_2m_exact", "od_3m_exact", "od_4m_exact", "od_front_1m_exact",
           "od_front_2m_exact")


@dataclass(frozen=True)
class RunRequest:
    """What to run: a scenario, a start configuration, a seed, optional run keys and a supervisor factory."""

    scenario: Scenario
    config: str
    seed: int
    keys: Mapping[str, Any] = field(default_factory=dict)
    system: str | None = None
    safety_threshold: float = SAFETY_THRESHOLD
    robot: RobotDescription | None = None  # None: the default robot (the Boxer)
    nav_settings: MissionSettings | None = None  # None: the packaged paper settings
    fingerprint: str | None = None  # digest of every input (see inputs_fingerprint); a resume reruns on change


def inputs_fingerprint(*parts: Any) -> str:
    """Return a digest of a run's inputs (configuration parameters, robot, nav settings, scenario, models, ...).

    Parts are JSON-serialised (anything else by ``repr``, which for the frozen settings models is
    their values), so equal inputs give equal digests in every process.
    """
    import hashlib

    text = json.dumps(parts, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def file_digest(*paths: str | Path) -> str:
    """Return a digest of files' bytes (a missing file counts as empty), for ``inputs_fingerprint``."""
    import hashlib

    h = hashlib.sha256()
    for p in paths:
        h.update(str(Path(p).name).encode())
        with contextlib.suppress(OSError):
            h.update(Path(p).read_bytes())
    return h.hexdigest()[:20]


def resolve_stack(robot: str | None, nav_settings: tuple[str, ...] = (), stop_on_contact: bool = False
                  ) -> tuple[RobotDescription, MissionSettings]:
    """Return the robot (name or file; None: the Boxer) and the nav-stack settings (files; none: paper.yaml)."""
    stamps = tuple(_file_stamp(spec) for spec in (robot, *nav_settings))
    return _resolve_stack(robot, tuple(nav_settings), stop_on_contact, stamps)


def _file_stamp(spec: str | None) -> str | None:
    """Return the SHA-256 of the file a robot or settings argument names (None: a packaged name)."""
    if spec is None:
        return None
    path = Path(spec.rsplit("@", 1)[0]) if "@" in spec else Path(spec)
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


# keyed by the files' contents too (not mtimes, which are coarser than two quick writes), so a file
# edited within one process is read again
@lru_cache(maxsize=8)
def _resolve_stack(robot: str | None, nav_settings: tuple[str, ...], stop_on_contact: bool,
                   stamps: tuple[str | None, ...]) -> tuple[RobotDescription, MissionSettings]:
    from ctxnav.nav.settings import load_nav_settings
    from ctxnav.world.robot import resolve_robot

    settings = load_nav_settings(list(nav_settings))
    if stop_on_contact:
        settings = settings.model_copy(update={"stop_on_contact": True})
    return resolve_robot(robot), settings


def summarize(result: MissionResult, frame: pd.DataFrame, *, threshold: float = SAFETY_THRESHOLD) -> dict[str, Any]:
    """Return the summary figures of a mission from its time series.

    Rows whose safety is NaN (a scan without a return, ``scan_valid`` 0) are left out of the safety
    figures and counted as ``invalid_scan_rows``; the time below the threshold counts the valid rows only.
    """
    t = frame["t"].to_numpy()
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    all_safety = frame["safety"].to_numpy(dtype=float) if "safety" in frame else np.array([])
    safety = all_safety[~np.isnan(all_safety)]
    invalid = (int(np.sum(frame["scan_valid"].to_numpy(dtype=float) == 0.0)) if "scan_valid" in frame
               else int(all_safety.size - safety.size))
    xy = frame[["x", "y"]].to_numpy()
    path_length = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0
    return {
        "outcome": result.outcome,
        "time_to_completion_s": round(result.time_s, 3),
        "avg_safety": round(float(np.mean(safety)), 6) if safety.size else math.nan,
        "min_safety": round(float(np.min(safety)), 6) if safety.size else math.nan,
        "time_below_threshold_s": round(float(np.sum(safety < threshold)) * dt, 3) if safety.size else math.nan,
        "safety_threshold": threshold,
        "invalid_scan_rows": invalid,
        "path_length_m": round(path_length, 4),
        "contacts": len(result.contacts),
        "contact_time_s": round(float(result.contact_time_s), 3),
        "contact_events": [e.to_dict() for e in result.contacts],
        "adaptations": [_with_position(a.to_dict(), frame) for a in result.adaptations],
        "recoveries": [{"t": round(t_, 3), "behaviour": b} for t_, b in result.recoveries],
        "configs_used": list(result.configs_used),
        "replans": result.replans,
    }


def _with_position(adaptation: dict[str, Any], frame: pd.DataFrame) -> dict[str, Any]:
    """Attach the robot position at the time of an adaptation (for the figure)."""
    i = int(np.searchsorted(frame["t"].to_numpy(), adaptation["t"] - 1e-9))
    i = min(i, len(frame) - 1)
    return {**adaptation, "x": round(float(frame["x"].iloc[i]), 3), "y": round(float(frame["y"].iloc[i]), 3)}


def write_parquet_atomic(frame: pd.DataFrame, path: Path) -> None:
    """Write a DataFrame as Parquet to a temporary name, then rename it into place.

    Raises:
        WriteError: the file cannot be written (the temporary file is removed).
    """
    table = pa.Table.from_pandas(frame, preserve_index=False)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def write_json_atomic(data: Any, path: Path) -> None:
    """Write JSON (sorted keys, stable floats) to a temporary name, then rename it into place.

    Raises:
        WriteError: the file cannot be written (the temporary file is removed).
    """
    write_json(path, data)


def execute_run(request: RunRequest, out_dir: str | Path, *,
                configurations: Mapping[str, PlannerConfiguration] | None = None,
                supervisor_factory: Callable[[], Supervisor | None] | None = None,
                settings: MissionSettings | None = None, figure: bool = True,
                observer_wrapper: Callable[[ObserverSuite], Any] | None = None) -> dict[str, Any]:
    """Run one mission with observers and write its run directory; return the summary.

    ``observer_wrapper`` wraps the observer suite (``ctxnav ros2 sim`` publishes each cycle's inputs there).

    The summary is written last: a run directory with a ``summary.json`` is complete.

    Raises:
        OutputDirError: ``out_dir`` exists and is not a ctxnav run directory (nothing is written).
    """
    out = prepare_output_dir(out_dir, "run")
    wall0 = time.perf_counter()
    configurations = configurations or load_configurations()
    runner = MissionRunner(request.scenario, configurations, robot=request.robot,
                           settings=settings or request.nav_settings)
    observer = ObserverSuite(ObserverSettings(robot=runner.robot))
    if observer_wrapper is not None:
        observer = observer_wrapper(observer)
    supervisor = supervisor_factory() if supervisor_factory else None
    result = runner.run(request.config, seed=request.seed, observer=observer, supervisor=supervisor)
    frame = pd.DataFrame(result.rows)
    frame = frame[[c for c in COLUMNS if c in frame.columns] + [c for c in frame.columns if c not in COLUMNS]]
    summary = summarize(result, frame, threshold=request.safety_threshold)
    summary.update({"rows": len(frame), "seed": request.seed, "scenario": request.scenario.name,
                    "config": request.config,
                    "env_type": request.scenario.env_type, **dict(request.keys)})
    if request.system:
        summary["system"] = request.system
    if request.fingerprint:
        summary["inputs_fingerprint"] = request.fingerprint
    info = getattr(supervisor, "summary_info", None)
    if callable(info):  # e.g. which designs of mros_qm ran without a model
        summary["supervisor"] = info()
    write_parquet_atomic(frame, out / TIMESERIES)
    if figure:
        from ctxnav.nav.plot import save_mission_figure

        safety = frame["safety"].to_numpy() if "safety" in frame else None
        save_mission_figure(request.scenario, frame[["x", "y"]].to_numpy(), out / FIGURE,
                            obstacles=result.obstacles, safety=safety,
                            adaptations=summary["adaptations"],
                            title=f"{request.scenario.name} · {request.system or request.config} · seed {request.seed}"
                                  f" · {result.outcome} in {result.time_s:.1f} s")
    summary["wall_time_s"] = round(time.perf_counter() - wall0, 3)
    write_json_atomic(summary, out / SUMMARY)
    return summary


def execute_run_into(request: RunRequest, out_dir: str | Path, **kwargs: Any) -> dict[str, Any]:
    """Run into a hidden ``.NAME.partial`` sibling and rename it to ``out_dir`` once complete.

    ``out_dir`` may be new, empty or an earlier ctxnav run, which stays whole until the new run is in place.

    Raises:
        OutputDirError: ``out_dir`` (or a leftover partial) is something ctxnav did not write; checked first.
    """
    final = check_output_dir(out_dir, "run")
    partial = final.with_name(f".{final.name}.partial")
    remove_own_dir(partial, "run")  # left by an interrupted run
    try:
        summary = execute_run(request, partial, **kwargs)
        replace_dir_atomically(partial, final, "run")
    except WriteError as err:
        discard_own_dir(partial, "run")
        raise WriteError(str(err).replace(str(partial), str(final))) from err.__cause__
    except BaseException:
        discard_own_dir(partial, "run")
        raise
    return summary


def read_summary(run_dir: str | Path) -> dict[str, Any]:
    """Read a run's summary.json.

    Raises:
        DatasetError: missing or not valid JSON.
    """
    path = Path(run_dir) / SUMMARY
    try:
        return json.loads(path.read_text())
    except OSError as err:
        raise DatasetError(f"{path}: cannot read run summary ({err.strerror})") from err
    except json.JSONDecodeError as err:
        raise DatasetError(f"{path}: corrupt run summary (line {err.lineno}: {err.msg})") from err
