"""Simulator steps per second on the reference scene: the store, 30 spawned obstacles, 720 beams."""

from __future__ import annotations

import time

import numpy as np

from ctxnav.sim import SimConfig, Simulator, Twist
from ctxnav.sim.lidar import Lidar
from ctxnav.world.scenario import Scenario, SpawnArea
from ctxnav.world.store import build_store_map, store_scenario

from harness import result

# IR-SIM reaches about 500 steps/s on a comparable scene on this kind of machine (issue 2)
IRSIM_STEPS_PER_S = 500.0


def reference_scenario() -> Scenario:
    """Return the store with 30 obstacles spread over the route and the side aisles."""
    spec = store_scenario(3)
    areas = [SpawnArea(area=a, count=n, min_separation=1.2) for a, n in (
        ((4.0, -1.6, 9.0, 1.6), 6), ((13.0, -1.05, 18.0, 1.05), 4), ((-2.0, -8.0, 1.5, 8.0), 8),
        ((19.0, -9.0, 22.5, 9.0), 8), ((10.6, -8.0, 12.2, 8.0), 4))]
    return Scenario(spec=spec.model_copy(update={"obstacles": areas}), grid_map=build_store_map())


def _steps_per_second(sim: Simulator, steps: int) -> float:
    sim.reset(seed=7)
    t0 = time.perf_counter()
    for k in range(steps):
        sim.step(Twist(0.8, 0.6 * np.sin(0.01 * k)))
    return steps / (time.perf_counter() - t0)


def run(quick: bool = False) -> list[dict]:
    """Measure steps/s (lidar scan every step) with the segment caster and the grid-marching baseline."""
    scenario = reference_scenario()
    config = SimConfig(stop_on_collision=False)
    sim = Simulator(scenario, config)
    sim.reset(seed=7)
    assert len(sim.obstacles) == 30
    baseline_sim = Simulator(scenario, config)
    baseline_sim.lidar = Lidar(baseline_sim.grid, config.lidar, method="grid")
    steps = 2000 if quick else 10000
    repeats = 3 if quick else 5
    _steps_per_second(sim, 200)
    _steps_per_second(baseline_sim, 200)
    fast = float(np.median([_steps_per_second(sim, steps) for _ in range(repeats)]))
    base = float(np.median([_steps_per_second(baseline_sim, steps // 4) for _ in range(repeats)]))
    return [result("sim_steps_per_s", fast, "steps/s", baseline="grid-marching lidar", baseline_value=round(base, 1),
                   ratio=round(fast / base, 2), vs_irsim=round(fast / IRSIM_STEPS_PER_S, 1), obstacles=30,
                   beams=720)]
