"""Closed-loop behaviour of the DWA configurations through the real MissionRunner (behavioural, no reach floors).

dwa_local_planner 1.16.7 with the replication's parameters: the v1 configurations (0.8 m/s) finish a mission
sooner than the v2 ones (0.6 m/s); b0 and b1 differ only in ``scaling_speed``, which 1.16.7 computes but never
applies, so they drive identical trajectories; on an open straight corridor the robot reaches ``max_vel_x``
and holds it (nothing in ROS's critics slows it down away from the goal). The mission runner builds the
planners for its own robot; the assertions hold for any robot that fits the corridor.
"""

from __future__ import annotations

from typing import Any

import pytest

from ctxnav.data.backends import LocalBackend
from ctxnav.world.corridor import write_corridor

OPEN = (4.0, 1000.0)        # 4 m wide, no obstacle (int(4·21/1000) = 0)
CLUTTERED = (4.0, 8.0)      # the training corridor_w4_C8
CLUTTERED_SEEDS = (0, 1)
NARROW = (3.0, 4.0)         # the training corridor_w3_C4
GOAL_X = 26.0


def run_mission(job: tuple[str, str, str, int]) -> dict[str, Any]:
    """Run one mission; return its keys, outcome, time and trajectory (the LocalBackend job)."""
    from ctxnav.nav.configs import load_configurations
    from ctxnav.nav.mission import MissionRunner
    from ctxnav.world.scenario import load_scenario

    env, path, config, seed = job
    res = MissionRunner(load_scenario(path), load_configurations()).run(config, seed=seed)
    rows = [(r["t"], r["x"], r["y"], r["yaw"], r["v"], r["w"]) for r in res.rows]
    return {"env": env, "config": config, "seed": seed, "outcome": res.outcome, "time_s": res.time_s, "rows": rows}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str, int], dict[str, Any]]:
    """Run every mission of this module once."""
    root = tmp_path_factory.mktemp("dwa_closed_loop")
    open_path = str(write_corridor(root / "open", *OPEN))
    cluttered_path = str(write_corridor(root / "cluttered", *CLUTTERED))
    narrow_path = str(write_corridor(root / "narrow", *NARROW))
    jobs = [(env, path, f"dwa_v{v}_a1_b0", 0) for v in (1, 2) for env, path in (("open", open_path),
                                                                                 ("narrow", narrow_path))]
    jobs += [("cluttered", cluttered_path, f"dwa_v{v}_a0_b{b}", seed) for v in (1, 2) for b in (0, 1)
             for seed in CLUTTERED_SEEDS if v == 1 or b == 0]
    out: list[dict[str, Any]] = []
    LocalBackend(2).run(run_mission, jobs, out.append)
    assert len(out) == len(jobs)
    return {(r["env"], r["config"], r["seed"]): r for r in out}


@pytest.mark.slow
@pytest.mark.parametrize(("config", "max_vel_x", "sim_time"), [("dwa_v1_a1_b0", 0.8, 1.7), ("dwa_v2_a1_b0", 0.6, 1.7)])
def test_open_straight_corridor_reaches_and_holds_max_vel_x(results, config, max_vel_x, sim_time) -> None:
    r = results[("open", config, 0)]
    assert r["outcome"] == "reached"
    # away from the goal (where rollouts beyond it score worse), after accelerating at acc_lim_x = 1 m/s²
    cruise = [row for row in r["rows"] if row[0] >= max_vel_x / 1.0 + 0.5 and GOAL_X - row[1] > 1.0 + 2 * sim_time]
    assert len(cruise) > 100
    speeds = sorted(row[4] for row in cruise)
    assert speeds[len(speeds) // 2] == pytest.approx(max_vel_x, abs=1e-6)
    # never more than one sample step below: on a 0.05 m local costmap two samples one step (0.1 m/s over 4) apart
    # often end in cells equally far from the goal, and ties go to the first, slower sample (as in ROS)
    assert speeds[0] >= max_vel_x - 0.1 / 4 - 1e-6


@pytest.mark.slow
def test_v1_finishes_the_same_missions_sooner_than_v2(results) -> None:
    open_v1 = results[("open", "dwa_v1_a1_b0", 0)]
    open_v2 = results[("open", "dwa_v2_a1_b0", 0)]
    assert open_v1["time_s"] < open_v2["time_s"]
    pairs = [(results[("cluttered", "dwa_v1_a0_b0", s)], results[("cluttered", "dwa_v2_a0_b0", s)])
             for s in CLUTTERED_SEEDS]
    pairs.append((results[("narrow", "dwa_v1_a1_b0", 0)], results[("narrow", "dwa_v2_a1_b0", 0)]))
    both = [(a["time_s"], b["time_s"]) for a, b in pairs if a["outcome"] == b["outcome"] == "reached"]
    assert all(t1 < t2 for t1, t2 in both), both


@pytest.mark.slow
@pytest.mark.parametrize("seed", CLUTTERED_SEEDS)
def test_b0_and_b1_drive_identical_trajectories(results, seed: int) -> None:
    b0 = results[("cluttered", "dwa_v1_a0_b0", seed)]
    b1 = results[("cluttered", "dwa_v1_a0_b1", seed)]
    assert (b0["outcome"], b0["time_s"]) == (b1["outcome"], b1["time_s"])
    assert b0["rows"] == b1["rows"]
