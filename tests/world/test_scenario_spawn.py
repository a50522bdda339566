"""Fast spawning: the windowed reachability check and cached distance field equal the full-map computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from ctxnav.world.corridor import write_corridor
from ctxnav.world.errors import ScenarioError
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OCCUPIED, OccupancyMap
from ctxnav.world.robot import default_robot
from ctxnav.world.scenario import (
    Obstacle,
    _blocked_by_obstacles,
    load_scenario,
    path_exists,
    path_exists_numpy,
    rasterize_obstacles,
)
from ctxnav.world.store import write_store
from tests.helpers import ROOM_SCENARIO, box_room, write_room_scenario

BOXER = default_robot().polygon

obstacles_st = st.lists(st.builds(
    Obstacle, shape=st.sampled_from(["cylinder", "box"]), x=st.floats(-0.5, 4.5), y=st.floats(-0.5, 2.5),
    size=st.floats(0.05, 0.9), yaw=st.floats(-math.pi / 4, math.pi / 4)), max_size=7)


def _walled_room(wall_x: float, gap: tuple[float, float], origin: tuple[float, float, float]) -> OccupancyMap:
    """Return a 4 m x 2 m room with a wall across it at ``wall_x`` that has a gap [gap[0], gap[1]] in y."""
    m = box_room(4.0, 2.0, origin=origin)
    col = int(wall_x / m.resolution)
    m.data[:, col] = OCCUPIED
    m.data[int(gap[0] / m.resolution):int(gap[1] / m.resolution) + 1, col] = 0
    return m


@settings(max_examples=80, deadline=None)
@given(obstacles=obstacles_st, width=st.floats(0.1, 0.8), wall_x=st.floats(1.5, 2.5),
       gap_lo=st.floats(0.1, 1.5), gap_len=st.floats(0.0, 1.2), origin=st.sampled_from([(0.0, 0.0, 0.0),
                                                                                        (-1.3, 0.7, 0.0)]),
       start_y=st.floats(0.2, 1.8), goal_y=st.floats(0.2, 1.8))
def test_windowed_check_equals_the_full_map_distance_transform(obstacles, width, wall_x, gap_lo, gap_len, origin,
                                                               start_y, goal_y):
    m = _walled_room(wall_x, (gap_lo, gap_lo + gap_len), origin)
    shifted = [Obstacle(o.shape, o.x + origin[0], o.y + origin[1], o.size, o.yaw) for o in obstacles]
    start, goal = Pose(origin[0] + 0.5, origin[1] + start_y), Pose(origin[0] + 3.5, origin[1] + goal_y)
    footprint = Footprint.rectangle(0.3, width)
    radius = 0.5 * width
    # the free grids agree cell for cell, not only the yes/no answer
    static = ndimage.distance_transform_edt(~m.occupied_mask()) * m.resolution
    full = ndimage.distance_transform_edt(~rasterize_obstacles(m, shifted)) * m.resolution >= radius
    np.testing.assert_array_equal((static >= radius) & ~_blocked_by_obstacles(m, shifted, radius), full)
    expected = path_exists_numpy(m, start, goal, footprint, shifted)
    assert path_exists(m, start, goal, footprint, shifted) == expected
    assert path_exists(m, start, goal, footprint, shifted, static_clearance_m=static) == expected


def test_obstacle_beside_a_gap_blocks_it_and_away_from_it_does_not():
    m = _walled_room(2.0, (0.8, 1.3), (0.0, 0.0, 0.0))
    start, goal, footprint = Pose(0.5, 1.0), Pose(3.5, 1.0), BOXER
    assert path_exists(m, start, goal, footprint)
    # a 0.55 m disc needs the 0.55 m gap whole; a cylinder in its mouth closes it, one 1 m away does not
    assert not path_exists(m, start, goal, footprint, [Obstacle("cylinder", 2.0, 1.05, 0.2)])
    assert path_exists(m, start, goal, footprint, [Obstacle("cylinder", 3.0, 0.4, 0.2)])
    # obstacles entirely outside the map cover no cell
    assert path_exists(m, start, goal, footprint, [Obstacle("box", -5.0, -5.0, 0.5)])


def test_start_or_goal_outside_the_map_has_no_path():
    m = box_room()
    assert not path_exists(m, Pose(-1.0, 2.0), Pose(5.0, 2.0), BOXER)
    assert not path_exists(m, Pose(1.0, 2.0), Pose(5.0, 9.0), BOXER, [Obstacle("cylinder", 3.0, 2.0, 0.3)])


def test_static_clearance_is_cached_and_in_metres(tmp_path):
    sc = load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO))
    clearance = sc.static_clearance_m
    assert sc.static_clearance_m is clearance
    col, row = sc.grid_map.world_to_cell(2.0, 1.5)
    # cell (40, 30) is 30 rows above the wall row 0 and 40 columns from the wall column 0
    assert (int(col), int(row)) == (40, 30)
    assert clearance[row, col] == pytest.approx(30 * 0.05)


@pytest.mark.parametrize("make", [lambda d: write_corridor(d, 3, 4), lambda d: write_corridor(d, 4, 8),
                                  lambda d: write_store(d, 3)])
def test_spawning_equals_the_full_map_oracle(tmp_path, make):
    sc = load_scenario(make(tmp_path))
    for seed in range(3):
        fast = sc.spawn_obstacles(np.random.default_rng(seed))
        assert fast == sc.spawn_obstacles_numpy(np.random.default_rng(seed))
        given_field = sc.spawn_obstacles(np.random.default_rng(seed), static_clearance_m=sc.static_clearance_m.copy())
        assert given_field == fast


def test_oracle_rejects_blocking_layouts_like_the_fast_path(tmp_path):
    body = ROOM_SCENARIO.replace("start: [1.0, 2.0, 0.0]", "start: [0.6, 0.6, 0.0]").replace(
        "goal: [5.0, 2.0, 0.0]", "goal: [5.4, 0.6, 0.0]").replace(
        "obstacles: []", "obstacles: [{area: [2.0, 0.4, 4.0, 0.8], count: 2, min_separation: 0.5}]")
    sc = load_scenario(write_room_scenario(tmp_path, body, box_room(6.0, 1.2)))
    for spawn in (sc.spawn_obstacles, sc.spawn_obstacles_numpy):
        with pytest.raises(ScenarioError, match="no draw out of 50 leaves a footprint-wide path"):
            spawn(np.random.default_rng(0))
