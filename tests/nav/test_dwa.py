"""DWA (dwa_local_planner 1.16.7): config, window and samples, rollouts, critics, rejection, goal handling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from ctxnav.nav.configs import load_configurations, planner_config
from ctxnav.nav.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap2D
from ctxnav.nav.dwa import DWAParams, DWAPlanner
from ctxnav.nav.dwa.critics import (
    SEARCH_STATE,
    UNSET,
    CriticParams,
    _blocked,
    _monotone_path,
    clear_map,
    exact_value,
    exact_value_reach,
    footprint_cost,
    footprint_scale,
    line_cost,
    line_cost_flat,
    map_value,
    monotone_reach,
    new_map,
    new_search,
    outline_cost,
    outline_cost_flat,
    search_floor,
    search_value,
    settle,
    start_search,
    vertex_cost,
    vertex_cost_at,
)
from ctxnav.nav.dwa.generator import (
    dynamic_window,
    rollout,
    rollout_steps,
    sample_passes_filters,
    samples,
    velocity_samples,
)
from ctxnav.nav.dwa.planner import _transformed_span
from ctxnav.nav.dwa.scorer import (
    CODE_ALL_REJECTED,
    CODE_OK,
    _manhattan_min,
    _manhattan_min_sorted,
    _outline_point,
    _wave_floor,
    heading_tables,
)
from ctxnav.nav.planner import GlobalPlan, LocalPlanner, PlannerStatus
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose
from ctxnav.world.robot import default_robot
from tests.reference.dwa_reference import bfs_map, line_cells


def replication(name: str = "dwa_v1_a1_b0", **changes) -> DWAParams:
    """Return a packaged DWA configuration's typed config, with changes."""
    cfg = planner_config(load_configurations()[name])
    return cfg.model_copy(update=changes) if changes else cfg


def free_costmap(res: float = 0.01, size_m: float = 5.0, cx: float = 0.0, cy: float = 0.0) -> Costmap2D:
    """Return an all-free costmap centred on (cx, cy)."""
    n = int(round(size_m / res))
    return Costmap2D(np.zeros((n, n), dtype=np.uint8), res, cx - 0.5 * n * res, cy - 0.5 * n * res)


def straight_plan(y: float = 0.005, x0: float = -1.0, x1: float = 30.0) -> GlobalPlan:
    """Return a plan along +x at height y, 5 cm spacing."""
    xs = np.arange(x0, x1 + 1e-9, 0.05)
    return GlobalPlan(np.column_stack([xs, np.full_like(xs, y), np.zeros_like(xs)]))


def kernel(planner: DWAPlanner, costmap: Costmap2D, plan: GlobalPlan, state: RobotState):
    """Run one cycle kernel on the planner's transformed plan; return (code, v, w, cost, diag)."""
    planner.set_plan(plan)
    local = planner._local_plan(state.pose.x, state.pose.y, costmap)
    return planner._run(costmap, local, state.pose.x, state.pose.y, state.pose.yaw, state.v, state.w,
                        planner._gp, planner._flags())


# --- configuration


def test_config_defaults_are_dwaplanner_cfg():
    cfg = DWAParams()
    assert (cfg.sim_time, cfg.sim_granularity, cfg.angular_sim_granularity) == (1.7, 0.025, 0.1)
    assert (cfg.path_distance_bias, cfg.goal_distance_bias, cfg.occdist_scale, cfg.twirling_scale) == (32, 24, 0.01, 0)
    assert (cfg.vx_samples, cfg.vth_samples) == (3, 20)
    assert (cfg.max_vel_trans, cfg.min_vel_trans, cfg.max_vel_x, cfg.min_vel_x) == (0.55, 0.1, 0.55, 0.0)
    assert (cfg.max_vel_theta, cfg.min_vel_theta, cfg.acc_lim_x, cfg.acc_lim_theta) == (1.0, 0.4, 2.5, 3.2)
    assert (cfg.scaling_speed, cfg.max_scaling_factor, cfg.forward_point_distance) == (0.25, 0.2, 0.325)
    assert (cfg.oscillation_reset_dist, cfg.oscillation_reset_angle) == (0.05, 0.2)
    assert not cfg.apply_footprint_scaling and not cfg.prune_plan


def test_packaged_dwa_configurations_are_the_replications():
    configs = load_configurations()
    for v, vx in ((1, 0.8), (2, 0.6)):
        for a, sim_time in ((0, 1.0), (1, 1.7)):
            for b, scaling_speed in ((0, 1.0), (1, 0.25)):
                cfg = planner_config(configs[f"dwa_v{v}_a{a}_b{b}"])
                assert (cfg.max_vel_x, cfg.sim_time, cfg.scaling_speed) == (vx, sim_time, scaling_speed)
                assert (cfg.path_distance_bias, cfg.goal_distance_bias) == (32.0, 24.0)
                assert (cfg.vx_samples, cfg.vth_samples, cfg.min_vel_trans, cfg.min_vel_x) == (5, 10, 0.0, -1.0)
                assert (cfg.max_vel_trans, cfg.acc_lim_x, cfg.acc_lim_theta, cfg.max_vel_theta) == (1, 1, 1, 1)
                rest = {k: val for k, val in cfg.model_dump().items() if k not in configs[f"dwa_v{v}_a{a}_b{b}"].params}
                assert rest == {k: val for k, val in DWAParams().model_dump().items() if k in rest}


@pytest.mark.parametrize(("fields", "match"), [
    ({"vx_samples": 0}, r"vx_samples\n.*greater than or equal to 1"),
    ({"acc_lim_x": 25.0}, r"acc_lim_x\n.*less than or equal to 20"),
    ({"occdist_scale": -0.1}, r"occdist_scale\n.*greater than or equal to 0"),
    ({"sim_time": 0.0}, r"sim_time\n.*greater than 0"),
    ({"sim_granularity": float("nan")}, r"sim_granularity\n.*finite"),
    ({"use_dwa": False}, r"use_dwa: false"),
    ({"contact_margin": 0.05}, r"contact_margin\n.*Extra inputs are not permitted"),
    ({"clearance_scale": 1.5}, r"clearance_scale\n.*Extra inputs are not permitted"),
])
def test_config_rejects_what_ros_rejects_and_removed_rules(fields, match):
    with pytest.raises(ValidationError, match=match):
        DWAParams(**fields)


def test_planner_satisfies_the_protocol_and_uses_the_padded_robot_polygon():
    planner = DWAPlanner(replication())
    assert isinstance(planner, LocalPlanner)
    np.testing.assert_allclose(planner.footprint, [[-0.23, -0.285], [-0.23, 0.285], [0.535, 0.285], [0.535, -0.285]])
    unpadded = DWAPlanner(replication(), default_robot(), footprint_padding=0.0)
    np.testing.assert_allclose(np.abs(unpadded.footprint).max(axis=0), [0.525, 0.275])


# --- generator (hand-computed)


def test_dynamic_window_is_v_plus_minus_acc_times_period_clipped():
    gp = replication().generator_params()
    assert dynamic_window(0.5, 0.0, gp) == pytest.approx((0.45, 0.55, -0.05, 0.05))
    assert dynamic_window(0.0, 0.0, gp) == pytest.approx((-0.05, 0.05, -0.05, 0.05))      # min_vel_x -1
    assert dynamic_window(0.78, 0.98, gp) == pytest.approx((0.73, 0.8, 0.93, 1.0))        # clipped to the limits


def test_samples_evenly_spaced_with_both_ends_and_zero():
    np.testing.assert_allclose(velocity_samples(0.45, 0.55, 5), [0.45, 0.475, 0.5, 0.525, 0.55])
    w = velocity_samples(-0.05, 0.05, 10)
    assert len(w) == 11 and w[0] == -0.05 and w[-1] == 0.05 and 0.0 in w           # 0 inserted
    np.testing.assert_allclose(velocity_samples(0.3, 0.3, 5), [0.3])
    np.testing.assert_allclose(velocity_samples(0.0, 0.2, 1), [0.0, 0.2])           # at least both ends
    sv, sw = samples(0.5, 0.0, replication().generator_params())
    assert len(sv) == 5 * 11
    assert sv[0] == sv[10] == 0.45 and sw[0] == -0.05 and sw[10] == 0.05 and sv[11] == pytest.approx(0.475)


@pytest.mark.parametrize(("v", "w", "sim_time", "steps"), [
    (0.8, 0.0, 1.7, 55),     # ceil(0.8·1.7/0.025) = ceil(54.4)
    (0.8, 0.0, 1.0, 32),     # 0.8/0.025
    (0.0, 1.0, 1.7, 17),     # 1.7/0.1
    (0.45, 0.05, 1.7, 31),   # ceil(max(30.6, 0.85))
    (-0.3, 0.5, 1.0, 12),    # 0.3/0.025
    (0.0, 0.0, 1.7, 0),
])
def test_rollout_steps(v, w, sim_time, steps):
    gp = replication(sim_time=sim_time).generator_params()
    assert rollout_steps(v, w, gp) == steps
    pts = rollout(1.0, 2.0, 0.3, v, w, gp)
    assert pts.shape == (steps, 3)
    if steps:
        np.testing.assert_allclose(pts[0], [1.0, 2.0, 0.3])
        dt = sim_time / steps
        np.testing.assert_allclose(pts[1], [1.0 + v * math.cos(0.3) * dt, 2.0 + v * math.sin(0.3) * dt, 0.3 + w * dt])


def test_slow_sample_filter_never_fires_with_min_vel_trans_zero():
    ros0 = replication().generator_params()
    assert sample_passes_filters(0.0, 0.01, ros0)
    assert sample_passes_filters(0.01, 0.0, ros0)
    assert not sample_passes_filters(0.0, 0.0, ros0)                      # no step to take
    slow = replication(min_vel_trans=0.1).generator_params()
    assert not sample_passes_filters(0.05, 0.3, slow)                     # below both minimums
    assert sample_passes_filters(0.05, 0.5, slow) and sample_passes_filters(0.2, 0.0, slow)
    assert not sample_passes_filters(-1.0, 0.0, replication(max_vel_trans=0.55).generator_params())


# --- critics


def test_critic_scalings_are_resolution_times_bias():
    cp = replication().critic_params(0.01)
    assert cp.pdist == pytest.approx(0.01 * 32) and cp.gdist == pytest.approx(0.01 * 24)
    cp5 = replication().critic_params(0.05)
    assert cp5.pdist == pytest.approx(1.6) and cp5.gdist == pytest.approx(1.2)
    assert cp.occdist_scale == 0.01 and cp.twirling_scale == 0.0


@pytest.mark.parametrize(("v", "ss", "expected"), [
    (0.625, 0.25, 1.1), (1.0, 0.25, 1.2), (-0.625, 0.25, 1.1), (0.25, 0.25, 1.0), (0.8, 1.0, 1.0)])
def test_footprint_scale_is_computed(v, ss, expected):
    cp = CriticParams(0.32, 0.24, 0.01, 0.0, 0.325, ss, 0.2, 1.0, False)
    assert footprint_scale(v, cp) == pytest.approx(expected)


def test_line_cost_is_line_iterator():
    costs = np.zeros((5, 5), dtype=np.uint8)
    costs[1, 2] = 100
    assert line_cost(costs, 0, 0, 4, 2) == 100        # cells (0,0) (1,1) (2,1) (3,2) (4,2)
    costs[1, 2] = 0
    costs[2, 1] = 100
    assert line_cost(costs, 0, 0, 4, 2) == 0
    costs[1, 1] = LETHAL
    assert line_cost(costs, 0, 0, 4, 2) == -1
    costs[1, 1] = NO_INFORMATION
    assert line_cost(costs, 0, 0, 4, 2) == -2


def test_footprint_cost_outline_centre_and_off_map():
    cm = free_costmap(res=0.01, size_m=2.0)
    verts = DWAPlanner(replication()).footprint
    costs = cm.costs.copy()
    args = (cm.resolution, cm.origin_x, cm.origin_y, 0.0, 0.0, 0.0, verts)
    assert footprint_cost(costs, *args) == 0
    col, row = cm.world_to_cell(0.1, 0.1)          # inside the body, neither outline nor centre
    costs[row, col] = LETHAL
    assert footprint_cost(costs, *args) == 0       # ROS only looks at the outline
    col, row = cm.world_to_cell(0.3, 0.285)        # on the padded left edge
    costs[row, col] = LETHAL
    assert footprint_cost(costs, *args) == -1
    costs[row, col] = 200
    assert footprint_cost(costs, *args) == 200
    c0, r0 = cm.world_to_cell(0.0, 0.0)
    costs[r0, c0] = INSCRIBED
    assert footprint_cost(costs, *args) == INSCRIBED
    assert footprint_cost(costs, cm.resolution, cm.origin_x, cm.origin_y, 0.9, 0.0, 0.0, verts) == -3


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-0.3, 1.8), st.floats(-0.3, 1.8), st.floats(-7.0, 7.0))
def test_vertex_cost_from_the_rollouts_cosine_and_sine_is_vertex_cost(seed: int, x: float, y: float,
                                                                       th: float) -> None:
    """The scorer passes the rollout's math.cos/math.sin of the heading: vertex_cost's value and cells."""
    rng = np.random.default_rng(seed)
    costs = rng.choice(np.array([0, 0, 40, 200, INSCRIBED, LETHAL, NO_INFORMATION], dtype=np.uint8),
                       size=(150, 150), p=[0.6, 0.2, 0.1, 0.05, 0.03, 0.015, 0.005])
    verts = DWAPlanner(replication()).footprint
    plain = np.full((verts.shape[0], 2), -9, dtype=np.int64)
    given_cs = plain.copy()
    expected = vertex_cost(costs, 0.01, 0.0, 0.0, x, y, th, verts, plain)
    got = vertex_cost_at(costs, 0.01, 0.0, 0.0, x, y, math.cos(th), math.sin(th), verts, given_cs)
    assert got == expected
    assert np.array_equal(given_cs, plain)


def test_vertex_cost_bounds_footprint_cost_and_rejects_only_what_it_rejects():
    # the scorer's pre-pass: a lower bound of footprint_cost, negative only where footprint_cost is negative;
    # outline_cost from its vertex cells is footprint_cost
    rng = np.random.default_rng(3)
    costs = rng.choice(np.array([0, 0, 0, 40, 120, 200, INSCRIBED, LETHAL, NO_INFORMATION], dtype=np.uint8),
                       size=(150, 150), p=[0.56, 0.1, 0.1, 0.1, 0.07, 0.05, 0.0185, 0.001, 0.0005])
    verts = DWAPlanner(replication()).footprint
    checked = 0
    for _ in range(3000):
        x, y, th = rng.uniform(-0.2, 1.7), rng.uniform(-0.2, 1.7), rng.uniform(-4.0, 4.0)
        args = (costs, 0.01, 0.0, 0.0, x, y, th, verts)
        vcells = np.zeros((verts.shape[0], 2), dtype=np.int64)
        lb = vertex_cost(*args, vcells)
        f = footprint_cost(*args)
        if lb < 0:
            assert f < 0
        else:
            col, row = int(x / 0.01), int(y / 0.01)
            assert outline_cost(costs, vcells, costs[row, col]) == f
            if f >= 0:
                assert lb <= f
                checked += 1
    assert checked > 50


def test_outline_on_lethal_rejects_every_sample():
    cfg = replication()
    planner = DWAPlanner(cfg)
    cm = free_costmap()
    col, row = cm.world_to_cell(-0.23, 0.1)        # the padded rear edge at the current pose
    cm.costs[row, col] = LETHAL
    code, *_ = kernel(planner, cm, straight_plan(), RobotState(Pose(0.0, 0.005, 0.0), v=0.5))
    assert code == CODE_ALL_REJECTED


def test_centre_on_inscribed_rejects_through_the_path_map_only():
    cm = free_costmap()
    col, row = cm.world_to_cell(0.0, 0.005)
    cm.costs[row, col] = INSCRIBED                  # the robot's own cell, the plan 10 cm beside it
    state = RobotState(Pose(0.0, 0.005, 0.0), v=0.5)
    plan = straight_plan(y=0.105)
    code, *_ = kernel(DWAPlanner(replication()), cm, plan, state)
    assert code == CODE_ALL_REJECTED
    code, _v, _, cost, _ = kernel(DWAPlanner(replication(path_distance_bias=0.0, goal_distance_bias=0.0)), cm, plan,
                                 state)
    assert code == CODE_OK and cost == pytest.approx(0.01 * INSCRIBED)   # the obstacle critic only costs it
    # a plan cell is a path-map target (distance 0, never an obstacle), but the goal map still rejects it
    plan_through = straight_plan(y=0.005)
    assert kernel(DWAPlanner(replication()), cm, plan_through, state)[0] == CODE_ALL_REJECTED
    assert kernel(DWAPlanner(replication(goal_distance_bias=0.0)), cm, plan_through, state)[0] == CODE_OK


def test_oscillation_flags_as_ros():
    planner = DWAPlanner(replication())
    planner._update_oscillation(0.3, 0.1, 0.0, 0.0, 0.0)
    planner._update_oscillation(-0.1, 0.1, 0.01, 0.0, 0.0)
    assert planner.oscillation_flags == {"forward_pos_only": False, "forward_neg_only": True,
                                         "rot_pos_only": False, "rot_neg_only": False}
    planner._update_oscillation(-0.1, 0.1, 0.03, 0.0, 0.0)       # 0.02 m from the flip: kept
    assert planner.oscillation_flags["forward_neg_only"]
    planner._update_oscillation(-0.1, 0.1, 0.07, 0.0, 0.0)       # 0.06 m > oscillation_reset_dist
    assert not any(planner.oscillation_flags.values())
    # rotation flags only while |v| <= min_vel_trans (0 here: only for v == 0)
    planner._update_oscillation(0.0, 0.4, 0.0, 0.0, 0.0)
    planner._update_oscillation(0.0, -0.4, 0.0, 0.0, 0.1)
    assert planner.oscillation_flags["rot_neg_only"]
    planner._update_oscillation(0.0, -0.4, 0.0, 0.0, 0.35)       # 0.25 rad > oscillation_reset_angle
    assert not any(planner.oscillation_flags.values())
    planner._update_oscillation(0.05, 0.4, 0.0, 0.0, 0.0)
    planner._update_oscillation(0.05, -0.4, 0.0, 0.0, 0.0)
    assert not planner.oscillation_flags["rot_neg_only"]


def test_oscillation_flag_rejects_the_forbidden_sign():
    planner = DWAPlanner(replication())
    planner._fwd_pos_only = True
    cm = free_costmap()
    state = RobotState(Pose(0.0, 0.005, math.pi), v=0.0)      # facing away from the plan: reversing is cheapest
    code, v, *_ = kernel(planner, cm, straight_plan(), state)
    assert code == CODE_OK and v < 0.0
    planner.set_plan(straight_plan())
    planner._fwd_pos_only = True
    local = planner._local_plan(0.0, 0.005, cm)
    code, v, *_ = planner._run(cm, local, 0.0, 0.005, math.pi, 0.0, 0.0, planner._gp, planner._flags())
    assert code == CODE_OK and v >= 0.0


# --- scaling on/off, b0 ≡ b1


def narrow_corridor() -> Costmap2D:
    """Return a 0.01 m costmap with lethal walls at |y| >= 0.31 m (the padded footprint is 0.57 m wide)."""
    cm = free_costmap()
    ys = cm.origin_y + (np.arange(cm.size_y) + 0.5) * cm.resolution
    cm.costs[np.abs(ys) >= 0.31, :] = LETHAL
    return cm


def test_footprint_scaling_not_applied_by_default_applied_on_request():
    cm = narrow_corridor()
    state = RobotState(Pose(0.0, 0.005, 0.0), v=0.75)
    code, v, *_ = kernel(DWAPlanner(replication("dwa_v1_a1_b1")), cm, straight_plan(), state)
    assert code == CODE_OK and v >= 0.7
    # scaled by 1 + 0.2·(v − 0.25)/0.75 ≥ 1.12 the 0.285 m half width reaches the walls at every sample
    code, *_ = kernel(DWAPlanner(replication("dwa_v1_a1_b1", apply_footprint_scaling=True)), cm, straight_plan(),
                      state)
    assert code == CODE_ALL_REJECTED


@pytest.mark.parametrize("a", [0, 1])
@pytest.mark.parametrize("v", [1, 2])
def test_b0_and_b1_command_identically(v, a):
    from benchmarks.bench_dwa import cluttered_scene

    b0 = DWAPlanner(replication(f"dwa_v{v}_a{a}_b0"))
    b1 = DWAPlanner(replication(f"dwa_v{v}_a{a}_b1"))
    for seed in range(6):
        for res in (0.01, 0.05):
            scene = cluttered_scene(seed, res=res)
            c0 = b0.compute_velocity(scene.state, scene.plan, scene.costmap)
            c1 = b1.compute_velocity(scene.state, scene.plan, scene.costmap)
            assert c0 == c1


# --- behaviour


def drive(planner: DWAPlanner, plan: GlobalPlan, state: RobotState, seconds: float, costmap_of) -> list:
    """Close the loop with ideal kinematics (the command is reached; the window keeps it feasible)."""
    dt = 0.05
    log = []
    for _ in range(int(round(seconds / dt))):
        cmd = planner.compute_velocity(state, plan, costmap_of(state))
        log.append((state, cmd))
        p = state.pose
        yaw = p.yaw + cmd.twist.w * dt
        state = RobotState(Pose(p.x + cmd.twist.v * math.cos(p.yaw) * dt, p.y + cmd.twist.v * math.sin(p.yaw) * dt,
                                yaw), cmd.twist.v, cmd.twist.w)
    return log


@pytest.mark.parametrize("name", ["dwa_v1_a1_b0", "dwa_v2_a0_b1"])
def test_open_straight_reaches_and_holds_max_vel_x(name):
    cfg = replication(name)
    planner = DWAPlanner(cfg)
    log = drive(planner, straight_plan(), RobotState(Pose(0.0, 0.005, 0.0)), 12.0,
                lambda s: free_costmap(cx=round(s.pose.x, 2), cy=round(s.pose.y, 2)))
    speeds = [cmd.twist.v for _, cmd in log]
    assert all(cmd.status is PlannerStatus.OK for _, cmd in log)
    first = next(i for i, v in enumerate(speeds) if v >= cfg.max_vel_x - 1e-9)
    assert first * 0.05 <= cfg.max_vel_x / cfg.acc_lim_x + 0.1          # accelerates as fast as the window allows
    assert min(speeds[first:]) == pytest.approx(cfg.max_vel_x)           # and never slows down again


def test_stop_then_rotate_at_the_goal_then_goal_reached():
    planner = DWAPlanner(replication())
    plan = straight_plan(x1=1.0)
    goal = plan.poses[-1]
    cm = free_costmap(cx=1.0)
    moving = RobotState(Pose(goal[0] - 0.05, goal[1], 1.0), v=0.3, w=0.0)
    cmd = planner.compute_velocity(moving, plan, cm)
    assert cmd.status is PlannerStatus.OK and cmd.twist.v == pytest.approx(0.25) and cmd.twist.w == 0.0
    stopped = RobotState(Pose(goal[0] - 0.05, goal[1], 1.0), v=0.0, w=0.0)
    cmd = planner.compute_velocity(stopped, plan, cm)
    # min(1, max(0.4, 1.0)) = 1 → within |ω| ± 0.05 → 0.05 → re-raised to min_vel_theta, turning towards yaw 0
    assert cmd.status is PlannerStatus.OK and cmd.twist == type(cmd.twist)(0.0, -0.4)
    done = RobotState(Pose(goal[0] - 0.05, goal[1], 0.05), v=0.0, w=0.05)
    assert planner.compute_velocity(done, plan, cm).status is PlannerStatus.GOAL_REACHED


def test_plan_is_cut_to_half_the_window_and_pruned():
    plan = straight_plan(x0=-10.0, x1=10.0)
    unpruned = DWAPlanner(replication())
    unpruned.set_plan(plan)
    local = unpruned._local_plan(0.0, 0.0, free_costmap())
    assert -2.5 - 1e-6 < local[0, 0] < -2.4 and unpruned._start == 0          # from the first point within 2.5 m
    planner = DWAPlanner(replication(prune_plan=True))
    planner.set_plan(plan)
    local = planner._local_plan(0.0, 0.0, free_costmap())
    assert local[0, 0] == pytest.approx(-0.95, abs=1e-9)                # the first point within 1 m
    assert local[-1, 0] > 2.5 >= local[-2, 0]                           # the first point beyond 2.5 m is kept
    # prunePlan erases as many points from the front of the stored plan as from the local one (30: -2.5 .. -1.05)
    assert planner._start == 30


def _transformed_numpy(pts: np.ndarray, start: int, x: float, y: float, thr: float, prune: bool
                       ) -> tuple[np.ndarray, int]:
    """The plain numpy transformGlobalPlan + prunePlan (``_transformed_span``'s reference)."""
    n = pts.shape[0]
    d2 = (pts[start:, 0] - x) ** 2 + (pts[start:, 1] - y) ** 2
    inside = np.flatnonzero(d2 <= thr * thr)
    if inside.size == 0:
        return np.zeros((0, 2)), start
    first = int(inside[0])
    beyond = np.flatnonzero(d2[first:] > thr * thr)
    last = first + int(beyond[0]) if beyond.size else n - start - 1
    local = pts[start + first:start + last + 1]
    if prune:
        near = np.flatnonzero(d2[first:last + 1] < 1.0)
        erased = int(near[0]) if near.size else local.shape[0]
        start += erased
        local = local[erased:]
    return local, start


@settings(max_examples=100, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 80), start_share=st.floats(0.0, 1.0),
       thr=st.sampled_from([0.3, 1.0, 2.5]), prune=st.booleans())
def test_compiled_plan_transform_equals_the_numpy_transform(seed, n, start_share, thr, prune) -> None:
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.normal(0.0, 0.3, (n, 2)), axis=0)
    start = int(start_share * (n - 1))
    x, y = rng.normal(0.0, 1.5, 2)
    lo, hi, new_start = _transformed_span(pts, start, x, y, thr * thr, prune, 1.0)
    want, want_start = _transformed_numpy(pts, start, x, y, thr, prune)
    got = pts[lo:hi] if lo >= 0 else np.zeros((0, 2))
    np.testing.assert_array_equal(got, want)
    assert new_start == want_start


# --- lazy distance maps against the plain computations


def _grid(seed: int, ny: int, nx: int, blocked_share: float) -> np.ndarray:
    """Return a random costmap of free, inflated, inscribed, lethal and unknown cells."""
    rng = np.random.default_rng(seed)
    b = blocked_share
    return rng.choice(np.array([0, 0, 90, INSCRIBED, LETHAL, NO_INFORMATION], dtype=np.uint8), size=(ny, nx),
                      p=[0.5 - b / 2, 0.5 - b / 2, 0.0, b / 3, b / 3, b / 3])


@settings(max_examples=150, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), ny=st.integers(1, 40), nx=st.integers(1, 40),
       blocked=st.sampled_from([0.0, 0.05, 0.2, 0.45]), corners=st.lists(st.floats(0.0, 1.0), min_size=6,
                                                                          max_size=6))
def test_monotone_reach_is_the_staircase_scan_of_every_cell(seed, ny, nx, blocked, corners) -> None:
    """The reach table over a box holds _monotone_path from the seed to each of its cells."""
    flat = _grid(seed, ny, nx, blocked).ravel()
    sc, sr = int(corners[0] * (nx - 1)), int(corners[1] * (ny - 1))
    c_lo, c_hi = sorted((int(corners[2] * (nx - 1)), int(corners[3] * (nx - 1))))
    r_lo, r_hi = sorted((int(corners[4] * (ny - 1)), int(corners[5] * (ny - 1))))
    c_lo, c_hi, r_lo, r_hi = min(c_lo, sc), max(c_hi, sc), min(r_lo, sr), max(r_hi, sr)
    reach = monotone_reach(flat, nx, sc, sr, c_lo, c_hi, r_lo, r_hi)
    assert reach.shape == (r_hi - r_lo + 1, c_hi - c_lo + 1)
    for r in range(r_lo, r_hi + 1):
        for c in range(c_lo, c_hi + 1):
            assert reach[r - r_lo, c - c_lo] == _monotone_path(flat, nx, sc, sr, c, r), (c, r)


@settings(max_examples=120, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), ny=st.integers(1, 30), nx=st.integers(1, 30),
       blocked=st.sampled_from([0.0, 0.1, 0.3, 0.5]), n_seeds=st.integers(1, 6), reach_after=st.integers(0, 5))
def test_lazy_map_values_are_the_full_bfs(seed, ny, nx, blocked, n_seeds, reach_after) -> None:
    """Every lazy read (map_value, exact_value, exact_value_reach) is MapGrid's full BFS value; reuse clears."""
    costs = _grid(seed, ny, nx, blocked)
    flat = costs.ravel()
    rng = np.random.default_rng(seed + 1)
    dist, queue, ht = new_map(nx * ny)
    for _ in range(2):  # the second round reuses the map after clear_map
        clear_map(dist, queue, ht, nx, ny)
        assert (dist == UNSET).all()
        cells = rng.choice(nx * ny, size=min(n_seeds, nx * ny), replace=False)
        one = n_seeds == 1
        for idx in cells:
            if dist[idx] != 0:
                dist[idx] = 0
                queue[ht[1]] = idx
                ht[1] += 1
        ref = bfs_map(costs, [(int(i % nx), int(i // nx)) for i in cells])
        scols = np.array([i % nx for i in cells], dtype=np.int64)
        srows = np.array([i // nx for i in cells], dtype=np.int64)
        reach = monotone_reach(flat, nx, int(scols[0]), int(srows[0]), 0, nx - 1, 0, ny - 1)
        for j, idx in enumerate(rng.permutation(nx * ny)):
            kind = j % 3
            if kind == 0:
                v = map_value(dist, queue, ht, flat, nx, ny, idx)
            elif kind == 1 or not one or j < reach_after:
                v = exact_value(dist, queue, ht, flat, nx, ny, idx, scols, srows)
            else:
                v = exact_value_reach(dist, queue, ht, flat, nx, ny, idx, int(scols[0]), int(srows[0]), reach, 0, 0)
            assert v == ref[idx // nx, idx % nx], (idx, v)


def test_blocked_costs_are_inscribed_lethal_and_unknown() -> None:
    """The wave's cost test (one comparison) blocks exactly INSCRIBED, LETHAL and NO_INFORMATION."""
    assert [c for c in range(256) if _blocked(np.uint8(c))] == [INSCRIBED, LETHAL, NO_INFORMATION]


@settings(max_examples=200, deadline=None, derandomize=True)
@given(seeds=st.lists(st.tuples(st.integers(0, 60), st.integers(0, 60)), min_size=0, max_size=40),
       col=st.integers(-5, 65), row=st.integers(-5, 65))
def test_sorted_manhattan_bound_is_the_plain_minimum(seeds, col, row) -> None:
    """The scorer's column-sorted Manhattan bound equals the minimum over every seed."""
    cols = np.array([c for c, _ in seeds], dtype=np.int64)
    rows = np.array([r for _, r in seeds], dtype=np.int64)
    order = np.argsort(cols, kind="mergesort")
    assert _manhattan_min_sorted(col, row, cols[order], rows[order]) == _manhattan_min(col, row, cols, rows)


@settings(max_examples=120, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), ny=st.integers(1, 30), nx=st.integers(1, 30),
       blocked=st.sampled_from([0.0, 0.1, 0.3, 0.5]), n_queries=st.integers(0, 8), budget=st.integers(1, 60))
def test_one_target_search_values_and_floors_are_the_full_bfs(seed, ny, nx, blocked, n_queries, budget) -> None:
    """The A* search answers every free cell with MapGrid's BFS value, its floors never exceed a cell's value.

    Queries inside and outside the heuristic box, in random order, on a workspace reused by later searches
    (older stamps read as unvisited); a search past its budget answers -1 and floors 0 from then on.
    """
    costs = _grid(seed, ny, nx, blocked)
    flat = costs.ravel()
    size = nx * ny
    rng = np.random.default_rng(seed + 2)
    search = new_search(size)
    search[0, size] = 300  # the last search's number, and stale stamps of earlier searches
    search[0, :size] = rng.integers(0, 301 << 32, size)
    state = np.zeros(SEARCH_STATE, dtype=np.int64)
    for _ in range(3):
        target = int(rng.integers(size))
        ref = bfs_map(costs, [(target % nx, target // nx)])
        queries = rng.integers(-1, size, max(n_queries, 1)).astype(np.int64)
        alive = rng.random(queries.shape[0]) < 0.8
        limit = min(budget if seed % 2 else size, size // 4)
        start_search(search, state, nx, target, queries, alive, limit)
        for idx in rng.permutation(size):
            for cell in rng.integers(0, size, 3):
                assert search_floor(search, state, nx, int(cell)) <= ref[cell // nx, cell % nx]
            if _blocked(flat[idx]) and idx != target:
                continue
            v = search_value(search, state, flat, nx, ny, int(idx))
            if v < 0:
                assert state[5] > limit
                assert search_floor(search, state, nx, int(idx)) == 0
                break
            assert v == ref[idx // nx, idx % nx], (idx, v)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), ny=st.integers(1, 30), nx=st.integers(1, 30),
       blocked=st.sampled_from([0.0, 0.1, 0.3]), steps=st.integers(0, 400))
def test_wave_floor_never_exceeds_the_bfs_value(seed, ny, nx, blocked, steps) -> None:
    """A partly grown one-target wave bounds every cell's value from below (exact where touched)."""
    costs = _grid(seed, ny, nx, blocked)
    flat = costs.ravel()
    rng = np.random.default_rng(seed + 3)
    dist, queue, ht = new_map(nx * ny)
    target = int(rng.integers(nx * ny))
    dist[target] = 0
    queue[0] = target
    ht[1] = 1
    ref = bfs_map(costs, [(target % nx, target // nx)])
    for stop in rng.permutation(nx * ny)[: min(steps, nx * ny) // 20 + 1]:
        settle(dist, queue, ht, flat, nx, ny, int(stop))
        for idx in range(nx * ny):
            manhattan = abs(idx % nx - target % nx) + abs(idx // nx - target // nx)
            floor = _wave_floor(dist, queue, ht, idx, manhattan)
            assert floor <= ref[idx // nx, idx % nx], (idx, floor)
            if dist[idx] != UNSET:
                assert floor == ref[idx // nx, idx % nx]


@pytest.mark.parametrize("n", [1, 2, 3, 7, 30])
def test_outline_order_is_a_permutation_starting_at_the_start_pose(n) -> None:
    """The outline pass visits every rollout point once: the start pose, the hint, then the rest from the end."""
    for hint in range(n):
        order = [_outline_point(j, n, hint) for j in range(n)]
        assert sorted(order) == list(range(n))
        assert order[0] == 0
        rest = [i for i in range(n - 1, 0, -1) if i != hint]
        assert order[1:] == ([hint] if hint else []) + rest


@settings(max_examples=100, deadline=None)
@given(st.floats(-0.9, 0.9), st.floats(-1.0, 1.0), st.sampled_from([0.0, -0.0, 0.3, -2.9, 3.1]),
       st.sampled_from([1.0, 1.7]), st.integers(0, 2**32 - 1))
def test_heading_tables_are_the_rollouts_cosines_and_sines(v, w, yaw, sim_time, seed) -> None:
    """Every alive sample's table row holds math.cos/math.sin of its rollout's headings, bit for bit."""
    gp = replication(sim_time=sim_time).generator_params()
    sv, sw = samples(v, w, gp)
    rng = np.random.default_rng(seed)
    alive = np.array([sample_passes_filters(a, b, gp) and rng.random() < 0.9 for a, b in zip(sv, sw, strict=True)],
                     dtype=np.bool_)
    steps = np.array([rollout_steps(a, b, gp) if ok else 0 for a, b, ok in zip(sv, sw, alive, strict=True)],
                     dtype=np.int64)
    head, cos_t, sin_t = heading_tables(yaw, sw, steps, alive, gp.sim_time)
    for k in np.flatnonzero(alive):
        pts = rollout(0.0, 0.0, yaw, sv[k], sw[k], gp)
        for i in range(steps[k]):
            assert cos_t[head[k], i] == math.cos(pts[i, 2])
            # the sign of a zero sine too
            assert math.copysign(1.0, sin_t[head[k], i]) == math.copysign(1.0, math.sin(pts[i, 2]))
            assert sin_t[head[k], i] == math.sin(pts[i, 2])


def _plain_line_cost(costs: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> int:
    """costmap_model's lineCost over the plain LineIterator cells: the max cost, -1 at lethal, -2 at unknown."""
    best = 0
    for x, y in line_cells(x0, y0, x1, y1):
        c = int(costs[y, x])
        if c == NO_INFORMATION:
            return -2
        if c == LETHAL:
            return -1
        best = max(best, c)
    return best


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(1, 40))
def test_line_and_outline_costs_are_the_plain_line_iterators(seed, ny, nx) -> None:
    """line_cost(_flat) and outline_cost(_flat) give the plain LineIterator's values (lines either way)."""
    rng = np.random.default_rng(seed)
    costs = rng.choice(np.array([0, 0, 40, 200, INSCRIBED, LETHAL, NO_INFORMATION], dtype=np.uint8),
                       size=(ny, nx), p=[0.6, 0.2, 0.1, 0.05, 0.03, 0.015, 0.005])
    flat = costs.ravel()
    for _ in range(20):
        x0, x1 = (int(v) for v in rng.integers(0, nx, 2))
        y0, y1 = (int(v) for v in rng.integers(0, ny, 2))
        plain = _plain_line_cost(costs, x0, y0, x1, y1)
        assert line_cost_flat(flat, nx, x0, y0, x1, y1) == plain
        assert line_cost(costs, x0, y0, x1, y1) == plain
        vcells = np.stack([rng.integers(0, nx, 4), rng.integers(0, ny, 4)], axis=1).astype(np.int64)
        centre = int(rng.choice([0, 40, 252, INSCRIBED]))
        lines = [_plain_line_cost(costs, *vcells[i], *vcells[(i + 1) % 4]) for i in range(4)]
        first_reject = next((v for v in lines if v < 0), None)
        expected = first_reject if first_reject is not None else max(max(lines), centre)
        assert outline_cost_flat(flat, nx, vcells, centre) == expected
        assert outline_cost(costs, vcells, centre) == expected
