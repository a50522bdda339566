"""DWA: config validation, window and samples, rollouts, critics, goal handling, oscillation, oracle."""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from benchmarks.bench_dwa import cluttered_scene, inflate, reference_cycle
from pydantic import ValidationError

from ctxnav.nav.configs import load_configurations, planner_config
from ctxnav.nav.costmap import LETHAL, NO_INFORMATION, Costmap2D
from ctxnav.nav.dwa import (
    CODE_OK,
    D_FILTERED,
    D_GOAL,
    D_OSCILLATION,
    D_SAMPLES,
    DWAConfig,
    DWAPlanner,
    _clearance_cost,
    _contact_distance,
    _lethal_rows,
    _obstacle_scan,
    _prepare_grid,
    _read_distance,
    dwa_cycle_kernel,
    dynamic_window,
    footprint_scale,
    rollout,
    rollout_steps,
    velocity_samples,
)
from ctxnav.nav.planner import GlobalPlan, LocalPlanner, PlannerStatus
from ctxnav.sim.robot import RobotState, Twist, step_diff_drive
from ctxnav.world.geometry import Pose
from ctxnav.world.robot import RobotDescription, RobotLimits

# the former default robot (0.40 x 0.55 m centred on base_link, min_vel_x -0.3) these tests were written for
LEGACY_ROBOT = RobotDescription(name="legacy", footprint=((-0.2, -0.275), (0.2, -0.275), (0.2, 0.275), (-0.2, 0.275)),
                                limits=RobotLimits(min_vel_x=-0.3))


RES = 0.05
DATA = Path(__file__).parent / "data"


def free_costmap(size_m: float = 5.0, origin: tuple[float, float] = (-2.5, -2.5)) -> Costmap2D:
    """Return an all-free costmap."""
    n = int(round(size_m / RES))
    return Costmap2D(np.zeros((n, n), dtype=np.uint8), RES, *origin)


def straight_plan(y: float = 0.025, x0: float = -5.0, x1: float = 5.0) -> GlobalPlan:
    """Return a plan along +x at height y, 5 cm spacing, points off the cell borders."""
    xs = np.arange(x0, x1 + 1e-9, 0.05) + 0.0123
    return GlobalPlan(np.column_stack([xs, np.full_like(xs, y), np.zeros_like(xs)]))


def run_kernel(costmap: Costmap2D, plan: GlobalPlan, state: RobotState, config: DWAConfig,
               flags: tuple[bool, bool, bool, bool] = (False, False, False, False), braking: bool = False):
    """Call the cycle kernel directly."""
    params = config.kernel_params(LEGACY_ROBOT)
    return dwa_cycle_kernel(costmap.costs, costmap.resolution, costmap.origin_x, costmap.origin_y,
                            np.ascontiguousarray(plan.xy), 0, state.pose.x, state.pose.y, state.pose.yaw,
                            state.v, state.w, params, *flags, braking)


def footprint_hits(costmap: Costmap2D, pose: Pose, threshold: int = LETHAL) -> bool:
    """Return whether any cell under the (filled) footprint has at least ``threshold`` cost."""
    xs = np.linspace(-0.2, 0.2, 17)
    ys = np.linspace(-0.275, 0.275, 23)
    lx, ly = np.meshgrid(xs, ys)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    col, row = costmap.world_to_cell(pose.x + c * lx - s * ly, pose.y + s * lx + c * ly)
    inside = costmap.in_bounds(col, row)
    return bool(np.any(costmap.costs[row[inside], col[inside]] >= threshold)) or not inside.all()


# --- configuration


def test_config_defaults_follow_ros_and_spec():
    cfg = DWAConfig()
    assert (cfg.sim_time, cfg.sim_granularity, cfg.angular_sim_granularity) == (1.7, 0.025, 0.1)
    assert (cfg.path_distance_bias, cfg.goal_distance_bias, cfg.occdist_scale) == (32.0, 24.0, 0.01)  # DWAPlanner.cfg
    assert (cfg.vx_samples, cfg.vth_samples, cfg.max_vel_trans, cfg.acc_lim_x) == (5, 10, 1.0, 1.0)
    assert (cfg.max_vel_theta, cfg.acc_lim_theta, cfg.controller_frequency) == (1.0, 1.0, 20.0)
    assert (cfg.scaling_speed, cfg.max_scaling_factor, cfg.forward_point_distance) == (0.25, 0.2, 0.325)


@pytest.mark.parametrize(("fields", "match"), [
    ({"min_vel_x": 0.9, "max_vel_x": 0.8}, r"min_vel_x \(0.9\) must not exceed max_vel_x \(0.8\)"),
    ({"min_vel_trans": 1.5}, r"min_vel_trans \(1.5\) must not exceed max_vel_trans"),
    ({"min_vel_theta": 1.2}, r"min_vel_theta \(1.2\) must not exceed max_vel_theta"),
    ({"vx_samples": 0}, r"vx_samples\n.*greater than or equal to 1"),
    ({"vth_samples": -3}, r"vth_samples\n.*greater than or equal to 1"),
    ({"sim_time": 0.0}, r"sim_time\n.*greater than 0"),
    ({"sim_granularity": float("nan")}, r"sim_granularity\n.*finite"),
    ({"controller_frequency": -1}, r"controller_frequency\n.*greater than 0"),
    ({"max_vel_y": 0.1}, r"max_vel_y\n.*Extra inputs are not permitted"),
])
def test_config_rejects_bad_values(fields, match):
    with pytest.raises(ValidationError, match=match):
        DWAConfig(**fields)


# --- pure functions


@pytest.mark.parametrize(("v", "ss", "expected"), [
    (0.625, 0.25, 1.1),    # 1 + 0.2·0.375/0.75
    (1.0, 0.25, 1.2),      # at max_vel_trans: 1 + max_scaling_factor
    (-0.625, 0.25, 1.1),   # speed magnitude
    (0.25, 0.25, 1.0),     # not above scaling_speed
    (0.8, 1.0, 1.0),       # SPEC b0: scaling_speed == max_vel_trans
    (1.0, 1.0, 1.0),       # ... no division by zero there
])
def test_footprint_scale(v, ss, expected):
    assert footprint_scale(v, ss, 0.2, 1.0) == pytest.approx(expected)


def test_dynamic_window_bounds():
    params = DWAConfig(max_vel_x=0.8).kernel_params(LEGACY_ROBOT)
    assert dynamic_window(0.5, 0.0, params) == pytest.approx((0.45, 0.55, -0.05, 0.05))
    assert dynamic_window(0.0, 0.0, params) == pytest.approx((0.0, 0.05, -0.05, 0.05))   # min_vel_x 0
    assert dynamic_window(0.78, 0.98, params) == pytest.approx((0.73, 0.8, 0.93, 1.0))   # clipped to limits
    slower = DWAConfig(max_vel_x=0.6).kernel_params(LEGACY_ROBOT)
    assert dynamic_window(0.8, -1.3, slower) == pytest.approx((0.6, 0.6, -1.0, -1.0))    # after a hot swap


def test_velocity_samples_include_both_ends_and_zero():
    np.testing.assert_allclose(velocity_samples(0.45, 0.55, 5), [0.45, 0.475, 0.5, 0.525, 0.55])
    w = velocity_samples(-0.05, 0.05, 10)
    assert len(w) == 11 and w[5] == 0.0 and w[0] == -0.05 and w[-1] == 0.05
    np.testing.assert_allclose(w[:5], -0.05 + np.arange(5) * 0.1 / 9)
    np.testing.assert_allclose(velocity_samples(-0.1, 0.1, 5), [-0.1, -0.05, 0.0, 0.05, 0.1], atol=1e-15)
    np.testing.assert_allclose(velocity_samples(0.3, 0.3, 5), [0.3])
    np.testing.assert_allclose(velocity_samples(0.0, 0.2, 1), [0.0, 0.2])   # at least both ends


def test_rollout_point_count_and_euler_steps():
    assert rollout_steps(0.4, 0.0, 1.0, 0.025, 0.1) == 16        # 0.4 m / 0.025 m
    assert rollout_steps(0.0, 0.5, 1.0, 0.025, 0.1) == 5         # 0.5 rad / 0.1 rad
    assert rollout_steps(0.1, 0.5, 1.0, 0.025, 0.1) == 5         # the larger of the two counts
    assert rollout_steps(0.0, 0.0, 1.7, 0.025, 0.1) == 0
    pts = rollout(1.0, 2.0, 0.0, 0.4, 0.0, 1.0, 0.025, 0.1)
    assert pts.shape == (16, 3)
    np.testing.assert_allclose(pts[0], [1.0, 2.0, 0.0])          # the current pose comes first
    np.testing.assert_allclose(pts[-1], [1.0 + 15 * 0.4 / 16, 2.0, 0.0])
    turn = rollout(0.0, 0.0, 0.0, 0.2, 0.5, 1.0, 0.025, 0.1)     # n = 8, dt = 0.125
    assert turn.shape == (8, 3)
    np.testing.assert_allclose(turn[2], [0.2 * 0.125 * (1 + math.cos(0.0625)), 0.2 * 0.125 * math.sin(0.0625),
                                         0.125])


# --- one cycle


def test_cost_of_a_known_trajectory_in_free_space():
    # plan along row 50 (y = 0.025); local goal = last plan cell inside the map: col 99
    # best: v = 0.55 (n = 38, end x = 37·0.55·1.7/38 = 0.9103 → col 68; nose x 1.2353 → col 74), on the plan row
    state = RobotState(Pose(0.0, 0.025, 0.0), v=0.5, w=0.0)
    code, v, w, cost, diag = run_kernel(free_costmap(), straight_plan(), state, DWAConfig())
    assert code == CODE_OK and diag[D_SAMPLES] == 55
    assert v == pytest.approx(0.55)
    assert abs(w) < 0.02                       # ties (same cells) go to the first sample in ROS order
    # distances are read bilinearly between cell centres: 99 - (x + 2.5)/0.05 + 0.5 along the plan row
    end_x = 37 * 0.55 * 1.7 / 38
    assert cost == pytest.approx(RES * 24.0 * ((99.5 - (end_x + 2.5) / RES) + (99.5 - (end_x + 0.325 + 2.5) / RES)))


def test_path_distance_pulls_back_to_the_plan():
    # robot 0.3 m left of the plan heading along it: a right turn (w < 0) reduces the path distance
    state = RobotState(Pose(0.0, 0.325, 0.0), v=0.5, w=0.0)
    code, _, w, _, _ = run_kernel(free_costmap(), straight_plan(), state, DWAConfig(path_distance_bias=32.0))
    assert code == CODE_OK and w == pytest.approx(-0.05)


def wall_costmap(gap: tuple[float, float] | None = None, wall_x: float = 1.2) -> Costmap2D:
    """Return a 6 × 4 m inflated costmap (origin (-1, -2)) with a wall across x = wall_x, optionally a gap in y."""
    cols, rows = 120, 80
    xs = -1.0 + (np.arange(cols) + 0.5) * RES
    ys = -2.0 + (np.arange(rows) + 0.5) * RES
    gx, gy = np.meshgrid(xs, ys)
    lethal = np.abs(gx - wall_x) < 0.1
    if gap is not None:
        lethal &= ~((gy > gap[0]) & (gy < gap[1]))
    lethal |= np.abs(gy) > 1.9
    return Costmap2D(inflate(lethal, RES, 0.2, 0.5), RES, -1.0, -2.0)


def drive(planner: DWAPlanner, costmap: Costmap2D, plan: GlobalPlan, state: RobotState,
          cycles: int) -> tuple[RobotState, list[PlannerStatus]]:
    """Run the planner against the diff-drive kinematics; fail on any footprint overlap with lethal cells."""
    spec = RobotLimits(max_vel_x=1.0, min_vel_x=-0.3, acc_lim_x=1.0, acc_lim_theta=1.0)
    statuses = []
    for _ in range(cycles):
        cmd = planner.compute_velocity(state, plan, costmap)
        statuses.append(cmd.status)
        state = step_diff_drive(state, cmd.twist, spec, 0.05)
        assert not footprint_hits(costmap, state.pose), f"collision at {state.pose}"
        if cmd.status is PlannerStatus.GOAL_REACHED:
            break
    return state, statuses


def test_wall_straight_ahead_is_never_hit():
    costmap = wall_costmap(gap=(1.0, 1.8))  # the goal stays reachable round the side; the plan is stale
    planner = DWAPlanner(DWAConfig(max_vel_x=0.8))
    state, statuses = drive(planner, costmap, straight_plan(y=0.0125), RobotState(Pose(-0.4, 0.0125, 0.0), v=0.5),
                            200)
    # it slows in the inflation and, once every 0.1 m/s sample hits, creeps on the slow ones to a stop short of
    # the wall (the runner's oscillation watchdog then recovers)
    assert PlannerStatus.GOAL_REACHED not in statuses
    assert state.pose.x + 0.2 < 1.1 and abs(state.v) < 0.05


def test_a_gap_is_used():
    costmap = wall_costmap(gap=(0.2, 1.1))
    xs = np.arange(-1.0, 4.0, 0.05)
    ys = np.interp(xs, [-1.0, -0.6, 0.6, 4.0], [0.0125, 0.0125, 0.65, 0.65])
    plan = GlobalPlan(np.column_stack([xs, ys, np.zeros_like(xs)]))
    planner = DWAPlanner(DWAConfig(max_vel_x=0.6, path_distance_bias=32.0, goal_distance_bias=24.0))
    state, statuses = drive(planner, costmap, plan, RobotState(Pose(-0.6, 0.0125, 0.0), v=0.3), 200)
    assert state.pose.x > 2.0, f"stuck at {state.pose}, last status {statuses[-1]}"


def test_boxed_in_returns_no_valid_command():
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[40:61, 40:61] = LETHAL
    costs[47:54, 48:53] = 0  # a pocket smaller than the footprint: its outline lies on lethal cells
    costmap = Costmap2D(costs, RES, -2.5, -2.5)
    cmd = DWAPlanner(DWAConfig()).compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)), straight_plan(0.0), costmap)
    assert cmd.status is PlannerStatus.NO_VALID_COMMAND
    assert cmd.twist == Twist(0.0, 0.0)
    assert re.search(r"all \d+ samples rejected .*obstacle \d+", cmd.reason)


def test_unknown_cells_reject_like_lethal():
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[:, 62:66] = NO_INFORMATION  # band 0.6–0.8 m ahead of the robot
    costmap = Costmap2D(costs, RES, -2.5, -2.5)
    state = RobotState(Pose(0.0, 0.025, 0.0), v=0.5)
    code, *_ = run_kernel(costmap, straight_plan(x1=0.5), state, DWAConfig())
    assert code != CODE_OK


def test_plan_outside_the_costmap():
    cmd = DWAPlanner(DWAConfig()).compute_velocity(RobotState(Pose(0.0, 0.0, 0.0), v=0.2), straight_plan(y=10.0),
                                                  free_costmap())
    assert cmd.status is PlannerStatus.NO_VALID_COMMAND and "no global plan point" in cmd.reason


def test_slow_filter_is_lifted_only_when_the_whole_window_is_slow():
    plan, costmap = straight_plan(), free_costmap()
    at_rest = run_kernel(costmap, plan, RobotState(Pose(0.0, 0.025, 0.0)), DWAConfig())
    assert at_rest[0] == CODE_OK and at_rest[1] == pytest.approx(0.05)
    assert at_rest[4][D_FILTERED] == 1                                  # only (0, 0): no trajectory
    moving = run_kernel(costmap, plan, RobotState(Pose(0.0, 0.025, 0.0), v=0.05), DWAConfig())
    assert moving[4][D_FILTERED] == 4 * 11                              # v < 0.1 dropped, v = 0.1 kept
    assert moving[1] == pytest.approx(0.1)


def test_a_slow_window_keeps_only_the_samples_that_speed_up():
    plan, costmap = straight_plan(), free_costmap()
    # creeping at 0.02 m/s: window v 0..0.07 (5 samples), ω ±0.05 (10 + 0); nearness to the minimum speeds
    # 0.02 / 0.1 = 0.2, and every ω here is below 0.05 / 0.4 = 0.125, so v = 0 and v = 0.0175 are dropped
    creeping = run_kernel(costmap, plan, RobotState(Pose(0.0, 0.025, 0.0), v=0.02), DWAConfig())
    assert creeping[4][D_FILTERED] == 2 * 11
    assert creeping[0] == CODE_OK and creeping[1] > 0.02
    # turning at 0.1 rad/s: nearness 0.25; v 0, 0.0125, 0.025 with ω 0.05..0.0944 (5 of 10) do not speed up
    turning = run_kernel(costmap, plan, RobotState(Pose(0.0, 0.025, 0.0), w=0.1), DWAConfig())
    assert turning[4][D_FILTERED] == 3 * 5


def test_a_slow_window_keeps_the_braking_samples_while_the_robot_brakes():
    plan, costmap = straight_plan(), free_costmap()
    state = RobotState(Pose(0.0, 0.025, 0.0), w=0.2)  # nearness 0.2 / 0.4 = 0.5; ω 0.15..0.25, v 0..0.05
    # braking keeps v < 0.05 with ω < 0.2 (4 × 5 of 50); speeding up keeps ω > 0.2 (5 × 5: v = 0.05 is only as
    # near the minimum speeds as the robot is, 0.05 / 0.1 = 0.5)
    braking = run_kernel(costmap, plan, state, DWAConfig(), braking=True)
    assert braking[4][D_FILTERED] == 50 - 4 * 5 and braking[2] < 0.2
    speeding = run_kernel(costmap, plan, state, DWAConfig())
    assert speeding[4][D_FILTERED] == 50 - 5 * 5


def test_a_robot_turning_in_place_can_brake_to_rest():
    # at 0.4 rad/s (min_vel_theta) the only fast samples turn in place: ROS drops the slower turns, and with
    # v ≤ 0.05 in the window nothing translates fast enough, so the robot could never stop turning
    plan, costmap = straight_plan(), free_costmap()
    window = run_kernel(costmap, plan, RobotState(Pose(0.0, 0.025, 0.0), w=0.4), DWAConfig())
    assert window[4][D_FILTERED] == 0                      # the 5 × 5 slower turns are kept
    planner = DWAPlanner(DWAConfig())
    state = RobotState(Pose(0.0, 0.025, 0.0), w=0.4)    # facing along the plan: turning only costs
    turn_rates = []
    for _ in range(12):
        cmd = planner.compute_velocity(state, plan, costmap)
        assert cmd.status is PlannerStatus.OK
        turn_rates.append(cmd.twist.w)
        state = RobotState(state.pose, v=cmd.twist.v, w=cmd.twist.w)
    assert turn_rates[0] < 0.4 and all(b <= a + 1e-9 for a, b in itertools.pairwise(turn_rates))
    assert abs(turn_rates[-1]) < 0.05 or state.v >= 0.1  # at rest, or driving at the minimum speed


# --- goal handling


def test_stop_then_rotate_inside_the_xy_tolerance():
    plan = straight_plan(x1=1.0)  # final pose (1.0, 0.025, yaw 0)
    planner = DWAPlanner(DWAConfig())
    costmap = free_costmap()
    moving = planner.compute_velocity(RobotState(Pose(0.95, 0.025, 1.0), v=0.3, w=0.2), plan, costmap)
    assert moving.status is PlannerStatus.OK and "stopping" in moving.reason
    assert (moving.twist.v, moving.twist.w) == pytest.approx((0.25, 0.15))
    turning = planner.compute_velocity(RobotState(Pose(0.95, 0.025, 1.0)), plan, costmap)
    assert turning.twist.v == 0.0 and turning.twist.w == pytest.approx(-0.4)   # min_vel_theta, towards yaw 0
    still_turning = planner.compute_velocity(RobotState(Pose(0.95, 0.025, 0.5), w=-0.4), plan, costmap)
    assert still_turning.twist.w == pytest.approx(-0.45) and "rotating" in still_turning.reason
    done = planner.compute_velocity(RobotState(Pose(0.95, 0.025, 0.05)), plan, costmap)
    assert done.status is PlannerStatus.GOAL_REACHED and done.twist == Twist()
    outside = planner.compute_velocity(RobotState(Pose(0.85, 0.025, 0.0), v=0.3), plan, costmap)
    assert outside.status is PlannerStatus.OK and outside.twist.v > 0.2   # 0.15 m away: normal DWA


def test_rotation_near_an_obstacle_is_refused():
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[47:50, 55] = LETHAL  # in front of the right half: turning left swings the front-right corner into it
    costmap = Costmap2D(costs, RES, -2.5, -2.5)
    left = DWAPlanner(DWAConfig(footprint_padding=0.0)).compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)),
                                                    GlobalPlan(np.array([[0.0, 0.0, 1.5]])), costmap)
    assert left.status is PlannerStatus.NO_VALID_COMMAND and "collides" in left.reason
    right = DWAPlanner(DWAConfig(footprint_padding=0.0)).compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)),
                                                     GlobalPlan(np.array([[0.0, 0.0, -1.5]])), costmap)
    assert right.status is PlannerStatus.OK and right.twist.w == pytest.approx(-0.4)


# --- oscillation


def test_oscillation_flags_set_restrict_and_reset():
    planner = DWAPlanner(DWAConfig(min_vel_x=-0.3))
    planner._update_oscillation(0.2, 0.0, 0.0, 0.0, 0.0)
    assert not any(planner.oscillation_flags.values())
    planner._update_oscillation(-0.1, 0.0, 0.01, 0.0, 0.0)        # sign flip forward → backward
    assert planner.oscillation_flags["forward_neg_only"]
    planner._update_oscillation(-0.1, 0.0, 0.03, 0.0, 0.0)        # 2 cm: not enough to clear
    assert planner.oscillation_flags["forward_neg_only"]
    planner._update_oscillation(-0.1, 0.0, 0.07, 0.0, 0.0)        # 6 cm > oscillation_reset_dist 0.05
    assert not any(planner.oscillation_flags.values())
    planner._update_oscillation(0.0, 0.3, 0.07, 0.0, 0.0)         # rotation flips count when nearly stopped
    planner._update_oscillation(0.05, -0.3, 0.07, 0.0, 0.1)
    assert planner.oscillation_flags["rot_neg_only"]
    planner._update_oscillation(0.05, -0.3, 0.07, 0.0, 0.35)      # 0.25 rad > 0.2
    assert not any(planner.oscillation_flags.values())
    planner._update_oscillation(0.5, 0.3, 0.0, 0.0, 0.0)
    planner._update_oscillation(0.5, -0.3, 0.0, 0.0, 0.0)         # moving: rotation flips ignored
    assert not any(planner.oscillation_flags.values())
    planner._update_oscillation(-0.1, 0.0, 0.0, 0.0, 0.0)
    assert planner.oscillation_flags["forward_neg_only"]
    planner.set_plan(straight_plan())                             # a new plan clears the flags
    assert not any(planner.oscillation_flags.values())


def test_flagged_direction_is_rejected_by_the_kernel():
    # from rest with min_vel_x -0.3: v ∈ {-0.05, -0.025, 0, 0.025, 0.05} × 11 ω; 22 samples go backwards
    state = RobotState(Pose(0.0, 0.025, 0.0))
    cfg = DWAConfig(min_vel_x=-0.3)
    _, v, _, _, diag = run_kernel(free_costmap(), straight_plan(), state, cfg, flags=(False, True, False, False))
    assert diag[D_OSCILLATION] == 2 * 11   # forward_neg_only: every v > 0 sample
    assert v <= 0.0


# --- oracle and contract


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(("sim_time", "scaling_speed"), [(1.7, 0.25), (1.0, 1.0)])
def test_kernel_matches_reference(seed, sim_time, scaling_speed):
    scene = cluttered_scene(seed, inflation_radius=0.5 if seed % 2 else 0.2)
    cfg = DWAConfig(max_vel_x=0.8, sim_time=sim_time, scaling_speed=scaling_speed)
    code, v, w, cost, _ = run_kernel(scene.costmap, scene.plan, scene.state, cfg)
    ref = reference_cycle(scene.costmap, scene.plan.xy, scene.state, cfg, LEGACY_ROBOT)
    assert (code == CODE_OK) == (ref[0] == 0)
    assert (v, w) == (ref[1], ref[2])
    assert cost == pytest.approx(ref[3])


@pytest.mark.parametrize("seed", range(6))
def test_kernel_matches_reference_with_the_clearance_critic(seed):
    scene = cluttered_scene(seed, inflation_radius=0.2)
    cfg = DWAConfig(max_vel_x=0.8, sim_time=1.0, clearance_scale=3.0, clearance_distance=0.25)
    code, v, w, cost, _ = run_kernel(scene.costmap, scene.plan, scene.state, cfg)
    ref = reference_cycle(scene.costmap, scene.plan.xy, scene.state, cfg, LEGACY_ROBOT)
    assert (code == CODE_OK) == (ref[0] == 0)
    assert (v, w) == (ref[1], ref[2])
    assert cost == pytest.approx(ref[3])


def clearance_cost(costs: np.ndarray, *args: float) -> float:
    """Call the row-wise clearance critic on a plain costmap (res, ox, oy, x, y, c, s, lx, ly, cap)."""
    start, cols = _lethal_rows(costs)
    return _clearance_cost(start, cols, costs.shape[1], costs.shape[0], *args)


def test_clearance_cost_of_a_footprint_beside_a_lethal_cell():
    costs = np.zeros((20, 20), dtype=np.uint8)
    costs[10, 15] = LETHAL  # centre (0.775, 0.525) on a 0.05 m grid at the origin
    # footprint at (0.5, 0.5) heading +x, half sizes 0.2 × 0.1: front-edge midpoint (0.7, 0.5) is nearest
    d = math.hypot(0.775 - 0.7, 0.525 - 0.5)
    got = clearance_cost(costs, 0.05, 0.0, 0.0, 0.5, 0.5, 1.0, 0.0, 0.2, 0.1, 0.25)
    assert got == pytest.approx(1.0 - d / 0.25)
    assert clearance_cost(costs, 0.05, 0.0, 0.0, 0.3, 0.5, 1.0, 0.0, 0.2, 0.1, 0.25) == 0.0  # 0.275 m: capped
    assert clearance_cost(np.zeros((20, 20), dtype=np.uint8), 0.05, 0.0, 0.0, 0.5, 0.5, 1.0, 0.0, 0.2, 0.1,
                          0.25) == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_row_wise_clearance_equals_a_scan_of_every_lethal_cell(seed):
    rng = np.random.default_rng(seed)
    costs = np.where(rng.random((60, 70)) < 0.03, LETHAL, 0).astype(np.uint8)
    rows, cols = np.nonzero(costs == LETHAL)
    cx, cy = (cols + 0.5) * 0.05, (rows + 0.5) * 0.05
    for _ in range(50):
        x, y, yaw = rng.uniform(-0.2, 3.7), rng.uniform(-0.2, 3.2), rng.uniform(-math.pi, math.pi)
        c, s, lx, ly, cap = math.cos(yaw), math.sin(yaw), 0.2, 0.275, 0.4
        best = cap * cap
        for ax, ay in ((lx, ly), (0.0, ly), (-lx, ly), (-lx, 0.0), (-lx, -ly), (0.0, -ly), (lx, -ly), (lx, 0.0)):
            px, py = x + c * ax - s * ay, y + s * ax + c * ay
            best = min(best, float(((cx - px) ** 2 + (cy - py) ** 2).min()))
        assert clearance_cost(costs, 0.05, 0.0, 0.0, x, y, c, s, lx, ly, cap) == 1.0 - math.sqrt(best) / cap


def test_kernel_matches_reference_with_many_samples_and_hard_scenes():
    for seed in (11, 12):
        scene = cluttered_scene(seed, crates=14, inflation_radius=0.55)
        cfg = DWAConfig(max_vel_x=0.8, vx_samples=12, vth_samples=15, path_distance_bias=32, goal_distance_bias=24)
        code, v, w, cost, _ = run_kernel(scene.costmap, scene.plan, scene.state, cfg)
        ref = reference_cycle(scene.costmap, scene.plan.xy, scene.state, cfg, LEGACY_ROBOT)
        assert (code, v, w) == (ref[0], ref[1], ref[2]) and cost == pytest.approx(ref[3])


def test_planner_implements_the_contract():
    planner = DWAPlanner(DWAConfig())
    assert isinstance(planner, LocalPlanner) and planner.name == "dwa"


@pytest.mark.slow
def test_closed_loop_reaches_the_goal_in_the_simulator(tmp_path):
    from ctxnav.sim import SimConfig, Simulator
    from ctxnav.world.occupancy import OCCUPIED
    from ctxnav.world.scenario import load_scenario
    from tests.helpers import ROOM_SCENARIO, write_room_scenario

    scenario = load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO.replace("goal: [5.0, 2.0, 0.0]",
                                                                                "goal: [4.5, 1.6, 1.0]")))
    grid = scenario.grid_map
    costmap = Costmap2D(inflate(grid.data == OCCUPIED, grid.resolution, 0.2, 0.5), grid.resolution,
                        grid.origin[0], grid.origin[1])
    xs = np.linspace(1.0, 4.5, 71)
    plan = GlobalPlan(np.column_stack([xs, np.linspace(2.0, 1.6, 71), np.full(71, 1.0)]))
    sim = Simulator(scenario, SimConfig())
    sim.reset(seed=3)
    planner = DWAPlanner(DWAConfig(max_vel_x=0.8, xy_goal_tolerance=0.1, yaw_goal_tolerance=0.1))
    status = None
    for _ in range(600):
        cmd = planner.compute_velocity(sim.state, plan, costmap)
        status = cmd.status
        if status is PlannerStatus.GOAL_REACHED:
            break
        _, _, collided, _, _ = sim.step(cmd.twist)
        assert not collided
    assert status is PlannerStatus.GOAL_REACHED
    pose = sim.state.pose
    assert math.hypot(pose.x - 4.5, pose.y - 1.6) <= 0.1 and abs(pose.yaw - 1.0) <= 0.1
    assert 4.0 < sim.t < 20.0  # 3.5 m at up to 0.8 m/s, then the turn on the spot


# --- regressions from closed-loop runs


def mismatch_scene():
    """Return (costmap, plan, state) of the store scene where the kernel once disagreed with the reference."""
    scene = np.load(DATA / "dwa_mismatch_scene.npz")
    ox, oy, res = (float(v) for v in scene["origin"])
    x, y, yaw, v, w = (float(q) for q in scene["state"])
    return (Costmap2D(np.ascontiguousarray(scene["costs"]), res, ox, oy), GlobalPlan(scene["plan"]),
            RobotState(Pose(x, y, yaw), v=v, w=w))


def test_one_point_rollout_scores_the_current_pose():
    # the bug: with no earlier best, the probe index came out as 0 and the main loop skipped point 0, so a
    # slow in-place rotation (n = 1) scored obstacle cost 0 next to a cylinder and always won
    costmap, _, state = mismatch_scene()
    _, sat = _prepare_grid(costmap.costs)
    p = state.pose
    for probe in (0, -1):
        status, worst, _ = _obstacle_scan(costmap.costs, sat, costmap.resolution, costmap.origin_x,
                                          costmap.origin_y, p.x, p.y, p.yaw, 0.0, -0.094, 1, 1.0, 0.2, 0.275, 0.01,
                                          0.0, np.inf, 0, -1, probe, True)
        assert (status, worst) == (0, 253)  # the footprint outline touches inscribed cells


def test_mismatch_scene_kernel_matches_reference():
    costmap, plan, state = mismatch_scene()
    cfg = planner_config(load_configurations()["dwa_v1_a0_b0"]).model_copy(update={"footprint_padding": 0.0})
    code, v, w, cost, _ = run_kernel(costmap, plan, state, cfg)
    ref = reference_cycle(costmap, plan.xy, state, cfg, LEGACY_ROBOT)
    assert (code, v, w) == (ref[0], ref[1], ref[2]) and cost == pytest.approx(ref[3])
    assert v > 0.0  # creeping on beats turning on the spot once both pay the same obstacle cost


def test_local_goal_skips_a_plan_end_inside_an_obstacle():
    # a stale plan runs into an obstacle at the costmap edge: ROS seeds the goal BFS inside it and rejects
    # every trajectory; we take the last plan cell the BFS can enter
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[40:60, 90:100] = LETHAL
    costmap = Costmap2D(costs, RES, -2.5, -2.5)
    code, v, _, _, diag = run_kernel(costmap, straight_plan(), RobotState(Pose(0.0, 0.025, 0.0), v=0.5),
                                     DWAConfig())
    assert code == CODE_OK and diag[D_GOAL] == 0 and v > 0.4


def test_a_footprint_on_lethal_cells_may_leave_them():
    # a lethal cell under the rear-left corner (e.g. marked after the robot got there): ROS rejects everything
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[55, 46] = LETHAL  # world (-0.2..-0.15, 0.25..0.3): on the left edge near the rear corner
    costmap = Costmap2D(costs, RES, -2.5, -2.5)
    _, sat = _prepare_grid(costs)
    args = (costs, sat, RES, -2.5, -2.5, 0.0, 0.0, 0.0)
    forward = _obstacle_scan(*args, 0.3, 0.0, 20, 0.05, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, True)
    assert forward[:2] == (0, 253)                                   # drives off the cell: valid, inscribed cost
    assert _obstacle_scan(*args, 0.0, 0.05, 1, 1.0, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, True)[0] == 1
    assert _obstacle_scan(*args, 0.03, 0.0, 2, 0.5, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, True)[0] == 1  # ends on
    assert _obstacle_scan(*args, 0.3, 0.0, 20, 0.05, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, False)[0] == 1
    unpadded = DWAConfig(footprint_padding=0.0)
    cmd = DWAPlanner(unpadded).compute_velocity(RobotState(Pose(0.0, 0.0, 0.0), v=0.1), straight_plan(0.0), costmap)
    assert cmd.status is PlannerStatus.OK and cmd.twist.v > 0.05
    moving = DWAPlanner(unpadded).compute_velocity(RobotState(Pose(0.0, 0.0, 0.0), v=0.3), straight_plan(0.0), costmap)
    assert moving.status is PlannerStatus.NO_VALID_COMMAND   # moving: stop rather than drive on through it


def test_contact_distance_is_signed_to_the_footprint_rectangle():
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[50, 56] = LETHAL  # centre (0.325, 0.025): 0.125 m in front of the front edge (half length 0.2)
    assert _contact_distance(costs, RES, -2.5, -2.5, 0.0, 0.0, 1.0, 0.0, 0.2, 0.275) == pytest.approx(0.125)
    costs[50, 53] = LETHAL  # centre (0.175, 0.025): 0.025 m inside the front edge
    assert _contact_distance(costs, RES, -2.5, -2.5, 0.0, 0.0, 1.0, 0.0, 0.2, 0.275) == pytest.approx(-0.025)
    far = np.zeros((100, 100), dtype=np.uint8)
    far[50, 70] = LETHAL  # 0.825 m ahead of the centre: beyond the contact reach, reported as the cap
    assert _contact_distance(far, RES, -2.5, -2.5, 0.0, 0.0, 1.0, 0.0, 0.2, 0.275) == pytest.approx(0.15)


def test_an_escape_may_turn_only_away_from_the_contact():
    # a lethal cell centred on the right edge near the front corner, robot at rest: turning left (ω > 0) swings
    # the edge off the cell, turning right swings the footprint over it
    costs = np.zeros((100, 100), dtype=np.uint8)
    costs[44, 53] = LETHAL  # centre (0.175, -0.275)
    _, sat = _prepare_grid(costs)
    args = (costs, sat, RES, -2.5, -2.5, 0.0, 0.0, 0.0)
    left = _obstacle_scan(*args, 0.0, 0.5, 20, 0.05, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, True)
    right = _obstacle_scan(*args, 0.0, -0.5, 20, 0.05, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, True)
    assert left[0] == 0 and right[0] == 1
    cfg = DWAConfig(angular_sim_granularity=0.02)  # fine steps: turning right dips the outline over the cell
    for w, ok in ((0.5, True), (-0.5, False)):
        ref = reference_cycle(Costmap2D(costs, RES, -2.5, -2.5), straight_plan(0.0).xy,
                              RobotState(Pose(0.0, 0.0, 0.0), v=0.0, w=w), cfg.model_copy(update={
                                  "acc_lim_x": 1e-6, "acc_lim_theta": 1e-6, "min_vel_theta": 0.0}),
                              LEGACY_ROBOT)
        assert (ref[0] == 0) == ok


def _one_lethal_cell(col: int, row: int) -> np.ndarray:
    """Return a 5 × 5 m costmap (origin (-2.5, -2.5)) with one lethal cell and its 0.2 m inscribed ring."""
    lethal = np.zeros((100, 100), dtype=bool)
    lethal[row, col] = True
    return inflate(lethal, RES, 0.2, 0.2)


def test_contact_margin_keeps_lethal_cell_centres_off_the_outline():
    # lethal cell centred at (0.275, 0.025), 0.075 m ahead of the front edge: 0.04 m forward leaves 0.035 m,
    # which the outline test accepts (the edge stays in the next cell) and a 0.05 m margin does not
    costs = _one_lethal_cell(55, 50)
    _, sat = _prepare_grid(costs)
    args = (costs, sat, RES, -2.5, -2.5, 0.0, 0.0, 0.0, 0.04, 0.0, 2, 1.0, 0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1,
            True)
    assert _obstacle_scan(*args, 0.0)[0] == 0
    assert _obstacle_scan(*args, 0.05)[0] == 1
    assert _obstacle_scan(*args, 0.03)[0] == 0


def test_contact_margin_lets_a_robot_already_inside_it_move_but_not_closer():
    # the same cell 0.03 m ahead of the front edge (robot at x = 0.045): backing off and standing still are
    # allowed; another 0.01 m forward is not
    costs = _one_lethal_cell(55, 50)
    _, sat = _prepare_grid(costs)
    tail = (0.2, 0.275, 0.01, 0.0, np.inf, 0, -1, -1, True, 0.05)
    at = (costs, sat, RES, -2.5, -2.5, 0.045, 0.0)
    assert _obstacle_scan(*at, 0.0, -0.02, 0.0, 2, 1.0, *tail)[0] == 0      # backwards
    assert _obstacle_scan(*at, 0.0, 0.0, 0.0, 2, 1.0, *tail)[0] == 0        # standing: the same distance
    assert _obstacle_scan(*at, 0.0, 0.01, 0.0, 2, 1.0, *tail)[0] == 1       # closer


def test_distance_reads_are_bilinear_between_cell_centres():
    dist = np.full(6 * 6, -1, dtype=np.int32)  # padded 4 x 4 map, wp = 6
    inner = np.array([[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5], [3, 4, 5, 16]], dtype=np.int32)
    for r in range(4):
        dist[(r + 1) * 6 + 1:(r + 1) * 6 + 5] = inner[r]
    # point a quarter cell right and half a cell up of the centre of cell (1, 1): 2 + 0.25 + 0.5
    assert _read_distance(dist, 2 * 6 + 2, 1.25, 1.5, 6, 4, 4, 16) == pytest.approx(2.75)
    # a blocked neighbour (16 = obstacle) falls back to the containing cell's value (ROS)
    assert _read_distance(dist, 3 * 6 + 3, 2.5, 2.5, 6, 4, 4, 16) == 4.0
    assert _read_distance(dist, 1 * 6 + 1, -0.2, 0.3, 6, 4, 4, 16) == 0.0   # at the map edge


def test_footprint_padding_keeps_a_cell_of_distance() -> None:
    # a wall in the cells y in [0.30, 0.35): the unpadded side (0.275 m) clears it, the padded (0.325 m) does not
    costs = np.zeros((100, 100), np.uint8)
    costmap = Costmap2D(costs, 0.05, -2.5, -2.5)
    row = int(np.floor((0.31 - costmap.origin_y) / 0.05))
    costs[row, :] = LETHAL
    state = RobotState(Pose(0.0, 0.0, 0.0), v=0.3)
    plan = straight_plan(0.0)
    ok = DWAPlanner(DWAConfig(footprint_padding=0.0)).compute_velocity(state, plan, costmap)
    padded = DWAPlanner(DWAConfig(footprint_padding=0.05)).compute_velocity(state, plan, costmap)
    assert ok.status is PlannerStatus.OK and ok.twist.v > 0.0
    assert padded.status is PlannerStatus.NO_VALID_COMMAND
