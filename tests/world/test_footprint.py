"""The footprint polygon: validation, radii, padding, distances, overlaps and rasterisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.world.footprint import (
    Footprint,
    FootprintError,
    convex_fill_cells,
    outline_cells,
    point_polygon_distance,
    polygon_overlaps_circle,
    polygon_overlaps_polygon,
)

BOXER = [[-0.22, -0.275], [-0.22, 0.275], [0.525, 0.275], [0.525, -0.275]]


def test_boxer_radii_and_extents_are_costmap_2d_s() -> None:
    fp = Footprint.from_points(BOXER)
    assert fp.inscribed_radius_m == pytest.approx(0.22)
    assert fp.circumscribed_radius_m == pytest.approx(math.hypot(0.525, 0.275))
    assert (fp.length_m, fp.width_m) == (pytest.approx(0.745), pytest.approx(0.55))
    assert fp.area_m2 == pytest.approx(0.745 * 0.55)


def test_clockwise_input_is_stored_counter_clockwise() -> None:
    fp = Footprint.from_points(BOXER)  # given clockwise
    v = fp.vertices
    signed = 0.5 * float(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(np.roll(v[:, 0], -1), v[:, 1]))
    assert signed > 0


def test_padding_moves_every_vertex_out_along_both_axes() -> None:
    padded = Footprint.from_points(BOXER).padded(0.01)
    assert padded.min_x == pytest.approx(-0.23) and padded.max_x == pytest.approx(0.535)
    assert padded.min_y == pytest.approx(-0.285) and padded.max_y == pytest.approx(0.285)


def test_rectangle_rear_offset() -> None:
    fp = Footprint.rectangle(0.745, 0.55, rear_m=0.22)
    assert (fp.min_x, fp.max_x, fp.width_m) == (pytest.approx(-0.22), pytest.approx(0.525), pytest.approx(0.55))
    assert Footprint.rectangle(0.4, 0.2).min_x == pytest.approx(-0.2)


@pytest.mark.parametrize(("points", "match"), [
    ([[0, 0], [1, 0]], "open"),
    ([[0, 0], [1, 0], [2, 0]], "no area"),
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "self-intersecting"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], "coincide"),
    ([[0, 0], [1, float("nan")], [0, 1]], "non-finite"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "list of"),
])
def test_bad_polygons_are_rejected(points: list[list[float]], match: str) -> None:
    with pytest.raises(FootprintError, match=match):
        Footprint.from_points(points)


def test_closed_list_drops_the_repeated_point() -> None:
    assert len(Footprint.from_points([*BOXER, BOXER[0]])) == 4


def test_signed_distance_hand_computed() -> None:
    fp = Footprint.from_points(BOXER)
    assert fp.distance_to(1.525, 0.0) == pytest.approx(1.0)  # 1 m ahead of the nose
    assert fp.distance_to(0.0, 0.0) == pytest.approx(-0.22)  # base_link: 0.22 m inside (rear edge)
    assert fp.distance_to(0.525 + 0.3, 0.275 + 0.4) == pytest.approx(0.5)  # off the corner
    assert fp.distance_to(0.525, 0.0) == 0.0
    assert fp.contains(0.5, 0.27) and not fp.contains(0.6, 0.0)


def test_overlaps() -> None:
    fp = Footprint.from_points(BOXER)
    poly = fp.transformed(1.0, 2.0, math.pi / 2)  # nose points to +y: front edge at y = 2.525
    assert polygon_overlaps_circle(poly, 1.0, 2.6, 0.08)
    assert not polygon_overlaps_circle(poly, 1.0, 2.6, 0.07)
    square = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]])
    assert not polygon_overlaps_polygon(poly, square)
    assert polygon_overlaps_polygon(poly, square + np.array([0.8, 1.9]))  # right-side edge at x = 0.725 ... 1.275
    inner = square * 0.1 + np.array([1.0, 2.0])
    assert polygon_overlaps_polygon(poly, inner) and polygon_overlaps_polygon(inner, poly)  # containment


def test_outline_and_fill_cells_of_an_axis_aligned_square() -> None:
    square = np.array([[0.05, 0.05], [0.35, 0.05], [0.35, 0.25], [0.05, 0.25]])
    outline = {tuple(c) for c in outline_cells(square, 0.0, 0.0, 0.1)}
    assert outline == {(c, r) for c in range(4) for r in range(3) if c in (0, 3) or r in (0, 2)}
    filled = {tuple(c) for c in convex_fill_cells(square, 0.0, 0.0, 0.1)}
    assert filled == {(c, r) for c in range(4) for r in range(3)}


coord = st.floats(-3.0, 3.0, allow_nan=False)


@given(x=coord, y=coord, yaw=st.floats(-math.pi, math.pi), px=coord, py=coord)
def test_distance_is_invariant_under_the_pose(x: float, y: float, yaw: float, px: float, py: float) -> None:
    fp = Footprint.from_points(BOXER)
    world = fp.transformed(x, y, yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    wx, wy = x + c * px - s * py, y + s * px + c * py
    assert point_polygon_distance(world, wx, wy) == pytest.approx(fp.distance_to(px, py), abs=1e-9)


@given(x=coord, y=coord, yaw=st.floats(-math.pi, math.pi))
def test_filled_cells_cover_every_cell_centre_inside(x: float, y: float, yaw: float) -> None:
    res = 0.05
    world = Footprint.from_points(BOXER).transformed(x, y, yaw)
    filled = {tuple(c) for c in convex_fill_cells(world, -5.0, -5.0, res)}
    cols = np.arange(int((x - 1 + 5) / res), int((x + 1 + 5) / res))
    rows = np.arange(int((y - 1 + 5) / res), int((y + 1 + 5) / res))
    for col in cols:
        for row in rows:
            cx, cy = -5.0 + (col + 0.5) * res, -5.0 + (row + 0.5) * res
            # Bresenham outlines (costmap_2d's) may pass up to a cell inside the true outline
            if point_polygon_distance(world, cx, cy) < -res:
                assert (col, row) in filled
