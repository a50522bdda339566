"""Tests of the TEB local planner: penalties and Jacobians, solver, band resize, planner behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError
from scipy import ndimage, optimize

from ctxnav.nav import teb_kernels as tk
from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.nav.planner import GlobalPlan, LocalPlanner, PlannerStatus
from ctxnav.nav.teb import (
    LAZY_FIELD_MIN_CELLS,
    BandProblem,
    DistanceField,
    TEBBand,
    TEBFootprintModel,
    TEBParams,
    TEBPlanner,
    deflected_paths,
    footprint_model_points,
    init_band,
    make_params,
    pack_band,
    prune_band,
    unpack_band,
)
from ctxnav.sim.robot import RobotState
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose
from ctxnav.world.robot import RobotDescription, default_robot
from tests.reference.teb_reference import (
    accumulate_normal_plain,
    banded_cholesky_solve_plain,
    build_rows_plain,
    lm_optimize_plain,
)

PAPER = {"max_vel_x": 0.8, "max_vel_theta": 1.0, "acc_lim_x": 1.0, "acc_lim_theta": 1.0,
         "min_obstacle_dist": 0.3, "inflation_dist": 0.4, "weight_obstacle": 50.0}

RECT = Footprint.rectangle(0.40, 0.55)  # a 0.40 x 0.55 m rectangle centred on base_link
POLY = TEBFootprintModel(type="polygon")


def empty_costmap(size_m: float = 5.0, res: float = 0.05, origin: tuple[float, float] = (-2.5, -2.5)) -> Costmap2D:
    """Return a free square costmap."""
    n = int(round(size_m / res))
    return Costmap2D(np.zeros((n, n), dtype=np.uint8), res, *origin)


def add_disc(costmap: Costmap2D, x: float, y: float, radius: float) -> Costmap2D:
    """Mark a lethal disc into the costmap."""
    cols, rows = np.meshgrid(np.arange(costmap.size_x), np.arange(costmap.size_y))
    wx, wy = costmap.cell_to_world(cols, rows)
    costmap.costs[(wx - x) ** 2 + (wy - y) ** 2 <= radius ** 2] = LETHAL
    return costmap


def straight_plan(x0: float, x1: float, n: int = 201) -> GlobalPlan:
    """Return a straight plan along y = 0."""
    return GlobalPlan(np.column_stack([np.linspace(x0, x1, n), np.zeros(n), np.zeros(n)]))


def linear_field(a: float = 0.3, b: float = -0.2, c: float = 0.1) -> DistanceField:
    """Return a field a·x + b·y + c sampled on cell centres (bilinear interpolation is exact on it)."""
    res, ox, oy = 0.05, -3.0, -3.0
    n = 120
    xs = ox + (np.arange(n) + 0.5) * res
    ys = oy + (np.arange(n) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    return DistanceField(a * gx + b * gy + c, ox, oy, res)


def random_band(rng: np.random.Generator, n: int = 6, speed: float = 1.2) -> np.ndarray:
    """Return an interleaved band with fast, turning, sometimes backwards segments (hinges active)."""
    poses = np.zeros((n, 3))
    poses[:, 0] = np.cumsum(rng.uniform(-0.1, 0.5, n))
    poses[:, 1] = rng.uniform(-0.3, 0.3, n)
    poses[:, 2] = rng.uniform(-1.0, 1.0, n)
    dts = rng.uniform(0.15, 0.5, n - 1) / speed
    return pack_band(poses, dts)


def finite_difference(fun, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Return the central-difference Jacobian of a vector function."""
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.column_stack(cols)


ONLY = {
    "velocity": {"weight_max_vel_x": 2.0, "weight_max_vel_theta": 1.0},
    "acceleration": {"weight_acc_lim_x": 1.0, "weight_acc_lim_theta": 1.0},
    "kinematics": {"weight_kinematics_nh": 1000.0, "weight_kinematics_forward_drive": 1.0},
    "time": {"weight_optimaltime": 1.0},
    "obstacle": {"weight_obstacle": 50.0, "weight_inflation": 0.1},
}
ZERO = {"weight_max_vel_x": 0.0, "weight_max_vel_theta": 0.0, "weight_acc_lim_x": 0.0, "weight_acc_lim_theta": 0.0,
        "weight_kinematics_nh": 0.0, "weight_kinematics_forward_drive": 0.0, "weight_optimaltime": 0.0,
        "weight_obstacle": 0.0, "weight_inflation": 0.0, "weight_viapoint": 0.0}


# --- configuration -------------------------------------------------------------------------------------

def test_config_defaults_are_teb_defaults() -> None:
    cfg = TEBParams()
    assert (cfg.dt_ref, cfg.dt_hysteresis, cfg.min_samples, cfg.max_samples) == (0.3, 0.1, 3, 500)
    assert (cfg.no_outer_iterations, cfg.no_inner_iterations, cfg.weight_adapt_factor) == (4, 5, 2.0)
    assert cfg.weight_kinematics_nh == 1000.0 and cfg.penalty_epsilon == 0.1
    assert (cfg.max_global_plan_lookahead_dist, cfg.weight_obstacle, cfg.weight_inflation) == (3.0, 50.0, 0.1)
    # the values every Boxer configuration sets
    assert (cfg.min_obstacle_dist, cfg.acc_lim_x, cfg.acc_lim_theta, cfg.max_vel_theta) == (0.3, 1.0, 1.0, 1.0)
    assert cfg.footprint_model.type == "line"
    assert (cfg.footprint_model.line_start, cfg.footprint_model.line_end) == ((-0.1, 0.0), (0.4, 0.0))
    assert not cfg.enable_homotopy_class_planning
    # ctxnav's deviations are off
    assert not (cfg.relax_min_obstacle_dist_in_passages or cfg.explore_alternative_bands or cfg.carry_obstacle_weights)


def test_homotopy_class_planning_is_accepted_off_and_refused_on() -> None:
    assert not TEBParams(enable_homotopy_class_planning=False).enable_homotopy_class_planning
    with pytest.raises(ValidationError, match="enable_homotopy_class_planning: true is not supported"):
        TEBParams(enable_homotopy_class_planning=True)


@pytest.mark.parametrize(("fields", "match"), [
    ({"dt_hysteresis": 0.3}, "dt_hysteresis .* must be smaller than dt_ref"),
    ({"min_samples": 10, "max_samples": 5}, "max_samples .* must be at least min_samples"),
    ({"penalty_epsilon": 0.5, "max_vel_x": 0.4}, "penalty_epsilon .* must be smaller than max_vel_x"),
    ({"max_vel_x": 0.0}, "max_vel_x"),
    ({"min_samples": 2}, "min_samples"),
    ({"max_vel_y": 1.0}, "max_vel_y"),
    ({"footprint_model": {"type": "polygon", "vertices": [[0, 0], [1, 0]]}}, "at least 3 vertices"),
    ({"footprint_model": {"type": "square"}}, "footprint_model.type"),
])
def test_config_rejects_bad_values(fields: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        TEBParams(**fields)


def test_footprint_models() -> None:
    fp = RECT
    line = footprint_model_points(TEBFootprintModel(), fp)
    # the default line from (-0.1, 0) to (0.4, 0), sampled every 0.1 m, radius 0
    assert np.allclose(line, [[x, 0.0, 0.0] for x in (-0.1, 0.0, 0.1, 0.2, 0.3, 0.4)])
    model = footprint_model_points(POLY, fp)
    # the last row is the centre circle with the rectangle's inscribed radius (half the length)
    assert model[-1].tolist() == [0.0, 0.0, pytest.approx(0.2)]
    poly = model[:-1]
    assert np.allclose(np.abs(poly[:, 0]).max(), 0.2) and np.allclose(np.abs(poly[:, 1]).max(), 0.275)
    on_edge = np.isclose(np.abs(poly[:, 0]), 0.2) | np.isclose(np.abs(poly[:, 1]), 0.275)
    assert on_edge.all() and (poly[:, 2] == 0).all()
    spacing = np.hypot(*np.diff(np.vstack([poly[:, :2], poly[:1, :2]]), axis=0).T)
    assert spacing.max() <= 0.1 + 1e-9
    tri_model = TEBFootprintModel(type="polygon", vertices=[(0.3, 0.0), (-0.1, 0.2), (-0.1, -0.2)])
    tri = footprint_model_points(tri_model, fp)
    assert tri[-1, 2] == pytest.approx(0.1)  # nearest edge: the rear one at x = -0.1
    circle = footprint_model_points(TEBFootprintModel(type="circular"), fp)
    assert circle.tolist() == [[0.0, 0.0, pytest.approx(0.5 * math.hypot(0.40, 0.55))]]
    two = footprint_model_points(TEBFootprintModel(type="two_circles", front_offset=0.1, rear_offset=0.15), fp)
    assert two.tolist() == [[0.1, 0.0, 0.2], [-0.15, 0.0, 0.2]]


# --- distance field ------------------------------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(3, 30), st.integers(3, 30))
def test_squared_edt_matches_scipy(seed: int, rows: int, cols: int) -> None:
    mask = np.random.default_rng(seed).random((rows, cols)) < 0.1
    mask[0, 0] = True
    assert np.allclose(tk.squared_edt(mask), ndimage.distance_transform_edt(~mask) ** 2)


def test_signed_field_is_zero_on_the_rim_and_negative_inside() -> None:
    lethal = np.zeros((9, 9), dtype=bool)
    lethal[2:7, 2:7] = True
    f = tk.signed_distance_field(lethal, 0.1)
    assert f[2, 4] == 0.0 and f[4, 4] == pytest.approx(-0.2) and f[3, 4] == pytest.approx(-0.1)
    assert f[0, 4] == pytest.approx(0.2) and f[0, 0] == pytest.approx(0.2 * math.sqrt(2))
    assert (tk.signed_distance_field(np.zeros((3, 3), dtype=bool), 0.1) == tk.FAR_M).all()



@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(3, 30), st.integers(3, 30))
def test_signed_field_of_thin_rims_matches_scipy_outside_and_is_zero_on_them(seed: int, rows: int,
                                                                              cols: int) -> None:
    # sparse marks have no interior cell: the shortcut that skips the inside transform must be exact
    mask = np.random.default_rng(seed).random((rows, cols)) < 0.05
    mask[rows // 2, cols // 2] = True
    f = tk.signed_distance_field(mask, 0.05)
    assert np.allclose(f[~mask], ndimage.distance_transform_edt(~mask)[~mask] * 0.05)
    assert (f[mask] <= 0.0).all() and (f[mask] >= -0.05 * math.sqrt(rows * rows + cols * cols)).all()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(3, 30), st.integers(3, 30))
def test_signed_field_of_solid_obstacles_matches_scipy(seed: int, rows: int, cols: int) -> None:
    # dense marks have interiors: free cells get the exact distance to the nearest lethal cell, lethal cells
    # minus the distance to the nearest rim cell (a lethal cell with a free 4-neighbour)
    mask = np.random.default_rng(seed).random((rows, cols)) < 0.6
    mask[0, 0], mask[-1, -1] = True, False
    f = tk.signed_distance_field(mask, 0.05)
    assert np.allclose(f[~mask], ndimage.distance_transform_edt(~mask)[~mask] * 0.05)
    rim = mask & ~ndimage.binary_erosion(mask, border_value=1)
    assert np.allclose(f[mask], -ndimage.distance_transform_edt(~rim)[mask] * 0.05)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(1, 40), st.integers(1, 40), st.floats(0.0, 1.0),
       st.sampled_from([0.01, 0.05, 3.0]))
def test_lazy_field_equals_the_eager_field_bit_for_bit(seed: int, rows: int, cols: int, density: float,
                                                        res: float) -> None:
    # rows are filled in the order they are read, the rest at the end: every value is the eager one
    rng = np.random.default_rng(seed)
    mask = rng.random((rows, cols)) < density
    eager = tk.signed_distance_field(mask, res)
    lazy = tk.lazy_distance_field(mask, res)
    for r in rng.permutation(rows)[: rows // 2]:
        x = -1.0 + (rng.random() * (cols + 2)) * res
        y = -1.0 + (r + rng.random()) * res
        assert tk.sample_field(lazy, -1.0, -1.0, res, x, y) == tk.sample_field(eager, -1.0, -1.0, res, x, y)
    assert np.array_equal(tk.complete_field(lazy, res).view(np.int64), eager.view(np.int64))
    if cols < 2:
        return  # a one-column field is filled at once
    # the auxiliary planes: every row's lethal runs and every column's rim cells (lethal with a free 4-neighbour)
    field = tk.lazy_distance_field(mask, res)
    aux = field[1:].reshape(-1).view(np.int32)
    head, row_runs = tk._aux_head(rows, cols), tk._row_runs(cols)
    runs = {(r, int(aux[head + 2 * k]), int(aux[head + 2 * k + 1]))
            for r in range(rows) for k in range(aux[row_runs + r], aux[row_runs + r + 1])}
    padded = np.pad(mask, 1).astype(np.int8)
    starts = np.argwhere(np.diff(padded[1:-1], axis=1) == 1)
    ends = np.argwhere(np.diff(padded[1:-1], axis=1) == -1)
    assert runs == {(int(r), int(a), int(b)) for (r, a), (_, b) in zip(starts, ends, strict=True)}
    rim = np.array([[tk._is_rim(mask, r, c, rows, cols) for c in range(cols)] for r in range(rows)], dtype=bool)
    if not rim.any():
        return  # filled at once
    listed = [int(c) for c in aux[tk._rim_columns(rows, cols):tk._rim_columns(rows, cols) + aux[1]]]
    assert listed == [c for c in range(cols) if rim[:, c].any()]
    for c in range(cols):
        column = aux[aux[0] + aux[2 + c]:aux[0] + aux[3 + c]]
        assert column.tolist() == np.flatnonzero(rim[:, c]).tolist()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(1, 20), st.integers(2, 90), st.sampled_from([0.0, 0.02, 0.3, 0.9, 1.0]),
       st.integers(0, 253))
def test_lazy_field_of_costs_equals_the_eager_field_of_the_lethal_cells(seed: int, rows: int, cols: int,
                                                                        density: float, other: int) -> None:
    # wide rows: the run search reads aligned eight-cell words, all lethal, all free or mixed; other costs are free
    rng = np.random.default_rng(seed)
    costs = np.where(rng.random((rows, cols)) < 0.5, np.uint8(other), np.uint8(0)).astype(np.uint8)
    blocks = rng.random((rows, cols // 8 + 1)) < density
    costs[np.repeat(blocks, 8, axis=1)[:, :cols]] = LETHAL
    costs[rng.random((rows, cols)) < 0.5 * density] = LETHAL
    costs[rng.random((rows, cols)) < 0.05] = 255
    eager = tk.signed_distance_field(costs == LETHAL, 0.01)
    field = tk.lazy_field_of_costs(costs, LETHAL, 0.01, np.full(tk.lazy_field_shape(rows, cols), np.nan))
    assert np.array_equal(tk.complete_field(field, 0.01).view(np.int64), eager.view(np.int64))


@pytest.mark.parametrize("cols", [37, 64, 203])
def test_a_lone_lethal_cell_anywhere_in_a_free_row_is_found(cols: int) -> None:
    # free words are skipped four at a time: a lethal cell (or two) at any byte of any word of a block, rows
    # starting at every alignment, gives the eager field
    for row in range(3):
        for c in range(cols):
            for extra in (None, min(c + 9, cols - 1), min(c + 33, cols - 1)):
                costs = np.full((3, cols), 17, dtype=np.uint8)
                costs[row, c] = LETHAL
                if extra is not None:
                    costs[2 - row, extra] = LETHAL
                eager = tk.signed_distance_field(costs == LETHAL, 0.01)
                field = tk.lazy_field_of_costs(costs, LETHAL, 0.01, np.full(tk.lazy_field_shape(3, cols), np.nan))
                assert np.array_equal(tk.complete_field(field, 0.01).view(np.int64), eager.view(np.int64))


@pytest.mark.parametrize("cols", [37, 203])
def test_a_run_from_any_cell_of_a_free_row_is_found(cols: int) -> None:
    # a row whose inside words hold no lethal cell is passed in one sweep: runs starting at any alignment, ending
    # in the row's first bytes, its inside words or its last bytes, and runs open where the inside words begin
    for row in range(3):
        for c in range(cols):
            for length in (2, 7, 9, 17):
                costs = np.full((3, cols), 17, dtype=np.uint8)
                costs[row, c:c + length] = LETHAL
                eager = tk.signed_distance_field(costs == LETHAL, 0.01)
                field = tk.lazy_field_of_costs(costs, LETHAL, 0.01, np.full(tk.lazy_field_shape(3, cols), np.nan))
                assert np.array_equal(tk.complete_field(field, 0.01).view(np.int64), eager.view(np.int64))


def test_a_grid_wider_than_the_exact_envelope_is_filled_at_once() -> None:
    # past EXACT_ENVELOPE_CELLS the rows' integer envelope might part from _edt_1d's float one: the eager field
    cols = tk.EXACT_ENVELOPE_CELLS + 3
    costs = np.zeros((3, cols), dtype=np.uint8)
    costs[1, ::97] = LETHAL
    field = tk.lazy_field_of_costs(costs, LETHAL, 0.01, np.full(tk.lazy_field_shape(3, cols), np.nan))
    assert not np.isnan(field[0]).any()
    assert np.array_equal(field[0].view(np.int64), tk.signed_distance_field(costs == LETHAL, 0.01).view(np.int64))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(1, 6), st.sampled_from([300, 501, 1024]), st.floats(0.0, 0.05))
def test_wide_sparse_rows_equal_the_eager_field(seed: int, rows: int, cols: int, density: float) -> None:
    # long envelopes of far apart rim columns (the rows' integer envelope against _edt_1d's float one)
    rng = np.random.default_rng(seed)
    costs = np.where(rng.random((rows, cols)) < density, np.uint8(LETHAL), np.uint8(0)).astype(np.uint8)
    eager = tk.signed_distance_field(costs == LETHAL, 0.01)
    field = tk.lazy_field_of_costs(costs, LETHAL, 0.01, np.full(tk.lazy_field_shape(rows, cols), np.nan))
    assert np.array_equal(tk.complete_field(field, 0.01).view(np.int64), eager.view(np.int64))


def test_field_in_reused_buffers_equals_a_fresh_field() -> None:
    # the planner's buffers hold the last cycle's values: a new field must not read any of them
    first = add_disc(empty_costmap(), 0.5, 0.2, 0.3)
    second = add_disc(empty_costmap(), -0.4, -0.1, 0.2)
    buffer = np.empty(tk.lazy_field_shape(*first.costs.shape))
    DistanceField.from_costmap(first, buffer).values  # noqa: B018 (fills the buffer)
    reused = DistanceField.from_costmap(second, buffer)
    assert reused.at(0.3, 0.4) == DistanceField.from_costmap(second).at(0.3, 0.4)
    assert np.array_equal(reused.values, tk.signed_distance_field(second.costs == LETHAL, second.resolution))


@pytest.mark.parametrize("cells", [60, 400])  # under and over the lazy field's threshold (100 000 cells)
def test_a_costmap_field_on_either_side_of_the_lazy_threshold_is_the_eager_field(cells: int) -> None:
    # small grids take the eager sweeps, large ones the lazy rim lists: the same field bit for bit
    costs = np.zeros((cells, cells), dtype=np.uint8)
    rng = np.random.default_rng(cells)
    costs[rng.random(costs.shape) < 0.01] = LETHAL
    costs[cells // 4: cells // 3, 5: cells - 5] = LETHAL
    costs[rng.random(costs.shape) < 0.05] = 253  # inscribed and unknown cells are free for TEB
    costs[rng.random(costs.shape) < 0.02] = 255
    costmap = Costmap2D(costs, 0.01, -1.0, -1.0)
    field = DistanceField.from_costmap(costmap)
    assert (field.grid.ndim == 3) == (costs.size >= LAZY_FIELD_MIN_CELLS)
    eager = tk.signed_distance_field(costs == LETHAL, 0.01)
    assert np.array_equal(field.values.view(np.int64), eager.view(np.int64))


def test_lazy_field_of_a_store_costmap_equals_the_eager_field() -> None:
    # shelves and boxes at 0.01 m: long rims, columns without any, solid interiors
    mask = np.zeros((300, 300), dtype=bool)
    mask[40:60, 10:290] = True
    mask[240:262, 0:200] = True
    yy, xx = np.mgrid[0:300, 0:300]
    mask |= (xx - 150) ** 2 + (yy - 150) ** 2 <= 25 ** 2
    mask[150, 0] = mask[0, 299] = True
    eager = tk.signed_distance_field(mask, 0.01)
    assert np.array_equal(tk.complete_field(tk.lazy_distance_field(mask, 0.01), 0.01).view(np.int64),
                          eager.view(np.int64))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi))
def test_footprint_distance_shortcut_is_safe(seed: int, px: float, py: float, th: float) -> None:
    mask = np.random.default_rng(seed).random((60, 60)) < 0.01
    field = DistanceField(tk.signed_distance_field(mask, 0.05), -1.5, -1.5, 0.05)
    fp = footprint_model_points(POLY, RECT)
    reach = tk.footprint_reach(fp)
    far = 0.45
    d, *_ = tk._pose_distance(fp, reach, far, field.values, -1.5, -1.5, 0.05, px, py, th)
    exact, *_ = tk._pose_distance(fp, reach, 1e9, field.values, -1.5, -1.5, 0.05, px, py, th)
    # the shortcut only answers "far" where the sampled footprint is at least that far too
    assert d == pytest.approx(exact) or (d == far and exact >= far)
    assert reach == pytest.approx(math.hypot(0.2, 0.275))

def test_obstacle_inside_the_outline_reads_negative() -> None:
    # a 0.2 m post under the base centre is missed by every boundary sample (they read about +0.1 m)
    field = DistanceField.from_costmap(add_disc(empty_costmap(), 0.0, 0.0, 0.1))
    fp = footprint_model_points(POLY, RECT)
    boundary, *_ = tk._pose_distance(fp[:-1], tk.footprint_reach(fp), 1e9, field.values, field.origin_x,
                                     field.origin_y, field.resolution, 0.0, 0.0, 0.0)
    full, *_ = tk._pose_distance(fp, tk.footprint_reach(fp), 1e9, field.values, field.origin_x, field.origin_y,
                                 field.resolution, 0.0, 0.0, 0.0)
    assert boundary > 0.05 and full < -0.1


def test_bilinear_sample_is_exact_on_a_linear_field() -> None:
    field = linear_field(0.3, -0.2, 0.1)
    d, gx, gy = field.at(0.123, -0.456)
    assert d == pytest.approx(0.3 * 0.123 + 0.2 * 0.456 + 0.1)
    assert (gx, gy) == (pytest.approx(0.3), pytest.approx(-0.2))
    d_out, gx_out, _ = field.at(50.0, 0.02)  # row (0.02 + 3) / 0.05 - 0.5 = 59.9 → 60
    assert gx_out == 0.0 and d_out == pytest.approx(field.values[60, -1])


# --- penalties and Jacobians ----------------------------------------------------------------------------

@pytest.mark.parametrize("term", sorted(ONLY))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_penalty_jacobian_matches_finite_differences(term: str, seed: int) -> None:
    cfg = TEBParams(**{**PAPER, **ZERO, **ONLY[term]})
    field = linear_field(0.3, -0.2, 0.25)
    problem = BandProblem(make_params(cfg, start_v=0.2, start_w=-0.3, goal_acc=True), footprint_model_points(
        cfg.footprint_model, RECT), field, np.zeros((0, 2)))
    x = random_band(np.random.default_rng(seed))
    r, jac = problem.rows(x)
    assert np.abs(r).max() > 0.0, "the chosen band must activate the penalty"
    num = finite_difference(lambda z: problem.rows(z)[0], x)
    assert np.allclose(jac, num, atol=1e-4 * max(1.0, np.abs(num).max()))


def test_viapoint_penalty_is_the_squared_distance() -> None:
    cfg = TEBParams(**{**PAPER, **ZERO, "weight_viapoint": 2.0})
    via = np.array([[0.5, 0.3]])
    problem = BandProblem(make_params(cfg), footprint_model_points(cfg.footprint_model, RECT),
                          linear_field(), via)
    poses = np.array([[0.0, 0.0, 0.0], [0.4, 0.1, 0.0], [1.0, 0.0, 0.0]])
    x = pack_band(poses, np.array([0.3, 0.3]))
    assert problem.cost(x) == pytest.approx(2.0 * (0.1 ** 2 + 0.2 ** 2))
    _, jac = problem.rows(x)
    assert np.allclose(jac, finite_difference(lambda z: problem.rows(z)[0], x), atol=1e-6)


def test_velocity_penalty_hand_computed() -> None:
    cfg = TEBParams(**{**PAPER, **ZERO, "weight_max_vel_x": 2.0})
    problem = BandProblem(make_params(cfg), np.zeros((1, 3)), linear_field(), np.zeros((0, 2)))
    # 0.5 m in 0.5 s → 1.0 m/s; bound 0.8 − ε 0.1 → hinge 0.3, weight 2
    x = pack_band(np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]), np.array([0.5]))
    sigmoid = 50.0 / 51.0  # teb's fast_sigmoid(100·0.5) gives the forward sign
    assert problem.cost(x) == pytest.approx(2.0 * (sigmoid - 0.7) ** 2)


# --- solver ------------------------------------------------------------------------------------------------

def test_banded_cholesky_matches_dense_solve() -> None:
    rng = np.random.default_rng(3)
    nvar, bw = 40, tk.BANDWIDTH
    a = rng.normal(size=(nvar, nvar))
    a = np.triu(np.tril(a, bw), -bw)
    dense = a @ a.T + np.eye(nvar)
    dense = np.triu(np.tril(dense, bw), -bw) + nvar * np.eye(nvar)
    band = np.zeros((nvar, bw + 1))
    for k in range(bw + 1):
        band[:nvar - k, k] = np.diagonal(dense, -k)
    rhs = rng.normal(size=nvar)
    out = np.zeros(nvar)
    assert tk.banded_cholesky_solve(band, 0.5, rhs, np.zeros_like(band), out)
    assert np.allclose(out, np.linalg.solve(dense + 0.5 * np.eye(nvar), rhs))
    assert not tk.banded_cholesky_solve(-band, 0.0, rhs, np.zeros_like(band), out)


def _random_band(rng: np.random.Generator, nvar: int, definite: float, density: float) -> np.ndarray:
    """Return the lower band of a random symmetric banded matrix, from clearly to not positive definite."""
    bw = tk.BANDWIDTH
    a = np.triu(np.tril(rng.normal(size=(nvar, nvar)) * (rng.random((nvar, nvar)) < density), bw), -bw)
    dense = np.triu(np.tril(a @ a.T, bw), -bw) + definite * nvar * np.eye(nvar)
    band = np.zeros((nvar, bw + 1))
    for k in range(min(bw + 1, nvar)):
        band[:nvar - k, k] = np.diagonal(dense, -k)
    return band


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), nvar=st.integers(1, 60), damping=st.sampled_from([0.0, 1e-9, 1e-3, 0.5, 1e3]),
       definite=st.floats(-0.5, 2.0), fixed=st.booleans(), density=st.sampled_from([0.1, 0.3, 0.6, 1.0]))
def test_banded_cholesky_equals_the_plain_solve_bit_for_bit(seed: int, nvar: int, damping: float, definite: float,
                                                             fixed: bool, density: float) -> None:
    # the factor entries take off their products as each factor entry is found, and a row's entries left of its
    # first nonzero entry are not computed: the same subtractions in the same order as one inner product per
    # entry, so the same bits, and the same refusals (sparse to full bands, matrices from clearly to barely to not
    # positive definite, with identity rows as the fixed variables get)
    rng = np.random.default_rng(seed)
    band = _random_band(rng, nvar, definite, density)
    if fixed:
        band[:min(3, nvar)] = 0.0
        band[:min(3, nvar), 0] = 1.0
    # zero right-hand sides of either sign (a fixed variable's is -0.0) and now and then a non-finite one
    rhs = rng.normal(size=nvar) * (rng.random(nvar) < density + 0.2)
    rhs[rng.random(nvar) < 0.3] = -0.0
    if seed % 7 == 0:
        rhs[rng.integers(nvar)] = [math.inf, -math.inf, math.nan][seed % 3]
    out = []
    for solve in (tk.banded_cholesky_solve, banded_cholesky_solve_plain):
        L, x = np.zeros_like(band), np.full(nvar, np.nan)
        ok = solve(band, damping, rhs, L, x)
        out.append((ok, L.view(np.int64).copy(), x.view(np.int64).copy()))
    (ok, L, x), (ok0, L0, x0) = out
    assert ok == ok0
    if ok:
        assert np.array_equal(L, L0) and np.array_equal(x, x0)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), nvar=st.integers(1, 60), definite=st.floats(-0.5, 2.0),
       density=st.sampled_from([0.1, 0.3, 0.6, 1.0]))
def test_solves_at_several_dampings_from_one_band_start_equal_the_plain_solves(seed: int, nvar: int, definite: float,
                                                                               density: float) -> None:
    # an LM iteration finds the rows' first columns of H once and solves at rising dampings, some refused, in one
    # factor array: every solve gives the plain solve's bits and refusals
    rng = np.random.default_rng(seed)
    band = _random_band(rng, nvar, definite, density)
    rhs = rng.normal(size=nvar) * (rng.random(nvar) < density + 0.2)
    rhs[rng.random(nvar) < 0.3] = -0.0
    L = np.full_like(band, np.nan)  # whatever an earlier iteration left
    inside = np.arange(tk.BANDWIDTH + 1)[None, :] <= np.arange(nvar)[:, None]  # L[i, k] is chol[i, i - k]: k <= i
    first_of = np.empty(nvar, dtype=np.int64)
    tk.band_starts(band, L, first_of)
    for damping in (0.0, 1e-9, 1e-3, 0.5, 8.0, 1e3):
        x = np.full(nvar, np.nan)
        ok = tk.banded_cholesky_solve_from(band, damping, rhs, L, x, first_of)
        L0, x0 = np.zeros_like(band), np.full(nvar, np.nan)
        assert ok == banded_cholesky_solve_plain(band, damping, rhs, L0, x0)
        if ok:
            assert np.array_equal(L.view(np.int64)[inside], L0.view(np.int64)[inside])
            assert np.array_equal(x.view(np.int64), x0.view(np.int64))


def discs_and_field(rng: np.random.Generator, lazy: bool) -> tuple[Costmap2D, np.ndarray]:
    """Return a 4 m costmap at 0.02 m with four random discs ahead of a band and its field (lazy or complete)."""
    costmap = empty_costmap(4.0, 0.02, (-1.0, -2.0))
    for _ in range(4):
        add_disc(costmap, rng.uniform(-0.5, 2.5), rng.uniform(-1.0, 1.0), rng.uniform(0.05, 0.3))
    res = costmap.resolution
    field = tk.lazy_field_of_costs(costmap.costs, LETHAL, res, np.empty(tk.lazy_field_shape(*costmap.costs.shape)))
    return costmap, (field if lazy else tk.complete_field(field, res))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.integers(3, 14), n_via=st.integers(0, 3), lazy=st.booleans(),
       iterations=st.integers(1, 8), weight=st.sampled_from([1.0, 50.0, 400.0]),
       model=st.sampled_from(["line", "point"]))
def test_lm_equals_the_plain_lm_bit_for_bit(seed: int, n: int, n_via: int, lazy: bool, iterations: int, weight: float,
                                           model: str) -> None:
    # trials go into a second set of rows and are rejected on their motion rows when those already cost as much as
    # the band: every step, damping change and the final band and cost are the plain LM's (bands near obstacles,
    # fast and turning so that trials get rejected)
    rng = np.random.default_rng(seed)
    cfg = TEBParams(**{**PAPER, "weight_obstacle": weight}, footprint_model=TEBFootprintModel(type=model))
    costmap, field = discs_and_field(rng, lazy)
    res = costmap.resolution
    x0 = random_band(rng, n=n, speed=rng.uniform(0.5, 3.0))
    params = make_params(cfg, start_v=rng.uniform(-0.2, 0.8), start_w=rng.uniform(-1, 1), goal_acc=bool(seed % 2))
    fp = footprint_model_points(cfg.footprint_model, RECT)
    via = rng.uniform(-0.5, 2.0, (n_via, 2))
    via_pose = tk.attach_via(unpack_band(x0)[0], via)
    bounds = rng.uniform(0.1, 0.5, n)
    fixed = np.zeros(x0.size, dtype=np.bool_)
    fixed[:3] = fixed[-3:] = True
    out = []
    for lm in (tk.lm_optimize, lm_optimize_plain):
        x = x0.copy()
        cost = lm(x, n, fixed, params, fp, field, costmap.origin_x, costmap.origin_y, res, via, via_pose, bounds,
                  iterations)
        out.append((np.float64(cost).view(np.int64), x.view(np.int64).copy()))
    (cost, x), (cost0, xp) = out
    assert cost == cost0 and np.array_equal(x, xp)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), rows=st.integers(0, 60), n=st.integers(2, 14), zeros=st.floats(0.0, 0.9),
       odd=st.sampled_from([None, math.inf, -math.inf, math.nan]))
def test_normal_equations_equal_the_plain_sums_bit_for_bit(seed: int, rows: int, n: int, zeros: float,
                                                           odd: float | None) -> None:
    # only a row's nonzero derivatives of free variables are paired: the same sums in the same order (rows with
    # zero residuals and zero derivatives, fixed first and last poses, now and then a non-finite derivative)
    rng = np.random.default_rng(seed)
    nvar = 4 * n - 1
    R = rng.normal(size=rows) * (rng.random(rows) > 0.3)
    S = rng.integers(0, nvar, rows)
    J = rng.normal(size=(rows, tk.WINDOW)) * (rng.random((rows, tk.WINDOW)) > zeros)
    if odd is not None and rows:
        J[rng.integers(rows), rng.integers(tk.WINDOW)] = odd
    fixed = np.zeros(nvar, dtype=np.bool_)
    fixed[:3] = fixed[4 * (n - 1):] = True
    out = []
    for accumulate in (tk.accumulate_normal, accumulate_normal_plain):
        H, g = np.full((nvar, tk.WINDOW), np.nan), np.full(nvar, np.nan)
        cost = accumulate(R, S, J, rows, fixed, H, g)
        out.append((np.float64(cost).view(np.int64), H.view(np.int64).copy(), g.view(np.int64).copy()))
    (cost, H, g), (cost0, H0, g0) = out
    assert cost == cost0 and np.array_equal(H, H0) and np.array_equal(g, g0)


def test_normal_equations_match_dense_jacobian() -> None:
    cfg = TEBParams(**PAPER)
    problem = BandProblem(make_params(cfg, start_v=0.3), footprint_model_points(cfg.footprint_model, RECT),
                          linear_field(0.3, -0.2, 0.25), np.zeros((0, 2)))
    x = random_band(np.random.default_rng(5), n=8)
    r, jac = problem.rows(x)
    n = (x.size + 1) // 4
    fixed = np.zeros(x.size, dtype=np.bool_)
    mmax = tk.count_rows(n, 0)
    R, S, J = np.zeros(mmax), np.zeros(mmax, dtype=np.int64), np.zeros((mmax, tk.WINDOW))
    m = tk.build_rows(x, n, problem.params, problem.footprint, problem.field.values, problem.field.origin_x,
                      problem.field.origin_y, problem.field.resolution, problem.via, np.zeros(0, dtype=np.int64),
                      problem.bounds(n), R, S, J)
    H, g = np.zeros((x.size, tk.WINDOW)), np.zeros(x.size)
    cost = tk.accumulate_normal(R, S, J, m, fixed, H, g)
    dense = jac.T @ jac
    assert cost == pytest.approx(r @ r)
    assert np.allclose(g, jac.T @ r)
    for k in range(tk.WINDOW):
        assert np.allclose(H[:x.size - k, k], np.diagonal(dense, -k))
    assert np.allclose(np.tril(dense, -tk.WINDOW), 0.0)


def test_lm_reaches_the_scipy_least_squares_optimum() -> None:
    cfg = TEBParams(**PAPER)
    # an obstacle beside the path: active penalties, but no choice of side that could split the optima
    costmap = add_disc(empty_costmap(), 1.0, 0.75, 0.2)
    field = DistanceField.from_costmap(costmap)
    problem = BandProblem(make_params(cfg), footprint_model_points(cfg.footprint_model, RECT), field,
                          np.zeros((0, 2)))
    band = init_band(np.zeros(3), np.column_stack([np.linspace(0.1, 1.9, 10), np.zeros(10)]),
                     np.array([2.0, 0.0, 0.0]), cfg)
    x0 = pack_band(band.poses, band.dts)
    x = x0.copy()
    ours = problem.optimize(x, 60)
    free = ~np.isin(np.arange(x0.size), np.flatnonzero(np.r_[np.ones(3), np.zeros(x0.size - 6), np.ones(3)]))

    def full(z: np.ndarray) -> np.ndarray:
        y = x0.copy()
        y[free] = z
        return y

    ref = optimize.least_squares(lambda z: problem.rows(full(z))[0], x0[free],
                                 jac=lambda z: problem.rows(full(z))[1][:, free], method="trf", max_nfev=200)
    assert ours <= 1.05 * problem.cost(full(ref.x)) + 1e-6
    assert ours < 0.5 * problem.cost(x0)


def test_optimizer_pulls_the_band_out_of_an_obstacle() -> None:
    cfg = TEBParams(**PAPER)
    planner = TEBPlanner(cfg)
    costmap = add_disc(empty_costmap(), 1.2, 0.1, 0.25)
    out = planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)), straight_plan(0.0, 6.0), costmap)
    assert out.status is PlannerStatus.OK
    field = DistanceField.from_costmap(costmap)
    fp = footprint_model_points(cfg.footprint_model, RECT)
    assert field.band_clearance(planner.band, fp) > 0.1
    # the band went round one side: it left the straight line by more than the obstacle radius
    assert np.abs(planner.band.poses[:, 1]).max() > 0.4


def test_optimized_band_respects_velocity_limits() -> None:
    cfg = TEBParams(**PAPER)
    problem = BandProblem(make_params(cfg), footprint_model_points(cfg.footprint_model, RECT),
                          DistanceField.from_costmap(empty_costmap()), np.zeros((0, 2)))
    poses = np.column_stack([np.linspace(0, 2, 8), np.zeros(8), np.zeros(8)])
    x = pack_band(poses, np.full(7, 0.1))  # 0.29 m in 0.1 s: 2.9 m/s, far above max_vel_x
    for _ in range(4):
        problem.optimize(x, 5)
    p, dts = unpack_band(x)
    v = np.hypot(*np.diff(p[:, :2], axis=0).T) / dts
    w = np.abs(np.diff(p[:, 2])) / dts
    # soft limits: the velocity penalty (weight 2) balances time optimality (weight 1) slightly above
    # max_vel_x − ε, as in teb; the command itself is clipped (test_command_is_clipped_to_the_limits)
    assert v.max() <= cfg.max_vel_x + 0.1 and w.max() <= cfg.max_vel_theta + 0.1
    assert v.max() >= cfg.max_vel_x - 0.1


def corridor_2m(size_m: float = 8.0) -> Costmap2D:
    """Return a costmap of a 2 m wide corridor along x (walls at |y| ≥ 1 m) centred on the origin."""
    costmap = empty_costmap(size_m, origin=(-0.5 * size_m, -0.5 * size_m))
    cols, rows = np.meshgrid(np.arange(costmap.size_x), np.arange(costmap.size_y))
    _, wy = costmap.cell_to_world(cols, rows)
    costmap.costs[np.abs(wy) >= 1.0] = LETHAL
    return costmap


def band_clearance_after(config: TEBParams, costmap: Costmap2D, cycles: int = 10) -> float:
    """Return the band's smallest footprint-model clearance after warm-started cycles at the origin."""
    planner = TEBPlanner(config)
    for _ in range(cycles):
        planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0), v=0.5), straight_plan(0.0, 6.0), costmap)
    fp = footprint_model_points(config.footprint_model, RECT)
    return DistanceField.from_costmap(costmap).band_clearance(planner.band, fp)


def test_inflation_dist_keeps_more_clearance_only_with_a_real_inflation_weight() -> None:
    # a 0.15 m post 0.5 m right of the plan in a 2 m corridor: there is room to pass it at 0.4 m
    costmap = add_disc(corridor_2m(), 1.5, -0.5, 0.15)

    def clearance(inflation_dist: float, weight_inflation: float) -> float:
        return band_clearance_after(TEBParams(**{**PAPER, "inflation_dist": inflation_dist,
                                                 "weight_inflation": weight_inflation}), costmap)

    # min_obstacle_dist 0.3 + penalty_epsilon 0.1: the hard bound keeps 0.4 m from the footprint line
    assert clearance(0.3, 0.1) == pytest.approx(0.40, abs=0.01)
    # inflation_dist 0.4 is not beyond that bound: it adds nothing, at any weight
    assert abs(clearance(0.4, 0.1) - clearance(0.3, 0.1)) < 0.002
    assert abs(clearance(0.4, 10.0) - clearance(0.3, 10.0)) < 0.002
    # beyond the bound, teb's default weight_inflation 0.1 against the time-optimality pull adds little;
    # weight 10 moves the band out towards inflation_dist
    assert clearance(0.6, 10.0) >= clearance(0.3, 10.0) + 0.02
    assert clearance(0.6, 10.0) - clearance(0.3, 10.0) > clearance(0.6, 0.1) - clearance(0.3, 0.1)


def test_higher_obstacle_weight_keeps_more_clearance_where_the_bound_is_violated() -> None:
    # band ends 0.25 m from the wall (inside the 0.35 m bound): the inner poses are pushed out, against the
    # kinematics of the fixed ends; a stiffer penalty leaves less violation (one pass, converged LM)
    field = DistanceField.from_costmap(corridor_2m())
    fp = footprint_model_points(POLY, RECT)
    inner_mean = {}
    for weight in (50.0, 80.0):
        cfg = TEBParams(**{**PAPER, "weight_obstacle": weight, "inflation_dist": 0.3})
        band = init_band(np.array([0.0, 0.5, 0.0]), np.column_stack([np.linspace(0.1, 1.9, 19), np.full(19, 0.5)]),
                         np.array([2.0, 0.5, 0.0]), cfg)
        x = pack_band(band.poses, band.dts)
        BandProblem(make_params(cfg), fp, field, np.zeros((0, 2))).optimize(x, 100)
        poses = unpack_band(x)[0]
        d = [tk._pose_distance(fp, tk.footprint_reach(fp), 1e9, field.values, field.origin_x, field.origin_y,
                               field.resolution, *pose)[0] for pose in poses[1:-1]]
        inner_mean[weight] = float(np.mean(d))
    assert inner_mean[80.0] >= inner_mean[50.0] + 0.01  # measured 0.407 vs 0.385 m


# --- band resize and warm start ------------------------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.01, 1.5), min_size=2, max_size=30), st.integers(3, 8), st.integers(8, 60))
def test_resize_keeps_the_band_consistent(dts: list[float], min_samples: int, max_samples: int) -> None:
    dts_a = np.asarray(dts)
    n = dts_a.size + 1
    poses = np.column_stack([np.cumsum(np.r_[0.0, dts_a]) * 0.5, np.zeros(n), np.zeros(n)])
    out_p, out_d = tk.auto_resize(poses, dts_a, 0.3, 0.1, min_samples, max_samples)
    assert out_d.sum() == pytest.approx(dts_a.sum())
    assert out_p.shape[0] == out_d.size + 1
    assert out_p.shape[0] <= max(max_samples, n) and out_p.shape[0] >= min(min_samples, n)
    assert np.array_equal(out_p[0], poses[0]) and np.array_equal(out_p[-1], poses[-1])
    assert (np.diff(out_p[:, 0]) >= -1e-12).all()  # poses stay ordered along the path: no jumps back
    inside = (out_d >= 0.2 - 1e-9) & (out_d <= 0.4 + 1e-9)
    if min_samples < out_p.shape[0] < max_samples:
        assert inside[:-1].all()


def test_resize_splits_and_merges_by_hand() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.1, 0.0, 0.0], [2.0, 0.0, 0.0]])
    out_p, out_d = tk.auto_resize(poses, np.array([0.8, 0.05, 0.35]), 0.3, 0.1, 3, 500)
    # 0.8 → 0.4 + 0.4 → (0.3, +0.1 carried) ...; 0.05 merged into its successor
    assert out_d.sum() == pytest.approx(1.2)
    assert out_p[1, 0] == pytest.approx(0.5)


def test_a_late_first_pass_is_that_pass_alone() -> None:
    cfg = TEBParams(**PAPER)
    field = DistanceField.from_costmap(add_disc(empty_costmap(), 1.2, 0.1, 0.25))
    fp = footprint_model_points(cfg.footprint_model, RECT)
    band = init_band(np.zeros(3), np.column_stack([np.linspace(0.1, 1.9, 19), np.zeros(19)]),
                     np.array([2.0, 0.0, 0.0]), cfg)
    p = make_params(cfg)
    args = (p, fp, field.values, field.origin_x, field.origin_y, field.resolution, np.zeros((0, 2)), cfg.dt_ref,
            cfg.dt_hysteresis, cfg.min_samples, cfg.max_samples, 4, 5, cfg.weight_adapt_factor, False, 0.03, 1.5, 1.0)
    poses, dts, cost = tk.optimize_band(band.poses, band.dts, *args, 3)
    # by hand: resize, then 5 LM steps at obstacle weight × 2³
    ref_p, ref_d = tk.auto_resize(band.poses, band.dts, cfg.dt_ref, cfg.dt_hysteresis, cfg.min_samples,
                                  cfg.max_samples)
    x = pack_band(ref_p, ref_d)
    ref_cost = BandProblem(make_params(cfg, obstacle_multiplier=8.0), fp, field, np.zeros((0, 2))).optimize(x, 5)
    ref_poses, ref_dts = unpack_band(x)
    assert cost == pytest.approx(ref_cost) and np.allclose(poses, ref_poses) and np.allclose(dts, ref_dts)
    assert tk.optimize_band(band.poses, band.dts, *args, 0)[2] != pytest.approx(cost)  # teb's full schedule


def test_warm_start_reuses_the_band() -> None:
    cfg = TEBParams(**PAPER)
    planner = TEBPlanner(cfg)
    costmap = empty_costmap()
    plan = straight_plan(0.0, 6.0)
    planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)), plan, costmap)
    first = planner.band
    pruned = prune_band(first, np.array([first.poses[2, 0], 0.0, 0.0]), first.poses[-1], cfg.min_samples)
    assert len(pruned) == len(first) - 2 and np.allclose(pruned.poses[1:], first.poses[3:])
    first_cost = planner.last_cost
    planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)), plan, costmap)
    # the second cycle continues from the first band: same size, nearby poses, about the same cost (its one
    # outer pass starts with a resize, which may cost a little)
    assert len(planner.band) == len(first) and np.allclose(planner.band.poses, first.poses, atol=0.1)
    assert planner.last_cost <= 1.05 * first_cost
    planner.reset()
    assert planner.band is None



def test_prune_drops_a_pose_left_on_top_of_the_robot() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.01], [0.3, 0.0, 0.0], [0.6, 0.0, 0.0], [0.9, 0.0, 0.0]])
    band = TEBBand(poses, np.array([0.2, 0.3, 0.3, 0.3]))
    pruned = prune_band(band, np.array([0.0, 0.0, 0.0]), poses[-1], 3)
    # the zero first segment had no speed gradient; its time goes to the next one
    assert len(pruned) == 4 and pruned.poses[1, 0] == pytest.approx(0.3)
    assert pruned.dts[0] == pytest.approx(0.5) and pruned.duration_s == pytest.approx(band.duration_s)
    turning = TEBBand(poses.copy(), band.dts.copy())
    turning.poses[1, 2] = 0.5  # turning on the spot is a real pose: kept
    assert len(prune_band(turning, np.zeros(3), poses[-1], 3)) == 5


def test_deflected_paths_do_not_jump_a_wall() -> None:
    costmap = add_disc(empty_costmap(), 1.0, 0.0, 0.25)
    cols, rows = np.meshgrid(np.arange(costmap.size_x), np.arange(costmap.size_y))
    _, wy = costmap.cell_to_world(cols, rows)
    costmap.costs[np.abs(wy - 0.5) < 0.03] = LETHAL  # a lidar-lit shelf rim above the path, one cell thick
    field = DistanceField.from_costmap(costmap)
    path = np.column_stack([np.linspace(0.1, 1.9, 19), np.zeros(19)])
    loose = deflected_paths(np.zeros(3), path, np.array([2.0, 0.0, 0.0]), field, 0.4)
    assert any(p[:, 1].max() > 0.5 for p in loose), "without pass_m the left bend lands behind the rim"
    paths = deflected_paths(np.zeros(3), path, np.array([2.0, 0.0, 0.0]), field, 0.4, pass_m=0.275)
    assert len(paths) == 1 and paths[0][:, 1].max() <= 0.0

def test_deflected_paths_go_round_both_sides() -> None:
    field = DistanceField.from_costmap(add_disc(empty_costmap(), 1.0, 0.0, 0.25))
    paths = deflected_paths(np.zeros(3), np.column_stack([np.linspace(0.1, 1.9, 19), np.zeros(19)]),
                            np.array([2.0, 0.0, 0.0]), field, 0.4)
    assert len(paths) == 2
    at_obstacle = [p[np.argmin(np.abs(p[:, 0] - 1.0)), 1] for p in paths]
    assert at_obstacle[0] >= 0.6 and at_obstacle[1] <= -0.6


# --- planner behaviour ---------------------------------------------------------------------------------

def test_planner_implements_the_contract_and_drives_forward() -> None:
    planner = TEBPlanner(TEBParams(**PAPER))
    assert isinstance(planner, LocalPlanner) and planner.name == "teb"
    out = planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0), v=0.5), straight_plan(0.0, 6.0), empty_costmap())
    assert out.status is PlannerStatus.OK
    assert 0.3 < out.twist.v <= 0.8 and abs(out.twist.w) < 0.05
    band = planner.band
    assert 2.0 <= band.poses[-1, 0] <= 0.85 * 2.5 + 1e-9  # lookahead cut by the local costmap (teb)


def test_local_goal_follows_the_lookahead() -> None:
    planner = TEBPlanner(TEBParams(**{**PAPER, "max_global_plan_lookahead_dist": 1.0}))
    planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)), straight_plan(0.0, 6.0), empty_costmap())
    assert planner.band.poses[-1, 0] == pytest.approx(1.0, abs=0.031)


def test_command_is_clipped_to_the_limits() -> None:
    cfg = TEBParams(**{**PAPER, "max_vel_x": 0.3})
    planner = TEBPlanner(cfg)
    out = planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0), v=0.3), straight_plan(0.0, 6.0), empty_costmap())
    assert 0.0 < out.twist.v <= 0.3


def test_blocked_robot_gets_no_valid_command() -> None:
    costmap = empty_costmap()
    cols, rows = np.meshgrid(np.arange(costmap.size_x), np.arange(costmap.size_y))
    wx, wy = costmap.cell_to_world(cols, rows)
    # a wall right in front of the robot and walls on the sides: no band can leave without touching one
    costmap.costs[((wx > 0.25) & (wx < 0.45)) | (np.abs(wy) > 0.32) & (wx > -0.3)] = LETHAL
    planner = TEBPlanner(TEBParams(**PAPER))
    out = planner.compute_velocity(RobotState(Pose(0.0, 0.0, 0.0)), straight_plan(0.0, 6.0), costmap)
    assert out.status is PlannerStatus.NO_VALID_COMMAND
    assert (out.twist.v, out.twist.w) == (0.0, 0.0)
    assert "collide" in out.reason and planner.band is None


def test_empty_or_nan_plan_gets_no_valid_command() -> None:
    planner = TEBPlanner(TEBParams(**PAPER))
    state = RobotState(Pose(0.0, 0.0, 0.0))
    out = planner.compute_velocity(state, GlobalPlan(np.zeros((0, 3))), empty_costmap())
    assert out.status is PlannerStatus.NO_VALID_COMMAND and "empty" in out.reason
    bad = GlobalPlan(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]))
    assert planner.compute_velocity(state, bad, empty_costmap()).status is PlannerStatus.NO_VALID_COMMAND


def test_goal_reached_and_rotate_in_place() -> None:
    cfg = TEBParams(**{**PAPER, "xy_goal_tolerance": 0.2, "yaw_goal_tolerance": 0.1})
    planner = TEBPlanner(cfg)
    plan = GlobalPlan(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 1.0]]))
    done = planner.compute_velocity(RobotState(Pose(1.9, 0.05, 0.95)), plan, empty_costmap())
    assert done.status is PlannerStatus.GOAL_REACHED and (done.twist.v, done.twist.w) == (0.0, 0.0)
    turn = planner.compute_velocity(RobotState(Pose(1.9, 0.05, 0.0)), plan, empty_costmap())
    assert turn.status is PlannerStatus.OK and turn.twist.v == 0.0
    assert turn.twist.w == pytest.approx(1.0)  # min(max_vel_theta, sqrt(2·1.0·1.0))
    near = planner.compute_velocity(RobotState(Pose(1.9, 0.05, 0.9)), plan, empty_costmap())
    assert near.twist.w == pytest.approx(math.sqrt(2 * 1.0 * 0.1))


def test_band_init_respects_min_samples() -> None:
    cfg = TEBParams(**{**PAPER, "min_samples": 5})
    band = init_band(np.zeros(3), np.zeros((0, 2)), np.array([0.5, 0.0, 0.0]), cfg)
    assert len(band) == 5 and band.duration_s == pytest.approx(0.5 / 0.8)
    assert isinstance(band, TEBBand)


def test_polygon_model_takes_the_robot_description_polygon() -> None:
    boxer = default_robot().polygon
    model = footprint_model_points(POLY, boxer)
    # samples of the Boxer outline (nose 0.525 m ahead of base_link, tail 0.22 m behind), then the centre circle
    assert model[:-1, 0].max() == pytest.approx(0.525) and model[:-1, 0].min() == pytest.approx(-0.22)
    assert model[-1].tolist() == [0.0, 0.0, pytest.approx(0.22)]


def test_line_model_distance_is_measured_from_the_segment() -> None:
    # a lethal cell centred 1.0 m ahead of base_link: the line ends 0.4 m ahead, so 0.6 m; beside the line's
    # middle (0.15, 0.8) the distance is 0.8
    costmap = empty_costmap(res=0.01)
    costmap.costs[250, 350] = LETHAL  # centre (1.005, 0.005)
    field = DistanceField.from_costmap(costmap)
    line = footprint_model_points(TEBFootprintModel(), RECT)
    d = tk._pose_distance(line, tk.footprint_reach(line), 1e9, field.values, field.origin_x, field.origin_y,
                          field.resolution, 0.005, 0.005, 0.0)[0]
    assert d == pytest.approx(0.6, abs=0.005)
    d_side = tk._pose_distance(line, tk.footprint_reach(line), 1e9, field.values, field.origin_x, field.origin_y,
                               field.resolution, 1.005 - 0.15, 0.005 - 0.8, 0.0)[0]
    assert d_side == pytest.approx(0.8, abs=0.005)


def test_feasibility_is_checked_with_the_padded_robot_polygon() -> None:
    # a lethal cell centred at x = 0.63 (0.53 m ahead of pose 1): inside the Boxer's padded nose (0.535 m
    # ahead of base_link), outside a 0.40 m long rectangle centred on base_link
    costmap = empty_costmap()
    col, row = costmap.world_to_cell(0.63, 0.0)
    costmap.costs[int(row), int(col)] = LETHAL
    band = TEBBand(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]]), np.array([0.3, 0.3]))
    boxer = TEBPlanner(TEBParams(**PAPER), default_robot())
    small = TEBPlanner(TEBParams(**PAPER), RobotDescription(name="small", footprint=RECT.vertices.tolist()))
    field = DistanceField.from_costmap(costmap)
    assert boxer._infeasible(band, costmap, field)[0] == "the band's first poses collide with lethal cells"
    assert small._infeasible(band, costmap, field)[0] == ""


def _local_goal_index_numpy(poses: np.ndarray, s: np.ndarray, i0: int, lookahead: float, robot: np.ndarray,
                            costmap: Costmap2D, field: DistanceField, half_width: float) -> tuple[int, int]:
    """The plain numpy local-goal search (``tk.local_goal_index``'s reference)."""
    xy = poses[:, :2]
    window = np.searchsorted(s, s[i0] + lookahead + 1.0, side="right")
    d = np.hypot(xy[i0:window, 0] - robot[0], xy[i0:window, 1] - robot[1])
    i0 = i0 + int(np.argmin(d))
    res = costmap.resolution
    cutoff = 0.85 * 0.5 * min(costmap.size_x, costmap.size_y) * res
    end = np.searchsorted(s, s[i0] + lookahead, side="right")
    cand = xy[i0:end]
    near = np.hypot(cand[:, 0] - robot[0], cand[:, 1] - robot[1]) <= cutoff
    inside = ((cand[:, 0] > costmap.origin_x) & (cand[:, 0] < costmap.origin_x + costmap.size_x * res)
              & (cand[:, 1] > costmap.origin_y) & (cand[:, 1] < costmap.origin_y + costmap.size_y * res))
    ok = near & inside
    bad = np.flatnonzero(~ok[1:])
    last = int(bad[0] if bad.size else ok.size - 1) if ok.size else 0
    clear = field.values_at(cand[1:last + 1]) >= half_width
    free = np.flatnonzero(clear)
    if free.size and not clear[-1]:
        last = int(free[-1]) + 1
    return i0, i0 + last


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 120), i0_share=st.floats(0.0, 1.0),
       lookahead=st.sampled_from([0.0, 0.5, 1.5, 3.0]), step=st.sampled_from([0.0, 0.02, 0.05, 0.2]),
       lazy=st.booleans())
def test_compiled_local_goal_search_equals_the_numpy_search(seed, n, i0_share, lookahead, step, lazy) -> None:
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.normal(0.0, 0.3, n))
    xy = np.cumsum(np.column_stack([np.cos(heading), np.sin(heading)]) * step * rng.random((n, 1)), axis=0)
    poses = np.column_stack([xy, heading])
    seg = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    costs = np.where(rng.random((60, 60)) < 0.05, LETHAL, 0).astype(np.uint8)
    costmap = Costmap2D(costs, 0.05, -1.5 + rng.normal(0, 0.3), -1.5 + rng.normal(0, 0.3))
    field = DistanceField.from_costmap(costmap)
    if lazy:  # the field of the 0.01 m costmap: rows computed when first sampled
        field = DistanceField(tk.lazy_distance_field(costs == LETHAL, 0.05), costmap.origin_x, costmap.origin_y, 0.05)
    robot = np.array([rng.normal(0, 0.3), rng.normal(0, 0.3), 0.0])
    i0 = int(i0_share * (n - 1))
    cutoff = 0.85 * 0.5 * 60 * 0.05
    got = tk.local_goal_index(poses, s, i0, lookahead, robot[0], robot[1], cutoff, costmap.origin_x,
                              costmap.origin_x + 60 * 0.05, costmap.origin_y, costmap.origin_y + 60 * 0.05, 0.1,
                              field.grid, field.origin_x, field.origin_y, field.resolution)
    assert got == _local_goal_index_numpy(poses, s, i0, lookahead, robot, costmap, field, 0.1)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([0.0, -1.5, 3.0e300, math.inf, -math.inf, math.nan]), min_size=0, max_size=12),
       st.booleans())
def test_all_finite_is_numpys_isfinite_all(values, strided):
    a = np.array(values, dtype=np.float64)
    if strided:
        a = np.column_stack([a, a, np.zeros_like(a)])[:, :2]  # a non-contiguous 2-D view, as a plan's x, y
    assert tk.all_finite(a) == bool(np.isfinite(a).all())


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), res=st.sampled_from([0.01, 0.05, 0.1]), density=st.floats(0.0, 0.3),
       shape=st.sampled_from(["robot", "square", "notch", "sliver"]))
def test_row_span_polygon_test_equals_the_box_scan(seed: int, res: float, density: float, shape: str) -> None:
    # the feasibility check tests only the cells near the polygon's span of each row (read from the costs or from
    # the lazy field's lethal runs): the same answer as testing every lethal cell of the circumscribed box, for
    # convex and concave outlines, on and off the grid
    rng = np.random.default_rng(seed)
    polygon = {"robot": Footprint.rectangle(0.57, 0.765).padded(0.01).vertices,
               "square": np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]),
               "notch": np.array([[-0.3, -0.2], [0.3, -0.2], [0.3, 0.2], [0.0, 0.02], [-0.3, 0.2]]),
               "sliver": np.array([[-0.4, 0.0], [0.4, 0.0], [0.4, 0.004]])}[shape]
    polygon = np.ascontiguousarray(polygon, dtype=np.float64)
    reach = float(np.hypot(polygon[:, 0], polygon[:, 1]).max())
    n = int(round(2.0 / res))
    costs = np.where(rng.random((n, n)) < density, np.uint8(LETHAL), np.uint8(0)).astype(np.uint8)
    costs[rng.random((n, n)) < 0.1] = 253
    lazy = tk.lazy_field_of_costs(costs, LETHAL, res, np.empty(tk.lazy_field_shape(n, n)))
    eager = tk.complete_field(lazy.copy(), res)
    for _ in range(30):
        x, y = rng.uniform(-1.3, 1.3, 2)
        if rng.random() < 0.3:  # a pose on a cell centre or corner: centres on the outline
            x, y = np.round(np.array([x, y]) / (0.5 * res)) * 0.5 * res
        yaw = float(rng.choice([0.0, 0.5 * math.pi, math.pi, -0.25 * math.pi, rng.uniform(-math.pi, math.pi)]))
        expect = tk.polygon_hits_lethal(costs, -1.0, -1.0, res, x, y, yaw, polygon, reach, LETHAL)
        assert tk.polygon_hits_lethal_rows(costs, -1.0, -1.0, res, x, y, yaw, polygon, LETHAL, eager) == expect
        # the lazy field's lethal runs list the same cells
        assert tk.polygon_hits_lethal_rows(costs, -1.0, -1.0, res, x, y, yaw, polygon, LETHAL, lazy) == expect


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.integers(2, 14), n_via=st.integers(0, 3), lazy=st.booleans(),
       goal_acc=st.booleans(), model=st.sampled_from(["line", "polygon", "point"]))
def test_penalty_rows_equal_the_plain_rows_bit_for_bit(seed: int, n: int, n_via: int, lazy: bool, goal_acc: bool,
                                                      model: str) -> None:
    # build_rows computes each segment's speed and turn rate and each pose's heading cosine and sine once: every
    # residual, start index and derivative is the plain rows' (bands near obstacles, hinges active)
    rng = np.random.default_rng(seed)
    cfg = TEBParams(**PAPER, footprint_model=TEBFootprintModel(type=model))
    costmap, field = discs_and_field(rng, lazy)
    res = costmap.resolution
    x = random_band(rng, n=n)
    params = make_params(cfg, start_v=rng.uniform(-0.2, 0.8), start_w=rng.uniform(-1, 1), goal_acc=goal_acc)
    fp = footprint_model_points(cfg.footprint_model, RECT)
    via = rng.uniform(-0.5, 2.0, (n_via, 2))
    via_pose = tk.attach_via(unpack_band(x)[0], via)
    bounds = rng.uniform(0.1, 0.5, n)
    out = []
    for build in (tk.build_rows, build_rows_plain):
        mmax = tk.count_rows(n, n_via)
        R, S, J = np.full(mmax, np.nan), np.zeros(mmax, dtype=np.int64), np.full((mmax, tk.WINDOW), np.nan)
        m = build(x, n, params, fp, field, costmap.origin_x, costmap.origin_y, res, via, via_pose, bounds, R, S, J)
        out.append((m, R[:m].view(np.int64).copy(), S[:m].copy(), J[:m].view(np.int64).copy()))
    (m, R, S, J), (m0, R0, S0, J0) = out
    assert m == m0 and np.array_equal(R, R0) and np.array_equal(S, S0) and np.array_equal(J, J0)
