"""Simulator speed: steps per second on the reference scene (the store, 30 spawned obstacles, the Boxer's footprint
polygon and 720 beams cast from its lidar pose, contacts swept along every step) and the time of one reset (obstacle
spawning) in store mission 3."""

from __future__ import annotations

import math
import time

import numpy as np

from ctxnav.sim import SimSettings, Simulator, Twist
from ctxnav.sim.lidar import Lidar
from ctxnav.world.errors import ScenarioError
from ctxnav.world.scenario import Scenario, SpawnArea
from ctxnav.world.store import build_store_map, store_scenario

from harness import result


def reference_scenario() -> Scenario:
    """Return the store with 30 obstacles spread over the route and the side aisles."""
    spec = store_scenario(3)
    areas = [SpawnArea(area=a, count=n, min_separation=1.2) for a, n in (
        ((4.0, -1.6, 9.0, 1.6), 6), ((13.0, -1.05, 18.0, 1.05), 4), ((-2.0, -8.0, 1.5, 8.0), 8),
        ((19.0, -9.0, 22.5, 9.0), 8), ((10.6, -8.0, 12.2, 8.0), 4))]
    return Scenario(spec=spec.model_copy(update={"obstacles": areas}), grid_map=build_store_map())


def _steps_per_second(sim: Simulator, steps: int) -> float:
    """Drive a weaving course; after a contact, back off, turn either way or creep on for 1 s (in turn)."""
    sim.reset(seed=7)
    escapes = (Twist(-0.5, 0.0), Twist(0.0, 1.0), Twist(-0.5, 0.0), Twist(0.0, -1.0))
    escape = 0
    left = 0
    t0 = time.perf_counter()
    for k in range(steps):
        if left:
            cmd = escapes[escape % len(escapes)]
            left -= 1
        else:
            cmd = Twist(0.8, 0.6 * math.sin(0.01 * k))
        if sim.step(cmd)[0].contact:
            escape += 1
            left = 20
    return steps / (time.perf_counter() - t0)


def _reset_seconds(sim: Simulator, seeds: list[int], oracle: bool) -> float:
    """Return the median wall time of one reset over ``seeds``; the oracle spawns with full-map transforms."""
    samples = []
    for seed in seeds:
        t0 = time.perf_counter()
        if oracle:
            layout_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
            obstacles = sim.scenario.spawn_obstacles_numpy(layout_rng, sim.robot.polygon)
            sim.reset(seed=seed, options={"obstacles": obstacles})
        else:
            sim.reset(seed=seed)
        samples.append(time.perf_counter() - t0)
    return float(np.median(samples))


def _spawn_figure(quick: bool) -> dict:
    """Time one reset of store mission 3 with the fast spawning and with the full-map oracle."""
    sim = Simulator(Scenario(spec=store_scenario(3), grid_map=build_store_map()))
    seeds = []
    for seed in range(60):
        try:
            sim.reset(seed=seed)  # also compiles and fills the caches
        except ScenarioError:
            continue  # an area that cannot hold its obstacles for this seed: not a reset to time
        seeds.append(seed)
    seeds = seeds[:10] if quick else seeds[:40]
    fast = float(np.median([_reset_seconds(sim, seeds, False) for _ in range(3)]))
    base = _reset_seconds(sim, seeds[:10], True)
    return result("spawn_ms", fast * 1e3, "ms", baseline="full-map distance transforms (spawn_obstacles_numpy)",
                  baseline_value=round(base * 1e3, 3), ratio=round(base / fast, 2), scenario="store_mission_3",
                  layouts=len(seeds))


def run(quick: bool = False) -> list[dict]:
    """Measure steps/s (lidar scan every step) against the grid-marching baseline and the reset time."""
    scenario = reference_scenario()
    config = SimSettings()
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
                   ratio=round(fast / base, 2), obstacles=30,
                   beams=config.robot.lidar.beams, robot=config.robot.name,
                   footprint_vertices=len(config.robot.polygon)), _spawn_figure(quick)]
