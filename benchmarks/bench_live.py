"""Live core per scan at the paper's rates: record conversion + observers + MAPE-K loop, against the suite alone.

Scans and odometry come at 20 Hz, a 5 x 5 m local costmap at the paper's 0.01 m (500 x 500 cells,
nav_msgs/OccupancyGrid values) at 10 Hz, costmap_2d's publish rate: every second scan is the first to see a
new costmap and computes its obstacle densities, the others hold them. One timed call is one 50 ms instant:
its records and the row they complete. ``live_scan_ms`` is the median over all instants, with the 90th
percentile, the mean and the median of the instants that hold the densities (``holding_scans_ms``); half
the instants compute densities, so the median sits at the edge of their cluster and the 90th percentile in
it. ``live_costmap_ms`` is the median over the instants that compute densities. The loop is mros_qm over
the paper's 16 configurations with per-configuration models (monitor every 0.1 s, reasoning every 1 s).
The baseline is ``ObserverSuite.observe`` on the same inputs at the same rates (one ``PublishedCostmap``
per costmap message), as ``MissionRunner`` calls it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ctxnav.adapt import KnowledgeBase, MetacontrollerSettings, make_supervisor
from ctxnav.live import CostmapInput, LiveCore, OdometryInput, PlanInput, ScanInput, load_reconfiguration_map
from ctxnav.nav.configs import load_configurations
from ctxnav.nav.costmap import INSCRIBED, LETHAL, to_occupancy_grid_values
from ctxnav.nav.costmap_publisher import PublishedCostmap
from ctxnav.observe import ObserverSuite
from ctxnav.sim.lidar import LidarSpec

STEP_NS = 50_000_000
T0 = 1_700_000_000_000_000_000
CELLS = 500
RESOLUTION = 0.01
COSTMAP_EVERY = 2  # costmaps at 10 Hz, scans at 20 Hz


@dataclass(frozen=True, eq=False)
class Inputs:
    """One scan's records."""

    scan: ScanInput
    odom: OdometryInput
    costmap: CostmapInput


class LinearModel:
    """A safety model linear in narrowness and obstacle density (as cheap as the trained linear family)."""

    features = ("narrowness_1m", "od_front_1m")

    def __init__(self, k: int) -> None:
        self.a, self.b, self.c = 0.5 + 0.01 * k, 0.1, -0.8 - 0.01 * k

    def predict(self, narrowness: float, od: float) -> float:
        """Return the predicted safety."""
        return self.a + self.b * narrowness + self.c * od


def scenes(n: int = 16) -> list[Inputs]:
    """Return ``n`` seeded steps along x (20 % of beams without return, 10 % of cells occupied)."""
    spec = LidarSpec()
    out = []
    for k in range(n):
        rng = np.random.default_rng(k)
        ranges = rng.uniform(0.3, 6.0, spec.beams).astype(np.float32)
        ranges[rng.random(spec.beams) < 0.2] = np.inf
        costs = np.where(rng.random((CELLS, CELLS)) < 0.1, LETHAL, 0).astype(np.uint8)
        costs[rng.random((CELLS, CELLS)) < 0.1] = INSCRIBED
        x, y, yaw = 5.0 + 0.03 * k, rng.uniform(-0.5, 0.5), rng.uniform(-np.pi, np.pi)
        out.append(Inputs(
            ScanInput(0, ranges, spec.angle_min_rad, spec.angle_increment_rad, spec.range_min_m, spec.range_max_m),
            OdometryInput(0, x, y, yaw, 0.6, 0.1),
            CostmapInput(0, to_occupancy_grid_values(costs).ravel(), CELLS, CELLS, RESOLUTION, x - 2.5, y - 2.5)))
    return out


def live_core() -> LiveCore:
    """Return a live core running mros_qm over the 16 configurations."""
    configs = list(load_configurations())
    kb = KnowledgeBase.from_estimates({c: {"safety": 0.5 + 0.02 * i, "performance": 1.0 - 0.03 * i}
                                       for i, c in enumerate(configs)})
    models = {c: LinearModel(i) for i, c in enumerate(configs)}
    supervisor = make_supervisor("mros_qm", knowledge=kb, models=models, start_config=configs[0],
                                 settings=MetacontrollerSettings())
    return LiveCore(start_config=configs[0], supervisor=supervisor,
                    reconfiguration_map=load_reconfiguration_map("move_base"), time_origin_ns=T0)


def _quantiles(samples: list[float]) -> tuple[float, float]:
    """Return the median and the 90th percentile of ``samples``, in ms."""
    arr = np.asarray(samples) * 1e3
    return float(np.percentile(arr, 50)), float(np.percentile(arr, 90))


def run(quick: bool = False) -> list[dict]:
    """Measure the live core per scan and per costmap against ``ObserverSuite.observe`` alone."""
    from harness import result

    steps = scenes()
    xs = np.linspace(0.0, 30.0, 601)
    plan_poses = np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])
    core = live_core()
    core.push(PlanInput(T0, plan_poses))
    clock = {"k": 0, "rows": 0}

    def live() -> bool:
        """Push one instant's records; return whether the row it completes is a costmap's first."""
        k = clock["k"] = clock["k"] + 1
        s = steps[k % len(steps)]
        stamp = T0 + k * STEP_NS
        # the scan's own records; pushing them completes (observes) the previous scan
        out = core.push(ScanInput(stamp, s.scan.ranges, s.scan.angle_min_rad, s.scan.angle_increment_rad,
                                  s.scan.range_min_m, s.scan.range_max_m))
        core.push(OdometryInput(stamp, s.odom.x_m, s.odom.y_m, s.odom.yaw_rad, s.odom.v_mps, s.odom.w_radps))
        if k % COSTMAP_EVERY == 0:
            core.push(CostmapInput(stamp, s.costmap.data, CELLS, CELLS, RESOLUTION, s.costmap.origin_x_m,
                                   s.costmap.origin_y_m))
        clock["rows"] += len(out.rows)
        return (k - 1) % COSTMAP_EVERY == 0  # the previous scan, observed now, saw the costmap of its instant

    suite = ObserverSuite()
    plan = PlanInput(T0, plan_poses).to_plan()
    converted = []
    for st in steps:
        grid = st.costmap.to_costmap()
        converted.append((st.scan.to_scan(), st.odom.to_state(),
                          PublishedCostmap(grid.costs, grid.resolution, grid.origin_x, grid.origin_y, 0.0)))
    base_clock = {"k": 0}

    def baseline() -> bool:
        """Observe one scan with the costmap as last published; return whether it is a new publication."""
        k = base_clock["k"] = base_clock["k"] + 1
        scan, state, _ = converted[k % len(converted)]
        fresh = k % COSTMAP_EVERY == 0
        costmap = converted[(k - k % COSTMAP_EVERY) % len(converted)][2]
        suite.observe(0.05 * k, state, scan, plan, costmap)
        return fresh

    repeats = 300 if quick else 3000
    live_all, live_cm, live_rest = _timed(live, repeats)
    base_all, base_cm, _ = _timed(baseline, repeats)
    assert clock["rows"] >= repeats, "every scan must give a row"
    p50, p90 = _quantiles(live_all)
    b50, b90 = _quantiles(base_all)
    c50, _ = _quantiles(live_cm)
    bc50, _ = _quantiles(base_cm)
    rates = {"scan_hz": 20, "costmap_hz": 20 // COSTMAP_EVERY}
    return [result("live_scan_ms", p50, "ms", baseline="ObserverSuite.observe alone, same inputs and rates",
                   baseline_value=round(b50, 4), ratio=round(p50 / b50, 2), p90_ms=round(p90, 4),
                   baseline_p90_ms=round(b90, 4), mean_ms=round(float(np.mean(live_all)) * 1e3, 4),
                   holding_scans_ms=round(_quantiles(live_rest)[0], 4), budget_ms=2.0, **rates,
                   costmap=f"{CELLS}x{CELLS} @ {RESOLUTION} m", system="mros_qm", configurations=16,
                   switches=len([r for r in core.requests_sent if r.step == 0])),
            result("live_costmap_ms", c50, "ms", baseline="ObserverSuite.observe alone on a new publication",
                   baseline_value=round(bc50, 4), ratio=round(c50 / bc50, 2), **rates,
                   note="instants whose row is the first on a new costmap (densities computed)")]


def _timed(fn: Callable[[], bool], repeats: int, warmup: int = 50) -> tuple[list[float], list[float], list[float]]:
    """Return the wall seconds of ``repeats`` calls of ``fn`` after ``warmup``: all, those it flagged, the others."""
    for _ in range(warmup):
        fn()
    every, flagged, others = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        mark = fn()
        dt = time.perf_counter() - t0
        every.append(dt)
        (flagged if mark else others).append(dt)
    return every, flagged, others
