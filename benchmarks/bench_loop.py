"""Closed-loop real-time factor: simulated seconds per wall second of a store mission, at the paper's rates.

A store mission (mission 3) with lidar, local + global costmap updates, replanning at 1 Hz, the local
planner every 50 ms control cycle and the observers at the paper's rates: safety, narrowness and
performance every cycle, the obstacle densities once per local costmap publication (publish_frequency
10 Hz, every second cycle; held in between, as the paper's subscriber did), with the local costmap at the
paper's 0.01 m (``loop_rtf_dwa``, ``loop_rtf_teb``) and at 0.05 m (``..._005``). The baseline in the same
run is the same loop without observers; the observers' share is their own wall time summed inside the
loop (``observer_us_per_step``, per control cycle); ``cpu_us_per_step`` is the process's CPU time.

At 0.01 m the ``loop_budget_<planner>_<part>`` rows say where a step's CPU time goes, measured in runs of
their own (``step_budget.PartTimers``: each part's exclusive time, summed over the seeds' missions and
divided by their steps); the whole step is the missions' CPU time less the timing wrappers' measured cost, and
``rest`` is the mission loop's own Python (the whole step minus the parts).
"""

from __future__ import annotations

import statistics
import time

from ctxnav.nav.configs import load_configurations
from ctxnav.nav.costmap import GlobalCostmap, LocalCostmap, LocalCostmapSettings
from ctxnav.nav.costmap_publisher import CostmapPublisher
from ctxnav.nav.dwa import DWAPlanner
from ctxnav.nav.global_planner import GlobalPlanner
from ctxnav.nav.mission import MissionRunner, MissionSettings
from ctxnav.nav.move_base import MoveBase
from ctxnav.nav.teb import TEBPlanner
from ctxnav.observe import ObserverSettings, ObserverSuite
from ctxnav.sim.lidar import Lidar
from ctxnav.sim.simulator import Simulator
from ctxnav.world.scenario import Scenario
from ctxnav.world.store import build_store_map, store_scenario
from step_budget import PartTimers

from harness import result

# the parts of a control step, in the loop's order (each method's time without the wrapped calls it makes)
STEP_PARTS: dict[str, list[tuple[type, str]]] = {
    "local_costmap": [(LocalCostmap, "update")],
    "costmap_publisher": [(CostmapPublisher, "updated")],
    "global_costmap": [(GlobalCostmap, "sense"), (GlobalCostmap, "refresh")],
    "observers": [(ObserverSuite, "observe")],
    "move_base": [(MoveBase, "cycle")],
    "global_planner": [(GlobalPlanner, "plan")],
    "local_planner": [(DWAPlanner, "compute_velocity"), (TEBPlanner, "compute_velocity")],
    "simulator": [(Simulator, "step")],
    "lidar": [(Lidar, "scan")],
}


def _rtf(runner: MissionRunner, config: str, seed: int, observers: bool) -> tuple[float, float, str, float, float]:
    """Return (real-time factor, wall s per step, outcome, observer s per step, CPU s per step) of one mission."""
    # the observers' wall time summed inside the loop (the loop's own cost of observing), wrapper cost included
    timed = PartTimers({"observers": [(ObserverSuite, "observe")]}, clock=time.perf_counter, overhead_s=0.0)
    observer = ObserverSuite(ObserverSettings()) if observers else None
    with timed:
        t0 = time.perf_counter()
        c0 = time.process_time()
        res = runner.run(config, seed=seed, observer=observer)
        cpu = time.process_time() - c0
        wall = time.perf_counter() - t0
    steps = max(1, len(res.rows))
    return res.time_s / wall, wall / steps, res.outcome, timed.seconds["observers"] / steps, cpu / steps


def step_budget(runner: MissionRunner, config: str, seeds: list[int]) -> tuple[dict[str, float], float]:
    """Return ({part: exclusive CPU µs per step}, whole step's CPU µs) over the seeds' missions, observers on."""
    steps = 0
    cpu = 0.0
    with PartTimers(STEP_PARTS) as timers:
        for seed in seeds:
            c0 = time.process_time()
            res = runner.run(config, seed=seed, observer=ObserverSuite(ObserverSettings()))
            cpu += time.process_time() - c0
            steps += max(1, len(res.rows))
    parts = {name: timers.seconds[name] / steps * 1e6 for name in STEP_PARTS}
    # the wrappers' own cost is the timing's, not the loop's
    whole = (cpu - timers.overhead_total_s) / steps * 1e6
    parts["rest"] = whole - sum(parts.values())
    return parts, whole


def run(quick: bool = False) -> list[dict]:
    """Measure the DWA and TEB closed-loop real-time factors (median over seeds)."""
    scenario = Scenario(spec=store_scenario(3), grid_map=build_store_map())
    configurations = load_configurations()
    seeds = [1, 2] if quick else [1, 2, 3]
    figures = []
    cases = [(f"loop_rtf_{kind}{suffix}", config, target, res)
             for res, suffix in ((0.01, ""), (0.05, "_005"))
             for kind, config, target in (("dwa", "dwa_v1_a0_b0", 100.0), ("teb", "teb_v1_a0_b0", 40.0))]
    for name, config, target, res in cases:
        settings = MissionSettings(local_costmap=LocalCostmapSettings(resolution=res, use_static_layer=True))
        runner = MissionRunner(scenario, configurations, settings=settings)
        runner.run(config, seed=0, observer=ObserverSuite(ObserverSettings()))  # compile and warm caches
        full = [_rtf(runner, config, s, True) for s in seeds]
        bare = [_rtf(runner, config, s, False) for s in seeds]
        rtf = statistics.median(r[0] for r in full)
        bare_rtf = statistics.median(r[0] for r in bare)
        step_us = statistics.median(r[1] for r in full) * 1e6
        # the process's CPU time per step: on a loaded machine a steadier figure than the wall time
        cpu_us = statistics.median(r[4] for r in full) * 1e6
        # timed inside the loop: the difference of two medians of whole missions is too noisy on a shared machine
        observer_us = statistics.median(r[3] for r in full) * 1e6
        figures.append(result(name, rtf, "x real time", config=config, target=target, local_resolution_m=res,
                              costmap_publish_period_s=settings.local_costmap_publish_period_s,
                              step_us=round(step_us, 1), cpu_us_per_step=round(cpu_us, 1),
                              baseline="same loop without observers",
                              baseline_value=round(bare_rtf, 1), ratio=round(rtf / bare_rtf, 3),
                              observer_us_per_step=round(observer_us, 1),
                              observer_share=round(observer_us / step_us, 3),
                              outcomes=[r[2] for r in full]))
        if res == 0.01:
            kind = name.removeprefix("loop_rtf_")
            parts, whole = step_budget(runner, config, seeds)
            for part, us in parts.items():
                figures.append(result(f"loop_budget_{kind}_{part}", us, "us per step", config=config,
                                      local_resolution_m=res, baseline="whole step (CPU)",
                                      baseline_value=round(whole, 1), ratio=round(us / whole, 3)))
    return figures
