"""Speed of the costmaps and the global planner against a numpy/scipy full-recompute reference.

Figures: ``local_costmap_update_us`` (5 × 5 m rolling window at the paper's 0.01 m with the store map
as static layer, 720 beams) and ``local_costmap_update_005_us`` (the same at 0.05 m),
``global_costmap_update_us`` (store map, scan-bounded update), ``global_plan_ms`` (A* on the store
from (0, 0) to (21, 0)). Each carries the median of a same-run baseline and the speed-up. The local
baseline is the full-grid update costmap_2d does every cycle: every beam traced cell by cell, the whole
window inflated (scipy's exact distance transform).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from ctxnav.nav.costmap import (
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    Costmap2D,
    GlobalCostmap,
    LayeredCostmap,
    LocalCostmap,
    LocalCostmapSettings,
    ObstacleLayer,
    StaticLayer,
    costmap_footprint,
    inflation_cost,
)
from ctxnav.nav.global_planner import GlobalPlanner, GlobalPlannerSettings
from ctxnav.sim.lidar import Lidar, Scan, StaticRayGrid, pack_obstacles
from ctxnav.world.geometry import Pose
from ctxnav.world.scenario import Obstacle
from ctxnav.world.store import build_store_map

from harness import median_seconds, result

_OBSTACLES = (Obstacle("cylinder", 5.5, 0.9, 0.5), Obstacle("box", 7.0, -0.8, 0.45, 0.4),
              Obstacle("cylinder", 8.5, 0.4, 0.35), Obstacle("box", 14.0, 0.6, 0.5, 0.2),
              Obstacle("cylinder", 16.0, -0.5, 0.4), Obstacle("box", 17.5, 0.3, 0.3, 1.0))


def reference_inflation(lethal: np.ndarray, resolution: float, inflation_radius_m: float,
                        inscribed_radius_m: float, cost_scaling_factor: float) -> np.ndarray:
    """Return costmap_2d inflation costs of a lethal mask by a full Euclidean distance transform."""
    if not lethal.any():
        return np.zeros(lethal.shape, dtype=np.uint8)
    dist = ndimage.distance_transform_edt(~lethal) * resolution
    table_d = np.unique(dist[dist <= inflation_radius_m + 1e-9])
    table_c = np.array([inflation_cost(float(d), inscribed_radius_m, cost_scaling_factor) for d in table_d],
                       dtype=np.uint8)
    out = np.zeros(lethal.shape, dtype=np.uint8)
    near = dist <= inflation_radius_m + 1e-9
    out[near] = table_c[np.searchsorted(table_d, dist[near])]
    return out


class _ReferenceCostmap:
    """The baseline: the same static and obstacle layers, then inflation of the whole grid with scipy."""

    def __init__(self, layered: LayeredCostmap, inflation_radius_m: float, *, rolling: LocalCostmap | None = None
                 ) -> None:
        self.layered = layered
        self.rolling = rolling
        self.inflation_radius_m = inflation_radius_m
        self.inscribed_m = costmap_footprint(None, 0.01).inscribed_radius_m
        if rolling is not None and rolling.obstacle_layer is not None:
            rolling.obstacle_layer.reference = True  # costmap_2d's cell-by-cell raytrace

    def update(self, pose: Pose, scan: Scan) -> np.ndarray:
        """Sense the scan and recompute every cell."""
        if self.rolling is not None:
            self.rolling._layered.request_full_update()
        master = self.rolling.update(pose, scan) if self.rolling is not None else self.layered.master
        if self.rolling is None:
            self.layered.update(pose, scan)
        lethal = master.costs == LETHAL
        inflated = reference_inflation(lethal, master.resolution, self.inflation_radius_m, self.inscribed_m, 10.0)
        unknown = master.costs == NO_INFORMATION
        inflated[unknown & (inflated < INSCRIBED)] = NO_INFORMATION
        return inflated


def _drive(quick: bool) -> tuple[list[Pose], list[Scan]]:
    """Return poses along the store's main aisle and the scans seen from them."""
    grid_map = build_store_map()
    lidar = Lidar(StaticRayGrid.from_map(grid_map))
    packed = pack_obstacles(list(_OBSTACLES))
    n = 80 if quick else 400
    poses = [Pose(0.5 + 20.0 * i / n, 0.25 * math.sin(i / 15.0), 0.1 * math.sin(i / 9.0)) for i in range(n)]
    return poses, [lidar.scan(p.x, p.y, p.yaw, packed) for p in poses]


def _per_step(update: Callable[[Pose, Scan], object], poses: list[Pose], scans: list[Scan], *, repeats: int) -> float:
    """Return the median over repeats of the mean seconds per update along the drive."""
    state = {"i": 0}

    def one() -> None:
        i = state["i"]
        update(poses[i], scans[i])
        state["i"] = (i + 1) % len(poses)

    # one drive per sample keeps the moving window realistic; the median is over single updates
    return median_seconds(one, repeats=repeats * len(poses), warmup=len(poses))


def run(quick: bool = False) -> list[dict]:
    """Measure the three figures and their baselines."""
    poses, scans = _drive(quick)
    repeats = 1 if quick else 3
    grid_map = build_store_map()
    local_figures = []
    for res, name in ((0.01, "local_costmap_update_us"), (0.05, "local_costmap_update_005_us")):
        local = LocalCostmap(LocalCostmapSettings(resolution=res, use_static_layer=True), static_map=grid_map)
        local_s = _per_step(local.update, poses, scans, repeats=repeats)
        no_inflation = LocalCostmap(LocalCostmapSettings(resolution=res, use_static_layer=True,
                                                       use_inflation_layer=False), static_map=grid_map)
        ref_local = _ReferenceCostmap(no_inflation._layered, 0.2, rolling=no_inflation)
        ref_poses, ref_scans = (poses[::4], scans[::4]) if res < 0.05 else (poses, scans)
        ref_local_s = _per_step(ref_local.update, ref_poses, ref_scans, repeats=1)
        local_figures.append(result(
            name, local_s * 1e6, "us", baseline_us=round(ref_local_s * 1e6, 3),
            baseline="full-grid update: every beam traced cell by cell + scipy distance_transform_edt of the window",
            speedup=round(ref_local_s / local_s, 2), window_m=5.0, resolution_m=res, beams=720))

    glob = GlobalCostmap(grid_map)
    global_s = _per_step(glob.update, poses, scans, repeats=repeats)
    static = StaticLayer(grid_map)
    master = Costmap2D(np.zeros(static.costs.shape, dtype=np.uint8), static.resolution, static.origin_x,
                       static.origin_y)
    ref_global = _ReferenceCostmap(LayeredCostmap(master, [static, ObstacleLayer()]), 0.4)
    ref_poses, ref_scans = poses[:: max(1, len(poses) // 20)], scans[:: max(1, len(scans) // 20)]
    ref_global_s = _per_step(ref_global.update, ref_poses, ref_scans, repeats=1)

    planner = GlobalPlanner()
    start, goal = Pose(0.0, 0.0, 0.0), Pose(21.0, 0.0, 0.0)
    costmap = GlobalCostmap(grid_map).costmap
    plan_s = median_seconds(lambda: planner.plan(start, goal, costmap), repeats=5 if quick else 20)
    dijkstra = GlobalPlanner(GlobalPlannerSettings(use_dijkstra=True))
    dijkstra_s = median_seconds(lambda: dijkstra.plan(start, goal, costmap), repeats=3 if quick else 5, warmup=1)

    return [
        *local_figures,
        result("global_costmap_update_us", global_s * 1e6, "us", baseline_us=round(ref_global_s * 1e6, 3),
               baseline="same obstacle layer + scipy distance_transform_edt of the whole map",
               speedup=round(ref_global_s / global_s, 2), cells=int(costmap.costs.size)),
        result("global_plan_ms", plan_s * 1e3, "ms", baseline_ms=round(dijkstra_s * 1e3, 3),
               baseline="Dijkstra (same kernel, no heuristic)", speedup=round(dijkstra_s / plan_s, 2),
               start=[0.0, 0.0], goal=[21.0, 0.0]),
    ]


if __name__ == "__main__":
    for row in run(quick=False):
        print(row)
