"""Costmap layers, rolling window, global updates and OccupancyGrid values (costmap_2d semantics)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from ctxnav.nav import costmap
from ctxnav.nav.costmap import (
    FREE_SPACE,
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    CellBounds,
    Costmap2D,
    InflationLayer,
    Layer,
    LayeredCostmap,
    ObstacleLayer,
    StaticLayer,
    _clear_line,
    inflation_cost,
    inflation_kernel,
    to_occupancy_grid_values,
)
from ctxnav.nav.errors import ConfigError
from ctxnav.sim.lidar import Lidar, Scan, StaticRayGrid, pack_obstacles
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyMap
from ctxnav.world.scenario import Obstacle
from ctxnav.world.store import build_store_map

RES = 0.05
# the hand-computed expectations below are for a robot of inscribed radius 0.2 m, unpadded, at 0.05 m
_ROBOT = Footprint.rectangle(0.6, 0.4)


def LocalCostmapSettings(**fields) -> costmap.LocalCostmapSettings:
    """Return a local costmap config at 0.05 m without footprint padding unless the test says otherwise."""
    fields.setdefault("resolution", RES)
    fields.setdefault("footprint_padding_m", 0.0)
    return costmap.LocalCostmapSettings(**fields)


def GlobalCostmapSettings(**fields) -> costmap.GlobalCostmapSettings:
    """Return a global costmap config without footprint padding unless the test says otherwise."""
    fields.setdefault("footprint_padding_m", 0.0)
    return costmap.GlobalCostmapSettings(**fields)


def LocalCostmap(config=None, **kw) -> costmap.LocalCostmap:
    """Return a local costmap for the 0.2 m robot."""
    kw.setdefault("footprint", _ROBOT)
    return costmap.LocalCostmap(config or LocalCostmapSettings(), **kw)


def GlobalCostmap(grid_map, config=None, **kw) -> costmap.GlobalCostmap:
    """Return a global costmap for the 0.2 m robot."""
    kw.setdefault("footprint", _ROBOT)
    return costmap.GlobalCostmap(grid_map, config or GlobalCostmapSettings(), **kw)



def _map(rows: int, cols: int, occupied: list[tuple[int, int]] = (), unknown: list[tuple[int, int]] = (),
         origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> OccupancyMap:
    data = np.full((rows, cols), FREE, dtype=np.int8)
    for r, c in occupied:
        data[r, c] = OCCUPIED
    for r, c in unknown:
        data[r, c] = UNKNOWN
    return OccupancyMap(data=data, resolution=RES, origin=origin)


def _scan(ranges: list[float], angle_min: float = 0.0, increment: float = 0.01) -> Scan:
    return Scan(np.asarray(ranges, dtype=np.float64), angle_min, increment, 0.05, 25.0)


def _oracle(lethal: np.ndarray, inflation_radius: float, inscribed: float = 0.2, k: float = 10.0) -> np.ndarray:
    """Inflation of a lethal mask by scipy's exact distance transform (the test oracle)."""
    dist = ndimage.distance_transform_edt(~lethal) * RES
    out = np.zeros(lethal.shape, dtype=np.uint8)
    for idx in zip(*np.nonzero(dist <= inflation_radius + 1e-9), strict=True):
        out[idx] = inflation_cost(float(dist[idx]), inscribed, k)
    return out


# --- inflation values -------------------------------------------------------------------------------

def test_inflation_cost_hand_values() -> None:
    assert inflation_cost(0.0, 0.2, 10.0) == LETHAL
    assert inflation_cost(0.1, 0.2, 10.0) == INSCRIBED
    assert inflation_cost(0.2, 0.2, 10.0) == INSCRIBED
    # 252·exp(−10·0.05) = 152.85 → 152 (truncated like the ROS unsigned char cast)
    assert inflation_cost(0.25, 0.2, 10.0) == 152
    # 252·exp(−10·0.2) = 34.10 → 34
    assert inflation_cost(0.4, 0.2, 10.0) == 34


def test_single_obstacle_costs_at_hand_computed_distances() -> None:
    grid_map = _map(41, 41, occupied=[(20, 20)])
    costs = GlobalCostmap(grid_map, GlobalCostmapSettings(use_obstacle_layer=False)).costmap.costs
    assert costs[20, 20] == LETHAL
    assert costs[20, 24] == INSCRIBED  # 4 cells = 0.2 m = inscribed radius
    assert costs[20, 25] == 152  # 0.25 m
    assert costs[23, 24] == 152  # 3-4-5 triangle: 0.25 m as well
    assert costs[20, 28] == 34  # 0.4 m = inflation radius
    assert costs[20, 29] == FREE_SPACE  # beyond the radius
    assert costs[26, 26] == FREE_SPACE  # 0.424 m


def test_kernel_is_zero_beyond_radius_and_symmetric() -> None:
    kernel = inflation_kernel(RES, 0.4, 0.2, 10.0)
    assert kernel.shape == (17, 17)
    assert kernel[8, 8] == LETHAL
    assert kernel[0, 0] == 0 and kernel[0, 8] == 34
    assert np.array_equal(kernel, kernel.T) and np.array_equal(kernel, kernel[::-1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_static_inflation_matches_distance_transform(seed: int) -> None:
    rng = np.random.default_rng(seed)
    occupied = [tuple(v) for v in rng.integers(0, 60, size=(40, 2))]
    occupied += [(r, 30) for r in range(10, 40)] + [(45, c) for c in range(5, 50)]  # walls, a solid block
    occupied += [(r, c) for r in range(5, 12) for c in range(40, 55)]
    grid_map = _map(60, 60, occupied=occupied)
    costs = GlobalCostmap(grid_map, GlobalCostmapSettings(use_obstacle_layer=False)).costmap.costs
    assert np.array_equal(costs, _oracle(grid_map.data == OCCUPIED, 0.4))


# --- obstacle layer -----------------------------------------------------------------------------------

def _obstacle_only(width_m: float = 8.0) -> LocalCostmap:
    return LocalCostmap(LocalCostmapSettings(width_m=width_m, height_m=width_m, use_inflation_layer=False))


def test_beam_marks_its_return_and_clears_the_cells_before_it() -> None:
    local = _obstacle_only()
    pose = Pose(0.01, 0.01, 0.0)
    local.update(pose, _scan([1.0]))
    assert local.costmap.cost_at(1.01, 0.01) == LETHAL
    local.update(pose, _scan([2.0]))
    assert local.costmap.cost_at(1.01, 0.01) == FREE_SPACE  # cleared by the longer return
    assert local.costmap.cost_at(2.01, 0.01) == LETHAL
    assert int((local.costmap.costs == LETHAL).sum()) == 1


def test_beam_beyond_obstacle_range_is_not_marked_but_clears() -> None:
    local = _obstacle_only()
    pose = Pose(0.01, 0.01, 0.0)
    local.update(pose, _scan([2.0]))
    local.update(pose, _scan([2.7]))  # obstacle_range 2.5 m
    assert int((local.costmap.costs == LETHAL).sum()) == 0


def test_inf_beam_clears_up_to_raytrace_range_only_when_inf_is_not_invalid() -> None:
    local = LocalCostmap(LocalCostmapSettings(width_m=8.0, height_m=8.0, use_inflation_layer=False,
                                            inf_is_invalid=False))
    pose = Pose(0.01, 0.01, 0.0)
    local.update(pose, _scan([2.0]))
    assert local.costmap.cost_at(2.01, 0.01) == LETHAL
    local.update(pose, _scan([math.inf]))
    assert local.costmap.cost_at(2.01, 0.01) == FREE_SPACE
    # a mark past the raytrace range (3 m) survives a no-return beam
    far = ObstacleLayer(obstacle_range_m=5.0, inf_is_invalid=False)
    far_map = LayeredCostmap(Costmap2D(np.zeros((20, 100), np.uint8), RES, -0.5, -0.5), [far])
    far_map.update(pose, _scan([3.5]))
    assert far_map.master.cost_at(3.51, 0.01) == LETHAL
    far_map.update(pose, _scan([math.inf]))
    assert far_map.master.cost_at(3.51, 0.01) == LETHAL
    assert far_map.master.cost_at(2.9, 0.01) == FREE_SPACE


def test_nan_and_too_close_beams_are_ignored() -> None:
    local = _obstacle_only()
    pose = Pose(0.01, 0.01, 0.0)
    local.update(pose, _scan([1.0]))
    local.update(pose, _scan([math.nan]))
    local.update(pose, _scan([-math.inf]))
    assert local.costmap.cost_at(1.01, 0.01) == LETHAL


def test_scan_is_placed_with_the_sensor_yaw() -> None:
    local = _obstacle_only()
    local.update(Pose(0.01, 0.01, math.pi / 2), _scan([1.0]))
    assert local.costmap.cost_at(0.01, 1.01) == LETHAL


def test_bresenham_matches_costmap_2d_error_term() -> None:
    @nb.njit
    def reference(grid, x0, y0, x1, y1):
        rows, cols = grid.shape
        dx, dy = x1 - x0, y1 - y0
        ax, ay = abs(dx), abs(dy)
        sx, sy = (1 if dx >= 0 else -1), (1 if dy >= 0 else -1)
        c, r = x0, y0
        if ax >= ay:
            err = ax // 2
            for _ in range(ax + 1):
                if not (0 <= c < cols and 0 <= r < rows):
                    break
                grid[r, c] = 0
                c += sx
                err += ay
                if err >= ax:
                    r += sy
                    err -= ax
        else:
            err = ay // 2
            for _ in range(ay + 1):
                if not (0 <= c < cols and 0 <= r < rows):
                    break
                grid[r, c] = 0
                r += sy
                err += ax
                if err >= ay:
                    c += sx
                    err -= ay

    rng = np.random.default_rng(3)
    for _ in range(300):
        x0, y0 = (int(v) for v in rng.integers(0, 40, 2))
        x1, y1 = (int(v) for v in rng.integers(0, 40, 2))
        fast = np.full((40, 40), 254, np.uint8)
        slow = fast.copy()
        # without the keep distance every visited cell is cleared, exactly as costmap_2d does
        changed = costmap._new_change_record(40, 40, 1)
        _clear_line(fast.reshape(-1), 40, x0, y0, x1, y1, 1e9, x0 + 0.5, y0 + 0.5, 1.0, 0.0, -1.0, changed)
        reference(slow, x0, y0, x1, y1)
        assert np.array_equal(fast, slow), (x0, y0, x1, y1)
        # with one-cell tiles the record lists exactly the cleared cells
        listed = changed[4 + 4 * 1600:4 + 4 * 1600 + changed[3]]
        assert sorted(listed) == list(np.flatnonzero(fast.reshape(-1) == 0)), (x0, y0, x1, y1)


def test_keep_grazed_obstacles_keeps_a_corner_a_central_beam_clears() -> None:
    # a beam from the centre of cell (0, 0) at a shallow angle visits cell (10, 1) near its corner only
    angle = math.atan2(1.0, 20.0)
    ux, uy = math.cos(angle), math.sin(angle)
    grid = np.zeros((5, 40), np.uint8)
    grid[1, 10] = 254
    _clear_line(grid.reshape(-1), 40, 0, 0, 20, 1, 1e9, 0.5, 0.5, ux, uy, 0.35, costmap._new_change_record(5, 40, 1))
    # the beam passes (10.5, 1.0): 0.5 cells from the centre (10.5, 1.5) -> the mark survives
    assert grid[1, 10] == 254
    grid[0, 5] = 254  # the beam passes 0.25 cells from this centre (5.5, 0.5 + 0.25)
    _clear_line(grid.reshape(-1), 40, 0, 0, 20, 1, 1e9, 0.5, 0.5, ux, uy, 0.35, costmap._new_change_record(5, 40, 1))
    assert grid[0, 5] == 0


# --- rolling window -----------------------------------------------------------------------------------

def test_rolling_window_keeps_obstacles_at_their_world_position() -> None:
    local = LocalCostmap()
    local.update(Pose(0.0, 0.0, 0.0), _scan([1.0], angle_min=0.3))
    hit = (1.0 * math.cos(0.3), 1.0 * math.sin(0.3))
    assert local.costmap.cost_at(*hit) == LETHAL
    origin_before = (local.costmap.origin_x, local.costmap.origin_y)
    local.update(Pose(0.73, -0.41, 1.0), None)
    assert (local.costmap.origin_x, local.costmap.origin_y) != origin_before
    assert local.costmap.cost_at(*hit) == LETHAL
    assert int((local.costmap.costs == LETHAL).sum()) == 1
    # the origin stays on the global cell grid (multiples of the resolution from the anchor)
    assert local.costmap.origin_x / RES == pytest.approx(round(local.costmap.origin_x / RES), abs=1e-9)
    # the window is centred on the robot
    x0, _, x1, _ = local.costmap.bounds_world()
    assert x0 < 0.73 < x1 and abs((x0 + x1) / 2 - 0.73) <= RES
    # driving away forgets it; coming back does not resurrect it
    local.update(Pose(10.0, 0.0, 0.0), None)
    local.update(Pose(0.0, 0.0, 0.0), None)
    assert int((local.costmap.costs == LETHAL).sum()) == 0


def test_local_costmap_inflates_to_inscribed_only_by_default() -> None:
    local = LocalCostmap()
    local.update(Pose(0.01, 0.01, 0.0), _scan([1.0]))
    costs = local.costmap.costs
    assert set(np.unique(costs).tolist()) == {FREE_SPACE, INSCRIBED, LETHAL}
    assert np.array_equal(costs, _oracle(costs == LETHAL, 0.2))


def test_local_costmap_on_store_scans_matches_oracle_while_driving() -> None:
    grid_map = build_store_map()
    lidar = Lidar(StaticRayGrid.from_map(grid_map))
    packed = pack_obstacles([Obstacle("cylinder", 6.0, 0.7, 0.5), Obstacle("box", 7.2, -0.6, 0.4, 0.3)])
    local = LocalCostmap(LocalCostmapSettings(inflation_radius_m=0.5))
    for i in range(30):
        pose = Pose(4.0 + 0.1 * i, 0.2 * math.sin(i / 5), 0.1 * i)
        costs = local.update(pose, lidar.scan(pose.x, pose.y, pose.yaw, packed)).costs
    assert (costs == LETHAL).sum() > 50
    assert np.array_equal(costs, _oracle(costs == LETHAL, 0.5))


def test_a_deep_copy_shares_the_map_arrays_and_updates_as_a_fresh_costmap() -> None:
    import copy

    grid_map = build_store_map()
    lidar = Lidar(StaticRayGrid.from_map(grid_map))
    packed = pack_obstacles([Obstacle("cylinder", 6.0, 0.7, 0.5), Obstacle("box", 7.2, -0.6, 0.4, 0.3)])
    cfg = LocalCostmapSettings(use_static_layer=True, resolution=0.025)
    template_local = LocalCostmap(cfg, static_map=grid_map)
    template_global = GlobalCostmap(grid_map)
    before = (template_local.costmap.costs.copy(), template_global.costmap.costs.copy())
    for _ in range(2):  # a second copy after the first one moved and sensed
        local, global_ = copy.deepcopy(template_local), copy.deepcopy(template_global)
        fresh_local, fresh_global = LocalCostmap(cfg, static_map=grid_map), GlobalCostmap(grid_map)
        for copied, template in ((local, template_local), (global_, template_global)):
            static, inflation = copied.layers[0], copied.layers[-1]
            assert static.costs is template.layers[0].costs and inflation._static is static
            assert inflation.static_base is template.layers[-1].static_base
            assert copied.costmap.costs is not template.costmap.costs
        for i in range(40):  # 6 m along the store
            pose = Pose(4.0 + 0.15 * i, 0.2 * math.sin(i / 5), 0.1 * i)
            scan = lidar.scan(pose.x, pose.y, pose.yaw, packed)
            for a, b in ((local, fresh_local), (global_, fresh_global)):
                assert np.array_equal(a.update(pose, scan).costs, b.update(pose, scan).costs)
        assert (local.costmap.costs == LETHAL).sum() > 50
        assert np.array_equal(template_local.costmap.costs, before[0])
        assert np.array_equal(template_global.costmap.costs, before[1])


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), lo=st.integers(0, 400), span=st.integers(0, 400))
def test_the_merged_listing_is_the_sorted_union_in_the_range(seed: int, lo: int, span: int) -> None:
    rng = np.random.default_rng(seed)
    a = np.unique(rng.integers(0, 400, int(rng.integers(0, 60))))
    b = np.unique(np.concatenate([rng.integers(0, 400, int(rng.integers(0, 20))), a[:int(rng.integers(0, 5))]]))
    out = np.zeros(a.size + b.size, dtype=np.int64)
    n = costmap._merged_cells(a.astype(np.int64), a.size, b.astype(np.int64), b.size, lo, lo + span, out)
    union = np.union1d(a, b)
    assert out[:n].tolist() == union[(union >= lo) & (union < lo + span)].tolist()


@pytest.mark.parametrize("resolution", [0.01, 0.025])
def test_the_costs_pass_from_the_raytrace_listing_equals_the_one_that_scans_the_grid(resolution: float) -> None:
    # the listing (cells nonzero before the scan, and those it marked) is a superset of the grid's lethal cells
    grid_map = build_store_map()
    lidar = Lidar(StaticRayGrid.from_map(grid_map))
    packed = pack_obstacles([Obstacle("cylinder", 6.0, 0.7, 0.5), Obstacle("box", 7.2, -0.6, 0.4, 0.3)])
    cfg = LocalCostmapSettings(use_static_layer=True, resolution=resolution)
    listed, scanned = LocalCostmap(cfg, static_map=grid_map), LocalCostmap(cfg, static_map=grid_map)
    layered = scanned._layered
    costs_pass = layered.update_costs

    def void_then_pass() -> CellBounds:
        scanned.obstacle_layer.listing[:] = 0
        return costs_pass()

    layered.update_costs = void_then_pass
    used = 0
    for i in range(30):
        pose = Pose(4.0 + 0.1 * i, 0.3 * math.sin(i / 4), 0.15 * i)
        scan = lidar.scan(pose.x, pose.y, pose.yaw, packed)
        got = listed.update(pose, scan).costs
        layer = listed.obstacle_layer
        n_occ, lo, hi, n_fresh = layer.listing.tolist()
        if lo < hi:
            used += 1
            flat = layer.grid.reshape(-1)
            nonzero = np.flatnonzero(flat[lo:hi]) + lo
            assert set(nonzero.tolist()) <= set(layer._occ[:n_occ].tolist()) | set(layer._fresh[:n_fresh].tolist())
        assert np.array_equal(got, scanned.update(pose, scan).costs)
    assert used > 0 and (got == LETHAL).sum() > 50


def test_clear_forgets_obstacles() -> None:
    local = LocalCostmap()
    local.update(Pose(0.0, 0.0, 0.0), _scan([1.0, 1.0, 1.2]))
    assert (local.costmap.costs == LETHAL).any()
    local.clear()
    assert not local.costmap.costs.any()


def test_local_static_layer_follows_the_map() -> None:
    grid_map = _map(200, 200, occupied=[(100, c) for c in range(200)], origin=(-5.0, -5.0, 0.0))
    local = LocalCostmap(LocalCostmapSettings(use_static_layer=True), static_map=grid_map)
    for x in (0.0, 0.37, 1.91):
        costs = local.update(Pose(x, -0.6, 0.0), None).costs
        assert local.costmap.cost_at(x, 0.02) == LETHAL  # the wall row y in [0, 0.05)
        assert local.costmap.cost_at(x, 0.17) == INSCRIBED
        assert np.array_equal(costs, _oracle(costs == LETHAL, 0.2))


def test_local_static_layer_needs_a_map() -> None:
    with pytest.raises(ConfigError, match="use_static_layer"):
        LocalCostmap(LocalCostmapSettings(use_static_layer=True))


def test_local_static_layer_needs_the_map_resolution() -> None:
    with pytest.raises(ConfigError, match="resolution"):
        LocalCostmap(LocalCostmapSettings(use_static_layer=True, resolution=0.1), static_map=_map(10, 10))


def test_rotated_map_is_rejected() -> None:
    with pytest.raises(ConfigError, match="origin"):
        GlobalCostmap(_map(10, 10, origin=(0.0, 0.0, 0.3)))


def test_window_smaller_than_a_cell_is_rejected() -> None:
    with pytest.raises(ConfigError, match="width_m"):
        LocalCostmap(LocalCostmapSettings(width_m=0.01))


# --- unknown space ------------------------------------------------------------------------------------

def test_unknown_cells_are_free_unless_tracked() -> None:
    grid_map = _map(40, 40, unknown=[(5, 5)], occupied=[(20, 20)])
    assert GlobalCostmap(grid_map).costmap.costs[5, 5] == FREE_SPACE
    tracked = GlobalCostmap(grid_map, GlobalCostmapSettings(track_unknown_space=True)).costmap.costs
    assert tracked[5, 5] == NO_INFORMATION


def test_inflation_keeps_unknown_unless_inscribed() -> None:
    unknown = [(20, c) for c in range(10, 30)]
    grid_map = _map(40, 40, unknown=unknown, occupied=[(20, 4)])
    costs = GlobalCostmap(grid_map, GlobalCostmapSettings(track_unknown_space=True)).costmap.costs
    assert costs[20, 8] == INSCRIBED  # a free cell 0.2 m from the obstacle
    assert costs[20, 10] == NO_INFORMATION  # unknown cell at 0.3 m: cost 91 does not overwrite unknown
    grid_map = _map(40, 40, unknown=unknown, occupied=[(20, 6)])
    costs = GlobalCostmap(grid_map, GlobalCostmapSettings(track_unknown_space=True)).costmap.costs
    assert costs[20, 10] == INSCRIBED  # unknown cell at 0.2 m: inscribed does


def test_scan_clears_unknown_space_when_tracked() -> None:
    config = LocalCostmapSettings(track_unknown_space=True, use_inflation_layer=False, footprint_clearing_enabled=False)
    local = LocalCostmap(config)
    costs = local.update(Pose(0.01, 0.01, 0.0), _scan([1.0])).costs
    assert local.costmap.cost_at(0.5, 0.01) == FREE_SPACE
    assert local.costmap.cost_at(1.01, 0.01) == LETHAL
    assert local.costmap.cost_at(0.01, 1.0) == NO_INFORMATION
    assert int((costs != NO_INFORMATION).sum()) == 21  # the sensor cell to the return, both included


# --- global costmap -----------------------------------------------------------------------------------

def test_global_update_is_bounded_and_exact() -> None:
    grid_map = build_store_map()
    lidar = Lidar(StaticRayGrid.from_map(grid_map))
    glob = GlobalCostmap(grid_map)
    with_box = pack_obstacles([Obstacle("box", 6.0, 0.5, 0.5, 0.3), Obstacle("cylinder", 5.0, -1.0, 0.4)])
    pose = Pose(4.5, 0.0, 0.2)
    glob.update(pose, lidar.scan(pose.x, pose.y, pose.yaw, with_box))
    bounds = glob.last_bounds
    assert bounds.col1 - bounds.col0 <= 2 * (60 + 8) + 1 and bounds.row1 - bounds.row0 <= 2 * (60 + 8) + 1
    costs = glob.costmap.costs.copy()
    static_only = GlobalCostmap(grid_map).costmap.costs
    new_lethal = np.argwhere((costs == LETHAL) & (static_only != LETHAL))
    xs, ys = glob.costmap.cell_to_world(new_lethal[:, 1], new_lethal[:, 0])
    assert (np.hypot(xs - 6.0, ys - 0.5) < 0.4).sum() >= 5  # the box's visible faces
    assert np.array_equal(costs, _oracle(costs == LETHAL, 0.4))
    # the obstacle goes away: its marks and their inflation are cleared by the next scans
    empty = pack_obstacles([])
    glob.update(pose, lidar.scan(pose.x, pose.y, pose.yaw, empty))
    assert np.array_equal(glob.costmap.costs, _oracle(glob.costmap.costs == LETHAL, 0.4))
    assert (glob.costmap.costs != static_only).sum() < (costs != static_only).sum()
    glob.clear()
    assert np.array_equal(glob.costmap.costs, static_only)


# --- plumbing -----------------------------------------------------------------------------------------


def test_sensing_several_scans_then_refreshing_equals_updating_after_each() -> None:
    grid_map = build_store_map()
    lidar = Lidar(StaticRayGrid.from_map(grid_map))
    obstacles = pack_obstacles([Obstacle("box", 6.0, 0.5, 0.5, 0.3), Obstacle("cylinder", 5.0, -1.0, 0.4)])
    # the robot drives past the obstacles, which then vanish: marks, clearings and their inflation all change
    poses = [Pose(3.5 + 0.3 * k, -0.1 * k, 0.2 - 0.05 * k) for k in range(8)]
    scans = [lidar.scan(p.x, p.y, p.yaw, obstacles if k < 5 else pack_obstacles([])) for k, p in enumerate(poses)]
    eager, lazy = GlobalCostmap(grid_map), GlobalCostmap(grid_map)
    windows = []
    for k, (pose, scan) in enumerate(zip(poses, scans, strict=True)):
        eager.update(pose, scan)
        windows.append(eager.last_bounds)
        lazy.sense(pose, scan)
        if k % 3 == 2:
            before = lazy.last_bounds
            assert lazy.refresh() is lazy.costmap
            assert np.array_equal(lazy.costmap.costs, eager.costmap.costs), k
            union = windows[-3].union(windows[-2]).union(windows[-1])
            assert lazy.last_bounds == union and lazy.last_bounds != before
    assert not np.array_equal(lazy.costmap.costs, eager.costmap.costs)  # two scans sensed, not yet recomputed
    lazy.refresh()
    assert np.array_equal(lazy.costmap.costs, eager.costmap.costs)
    lazy.refresh()  # nothing sensed since: nothing recomputed
    assert lazy.last_bounds.empty and np.array_equal(lazy.costmap.costs, eager.costmap.costs)


def test_layers_follow_the_protocol() -> None:
    grid_map = _map(10, 10)
    layers = [StaticLayer(grid_map), ObstacleLayer(), InflationLayer(inflation_radius_m=0.2, inscribed_radius_m=0.2)]
    assert all(isinstance(layer, Layer) for layer in layers)


def test_cell_bounds_union_expand_clip() -> None:
    a = CellBounds(2, 3, 5, 6)
    assert a.union(CellBounds(0, 0, 0, 0)) == a
    assert a.union(CellBounds(4, 1, 9, 4)) == CellBounds(2, 1, 9, 6)
    assert a.expanded(3).clipped(7, 100) == CellBounds(0, 0, 7, 9)
    assert CellBounds(3, 3, 3, 5).expanded(2).empty


def test_occupancy_grid_values_follow_costmap_2d_publisher() -> None:
    costs = np.array([[0, 1, 2, 128], [252, 253, 254, 255]], dtype=np.uint8)
    values = to_occupancy_grid_values(costs)
    assert values.dtype == np.int8
    # 1 + 97·(c − 1) // 251: c=2 → 1, c=128 → 50, c=252 → 98
    assert values.tolist() == [[0, 1, 1, 50], [98, 99, 100, -1]]


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-50, 50), y=st.floats(-50, 50), ox=st.floats(-20, 20), oy=st.floats(-20, 20),
       res=st.sampled_from([0.025, 0.05, 0.1, 0.5]))
def test_world_cell_world_stays_within_half_a_cell(x: float, y: float, ox: float, oy: float, res: float) -> None:
    cm = Costmap2D(np.zeros((4, 4), dtype=np.uint8), res, ox, oy)
    col, row = cm.world_to_cell(x, y)
    wx, wy = cm.cell_to_world(col, row)
    assert abs(float(wx) - x) <= 0.5 * res + 1e-9
    assert abs(float(wy) - y) <= 0.5 * res + 1e-9


def test_keyword_shortcuts_override_the_config() -> None:
    local = LocalCostmap(size_m=3.0, resolution=0.1, inflation_radius=0.3)
    assert local.costmap.costs.shape == (30, 30) and local.config.inflation_radius_m == 0.3
    glob = GlobalCostmap(_map(41, 41, occupied=[(20, 20)]), inflation_radius=0.2)
    assert glob.costmap.costs[20, 25] == FREE_SPACE  # 0.25 m: beyond the 0.2 m radius
    with pytest.raises(ConfigError, match="LocalCostmapSettings: field 'resolution': Input should be greater than 0"):
        LocalCostmap(resolution=-0.1)


def _leaving_runs_reference(grid: np.ndarray, strip: CellBounds, along_rows: bool, gap: int) -> list[CellBounds]:
    """The runs of a strip's lethal rows (columns) as numpy finds them: split where two are ``gap`` or more apart."""
    block = grid[strip.row0:strip.row1, strip.col0:strip.col1] == LETHAL
    hits = np.flatnonzero(block.any(axis=1 if along_rows else 0))
    out = []
    if hits.size:
        breaks = np.flatnonzero(np.diff(hits) >= gap)
        for lo, hi in zip(np.r_[hits[0], hits[breaks + 1]].tolist(), np.r_[hits[breaks], hits[-1]].tolist(),
                          strict=True):
            out.append(CellBounds(strip.col0, strip.row0 + lo, strip.col1, strip.row0 + hi + 1) if along_rows
                       else CellBounds(strip.col0 + lo, strip.row0, strip.col0 + hi + 1, strip.row1))
    return out


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.integers(-7, 7), st.integers(-7, 7), st.integers(1, 9),
       st.floats(0.0, 0.3))
def test_leaving_runs_are_the_strips_runs_of_lethal_cells(seed: int, dcol: int, drow: int, gap: int,
                                                           density: float) -> None:
    from ctxnav.nav.costmap import _leaving_runs, entered_strips

    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((23, 31)) < density, LETHAL, 0).astype(np.uint8)
    for strip in entered_strips(grid.shape, -dcol, -drow):
        along_rows = strip.col1 - strip.col0 < grid.shape[1]
        got = [CellBounds(*row) for row in _leaving_runs(grid, *strip, along_rows, gap).tolist()]
        assert got == _leaving_runs_reference(grid, strip, along_rows, gap)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.integers(1, 12), st.integers(1, 12), st.integers(-14, 14),
       st.integers(-14, 14), st.sampled_from([np.uint8, np.float64]))
def test_shift_grid_moves_cells_and_fills_the_uncovered_ones(seed: int, rows: int, cols: int, dcol: int,
                                                             drow: int, dtype: type) -> None:
    from ctxnav.nav.costmap import shift_grid

    grid = np.random.default_rng(seed).integers(0, 250, (rows, cols)).astype(dtype)
    want = np.full_like(grid, 7)
    for r in range(rows):
        for c in range(cols):
            if 0 <= r + drow < rows and 0 <= c + dcol < cols:
                want[r, c] = grid[r + drow, c + dcol]
    shift_grid(grid, dcol, drow, 7)
    assert np.array_equal(grid, want)


def test_a_stamp_is_binary_exactly_when_the_inflation_radius_stays_inside_the_inscribed_radius() -> None:
    # 0.2 m at 0.01 m against the Boxer's 0.23 m: every cell within 20 cells is 253, the centre 254
    kernel = inflation_kernel(0.01, 0.2, 0.23, 10.0)
    half = costmap._kernel_half_widths(kernel, 20)
    assert costmap._kernel_is_binary(kernel, 20, half)
    assert half[20] == 20 and half[0] == 0
    # 0.2 m against 0.09 m: the costs decay beyond the inscribed radius
    kernel = inflation_kernel(0.01, 0.2, 0.09, 10.0)
    assert not costmap._kernel_is_binary(kernel, 20, costmap._kernel_half_widths(kernel, 20))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), density=st.floats(0.0, 0.3), window=st.tuples(
    st.integers(0, 29), st.integers(0, 29), st.integers(1, 30), st.integers(1, 30)), use_static=st.booleans())
def test_binary_stamping_equals_stamping_every_source_cell(seed, density, window, use_static) -> None:
    rng = np.random.default_rng(seed)
    master = np.where(rng.random((30, 30)) < density, LETHAL, 0).astype(np.uint8)
    master[rng.random((30, 30)) < 0.05] = NO_INFORMATION
    if density > 0.1:
        master[5:12, 3:20] = LETHAL  # a block with an interior that is no source
    static = (rng.random((30, 30)) < 0.5).astype(np.uint8) * (master == LETHAL) if use_static else \
        np.zeros((30, 30), dtype=np.uint8)
    kernel = inflation_kernel(0.05, 0.2, 0.23, 10.0)  # radius 4 cells, binary
    r0, c0 = window[0], window[1]
    r1, c1 = min(r0 + window[2], 30), min(c0 + window[3], 30)
    out = np.zeros((30, 30), dtype=np.uint8)
    costmap._stamp_sources(master, 0, 30, 0, 30, r0, r1, c0, c1, kernel, 4, static, 0, 0, use_static, out)
    want = np.zeros((30, 30), dtype=np.uint8)
    lethal = np.pad(master == LETHAL, 1, constant_values=True)
    for r, c in zip(*np.nonzero(master == LETHAL), strict=True):
        border = not (lethal[r, c + 1] and lethal[r + 2, c + 1] and lethal[r + 1, c] and lethal[r + 1, c + 2])
        if not border or static[r, c]:
            continue
        for dr in range(-4, 5):
            for dc in range(-4, 5):
                rr, cc = r + dr, c + dc
                if r0 <= rr < r1 and c0 <= cc < c1:
                    want[rr, cc] = max(want[rr, cc], kernel[4 + dr, 4 + dc])
    np.testing.assert_array_equal(out, want)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), moves=st.lists(st.tuples(st.integers(-70, 70), st.integers(-70, 70)),
                                                   min_size=1, max_size=8))
@example(seed=0, moves=[(20_000_000, -20_000_000), (-20_000_000, 20_000_000)])  # an odometry jump and back
def test_the_static_mask_is_the_map_s_lethal_cells_under_the_window_wherever_it_moves(seed, moves) -> None:
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((40, 30)) < 0.2, OCCUPIED, FREE).astype(np.int8)
    static = StaticLayer(OccupancyMap(data=data, resolution=0.05, origin=(0.0, 0.0, 0.0)))
    inflation = InflationLayer(inflation_radius_m=0.2, inscribed_radius_m=0.23)
    inflation.set_static_sources(static)
    master = Costmap2D(np.zeros((12, 16), dtype=np.uint8), 0.05, 0.3, 0.5)  # cell (0, 0) on map cell (10, 6)
    inflation.match_size(master)
    dcol, drow = 6, 10
    lethal = data == OCCUPIED
    for mc, mr in moves:  # the window also leaves the map, far enough to rebuild the padded mask
        inflation.update_origin(master, mc, mr)
        dcol, drow = dcol + mc, drow + mr
        mask, m_r, m_c = inflation.static_mask()
        assert m_r >= 0 and m_c >= 0 and m_r + 12 <= mask.shape[0] and m_c + 16 <= mask.shape[1]
        # bounded by the map and three windows on each side, however far the window went (a jump of 10^6 m
        # once asked for 317 GiB)
        assert mask.size <= (40 + 6 * 12) * (30 + 6 * 16)
        want = np.zeros((12, 16), dtype=np.uint8)
        rows = np.arange(12)[:, None] + drow
        cols = np.arange(16)[None, :] + dcol
        inside = (rows >= 0) & (rows < 40) & (cols >= 0) & (cols < 30)
        want[inside] = lethal[np.clip(rows, 0, 39), np.clip(cols, 0, 29)][inside]
        np.testing.assert_array_equal(mask[m_r:m_r + 12, m_c:m_c + 16], want)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(ex=st.floats(-600.0, 600.0), ey=st.floats(-600.0, 600.0), yaw=st.floats(-20.0, 20.0),
       beams=st.sampled_from([(720, 1.5 * math.pi), (360, 2.0 * math.pi), (1081, math.pi), (7, 0.2)]))
def test_the_raytrace_s_fast_candidate_beams_hold_the_exact_ones(ex, ey, yaw, beams) -> None:
    n, fov = beams
    inc = fov / n
    mid = -0.5 * fov + 0.5 * (n - 1) * inc
    k0, k1 = costmap._candidate_beams(ex, ey, yaw, mid, inc, n)
    e0, e1 = costmap._candidate_beams_exact(ex, ey, yaw, mid, inc, n)
    assert k0 <= e0 and k1 >= e1
    # and not many more: the error bound widens the range by a fraction of a beam
    assert (k1 - k0) - (e1 - e0) <= 2 + 0.1 * (e1 - e0)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(y=st.floats(-1e4, 1e4), x=st.floats(-1e4, 1e4))
def test_fast_atan2_is_within_its_error_bound(y, x) -> None:
    # the raytrace asks only off the sensor's cell (x = y = 0 never); on the negative x axis both ends of (-pi, pi]
    err = abs(costmap._fast_atan2(y, x) - math.atan2(y, x))
    assert (x == 0.0 and y == 0.0) or err <= 2e-6 or abs(err - 2.0 * math.pi) <= 2e-6


@settings(max_examples=120, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), x=st.floats(-0.5, 3.0), y=st.floats(-0.5, 3.0), yaw=st.floats(-4.0, 4.0),
       res=st.sampled_from([0.01, 0.03, 0.05]), density=st.sampled_from([0.0, 0.002, 0.3]))
def test_footprint_clearing_frees_exactly_the_convex_fill_cells(seed, x, y, yaw, res, density) -> None:
    from ctxnav.world.footprint import convex_fill_cells, transform_polygon
    from ctxnav.world.robot import default_robot

    vertices = np.ascontiguousarray(default_robot().polygon.padded(0.01).vertices)
    rng = np.random.default_rng(seed)
    shape = (int(2.5 / res), int(3.0 / res))
    grid = np.where(rng.random(shape) < density, LETHAL, 0).astype(np.uint8)
    want = grid.copy()
    want_changed = np.array([-1, -1, -1, -1])  # cmin, rmin, cmax, rmax over the cells that change
    poly = transform_polygon(vertices, x, y, yaw)
    on_grid = all(px >= 0.0 and py >= 0.0 and int(px / res) < shape[1] and int(py / res) < shape[0]
                  for px, py in poly)
    if on_grid:
        for c, r in convex_fill_cells(poly, 0.0, 0.0, res):
            if 0 <= r < shape[0] and 0 <= c < shape[1] and want[r, c] != 0:
                want[r, c] = 0
                want_changed = np.array([c, r, c, r]) if want_changed[2] < 0 else np.array(
                    [min(want_changed[0], c), min(want_changed[1], r), max(want_changed[2], c),
                     max(want_changed[3], r)])
    tile = max(shape) + 1  # one tile: its window is the union of the changed cells
    changed = costmap._new_change_record(shape[0], shape[1], tile)
    costmap._clear_polygon(grid, vertices, x, y, yaw, 0.0, 0.0, res, changed)
    np.testing.assert_array_equal(grid, want)
    hit = costmap._hit_tiles(changed)
    if want_changed[2] < 0:
        assert hit.shape == (0, 4)
    else:
        assert hit.tolist() == [[want_changed[0], want_changed[1], want_changed[2] + 1, want_changed[3] + 1]]


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), tile=st.integers(1, 9), rounds=st.integers(1, 3))
def test_a_change_record_lists_each_changed_tile_s_window_and_resets_to_unchanged(seed, tile, rounds) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(1, 30)), int(rng.integers(1, 30))
    changed = costmap._new_change_record(rows, cols, tile)
    fresh = changed.copy()
    for _ in range(rounds):
        cells = rng.integers(0, rows * cols, int(rng.integers(0, 40)))
        for idx in cells:
            costmap._note(changed, int(idx), cols)
        want = {}
        for idx in cells:
            r, c = divmod(int(idx), cols)
            key = (r // tile) * -(-cols // tile) + c // tile
            c0, r0, c1, r1 = want.get(key, (c, r, c + 1, r + 1))
            want[key] = (min(c0, c), min(r0, r), max(c1, c + 1), max(r1, r + 1))
        assert costmap._hit_tiles(changed).tolist() == [list(want[k]) for k in sorted(want)]
        costmap._reset_tiles(changed)
        np.testing.assert_array_equal(changed[:4 + 4 * int(changed[2])], fresh[:4 + 4 * int(fresh[2])])


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), dcol=st.integers(-40, 40), drow=st.integers(-40, 40),
       density=st.floats(0.0, 0.2), gap=st.integers(1, 9))
def test_the_compiled_move_windows_equal_the_strips_and_runs_they_replace(seed, dcol, drow, density, gap) -> None:
    from ctxnav.nav.costmap import _entered_windows, _leaving_runs, _leaving_windows, entered_strips

    rng = np.random.default_rng(seed)
    rows, cols = 23, 31
    grid = np.where(rng.random((rows, cols)) < density, LETHAL, 0).astype(np.uint8)
    assert _entered_windows(rows, cols, dcol, drow).tolist() == [list(b) for b in entered_strips((rows, cols), dcol,
                                                                                                   drow)]
    want = []
    for strip in entered_strips((rows, cols), -dcol, -drow):
        for c0, r0, c1, r1 in _leaving_runs(grid, *strip, strip.col1 - strip.col0 < cols, gap).tolist():
            moved = CellBounds(c0, r0, c1, r1).shifted(-dcol, -drow)
            a0 = min(max(moved.col0, 0), cols - 1)
            b0 = min(max(moved.row0, 0), rows - 1)
            want.append([a0, b0, max(min(moved.col1, cols), a0 + 1), max(min(moved.row1, rows), b0 + 1)])
    none = np.zeros(0, dtype=np.int64)
    assert _leaving_windows(grid, dcol, drow, gap, none, none, np.zeros(4, dtype=np.int64)).tolist() == want
    # from a raytrace listing of the whole grid: a superset of the lethal cells (cleared ones, other values), split
    # between the cells occupied before the scan and those it marked
    grid[(rng.random((rows, cols)) < 0.02) & (grid == 0)] = 7
    listed = np.union1d(np.flatnonzero(grid), rng.integers(0, rows * cols, 5))
    fresh_mask = rng.random(listed.size) < 0.3
    occ, fresh = listed[~fresh_mask].astype(np.int64), listed[fresh_mask].astype(np.int64)
    listing = np.array([occ.size, 0, rows * cols, fresh.size], dtype=np.int64)
    assert _leaving_windows(grid, dcol, drow, gap, occ, fresh, listing).tolist() == want


def _sources_master(rng: np.random.Generator, rows: int, cols: int, kind: str) -> np.ndarray:
    """A master of lethal cells shaped like lidar returns: staircase lines, walls one cell wide, blobs, noise."""
    master = np.zeros((rows, cols), dtype=np.uint8)
    for _ in range(int(rng.integers(1, 6))):
        r, c = int(rng.integers(0, rows)), int(rng.integers(0, cols))
        length = int(rng.integers(1, 2 * rows))
        if kind == "lines":
            slope = float(rng.uniform(-3.0, 3.0))
            for t in range(length):
                rr, cc = r + t, c + int(round(slope * t))
                if 0 <= rr < rows and 0 <= cc < cols:
                    master[rr, cc] = LETHAL
        elif kind == "walls":
            master[r:r + length, c:c + int(rng.integers(1, 3))] = LETHAL
        else:
            master[r:r + int(rng.integers(1, 8)), c:c + int(rng.integers(1, 8))] = LETHAL
    master[rng.random((rows, cols)) < (0.3 if kind == "noise" else 0.01)] = LETHAL
    return master


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["lines", "walls", "blobs", "noise"]),
       window=st.tuples(st.integers(0, 59), st.integers(0, 59), st.integers(1, 60), st.integers(1, 60)),
       use_static=st.booleans())
def test_chained_binary_stamps_equal_stamping_run_by_run(seed, kind, window, use_static) -> None:
    # "noise" gives more runs than one batch (_RUN_BATCH): chains are cut between batches
    rng = np.random.default_rng(seed)
    master = _sources_master(rng, 60, 60, kind)
    static = ((rng.random((60, 60)) < 0.3) & (master == LETHAL)).astype(np.uint8) if use_static else \
        np.zeros((60, 60), dtype=np.uint8)
    kernel = inflation_kernel(0.05, 0.2, 0.23, 10.0)  # radius 4 cells, binary
    half = costmap._kernel_half_widths(kernel, 4)
    r0, c0 = window[0], window[1]
    r1, c1 = min(r0 + window[2], 60), min(c0 + window[3], 60)
    chained = np.zeros((60, 60), dtype=np.uint8)
    costmap._stamp_sources_shaped(master, 0, 60, 0, 60, r0, r1, c0, c1, kernel, 4, half, True, static, 0, 0,
                                  use_static, costmap._NO_CELLS, -1, costmap._NO_CELLS, chained)
    # the plain stamp: every run stamps every kernel row, reading the kernel's entries
    plain = np.zeros((60, 60), dtype=np.uint8)
    costmap._stamp_sources_shaped(master, 0, 60, 0, 60, r0, r1, c0, c1, kernel, 4, half, False, static, 0, 0,
                                  use_static, costmap._NO_CELLS, -1, costmap._NO_CELLS, plain)
    np.testing.assert_array_equal(chained, plain)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["lines", "walls", "blobs", "noise"]),
       window=st.tuples(st.integers(0, 49), st.integers(0, 52), st.integers(1, 50), st.integers(1, 53)),
       binary=st.booleans(), use_static=st.booleans())
def test_sources_from_the_obstacle_list_equal_scanning_the_master(seed, kind, window, binary, use_static) -> None:
    # the master's lethal cells are the obstacle grid's and the static ones; the list holds the obstacle grid's
    rng = np.random.default_rng(seed)
    obstacle = _sources_master(rng, 50, 53, kind)  # 53 columns: rows and 64-byte blocks do not align
    static = ((rng.random((50, 53)) < 0.1) if use_static else np.zeros((50, 53), dtype=bool)).astype(np.uint8)
    master = np.where((obstacle == LETHAL) | (static != 0), LETHAL, 0).astype(np.uint8)
    kernel = inflation_kernel(0.05, 0.2, 0.23 if binary else 0.09, 10.0)
    half = costmap._kernel_half_widths(kernel, 4)
    r0, c0 = window[0], window[1]
    r1, c1 = min(r0 + window[2], 50), min(c0 + window[3], 53)
    sr0, sr1, sc0, sc1 = max(r0 - 4, 0), min(r1 + 4, 50), max(c0 - 4, 0), min(c1 + 4, 53)
    cells = np.zeros(master.size, dtype=np.int64)
    n = costmap._lethal_cells(obstacle, 0, master.size, cells)
    starts = np.zeros(51, dtype=np.int64)
    costmap._row_starts(cells, n, 53, starts)
    np.testing.assert_array_equal(starts, np.searchsorted(cells[:n], np.arange(51) * 53))
    listed = np.zeros((50, 53), dtype=np.uint8)
    costmap._stamp_sources_shaped(master, sr0, sr1, sc0, sc1, r0, r1, c0, c1, kernel, 4, half, binary, static, 0, 0,
                                  use_static, cells, n, starts, listed)
    scanned = np.zeros((50, 53), dtype=np.uint8)
    costmap._stamp_sources_shaped(master, sr0, sr1, sc0, sc1, r0, r1, c0, c1, kernel, 4, half, binary, static, 0, 0,
                                  use_static, costmap._NO_CELLS, -1, costmap._NO_CELLS, scanned)
    np.testing.assert_array_equal(listed, scanned)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), shape=st.tuples(st.integers(1, 40), st.integers(1, 70)),
       density=st.sampled_from([0.0, 0.003, 0.05, 0.5]), span=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)))
def test_the_lethal_cell_list_is_the_grid_s_lethal_cells_in_flat_order(seed, shape, density, span) -> None:
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random(shape) < density, LETHAL, 0).astype(np.uint8)
    grid[rng.random(shape) < 0.05] = 7  # other nonzero values are not listed
    lo, hi = sorted(int(f * grid.size) for f in span)
    cells = np.zeros(grid.size, dtype=np.int64)
    n = costmap._lethal_cells(grid, lo, hi, cells)
    want = np.flatnonzero(grid.reshape(-1) == LETHAL)
    np.testing.assert_array_equal(cells[:n], want[(want >= lo) & (want < hi)])
    # every occupied cell, appended after a first entry (the raytrace lists row range after row range)
    flat = grid.reshape(-1)
    n = costmap._occupied_cells(flat, flat[:flat.size - flat.size % 8].view(np.uint64), lo, hi, False, cells, 1)
    want = np.flatnonzero(flat)
    np.testing.assert_array_equal(cells[1:n], want[(want >= lo) & (want < hi)])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), offset=st.tuples(st.integers(-30, 40), st.integers(-30, 40)),
       binary=st.booleans(), with_static=st.booleans(), windows=st.lists(st.tuples(
           st.integers(0, 35), st.integers(0, 35), st.integers(1, 36), st.integers(1, 36)), min_size=1, max_size=4))
def test_the_fused_costs_pass_equals_the_layer_by_layer_pass(seed, offset, binary, with_static, windows) -> None:
    # the fused pass writes each window once (layers' maximum) and stamps into the master; the generic pass
    # is the layers' own update_costs, inflation from a scan of the master into a scratch grid
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((40, 50)) < 0.05, OCCUPIED, FREE).astype(np.int8)
    grid_map = OccupancyMap(data=data, resolution=0.05, origin=(0.0, 0.0, 0.0))
    results = []
    for fast in (True, False):
        master = Costmap2D(np.zeros((36, 36), dtype=np.uint8), 0.05, offset[0] * 0.05, offset[1] * 0.05)
        layers: list[Layer] = []
        inflation = InflationLayer(inflation_radius_m=0.2, inscribed_radius_m=0.23 if binary else 0.09)
        if with_static:
            static = StaticLayer(grid_map)
            inflation.set_static_sources(static)
            layers.append(static)
        obstacles = ObstacleLayer()
        layers += [obstacles, inflation]
        layered = LayeredCostmap(master, layers)
        layered.update(Pose(0.0, 0.0, 0.0), None)
        obstacles.grid[:] = _sources_master(np.random.default_rng(seed), 36, 36, "blobs")
        boxes = np.array([(c0, r0, min(c0 + w, 36), min(r0 + h, 36)) for r0, c0, h, w in windows], dtype=np.int64)
        if fast:
            assert layered._fast_pass(boxes)
        else:
            layered._generic_pass([CellBounds(*b) for b in boxes.tolist()])
        results.append(master.costs.copy())
    np.testing.assert_array_equal(results[0], results[1])


@settings(max_examples=300, deadline=None, derandomize=True)
@given(x0=st.integers(-50, 50), y0=st.integers(-50, 50), x1=st.integers(-50, 50), y1=st.integers(-50, 50),
       cx=st.integers(-60, 60), cy=st.integers(-60, 60), end=st.integers(0, 110))
def test_the_line_membership_test_equals_the_bresenham_division(x0, y0, x1, y1, cx, cy, end) -> None:
    # the plain test: the minor-axis offset of the line's i-th cell is (da // 2 + i * db) // da
    dx, dy = x1 - x0, y1 - y0
    if abs(dx) >= abs(dy):
        i, m, da, db = (cx - x0) * (1 if dx > 0 else -1), (cy - y0) * (1 if dy > 0 else -1), abs(dx), abs(dy)
    else:
        i, m, da, db = (cy - y0) * (1 if dy > 0 else -1), (cx - x0) * (1 if dx > 0 else -1), abs(dy), abs(dx)
    want = 0 <= i <= end and (m == 0 if da == 0 else m == (da // 2 + i * db) // da)
    assert bool(costmap._on_line(cx, cy, x0, y0, x1, y1, end)) == want


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), raytrace=st.sampled_from([0.0, 0.3, 1.0, 3.0, 1.4142135623730951]),
       res=st.sampled_from([0.01, 0.05, 0.1]))
def test_beam_lines_shorten_exactly_the_lines_beyond_the_raytrace_range(seed, raytrace, res) -> None:
    rng = np.random.default_rng(seed)
    n = 200
    angles = rng.uniform(-math.pi, math.pi, n)
    ranges = rng.uniform(0.0, 4.0, n)
    ranges[rng.random(n) < 0.05] = math.inf
    lines = np.zeros((n, 4), dtype=np.int64)
    costmap._beam_lines(0.0, 0.0, res, 60, 70, 1.5, 1.3, 1.0, 0.0, np.cos(angles), np.sin(angles), ranges, 0.0, 5.0,
                        raytrace, False, lines)
    x0, y0 = int(1.5 / res), int(1.3 / res)
    max_cells = max(0.0, math.ceil(raytrace / res))
    for k in range(n):
        if lines[k, 3]:
            dx, dy = lines[k, 0] - x0, lines[k, 1] - y0
            da = max(abs(dx), abs(dy))
            dist = math.hypot(dx, dy)
            scale = 1.0 if dist == 0.0 else min(1.0, max_cells / dist)
            assert lines[k, 2] == min(int(scale * da), da)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), fov=st.sampled_from([1.5 * math.pi, math.pi, 0.3, 2.0 * math.pi]),
       yaw=st.floats(-math.pi, math.pi))
def test_the_fast_raytrace_equals_the_reference_with_obstacles_all_around_the_sensor(seed, fov, yaw) -> None:
    # a scan short of a full circle skips the candidate beams past its first and last beam without visiting
    # them: the occupied cells behind the sensor (every candidate there) must stay as the reference leaves them
    rng = np.random.default_rng(seed)
    grids = []
    n = 90
    ranges = rng.uniform(0.1, 1.2, n)
    ranges[rng.random(n) < 0.2] = math.inf
    occupied = np.where(rng.random((50, 50)) < 0.15, LETHAL, FREE_SPACE).astype(np.uint8)
    for reference in (False, True):
        master = Costmap2D(np.zeros((50, 50), dtype=np.uint8), RES, 0.0, 0.0)
        layer = ObstacleLayer(obstacle_range_m=1.0, raytrace_range_m=1.5)
        layer.match_size(master)
        layer.reference = reference
        layer.grid[:] = occupied
        scan = Scan(ranges, -0.5 * fov, fov / n, 0.05, 2.0)
        layer.mark_and_clear(scan, 1.23, 1.31, yaw)
        grids.append(layer.grid.copy())
    np.testing.assert_array_equal(grids[0], grids[1])
    assert (grids[0] != occupied).any()
