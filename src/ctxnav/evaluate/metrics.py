"""Per-run figures of an evaluation, as pure functions of a run's time series and summary.

Every function takes the run's rows until the mission's end (see :func:`mission_rows`) and returns a plain
float or int, so each can be checked by hand on a few rows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ctxnav.evaluate.score import Clock, barn_score, first_motion_s

SAFETY_THRESHOLD = 0.6
# the robot starts at rest and needs about a second to reach its cruise speed: speed figures skip this
# start-up so they compare how configurations drive, not how they accelerate (which is the same for all)
STARTUP_S = 1.5
SLOW_FRACTION = 0.5


def mission_rows(frame: pd.DataFrame, end_s: float) -> pd.DataFrame:
    """Return the rows logged from the start until the mission's end at ``end_s``."""
    return frame[frame["t"].to_numpy(dtype=float) <= end_s + 1e-9]


def time_step_s(frame: pd.DataFrame) -> float:
    """Return the logging period (median step of ``t``; 0 for fewer than two rows)."""
    t = frame["t"].to_numpy(dtype=float)
    return float(np.median(np.diff(t))) if len(t) > 1 else 0.0


def _cruise_speeds(frame: pd.DataFrame, startup_s: float) -> np.ndarray:
    """Return |v| of the rows at or after ``startup_s``."""
    t = frame["t"].to_numpy(dtype=float)
    return np.abs(frame["v"].to_numpy(dtype=float)[t >= startup_s - 1e-9])


def mean_speed_share(frame: pd.DataFrame, max_vel_x: float, *, startup_s: float = STARTUP_S) -> float:
    """Return mean |v| after the start-up divided by ``max_vel_x`` (NaN if the mission ended before)."""
    speeds = _cruise_speeds(frame, startup_s)
    return float(np.mean(speeds)) / max_vel_x if speeds.size else math.nan


def below_half_share(frame: pd.DataFrame, max_vel_x: float, *, startup_s: float = STARTUP_S,
                     fraction: float = SLOW_FRACTION) -> float:
    """Return the share of rows after the start-up with |v| below ``fraction``·``max_vel_x`` (NaN if none)."""
    speeds = _cruise_speeds(frame, startup_s)
    return float(np.mean(speeds < fraction * max_vel_x)) if speeds.size else math.nan


def time_safety_below_s(frame: pd.DataFrame, threshold: float = SAFETY_THRESHOLD) -> float:
    """Return the time with safety below ``threshold``: rows below it times the logging period."""
    safety = frame["safety"].to_numpy(dtype=float) if "safety" in frame else np.array([])
    return float(np.sum(safety < threshold)) * time_step_s(frame)


def average_safety(frame: pd.DataFrame) -> float:
    """Return the mean safety of the rows (NaN without a safety column or value)."""
    if "safety" not in frame:
        return math.nan
    safety = frame["safety"].to_numpy(dtype=float)
    safety = safety[np.isfinite(safety)]
    return float(np.mean(safety)) if safety.size else math.nan


def contact_count(summary: Mapping[str, Any]) -> int:
    """Return the run's contacts, or its collisions for runs recorded before contacts were counted."""
    return int(summary.get("contacts", summary.get("collisions", 0)) or 0)


def contact_time_s(frame: pd.DataFrame, summary: Mapping[str, Any]) -> float:
    """Return the time in contact: the summary's figure, else the ``contact`` (or ``collision``) rows × period."""
    if summary.get("contact_time_s") is not None:
        return float(summary["contact_time_s"])
    column = "contact" if "contact" in frame else "collision" if "collision" in frame else None
    if column is None:
        return 0.0
    return float(np.sum(frame[column].to_numpy(dtype=bool))) * time_step_s(frame)


@dataclass(frozen=True, slots=True)
class RunMetrics:
    """The figures of one run that the evaluation table aggregates.

    ``time_to_completion_s`` runs on the evaluation's clock: from the mission's start, or from the first
    motion (``clock_start_s`` is when that clock started). ``score`` is the BARN score of the run (NaN
    without a reference time).
    """

    outcome: str
    time_to_completion_s: float
    contacts: int
    contact_time_s: float
    mean_speed_share: float
    below_half_share: float
    time_safety_below_s: float
    avg_safety: float
    clock_start_s: float = 0.0
    score: float = math.nan

    @property
    def reached(self) -> bool:
        """Whether the run reached the goal."""
        return self.outcome == "reached"

    @property
    def success(self) -> bool:
        """Whether the run reached the goal without a contact (a success of the BARN challenge)."""
        return self.reached and self.contacts == 0

    @property
    def timed_out(self) -> bool:
        """Whether the run ran out of time."""
        return self.outcome == "timeout"


def run_metrics(frame: pd.DataFrame, summary: Mapping[str, Any], max_vel_x: float, *, clock: Clock = "start",
                t_opt_s: float = math.nan) -> RunMetrics:
    """Return every figure of a run from its time series, its summary and its configuration's ``max_vel_x``.

    Args:
        frame: the run's time series.
        summary: the run's summary.
        max_vel_x: the speed the speed shares are relative to.
        clock: ``start`` times the mission from its start; ``first_motion`` from the first row 0.1 m from
            the start (the BARN challenge's clock; a run that never moved has time 0).
        t_opt_s: the reference time of the score (reference path length / reference speed).
    """
    end_s = float(summary["time_to_completion_s"])
    rows = mission_rows(frame, end_s)
    start_s = 0.0
    if clock == "first_motion":
        moved = first_motion_s(rows["t"].to_numpy(dtype=float), rows["x"].to_numpy(dtype=float),
                               rows["y"].to_numpy(dtype=float))
        start_s = moved if math.isfinite(moved) else end_s
    contacts = contact_count(summary)
    outcome = str(summary["outcome"])
    return RunMetrics(outcome=outcome, time_to_completion_s=end_s - start_s,
                      contacts=contacts, contact_time_s=contact_time_s(rows, summary),
                      mean_speed_share=mean_speed_share(rows, max_vel_x),
                      below_half_share=below_half_share(rows, max_vel_x),
                      time_safety_below_s=time_safety_below_s(rows), avg_safety=average_safety(rows),
                      clock_start_s=start_s,
                      score=barn_score(outcome == "reached" and contacts == 0, end_s - start_s, t_opt_s))
