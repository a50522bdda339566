"""The local costmap's fused compiled calls against the separate calls they replace."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.nav import costmap
from ctxnav.nav.costmap import LETHAL, CellBounds, Costmap2D, ObstacleLayer, shift_grid
from ctxnav.sim.lidar import Scan
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose

RES = 0.05


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), dcol=st.integers(-40, 40), drow=st.integers(-40, 40),
       density=st.floats(0.0, 0.2), listed=st.booleans(), fill=st.sampled_from([0, 255]))
def test_move_grids_equals_the_leaving_windows_and_both_shifts(seed, dcol, drow, density, listed, fill) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = 23, 31
    master = rng.integers(0, 256, (rows, cols)).astype(np.uint8)
    grid = np.where(rng.random((rows, cols)) < density, LETHAL, 0).astype(np.uint8)
    occ = np.flatnonzero(grid).astype(np.int64)
    fresh = np.zeros(0, dtype=np.int64)
    listing = np.array([occ.size, 0, rows * cols, 0] if listed else [0, 0, 0, 0], dtype=np.int64)
    want_left = costmap._leaving_windows(grid, dcol, drow, 9, occ, fresh, listing)
    want_master, want_grid = master.copy(), grid.copy()
    shift_grid(want_master, dcol, drow, 7)
    shift_grid(want_grid, dcol, drow, fill)
    left, entered = costmap._move_grids(master, 7, grid, fill, dcol, drow, 9, occ, fresh, listing)
    assert left.tolist() == want_left.tolist()
    assert entered.tolist() == costmap._entered_windows(rows, cols, dcol, drow).tolist()
    np.testing.assert_array_equal(master, want_master)
    np.testing.assert_array_equal(grid, want_grid)
    assert listing.tolist() == [0, 0, 0, 0]


@settings(max_examples=200, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 12), n_grow=st.integers(0, 12), cells=st.integers(0, 6))
def test_pending_windows_equal_grow_merge_and_union(seed, n, n_grow, cells) -> None:
    rng = np.random.default_rng(seed)
    n_grow = min(n_grow, n)
    c0, r0 = rng.integers(-5, 40, n), rng.integers(-5, 30, n)
    boxes = np.stack([c0, r0, c0 + rng.integers(0, 12, n), r0 + rng.integers(0, 9, n)], axis=1).astype(np.int64)
    before = boxes.copy()
    grown = costmap._grown_boxes(boxes[:n_grow], cells)
    want = costmap._merge_windows(np.concatenate((grown, boxes[n_grow:])), 40, 30, cells)
    got, *union = costmap._pending_windows(boxes, n_grow, cells, 40, 30)
    np.testing.assert_array_equal(boxes, before)
    assert got.tolist() == want.tolist()
    assert union == (list(costmap._boxes_union(want)) if want.shape[0] else [0, 0, 0, 0])


def _scan(rng: np.random.Generator, n: int) -> Scan:
    ranges = rng.uniform(0.05, 1.5, n)
    ranges[rng.random(n) < 0.2] = math.inf
    return Scan(ranges, -0.75 * math.pi, 1.5 * math.pi / n, 0.05, 2.0)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), clear=st.booleans())
def test_the_fused_bounds_pass_equals_the_separate_raytrace_footprint_and_tiles(seed, clear) -> None:
    # the fused path (_sense_and_clear) runs once the layer has a change record; the separate calls run when a
    # fresh record is made for every pass
    rng = np.random.default_rng(seed)
    footprint = Footprint.rectangle(0.3, 0.2, rear_m=0.08)
    layers: list[ObstacleLayer] = []
    for _ in range(2):
        master = Costmap2D(np.zeros((40, 44), dtype=np.uint8), RES, 0.0, 0.0)
        layer = ObstacleLayer(obstacle_range_m=1.2, raytrace_range_m=1.6, footprint=footprint,
                              footprint_clearing_enabled=clear)
        layer.tile_cells = 8
        layer.match_size(master)
        layers.append(layer)
    fused, separate = layers
    calls: list[bool] = []
    real = costmap._sense_and_clear

    def counted(*args: object) -> object:
        calls.append(args[0] is fused.grid)
        return real(*args)

    costmap._sense_and_clear = counted
    try:
        _passes(rng, fused, separate)
    finally:
        costmap._sense_and_clear = real
    assert calls == [True] * 5


def _passes(rng: np.random.Generator, fused: ObstacleLayer, separate: ObstacleLayer) -> None:
    """Run six bounds passes of both layers and compare them after each."""
    for step in range(6):
        pose = Pose(0.6 + 0.12 * step + rng.uniform(0, 0.05), 0.9 + rng.uniform(-0.2, 0.2), rng.uniform(-3, 3))
        scan = _scan(rng, 60)
        got = fused.update_bounds(pose, scan, CellBounds(0, 0, 0, 0))
        separate._changed_key = None
        want = separate.update_bounds(pose, scan, CellBounds(0, 0, 0, 0))
        assert got == want
        assert fused.changed_windows == separate.changed_windows
        np.testing.assert_array_equal(fused.grid, separate.grid)
        np.testing.assert_array_equal(fused.listing, separate.listing)
    assert (fused.grid == LETHAL).any()
