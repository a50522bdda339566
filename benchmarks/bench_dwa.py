"""DWA cycle time on cluttered 5 × 5 m local costmaps at 0.01 m and 0.05 m, against the plain-Python ROS oracle.

The baseline is ``tests/reference/dwa_reference.reference_cycle`` (full BFS maps, every sample scored in
ROS's order), measured in the same run on the same scenes; the tests check that both pick the same sample.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from ctxnav.nav.costmap import INSCRIBED, LETHAL, Costmap2D
from ctxnav.nav.dwa import DWAParams, DWAPlanner
from ctxnav.nav.planner import GlobalPlan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose


class Scene(NamedTuple):
    """A local costmap around the robot, the whole-route plan and the robot state."""

    costmap: Costmap2D
    plan: GlobalPlan
    state: RobotState


def inflate(lethal: np.ndarray, res: float, inscribed_radius: float, inflation_radius: float,
            cost_scaling_factor: float = 10.0) -> np.ndarray:
    """Return costmap_2d inflation costs (uint8) around a boolean lethal mask."""
    d = ndimage.distance_transform_edt(~lethal) * res
    costs = np.where(d <= inflation_radius, 252.0 * np.exp(-cost_scaling_factor * (d - inscribed_radius)), 0.0)
    costs = np.minimum(costs, 252.0).astype(np.uint8)
    costs[d <= inscribed_radius] = INSCRIBED
    costs[lethal] = LETHAL
    return costs


def cluttered_scene(seed: int, *, size_m: float = 5.0, res: float = 0.05, corridor_width_m: float = 3.0,
                    crates: int = 7, inflation_radius: float = 0.2) -> Scene:
    """Return a corridor window with shelves, crates (0.3–0.6 m) off a gently curving plan, robot on the plan."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * math.pi)
    rx = float(rng.uniform(-0.5, 0.5))

    def plan_y(x: np.ndarray) -> np.ndarray:
        return 0.35 * np.sin(0.7 * x + phase)

    ry = float(plan_y(np.array([rx]))[0]) + float(rng.uniform(-0.05, 0.05))
    n = int(round(size_m / res))
    ox = math.floor((rx - 0.5 * size_m) / res) * res
    oy = math.floor((ry - 0.5 * size_m) / res) * res
    xs = ox + (np.arange(n) + 0.5) * res
    ys = oy + (np.arange(n) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    lethal = np.abs(gy) >= 0.5 * corridor_width_m
    placed = 0
    for _ in range(200):
        if placed == crates:
            break
        cx = rx + rng.uniform(-2.5, 2.5)
        cy = rng.uniform(-0.5 * corridor_width_m + 0.3, 0.5 * corridor_width_m - 0.3)
        size = rng.uniform(0.3, 0.6)
        if abs(cy - plan_y(np.array([cx]))[0]) < 0.5 * size + 0.45 or math.hypot(cx - rx, cy - ry) < 0.9:
            continue
        if placed % 2 == 0:
            lethal |= (gx - cx) ** 2 + (gy - cy) ** 2 <= (0.5 * size) ** 2
        else:
            lethal |= (np.abs(gx - cx) <= 0.5 * size) & (np.abs(gy - cy) <= 0.5 * size)
        placed += 1
    costs = inflate(lethal, res, 0.2, inflation_radius)
    px = np.arange(-10.0, 15.0, 0.05)
    py = plan_y(px)
    yaw = np.arctan2(np.gradient(py), np.gradient(px))
    plan = GlobalPlan(np.column_stack([px, py, yaw]))
    heading = float(np.arctan(0.35 * 0.7 * math.cos(0.7 * rx + phase))) + float(rng.uniform(-0.2, 0.2))
    state = RobotState(Pose(rx, ry, heading), v=float(rng.uniform(0.3, 0.75)), w=float(rng.uniform(-0.3, 0.3)))
    return Scene(Costmap2D(costs, res, ox, oy), plan, state)


# ---------------------------------------------------------------------------------------------------------


def _reference():
    """Return the oracle's cycle function (tests/reference is importable from the repository root)."""
    root = str(Path(__file__).resolve().parent.parent)
    if root not in sys.path:
        sys.path.insert(0, root)
    from tests.reference.dwa_reference import reference_cycle

    return reference_cycle


def _cycle_ms(planner: DWAPlanner, scenes: list[Scene], repeats: int) -> float:
    """Return the median planner cycle time in ms over the scenes, each cycle on a fresh plan."""
    from harness import median_seconds

    counter = iter(range(10**9))

    def one() -> None:
        scene = scenes[next(counter) % len(scenes)]
        planner.set_plan(scene.plan)
        planner.compute_velocity(scene.state, scene.plan, scene.costmap)

    return 1e3 * median_seconds(one, repeats=repeats, warmup=len(scenes))


def _reference_ms(planner: DWAPlanner, scenes: list[Scene], repeats: int) -> float:
    """Return the median oracle cycle time in ms (plan transform and prune as the planner, then the oracle)."""
    from harness import median_seconds

    reference_cycle = _reference()
    counter = iter(range(10**9))

    def one() -> None:
        scene = scenes[next(counter) % len(scenes)]
        planner.set_plan(scene.plan)
        st = scene.state
        cm = scene.costmap
        local = planner._local_plan(st.pose.x, st.pose.y, cm)
        reference_cycle(cm.costs, cm.resolution, cm.origin_x, cm.origin_y, local, st.pose.x, st.pose.y,
                        st.pose.yaw, st.v, st.w, planner.config, planner.footprint)

    return 1e3 * median_seconds(one, repeats=repeats, warmup=0)


def replication_config(vx_samples: int, vth_samples: int) -> DWAParams:
    """Return the replication's DWA parameters (dwa_v1_a1: 0.8 m/s, sim_time 1.7 s) with the given sample counts."""
    return DWAParams(max_vel_x=0.8, min_vel_x=-1.0, max_vel_trans=1.0, min_vel_trans=0.0, max_vel_theta=1.0,
                     acc_lim_x=1.0, acc_lim_theta=1.0, sim_time=1.7, path_distance_bias=32.0,
                     goal_distance_bias=24.0, vx_samples=vx_samples, vth_samples=vth_samples)


def run(quick: bool = False) -> list[dict]:
    """Measure DWA cycles (5 × 10 and 20 × 20 samples, sim_time 1.7 s) at 0.01 m and 0.05 m against the oracle."""
    from harness import result

    figures = []
    for res, suffix in ((0.01, ""), (0.05, "_at_0.05m")):
        scenes = [cluttered_scene(seed, res=res) for seed in range(16)]
        for vx, vth in ((5, 10), (20, 20)):
            planner = DWAPlanner(replication_config(vx, vth))
            fast = _cycle_ms(planner, scenes, 200 if quick else 2000)
            slow_repeats = (1 if quick else 3) if res < 0.05 else (2 if quick else 8)
            base = _reference_ms(planner, scenes, slow_repeats)
            figures.append(result(f"dwa_cycle_{vx}x{vth}_ms{suffix}", fast, "ms",
                                  baseline="plain-Python ROS oracle (tests/reference)", baseline_value=round(base, 3),
                                  ratio=round(base / fast, 1), scenes=len(scenes), samples=f"{vx}x{vth}",
                                  sim_time_s=1.7, costmap=f"5x5 m @ {res} m"))
    return figures
