"""Obstacle density: heading-aligned windows sampled on the local costmap."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.nav.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap2D
from ctxnav.observe.density import (
    _BS,
    _LANE,
    DensitySampler,
    DensityWindow,
    _occupied_table,
    block_sats,
    block_sats_pair,
    block_sats_window,
    density_pair_counts,
    lattice_counts,
    lattice_counts_sat,
    obstacle_density,
    obstacle_density_numpy,
)
from ctxnav.observe.errors import ObserverError

RES = 0.05
WINDOWS = ([DensityWindow(s) for s in (1.0, 2.0, 3.0, 4.0)]
           + [DensityWindow(1.0, forward=True), DensityWindow(2.0, forward=True)])


def packed_shape(rows: int, cols: int) -> tuple[int, int]:
    """Return the shape of a grid's packed block tables (the work array of ``lattice_counts_sat``)."""
    return -(-rows >> _BS) + 1, -(-cols >> _BS) + 1


def unpack(packed: np.ndarray, lanes: int = 0) -> np.ndarray:
    """Return the free (``[0]``) and the full (``[1]``) block tables of one "unknown" value from the packed ones."""
    shift = 2 * _LANE * lanes
    mask = (1 << _LANE) - 1
    return np.stack([(packed >> np.uint64(shift)) & np.uint64(mask),
                     (packed >> np.uint64(shift + _LANE)) & np.uint64(mask)]).astype(np.int64)


def packed_tables(costs: np.ndarray, unknown: int) -> np.ndarray:
    """Return the packed block tables of a grid for one "unknown" value (``block_sats``)."""
    sats = np.zeros(packed_shape(*costs.shape), dtype=np.uint64)
    block_sats(costs, unknown, sats)
    return sats


def tables(costs: np.ndarray, unknown: int) -> np.ndarray:
    """Return the block-class summed-area tables of a grid, free then full (unpacked ``block_sats``)."""
    sats = packed_tables(costs, unknown)
    assert np.array_equal(unpack(sats, 0), unpack(sats, 1))  # both lane pairs hold the one value's tables
    return unpack(sats, 0)


def sat_and_plain(costs: np.ndarray, unknown: int, sampler: DensitySampler, x: float, y: float,
                  yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the counts of the shared lattice by ``lattice_counts_sat`` and by ``lattice_counts``."""
    la = sampler._lattices[0]
    a = np.zeros(la.boxes.shape[0], dtype=np.int64)
    b = a.copy()
    lattice_counts(costs, unknown, 0.01, 0.0, 0.0, x, y, yaw, la.x0, la.y0, la.step, la.nx, la.ny, la.boxes,
                   np.zeros(la.nx, dtype=np.int64), np.zeros(la.nx + 1, dtype=np.int64), a)
    lattice_counts_sat(costs, unknown, 0.01, 0.0, 0.0, x, y, yaw, la.x0, la.y0, la.step, la.nx, la.ny,
                       la.boxes, b, packed_tables(costs, unknown), 0)
    return b, a


def rolling(fill: int = 0, dtype: type = np.uint8) -> Costmap2D:
    """Return a 5 x 5 m costmap at 0.05 m centred on the world origin (where the robot stands)."""
    return Costmap2D(np.full((100, 100), fill, dtype=dtype), RES, -2.5, -2.5)


def mark(costmap: Costmap2D, x0: float, x1: float, y0: float, y1: float, value: int = LETHAL) -> None:
    """Set the cells whose centres lie in [x0, x1) x [y0, y1) (world frame)."""
    cols = np.arange(costmap.size_x)
    rows = np.arange(costmap.size_y)
    cx, cy = costmap.cell_to_world(cols, rows)
    sel_c = (cx >= x0) & (cx < x1)
    sel_r = (cy >= y0) & (cy < y1)
    costmap.costs[np.ix_(sel_r, sel_c)] = value


def densities(costmap: Costmap2D, yaw: float = 0.0, x: float = 0.0, y: float = 0.0) -> dict[str, float]:
    sampler = DensitySampler(WINDOWS, costmap.resolution)
    return dict(zip([w.name for w in WINDOWS], sampler.densities_in(costmap, x, y, yaw), strict=True))


def test_default_windows_share_one_lattice() -> None:
    sampler = DensitySampler(WINDOWS, RES)
    assert sampler.shared_lattice
    assert sampler.sample_counts().tolist() == [400, 1600, 3600, 6400, 400, 1600]


def test_window_names() -> None:
    assert [w.name for w in WINDOWS] == ["od_1m", "od_2m", "od_3m", "od_4m", "od_front_1m", "od_front_2m"]


def test_empty_costmap_has_zero_density() -> None:
    assert all(v == 0.0 for v in densities(rolling()).values())


def test_full_costmap_has_density_one() -> None:
    assert all(v == 1.0 for v in densities(rolling(LETHAL)).values())


def test_inflated_cells_count_and_unknown_cells_do_not() -> None:
    assert densities(rolling(1))["od_2m"] == 1.0
    assert densities(rolling(INSCRIBED))["od_2m"] == 1.0
    assert densities(rolling(NO_INFORMATION))["od_2m"] == 0.0


def test_half_full_window() -> None:
    cm = rolling()
    mark(cm, 0.0, 9.0, -9.0, 9.0)  # everything ahead of the robot (x > 0)
    od = densities(cm)
    for name in ("od_1m", "od_2m", "od_3m", "od_4m"):
        assert od[name] == 0.5
    assert od["od_front_1m"] == 1.0
    assert od["od_front_2m"] == 1.0


def test_windows_turn_with_the_heading() -> None:
    cm = rolling()
    mark(cm, 0.0, 9.0, -9.0, 9.0)  # x > 0 occupied
    facing_left = densities(cm, yaw=math.pi / 2)
    assert facing_left["od_2m"] == 0.5
    assert facing_left["od_front_2m"] == 0.5  # half of the window ahead (+y) lies at x > 0
    facing_back = densities(cm, yaw=math.pi)
    assert facing_back["od_front_1m"] == 0.0
    assert facing_back["od_2m"] == 0.5


def test_block_rotated_90_degrees() -> None:
    cm = rolling()
    mark(cm, 0.25, 0.75, -0.25, 0.25)  # a 0.5 x 0.5 m box ahead
    ahead = densities(cm, yaw=0.0)
    assert ahead["od_1m"] == pytest.approx(0.125)  # overlap 0.25 x 0.5 of 1 m²
    assert ahead["od_2m"] == pytest.approx(0.0625)  # 0.25 m² of 4 m²
    assert ahead["od_front_1m"] == pytest.approx(0.25)
    # facing +y the box is on the right and only its part with y > 0 is ahead
    left = densities(cm, yaw=math.pi / 2)
    assert left["od_1m"] == pytest.approx(0.125)
    assert left["od_front_1m"] == pytest.approx(0.0625)
    assert left["od_front_2m"] == pytest.approx(0.125 / 4)


def test_forward_window_rear_edge_passes_through_the_robot() -> None:
    cm = rolling()
    mark(cm, -0.05, 0.0, -9.0, 9.0)  # one column of cells just behind the robot centre
    od = densities(cm)
    assert od["od_front_1m"] == 0.0
    assert od["od_1m"] == pytest.approx(1.0 / 20)
    mark(cm, 0.0, 0.05, -9.0, 9.0)  # and the column just ahead
    assert densities(cm)["od_front_1m"] == pytest.approx(1.0 / 20)


def test_samples_outside_the_costmap_count_as_free() -> None:
    cm = rolling(LETHAL)
    od = densities(cm, x=-2.5, y=-2.5)  # robot on the lower-left corner: a quarter of each window inside
    assert od["od_1m"] == pytest.approx(0.25)
    assert od["od_4m"] == pytest.approx(0.25)
    # rotated 45°, the corners of the 4 m window stick out of the 5 m map: 4 triangles of (2√2-2.5)² m²
    expected = 1.0 - 4 * (2 * math.sqrt(2) - 2.5) ** 2 / 16
    assert densities(cm, yaw=math.pi / 4)["od_4m"] == pytest.approx(expected, abs=0.01)
    assert densities(cm, yaw=math.pi / 4)["od_3m"] == 1.0


def test_occupancy_grid_values() -> None:
    cm = rolling(0, np.int8)
    mark(cm, 0.0, 9.0, 0.0, 9.0, 100)  # front-left quadrant lethal
    mark(cm, 0.0, 9.0, -9.0, 0.0, -1)  # front-right unknown
    mark(cm, -9.0, 0.0, 0.0, 9.0, 30)  # rear-left inflated
    od = densities(cm)
    assert od["od_2m"] == 0.5
    assert od["od_front_2m"] == 0.5


def test_convenience_function_matches_the_sampler() -> None:
    cm = rolling()
    mark(cm, 0.25, 0.75, -0.25, 0.25)
    assert obstacle_density(cm, 0.0, 0.0, 0.0, 1.0, forward=True) == pytest.approx(0.25)


def test_unaligned_windows_get_their_own_lattice() -> None:
    cm = Costmap2D(np.zeros((170, 170), np.uint8), 0.03, -2.56, -2.56)
    mark(cm, 0.0, 9.0, -9.0, 9.0)
    sampler = DensitySampler(WINDOWS, 0.03)
    assert not sampler.shared_lattice
    od = sampler.densities_in(cm, 0.0, 0.0, 0.0)
    for w, value in zip(WINDOWS, od, strict=True):
        assert value == pytest.approx(obstacle_density_numpy(cm, 0.0, 0.0, 0.0, w.size_m, forward=w.forward))
    # 1 m / 0.03 -> 33 samples across; the column of cells over x in [-0.01, 0.02) is marked, so 17 hit
    assert od[0] == pytest.approx(17 / 33)


def test_bad_inputs_are_rejected() -> None:
    sampler = DensitySampler(WINDOWS, RES)
    with pytest.raises(ObserverError, match="uint8"):
        sampler.densities(np.zeros((10, 10)), 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ObserverError, match="2-D"):
        sampler.densities(np.zeros(10, np.uint8), 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ObserverError, match=r"resolution 0.1 m differs"):
        sampler.densities_in(Costmap2D(np.zeros((5, 5), np.uint8), 0.1, 0.0, 0.0), 0.0, 0.0, 0.0)
    with pytest.raises(ObserverError, match="at least one window"):
        DensitySampler([], RES)
    with pytest.raises(ObserverError, match="window size must be > 0"):
        DensitySampler([DensityWindow(0.0)], RES)
    with pytest.raises(ObserverError, match="resolution must be > 0"):
        DensitySampler(WINDOWS, 0.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi),
       st.sampled_from([0.05, 0.1, 0.025]))
def test_sampler_matches_the_numpy_oracle(seed: int, x: float, y: float, yaw: float, res: float) -> None:
    rng = np.random.default_rng(seed)
    n = int(round(5.0 / res))
    costs = np.where(rng.random((n, n)) < 0.3, LETHAL, 0).astype(np.uint8)
    cm = Costmap2D(costs, res, -2.5 + 0.013, -2.5 - 0.007)
    od = DensitySampler(WINDOWS, res).densities_in(cm, x, y, yaw)
    for w, value in zip(WINDOWS, od, strict=True):
        samples = round(w.size_m / res) ** 2
        # the two evaluate the sample positions in a different order: a sample on a cell edge may differ
        oracle = obstacle_density_numpy(cm, x, y, yaw, w.size_m, forward=w.forward)
        assert abs(value - oracle) <= 1.0 / samples


@pytest.mark.parametrize("dtype", [np.uint8, np.int8])
@pytest.mark.parametrize("seed", range(6))
def test_uniform_block_runs_count_as_the_plain_lookup(seed: int, dtype: type) -> None:
    """The summed-area kernel (large lattices) counts exactly the samples the plain kernel counts."""
    rng = np.random.default_rng(seed)
    rows, cols = 237, 301  # not multiples of the block side
    costs = np.zeros((rows, cols), dtype=dtype)
    hi = 100 if dtype == np.int8 else 254
    for _ in range(12):  # uniform rectangles (full blocks) with a noisy border (mixed blocks)
        r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
        costs[r0:r0 + rng.integers(5, 80), c0:c0 + rng.integers(5, 80)] = rng.integers(1, hi)
    noise = rng.random((rows, cols)) < 0.02
    costs[noise] = -1 if dtype == np.int8 else NO_INFORMATION
    unknown = -1 if dtype == np.int8 else NO_INFORMATION
    sampler = DensitySampler([DensityWindow(s) for s in (0.5, 1.0, 2.0)] + [DensityWindow(1.0, forward=True)],
                             0.01)
    for yaw in [0.0, math.pi / 2, -math.pi, *rng.uniform(-math.pi, math.pi, 8)]:
        x, y = rng.uniform(-0.5, 3.5), rng.uniform(-0.5, 2.9)  # windows crossing the grid's edges too
        fast, plain = sat_and_plain(costs, unknown, sampler, x, y, yaw)
        assert np.array_equal(fast, plain)


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-math.pi, math.pi), st.floats(-0.6, 3.6), st.floats(-0.6, 3.0),
       st.sampled_from([0.0, 0.02, 0.3]), st.sampled_from([NO_INFORMATION, 0]))
def test_uniform_block_runs_count_as_the_plain_lookup_anywhere(seed: int, yaw: float, x: float, y: float,
                                                               noise: float, unknown: int) -> None:
    """Runs through pure and mixed blocks, halved runs, box edges, windows off the grid: the plain counts."""
    rng = np.random.default_rng(seed)
    rows, cols = 213, 289
    costs = np.zeros((rows, cols), dtype=np.uint8)
    for _ in range(int(rng.integers(0, 15))):
        r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
        costs[r0:r0 + rng.integers(1, 90), c0:c0 + rng.integers(1, 90)] = rng.integers(1, 256)
    costs[rng.random((rows, cols)) < noise] = LETHAL
    sampler = DensitySampler([DensityWindow(s) for s in (0.38, 1.0, 2.5)] + [DensityWindow(1.0, forward=True)],
                             0.01)
    assert sampler.shared_lattice
    fast, plain = sat_and_plain(costs, unknown, sampler, x, y, yaw)
    assert np.array_equal(fast, plain)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-0.8, 0.8), st.floats(-0.8, 0.8), st.floats(-math.pi, math.pi),
       st.sampled_from([0.0, 0.05, 0.3]))
def test_the_paper_resolution_matches_the_numpy_oracle(seed: int, x: float, y: float, yaw: float,
                                                       noise: float) -> None:
    """At 0.01 m (the summed-area kernel, both modes in one pass) against direct numpy sampling."""
    rng = np.random.default_rng(seed)
    costs = np.zeros((500, 500), dtype=np.uint8)
    for _ in range(int(rng.integers(0, 12))):  # shelves: uniform rectangles
        r0, c0 = rng.integers(0, 500), rng.integers(0, 500)
        costs[r0:r0 + rng.integers(5, 200), c0:c0 + rng.integers(5, 200)] = rng.choice([LETHAL, INSCRIBED, 255])
    costs[rng.random((500, 500)) < noise] = LETHAL
    cm = Costmap2D(costs, 0.01, -2.5 + 0.0013, -2.5 - 0.0007)
    sampler = DensitySampler(WINDOWS, 0.01)
    exact, paper = sampler.densities_pair(costs, cm.origin_x, cm.origin_y, x, y, yaw, round(yaw / 0.1) * 0.1)
    counted = Costmap2D(np.where(costs == NO_INFORMATION, LETHAL, costs).astype(np.uint8), 0.01, cm.origin_x,
                        cm.origin_y)  # the paper's density counts unknown cells
    for k, w in enumerate(WINDOWS):
        samples = round(w.size_m / 0.01) ** 2
        # the two evaluate the sample positions in a different order: a sample on a cell edge may differ
        oracle = obstacle_density_numpy(cm, x, y, yaw, w.size_m, forward=w.forward)
        assert abs(exact[k] - oracle) <= 2.0 / samples
        oracle = obstacle_density_numpy(counted, x, y, round(yaw / 0.1) * 0.1, w.size_m, forward=w.forward)
        assert abs(paper[k] - oracle) <= 2.0 / samples


def block_tables_numpy(costs: np.ndarray, unknown: int) -> np.ndarray:
    """Return the block-class summed-area tables of a grid block by block in numpy (the plain computation)."""
    side = 1 << _BS
    rows, cols = costs.shape
    nbr, nbc = -(-rows // side), -(-cols // side)
    occupied = (costs > 0) & (costs != unknown)
    classes = np.zeros((2, nbr, nbc), dtype=np.int64)
    for br in range(nbr):
        for bc in range(nbc):
            block = occupied[br * side:(br + 1) * side, bc * side:(bc + 1) * side]
            classes[0, br, bc] = not block.any()
            classes[1, br, bc] = block.all()
    out = np.zeros((2, nbr + 1, nbc + 1), dtype=np.int64)
    out[:, 1:, 1:] = classes.cumsum(1).cumsum(2)
    return out


def test_the_tables_count_the_free_and_the_occupied_blocks() -> None:
    # 20 x 26 cells: blocks of 8, the last row of blocks clipped to 4 rows, the last column to 2 columns
    assert _BS == 3
    costs = np.zeros((20, 26), dtype=np.uint8)
    costs[0:8, 8:16] = LETHAL  # block (0, 1) all occupied
    costs[8:16, 0:8] = NO_INFORMATION  # (1, 0): unknown is free for the exact density
    costs[10, 10] = 1  # (1, 1): one occupied cell makes it mixed
    costs[16:20, 24:26] = INSCRIBED  # (2, 3): the clipped corner, all occupied
    sats = tables(costs, NO_INFORMATION)
    assert packed_shape(20, 26) == (4, 5) and sats.shape == (2, 4, 5)
    free = np.array([[1, 0, 1, 1], [1, 2, 1, 1], [1, 1, 1, 0]])  # classes by hand, 1 where the class holds
    full = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]])
    for k, cls in enumerate((free, full)):
        expected = np.zeros((4, 5), dtype=np.int64)
        expected[1:, 1:] = (cls == 1).cumsum(0).cumsum(1)
        assert np.array_equal(sats[k], expected)
    paper = tables(costs, 0)  # the paper's density counts unknown cells: block (1, 0) is occupied
    assert paper[1, 2, 1] - paper[1, 1, 1] == 1


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 70), st.integers(1, 70), st.sampled_from([0.0, 0.01, 0.2]),
       st.sampled_from([np.uint8, np.int8]))
def test_the_tables_equal_the_plain_block_classes(seed: int, rows: int, cols: int, noise: float,
                                                  dtype: type) -> None:
    """The one-pass tables (8 column sums read as one word, clipped edge blocks) against numpy block by block."""
    rng = np.random.default_rng(seed)
    costs = np.zeros((rows, cols), dtype=dtype)
    hi = 100 if dtype == np.int8 else 256
    for _ in range(int(rng.integers(0, 6))):  # uniform rectangles: free, full and mixed blocks
        r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
        costs[r0:r0 + rng.integers(1, 30), c0:c0 + rng.integers(1, 30)] = rng.integers(-1 if hi == 100 else 1, hi)
    unknown = -1 if dtype == np.int8 else NO_INFORMATION
    costs[rng.random((rows, cols)) < noise] = unknown
    packed = np.zeros(packed_shape(rows, cols), dtype=np.uint64)
    block_sats_pair(costs, unknown, 0, packed)
    assert np.array_equal(unpack(packed, 0), block_tables_numpy(costs, unknown))
    assert np.array_equal(unpack(packed, 1), block_tables_numpy(costs, 0))


def test_one_pass_makes_the_tables_of_both_unknown_values() -> None:
    rng = np.random.default_rng(3)
    costs = rng.choice(np.array([0, 0, 0, 1, 254, 255], dtype=np.uint8), size=(97, 131))
    costs[10:60, 20:90] = 0
    costs[60:97, 0:64] = 255
    packed = np.zeros(packed_shape(97, 131), dtype=np.uint64)
    block_sats_pair(costs, NO_INFORMATION, 0, packed)
    a, b = unpack(packed, 0), unpack(packed, 1)
    assert np.array_equal(a, tables(costs, NO_INFORMATION))
    assert np.array_equal(b, tables(costs, 0))
    assert a[0, -1, -1] > b[0, -1, -1]  # unknown blocks are free for one, occupied for the other


@pytest.mark.parametrize("dtype", [np.uint8, np.int8])
def test_the_pair_of_densities_equals_the_two_calls(dtype: type) -> None:
    # the observer's paper (unknown counted, binned heading) and exact densities of one 0.01 m grid
    rng = np.random.default_rng(11)
    costs = np.zeros((500, 500), dtype=dtype)
    costs[100:300, 50:400] = 100
    costs[rng.random((500, 500)) < 0.03] = -1 if dtype == np.int8 else NO_INFORMATION
    costs[350:420, 0:500] = 1
    sampler = DensitySampler(WINDOWS, 0.01)
    for yaw in (0.0, 0.73, -2.9):
        exact, paper = sampler.densities_pair(costs, -2.5, -2.5, 0.3, -0.2, yaw, round(yaw / 0.1) * 0.1)
        assert np.array_equal(exact, sampler.densities(costs, -2.5, -2.5, 0.3, -0.2, yaw))
        assert np.array_equal(paper, sampler.densities(costs, -2.5, -2.5, 0.3, -0.2, round(yaw / 0.1) * 0.1,
                                                       count_unknown=True))


@pytest.mark.parametrize("seed", range(3))
def test_runs_through_large_uniform_regions_count_as_the_plain_lookup(seed: int) -> None:
    """Large uniform regions (whole rows of blocks free or occupied) with noisy edges: the plain counts."""
    rng = np.random.default_rng(seed)
    rows, cols = 420, 410
    costs = np.zeros((rows, cols), dtype=np.uint8)
    costs[30:230, 40:300] = LETHAL
    costs[260:400, 200:410] = 7
    noisy = costs[:, :130]  # noise on the left only: free blocks remain on the right
    noisy[rng.random(noisy.shape) < 0.002] = LETHAL
    sampler = DensitySampler(WINDOWS, 0.01)
    sats = tables(costs, NO_INFORMATION)
    assert sats[0, -1, -1] > 0 and sats[1, -1, -1] > 0
    for yaw in [0.0, math.pi / 2, *rng.uniform(-math.pi, math.pi, 6)]:
        x, y = rng.uniform(0.5, 3.5), rng.uniform(0.5, 3.5)
        fast, plain = sat_and_plain(costs, NO_INFORMATION, sampler, x, y, yaw)
        assert np.array_equal(fast, plain)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.integers(1, 60), st.integers(0, 8), st.integers(0, 8),
       st.integers(0, 8), st.integers(0, 8))
def test_the_tables_of_a_window_of_blocks_answer_its_rectangles(seed: int, rows: int, cols: int, r0: int, r1: int,
                                                                 c0: int, c1: int) -> None:
    """Every rectangle of blocks inside the window: the free and the full counts of the whole grid's tables."""
    rng = np.random.default_rng(seed)
    costs = np.zeros((rows, cols), dtype=np.uint8)
    for _ in range(int(rng.integers(0, 6))):
        ra, ca = rng.integers(0, rows), rng.integers(0, cols)
        costs[ra:ra + rng.integers(1, 30), ca:ca + rng.integers(1, 30)] = rng.choice([LETHAL, 1, NO_INFORMATION])
    shape = packed_shape(rows, cols)
    br0, br1 = sorted((min(r0, shape[0] - 1), min(r1, shape[0] - 1)))
    bc0, bc1 = sorted((min(c0, shape[1] - 1), min(c1, shape[1] - 1)))
    whole = np.zeros(shape, dtype=np.uint64)
    block_sats_pair(costs, NO_INFORMATION, 0, whole)
    whole_a, whole_b = unpack(whole, 0), unpack(whole, 1)
    stale = np.full(shape, 0x0007_0007_0007_0007, dtype=np.uint64)  # stale entries stay stale
    block_sats_window(costs, NO_INFORMATION, 0, stale, br0, br1, bc0, bc1)
    a, b = unpack(stale, 0), unpack(stale, 1)

    def count(t: np.ndarray, k: int, p0: int, p1: int, q0: int, q1: int) -> int:
        return int(t[k, p1, q1] - t[k, p0, q1] - t[k, p1, q0] + t[k, p0, q0])

    for p0 in range(br0, br1):
        for p1 in range(p0 + 1, br1 + 1):
            for q0 in range(bc0, bc1):
                for q1 in range(q0 + 1, bc1 + 1):
                    for k in range(2):
                        assert count(a, k, p0, p1, q0, q1) == count(whole_a, k, p0, p1, q0, q1)
                        assert count(b, k, p0, p1, q0, q1) == count(whole_b, k, p0, p1, q0, q1)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-math.pi, math.pi), st.floats(-0.4, 0.4),
       st.floats(-3.0, 8.0), st.floats(-3.0, 7.0), st.sampled_from([0.0, 0.02, 0.3]))
def test_the_pair_counts_of_the_lattices_blocks_equal_the_plain_lookups(seed: int, yaw: float, turn: float, x: float,
                                                                        y: float, noise: float) -> None:
    """Tables over only the two lattices' blocks (windows inside, across the edges, off the grid): the plain counts."""
    rng = np.random.default_rng(seed)
    rows, cols = 437, 523
    costs = np.zeros((rows, cols), dtype=np.uint8)
    for _ in range(int(rng.integers(0, 15))):
        r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
        costs[r0:r0 + rng.integers(1, 150), c0:c0 + rng.integers(1, 150)] = rng.choice([LETHAL, 1, NO_INFORMATION])
    costs[rng.random((rows, cols)) < noise] = rng.choice([LETHAL, NO_INFORMATION])
    sampler = DensitySampler(WINDOWS, 0.01)
    la = sampler._lattices[0]
    sats = np.full(packed_shape(rows, cols), 0x0003_0003_0003_0003, dtype=np.uint64)  # stale entries
    got, paper_got = np.zeros(len(WINDOWS), dtype=np.int64), np.zeros(len(WINDOWS), dtype=np.int64)
    density_pair_counts(costs, 0.01, 0.0, 0.0, x, y, yaw, yaw + turn, la.x0, la.y0, la.step, la.nx, la.ny,
                        la.boxes, got, paper_got, sats)
    for angle, unknown, counts in ((yaw, NO_INFORMATION, got), (yaw + turn, 0, paper_got)):
        plain = np.zeros(len(WINDOWS), dtype=np.int64)
        lattice_counts(costs, unknown, 0.01, 0.0, 0.0, x, y, angle, la.x0, la.y0, la.step, la.nx, la.ny, la.boxes,
                       np.zeros(la.nx, dtype=np.int64), np.zeros(la.nx + 1, dtype=np.int64), plain)
        assert np.array_equal(counts, plain)


@pytest.mark.parametrize(("dtype", "unknown"), [(np.uint8, NO_INFORMATION), (np.uint8, 0), (np.int8, -1), (np.int8, 0)])
def test_the_occupied_table_equals_the_comparisons(dtype: type, unknown: int) -> None:
    """Every byte of a cell, read as the grid's type: occupied exactly when > 0 and not the unknown value."""
    values = np.arange(256, dtype=np.uint8).view(dtype)
    expected = ((values > 0) & (values != unknown)).astype(np.int64)
    assert np.array_equal(_occupied_table(np.zeros((2, 3), dtype=dtype), unknown), expected)


@pytest.mark.parametrize("fill", [0, LETHAL])
def test_a_rectangle_of_more_blocks_than_a_lane_counts_counts_as_the_plain_lookup(fill: int) -> None:
    """A 20 m window turned 45 degrees spans more than 2**16 blocks, whose packed counts wrap: the plain counts."""
    costs = np.full((2900, 2900), fill, dtype=np.uint8)
    costs[1450:1454, 1450:1454] = LETHAL - fill  # one mixed block: the window is not uniform as a whole
    costs[400:2500, 1460:1480] = LETHAL - fill  # and a strip across it
    sampler = DensitySampler([DensityWindow(20.0)], 0.01)
    la = sampler._lattices[0]
    assert (la.nx * math.sqrt(2) / (1 << _BS)) ** 2 > 1 << _LANE
    fast, plain = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    pose = (14.5, 14.5, math.pi / 4)
    lattice_counts(costs, NO_INFORMATION, 0.01, 0.0, 0.0, *pose, la.x0, la.y0, la.step, la.nx, la.ny, la.boxes,
                   np.zeros(la.nx, dtype=np.int64), np.zeros(la.nx + 1, dtype=np.int64), plain)
    lattice_counts_sat(costs, NO_INFORMATION, 0.01, 0.0, 0.0, *pose, la.x0, la.y0, la.step, la.nx, la.ny, la.boxes,
                       fast, packed_tables(costs, NO_INFORMATION), 0)
    assert fast[0] == plain[0]
