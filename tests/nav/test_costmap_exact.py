"""The local costmap at 0.01 m against a plain full-grid reference, and costmap_2d's obstacle-layer rules.

The reference keeps its own obstacle grid, traces every beam cell by cell in plain Python as
``costmap_2d`` does (``ObstacleLayer::raytraceFreespace``, ``Costmap2D::raytraceLine``), marks, clears
the footprint, and inflates the whole window with scipy's exact distance transform after every scan.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from ctxnav.nav.costmap import (
    FREE_SPACE,
    INSCRIBED,
    LETHAL,
    LocalCostmap,
    LocalCostmapSettings,
    inflation_cost,
)
from ctxnav.sim.lidar import Scan
from ctxnav.world.footprint import Footprint, convex_fill_cells
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OCCUPIED, OccupancyMap
from ctxnav.world.robot import default_robot

RES = 0.01
SIDE = 1.2  # metres: 120 × 120 cells keeps the plain-Python reference quick


class _Reference:
    """Full-grid costmap: plain-Python raytrace and marking, footprint clearing, scipy inflation."""

    def __init__(self, cfg: LocalCostmapSettings, footprint: Footprint, static: OccupancyMap | None = None) -> None:
        self.cfg = cfg
        self.static = static
        self.anchor = (static.origin[0], static.origin[1]) if static is not None else (0.0, 0.0)
        self.footprint = footprint.padded(cfg.footprint_padding_m)
        self.n = int(round(cfg.width_m / cfg.resolution))
        self.grid = np.zeros((self.n, self.n), dtype=np.uint8)
        self.cell = None  # origin cell (col, row) on the world grid

    def _follow(self, pose: Pose) -> tuple[float, float]:
        res = self.cfg.resolution
        col = math.floor((pose.x - self.anchor[0]) / res) - self.n // 2
        row = math.floor((pose.y - self.anchor[1]) / res) - self.n // 2
        if self.cell is not None and (col, row) != self.cell:
            dcol, drow = col - self.cell[0], row - self.cell[1]
            moved = np.zeros_like(self.grid)
            for r in range(self.n):
                for c in range(self.n):
                    rr, cc = r + drow, c + dcol
                    if 0 <= rr < self.n and 0 <= cc < self.n:
                        moved[r, c] = self.grid[rr, cc]
            self.grid = moved
        self.cell = (col, row)
        return self.anchor[0] + col * res, self.anchor[1] + row * res

    def _trace(self, x0: int, y0: int, x1: int, y1: int, max_cells: int) -> None:
        dx, dy = x1 - x0, y1 - y0
        if abs(dx) >= abs(dy):
            da, db, step_a, step_b = abs(dx), abs(dy), (1 if dx > 0 else -1, 0), (0, 1 if dy > 0 else -1)
        else:
            da, db, step_a, step_b = abs(dy), abs(dx), (0, 1 if dy > 0 else -1), (1 if dx > 0 else -1, 0)
        dist = math.hypot(dx, dy)
        scale = 1.0 if dist == 0.0 else min(1.0, max_cells / dist)
        end = min(int(scale * da), da)
        x, y, err = x0, y0, da // 2
        for _ in range(end):
            self.grid[y, x] = FREE_SPACE
            x, y = x + step_a[0], y + step_a[1]
            err += db
            if err >= da:
                x, y = x + step_b[0], y + step_b[1]
                err -= da
        self.grid[y, x] = FREE_SPACE

    def update(self, pose: Pose, scan: Scan) -> np.ndarray:
        cfg, res, n = self.cfg, self.cfg.resolution, self.n
        ox, oy = self._follow(pose)
        ex, ey = ox + n * res, oy + n * res
        sensor = scan.origin or pose
        sx, sy = sensor.x, sensor.y
        points = []
        for i, r in enumerate(scan.ranges.tolist()):
            if not cfg.inf_is_invalid and math.isinf(r) and r > 0:
                r = scan.range_max_m - 1e-4
            if not (scan.range_min_m <= r < scan.range_max_m):
                continue
            a = sensor.yaw + scan.angle_min_rad + i * scan.angle_increment_rad
            points.append((r, r * math.cos(a), r * math.sin(a)))
        if ox <= sx < ex and oy <= sy < ey:
            x0, y0 = int((sx - ox) / res), int((sy - oy) / res)
            for _, a, b in points:
                wx, wy = sx + a, sy + b
                if wx < ox:
                    t = (ox - sx) / a
                    wx, wy = ox, sy + b * t
                if wy < oy:
                    t = (oy - sy) / b
                    wx, wy = sx + a * t, oy
                if wx > ex:
                    t = (ex - sx) / a
                    wx, wy = ex - 0.001, sy + b * t
                if wy > ey:
                    t = (ey - sy) / b
                    wx, wy = sx + a * t, ey - 0.001
                if wx < ox or wy < oy or int((wx - ox) / res) >= n or int((wy - oy) / res) >= n:
                    continue
                self._trace(x0, y0, int((wx - ox) / res), int((wy - oy) / res),
                            max(0, math.ceil(cfg.raytrace_range_m / res)))
        for r, a, b in points:
            if r >= cfg.obstacle_range_m:
                continue
            wx, wy = sx + a, sy + b
            if wx >= ox and wy >= oy and int((wx - ox) / res) < n and int((wy - oy) / res) < n:
                self.grid[int((wy - oy) / res), int((wx - ox) / res)] = LETHAL
        if cfg.footprint_clearing_enabled:
            poly = self.footprint.transformed(pose.x, pose.y, pose.yaw)
            if ((poly >= [ox, oy]).all() and (((poly - [ox, oy]) / res).astype(int) < n).all()):
                for c, r in convex_fill_cells(poly, ox, oy, res):
                    self.grid[r, c] = FREE_SPACE
        # static lethal cells count within one inflation radius around the window (their inflation is the map's)
        margin = int(math.floor(cfg.inflation_radius_m / res + 1e-9)) + 1
        big = np.zeros((n + 2 * margin, n + 2 * margin), dtype=bool)
        big[margin:margin + n, margin:margin + n] = self.grid == LETHAL
        static_window = np.zeros_like(self.grid)
        if self.static is not None:
            f = int(round(self.static.resolution / res))
            occ = self.static.occupied_mask()
            for r in range(big.shape[0]):
                for c in range(big.shape[1]):
                    mr = (self.cell[1] - margin + r) // f
                    mc = (self.cell[0] - margin + c) // f
                    if 0 <= mr < occ.shape[0] and 0 <= mc < occ.shape[1] and occ[mr, mc]:
                        big[r, c] = True
                        if margin <= r < margin + n and margin <= c < margin + n:
                            static_window[r - margin, c - margin] = LETHAL
        base = np.maximum(self.grid, static_window)
        if not big.any():
            return base
        dist = ndimage.distance_transform_edt(~big)[margin:margin + n, margin:margin + n] * res
        inscribed = self.footprint.inscribed_radius_m
        out = np.zeros_like(self.grid)
        for idx in zip(*np.nonzero(dist <= cfg.inflation_radius_m + 1e-9), strict=True):
            out[idx] = inflation_cost(float(dist[idx]), inscribed, cfg.cost_scaling_factor)
        return np.maximum(out, base)


_FOOTPRINT = Footprint.rectangle(0.3, 0.2, rear_m=0.08)


@st.composite
def _drive(draw):
    """A short random drive: poses, lidar offsets and scans with no-return, NaN and degenerate beams."""
    beams = draw(st.integers(8, 40))
    fov = draw(st.sampled_from([math.radians(270.0), 2.0 * math.pi, math.radians(90.0)]))
    steps = []
    x, y, yaw = draw(st.floats(-0.2, 0.2)), draw(st.floats(-0.2, 0.2)), draw(st.floats(-math.pi, math.pi))
    for _ in range(draw(st.integers(1, 5))):
        x += draw(st.floats(-0.06, 0.06))
        y += draw(st.floats(-0.06, 0.06))
        yaw += draw(st.floats(-0.5, 0.5))
        kind = draw(st.sampled_from(["normal", "normal", "normal", "all_inf", "max0", "max_below_min"]))
        ranges = np.array(draw(st.lists(st.one_of(st.floats(0.02, 1.5), st.just(math.inf), st.just(math.nan)),
                                        min_size=beams, max_size=beams)))
        range_min, range_max = 0.05, draw(st.sampled_from([1.0, 2.0, 25.0]))
        if kind == "all_inf":
            ranges[:] = math.inf
        elif kind == "max0":
            range_max = 0.0
        elif kind == "max_below_min":
            range_max = 0.03
        lidar = draw(st.sampled_from([None, (0.1, 0.0, 0.0), (0.05, 0.02, 0.3)]))
        origin = None
        if lidar is not None:
            c, s = math.cos(yaw), math.sin(yaw)
            origin = Pose(x + c * lidar[0] - s * lidar[1], y + s * lidar[0] + c * lidar[1], yaw + lidar[2])
        scan = Scan(ranges, -0.5 * fov, fov / beams, range_min, range_max, origin=origin)
        steps.append((Pose(x, y, yaw), scan))
    return steps


def _static_map(seed: int) -> OccupancyMap:
    """A 3 × 3 m map of 0.05 m cells with a few random wall blocks, origin off the cell grid of 0.01 m multiples."""
    rng = np.random.default_rng(seed)
    data = np.zeros((60, 60), dtype=np.int8)
    for _ in range(6):
        r, c = rng.integers(0, 56, 2)
        data[r:r + rng.integers(1, 5), c:c + rng.integers(1, 5)] = OCCUPIED
    return OccupancyMap(data=data, resolution=0.05, origin=(-1.5, -1.5, 0.0))


# an inflation radius of 0.08 m lies below the padded footprint's 0.09 m inscribed radius: every inflated
# cell is 253, the binary stamp's case (the paper's 0.2 m against the Boxer's 0.23 m)
@pytest.mark.parametrize(("inf_is_invalid", "with_map", "inflation_m"),
                         [(True, False, 0.2), (False, False, 0.2), (True, True, 0.2), (True, False, 0.08),
                          (True, True, 0.08)])
@settings(max_examples=60, deadline=None, derandomize=True)
@given(drive=_drive(), map_seed=st.integers(0, 5))
def test_local_costmap_equals_full_grid_reference(drive, map_seed, inf_is_invalid, with_map, inflation_m) -> None:
    static = _static_map(map_seed) if with_map else None
    cfg = LocalCostmapSettings(width_m=SIDE, height_m=SIDE, resolution=RES, obstacle_range_m=1.0,
                             raytrace_range_m=1.2, inf_is_invalid=inf_is_invalid, use_static_layer=with_map,
                             inflation_radius_m=inflation_m)
    fast = LocalCostmap(cfg, footprint=_FOOTPRINT, static_map=static)
    ref = _Reference(cfg, _FOOTPRINT, static)
    for pose, scan in drive:
        got = fast.update(pose, scan).costs
        want = ref.update(pose, scan)
        np.testing.assert_array_equal(fast.obstacle_layer.grid, ref.grid)
        np.testing.assert_array_equal(got, want)


def _wall_scan(range_max: float = 25.0, value: float = 1.0) -> Scan:
    """A 270° scan whose beams within ±10° of straight ahead return at ``value`` metres."""
    n = 271
    angles = np.radians(np.arange(n) - 135.0)
    ranges = np.where(np.abs(angles) < math.radians(10.0), value, math.inf)
    return Scan(ranges, angles[0], angles[1] - angles[0], 0.05, range_max)


def _near(costmap, x: float, y: float) -> int:
    """Return the highest cost of the 3 × 3 cells around a world point."""
    col, row = costmap.world_to_cell(x, y)
    return int(costmap.costs[row - 1:row + 2, col - 1:col + 2].max())


@pytest.mark.parametrize("blank", ["all_inf", "range_max_0", "range_max_below_min", "nan"])
def test_a_wall_seen_once_stays_lethal_through_scans_without_returns(blank) -> None:
    local = LocalCostmap()  # the defaults: 5 m at 0.01 m, inf_is_invalid
    pose = Pose(0.0, 0.0, 0.0)
    local.update(pose, _wall_scan())
    assert _near(local.costmap, 1.0, 0.0) == LETHAL
    n = 271
    angles = np.radians(np.arange(n) - 135.0)
    ranges = {"all_inf": np.full(n, math.inf), "nan": np.full(n, math.nan)}.get(blank, np.full(n, 1.5))
    range_max = {"range_max_0": 0.0, "range_max_below_min": 0.01}.get(blank, 25.0)
    for _ in range(5):
        local.update(pose, Scan(ranges, angles[0], angles[1] - angles[0], 0.05, range_max))
    assert _near(local.costmap, 1.0, 0.0) == LETHAL


def test_without_inf_is_invalid_no_return_beams_clear_the_wall() -> None:
    local = LocalCostmap(LocalCostmapSettings(inf_is_invalid=False))
    pose = Pose(0.0, 0.0, 0.0)
    local.update(pose, _wall_scan())
    assert _near(local.costmap, 1.0, 0.0) == LETHAL
    # beams 0.1° apart (under 2 mm at 1 m) trace through every cell of the wall
    n = 2701
    angles = np.radians(0.1 * np.arange(n) - 135.0)
    local.update(pose, Scan(np.full(n, math.inf), angles[0], angles[1] - angles[0], 0.05, 25.0))
    assert not (local.costmap.costs == LETHAL).any()


def test_footprint_clearing_frees_the_cells_under_the_padded_footprint() -> None:
    robot = default_robot()
    local = LocalCostmap(footprint=robot.polygon)
    pose = Pose(0.0, 0.0, 0.0)
    # a return inside the footprint (0.3 m ahead of base_link, nose at 0.525 m) is marked, then cleared
    n = 271
    angles = np.radians(np.arange(n) - 135.0)
    ranges = np.where(np.abs(angles) < 1e-9, 0.3, math.inf)
    scan = Scan(ranges, angles[0], angles[1] - angles[0], 0.05, 25.0)
    local.update(pose, scan)
    assert _near(local.costmap, 0.3, 0.0) == FREE_SPACE
    # 5 mm outside the nose the padding (0.01 m) still clears; 2 cm outside it does not
    for x, want in ((0.53, FREE_SPACE), (0.545, LETHAL)):
        ranges = np.where(np.abs(angles) < 1e-9, x, math.inf)
        local.update(pose, Scan(ranges, angles[0], angles[1] - angles[0], 0.05, 25.0))
        assert _near(local.costmap, x, 0.0) == want
    off = LocalCostmap(LocalCostmapSettings(footprint_clearing_enabled=False), footprint=robot.polygon)
    off.update(pose, scan)
    assert _near(off.costmap, 0.3, 0.0) == LETHAL


def test_defaults_are_the_paper_s_local_costmap() -> None:
    local = LocalCostmap()
    cm = local.costmap
    assert (cm.size_x, cm.size_y, cm.resolution) == (500, 500, 0.01)
    assert local.obstacle_layer is not None and local.obstacle_layer.name == "obstacles_layer"
    # the padded Boxer: inscribed radius 0.22 + 0.01, above the 0.2 m inflation, so every inflated cell is 253
    assert local.footprint.inscribed_radius_m == pytest.approx(0.23)
    local.update(Pose(0.0, 0.0, 0.0), _wall_scan(value=1.5))
    costs = cm.costs
    inflated = costs[(costs > 0) & (costs < LETHAL)]
    assert inflated.size > 0 and (inflated == INSCRIBED).all()
