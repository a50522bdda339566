"""Observer step time (ObserverSuite.observe) against a straightforward numpy reference of the same metrics.

The reference computes d_obs with :func:`ctxnav.observe.safety.footprint_clearance_numpy`, the six
obstacle-density windows with :func:`ctxnav.observe.density.obstacle_density_numpy` (the tests' oracles),
narrowness from the same two beams, and performance with the same observer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ctxnav.nav.costmap import INSCRIBED, LETHAL, Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe import ObserverSettings, ObserverSuite, PerformanceObserver, perpendicular_distances
from ctxnav.observe.density import obstacle_density_numpy
from ctxnav.observe.safety import footprint_clearance_numpy, safety
from ctxnav.sim.lidar import LidarSpec, Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose


@dataclass(frozen=True, eq=False)
class Scene:
    """One control step: scan, 5 x 5 m local costmap at 0.05 m, robot state and a 25 m plan."""

    scan: Scan
    costmap: Costmap2D
    state: RobotState
    plan: GlobalPlan


def scenes(n: int = 16) -> list[Scene]:
    """Return ``n`` seeded random steps (20 % of the beams without return, 10 % of the cells occupied)."""
    spec = LidarSpec()
    xs = np.linspace(0.0, 25.0, 501)
    plan = GlobalPlan(np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)]))
    out = []
    for seed in range(n):
        rng = np.random.default_rng(seed)
        ranges = rng.uniform(0.3, 6.0, spec.beams)
        ranges[rng.random(spec.beams) < 0.2] = np.inf
        scan = Scan(ranges, spec.angle_min_rad, spec.angle_increment_rad, spec.range_min_m, spec.range_max_m)
        costs = np.where(rng.random((100, 100)) < 0.1, LETHAL, 0).astype(np.uint8)
        costs[rng.random((100, 100)) < 0.1] = INSCRIBED
        x, y, yaw = 5.0 + seed, rng.uniform(-0.5, 0.5), rng.uniform(-np.pi, np.pi)
        out.append(Scene(scan, Costmap2D(costs, 0.05, x - 2.5, y - 2.5), RobotState(Pose(x, y, yaw), 0.6),
                         plan))
    return out


def reference_observe(settings: ObserverSettings, perf: tuple[PerformanceObserver, PerformanceObserver],
                      t: float, s: Scene) -> dict[str, float]:
    """Return the observer columns computed the straightforward way."""
    p = s.state.pose
    d_obs = footprint_clearance_numpy(s.scan, settings.robot)
    out = {"d_obs": d_obs, "safety": safety(s.state.v, d_obs, settings.a_max),
           "performance": perf[0].update(t, p.x, p.y, s.plan),
           "performance_1s": perf[1].update(t, p.x, p.y, s.plan)}
    d_left, d_right = perpendicular_distances(s.scan)
    for r in settings.narrowness_ranges_m:
        out[f"narrowness_{r:g}m"] = (min(d_left, r) + min(d_right, r)) / settings.narrowness_width_m
    for w in settings.density_windows():
        out[w.name] = obstacle_density_numpy(s.costmap, p.x, p.y, p.yaw, w.size_m, forward=w.forward)
    return out


def run(quick: bool = False) -> list[dict]:
    """Measure one ObserverSuite.observe call (all 14 columns) against the numpy reference."""
    from harness import median_seconds, result

    steps = scenes()
    settings = ObserverSettings()
    suite = ObserverSuite(settings)
    perf = (PerformanceObserver(2.0), PerformanceObserver(1.0))
    clock = {"k": 0}

    def fast() -> None:
        clock["k"] += 1
        suite.observe(0.05 * clock["k"], steps[clock["k"] % len(steps)].state,
                      steps[clock["k"] % len(steps)].scan, steps[0].plan, steps[clock["k"] % len(steps)].costmap)

    def slow() -> None:
        clock["k"] += 1
        reference_observe(settings, perf, 0.05 * clock["k"], steps[clock["k"] % len(steps)])

    fast_s = median_seconds(fast, repeats=500 if quick else 20000, warmup=50)
    base_s = median_seconds(slow, repeats=50 if quick else 1000, warmup=5)
    return [result("observe_step_us", fast_s * 1e6, "us", baseline="numpy reference",
                   baseline_value=round(base_s * 1e6, 2), ratio=round(base_s / fast_s, 1),
                   budget_us=30.0, beams=720, costmap="5x5 m @ 0.05 m", windows=6)]
