"""Scenario version 2: fixed obstacles (sensed or static), their validation, and the stricter checks of every file."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.nav.configs import load_configurations
from ctxnav.nav.mission import MissionRunner
from ctxnav.sim import Simulator, Twist
from ctxnav.world.errors import ScenarioError
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OCCUPIED
from ctxnav.world.scenario import load_scenario, save_scenario
from tests.helpers import ROOM_SCENARIO, box_room, write_room_scenario

# the room is 6 x 4 m; the robot starts at (1, 2) facing +x; the Boxer's lidar sits 0.44 m ahead of base_link
V2 = ROOM_SCENARIO.replace("version: 1", "version: 2")


def _load(tmp_path, fixed: str, body: str = V2, grid=None):
    return load_scenario(write_room_scenario(tmp_path, body + fixed + "\n", grid))


def _ahead(sim: Simulator, pose: Pose) -> float:
    """Return the range of the beam closest to straight ahead."""
    scan = sim.scan_at(pose)
    angles = scan.angle_min_rad + scan.angle_increment_rad * np.arange(scan.ranges.size)
    return float(scan.ranges[np.argmin(np.abs(angles))])


def test_fixed_obstacles_become_the_simulators_pieces(tmp_path):
    sc = _load(tmp_path, """fixed_obstacles:
  - {shape: cylinder, x: 3.0, y: 3.3, radius: 0.2}
  - {shape: box, x: 4.0, y: 0.7, size: [0.4, 0.4], yaw: 0.3}
  - {shape: box, x: 3.0, y: 0.7, size: [1.0, 0.2]}
  - {shape: polygon, x: 5.0, y: 3.2, points: [[0, 0], [0.4, 0], [0, 0.3]]}
""")
    pieces = sc.spawn_obstacles(np.random.default_rng(0))
    assert [p.shape for p in pieces] == ["cylinder", "box"] + ["segment"] * 4 + ["segment"] * 3
    assert (pieces[0].x, pieces[0].y, pieces[0].size) == (3.0, 3.3, 0.4)
    assert (pieces[1].size, pieces[1].yaw) == (0.4, 0.3)
    # the rectangle's bottom edge: from (2.5, 0.6) to (3.5, 0.6)
    assert (pieces[2].x, pieces[2].y, pieces[2].size, pieces[2].yaw) == pytest.approx((3.0, 0.6, 1.0, 0.0))
    # the triangle's hypotenuse: (5.4, 3.2) to (5.0, 3.5), 0.5 m long
    assert pieces[7].size == pytest.approx(0.5)
    assert (pieces[7].x, pieces[7].y) == pytest.approx((5.2, 3.35))


def test_the_lidar_sees_a_fixed_rectangle_and_a_polygon_where_they_are(tmp_path):
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: box, x: 3.5, y: 2.0, size: [1.0, 2.0]}\n")
    sim = Simulator(sc)
    sim.reset(seed=0)
    # the box's face at x = 3.0; the lidar at x = 1.44
    assert _ahead(sim, Pose(1.0, 2.0, 0.0)) == pytest.approx(1.56, abs=1e-9)
    # a triangle with its tip towards the robot: vertex (2.5, 2.0)
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: polygon, x: 2.5, y: 2.0, yaw: 3.141592653589793, "
                         "points: [[0, 0], [-1, -0.5], [-1, 0.5]]}\n")
    sim = Simulator(sc)
    sim.reset(seed=0)
    assert _ahead(sim, Pose(1.0, 2.0, 0.0)) == pytest.approx(1.06, abs=1e-6)


def test_driving_into_a_fixed_rectangle_is_a_contact(tmp_path):
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: box, x: 2.2, y: 2.0, size: [0.3, 1.0]}\n")
    sim = Simulator(sc)
    sim.reset(seed=0)
    contact = False
    for _ in range(60):
        obs, *_ = sim.step(Twist(0.5, 0.0))
        contact |= obs.contact
    assert contact
    # the nose (0.525 m ahead) stops at the face x = 2.05, within one sweep step
    assert 2.05 - 0.525 - 0.03 <= sim.state.pose.x <= 2.05 - 0.525


def test_static_fixed_obstacles_are_in_the_map_and_not_sensed_pieces(tmp_path):
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: cylinder, x: 3.0, y: 3.2, radius: 0.3, static: true}\n"
                         "  - {shape: cylinder, x: 4.0, y: 0.8, radius: 0.2}\n")
    assert [p.x for p in sc.spawn_obstacles(np.random.default_rng(0))] == [4.0]
    col, row = sc.grid_map.world_to_cell(3.0, 3.2)
    assert sc.grid_map.data[row, col] == OCCUPIED
    col, row = sc.grid_map.world_to_cell(4.0, 0.8)
    assert sc.grid_map.data[row, col] != OCCUPIED
    # the scenario-level flag puts every fixed obstacle into the map
    body = V2.replace("obstacles: []", "obstacles: []\nfixed_obstacles_static: true")
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: box, x: 4.0, y: 0.8, size: [0.4, 0.6]}\n", body)
    assert sc.spawn_obstacles(np.random.default_rng(0)) == []
    col, row = sc.grid_map.world_to_cell(4.15, 1.05)
    assert sc.grid_map.data[row, col] == OCCUPIED


def test_spawned_obstacles_keep_clear_of_fixed_ones(tmp_path):
    # the box covers x 2.2..3.8, y 0.4..1.6 of the area x 2.0..4.0: only its fringes are free
    body = V2.replace("obstacles: []", "obstacles: [{area: [2.0, 0.4, 4.0, 1.6], count: 1, size: [0.2, 0.2], "
                                       "min_separation: 0}]")
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: box, x: 3.0, y: 1.0, size: [1.6, 1.2]}\n", body)
    for seed in range(10):
        pieces = sc.spawn_obstacles(np.random.default_rng(seed))
        assert [p.shape for p in pieces[:4]] == ["segment"] * 4
        (spawned,) = pieces[4:]
        # a 0.1 m radius keeps its centre 0.1 m off the box (within half a 0.05 m cell)
        assert spawned.x <= 2.2 - 0.1 + 0.025 or spawned.x >= 3.8 + 0.1 - 0.025


def test_fixed_wall_across_the_room_makes_the_goal_unreachable(tmp_path):
    with pytest.raises(ScenarioError, match=r"field 'goal': unreachable .* with the fixed obstacles"):
        _load(tmp_path, "fixed_obstacles:\n  - {shape: box, x: 3.0, y: 2.0, size: [0.2, 4.0]}\n")


@pytest.mark.parametrize(("fixed", "match"), [
    ("[{shape: cylinder, x: 5.9, y: 2.0, radius: 0.2}]", r"field 'fixed_obstacles.0': the cylinder at \(5.9, 2\) "
                                                          "reaches outside the map"),
    ("[{shape: cylinder, x: 3, y: 3, radius: 0.1}, {shape: box, x: 1.2, y: 2.0, size: [0.2, 0.2]}]",
     r"field 'fixed_obstacles.1': the box at \(1.2, 2\) overlaps the robot's footprint at the start"),
    ("[{shape: polygon, points: [[4.8, 1.9], [5.2, 1.9], [5, 2.1]]}]",
     "field 'fixed_obstacles.0': the polygon .* at the goal"),
    ("[{shape: cylinder, x: 3, y: 3, radius: 0}]", "field 'fixed_obstacles.0.cylinder.radius'"),
    ("[{shape: cylinder, x: .nan, y: 3, radius: 0.1}]", "field 'fixed_obstacles.0.cylinder.x'"),
    ("[{shape: box, x: 3, y: 3, size: [0.2, -1]}]", "field 'fixed_obstacles.0.box.size'"),
    ("[{shape: box, x: 3, y: 3, size: [0.2, .inf]}]", "field 'fixed_obstacles.0.box.size.1'"),
    ("[{shape: polygon, points: [[0, 0], [1, 1], [1, 0], [0, 1]]}]", "polygon is self-intersecting"),
    ("[{shape: sphere, x: 3, y: 3}]", "field 'fixed_obstacles.0'"),
])
def test_bad_fixed_obstacles_name_their_index(tmp_path, fixed, match):
    with pytest.raises(ScenarioError, match=match):
        _load(tmp_path, f"fixed_obstacles: {fixed}")


@pytest.mark.parametrize(("change", "match"), [
    (("obstacles: []", "obstacles: []\nfixed_obstacles: [{shape: cylinder, x: 3, y: 3, radius: 0.1}]"),
     "fixed_obstacles need version: 2"),
    (("obstacles: []", "obstacles: []\npedestrians: [{waypoints: [[1, 1], [2, 2]]}]"),
     "field 'pedestrians': pedestrians are not supported yet"),
    (("goal_tolerance: 0.5", "goal_tolerance: .inf"), "field 'goal_tolerance'"),
    (("timeout_s: 30", "timeout_s: .nan"), "field 'timeout_s'"),
    (("obstacles: []", "obstacles: [{area: [2, 1, .inf, 3], count: 1}]"), "field 'obstacles.0.area.2'"),
    (("obstacles: []", "obstacles: [{area: [2, 1, 3, 3], count: 1, size: [0.2, .nan]}]"),
     "field 'obstacles.0.size.1'"),
    (("obstacles: []", "obstacles: [{area: [1, 1, 5, 3], count: 1000000, min_separation: 0}]"),
     r"field 'obstacles.0': 1000000 obstacles do not fit in the 4 × 2 m area at 0.3 m spacing"),
])
def test_stricter_checks_of_every_scenario_file(tmp_path, change, match):
    body = ROOM_SCENARIO.replace(*change)
    assert body != ROOM_SCENARIO
    with pytest.raises(ScenarioError, match=match):
        load_scenario(write_room_scenario(tmp_path, body))


def test_a_map_with_a_non_finite_origin_is_rejected(tmp_path):
    path = write_room_scenario(tmp_path, ROOM_SCENARIO)
    meta = (tmp_path / "map.yaml").read_text().replace("- 0.0\n- 0.0\n- 0.0", "- 0.0\n- 0.0\n- .inf")
    assert ".inf" in meta
    (tmp_path / "map.yaml").write_text(meta)
    with pytest.raises(ScenarioError, match=r"field 'map': .*'origin' must be a list \[x, y, yaw\] of finite numbers"):
        load_scenario(path)


def test_a_version_2_file_round_trips(tmp_path):
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: box, x: 4.0, y: 0.8, yaw: 0.2, size: [0.4, 0.6]}\n"
                         "  - {shape: cylinder, x: 3.0, y: 3.2, radius: 0.3, static: true, name: bin}\n")
    again = save_scenario(sc.spec, tmp_path / "again.yaml")
    text = again.read_text()
    assert "- {shape: cylinder, x: 3.0, y: 3.2, name: bin, static: true, radius: 0.3}" in text
    assert load_scenario(again).spec == sc.spec


def test_a_mission_drives_around_fixed_obstacles_it_learns_from_the_lidar(tmp_path):
    # a box in the way, unknown to the global planner until the lidar sees it
    grid = box_room(8.0, 4.0)
    body = V2.replace("goal: [5.0, 2.0, 0.0]", "goal: [7.0, 2.0, 0.0]")
    sc = load_scenario(write_room_scenario(
        tmp_path, body.replace("obstacles: []", "obstacles: []\nfixed_obstacles: [{shape: box, x: 3.5, y: 2.2, "
                                                "size: [0.6, 1.0], yaw: 0.2}]"), grid))
    assert not sc.grid_map.occupied_mask()[sc.grid_map.world_to_cell(3.5, 2.2)[::-1]]
    result = MissionRunner(sc, load_configurations()).run("dwa_v1_a0_b0", seed=0)
    assert result.outcome == "reached" and not result.contact
    xy = np.array([[r["x"], r["y"]] for r in result.rows])
    # it went past the box, to one side of it
    assert xy[:, 0].max() > 6.4
    near = xy[np.abs(xy[:, 0] - 3.5) < 0.3]
    assert near.size and np.all(np.abs(near[:, 1] - 2.2) > 0.5)
    assert math.isfinite(result.time_s)


def test_polygon_cells_fill_the_inside(tmp_path):
    sc = _load(tmp_path, "fixed_obstacles:\n  - {shape: polygon, static: true, points: [[3, 1], [4, 1], [4, 3], "
                         "[3.5, 2], [3, 3]]}\n")
    occ = sc.grid_map.occupied_mask()
    inside = [(3.2, 1.5), (3.8, 2.5), (3.5, 1.2)]
    outside = [(3.5, 2.6), (2.8, 2.0), (4.2, 2.0)]  # the notch above (3.5, 2) is outside
    assert all(occ[sc.grid_map.world_to_cell(x, y)[::-1]] for x, y in inside)
    assert not any(occ[sc.grid_map.world_to_cell(x, y)[::-1]] for x, y in outside)


@functools.cache
def _room_lidar():
    """Return a lidar in a 12 x 12 m room (built once: the ray grid costs a distance transform)."""
    from ctxnav.sim.lidar import Lidar, LidarSpec, StaticRayGrid

    return Lidar(StaticRayGrid.from_map(box_room(12.0, 12.0)), LidarSpec())


@settings(max_examples=40)
@given(x=st.floats(0.5, 11.5), y=st.floats(0.5, 11.5), heading=st.floats(-math.pi, math.pi),
       side=st.floats(0.2, 1.5), box_yaw=st.floats(-math.pi, math.pi))
def test_a_square_as_four_segments_scans_like_the_square_box(x, y, heading, side, box_yaw):
    from ctxnav.sim.lidar import pack_obstacles
    from ctxnav.world.scenario import FixedPolygon, Obstacle

    cx, cy = 6.0, 6.0
    if math.hypot(x - cx, y - cy) < side:  # the sensor outside the square's bounding circle
        return
    square = Obstacle("box", cx, cy, side, box_yaw)
    h = 0.5 * side
    ring = FixedPolygon(shape="polygon", x=cx, y=cy, yaw=box_yaw, points=[(-h, -h), (h, -h), (h, h), (-h, h)])
    lidar = _room_lidar()
    as_box = lidar.scan(x, y, heading, pack_obstacles([square])).ranges
    as_ring = lidar.scan(x, y, heading, pack_obstacles(ring.pieces())).ranges
    # equal except at beams grazing a corner, where one slab test and two segment tests round differently
    assert np.mean(np.isclose(as_box, as_ring, atol=1e-9, rtol=0)) >= 0.99
    finite = np.isfinite(as_box) & np.isfinite(as_ring)
    assert np.allclose(as_box[finite], as_ring[finite], atol=1e-6)


@pytest.mark.parametrize(("args", "message"), [
    (["--width", "nan", "--clutter", "4"], "error: --width: must be a finite number > 0.6 m, got nan"),
    (["--width", "inf", "--clutter", "4"], "error: --width: must be a finite number > 0.6 m, got inf"),
    (["--width", "3", "--clutter", "1e-9"], "error: --clutter: 1e-09 m² per obstacle gives 62999999999 obstacles"),
    (["--width", "3", "--clutter", "nan"], "error: --clutter: must be a finite number > 0 m² per obstacle"),
])
def test_corridor_options_are_checked(tmp_path, args, message):
    from typer.testing import CliRunner

    from ctxnav.cli import app

    res = CliRunner().invoke(app, ["scenario", "corridor", *args, "--out", str(tmp_path / "c")])
    assert res.exit_code == 2 and res.output.startswith(message) and res.output.count("\n") == 1
    assert not (tmp_path / "c").exists()


def test_generated_fields_are_reachable_v2_worlds(tmp_path):
    from ctxnav.world.field import write_fields

    paths = write_fields(tmp_path, 2, seed=3, length_m=4.0, width_m=3.0, obstacles=6)
    assert [p.parent.name for p in paths] == ["field_000", "field_001"]
    worlds = [load_scenario(p) for p in paths]  # loading checks reachability and the fixed obstacles
    assert all(len(w.spec.fixed_obstacles) == 6 and w.spec.version == 2 for w in worlds)
    assert worlds[0].spec.fixed_obstacles != worlds[1].spec.fixed_obstacles
    again = write_fields(tmp_path / "again", 2, seed=3, length_m=4.0, width_m=3.0, obstacles=6)
    assert again[0].read_text() == paths[0].read_text()  # same seed, same worlds
    with pytest.raises(ScenarioError, match="--width: must be a finite number > 0"):
        write_fields(tmp_path, 1, width_m=math.inf)
