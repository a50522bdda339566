"""Simulator: kinematics, collisions, reset/step loop, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.sim import LidarSpec, SimConfig, Simulator, Twist
from ctxnav.sim.collision import collides
from ctxnav.sim.lidar import StaticRayGrid, pack_obstacles
from ctxnav.sim.robot import RobotSpec, RobotState, integrate_unicycle, step_diff_drive
from ctxnav.world.corridor import write_corridor
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OCCUPIED
from ctxnav.world.scenario import Obstacle, Scenario, ScenarioFile, load_scenario
from tests.helpers import box_room


def test_acceleration_and_velocity_limits():
    spec = RobotSpec(max_vel_x=0.8, acc_lim_x=1.0, acc_lim_theta=1.0, max_vel_theta=1.0)
    state = RobotState(Pose(0, 0, 0))
    state = step_diff_drive(state, Twist(5.0, -5.0), spec, 0.05)
    assert (state.v, state.w) == pytest.approx((0.05, -0.05))
    for _ in range(40):
        state = step_diff_drive(state, Twist(5.0, -5.0), spec, 0.05)
    assert (state.v, state.w) == pytest.approx((0.8, -1.0))


_SPEEDS = st.one_of(st.floats(-3.0, 3.0), st.sampled_from([0.0, -0.0, math.nan, 0.05, -0.05, 1.0, -0.3]))


@given(v_cmd=_SPEEDS, w_cmd=_SPEEDS, v=_SPEEDS, w=_SPEEDS)
def test_velocity_clipping_is_min_of_max(v_cmd: float, w_cmd: float, v: float, w: float) -> None:
    spec = RobotSpec()
    got = step_diff_drive(RobotState(Pose(0.0, 0.0, 0.0), v, w), Twist(v_cmd, w_cmd), spec, 0.05)
    dv, dw = spec.acc_lim_x * 0.05, spec.acc_lim_theta * 0.05
    # the reference as first written: builtin min/max (their NaN and signed-zero behaviour included)
    v_ref = min(max(min(max(v_cmd, spec.min_vel_x), spec.max_vel_x), v - dv), v + dv)
    w_ref = min(max(min(max(w_cmd, -spec.max_vel_theta), spec.max_vel_theta), w - dw), w + dw)
    assert repr((got.v, got.w)) == repr((v_ref, w_ref))


def test_unicycle_arc_is_exact():
    # a quarter circle of radius 1: v = 1, w = 1 for pi/2 seconds
    p = integrate_unicycle(Pose(0.0, 0.0, 0.0), 1.0, 1.0, math.pi / 2)
    assert (p.x, p.y, p.yaw) == pytest.approx((1.0, 1.0, math.pi / 2))


def test_footprint_collision_with_walls_and_obstacles():
    grid = StaticRayGrid.from_map(box_room())
    none = pack_obstacles([])
    hl, hw = 0.2, 0.275
    assert not collides(grid, 2.0, 2.0, 0.0, hl, hw, none)
    # the wall's inner face is y = 0.05: the side of the footprint touches it at y = 0.325
    assert not collides(grid, 2.0, 0.33, 0.0, hl, hw, none)
    assert collides(grid, 2.0, 0.32, 0.0, hl, hw, none)
    # rotated 90 degrees the robot is only 0.2 m from its centre to the side
    assert not collides(grid, 2.0, 0.26, math.pi / 2, hl, hw, none)
    cyl = pack_obstacles([Obstacle("cylinder", 3.0, 2.0, 0.4)])
    assert collides(grid, 2.61, 2.0, 0.0, hl, hw, cyl)  # front edge x = 2.81 > 2.8
    assert not collides(grid, 2.59, 2.0, 0.0, hl, hw, cyl)
    box = pack_obstacles([Obstacle("box", 3.0, 2.0, 0.4, math.pi / 4)])
    # the diamond's tip is at x = 3 - 0.2 * sqrt(2) = 2.717
    assert collides(grid, 2.52, 2.0, 0.0, hl, hw, box)
    assert not collides(grid, 2.51, 2.0, 0.0, hl, hw, box)


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    return load_scenario(write_corridor(tmp_path_factory.mktemp("c"), 3, 4))


def test_same_seed_same_episode(corridor):
    def episode(seed):
        sim = Simulator(corridor, SimConfig(lidar=LidarSpec(noise_std_m=0.01)))
        obs, info = sim.reset(seed=seed)
        trace = [obs.scan.ranges.copy()]
        for k in range(50):
            obs, *_ = sim.step(Twist(0.5, 0.3 * math.sin(k / 10)))
            trace.append(obs.scan.ranges.copy())
        return info["obstacles"], np.array(trace), obs.pose

    a, b, c = episode(4), episode(4), episode(5)
    assert a[0] == b[0] and a[2] == b[2]
    np.testing.assert_array_equal(a[1], b[1])
    assert a[0] != c[0]


def test_spawned_obstacles_show_in_lidar_and_collisions_not_in_map(corridor):
    sim = Simulator(corridor)
    sim.reset(seed=1)
    ob = sim.obstacles[0]
    static_before = corridor.grid_map.data.copy()
    col, row = corridor.grid_map.world_to_cell(ob.x, ob.y)
    assert corridor.grid_map.data[row, col] != OCCUPIED
    pose = Pose(ob.x - 1.0, ob.y, 0.0)
    assert sim.scan_at(pose).ranges[360] == pytest.approx(1.0 - (0.5 * ob.size if ob.shape == "cylinder" else
                                                                  _box_front(ob)), abs=1e-6)
    assert sim.collides_at(Pose(ob.x, ob.y, 0.0))
    np.testing.assert_array_equal(static_before, corridor.grid_map.data)


def _box_front(ob):
    # along the x axis through the centre of a square rotated by |yaw| <= pi/4 the face is half / cos(yaw) away
    return 0.5 * ob.size / math.cos(ob.yaw)


def test_collision_terminates_and_stops_the_robot():
    m = box_room()
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(5.5, 2.0, 0.0), goal=(1.0, 2.0, 0.0))
    sim = Simulator(Scenario(spec=spec, grid_map=m))
    sim.reset(seed=0)
    terminated = False
    for _ in range(40):
        obs, _, terminated, _truncated, _ = sim.step(Twist(1.0, 0.0))
        if terminated:
            break
    assert terminated and obs.collision
    assert obs.state.v == 0.0
    assert obs.pose.x + 0.2 <= 5.95 + 0.05


def test_timeout_truncates():
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(2.0, 2.0, 0.0), goal=(5.0, 2.0, 0.0),
                        timeout_s=0.5)
    sim = Simulator(Scenario(spec=spec, grid_map=box_room()))
    sim.reset(seed=0)
    flags = [sim.step(Twist())[3] for _ in range(10)]
    assert flags == [False] * 9 + [True]


def test_reward_is_progress_towards_the_goal():
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(1.0, 2.0, 0.0), goal=(5.0, 2.0, 0.0))
    sim = Simulator(Scenario(spec=spec, grid_map=box_room()))
    sim.reset(seed=0)
    total = sum(sim.step(Twist(0.5, 0.0))[1] for _ in range(20))
    assert total == pytest.approx(sim.state.pose.x - 1.0)
