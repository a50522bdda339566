"""Live core per scan: record conversion + observers + MAPE-K loop, against the observer suite alone.

Each scan comes with its odometry and a 5 x 5 m local costmap at the paper's 0.01 m (500 x 500 cells,
nav_msgs/OccupancyGrid values), so the figure holds the costmap conversion of a costmap published with
every scan (an upper bound: costmap_2d publishes at 10 Hz, below the 20 Hz scans). The loop is mros_qm
over the paper's 16 configurations with per-configuration models (monitor every 0.1 s, reasoning every
1 s). The baseline is ``ObserverSuite.observe`` on the same inputs, as ``MissionRunner`` calls it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ctxnav.adapt import KnowledgeBase, MetacontrollerSettings, make_supervisor
from ctxnav.live import CostmapInput, LiveCore, OdometryInput, PlanInput, ScanInput, load_reconfiguration_map
from ctxnav.nav.configs import load_configurations
from ctxnav.nav.costmap import INSCRIBED, LETHAL, to_occupancy_grid_values
from ctxnav.observe import ObserverSuite
from ctxnav.sim.lidar import LidarSpec

STEP_NS = 50_000_000
T0 = 1_700_000_000_000_000_000
CELLS = 500
RESOLUTION = 0.01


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


def run(quick: bool = False) -> list[dict]:
    """Measure one scan through the live core against ``ObserverSuite.observe`` alone."""
    from harness import median_seconds, result

    steps = scenes()
    xs = np.linspace(0.0, 30.0, 601)
    plan_poses = np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])
    core = live_core()
    core.push(PlanInput(T0, plan_poses))
    clock = {"k": 0, "rows": 0}

    def live() -> None:
        k = clock["k"] = clock["k"] + 1
        s = steps[k % len(steps)]
        stamp = T0 + k * STEP_NS
        # the scan's own records; pushing them completes (observes) the previous scan
        out = core.push(ScanInput(stamp, s.scan.ranges, s.scan.angle_min_rad, s.scan.angle_increment_rad,
                                  s.scan.range_min_m, s.scan.range_max_m))
        core.push(OdometryInput(stamp, s.odom.x_m, s.odom.y_m, s.odom.yaw_rad, s.odom.v_mps, s.odom.w_radps))
        core.push(CostmapInput(stamp, s.costmap.data, CELLS, CELLS, RESOLUTION, s.costmap.origin_x_m,
                               s.costmap.origin_y_m))
        clock["rows"] += len(out.rows)

    suite = ObserverSuite()
    converted = [(st.scan.to_scan(), st.odom.to_state(), st.costmap.to_costmap()) for st in steps]
    plan = PlanInput(T0, plan_poses).to_plan()
    base_clock = {"k": 0}

    def baseline() -> None:
        k = base_clock["k"] = base_clock["k"] + 1
        scan, state, costmap = converted[k % len(converted)]
        suite.observe(0.05 * k, state, scan, plan, costmap)

    repeats = 300 if quick else 3000
    live_s = median_seconds(live, repeats=repeats, warmup=50)
    base_s = median_seconds(baseline, repeats=repeats, warmup=50)
    assert clock["rows"] >= repeats, "every scan must give a row"
    return [result("live_scan_ms", live_s * 1e3, "ms", baseline="ObserverSuite.observe alone",
                   baseline_value=round(base_s * 1e3, 4), ratio=round(live_s / base_s, 2), budget_ms=2.0,
                   costmap=f"{CELLS}x{CELLS} @ {RESOLUTION} m", system="mros_qm", configurations=16,
                   switches=len([r for r in core.requests_sent if r.step == 0]))]
