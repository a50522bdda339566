"""The compiled DWA cycle picks the plain-Python ROS oracle's sample on random costmaps (0.01 m and 0.05 m)."""

from __future__ import annotations

import math

import numpy as np
from benchmarks.bench_dwa import cluttered_scene, inflate
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.nav.configs import load_configurations, planner_config
from ctxnav.nav.costmap import NO_INFORMATION, Costmap2D
from ctxnav.nav.dwa import DWAPlanner
from ctxnav.nav.dwa.critics import OscillationFlags
from ctxnav.nav.dwa.scorer import CODE_OK
from tests.reference.dwa_reference import reference_cycle

NAMES = [f"dwa_v{v}_a{a}_b{b}" for v in (1, 2) for a in (0, 1) for b in (0, 1)]


def random_scene(seed: int, res: float, size_m: float):
    """Return (costmap, plan (N, 2), x, y, yaw, v, w): blobs and boxes, inflation, unknown patches, a curved plan."""
    rng = np.random.default_rng(seed)
    n = int(round(size_m / res))
    ox, oy = rng.uniform(-0.5, 0.5, 2) - 0.5 * size_m
    xs = ox + (np.arange(n) + 0.5) * res
    ys = oy + (np.arange(n) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    x, y = float(ox + 0.5 * size_m + rng.uniform(-0.2, 0.2)), float(oy + 0.5 * size_m + rng.uniform(-0.2, 0.2))
    lethal = np.zeros((n, n), dtype=bool)
    for _ in range(int(rng.integers(0, 7))):
        cx, cy = rng.uniform(ox, ox + size_m), rng.uniform(oy, oy + size_m)
        if math.hypot(cx - x, cy - y) < 0.4:
            continue
        r = rng.uniform(0.03, 0.3)
        if rng.random() < 0.5:
            lethal |= (gx - cx) ** 2 + (gy - cy) ** 2 <= r * r
        else:
            lethal |= (np.abs(gx - cx) <= r) & (np.abs(gy - cy) <= rng.uniform(0.03, 0.3))
    costs = inflate(lethal, res, 0.22, float(rng.choice([0.2, 0.4])))
    if rng.random() < 0.3:
        c0, r0 = rng.integers(0, n, 2)
        costs[r0:r0 + n // 6, c0:c0 + n // 6] = NO_INFORMATION
    heading = rng.uniform(-math.pi, math.pi)
    bend = rng.uniform(-0.6, 0.6)
    s = np.arange(0.0, 6.0, 0.05)
    th = heading + bend * s / 3.0
    px = x + rng.uniform(-0.15, 0.15) + np.cumsum(np.cos(th) * 0.05) - 0.05
    py = y + rng.uniform(-0.15, 0.15) + np.cumsum(np.sin(th) * 0.05) - 0.05
    yaw = heading + rng.uniform(-1.0, 1.0)
    return (Costmap2D(costs, res, ox, oy), np.column_stack([px, py]), x, y, float(yaw),
            float(rng.uniform(-0.3, 0.8)), float(rng.uniform(-0.6, 0.6)))


def assert_same_choice(planner: DWAPlanner, costmap: Costmap2D, plan: np.ndarray, x: float, y: float, yaw: float,
                       v: float, w: float, flags: OscillationFlags) -> None:
    """Assert that the kernel and the oracle agree on validity, the chosen (v, ω) and its total cost."""
    code, kv, kw, cost, _ = planner._run(costmap, np.ascontiguousarray(plan), x, y, yaw, v, w, planner._gp, flags)
    ref = reference_cycle(costmap.costs, costmap.resolution, costmap.origin_x, costmap.origin_y, plan, x, y, yaw, v, w,
                          planner.config, planner.footprint, tuple(flags))
    assert (code == CODE_OK) == ref.ok
    if ref.ok:
        assert (kv, kw, cost) == (ref.v, ref.w, ref.cost)


scene_params = st.fixed_dictionaries({
    "seed": st.integers(0, 10**6),
    "name": st.sampled_from(NAMES),
    "occdist_scale": st.sampled_from([0.01, 0.01, 0.0, 0.5]),
    "twirling_scale": st.sampled_from([0.0, 0.0, 0.1]),
    "forward_point_distance": st.sampled_from([0.325, 0.325, 0.0]),
    "apply_footprint_scaling": st.booleans(),
    "flags": st.tuples(st.booleans(), st.booleans(), st.booleans(), st.booleans()).map(
        lambda f: OscillationFlags(*(b and i % 2 == 0 for i, b in enumerate(f)))),
})


def _check(params: dict, res: float, size_m: float) -> None:
    cfg = planner_config(load_configurations()[params["name"]]).model_copy(update={
        k: params[k] for k in ("occdist_scale", "twirling_scale", "forward_point_distance", "apply_footprint_scaling")})
    planner = DWAPlanner(cfg)
    costmap, plan, x, y, yaw, v, w = random_scene(params["seed"], res, size_m)
    assert_same_choice(planner, costmap, plan, x, y, yaw, v, w, params["flags"])


@settings(max_examples=60, deadline=None, derandomize=True)
@given(scene_params)
def test_kernel_picks_the_oracles_sample_at_5cm(params):
    _check(params, 0.05, 5.0)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(scene_params)
def test_kernel_picks_the_oracles_sample_at_1cm(params):
    _check(params, 0.01, 2.5)


def test_kernel_picks_the_oracles_sample_on_cluttered_corridors():
    planner = DWAPlanner(planner_config(load_configurations()["dwa_v1_a1_b0"]))
    for res, seeds in ((0.05, range(8)), (0.01, range(2))):
        for seed in seeds:
            scene = cluttered_scene(seed, res=res)
            planner.set_plan(scene.plan)
            st_ = scene.state
            local = planner._local_plan(st_.pose.x, st_.pose.y, scene.costmap)
            assert_same_choice(planner, scene.costmap, local, st_.pose.x, st_.pose.y, st_.pose.yaw, st_.v, st_.w,
                               OscillationFlags(False, False, False, False))


@settings(max_examples=10, deadline=None, derandomize=True)
@given(st.integers(0, 10**6), st.sampled_from(NAMES))
def test_kernel_picks_the_oracles_sample_with_20x20_samples(seed, name):
    cfg = planner_config(load_configurations()[name]).model_copy(update={"vx_samples": 20, "vth_samples": 20})
    costmap, plan, x, y, yaw, v, w = random_scene(seed, 0.05, 5.0)
    assert_same_choice(DWAPlanner(cfg), costmap, plan, x, y, yaw, v, w, OscillationFlags(False, False, False, False))


def beside_a_shelf(seed: int, res: float, gap: float) -> tuple:
    """Return (costmap, plan, x, y, yaw, v, w): the robot along a shelf face ``gap`` m from its side (can touch it)."""
    rng = np.random.default_rng(seed)
    size_m = 2.5
    n = int(round(size_m / res))
    ox, oy = -0.5 * size_m, -0.5 * size_m
    ys = oy + (np.arange(n) + 0.5) * res
    lethal = np.zeros((n, n), dtype=bool)
    lethal[ys >= 0.285 + gap, :] = True             # the shelf face above the robot's left side
    costs = inflate(lethal, res, 0.22, 0.2 if rng.random() < 0.5 else 0.4)
    yaw = float(rng.uniform(-0.15, 0.15))
    xs = np.arange(-0.2, 3.0, 0.05)
    plan = np.column_stack([xs, np.full_like(xs, float(rng.uniform(-0.3, 0.1)))])
    return (Costmap2D(costs, res, ox, oy), plan, 0.0, 0.0, yaw, float(rng.uniform(0.0, 0.8)),
            float(rng.uniform(-0.5, 0.5)))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), name=st.sampled_from(NAMES), gap=st.floats(-0.02, 0.3),
       apply_footprint_scaling=st.booleans(), res=st.sampled_from([0.05, 0.02]))
def test_kernel_picks_the_oracles_sample_beside_a_shelf(seed, name, gap, apply_footprint_scaling, res):
    # the start pose's footprint in the inscribed band or on the shelf: the kernel bounds (or rejects) every
    # unscaled sample by it
    cfg = planner_config(load_configurations()[name]).model_copy(
        update={"apply_footprint_scaling": apply_footprint_scaling})
    costmap, plan, x, y, yaw, v, w = beside_a_shelf(seed, res, gap)
    assert_same_choice(DWAPlanner(cfg), costmap, plan, x, y, yaw, v, w, OscillationFlags(False, False, False, False))
