"""Closed-loop real-time factor: simulated seconds per wall second, everything every 50 ms step.

A store mission (mission 3) with lidar, local + global costmap updates, replanning at 1 Hz, the local
planner and all observers every control cycle. The baseline in the same run is the same loop without
observers, which gives the observers' share of the loop.
"""

from __future__ import annotations

import statistics
import time

from ctxnav.nav.configs import load_configurations
from ctxnav.nav.mission import MissionRunner
from ctxnav.observe import ObserverSettings, ObserverSuite
from ctxnav.world.scenario import Scenario
from ctxnav.world.store import build_store_map, store_scenario

from harness import result


def _rtf(runner: MissionRunner, config: str, seed: int, observers: bool) -> tuple[float, float, str]:
    observer = ObserverSuite(ObserverSettings()) if observers else None
    t0 = time.perf_counter()
    res = runner.run(config, seed=seed, observer=observer)
    wall = time.perf_counter() - t0
    return res.time_s / wall, wall / max(1, len(res.rows)), res.outcome


def run(quick: bool = False) -> list[dict]:
    """Measure the DWA and TEB closed-loop real-time factors (median over seeds)."""
    scenario = Scenario(spec=store_scenario(3), grid_map=build_store_map())
    configurations = load_configurations()
    seeds = [1, 2] if quick else [1, 2, 3]
    figures = []
    for name, config, target in (("loop_rtf_dwa", "dwa_v1_a0_b0", 200.0), ("loop_rtf_teb", "teb_v1_a0_b0", 50.0)):
        runner = MissionRunner(scenario, configurations)
        runner.run(config, seed=0, observer=ObserverSuite(ObserverSettings()))  # compile and warm caches
        full = [_rtf(runner, config, s, True) for s in seeds]
        bare = [_rtf(runner, config, s, False) for s in seeds]
        rtf = statistics.median(r for r, _, _ in full)
        step_us = statistics.median(s for _, s, _ in full) * 1e6
        bare_step_us = statistics.median(s for _, s, _ in bare) * 1e6
        figures.append(result(name, rtf, "x real time", config=config, target=target,
                              step_us=round(step_us, 1), baseline="same loop without observers",
                              baseline_value=round(statistics.median(r for r, _, _ in bare), 1),
                              ratio=round(rtf / statistics.median(r for r, _, _ in bare), 3),
                              observer_us_per_step=round(step_us - bare_step_us, 1),
                              observer_share=round(max(0.0, step_us - bare_step_us) / step_us, 3),
                              outcomes=[o for _, _, o in full]))
    return figures
