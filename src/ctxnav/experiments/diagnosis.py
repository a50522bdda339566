"""Why a claim fails: per-run figures behind the experiment's results, and a measured sentence per failed claim.

Each figure is computed from a run's time series and summary (``run_diagnostics``) and averaged like the
other metrics; ``explain`` turns the averages of one protocol and mission into one line that names the
numbers a reader needs to see why the claim failed. It never judges a claim itself (``claims`` does).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from ctxnav.experiments.paper_results import PAPER_EXPERIMENT

STANDING_SPEED = 0.05  # m/s: below this the robot stands (or creeps in place) for the standing time
STARTUP_S = 1.5  # s: the speed shares skip the start-up from rest, as ctxnav evaluate's do
# beside these, explain reads the run's ``execution_s`` (the time the executor held the robot still)
DIAGNOSTIC_METRICS = ("standing_s", "first_switch_s", "below_before_switch_s", "off_start_s", "slower_design_s")


@lru_cache(maxsize=1)
def _packaged_max_vel_x() -> dict[str, float]:
    """Return each packaged configuration's ``max_vel_x`` (the experiment runs the packaged 16)."""
    from ctxnav.nav.configs import load_configurations

    return {name: float(c.params["max_vel_x"]) for name, c in load_configurations().items()
            if "max_vel_x" in c.params}


def execution_windows(t: np.ndarray, adaptations: list[Mapping[str, Any]]) -> np.ndarray:
    """Return which times ``t`` lie inside an adaptation's execution window ``[t_a, t_a + execution_s)``."""
    held = np.zeros(len(t), dtype=bool)
    for a in adaptations:
        e = float(a.get("execution_s", 0.0))
        if e > 0.0:
            held |= (t >= float(a["t"]) - 1e-9) & (t < float(a["t"]) + e - 1e-9)
    return held


def run_diagnostics(frame: pd.DataFrame, summary: Mapping[str, Any],
                    max_vel_x: Mapping[str, float] | None = None) -> dict[str, float]:
    """Return the figures ``explain`` reads from one run.

    ``standing_s`` is the time outside the execution windows with |v| below ``STANDING_SPEED``;
    ``first_switch_s`` the time of the first adaptation (NaN without one); ``below_before_switch_s`` the time
    under the safety threshold before it (the whole run's without one); ``off_start_s`` the time the run drove
    a design other than its first and ``slower_design_s`` the time it drove one with a lower ``max_vel_x`` than
    its first (``max_vel_x``: the configurations' limits, the packaged ones by default).
    """
    limits = _packaged_max_vel_x() if max_vel_x is None else max_vel_x
    threshold = float(summary.get("safety_threshold", 0.6))
    adaptations = list(summary.get("adaptations", []))
    t = frame["t"].to_numpy(dtype=float) if "t" in frame else np.zeros(0)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    held = execution_windows(t, adaptations)
    v = np.abs(frame["v"].to_numpy(dtype=float)) if "v" in frame else np.zeros(len(t))
    first = float(adaptations[0]["t"]) if adaptations else math.nan
    before = t < first - 1e-9 if adaptations else np.ones(len(t), dtype=bool)
    safety = frame["safety"].to_numpy(dtype=float) if "safety" in frame else np.full(len(t), np.nan)
    below = safety < threshold  # NaN (a scan without any return) is not below
    if "config" in frame and len(t):
        configs = frame["config"].astype(str).to_numpy()
        off_start = float(np.sum(configs != configs[0])) * dt
        first_limit = limits.get(configs[0], math.nan)
        slower = np.array([limits.get(c, math.nan) < first_limit for c in configs])
        slower_s = float(np.sum(slower)) * dt
    else:
        off_start = slower_s = 0.0
    return {"standing_s": round(float(np.sum((v < STANDING_SPEED) & ~held)) * dt, 3),
            "first_switch_s": round(first, 3) if adaptations else math.nan,
            "below_before_switch_s": round(float(np.sum(below & before)) * dt, 3),
            "off_start_s": round(off_start, 3), "slower_design_s": round(slower_s, 3)}


def _get(table: Mapping[str, Mapping[str, float]], system: str, metric: str) -> float:
    """Return a system's mean of ``metric``, NaN when it was not run or not measured."""
    return float(table.get(system, {}).get(metric, math.nan))


def _s(value: float) -> str:
    """Return seconds for a sentence."""
    return "—" if not math.isfinite(value) else f"{value:.2f} s"


def _times(n: float) -> str:
    """Return a (mean) count of switches for a sentence."""
    return f"{n:g} switch" + ("" if n == 1 else "es")


def _switching(table: Mapping[str, Mapping[str, float]], system: str) -> str:
    """Return how a metacontroller system switched: how often, the first time, the time held and slower."""
    n = _get(table, system, "adaptations")
    if not math.isfinite(n) or n == 0:
        return f"{system} never switched"
    first = _get(table, system, "first_switch_s")
    return (f"{system} made {_times(n)} (the first at {_s(first)}), was held {_s(_get(table, system, 'execution_s'))} "
            f"and drove a design with a lower max_vel_x than its first for "
            f"{_s(_get(table, system, 'slower_design_s'))}")


def explain(claim: Mapping[str, Any], table: Mapping[str, Mapping[str, float]]) -> str | None:
    """Return one measured sentence on why a failed claim failed (None for a claim that holds or cannot be told).

    Args:
        claim: a record of ``claims.protocol_claims`` (``claim``, ``holds``, ``values``, ``mission``, ``variant``).
        table: system -> metric -> mean over the averaged runs of the claim's protocol and mission (for the
            claim across missions, mission -> that mapping under the key ``str(mission)``).
    """
    if claim.get("holds") is not False:
        return None
    text, values = str(claim["claim"]), dict(claim.get("values", {}))
    numeric = {k: v for k, v in values.items() if isinstance(v, int | float) and not isinstance(v, bool)}
    if text.startswith("MROS_qm has the highest average safety"):
        best = max(numeric, key=numeric.get)
        gap = numeric[best] - numeric.get("MROS_qm", math.nan)
        return (f"{best} is safer by {gap:.3f}; {_switching(table, 'MROS_qm')}; "
                f"{_s(_get(table, 'MROS_qm', 'below_before_switch_s'))} of its time under the threshold came "
                f"before its first switch")
    if text.startswith("MROS_qm spends the least time under"):
        best = min(numeric, key=numeric.get)
        gap = numeric.get("MROS_qm", math.nan) - numeric[best]
        return (f"{best} has {gap:.2f} s less; {_s(_get(table, 'MROS_qm', 'below_before_switch_s'))} of MROS_qm's "
                f"{_s(numeric.get('MROS_qm', math.nan))} came before its first switch; {_switching(table, 'MROS_qm')}")
    if text.startswith("S1 completes the mission fastest"):
        best = min(numeric, key=numeric.get)
        return (f"{best} is faster by {numeric['S1'] - numeric[best]:.2f} s; S1 stood (speed below "
                f"{STANDING_SPEED} m/s) for {_s(_get(table, 'S1', 'standing_s'))}, "
                f"{best} for {_s(_get(table, best, 'standing_s'))}")
    if text.startswith("S1 spends 2.5-3x more time"):
        ratio = numeric.get("ratio", math.nan)
        side = "below 2.5" if ratio < 2.5 else "above 3"
        mission = claim.get("mission")
        paper = PAPER_EXPERIMENT.get(mission) if isinstance(mission, int) else None
        ours = (f"S1 {_s(numeric.get('S1', math.nan))} and MROS_qm {_s(numeric.get('MROS_qm', math.nan))} "
                "under the threshold")
        if paper is not None:
            ours += f" (the paper's Gazebo runs: {paper['S1'][2]:.2f} s and {paper['MROS_qm'][2]:.2f} s)"
        return (f"ratio {ratio:.2f}, {side}; {ours}; "
                f"{_s(_get(table, 'MROS_qm', 'below_before_switch_s'))} of MROS_qm's came before its first switch")
    if text.startswith("MROS_qm completes the mission faster than S0"):
        qm, s0 = numeric.get("MROS_qm", math.nan), numeric.get("S0", math.nan)
        held = _get(table, "MROS_qm", "execution_s")
        return (f"MROS_qm is {qm - s0:.2f} s slower; it was held {_s(held)} by "
                f"{_times(_get(table, 'MROS_qm', 'adaptations'))}, stood {_s(_get(table, 'MROS_qm', 'standing_s'))} "
                f"besides and drove a design with a lower max_vel_x than its first for "
                f"{_s(_get(table, 'MROS_qm', 'slower_design_s'))}")
    if text.startswith("MROS_qm completes mission 1 faster than MROS"):
        return (f"MROS_qm is {numeric['MROS_qm'] - numeric['MROS']:.2f} s slower; {_switching(table, 'MROS_qm')}; "
                f"{_switching(table, 'MROS')}")
    if text.startswith("(baseline) MROS_qm is safer on average than the random baseline"):
        gap = numeric.get("random", math.nan) - numeric.get("MROS_qm", math.nan)
        total, held = _get(table, "random", "time_to_completion_s"), _get(table, "random", "execution_s")
        standing = _get(table, "random", "standing_s")
        still = (f"it was held {_s(held)} by {_times(_get(table, 'random', 'adaptations'))} and stood {_s(standing)} "
                 f"besides (a robot standing still reads safety 1), and " if held + standing > 0.25 * total else "")
        return (f"random is safer by {gap:.3f}: of its {_s(total)} {still}it drove a design with a lower max_vel_x "
                f"than its first for {_s(_get(table, 'random', 'slower_design_s'))} "
                f"(MROS_qm: {_s(_get(table, 'MROS_qm', 'slower_design_s'))})")
    if text.startswith("MROS_qm is slower than MROS in two"):
        parts = []
        for key, per in table.items():
            qm, mros = (f"{name} held {_s(_get(per, name, 'execution_s'))} by "
                        f"{_times(_get(per, name, 'adaptations'))}, "
                        f"slower designs {_s(_get(per, name, 'slower_design_s'))}" for name in ("MROS_qm", "MROS"))
            parts.append(f"M{key}: {qm}; {mros}")
        return f"slower in missions {values.get('slower_in')}; " + "; ".join(parts)
    return None


def store_slow_shares(frame: pd.DataFrame, max_vel_x: Mapping[str, float] | None = None) -> dict[str, float]:
    """Return each configuration's mean share of time below half its ``max_vel_x`` over its store runs.

    A run's share is that of its rows from ``STARTUP_S`` on whose |v| is below half the limit, the figure
    ``ctxnav evaluate`` reports as ``below_half_share`` (evaluate is a top layer beside this one, so the lines
    are not shared); the shares are averaged over the configuration's runs of every ``store*`` environment.
    """
    limits = _packaged_max_vel_x() if max_vel_x is None else max_vel_x
    store = frame[frame["env_type"].astype(str).str.startswith("store")]
    out: dict[str, list[float]] = {}
    for (config, _), rows in store.groupby(["config", "run_id"], sort=True):
        t = rows["t"].to_numpy(dtype=float)
        speeds = np.abs(rows["v"].to_numpy(dtype=float)[t >= STARTUP_S - 1e-9])
        if str(config) in limits and speeds.size:
            out.setdefault(str(config), []).append(float(np.mean(speeds < 0.5 * limits[str(config)])))
    return {c: float(np.mean(v)) for c, v in out.items()}


def explain_validation(r2: Mapping[str, float], slow: Mapping[str, float], *, floor: float = 0.74) -> str:
    """Return one measured sentence on the configurations whose store validation R² is below ``floor``.

    Args:
        r2: configuration -> store validation R².
        slow: configuration -> share of store time below half its ``max_vel_x`` (``store_slow_shares``).
    """
    weak = sorted((c for c in r2 if r2[c] < floor), key=lambda c: r2[c])
    if not weak:
        return f"every configuration scores at least {floor}"
    text = f"below {floor}: " + ", ".join(f"{c} {r2[c]:.3f}" for c in weak)
    others = [c for c in r2 if c not in weak and c in slow]
    if slow and all(c in slow for c in weak) and others:
        low = [slow[c] for c in weak]
        high = [slow[c] for c in others]
        text += (f"; these drove below half their max_vel_x {min(low):.1%}–{max(low):.1%} of their store time "
                 f"after the start-up, the others {min(high):.1%}–{max(high):.1%} (the paper's Gazebo robot: "
                 f"0–1.2 %), so their safety depends on how they brake as well as on the environment the "
                 f"model sees")
    return text
