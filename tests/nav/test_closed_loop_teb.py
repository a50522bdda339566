"""Closed-loop tests of the TEB configurations through the real MissionRunner.

Every TEB configuration reaches ≥ 9 of 10 seeds without contact in each corridor type (w ∈ {4, 3} m ×
clutter ∈ {8, 4}) and in store missions 1–3; v1 is faster than v2; and, as teb_local_planner with the
Boxer's line footprint model behaves, the higher weight_obstacle and inflation_dist keep the same clearance
(``d_obs``) as the lower ones (docs/teb.md). The full sweep (8 configurations × 7
environments × seeds 0–9, 560 runs; ``ctxnav evaluate --configs teb --scenarios store --scenarios corridor``)
is too long for CI at the 0.01 m local costmap; this module runs seed 0 of every cell (56 runs through
``LocalBackend(2)``) and asks each cell to reach the goal in at least 90 % of its seeds, which with one seed
means every cell. The job function is top level so that it
pickles.

Clearance is compared as each mission's closest approach, the minimum ``d_obs`` over the mission: both
parameters only shape penalties within 0.4 m of the footprint line, so a mean over the whole mission is
mostly corridor centre line, where they cannot act, and speed noise.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ctxnav.data.backends import LocalBackend
from ctxnav.world.corridor import write_corridor
from ctxnav.world.store import write_store

TEB_CONFIGS = [f"teb_v{v}_a{a}_b{b}" for v in (1, 2) for a in (0, 1) for b in (0, 1)]
CORRIDORS = {"corridor_w4_C8": (4.0, 8.0), "corridor_w4_C4": (4.0, 4.0), "corridor_w3_C8": (3.0, 8.0),
             "corridor_w3_C4": (3.0, 4.0)}
STORE_MISSIONS = (1, 2, 3)
SEEDS = (0,)
MIN_SUCCESS = 0.9  # the 9 of 10, per configuration and environment type


def run_mission(job: tuple[str, str, str, int]) -> dict[str, Any]:
    """Run one mission with the observers; return its outcome and mean d_obs (the LocalBackend job)."""
    from ctxnav.nav.configs import load_configurations
    from ctxnav.nav.mission import MissionRunner
    from ctxnav.observe import ObserverSettings, ObserverSuite
    from ctxnav.world.scenario import load_scenario

    env, path, config, seed = job
    runner = MissionRunner(load_scenario(path), load_configurations())
    res = runner.run(config, seed=seed, observer=ObserverSuite(ObserverSettings()))
    d_obs = np.array([row["d_obs"] for row in res.rows], dtype=np.float64)
    d_obs = d_obs[np.isfinite(d_obs)]
    return {"env": env, "config": config, "seed": seed, "outcome": res.outcome, "contact": res.contact,
            "time_s": res.time_s,
            "mean_d_obs": float(d_obs.mean()) if d_obs.size else math.nan,
            "min_d_obs": float(d_obs.min()) if d_obs.size else math.nan}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    """Run the matrix once for every test of this module."""
    root = tmp_path_factory.mktemp("teb_closed_loop")
    paths: dict[str, Path] = {}
    for env, (width, clutter) in CORRIDORS.items():
        paths[env] = write_corridor(root / env, width, clutter)
    for mission in STORE_MISSIONS:
        paths[f"store_m{mission}"] = write_store(root / f"store_m{mission}", mission)
    # compile the numba kernels once here: the forked workers inherit them instead of compiling twice
    run_mission(("store_m2", str(paths["store_m2"]), TEB_CONFIGS[0], 0))
    jobs = [(env, str(path), config, seed) for config in TEB_CONFIGS for env, path in paths.items() for seed in SEEDS]
    out: list[dict[str, Any]] = []
    LocalBackend(2).run(run_mission, jobs, out.append)
    assert len(out) == len(jobs)
    return out


def paired_clearance_gain(results: list[dict[str, Any]], low: str, high: str, key: str = "min_d_obs") -> np.ndarray:
    """Return ``key``(high) − ``key``(low) per (other parameters, environment, seed) pair, in m."""
    by_key = {(r["config"], r["env"], r["seed"]): r[key] for r in results}
    return np.array([by_key[(c.replace(low, high), e, s)] - d for (c, e, s), d in by_key.items() if low in c])


@pytest.mark.slow
def test_no_teb_configuration_touches_an_obstacle(results: list[dict[str, Any]]) -> None:
    touched = [(r["config"], r["env"], r["seed"]) for r in results if r["contact"]]
    assert not touched, f"contacts: {touched}"


@pytest.mark.slow
def test_every_teb_configuration_reaches_the_goal_in_every_environment_type(results: list[dict[str, Any]]) -> None:
    cells: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in results:
        cells[(r["config"], r["env"])].append(r)
    assert len(cells) == len(TEB_CONFIGS) * (len(CORRIDORS) + len(STORE_MISSIONS))
    short = {f"{c} {e}": [(r["seed"], r["outcome"]) for r in rs if r["outcome"] != "reached"]
             for (c, e), rs in cells.items()
             if sum(r["outcome"] == "reached" for r in rs) < MIN_SUCCESS * len(rs)}
    assert not short, f"cells below {MIN_SUCCESS:.0%} reached: {short}"


# With the Boxer's configurations the obstacle edge keeps min_obstacle_dist + penalty_epsilon = 0.3 + 0.1 m
# from the footprint line; inflation_dist 0.4 (b1) is that same bound (its hinge only adds weight_inflation 0.1
# to weight_obstacle's), and weight_obstacle (a1: 80 against 50) only sets how deep the bound may be violated
# where it is held violated. Neither changes the closest approach measurably (docs/teb.md: paired medians
# +0.2 mm on 20 v1 missions, +0.3 mm on 20 v2 missions).
EQUIVALENT_M = 0.002  # two configurations with the same bound pass obstacles within this of each other
MARGIN_SE = 2.0  # ... or within this many standard errors of the paired difference


def assert_same_clearance(results: list[dict[str, Any]], low: str, high: str) -> None:
    """Assert that ``high`` and ``low`` keep the same closest approach, paired over the matrix."""
    gain = paired_clearance_gain(results, low, high)
    se = gain.std(ddof=1) / math.sqrt(gain.size)
    assert abs(gain.mean()) <= max(EQUIVALENT_M, MARGIN_SE * se), (
        f"minimum d_obs difference {high} - {low}: {1e3 * gain.mean():+.1f} mm ± {1e3 * se:.1f} mm over "
        f"{gain.size} pairs")


@pytest.mark.slow
def test_inflation_dist_at_the_obstacle_bound_keeps_the_same_clearance(results: list[dict[str, Any]]) -> None:
    assert_same_clearance(results, "b0", "b1")


@pytest.mark.slow
def test_higher_obstacle_weight_keeps_the_same_clearance(results: list[dict[str, Any]]) -> None:
    assert_same_clearance(results, "a0", "a1")


@pytest.mark.slow
def test_v1_is_faster_than_v2_in_every_environment(results: list[dict[str, Any]]) -> None:
    times: dict[tuple[str, str], list[float]] = defaultdict(list)
    for r in results:
        if r["outcome"] == "reached":
            times[(r["config"][:7], r["env"])].append(r["time_s"])
    envs = {e for _, e in times}
    slower = [e for e in envs if np.mean(times[("teb_v1_", e)]) >= np.mean(times[("teb_v2_", e)])]
    assert not slower, f"v1 not faster than v2 in {slower}"
