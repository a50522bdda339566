"""TEB planning-cycle benchmark: one cycle in a cluttered corridor (local costmap at 0.05 m and at 0.01 m, the Boxer
with the line footprint model), against a dense scipy optimisation and scipy's distance transforms."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage, optimize

from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.nav.teb import BandProblem, DistanceField, TEBParams, TEBPlanner, init_band, make_params, pack_band
from ctxnav.nav.teb_kernels import auto_resize
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose

from harness import median_seconds, result

# a 3 m corridor with shelves at y = ±1.5 and obstacles (x, y, radius) within 2 m of the robot; the plan
# runs through the first one
OBSTACLES = ((1.2, 0.1, 0.2), (1.9, -1.0, 0.25), (2.6, 0.9, 0.15), (-0.8, 0.9, 0.2), (0.4, -1.2, 0.15))
PAPER = {"max_vel_x": 0.8, "max_vel_theta": 1.0, "acc_lim_x": 1.0, "acc_lim_theta": 1.0,
         "min_obstacle_dist": 0.3, "inflation_dist": 0.3, "weight_obstacle": 50.0}  # teb_v1_a0_b0
# teb's default speeds (0.4 m/s) on an 8 m window with the 3 m lookahead: a band of 20-30 poses
LONG_BAND = {**PAPER, "max_vel_x": 0.4}


def corridor_costmap(size_m: float = 5.0, res: float = 0.05) -> Costmap2D:
    """Return the local costmap of the scene centred on the robot (lethal cells only; TEB ignores inflation)."""
    n = int(round(size_m / res))
    costmap = Costmap2D(np.zeros((n, n), dtype=np.uint8), res, -0.5 * size_m, -0.5 * size_m)
    cols, rows = np.meshgrid(np.arange(n), np.arange(n))
    wx, wy = costmap.cell_to_world(cols, rows)
    lethal = np.abs(wy) >= 1.5
    for x, y, r in OBSTACLES:
        lethal |= (wx - x) ** 2 + (wy - y) ** 2 <= r * r
    costmap.costs[lethal] = LETHAL
    return costmap


def scipy_optimize(planner: TEBPlanner, band, field: DistanceField, state: RobotState) -> float:
    """Run the same outer/inner loop with scipy's dense least_squares (analytic Jacobian); return the cost."""
    cfg = planner.config
    poses, dts = band.poses, band.dts
    cost = math.nan
    multiplier = 1.0
    for _ in range(cfg.no_outer_iterations):
        poses, dts = auto_resize(poses, dts, cfg.dt_ref, cfg.dt_hysteresis, cfg.min_samples, cfg.max_samples)
        problem = BandProblem(make_params(cfg, start_v=state.v, obstacle_multiplier=multiplier),
                              planner._footprint, field, np.zeros((0, 2)))
        x0 = pack_band(poses, dts)
        free = np.ones(x0.size, dtype=bool)
        free[:3] = free[-3:] = False

        def full(z: np.ndarray, x0: np.ndarray = x0, free: np.ndarray = free) -> np.ndarray:
            x = x0.copy()
            x[free] = z
            return x

        def fun(z: np.ndarray, problem: BandProblem = problem, full=full) -> np.ndarray:
            return problem.rows(full(z))[0]

        def jac(z: np.ndarray, problem: BandProblem = problem, full=full, free: np.ndarray = free) -> np.ndarray:
            return problem.rows(full(z))[1][:, free]

        sol = optimize.least_squares(fun, x0[free], jac=jac, method="trf", max_nfev=cfg.no_inner_iterations)
        x = full(sol.x)
        poses = np.column_stack([x[0::4], x[1::4], x[2::4]])
        dts = np.maximum(x[3::4], 0.01)
        cost = float(2.0 * sol.cost)
        multiplier *= cfg.weight_adapt_factor
    return cost


def scipy_signed_field(costmap: Costmap2D) -> np.ndarray:
    """Return the signed distance field of the lethal cells with scipy (the reference of the numba kernel)."""
    lethal = costmap.costs == LETHAL
    return (ndimage.distance_transform_edt(~lethal) - ndimage.distance_transform_edt(lethal)) * costmap.resolution


def cycle_seconds(config: dict, size_m: float, repeats: int, res: float = 0.05) -> tuple[float, int, TEBPlanner]:
    """Return the median cycle time, the band size and the planner after warm-started cycles."""
    costmap = corridor_costmap(size_m, res)
    plan = GlobalPlan(np.column_stack([np.linspace(0.0, 10.0, 201), np.zeros(201), np.zeros(201)]))
    state = RobotState(Pose(0.0, 0.0, 0.0), v=0.4)
    planner = TEBPlanner(TEBParams(**config))
    seconds = median_seconds(lambda: planner.compute_velocity(state, plan, costmap), repeats=repeats)
    return seconds, len(planner.band), planner


def run(quick: bool = False) -> list[dict]:
    """Return the median TEB cycle times and the optimiser's speed-up over a dense scipy optimisation."""
    repeats = 20 if quick else 200
    long_s, long_n, planner = cycle_seconds(LONG_BAND, 8.0, repeats)
    paper_s, paper_n, _ = cycle_seconds(PAPER, 5.0, repeats)
    fine_s, fine_n, _ = cycle_seconds(PAPER, 5.0, max(10, repeats // 4), res=0.01)
    costmap = corridor_costmap(8.0)
    field = DistanceField.from_costmap(costmap)
    state = RobotState(Pose(0.0, 0.0, 0.0), v=0.4)
    plan_xy = np.column_stack([np.linspace(0.05, 2.95, 59), np.zeros(59)])
    start = init_band(state.pose.as_array(), plan_xy, np.array([3.0, 0.0, 0.0]), planner.config)
    paper_map = corridor_costmap(5.0)
    # every row (.values): a cycle's lazy field computes only the rows it reads
    field_s = median_seconds(lambda: DistanceField.from_costmap(paper_map).values, repeats=repeats)
    field_base_s = median_seconds(lambda: scipy_signed_field(paper_map), repeats=repeats)
    fine_map = corridor_costmap(5.0, 0.01)
    fine_field_s = median_seconds(lambda: DistanceField.from_costmap(fine_map).values,
                                  repeats=max(10, repeats // 4))
    fine_field_base_s = median_seconds(lambda: scipy_signed_field(fine_map), repeats=max(10, repeats // 4))
    ours_s = median_seconds(lambda: planner._optimize(start, state, field, np.zeros((0, 2)), goal_acc=False),
                            repeats=repeats)
    base_s = median_seconds(lambda: scipy_optimize(planner, start, field, state), repeats=max(5, repeats // 20),
                            warmup=1)
    return [
        result("teb_cycle_ms", 1e3 * long_s, "ms", band_poses=long_n, obstacles=len(OBSTACLES), window_m=8.0,
               note="full cycle: distance field, warm start (4 outer passes x 5 LM from weight_obstacle, as teb), "
                    "feasibility; max_vel_x 0.4"),
        result("teb_cycle_paper_ms", 1e3 * paper_s, "ms", band_poses=paper_n, window_m=5.0, resolution_m=0.05,
               note="teb_v1_a0_b0 on the 5 m local costmap at 0.05 m (100 x 100)"),
        result("teb_cycle_paper_fine_ms", 1e3 * fine_s, "ms", band_poses=fine_n, window_m=5.0, resolution_m=0.01,
               note="teb_v1_a0_b0 on the 5 m local costmap at 0.01 m (500 x 500)"),
        result("teb_distance_field_ms", 1e3 * field_s, "ms", cells=paper_map.costs.size, resolution_m=0.05,
               baseline="scipy.ndimage distance_transform_edt outside and inside",
               baseline_ms=round(1e3 * field_base_s, 3), speedup=round(field_base_s / field_s, 1),
               note="every row; a cycle computes only the rows it samples"),
        result("teb_distance_field_fine_ms", 1e3 * fine_field_s, "ms", cells=fine_map.costs.size, resolution_m=0.01,
               baseline="scipy.ndimage distance_transform_edt outside and inside",
               baseline_ms=round(1e3 * fine_field_base_s, 3), speedup=round(fine_field_base_s / fine_field_s, 1),
               note="every row; a cycle computes only the rows it samples"),
        result("teb_optimize_ms", 1e3 * ours_s, "ms", band_poses=len(start),
               baseline="scipy least_squares trf, dense analytic Jacobian, same 4x5 loop",
               baseline_ms=round(1e3 * base_s, 3), speedup=round(base_s / ours_s, 1)),
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
