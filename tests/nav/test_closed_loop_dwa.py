"""Closed-loop tests of the DWA configurations through the real MissionRunner (issue 3's "Done when").

Matrix: every DWA configuration × every training corridor type × seeds 0–9 (the criterion's full corridor
matrix) plus store missions 1–3 with seed 0: 344 missions, about 1.5–2 minutes on 2 cores through
``LocalBackend(2)`` (the job function is top level so that it pickles).

The criterion itself (≥ 9 of 10 seeds per configuration and corridor type, every store mission) is asserted in
:func:`test_done_when_nine_of_ten_reach_the_goal`; next to it, no collisions, a floor on the reach rate that the
pre-fix planner was far below, and v1 faster than v2. The matrix is the issue's seed set. Over four more seed
sets (10–19 … 40–49, 1,280 corridor missions) the same planner reaches the goal in 98.8 % of missions, and 2 of
the 128 cells reach it in 8 of 10 seeds (every failure a timeout): the per-cell criterion is about as tight as a
97–99 % reach rate allows.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest

from ctxnav.data.backends import LocalBackend
from ctxnav.world.corridor import write_corridor
from ctxnav.world.store import write_store

DWA_CONFIGS = [f"dwa_v{v}_a{a}_b{b}" for v in (1, 2) for a in (0, 1) for b in (0, 1)]
CORRIDORS = {"corridor_w4_C8": (4.0, 8.0), "corridor_w4_C4": (4.0, 4.0), "corridor_w3_C8": (3.0, 8.0),
             "corridor_w3_C4": (3.0, 4.0)}
CORRIDOR_SEEDS = tuple(range(10))
STORE_MISSIONS = (1, 2, 3)
STORE_SEEDS = (0,)
MIN_REACHED_PER_CELL = 9  # the 9 of 10 seeds per configuration and corridor type
# measured 98.5 % (339/344) over this matrix with the slow-window rules and 64/28 biases for the v2 sim_time 1.0
# pair; 96.8 % with the 0.05 m contact margin and the per-sim_time biases, 79.7 % before them, 72.4 % (with 2
# collisions) before the contact-monotone escapes, 5.8 % before the first fixes (45 collisions)
MIN_REACHED_OVERALL = 0.95


def run_mission(job: tuple[str, str, str, int]) -> dict[str, Any]:
    """Run one mission; return its keys, outcome and time (the LocalBackend job)."""
    from ctxnav.nav.configs import load_configurations
    from ctxnav.nav.mission import MissionRunner
    from ctxnav.world.scenario import load_scenario

    env, path, config, seed = job
    res = MissionRunner(load_scenario(path), load_configurations()).run(config, seed=seed)
    return {"env": env, "config": config, "seed": seed, "outcome": res.outcome, "time_s": res.time_s,
            "collision": res.collision}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    """Run the matrix once for every test of this module."""
    root = tmp_path_factory.mktemp("dwa_closed_loop")
    scenarios: dict[str, tuple[Path, tuple[int, ...]]] = {}
    for env, (width, clutter) in CORRIDORS.items():
        scenarios[env] = (write_corridor(root / env, width, clutter), CORRIDOR_SEEDS)
    for mission in STORE_MISSIONS:
        scenarios[f"store_m{mission}"] = (write_store(root / f"store_m{mission}", mission), STORE_SEEDS)
    jobs = [(env, str(path), config, seed) for config in DWA_CONFIGS for env, (path, seeds) in scenarios.items()
            for seed in seeds]
    out: list[dict[str, Any]] = []
    LocalBackend(2).run(run_mission, jobs, out.append)
    assert len(out) == len(jobs)
    return out


def _failures(results: list[dict[str, Any]]) -> dict[tuple[str, str], list[tuple[int, str]]]:
    """Return (config, env) → [(seed, outcome)] of the missions that did not reach the goal."""
    fails: dict[tuple[str, str], list[tuple[int, str]]] = defaultdict(list)
    for r in results:
        if r["outcome"] != "reached":
            fails[(r["config"], r["env"])].append((r["seed"], r["outcome"]))
    return fails


@pytest.mark.slow
def test_no_dwa_configuration_collides(results: list[dict[str, Any]]) -> None:
    collisions = [(r["config"], r["env"], r["seed"]) for r in results if r["collision"]]
    assert not collisions, f"collisions: {collisions}"


@pytest.mark.slow
def test_reach_rate_stays_above_the_measured_floor(results: list[dict[str, Any]]) -> None:
    reached = sum(r["outcome"] == "reached" for r in results)
    assert reached >= MIN_REACHED_OVERALL * len(results), (
        f"{reached}/{len(results)} reached; failures: {dict(_failures(results))}")


@pytest.mark.slow
def test_v1_configurations_finish_faster_than_v2(results: list[dict[str, Any]]) -> None:
    times: dict[str, list[float]] = defaultdict(list)
    for r in results:
        if r["outcome"] == "reached":
            times[r["config"].split("_")[1]].append(r["time_s"])
    mean = {v: sum(ts) / len(ts) for v, ts in times.items()}
    assert len(times["v1"]) > 0 and len(times["v2"]) > 0
    assert mean["v1"] < mean["v2"], mean


@pytest.mark.slow
def test_done_when_nine_of_ten_reach_the_goal(results: list[dict[str, Any]]) -> None:
    fails = _failures(results)
    short = {key: f for key, f in fails.items()
             if key[1].startswith("corridor") and len(CORRIDOR_SEEDS) - len(f) < MIN_REACHED_PER_CELL}
    store = {key: f for key, f in fails.items() if key[1].startswith("store")}
    assert not short and not store, f"below 9/10: {short}; store failures: {store}"
