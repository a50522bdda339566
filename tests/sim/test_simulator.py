"""Simulator: kinematics, polygon contacts, lidar pose, reset/step loop, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.sim import SimSettings, Simulator, Twist
from ctxnav.sim.collision import collides
from ctxnav.sim.lidar import StaticRayGrid, pack_obstacles
from ctxnav.sim.robot import RobotState, integrate_unicycle, step_diff_drive
from ctxnav.world.corridor import write_corridor
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OCCUPIED
from ctxnav.world.robot import RobotDescription, RobotLimits, default_robot
from ctxnav.world.scenario import Obstacle, Scenario, ScenarioFile, load_scenario
from tests.helpers import box_room

BOXER = default_robot()  # nose 0.525 m ahead of base_link, tail 0.22 m behind, 0.275 m to each side
VERTS = BOXER.polygon.vertices
CIRC = BOXER.polygon.circumscribed_radius_m


def _room_sim(start: tuple[float, float, float], robot: RobotDescription = BOXER,
              obstacles: list[Obstacle] | None = None) -> Simulator:
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=start, goal=(1.0, 2.0, 0.0))
    sim = Simulator(Scenario(spec=spec, grid_map=box_room()), SimSettings(robot=robot))
    sim.reset(seed=0, options={"obstacles": obstacles or []})
    return sim


def test_acceleration_and_velocity_limits():
    spec = RobotLimits(max_vel_x=0.8, acc_lim_x=1.0, acc_lim_theta=1.0, max_vel_theta=1.0)
    state = RobotState(Pose(0, 0, 0))
    state = step_diff_drive(state, Twist(5.0, -5.0), spec, 0.05)
    assert (state.v, state.w) == pytest.approx((0.05, -0.05))
    for _ in range(40):
        state = step_diff_drive(state, Twist(5.0, -5.0), spec, 0.05)
    assert (state.v, state.w) == pytest.approx((0.8, -1.0))


_SPEEDS = st.one_of(st.floats(-3.0, 3.0), st.sampled_from([0.0, -0.0, math.nan, 0.05, -0.05, 1.0, -0.3]))


@given(v_cmd=_SPEEDS, w_cmd=_SPEEDS, v=_SPEEDS, w=_SPEEDS)
def test_velocity_clipping_is_min_of_max(v_cmd: float, w_cmd: float, v: float, w: float) -> None:
    spec = RobotLimits(min_vel_x=-0.3)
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


def test_polygon_contact_with_walls_and_obstacles():
    grid = StaticRayGrid.from_map(box_room())
    none = pack_obstacles([])
    assert not collides(grid, 2.0, 2.0, 0.0, VERTS, CIRC, none)
    # the wall's inner face is y = 0.05: the side of the footprint touches it at y = 0.325
    assert not collides(grid, 2.0, 0.33, 0.0, VERTS, CIRC, none)
    assert collides(grid, 2.0, 0.32, 0.0, VERTS, CIRC, none)
    # facing the wall (yaw -pi/2) the nose is 0.525 m from base_link; facing away the tail 0.22 m
    assert not collides(grid, 2.0, 0.58, -math.pi / 2, VERTS, CIRC, none)
    assert collides(grid, 2.0, 0.57, -math.pi / 2, VERTS, CIRC, none)
    assert not collides(grid, 2.0, 0.28, math.pi / 2, VERTS, CIRC, none)
    assert collides(grid, 2.0, 0.26, math.pi / 2, VERTS, CIRC, none)
    cyl = pack_obstacles([Obstacle("cylinder", 3.0, 2.0, 0.4)])
    # nose at x + 0.525 against the cylinder's face at 2.8
    assert collides(grid, 2.28, 2.0, 0.0, VERTS, CIRC, cyl)
    assert not collides(grid, 2.27, 2.0, 0.0, VERTS, CIRC, cyl)
    # behind the robot the tail is only 0.22 m away: the cylinder's face at 3.2
    assert collides(grid, 3.41, 2.0, 0.0, VERTS, CIRC, cyl)
    assert not collides(grid, 3.43, 2.0, 0.0, VERTS, CIRC, cyl)
    # a cylinder diagonally ahead of the nose corner (0.525, 0.275), its centre 0.3 m from the corner
    cx, cy = 2.0 + 0.525 + 0.3 / math.sqrt(2.0), 2.0 + 0.275 + 0.3 / math.sqrt(2.0)
    assert collides(grid, 2.0, 2.0, 0.0, VERTS, CIRC, pack_obstacles([Obstacle("cylinder", cx, cy, 0.62)]))
    assert not collides(grid, 2.0, 2.0, 0.0, VERTS, CIRC, pack_obstacles([Obstacle("cylinder", cx, cy, 0.58)]))
    box = pack_obstacles([Obstacle("box", 3.0, 2.0, 0.4, math.pi / 4)])
    # the diamond's tip is at x = 3 - 0.2 * sqrt(2) = 2.717: the nose reaches it from x = 2.192
    assert collides(grid, 2.20, 2.0, 0.0, VERTS, CIRC, box)
    assert not collides(grid, 2.18, 2.0, 0.0, VERTS, CIRC, box)


def test_far_from_walls_the_distance_field_shortcut_agrees_with_the_exact_test():
    grid = StaticRayGrid.from_map(box_room())
    none = pack_obstacles([])
    rng = np.random.default_rng(0)
    for _ in range(300):
        x, y, yaw = rng.uniform(0.0, 6.0), rng.uniform(0.0, 4.0), rng.uniform(-math.pi, math.pi)
        world = BOXER.polygon.transformed(x, y, yaw)
        # exact reference: the footprint touches a wall iff it leaves the free interior [0.05, 5.95] x [0.05, 3.95]
        inside = (world[:, 0].min() > 0.05 and world[:, 0].max() < 5.95 and world[:, 1].min() > 0.05
                  and world[:, 1].max() < 3.95)
        margin = min(abs(world[:, 0].min() - 0.05), abs(world[:, 0].max() - 5.95), abs(world[:, 1].min() - 0.05),
                     abs(world[:, 1].max() - 3.95))
        if margin > 1e-9:
            assert collides(grid, x, y, yaw, VERTS, CIRC, none) == (not inside)


def test_the_robot_driven_at_a_wall_stops_at_the_last_free_pose_and_stays():
    sim = _room_sim((4.5, 2.0, 0.0))
    poses = []
    for _ in range(60):
        obs, _, terminated, _, _ = sim.step(Twist(1.0, 0.0))
        assert not terminated
        poses.append(obs.pose)
        if obs.contact:
            break
    assert obs.contact and obs.state.v == 0.0 and obs.state.w == 0.0
    stop = obs.pose
    # the nose (0.525 m ahead) is free and within one sweep step (0.025 m) of the wall face at x = 5.95
    assert 5.95 - 0.025 - 1e-9 <= stop.x + 0.525 <= 5.95
    assert not sim.collides_at(stop)
    for _ in range(20):
        obs, _, terminated, _, _ = sim.step(Twist(1.0, 0.0))
        assert obs.contact and not terminated and obs.pose == stop and obs.state.v == 0.0
    # backing away is free: the contact ends and the robot moves
    for _ in range(10):
        obs, *_ = sim.step(Twist(-0.5, 0.0))
    assert not obs.contact and obs.pose.x < stop.x


def test_a_robot_at_a_side_wall_can_turn_back_or_drive_along_it():
    # the right side 5 mm from the wall face y = 0.05: turning left swings the rear right corner
    # (-0.22, -0.275) down into the wall after about 0.023 rad
    sim = _room_sim((3.0, 0.33, 0.0))
    for _ in range(20):
        obs, *_ = sim.step(Twist(0.0, 1.0))
        if obs.contact:
            break
    assert obs.contact and obs.state.w == 0.0 and 0.0 < obs.pose.yaw < 0.0231
    # commanded on, it creeps into what is left of the gap but never into the wall
    contacts = 0
    for _ in range(20):
        obs, *_ = sim.step(Twist(0.0, 1.0))
        contacts += obs.contact
        assert not sim.collides_at(obs.pose) and obs.pose.yaw < 0.0231
    assert contacts >= 10
    blocked = obs.pose
    # turning back lifts the corner off the wall
    obs, *_ = sim.step(Twist(0.0, -1.0))
    assert not obs.contact and obs.pose.yaw < blocked.yaw
    sim2 = _room_sim((3.0, 0.33, 0.0))
    for _ in range(10):
        obs, *_ = sim2.step(Twist(0.5, 0.0))
    assert not obs.contact and obs.pose.x > 3.0


def test_a_fast_robot_does_not_tunnel_through_a_thin_cylinder():
    fast = BOXER.model_copy(update={"limits": RobotLimits(max_vel_x=2.0, acc_lim_x=100.0)})
    thin = Obstacle("cylinder", 3.0, 2.0, 0.02)
    sim = _room_sim((1.0, 2.0, 0.0), fast, [thin])
    for _ in range(60):
        obs, *_ = sim.step(Twist(2.0, 0.0))
    # at 2 m/s a step moves 0.1 m, five times the cylinder's diameter: it still stops at the cylinder
    assert obs.contact and obs.state.v == 0.0
    assert 2.99 - 0.525 - 0.011 <= obs.pose.x <= 2.99 - 0.525


def test_the_lidar_is_cast_from_its_mount_pose():
    sim = _room_sim((3.0, 2.0, 0.0))
    obs, _ = sim.reset(seed=0, options={"obstacles": []})
    assert obs.scan.origin == Pose(3.44, 2.0, 0.0)
    # the beam straight ahead starts 0.44 m ahead of base_link: 5.95 - 3.44
    assert obs.scan.ranges[360] == pytest.approx(5.95 - 3.44, abs=1e-9)
    turned = sim.scan_at(Pose(3.0, 2.0, math.pi / 2))
    assert turned.origin.x == pytest.approx(3.0) and turned.origin.y == pytest.approx(2.44)
    assert turned.ranges[360] == pytest.approx(3.95 - 2.44, abs=1e-9)
    assert sim.lidar.spec.beams == BOXER.lidar.beams and sim.lidar.spec.fov_rad == BOXER.lidar.fov_rad


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    return load_scenario(write_corridor(tmp_path_factory.mktemp("c"), 3, 4))


def test_same_seed_same_episode(corridor):
    def episode(seed):
        sim = Simulator(corridor, SimSettings(lidar_noise_std_m=0.01))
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


def test_spawned_obstacles_show_in_lidar_and_contacts_not_in_map(corridor):
    sim = Simulator(corridor)
    sim.reset(seed=1)
    ob = sim.obstacles[0]
    static_before = corridor.grid_map.data.copy()
    col, row = corridor.grid_map.world_to_cell(ob.x, ob.y)
    assert corridor.grid_map.data[row, col] != OCCUPIED
    pose = Pose(ob.x - 1.0 - 0.44, ob.y, 0.0)  # the lidar 1 m from the obstacle's centre
    assert sim.scan_at(pose).ranges[360] == pytest.approx(1.0 - (0.5 * ob.size if ob.shape == "cylinder" else
                                                                  _box_front(ob)), abs=1e-6)
    assert sim.collides_at(Pose(ob.x, ob.y, 0.0))
    np.testing.assert_array_equal(static_before, corridor.grid_map.data)


def _box_front(ob):
    # along the x axis through the centre of a square rotated by |yaw| <= pi/4 the face is half / cos(yaw) away
    return 0.5 * ob.size / math.cos(ob.yaw)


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
