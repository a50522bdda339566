"""Lidar ranges against hand-computed geometry; both casters agree."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ctxnav.sim.lidar import TANGENT_TOLERANCE, Lidar, LidarSpec, StaticRayGrid, boundary_segments, pack_obstacles
from ctxnav.world.occupancy import FREE, OCCUPIED, OccupancyMap
from ctxnav.world.scenario import Obstacle
from tests.helpers import box_room

NO_OBSTACLES = pack_obstacles([])


def _lidar(grid_map: OccupancyMap, method: str = "auto", **spec) -> Lidar:
    return Lidar(StaticRayGrid.from_map(grid_map), LidarSpec(**spec), method=method)


def test_beam_geometry_has_exact_side_and_front_beams():
    angles = LidarSpec().beam_angles()
    assert angles.size == 720
    assert angles[0] == pytest.approx(-0.75 * math.pi)
    assert angles[120] == pytest.approx(-math.pi / 2)
    assert angles[360] == pytest.approx(0.0)
    assert angles[600] == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("method", ["segments", "grid"])
def test_wall_at_known_distance(method):
    # room 6 x 4 m, one-cell (0.05 m) walls: inner faces at x = 0.05 / 5.95, y = 0.05 / 3.95
    lidar = _lidar(box_room(), method)
    ranges = lidar.scan(2.0, 1.5, 0.0, NO_OBSTACLES).ranges
    assert ranges[360] == pytest.approx(3.95, abs=1e-6)  # ahead: wall face at x = 5.95
    assert ranges[600] == pytest.approx(2.45, abs=1e-6)  # left: y = 3.95
    assert ranges[120] == pytest.approx(1.45, abs=1e-6)  # right: y = 0.05
    # a beam at 45 degrees to the left hits the top wall at y = 3.95 after 2.45 / sin(45)
    i45 = 360 + 120
    assert ranges[i45] == pytest.approx(2.45 / math.sin(math.pi / 4), abs=1e-6)


@pytest.mark.parametrize("method", ["segments", "grid"])
def test_heading_rotates_the_scan(method):
    lidar = _lidar(box_room(), method)
    ranges = lidar.scan(2.0, 1.5, math.pi / 2, NO_OBSTACLES).ranges
    assert ranges[360] == pytest.approx(2.45, abs=1e-6)  # facing +y
    assert ranges[120] == pytest.approx(3.95, abs=1e-6)  # right is +x


def test_no_return_is_inf_and_range_cap():
    open_map = OccupancyMap(data=np.full((400, 400), FREE, dtype=np.int8), resolution=0.05)
    ranges = _lidar(open_map).scan(10.0, 10.0, 0.0, NO_OBSTACLES).ranges
    assert np.all(np.isposinf(ranges))
    ranges = _lidar(box_room(), range_max_m=2.0).scan(2.0, 1.5, 0.0, NO_OBSTACLES).ranges
    assert np.isposinf(ranges[360]) and ranges[120] == pytest.approx(1.45)


def test_cylinder_range():
    open_map = OccupancyMap(data=np.full((100, 100), FREE, dtype=np.int8), resolution=0.1)
    obs = pack_obstacles([Obstacle("cylinder", 3.0, 0.0, 0.5)])
    lidar = _lidar(open_map)
    ranges = lidar.scan(0.0, 0.0, 0.0, obs).ranges
    assert ranges[360] == pytest.approx(3.0 - 0.25)
    # a beam at angle a grazing offset: hits where the ray meets the circle of radius 0.25
    a = lidar.spec.beam_angles()[362]
    b = 3.0 * math.cos(a)
    expected = b - math.sqrt(b * b - (9.0 - 0.0625))
    assert ranges[362] == pytest.approx(expected, rel=1e-9)
    # beams beside the cylinder see nothing
    assert np.isposinf(ranges[330]) and np.isposinf(ranges[390])


def test_box_range_rotated():
    open_map = OccupancyMap(data=np.full((100, 100), FREE, dtype=np.int8), resolution=0.1)
    lidar = _lidar(open_map)
    square = lidar.scan(0.0, 0.0, 0.0, pack_obstacles([Obstacle("box", 2.0, 0.0, 0.4)])).ranges
    assert square[360] == pytest.approx(1.8)
    diamond = lidar.scan(0.0, 0.0, 0.0, pack_obstacles([Obstacle("box", 2.0, 0.0, 0.4, math.pi / 4)])).ranges
    assert diamond[360] == pytest.approx(2.0 - 0.2 * math.sqrt(2))


def test_obstacle_behind_the_fov_is_invisible():
    open_map = OccupancyMap(data=np.full((100, 100), FREE, dtype=np.int8), resolution=0.1)
    ranges = _lidar(open_map).scan(5.0, 5.0, 0.0, pack_obstacles([Obstacle("cylinder", 3.0, 5.0, 0.4)])).ranges
    assert np.all(np.isposinf(ranges))  # straight behind, in the 90 degree blind sector


def test_noise_and_dropout_are_seeded():
    lidar = _lidar(box_room(), noise_std_m=0.01, dropout_prob=0.1)
    a = lidar.scan(2.0, 1.5, 0.0, NO_OBSTACLES, rng=np.random.default_rng(5)).ranges
    b = lidar.scan(2.0, 1.5, 0.0, NO_OBSTACLES, rng=np.random.default_rng(5)).ranges
    clean = lidar.scan(2.0, 1.5, 0.0, NO_OBSTACLES).ranges
    np.testing.assert_array_equal(a, b)
    dropped = np.isposinf(a)
    assert 30 < dropped.sum() < 120
    assert 0.003 < np.std(a[~dropped] - clean[~dropped]) < 0.02


def test_boundary_segments_of_a_block():
    occ = np.zeros((5, 5), dtype=np.uint8)
    occ[1:3, 1:4] = 1  # a 3 x 2 block
    segs = boundary_segments(occ, 1.0)
    assert segs.shape == (4, 5)
    horizontal = sorted(tuple(s) for s in segs if s[0] == 0.0)
    # bottom edge y = 1 (free below: side -1), top edge y = 3 (free above: +1), x from 1 to 4
    assert horizontal == [(0.0, 1.0, 1.0, 4.0, -1.0), (0.0, 3.0, 1.0, 4.0, 1.0)]


@settings(max_examples=40, deadline=None)
@given(x=st.floats(0.5, 9.5), y=st.floats(0.5, 7.5), yaw=st.floats(-math.pi, math.pi), seed=st.integers(0, 1000))
def test_segment_and_grid_casters_agree(x, y, yaw, seed):
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((80, 100)) < 0.03, OCCUPIED, FREE).astype(np.int8)
    m = OccupancyMap(data=data, resolution=0.1, origin=(0.0, 0.0, 0.0))
    col, row = m.world_to_cell(x, y)
    data[row - 1:row + 2, col - 1:col + 2] = FREE  # a sensor touching a cell is a degenerate case
    obs = pack_obstacles([Obstacle("cylinder", 5.0, 4.0, 0.5), Obstacle("box", 3.0, 6.0, 0.4, 0.3)])
    grid = StaticRayGrid.from_map(m)
    a = Lidar(grid, method="segments").scan(x, y, yaw, obs).ranges
    b = Lidar(grid, method="grid").scan(x, y, yaw, obs).ranges
    finite = np.isfinite(a) & np.isfinite(b)
    # rays exactly through a cell corner may pick either side; all others agree to 1e-6 m
    assert (np.isfinite(a) == np.isfinite(b)).mean() > 0.99
    # a sensor inside an obstacle reads -inf on every beam in both casters (REP 117): nothing finite to compare
    assert not finite.any() or np.mean(np.abs(a[finite] - b[finite]) < 1e-6) > 0.99


@pytest.mark.parametrize("beams", [1, 3, 4, 5, 6, 7, 9, 12])
def test_few_wide_beams_wrap_around_the_circle_in_the_segment_caster(beams):
    # beams 270, 90, 67.5, 54, 45, ... degrees apart: a wall's arc of beam indices runs past a full turn and must
    # wrap, also when 2 pi is not a whole number of beam spacings (1, 4, 5, 7 beams)
    room = box_room(6.0, 4.0)
    for yaw in np.linspace(-math.pi, math.pi, 13) + 0.1:
        a = _lidar(room, "segments", beams=beams).scan(2.9, 1.7, float(yaw), NO_OBSTACLES).ranges
        b = _lidar(room, "grid", beams=beams).scan(2.9, 1.7, float(yaw), NO_OBSTACLES).ranges
        assert np.all(np.isfinite(a)) and np.allclose(a, b, atol=1e-6), (beams, yaw)


def _cylinder_ranges(x: float, y: float, spec: LidarSpec, yaw: float, cylinders: list[Obstacle]) -> np.ndarray:
    """Return each beam's entry distance into the nearest cylinder by the quadratic formula, +inf for none."""
    out = np.full(spec.beams, np.inf)
    for i, a in enumerate(yaw + spec.beam_angles()):
        dx, dy = math.cos(a), math.sin(a)
        for ob in cylinders:
            fx, fy, r = x - ob.x, y - ob.y, 0.5 * ob.size
            b, c = fx * dx + fy * dy, fx * fx + fy * fy - r * r
            if c <= 0.0:
                out[i] = 0.0
            elif b <= 0.0 and b * b - c >= -TANGENT_TOLERANCE * (b * b + r * r):  # a tangent beam hits
                out[i] = min(out[i], -b - math.sqrt(max(b * b - c, 0.0)))
    return out


@settings(max_examples=80, deadline=None)
@given(beams=st.integers(1, 13), fov=st.floats(math.pi, 2.0 * math.pi), yaw=st.floats(-math.pi, math.pi),
       cylinders=st.lists(st.tuples(st.floats(0.0, 0.999), st.floats(-0.3, 0.3), st.floats(0.5, 5.0),
                                    st.floats(0.1, 2.0)), min_size=1, max_size=4))
@example(beams=4, fov=1.5 * math.pi, yaw=0.3, cylinders=[(0.0, -0.02, 3.0, 0.3)])
@example(beams=1, fov=1.5 * math.pi, yaw=-1.0, cylinders=[(0.0, -0.02, 3.0, 0.3)])
@example(beams=7, fov=1.95 * math.pi, yaw=0.0, cylinders=[(0.0, 0.05, 1.01, 2.0)])  # the arc reaches below beam 0
@example(beams=6, fov=math.pi, yaw=0.0, cylinders=[(0.75, 0.0, 1.0, 1.0)])  # beams 3 and 5 tangent at 0.866 m
def test_obstacles_are_seen_by_the_right_beam_for_any_beam_count(beams, fov, yaw, cylinders):
    # cylinders near a beam (given as beam fraction, bearing offset, distance, diameter), also just clockwise of
    # beam 0 or past the last beam, where a sparse scan's beam indices wrap around a full turn
    open_map = OccupancyMap(data=np.full((240, 240), FREE, dtype=np.int8), resolution=0.1, origin=(-12.0, -12.0, 0.0))
    lidar = _lidar(open_map, beams=beams, fov_rad=fov, range_min_m=0.0)
    angles = yaw + lidar.spec.beam_angles()
    bearings = [(angles[int(k * beams)] + off, d, size) for k, off, d, size in cylinders]
    obstacles = [Obstacle("cylinder", d * math.cos(a), d * math.sin(a), size) for a, d, size in bearings]
    ranges = lidar.scan(0.0, 0.0, yaw, pack_obstacles(obstacles)).ranges
    # near a tangent the entry distance -b - sqrt(b² - c) moves by sqrt of the discriminant's rounding
    # (b² ≤ 25 m²: sqrt(25 · 2.2e-16) ≈ 7.5e-8 m), whatever the order of the operations
    np.testing.assert_allclose(ranges, _cylinder_ranges(0.0, 0.0, lidar.spec, yaw, obstacles), rtol=0.0, atol=2e-7)


def test_rotated_map_origin_is_honoured():
    m = box_room()
    rotated = OccupancyMap(data=m.data, resolution=m.resolution, origin=(0.0, 0.0, math.pi / 2))
    # in the world the room now spans x in [-4, 0], y in [0, 6]; stand at map-frame (2.0, 1.5)
    ranges = _lidar(rotated).scan(-1.5, 2.0, math.pi / 2, NO_OBSTACLES).ranges
    assert ranges[360] == pytest.approx(3.95, abs=1e-6)


def test_a_beam_tangent_to_a_cylinder_returns_the_tangent_distance():
    # 6 beams over 180°: 30° apart; a 1 m cylinder 1 m out on beam 4 is tangent to beams 3 and 5 at cos 30°
    open_map = OccupancyMap(data=np.full((240, 240), FREE, dtype=np.int8), resolution=0.1, origin=(-12.0, -12.0, 0.0))
    lidar = _lidar(open_map, beams=6, fov_rad=math.pi, range_min_m=0.0)
    a = lidar.spec.beam_angles()[4]
    ranges = lidar.scan(0.0, 0.0, 0.0, pack_obstacles([Obstacle("cylinder", math.cos(a), math.sin(a), 1.0)])).ranges
    np.testing.assert_allclose(ranges[3:], [math.sqrt(3) / 2, 0.5, math.sqrt(3) / 2], atol=1e-7)
    assert np.isinf(ranges[:3]).all()
