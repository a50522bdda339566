"""Scenarios: validation, spawning and the corridor / store generators."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxnav.world.corridor import corridor_obstacle_count, write_corridor
from ctxnav.world.errors import ScenarioError
from ctxnav.world.occupancy import OCCUPIED
from ctxnav.world.robot import default_robot
from ctxnav.world.scenario import load_scenario, path_exists
from ctxnav.world.store import AREA1, AREA2, write_store
from tests.helpers import ROOM_SCENARIO, box_room, write_room_scenario

BOXER = default_robot().polygon


def test_room_scenario_loads(tmp_path):
    sc = load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO))
    assert sc.name == "room"
    assert (sc.start.x, sc.goal.x, sc.spec.goal_tolerance) == (1.0, 5.0, 0.5)


@pytest.mark.parametrize(("change", "match"), [
    (("version: 1", "version: 3"), "field 'version'"),
    (("start: [1.0, 2.0, 0.0]", "start: [1.0, two, 0.0]"), "field 'start.1'"),
    (("start: [1.0, 2.0, 0.0]", "start: [1.0, 2.0]"), "field 'start.2': Field required"),
    (("timeout_s: 30", "timeout_s: -1"), "field 'timeout_s'"),
    (("obstacles: []", "obstacles: [{area: [3, 1, 2, 3], count: 1}]"), "field 'obstacles.0.area'"),
    (("obstacles: []", "obstacles: [{area: [2, 1, 3, 3], count: 1, size: [0.5, 0.2]}]"),
     "field 'obstacles.0.size'"),
    (("name: room", "name: room\ncolour: red"), "field 'colour'"),
    (("map: map.yaml", "map: other.yaml"), "field 'map': .*cannot read map file"),
    (("start: [1.0, 2.0, 0.0]", "start: [0.02, 2.0, 0.0]"), "field 'start': .*inside an obstacle"),
    (("goal: [5.0, 2.0, 0.0]", "goal: [9.0, 2.0, 0.0]"), "field 'goal': .*outside the map"),
    (("version: 1", "version: [1"), "malformed YAML"),
])
def test_bad_scenarios_name_the_field(tmp_path, change, match):
    body = ROOM_SCENARIO.replace(*change)
    assert body != ROOM_SCENARIO
    with pytest.raises(ScenarioError, match=match):
        load_scenario(write_room_scenario(tmp_path, body))


def test_unreachable_goal_is_rejected(tmp_path):
    walled = box_room()
    walled.data[:, 60] = OCCUPIED  # a wall across the room at x = 3 m
    with pytest.raises(ScenarioError, match="field 'goal': unreachable"):
        load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO, walled))


def test_gap_narrower_than_the_robot_is_unreachable(tmp_path):
    m = box_room()
    m.data[:, 60] = OCCUPIED
    m.data[35:45, 60] = 0  # a 0.5 m gap: narrower than the 0.55 m footprint
    assert not path_exists(m, *_poses(), BOXER)
    m.data[30:50, 60] = 0  # a 1.0 m gap
    assert path_exists(m, *_poses(), BOXER)


def _poses():
    from ctxnav.world.geometry import Pose
    return Pose(1.0, 2.0), Pose(5.0, 2.0)


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(tmp_path / "nothing.yaml")


@pytest.mark.parametrize(("width", "clutter"), [(4, 8), (4, 4), (3, 8), (3, 4)])
def test_corridor_counts_spacing_and_keep_out(tmp_path, width, clutter):
    sc = load_scenario(write_corridor(tmp_path, width, clutter))
    assert sc.spec.obstacles[0].count == corridor_obstacle_count(width, clutter) == int(width * 21 / clutter)
    assert sc.spec.timeout_s == 60 and sc.spec.goal_tolerance == 1.0
    assert sc.goal.x - sc.start.x == 26.0
    for seed in range(3):
        obs = sc.spawn_obstacles(np.random.default_rng(seed))
        assert len(obs) == int(width * 21 / clutter)
        assert [o.shape for o in obs[:4]] == ["cylinder", "box", "cylinder", "box"]
        for i, a in enumerate(obs):
            assert 0.3 <= a.size <= 0.6
            assert abs(a.y) <= width / 2
            for b in obs[i + 1:]:
                assert math.hypot(a.x - b.x, a.y - b.y) >= 1.4
            for p in (sc.start, sc.goal):
                # never on the footprint at the start or the goal, nor within 0.1 m of it
                assert not a.overlaps(BOXER.padded(0.1).transformed(p.x, p.y, p.yaw))
        assert path_exists(sc.grid_map, sc.start, sc.goal, BOXER, obs)


def test_spawning_is_reproducible(tmp_path):
    sc = load_scenario(write_corridor(tmp_path, 3, 4))
    a = sc.spawn_obstacles(np.random.default_rng(11))
    b = sc.spawn_obstacles(np.random.default_rng(11))
    c = sc.spawn_obstacles(np.random.default_rng(12))
    assert a == b
    assert a != c


def test_generators_are_byte_reproducible(tmp_path):
    write_corridor(tmp_path / "a", 4, 8)
    write_corridor(tmp_path / "b", 4, 8)
    for name in ("scenario.yaml", "map.yaml", "map.pgm"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_corridor_has_shelves_on_both_sides(tmp_path):
    sc = load_scenario(write_corridor(tmp_path, 3, 8))
    m = sc.grid_map
    for y in (1.55, -1.55):  # just beyond the shelf faces at +-1.5 m
        col, row = m.world_to_cell(12.0, y)
        assert m.data[row, col] == OCCUPIED
    col, row = m.world_to_cell(12.0, 1.45)
    assert m.data[row, col] == 0


@pytest.mark.parametrize(("mission", "areas"), [(1, [AREA1]), (2, [AREA2]), (3, [AREA1, AREA2])])
def test_store_missions_clutter_their_areas(tmp_path, mission, areas):
    sc = load_scenario(write_store(tmp_path, mission))
    assert [tuple(a.area) for a in sc.spec.obstacles] == areas
    assert (sc.start.x, sc.start.y, sc.goal.x, sc.goal.y) == (0.0, 0.0, 21.0, 0.0)
    assert sc.spec.timeout_s == 180
    obs = sc.spawn_obstacles(np.random.default_rng(0))
    assert len(obs) == sum(a.count for a in sc.spec.obstacles)
    for o in obs:
        assert any(a[0] <= o.x <= a[2] and a[1] <= o.y <= a[3] for a in areas)


def test_overfull_area_is_a_clear_error(tmp_path):
    # 1.4 m apart, centres in a 1 x 2 m area: 4 pass the packing bound, at most 2 can be placed
    body = ROOM_SCENARIO.replace("obstacles: []", "obstacles: [{area: [2, 1, 3, 3], count: 4}]")
    sc = load_scenario(write_room_scenario(tmp_path, body))
    with pytest.raises(ScenarioError, match=r"field 'obstacles\[0\]': cannot place 4 obstacles"):
        sc.spawn_obstacles(np.random.default_rng(0))


def test_area_count_beyond_the_packing_bound_is_rejected_at_load(tmp_path):
    # hexagonal packing of 1.4 m discs over (1 + 1.4) x (2 + 1.4) m: 0.9069 * 8.16 / 1.5394 = 4.8 -> at most 4
    body = ROOM_SCENARIO.replace("obstacles: []", "obstacles: [{area: [2, 1, 3, 3], count: 5}]")
    with pytest.raises(ScenarioError, match=r"field 'obstacles.0': 5 obstacles do not fit .* \(at most 4;"):
        load_scenario(write_room_scenario(tmp_path, body))


def test_blocking_layouts_are_redrawn_then_rejected(tmp_path):
    # a narrow room where a few obstacles always block the way
    m = box_room(6.0, 1.2)
    body = ROOM_SCENARIO.replace("start: [1.0, 2.0, 0.0]", "start: [0.6, 0.6, 0.0]").replace(
        "goal: [5.0, 2.0, 0.0]", "goal: [5.4, 0.6, 0.0]").replace(
        "obstacles: []", "obstacles: [{area: [2.0, 0.4, 4.0, 0.8], count: 2, min_separation: 0.5}]")
    sc = load_scenario(write_room_scenario(tmp_path, body, m))
    with pytest.raises(ScenarioError, match="no draw out of 50 leaves a footprint-wide path"):
        sc.spawn_obstacles(np.random.default_rng(0))


def test_keep_out_uses_the_polygon_at_the_start_and_goal_pose():
    from ctxnav.world.scenario import Obstacle

    start = BOXER.padded(0.1).transformed(1.0, 2.0, 0.0)  # nose + 0.1 at x = 1.625, tail - 0.1 at 0.68
    assert Obstacle("cylinder", 1.82, 2.0, 0.4).overlaps(start)  # its face at 1.62
    assert not Obstacle("cylinder", 1.83, 2.0, 0.4).overlaps(start)  # its face at 1.63
    # behind, the tail is nearer base_link: a cylinder 0.5 m behind touches, one 0.5 m ahead does not
    assert Obstacle("cylinder", 0.5, 2.0, 0.4).overlaps(start)
    assert not Obstacle("cylinder", 1.5 + 0.525, 2.0, 0.4).overlaps(start)
    # a box whose corner points at the nose
    assert Obstacle("box", 1.625 + 0.2 * math.sqrt(2.0) - 0.01, 2.0, 0.4, math.pi / 4).overlaps(start)
    assert not Obstacle("box", 1.625 + 0.2 * math.sqrt(2.0) + 0.01, 2.0, 0.4, math.pi / 4).overlaps(start)
