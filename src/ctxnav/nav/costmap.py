"""Costmaps with costmap_2d semantics: a master grid of 0..255 costs fed by layers.

Layers follow Nav2's two-phase contract: every layer first grows the window of cells that must be
recomputed (``update_bounds``), then writes its costs into the master grid inside that window
(``update_costs``). ``LocalCostmap`` is the rolling window the local planners read; ``GlobalCostmap``
covers the whole static map and recomputes only the window the last scan touched; it can also take scans
(``sense``) and recompute their windows together when the planner reads it (``refresh``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from typing import NamedTuple, Protocol, TypeVar, runtime_checkable

import numba as nb
import numpy as np
from numba import types
from numba.core import cgutils
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ctxnav.nav.errors import ConfigError
from ctxnav.sim.lidar import Scan
from ctxnav.validation import first_error
from ctxnav.world.footprint import Footprint, outline_cells, transform_polygon
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import UNKNOWN, OccupancyMap

FREE_SPACE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255
# the former default footprint (0.40 x 0.55 m, centred) until callers pass the robot description's polygon


class Costmap2D:
    """A grid of uint8 costs, axis-aligned with the world frame.

    ``costs[row, col]``: row 0 is the lowest y, col 0 the lowest x; ``origin_x/origin_y`` is the world
    position of the lower-left corner of cell (0, 0); cells are ``resolution`` metres square.
    """

    def __init__(self, costs: np.ndarray, resolution: float, origin_x: float, origin_y: float) -> None:
        self.costs = costs
        self.resolution = float(resolution)
        self.origin_x = float(origin_x)
        self.origin_y = float(origin_y)

    @property
    def size_x(self) -> int:
        """Number of columns."""
        return int(self.costs.shape[1])

    @property
    def size_y(self) -> int:
        """Number of rows."""
        return int(self.costs.shape[0])

    def world_to_cell(self, x, y):
        """Return (col, row) integer indices of the cells containing world points (may be outside)."""
        col = np.floor((np.asarray(x, dtype=np.float64) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, dtype=np.float64) - self.origin_y) / self.resolution).astype(np.int64)
        return col, row

    def cell_to_world(self, col, row):
        """Return world coordinates of cell centres."""
        x = self.origin_x + (np.asarray(col, dtype=np.float64) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row, dtype=np.float64) + 0.5) * self.resolution
        return x, y

    def in_bounds(self, col, row):
        """Return whether cell indices are inside the grid."""
        return (col >= 0) & (col < self.size_x) & (row >= 0) & (row < self.size_y)

    def cost_at(self, x: float, y: float) -> int:
        """Return the cost of the cell under a world point (NO_INFORMATION outside)."""
        col, row = self.world_to_cell(x, y)
        if not self.in_bounds(col, row):
            return NO_INFORMATION
        return int(self.costs[row, col])

    def copy(self) -> Costmap2D:
        """Return an independent snapshot of this costmap."""
        return Costmap2D(self.costs.copy(), self.resolution, self.origin_x, self.origin_y)

    def bounds_world(self) -> tuple[float, float, float, float]:
        """Return the covered area (xmin, ymin, xmax, ymax) in metres."""
        return (self.origin_x, self.origin_y, self.origin_x + self.size_x * self.resolution,
                self.origin_y + self.size_y * self.resolution)


_EPS = 1e-9  # tolerance of distance comparisons, so that 4 cells × 0.05 m counts as 0.2 m


class CellBounds(NamedTuple):
    """A half-open window of master cells: columns [col0, col1), rows [row0, row1)."""

    col0: int
    row0: int
    col1: int
    row1: int

    @property
    def empty(self) -> bool:
        """Whether the window holds no cell."""
        return self.col0 >= self.col1 or self.row0 >= self.row1

    @property
    def area(self) -> int:
        """Number of cells in the window."""
        return 0 if self.empty else (self.col1 - self.col0) * (self.row1 - self.row0)

    def union(self, other: CellBounds) -> CellBounds:
        """Return the smallest window holding both windows."""
        # unpacked once: this runs several times per costmap update
        c0, r0, c1, r1 = self
        oc0, or0, oc1, or1 = other
        if c0 >= c1 or r0 >= r1:
            return other
        if oc0 >= oc1 or or0 >= or1:
            return self
        return CellBounds(min(c0, oc0), min(r0, or0), max(c1, oc1), max(r1, or1))

    def expanded(self, cells: int) -> CellBounds:
        """Return the window grown by ``cells`` on every side (an empty window stays empty)."""
        if self.empty:
            return self
        return CellBounds(self.col0 - cells, self.row0 - cells, self.col1 + cells, self.row1 + cells)

    def shifted(self, dcol: int, drow: int) -> CellBounds:
        """Return the window moved by (dcol, drow) cells (an empty window stays empty)."""
        if self.empty:
            return self
        return CellBounds(self.col0 + dcol, self.row0 + drow, self.col1 + dcol, self.row1 + drow)

    def clipped(self, size_x: int, size_y: int) -> CellBounds:
        """Return the window restricted to a grid of ``size_x`` columns and ``size_y`` rows."""
        return CellBounds(max(self.col0, 0), max(self.row0, 0), min(self.col1, size_x), min(self.row1, size_y))

    @classmethod
    def full(cls, costmap: Costmap2D) -> CellBounds:
        """Return the window covering a whole costmap."""
        return cls(0, 0, costmap.size_x, costmap.size_y)


NO_BOUNDS = CellBounds(0, 0, 0, 0)


@runtime_checkable
class Layer(Protocol):
    """A costmap layer (after Nav2's ``nav2_costmap_2d::Layer``): bounds first, then costs.

    ``match_size`` is called once with the master grid; ``update_origin`` after a rolling window moved
    by (dcol, drow) cells; every update calls ``update_bounds`` on all layers in order, then
    ``update_costs`` on all layers inside the final window; ``reset`` forgets what the layer sensed.
    """

    name: str

    def match_size(self, master: Costmap2D) -> None:
        """Adopt the master grid's size, resolution and origin."""
        ...

    def update_origin(self, master: Costmap2D, dcol: int, drow: int) -> None:
        """Follow a master origin that moved by (dcol, drow) cells."""
        ...

    def update_bounds(self, robot: Pose, scan: Scan | None, bounds: CellBounds) -> CellBounds:
        """Take the new sensor data and return ``bounds`` grown by the cells this layer changed."""
        ...

    def update_costs(self, master: Costmap2D, bounds: CellBounds) -> None:
        """Write this layer's costs into the master grid inside ``bounds``."""
        ...

    def reset(self) -> None:
        """Forget sensed data; the next update recomputes the whole grid."""
        ...


def inflation_cost(distance_m: float, inscribed_radius_m: float, cost_scaling_factor: float) -> int:
    """Return the costmap_2d inflation cost at a distance from the nearest lethal cell (no radius cut-off).

    Args:
        distance_m: distance between cell centres, metres.
        inscribed_radius_m: radius of the largest circle inside the footprint, metres.
        cost_scaling_factor: exponential decay rate, 1/m (ROS default 10).

    Returns:
        254 at distance 0, 253 up to the inscribed radius, else ``int(252·exp(−k·(d − inscribed)))``
        (truncated like costmap_2d's ``unsigned char`` cast).
    """
    if distance_m <= 0.0:
        return LETHAL
    if distance_m <= inscribed_radius_m + _EPS:
        return INSCRIBED
    return int((INSCRIBED - 1) * math.exp(-cost_scaling_factor * (distance_m - inscribed_radius_m)))


def inflation_kernel(resolution: float, inflation_radius_m: float, inscribed_radius_m: float,
                     cost_scaling_factor: float) -> np.ndarray:
    """Return the square (2R+1, 2R+1) uint8 stamp of inflation costs around one lethal cell.

    Entry [R + drow, R + dcol] holds the cost at the centre distance hypot(drow, dcol)·resolution,
    0 beyond ``inflation_radius_m``; R = floor(inflation_radius_m / resolution).
    """
    radius = int(math.floor(inflation_radius_m / resolution + _EPS))
    offsets = np.arange(-radius, radius + 1)
    dist = np.hypot(offsets[:, None], offsets[None, :]) * resolution
    kernel = np.zeros(dist.shape, dtype=np.uint8)
    for idx, d in np.ndenumerate(dist):
        if d <= inflation_radius_m + _EPS:
            kernel[idx] = inflation_cost(float(d), inscribed_radius_m, cost_scaling_factor)
    return kernel


def static_costs(grid_map: OccupancyMap, *, track_unknown_space: bool = False) -> np.ndarray:
    """Translate a map's occupancy into costs (map cells), as costmap_2d's static layer does.

    Occupied cells are LETHAL; unknown cells NO_INFORMATION when ``track_unknown_space`` else FREE;
    in scale/raw maps the values below the occupied threshold scale linearly (value/100·254).
    """
    data = grid_map.data
    if grid_map.mode == "trinary":
        costs = np.zeros(data.shape, dtype=np.uint8)
    else:
        costs = (np.clip(data.astype(np.float64), 0.0, 100.0) / 100.0 * LETHAL).astype(np.uint8)
    costs[grid_map.occupied_mask()] = LETHAL
    costs[data == UNKNOWN] = NO_INFORMATION if track_unknown_space else FREE_SPACE
    return costs


def _grid_offset(master: Costmap2D, origin_x: float, origin_y: float, resolution: float,
                 what: str) -> tuple[int, int]:
    """Return (dcol, drow): where the master's cell (0, 0) lies in a grid anchored at (origin_x, origin_y)."""
    if abs(master.resolution - resolution) > 1e-9 * resolution:
        raise ConfigError(f"{what}: field 'resolution' of the costmap ({master.resolution}) must equal the "
                          f"map resolution ({resolution})")
    fc = (master.origin_x - origin_x) / resolution
    fr = (master.origin_y - origin_y) / resolution
    dcol, drow = round(fc), round(fr)
    if abs(fc - dcol) > 1e-6 or abs(fr - drow) > 1e-6:
        raise ConfigError(f"{what}: the costmap origin ({master.origin_x}, {master.origin_y}) is not on the "
                          f"map's cell grid (origin ({origin_x}, {origin_y}), resolution {resolution})")
    return int(dcol), int(drow)


class StaticLayer:
    """Costs of a static map (costmap_2d ``StaticLayer``), copied into any aligned master window."""

    def __init__(self, grid_map: OccupancyMap, *, track_unknown_space: bool = False,
                 name: str = "static") -> None:
        """Translate the map once.

        Raises:
            ConfigError: the map is rotated (costmaps are axis-aligned with the world frame).
        """
        if grid_map.origin[2] != 0.0:
            raise ConfigError(f"{name}: map field 'origin' must have yaw 0 for a costmap, got {grid_map.origin[2]}")
        self.name = name
        self.track_unknown_space = track_unknown_space
        self.resolution = float(grid_map.resolution)
        self.origin_x = float(grid_map.origin[0])
        self.origin_y = float(grid_map.origin[1])
        self.costs = static_costs(grid_map, track_unknown_space=track_unknown_space)
        self._outside = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self._offset = (0, 0)
        self._size = (0, 0)
        self._needs_full = True

    def lethal_mask(self) -> np.ndarray:
        """Return the map-cell mask of lethal static cells."""
        return self.costs == LETHAL

    def match_size(self, master: Costmap2D) -> None:
        """Locate the master grid on the map grid."""
        self._offset = _grid_offset(master, self.origin_x, self.origin_y, self.resolution, self.name)
        self._size = (master.size_x, master.size_y)
        self._needs_full = True

    def update_origin(self, master: Costmap2D, dcol: int, drow: int) -> None:
        """Follow the moved window (the layered costmap recomputes the cells that entered it)."""
        self._offset = (self._offset[0] + dcol, self._offset[1] + drow)

    def update_bounds(self, robot: Pose, scan: Scan | None, bounds: CellBounds) -> CellBounds:
        """Return ``bounds``, or the whole window when the window moved or was reset."""
        if self._needs_full:
            self._needs_full = False
            return bounds.union(CellBounds(0, 0, *self._size))
        return bounds

    def update_costs(self, master: Costmap2D, bounds: CellBounds) -> None:
        """Overwrite the master window with the static costs (cells off the map get the unknown value)."""
        _copy_window(master.costs, self.costs, bounds.row0, bounds.row1, bounds.col0, bounds.col1,
                     self._offset[1], self._offset[0], self._outside)

    def reset(self) -> None:
        """Copy the whole window again at the next update."""
        self._needs_full = True

    def __deepcopy__(self, memo: dict[int, object]) -> StaticLayer:
        """Copy the layer but share the map's costs, which nothing writes after ``__init__``."""
        return _copy_sharing(self, memo, (self.costs,))


class ObstacleLayer:
    """Lidar obstacles (costmap_2d ``ObstacleLayer``): clear along every beam, mark the returns, clear the footprint.

    Each update, in costmap_2d's order: every valid beam (``range_min <= r < range_max``; ``inf_is_invalid``
    False turns +inf into a return at ``range_max``) clears the cells of its Bresenham line from the sensor
    cell to the return, at most ``raytrace_range_m`` long; then every valid return closer than
    ``obstacle_range_m`` marks its cell LETHAL; then, with ``footprint_clearing_enabled``, the cells under
    the (padded) footprint at the robot pose are set FREE. A no-return beam therefore neither marks nor
    clears: a wall seen once stays until a beam through it returns from farther away. Beams start at
    ``scan.origin`` (the lidar's world pose), or the robot pose when the scan has none.
    ``update_bounds`` returns the window of cells whose value changed, so unchanged scans cost no recompute.
    """

    def __init__(self, *, obstacle_range_m: float = 2.5, raytrace_range_m: float = 3.0,
                 track_unknown_space: bool = False, inf_is_invalid: bool = True,
                 footprint_clearing_enabled: bool = True, footprint: Footprint | None = None,
                 keep_grazed_obstacles: bool = False, name: str = "obstacles_layer") -> None:
        """Store the parameters; the grid is allocated by ``match_size``.

        Args:
            footprint: the padded footprint cleared under the robot (none: no footprint clearing).
            keep_grazed_obstacles: deviation from costmap_2d (off by default, see docs/ros-deviations.md):
                a beam clears a lethal cell only when it passes within 0.35 cells of the cell centre.
        """
        self.name = name
        self.obstacle_range_m = float(obstacle_range_m)
        self.raytrace_range_m = float(raytrace_range_m)
        self.track_unknown_space = track_unknown_space
        self.inf_is_invalid = inf_is_invalid
        self.footprint_clearing_enabled = footprint_clearing_enabled
        self.footprint = footprint
        self.keep_grazed_obstacles = keep_grazed_obstacles
        self.combination_is_max = True  # combined by maximum (costmap_2d's combination_method 1)
        self.default_value = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.grid = np.zeros((0, 0), dtype=np.uint8)
        self._master: Costmap2D | None = None
        self._trig_key: tuple[int, float, float] | None = None
        self._cos = np.zeros(0)
        self._sin = np.zeros(0)
        self._changed = np.zeros(0, dtype=np.int64)  # the change record of the bounds pass (_new_change_record)
        self._changed_key: tuple[int, int, int] | None = None  # its (rows, cols, tile)
        self._pending = NO_BOUNDS
        # changes are tracked per square tile of this many cells, so that scattered changes stay small windows
        self.tile_cells = 32
        # the windows (col0, row0, col1, row1) of the cells the last bounds pass changed, one array per pass step
        self._changed_boxes: list[np.ndarray] = []
        # True: trace every beam cell by cell as costmap_2d does (the exactness reference of the fast path, and
        # the method when unknown space is tracked: every unknown cell is then one a beam may clear)
        self.reference = track_unknown_space
        # (mask, drow, dcol) of the cells whose master cost this layer cannot change (static lethal cells: master
        # cell (r, c) is one when mask[r + drow, c + dcol] is 1); None: no such cells
        self.hidden_mask: Callable[[], tuple[np.ndarray, int, int]] | None = None
        self._lines = np.zeros((0, 4), dtype=np.int64)
        self._scratch = np.zeros(0, dtype=np.uint8)
        self._marked = np.zeros(0, dtype=np.uint8)
        self._log = np.zeros(0, dtype=np.int64)
        # the last fast raytrace's listed cells (``_raytrace_scan_fast``'s occ, fresh, listing): the costs pass
        # takes the grid's lethal cells from them instead of a scan of the grid. Valid while the grid gains
        # nonzero cells only from that raytrace's marks (clearing keeps them a superset); a move, a new grid or
        # the reference raytrace voids them (listing[1] = listing[2] = 0)
        self._occ = np.zeros(0, dtype=np.int64)
        self._fresh = np.zeros(0, dtype=np.int64)
        self.listing = np.zeros(4, dtype=np.int64)

    def match_size(self, master: Costmap2D) -> None:
        """Allocate an empty grid of the master's size."""
        self._master = master
        self.grid = np.full(master.costs.shape, self.default_value, dtype=np.uint8)
        self.listing[:] = 0

    def update_origin(self, master: Costmap2D, dcol: int, drow: int) -> None:
        """Shift the sensed cells so that they stay at their world positions; new cells start empty."""
        shift_grid(self.grid, dcol, drow, self.default_value)
        self._grid_moved()

    def _grid_moved(self) -> None:
        """The rest of ``update_origin`` once the grid is shifted (``LayeredCostmap.move_origin``: ``_move_grids``)."""
        self.listing[:] = 0
        self._pending = NO_BOUNDS

    def _start_changes(self) -> np.ndarray:
        """Return the layer's change record (``_new_change_record``) with every tile unchanged."""
        key = (*self.grid.shape, self.tile_cells)
        if key != self._changed_key:
            self._changed = _new_change_record(*key)
            self._changed_key = key
        else:
            _reset_tiles(self._changed)
        return self._changed

    @property
    def changed_windows(self) -> list[CellBounds]:
        """The windows of the cells the last bounds pass changed (one per changed tile)."""
        return [CellBounds(*row) for boxes in self._changed_boxes for row in boxes.tolist()]

    def _changes(self) -> CellBounds:
        """Return the union of the changed cells and add each tile's changed window to ``changed_windows``."""
        hit = _hit_tiles(self._changed)
        if hit.shape[0] == 0:
            return NO_BOUNDS
        self._changed_boxes.append(hit)
        return CellBounds(*_boxes_union(hit))

    def mark_and_clear(self, scan: Scan, x: float, y: float, yaw: float) -> CellBounds:
        """Raytrace and mark one scan taken from the sensor pose (x, y, yaw); return the changed cells."""
        self._sense(scan, x, y, yaw, self._start_changes())
        return self._changes()

    def _sense(self, scan: Scan, x: float, y: float, yaw: float, changed: np.ndarray) -> None:
        """Raytrace and mark one scan taken from the sensor pose (x, y, yaw) into the change record ``changed``."""
        master = self._master
        if master is None:
            raise ConfigError(f"{self.name}: layer used before match_size")
        if self.reference:
            ranges = self._prepare_scan(scan)
            keep = GRAZE_KEEP_CELLS if self.keep_grazed_obstacles else -1.0
            self.listing[:] = 0
            _raytrace_scan(self.grid, master.origin_x, master.origin_y, master.resolution, x, y, math.cos(yaw),
                           math.sin(yaw), self._cos, self._sin, ranges, float(scan.range_min_m),
                           float(scan.range_max_m), self.obstacle_range_m, self.raytrace_range_m,
                           self.inf_is_invalid, keep, changed)
            return
        before, after = self._fast_args(scan, x, y, yaw)
        _raytrace_scan_fast(*before, changed, *after)

    def _prepare_scan(self, scan: Scan) -> np.ndarray:
        """Tabulate the beams' cosines and sines for the scan's geometry (once per geometry); return its ranges."""
        ranges = scan.ranges
        key = (ranges.size, scan.angle_min_rad, scan.angle_increment_rad)
        if key != self._trig_key:
            angles = scan.angles()
            self._cos, self._sin, self._trig_key = np.cos(angles), np.sin(angles), key
        return np.asarray(ranges, dtype=np.float64)

    def _fast_args(self, scan: Scan, x: float, y: float, yaw: float) -> tuple[tuple, tuple]:
        """Return ``_raytrace_scan_fast``'s arguments before and after its change record (the layer has a master)."""
        master = self._master
        assert master is not None
        ranges = self._prepare_scan(scan)
        keep = GRAZE_KEEP_CELLS if self.keep_grazed_obstacles else -1.0
        if self._lines.shape[0] != ranges.size:
            self._lines = np.zeros((ranges.size, 4), dtype=np.int64)
        if self._scratch.size != self.grid.size:
            self._scratch = np.zeros(self.grid.size, dtype=np.uint8)
            self._marked = np.zeros(self.grid.size, dtype=np.uint8)
            self._log = np.zeros(self.grid.size, dtype=np.int64)
            self._occ = np.zeros(self.grid.size, dtype=np.int64)
        if self._fresh.size != ranges.size:
            self._fresh = np.zeros(ranges.size, dtype=np.int64)
        before = (self.grid, master.origin_x, master.origin_y, master.resolution, x, y, yaw, math.cos(yaw),
                  math.sin(yaw), self._cos, self._sin, float(scan.angle_min_rad), float(scan.angle_increment_rad),
                  ranges, float(scan.range_min_m), float(scan.range_max_m), self.obstacle_range_m,
                  self.raytrace_range_m, self.inf_is_invalid, keep, self._lines, self._scratch, self._log,
                  self._marked)
        after = (*(self.hidden_mask() if self.hidden_mask is not None else (_DUMMY, 0, 0)),
                 self.hidden_mask is not None, self._occ, self._fresh, self.listing)
        return before, after

    def clear_footprint(self, robot: Pose) -> CellBounds:
        """Set FREE the cells under the footprint at the robot pose (costmap_2d ``setConvexPolygonCost``).

        As costmap_2d, nothing is cleared when a footprint vertex lies off the grid.
        """
        if self._master is None or self.footprint is None:
            return NO_BOUNDS
        self._clear_footprint(robot, self._start_changes())
        return self._changes()

    def _clear_footprint(self, robot: Pose, changed: np.ndarray) -> None:
        """``clear_footprint`` into the change record ``changed`` (the layer has a master and a footprint)."""
        master = self._master
        assert master is not None and self.footprint is not None
        _clear_polygon(self.grid, self.footprint.vertices, robot.x, robot.y, robot.yaw, master.origin_x,
                       master.origin_y, master.resolution, changed)

    def clear_outside(self, robot: Pose, reset_distance_m: float) -> CellBounds:
        """Reset every cell outside the square of side ``reset_distance_m`` centred on the robot to unknown.

        As ``clear_costmap_recovery``'s ``clearMap`` and costmap_2d's ``CostmapLayer::clearArea``: cells
        strictly inside the square are kept, the others become NO_INFORMATION. Without unknown-space
        tracking they become FREE instead, which gives the same master costs (the maximum combination
        ignores unknown layer cells) and keeps them out of the occupied cells the raytrace tests.
        """
        master = self._master
        if master is None:
            return NO_BOUNDS
        res = master.resolution
        half = 0.5 * reset_distance_m
        sx = int(math.floor((robot.x - half - master.origin_x) / res))
        sy = int(math.floor((robot.y - half - master.origin_y) / res))
        ex = int(math.floor((robot.x - half + reset_distance_m - master.origin_x) / res))
        ey = int(math.floor((robot.y - half + reset_distance_m - master.origin_y) / res))
        changed = self._start_changes()
        self.listing[:] = 0  # the default value may be unknown (nonzero)
        _clear_outside_square(self.grid, sx, sy, ex, ey, self.default_value, changed)
        bounds = self._changes()
        self._pending = self._pending.union(bounds)
        return bounds

    def update_bounds(self, robot: Pose, scan: Scan | None, bounds: CellBounds) -> CellBounds:
        """Sense the scan from its origin (or the robot pose), clear the footprint, grow ``bounds`` by the changes."""
        out = bounds.union(self._pending)
        self._changed_boxes = [] if self._pending.empty else [np.array([self._pending], dtype=np.int64)]
        self._pending = NO_BOUNDS
        clear = self.footprint_clearing_enabled and self._master is not None and self.footprint is not None
        if scan is None and not clear:
            return out
        # one change record for the scan and the footprint: each tile's window covers the changes of both
        key = (*self.grid.shape, self.tile_cells)
        if scan is not None and not self.reference and key == self._changed_key and self._master is not None:
            # the record's reset, the raytrace, the footprint clearing and the changed tiles in one compiled call
            origin = getattr(scan, "origin", None) or robot
            before, after = self._fast_args(scan, origin.x, origin.y, origin.yaw)
            vertices = self.footprint.vertices if clear and self.footprint is not None else _NO_VERTICES
            hit, c0, r0, c1, r1 = _sense_and_clear(*before, self._changed, *after, clear, vertices, robot.x, robot.y,
                                                   robot.yaw)
            if hit.shape[0] == 0:
                return out
            self._changed_boxes.append(hit)
            return out.union(CellBounds(c0, r0, c1, r1))
        changed = self._start_changes()
        if scan is not None:
            origin = getattr(scan, "origin", None) or robot
            self._sense(scan, origin.x, origin.y, origin.yaw, changed)
        if clear:
            self._clear_footprint(robot, changed)
        return out.union(self._changes())

    def update_costs(self, master: Costmap2D, bounds: CellBounds) -> None:
        """Combine the sensed cells into the master by maximum (unknown cells never overwrite)."""
        _combine_max(master.costs, self.grid, bounds.row0, bounds.row1, bounds.col0, bounds.col1)

    def reset(self) -> None:
        """Forget every sensed cell (the recovery behaviour "clear costmaps")."""
        self.grid.fill(self.default_value)
        self.listing[:] = 0


class InflationLayer:
    """Inflation around lethal cells (costmap_2d ``InflationLayer``), each cell keeping the maximum.

    A precomputed distance→cost stamp is applied around each lethal cell that borders a non-lethal cell
    (the nearest lethal cell of any free cell always does), so the result equals inflating the exact
    Euclidean distance between cell centres. With ``set_static_sources`` the static map's lethal cells
    are inflated once up front and each update stamps only the other lethal cells: inflating a union of
    obstacles is the maximum of inflating each, because the cost falls with distance.
    Unknown cells keep NO_INFORMATION unless the new cost is at least INSCRIBED (``inflate_unknown``
    False, as in ROS).
    """

    def __init__(self, *, inflation_radius_m: float, inscribed_radius_m: float,
                 cost_scaling_factor: float = 10.0, inflate_unknown: bool = False,
                 name: str = "inflation") -> None:
        """Store the parameters; the stamp is built by ``match_size`` for the master's resolution."""
        self.name = name
        self.inflation_radius_m = float(inflation_radius_m)
        self.inscribed_radius_m = float(inscribed_radius_m)
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.inflate_unknown = inflate_unknown
        self._set_kernel(np.zeros((1, 1), dtype=np.uint8))
        self._scratch = np.zeros((0, 0), dtype=np.uint8)
        self._static: StaticLayer | None = None
        self._static_raw = np.zeros((1, 1), dtype=np.uint8)  # map cells
        self.static_base: np.ndarray | None = None  # map cells (``set_static_sources``)
        self.static_base_t: np.ndarray | None = None  # its transpose
        self._static_lethal = np.zeros((1, 1), dtype=np.uint8)  # map cells
        # the static lethal mask on a zero margin around the map, so that it is read in place under any window
        # position (no master-aligned copy to shift with the window); map cell (0, 0) is at self._pad
        self._lethal_pad = np.zeros((1, 1), dtype=np.uint8)
        self._pad = (0, 0)
        self._window = (0, 0)  # the master's (rows, cols)
        self._offset = (0, 0)

    def set_static_sources(self, static: StaticLayer) -> None:
        """Inflate the static layer's lethal cells once; later updates only stamp the other lethal cells."""
        self._static = static
        self._static_lethal = static.lethal_mask().astype(np.uint8)
        kernel = inflation_kernel(static.resolution, self.inflation_radius_m, self.inscribed_radius_m,
                                  self.cost_scaling_factor)
        raw = np.zeros(static.costs.shape, dtype=np.uint8)
        rows, cols = raw.shape
        _stamp_sources(static.costs, 0, rows, 0, cols, 0, rows, 0, cols, kernel, kernel.shape[0] // 2,
                       _DUMMY, 0, 0, False, raw)
        self._static_raw = raw
        # a master cell's static costs and their inflation in one array, when no static cell is unknown (the
        # inflation of an unknown cell is not the maximum); None otherwise
        unknown = bool((static.costs == NO_INFORMATION).any()) or static._outside == NO_INFORMATION
        base = np.maximum(static.costs, raw)
        self.static_base = None if unknown else base
        # its columns contiguous, for the column strips a rolling window enters
        self.static_base_t = None if unknown else np.ascontiguousarray(base.T)

    def _set_kernel(self, kernel: np.ndarray) -> None:
        """Take a stamp with its row half widths and binary flag (computed once here, not in every costs pass)."""
        self.kernel = kernel
        self.cell_radius = kernel.shape[0] // 2
        self._half = _kernel_half_widths(kernel, self.cell_radius)
        self._binary = bool(_kernel_is_binary(kernel, self.cell_radius, self._half))

    def match_size(self, master: Costmap2D) -> None:
        """Build the stamp for the master's resolution and locate the master on the static grid."""
        self._set_kernel(inflation_kernel(master.resolution, self.inflation_radius_m, self.inscribed_radius_m,
                                          self.cost_scaling_factor))
        self._scratch = np.zeros(master.costs.shape, dtype=np.uint8)
        if self._static is not None:
            s = self._static
            self._offset = _grid_offset(master, s.origin_x, s.origin_y, s.resolution, self.name)
            self._window = master.costs.shape
            self._lethal_pad = np.zeros((1, 1), dtype=np.uint8)
            self._cover_window()

    def update_origin(self, master: Costmap2D, dcol: int, drow: int) -> None:
        """Follow the moved window."""
        self._offset = (self._offset[0] + dcol, self._offset[1] + drow)
        if self._static is not None:
            self._cover_window()

    def _cover_window(self) -> None:
        """Make the padded static lethal mask cover the master window (rebuilt, with a margin, when it does not)."""
        rows, cols = self._window
        dcol, drow = self._offset
        pr, pc = self._pad
        prows, pcols = self._lethal_pad.shape
        if drow + pr >= 0 and drow + pr + rows <= prows and dcol + pc >= 0 and dcol + pc + cols <= pcols:
            return
        mrows, mcols = self._static_lethal.shape
        # a rolling window gets a margin of one window, so that it can leave the map without a rebuild every
        # move; a window that is the map itself (the global costmap) none
        rolling = (rows, cols) != (mrows, mcols) or drow != 0 or dcol != 0
        margin_r = rows if rolling else 0
        margin_c = cols if rolling else 0
        r_lo, r_hi = drow - margin_r, drow + rows + margin_r
        c_lo, c_hi = dcol - margin_c, dcol + cols + margin_c
        if r_lo < mrows and r_hi > 0 and c_lo < mcols and c_hi > 0:
            # near the map: the map and the window with its margin, so that moves along the map rarely rebuild
            r_lo, r_hi, c_lo, c_hi = min(0, r_lo), max(mrows, r_hi), min(0, c_lo), max(mcols, c_hi)
        # else far off the map (an odometry jump): the window and its margin alone, all free; a union with the
        # map would be as large as the jump (10^6 m asked for 317 GiB)
        pad = np.zeros((r_hi - r_lo, c_hi - c_lo), dtype=np.uint8)
        i0, i1, j0, j1 = max(0, r_lo), min(mrows, r_hi), max(0, c_lo), min(mcols, c_hi)
        if i0 < i1 and j0 < j1:
            pad[i0 - r_lo:i1 - r_lo, j0 - c_lo:j1 - c_lo] = self._static_lethal[i0:i1, j0:j1]
        self._lethal_pad = pad
        self._pad = (-r_lo, -c_lo)

    def static_mask(self) -> tuple[np.ndarray, int, int]:
        """Return (mask, drow, dcol): master cell (r, c) is static lethal when mask[r + drow, c + dcol] is 1.

        Without static sources: a 1 × 1 zero mask (no master cell may be read in it).
        """
        if self._static is None:
            return _DUMMY, 0, 0
        return self._lethal_pad, self._offset[1] + self._pad[0], self._offset[0] + self._pad[1]

    def update_bounds(self, robot: Pose, scan: Scan | None, bounds: CellBounds) -> CellBounds:
        """Grow ``bounds`` by the inflation radius: costs change that far from any changed cell."""
        return bounds.expanded(self.cell_radius)

    def update_costs(self, master: Costmap2D, bounds: CellBounds) -> None:
        """Inflate the master inside ``bounds`` from the lethal cells within one radius of it."""
        mask, m_r, m_c = self.static_mask()
        _inflate_window(master.costs, bounds.row0, bounds.row1, bounds.col0, bounds.col1, self.kernel,
                        self.cell_radius, self._half, self._binary, self._static_raw, self._offset[1],
                        self._offset[0], mask, m_r, m_c, self._static is not None, self.inflate_unknown,
                        self._scratch, _NO_CELLS, -1, _NO_CELLS)

    def reset(self) -> None:
        """Nothing sensed to forget."""

    def __deepcopy__(self, memo: dict[int, object]) -> InflationLayer:
        """Copy the layer but share its map-sized arrays, which nothing writes after they are built.

        (``set_static_sources`` builds them; ``_cover_window`` replaces the padded mask, never writes it.)
        A mission copies its template costmaps every run: these are most of their bytes (tens of MB at 0.01 m).
        """
        return _copy_sharing(self, memo, (self._static_raw, self.static_base, self.static_base_t,
                                          self._static_lethal, self._lethal_pad, self.kernel))


_LayerT = TypeVar("_LayerT", StaticLayer, InflationLayer)


def _copy_sharing(obj: _LayerT, memo: dict[int, object], shared: tuple[np.ndarray | None, ...]) -> _LayerT:
    """Return a deep copy of a layer whose arrays ``shared`` are the same objects in the copy."""
    for arr in shared:
        if arr is not None:
            memo.setdefault(id(arr), arr)
    new = object.__new__(type(obj))
    memo[id(obj)] = new
    for key, value in vars(obj).items():
        setattr(new, key, copy.deepcopy(value, memo))
    return new


_DUMMY = np.zeros((1, 1), dtype=np.uint8)
_NO_HALF = np.full(1, -1, dtype=np.int64)  # the half widths of a costs pass without inflation
_NO_CELLS = np.zeros(0, dtype=np.int64)  # no list of lethal cells (``_stamp_sources_shaped`` scans)
_NO_LISTING = np.zeros(4, dtype=np.int64)  # no raytrace listing (``_listed_cells`` scans)
_LITTLE_ENDIAN = sys.byteorder == "little"  # ``_occupied_cells`` reads a word's bytes lowest address first


@nb.njit(cache=True)
def _leaving_runs(grid, col0, row0, col1, row1, along_rows, gap):
    """Return the windows (k, 4) of the runs of a strip's rows (columns) that hold a lethal cell of ``grid``.

    ``along_rows``: the strip is a column strip and the runs are of its rows (else of its columns); a run
    spans the strip's width, and two runs closer than ``gap`` rows (columns) are one.
    """
    n = row1 - row0 if along_rows else col1 - col0
    hit = np.zeros(n, dtype=np.bool_)
    for r in range(row0, row1):
        for c in range(col0, col1):
            if grid[r, c] == 254:
                hit[r - row0 if along_rows else c - col0] = True
    return _hit_runs(hit, col0, row0, col1, row1, along_rows, gap)


@nb.njit(cache=True)
def _hit_runs(hit, col0, row0, col1, row1, along_rows, gap):
    """Return ``_leaving_runs`` given which of the strip's rows (``along_rows``; else columns) hold a lethal cell."""
    n = hit.size
    out = np.empty((n, 4), dtype=np.int64)
    k = 0
    lo = -1
    hi = -1
    for i in range(n):
        if not hit[i]:
            continue
        if lo >= 0 and i - hi >= gap:
            out[k] = (col0, row0 + lo, col1, row0 + hi + 1) if along_rows else (col0 + lo, row0, col0 + hi + 1, row1)
            k += 1
            lo = -1
        if lo < 0:
            lo = i
        hi = i
    if lo >= 0:
        out[k] = (col0, row0 + lo, col1, row0 + hi + 1) if along_rows else (col0 + lo, row0, col0 + hi + 1, row1)
        k += 1
    return out[:k].copy()


def _new_change_record(rows: int, cols: int, tile: int) -> np.ndarray:
    """Return a change record of a grid of ``rows`` × ``cols`` cells in square tiles of ``tile`` cells, all unchanged.

    int64 ``[tile, tiles_x, tiles, touched, (cmin, rmin, cmax, rmax) per tile, touched tile indices]``:
    ``_note`` grows a tile's window (cmax < 0: unchanged) and lists the tile when it first changes, so that
    resetting and listing the changed tiles visit only those (the global costmap has 40 000 tiles).
    """
    tx = -(-cols // tile)
    n = tx * -(-rows // tile)
    changed = np.empty(4 + 5 * n, dtype=np.int64)
    changed[0], changed[1], changed[2], changed[3] = tile, tx, n, 0
    boxes = changed[4:4 + 4 * n].reshape(n, 4)
    boxes[:, :2] = 1 << 62
    boxes[:, 2:] = -1
    return changed


@nb.njit(cache=True)
def _entered_windows(rows, cols, dcol, drow):
    """Return ``entered_strips`` as windows (k, 4) of (col0, row0, col1, row1)."""
    out = np.empty((2, 4), dtype=np.int64)
    k = 0
    if drow > 0:
        out[k] = (0, max(rows - drow, 0), cols, rows)
        k += 1
    elif drow < 0:
        out[k] = (0, 0, cols, min(-drow, rows))
        k += 1
    if dcol > 0:
        out[k] = (max(cols - dcol, 0), 0, cols, rows)
        k += 1
    elif dcol < 0:
        out[k] = (0, 0, min(-dcol, cols), rows)
        k += 1
    return out[:k].copy()


@nb.njit(cache=True)
def _leaving_windows(grid, dcol, drow, gap, occ, fresh, listing):
    """Return the windows (k, 4) next to the lethal cells of ``grid`` that a move by (dcol, drow) cells drops.

    The runs of ``_leaving_runs`` along each edge the cells leave across, moved to the new cell
    coordinates and clamped to at least one cell inside the grid (``LayeredCostmap.move_origin``).
    When the obstacle layer's raytrace listing (``occ``, ``fresh``, ``listing``: ``_raytrace_scan_fast``)
    spans the whole grid, each strip's lethal cells are found among its cells instead of a scan of the strips.
    """
    rows, cols = grid.shape
    strips = _entered_windows(rows, cols, -dcol, -drow)
    parts = [np.empty((0, 4), dtype=np.int64) for _ in range(strips.shape[0])]
    if listing[1] == 0 and listing[2] == rows * cols and rows * cols > 0:
        flat = grid.reshape(-1)
        hits = np.zeros((strips.shape[0], max(rows, cols)), dtype=np.bool_)
        for src in range(2):
            cells = occ if src == 0 else fresh
            for k in range(listing[0] if src == 0 else listing[3]):
                i = cells[k]
                if flat[i] != 254:
                    continue
                r = i // cols
                c = i - r * cols
                for s in range(strips.shape[0]):
                    if strips[s, 0] <= c < strips[s, 2] and strips[s, 1] <= r < strips[s, 3]:
                        hits[s, r - strips[s, 1] if strips[s, 2] - strips[s, 0] < cols else c - strips[s, 0]] = True
        for s in range(strips.shape[0]):
            c0, r0, c1, r1 = strips[s, 0], strips[s, 1], strips[s, 2], strips[s, 3]
            along = c1 - c0 < cols
            parts[s] = _hit_runs(hits[s, :r1 - r0 if along else c1 - c0], c0, r0, c1, r1, along, gap)
    else:
        for i in range(strips.shape[0]):
            c0, r0, c1, r1 = strips[i, 0], strips[i, 1], strips[i, 2], strips[i, 3]
            parts[i] = _leaving_runs(grid, c0, r0, c1, r1, c1 - c0 < cols, gap)
    n = 0
    for part in parts:
        n += part.shape[0]
    out = np.empty((n, 4), dtype=np.int64)
    k = 0
    for part in parts:
        for j in range(part.shape[0]):
            c0 = min(max(part[j, 0] - dcol, 0), cols - 1)
            r0 = min(max(part[j, 1] - drow, 0), rows - 1)
            out[k, 0] = c0
            out[k, 1] = r0
            out[k, 2] = max(min(part[j, 2] - dcol, cols), c0 + 1)
            out[k, 3] = max(min(part[j, 3] - drow, rows), r0 + 1)
            k += 1
    return out


@nb.njit(cache=True)
def _move_grids(master, master_fill, obstacle, obstacle_fill, dcol, drow, gap, occ, fresh, listing):
    """Move the master and the obstacle grid by (dcol, drow) cells (``shift_grid``); return (leaving, entered).

    ``leaving``: ``_leaving_windows`` of the obstacle grid before the move; ``entered``: ``_entered_windows``.
    One compiled call for ``LayeredCostmap.move_origin``'s grid work; the listing is voided (the grid moved).
    """
    leaving = _leaving_windows(obstacle, dcol, drow, gap, occ, fresh, listing)
    _shift(master, dcol, drow, master_fill)
    _shift(obstacle, dcol, drow, obstacle_fill)
    listing[:] = 0
    return leaving, _entered_windows(master.shape[0], master.shape[1], dcol, drow)


@nb.njit(cache=True)
def _reset_tiles(changed):
    """Mark every tile of a change record (``_new_change_record``) unchanged: those it lists as touched."""
    n = changed[2]
    for i in range(changed[3]):
        k = 4 + 4 * changed[4 + 4 * n + i]
        changed[k] = 1 << 62
        changed[k + 1] = 1 << 62
        changed[k + 2] = -1
        changed[k + 3] = -1
    changed[3] = 0


@nb.njit(cache=True)
def _hit_tiles(changed):
    """Return the half-open windows (c0, r0, c1, r1) of the changed tiles of a change record, in tile order."""
    n = changed[2]
    tiles = np.sort(changed[4 + 4 * n:4 + 4 * n + changed[3]])
    out = np.empty((tiles.size, 4), dtype=np.int64)
    for i in range(tiles.size):
        k = 4 + 4 * tiles[i]
        out[i, 0] = changed[k]
        out[i, 1] = changed[k + 1]
        out[i, 2] = changed[k + 2] + 1
        out[i, 3] = changed[k + 3] + 1
    return out


_NO_WINDOWS = np.zeros((0, 4), dtype=np.int64)


@nb.njit(cache=True)
def _boxes_union(boxes):
    """Return (col0, row0, col1, row1) of the smallest window holding the non-empty windows (k >= 1, 4)."""
    c0 = boxes[0, 0]
    r0 = boxes[0, 1]
    c1 = boxes[0, 2]
    r1 = boxes[0, 3]
    for i in range(1, boxes.shape[0]):
        c0 = min(c0, boxes[i, 0])
        r0 = min(r0, boxes[i, 1])
        c1 = max(c1, boxes[i, 2])
        r1 = max(r1, boxes[i, 3])
    return c0, r0, c1, r1


@nb.njit(cache=True)
def _grown_boxes(boxes, cells):
    """Return the windows (k, 4) each grown by ``cells`` on every side (an empty window stays as it is)."""
    out = boxes.copy()
    for i in range(boxes.shape[0]):
        if boxes[i, 0] < boxes[i, 2] and boxes[i, 1] < boxes[i, 3]:
            out[i, 0] -= cells
            out[i, 1] -= cells
            out[i, 2] += cells
            out[i, 3] += cells
    return out


@nb.njit(cache=True)
def _pending_windows(boxes, n_grow, cells, size_x, size_y):
    """Return ``_merge_windows`` of the windows (k, 4) whose first ``n_grow`` are ``_grown_boxes`` by ``cells``, and
    the merged windows' union (col0, row0, col1, row1) ((0, 0, 0, 0) when none is left).

    ``LayeredCostmap.update_bounds``'s window work in one compiled call; ``boxes`` is not written.
    """
    grown = _grown_boxes(boxes, cells)
    grown[n_grow:] = boxes[n_grow:]
    merged = _merge_windows(grown, size_x, size_y, cells)
    if merged.shape[0] == 0:
        return merged, 0, 0, 0, 0
    c0, r0, c1, r1 = _boxes_union(merged)
    return merged, c0, r0, c1, r1


@nb.njit(cache=True)
def _merge_windows(boxes, size_x, size_y, margin):
    """Clip windows (col0, row0, col1, row1) to the grid and merge those whose union costs no more than both.

    A window costs its area grown by ``margin`` (the inflation radius: its sources are looked for that far).
    """
    n = boxes.shape[0]
    out = np.empty((n, 4), dtype=np.int64)
    k = 0
    for i in range(n):
        c0 = max(boxes[i, 0], 0)
        r0 = max(boxes[i, 1], 0)
        c1 = min(boxes[i, 2], size_x)
        r1 = min(boxes[i, 3], size_y)
        if c0 >= c1 or r0 >= r1:
            continue
        merged = True
        while merged:
            merged = False
            for j in range(k):
                u0 = min(c0, out[j, 0])
                v0 = min(r0, out[j, 1])
                u1 = max(c1, out[j, 2])
                v1 = max(r1, out[j, 3])
                # crossing strips are kept apart: their union would be most of the grid
                m2 = 2 * margin
                if ((u1 - u0 + m2) * (v1 - v0 + m2) <= (c1 - c0 + m2) * (r1 - r0 + m2)
                        + (out[j, 2] - out[j, 0] + m2) * (out[j, 3] - out[j, 1] + m2)):
                    c0, r0, c1, r1 = u0, v0, u1, v1
                    out[j] = out[k - 1]
                    k -= 1
                    merged = True
                    break
        out[k, 0] = c0
        out[k, 1] = r0
        out[k, 2] = c1
        out[k, 3] = r1
        k += 1
    return out[:k].copy()


@nb.njit(cache=True)
def _costs_pass(master, windows, default, has_static, static_costs, s_off_r, s_off_c, s_outside, has_obstacle,
                obstacle, has_inflation, kernel, radius, half, binary, static_raw, i_off_r, i_off_c, lethal_mask,
                l_off_r, l_off_c, use_static, inflate_unknown, scratch, listed, cells, fused, static_base,
                static_base_t, occ, fresh, listing):
    """Recompute master windows from the static, obstacle and inflation layers (``LayeredCostmap``'s costs pass).

    ``listed``: the master's lethal cells that are not static sources are the obstacle layer's (no static
    layer, or its lethal cells are the inflation's static sources), so the inflation takes them from one
    list of the obstacle grid's lethal cells (``_lethal_cells`` into ``cells``, the grid's size) instead of
    scanning the master around every window.
    ``fused`` (with ``listed`` and inflation; no layer holds an unknown cell): every cell is the maximum of
    its layers' costs, so each window is written once as the maximum of ``static_base`` (the static costs
    and their precomputed inflation, ``InflationLayer.static_base``, at the inflation's offset; zero without
    a static layer; ``static_base_t`` is its transpose) and the obstacle grid, and the sources are stamped
    into the master itself (a stamp adds no lethal cell, so the sources and their neighbours read the same).
    ``occ``, ``fresh``, ``listing``: the obstacle layer's last raytrace listing (``_listed_cells``).
    """
    starts = np.empty(master.shape[0] + 1, dtype=np.int64)  # the list's row starts (``_row_starts``)
    if fused:
        for w in range(windows.shape[0]):
            _max_window(master, windows[w, 1], windows[w, 3], windows[w, 0], windows[w, 2], static_base,
                        static_base_t, i_off_r, i_off_c, has_static, obstacle, has_obstacle)
        n_cells = _listed_cells(master, windows, radius, obstacle, has_obstacle, cells, starts, occ, fresh, listing)
        rows, cols = master.shape
        for w in range(windows.shape[0]):
            c0, r0, c1, r1 = windows[w, 0], windows[w, 1], windows[w, 2], windows[w, 3]
            _stamp_sources_shaped(master, max(r0 - radius, 0), min(r1 + radius, rows), max(c0 - radius, 0),
                                  min(c1 + radius, cols), r0, r1, c0, c1, kernel, radius, half, binary, lethal_mask,
                                  l_off_r, l_off_c, use_static, cells, n_cells, starts, master)
        return
    for w in range(windows.shape[0]):
        c0, r0, c1, r1 = windows[w, 0], windows[w, 1], windows[w, 2], windows[w, 3]
        if has_static:
            _copy_window(master, static_costs, r0, r1, c0, c1, s_off_r, s_off_c, s_outside)
        else:
            for r in range(r0, r1):
                _fill(master[r, c0:c1], default)
        if has_obstacle:
            _combine_max(master, obstacle, r0, r1, c0, c1)
    if has_inflation:
        n_cells = -1
        if listed:
            n_cells = _listed_cells(master, windows, radius, obstacle, has_obstacle, cells, starts, occ, fresh, listing)
        for w in range(windows.shape[0]):
            c0, r0, c1, r1 = windows[w, 0], windows[w, 1], windows[w, 2], windows[w, 3]
            _inflate_window(master, r0, r1, c0, c1, kernel, radius, half, binary, static_raw, i_off_r, i_off_c,
                            lethal_mask, l_off_r, l_off_c, use_static, inflate_unknown, scratch, cells, n_cells,
                            starts)


@nb.njit(cache=True)
def _listed_cells(master, windows, radius, obstacle, has_obstacle, cells, starts, occ, fresh, listing):
    """List into ``cells`` the obstacle grid's lethal cells in the rows the windows' sources lie in; return how many.

    ``starts`` (rows + 1) gets each row's first entry (``_row_starts``). When those rows lie in the flat range
    of the obstacle layer's last raytrace listing (``_raytrace_scan_fast``: ``occ``, ``fresh``, ``listing``),
    the cells are that listing's (a superset: cells the scan or the footprint cleared since are listed too,
    and ``_stamp_sources_shaped`` tests every listed cell) instead of a scan of the grid.
    """
    rows, cols = master.shape
    lo = rows
    hi = 0
    for w in range(windows.shape[0]):
        lo = min(lo, max(windows[w, 1] - radius, 0))
        hi = max(hi, min(windows[w, 3] + radius, rows))
    n = 0
    if has_obstacle and hi > lo:
        if listing[1] < listing[2] and listing[1] <= lo * cols and hi * cols <= listing[2]:
            n = _merged_cells(occ, listing[0], fresh, listing[3], lo * cols, hi * cols, cells)
        else:
            n = _lethal_cells(obstacle, lo * cols, hi * cols, cells)
    _row_starts(cells, n, cols, starts)
    return n


@nb.njit(cache=True)
def _merged_cells(a, na, b, nb_, lo, hi, out):
    """Write into ``out`` the union of the ascending a[:na] and b[:nb_] in [lo, hi), ascending; return how many."""
    i = 0
    j = 0
    n = 0
    while i < na and a[i] < lo:
        i += 1
    while j < nb_ and b[j] < lo:
        j += 1
    while i < na or j < nb_:
        if j >= nb_ or (i < na and a[i] < b[j]):
            v = a[i]
            i += 1
        elif i >= na or b[j] < a[i]:
            v = b[j]
            j += 1
        else:
            v = a[i]
            i += 1
            j += 1
        if v >= hi:
            break
        out[n] = v
        n += 1
    return n


@nb.njit(cache=True)
def _row_starts(cells, n, cols, starts):
    """Set starts[r] to the first entry of the ascending flat indices ``cells[:n]`` at or past row r (all rows + 1)."""
    p = 0
    for r in range(starts.size):
        b = r * cols
        while p < n and cells[p] < b:
            p += 1
        starts[r] = p


_NARROW = 12  # a window at most this many columns wide is written cell by cell (``_max_window``)


@nb.njit(cache=True)
def _max_window(master, r0, r1, c0, c1, base, base_t, off_r, off_c, has_base, obstacle, has_obstacle):
    """Set master[r0:r1, c0:c1] to the maximum of ``base`` (master cell + offset; 0 off it) and ``obstacle``.

    ``base_t`` is ``base`` transposed (C-contiguous), read for windows at most ``_NARROW`` columns wide.
    """
    brows, bcols = base.shape
    if c1 - c0 <= _NARROW:
        # an entered column strip: column by column from the transposed base, whose columns are contiguous (a
        # row of the base per master row is a cache miss each)
        for c in range(c0, c1):
            bc = c + off_c
            on = has_base and 0 <= bc < bcols
            for r in range(r0, r1):
                v = np.uint8(0)
                if on and 0 <= r + off_r < brows:
                    v = base_t[bc, r + off_r]
                if has_obstacle:
                    v = max(v, obstacle[r, c])
                master[r, c] = v
        return
    ca = min(max(c0, -off_c), c1)
    cb = max(min(c1, bcols - off_c), ca)
    for r in range(r0, r1):
        br = r + off_r
        on = has_base and 0 <= br < brows
        if not has_obstacle:
            _fill(master[r, c0:c1], 0)
            if on:
                _copy(master[r, ca:cb], base[br, ca + off_c:cb + off_c])
            continue
        # the obstacle row where the base is 0 (off the map), their maximum on it: one pass per cell
        if not on:
            _copy(master[r, c0:c1], obstacle[r, c0:c1])
            continue
        _copy(master[r, c0:ca], obstacle[r, c0:ca])
        _copy(master[r, cb:c1], obstacle[r, cb:c1])
        mrow = master[r, ca:cb]
        brow = base[br, ca + off_c:cb + off_c]
        orow = obstacle[r, ca:cb]
        for c in range(mrow.size):
            mrow[c] = max(brow[c], orow[c])


class LayeredCostmap:
    """A master costmap and its ordered layers (after costmap_2d's ``LayeredCostmap``).

    Deliberate difference in method, not in result: costmap_2d recomputes one window per update (for a
    rolling local costmap, its whole window: the raytrace bounds span it). Here the master is shifted
    with the window, and only the cells within the inflation radius of a cell that changed in some layer
    (or entered or left the window) are recomputed, in as many windows as needed. Every master cell is a
    function of the layers within the inflation radius, so the costs equal a full recomputation.
    """

    def __init__(self, master: Costmap2D, layers: Sequence[Layer], *, track_unknown_space: bool = False) -> None:
        """Bind the layers to the master grid; the first ``update`` recomputes every cell."""
        self.master = master
        self.layers = tuple(layers)
        self.default_value = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.last_bounds = NO_BOUNDS
        for layer in self.layers:
            layer.match_size(master)
        self._inflation = tuple(layer for layer in self.layers if isinstance(layer, InflationLayer))
        self._obstacles = tuple(layer for layer in self.layers if isinstance(layer, ObstacleLayer))
        self._grow = max((layer.cell_radius for layer in self._inflation), default=0)
        static_inflation = next((x for x in self._inflation if x._static is not None), None)
        for layer in self.layers:
            if isinstance(layer, ObstacleLayer):
                layer.tile_cells = max(8, self._grow)
                if static_inflation is not None and layer.combination_is_max:
                    # cells under static lethal cells: the master reads 254 there whatever this layer holds
                    layer.hidden_mask = static_inflation.static_mask
        self._full_pending = True
        # windows (k, 4) of (col0, row0, col1, row1), arrays rather than objects: they are built every move
        self._extra: list[np.ndarray] = []  # changed cells: recomputed with their inflation radius around
        self._exact: list[np.ndarray] = []  # cells to compute, their neighbours unchanged
        self._pending = _NO_WINDOWS  # merged windows (col0, row0, col1, row1) of the next costs pass
        self._last_windows = _NO_WINDOWS
        kinds = [type(layer) for layer in self.layers]
        # the layers of the compiled costs pass (None: a layer kind or order it does not know)
        self._fast_layers: tuple[StaticLayer | None, ObstacleLayer | None, InflationLayer | None] | None = None
        if kinds == [k for k in (StaticLayer, ObstacleLayer, InflationLayer) if k in kinds]:
            self._fast_layers = (next((x for x in self.layers if isinstance(x, StaticLayer)), None),
                                 next((x for x in self.layers if isinstance(x, ObstacleLayer)), None),
                                 next((x for x in self.layers if isinstance(x, InflationLayer)), None))
        # the flat indices of the obstacle grid's lethal cells, listed once per costs pass (``_costs_pass``)
        self._cells = np.zeros(master.costs.size if self._inflation else 0, dtype=np.int64)

    @property
    def last_windows(self) -> list[CellBounds]:
        """The windows the last costs pass recomputed."""
        return [CellBounds(*row) for row in self._last_windows.tolist()]

    def request_full_update(self) -> None:
        """Recompute every cell at the next update."""
        self._full_pending = True

    def add_changed(self, bounds: CellBounds) -> None:
        """Recompute the cells around ``bounds`` at the next update (a layer changed outside a bounds pass)."""
        if not bounds.empty:
            self._extra.append(np.array([bounds], dtype=np.int64))

    def move_origin(self, origin_x: float, origin_y: float, dcol: int, drow: int) -> None:
        """Move the master origin by (dcol, drow) cells to (origin_x, origin_y) and tell the layers.

        The master's costs move with it. The cells that entered the window are computed; their neighbours
        keep their costs (new obstacle-layer cells are empty, and the static inflation is precomputed
        over the whole map). The cells within the inflation radius of an edge are recomputed only when
        obstacle-layer lethal cells left the window across it.
        """
        master = self.master
        pending = self._pending
        self._pending = _NO_WINDOWS
        if (self._fast_layers is not None and len(self._obstacles) == 1 and master.costs.flags.c_contiguous
                and self._obstacles[0].grid.flags.c_contiguous):
            # one compiled call: the obstacle layer's leaving windows, both grids' shifts, the entered windows
            obstacle = self._obstacles[0]
            left, entered = _move_grids(master.costs, self.default_value, obstacle.grid, obstacle.default_value,
                                        dcol, drow, 2 * self._grow + 1, obstacle._occ, obstacle._fresh,
                                        obstacle.listing)
            master.origin_x = origin_x
            master.origin_y = origin_y
            for layer in self.layers:
                if layer is obstacle:
                    obstacle._grid_moved()
                else:
                    layer.update_origin(master, dcol, drow)
            left_parts = [left] if left.shape[0] else []
        else:
            # the cells next to where lethal obstacle cells leave, in the new cell coordinates
            left_parts = [w for w in (_leaving_windows(layer.grid, dcol, drow, 2 * self._grow + 1, layer._occ,
                                                       layer._fresh, layer.listing) for layer in self._obstacles)
                          if w.shape[0]]
            master.origin_x = origin_x
            master.origin_y = origin_y
            shift_grid(master.costs, dcol, drow, self.default_value)
            for layer in self.layers:
                layer.update_origin(master, dcol, drow)
            entered = _entered_windows(*master.costs.shape, dcol, drow)
        # windows from before the move, in the new cell coordinates (clipped later; an empty one stays empty)
        if self._extra or self._exact or pending.shape[0]:
            # (usually none: a bounds and a costs pass ran since the last move)
            offset = np.array([-dcol, -drow, -dcol, -drow], dtype=np.int64)
            self._extra = [b + offset for b in self._extra]
            if pending.shape[0]:
                self._extra.append(pending + offset)
            self._exact = [b + offset for b in self._exact]
        self._exact.append(entered)
        # grown by the inflation radius in the bounds pass
        self._extra += left_parts

    def update_bounds(self, robot: Pose, scan: Scan | None) -> CellBounds:
        """Run the bounds pass (the layers take the scan), add its windows to the pending ones; return their union."""
        master = self.master
        # windows as (k, 4) arrays, in the order of the layers (no per-window objects on this path)
        parts = self._extra
        self._extra = []
        if self._full_pending:
            parts.append(np.array([CellBounds.full(master)], dtype=np.int64))
            self._full_pending = False
        for layer in self.layers:
            if isinstance(layer, InflationLayer):
                continue
            changed = layer.update_bounds(robot, scan, NO_BOUNDS)
            arrays = getattr(layer, "_changed_boxes", None)
            windows = getattr(layer, "changed_windows", None) if arrays is None else None
            if arrays is not None:
                parts.extend(arrays)
            elif windows is not None:
                if windows:
                    parts.append(np.array(windows, dtype=np.int64).reshape(-1, 4))
            elif not changed.empty:
                parts.append(np.array([changed], dtype=np.int64))
        # the changed windows (grown by the inflation radius), the exact ones and the pending ones, in one array and
        # one compiled call
        n_grow = 0
        for part in parts:
            n_grow += part.shape[0]
        boxes = np.concatenate((*parts, *self._exact, self._pending))
        self._exact = []
        self._pending, c0, r0, c1, r1 = _pending_windows(boxes, n_grow, self._grow, master.size_x, master.size_y)
        return CellBounds(c0, r0, c1, r1) if self._pending.shape[0] else NO_BOUNDS

    def update_costs(self) -> CellBounds:
        """Run the costs pass over the pending windows; return their union.

        The non-inflation layers write every window first, so that the inflation of one window reads the
        final lethal cells of the windows next to it.
        """
        windows = self._pending
        self._pending = _NO_WINDOWS
        if not (windows.shape[0] and self._fast_pass(windows)):
            self._generic_pass([CellBounds(*row) for row in windows.tolist()])
        union = CellBounds(*_boxes_union(windows)) if windows.shape[0] else NO_BOUNDS
        self.last_bounds = union
        self._last_windows = windows
        return union

    def _fast_pass(self, arr: np.ndarray) -> bool:
        """Recompute the windows (k, 4) in one compiled call when the layers are static?, obstacle?, inflation?."""
        if self._fast_layers is None:
            return False
        static, obstacle, inflation = self._fast_layers
        dummy = _DUMMY
        # the master's lethal cells beyond the static sources are the obstacle layer's
        listed = inflation is not None and (static is None or inflation._static is static)
        # no layer holds an unknown cell: each cell is the maximum of its layers' costs
        fused = (listed and self.default_value != NO_INFORMATION
                 and (obstacle is None or obstacle.default_value != NO_INFORMATION)
                 and (static is None or (inflation.static_base is not None and static._offset == inflation._offset)))
        _costs_pass(self.master.costs, arr, self.default_value,
                    static is not None, static.costs if static else dummy,
                    static._offset[1] if static else 0, static._offset[0] if static else 0,
                    static._outside if static else 0,
                    obstacle is not None, obstacle.grid if obstacle else dummy,
                    inflation is not None, inflation.kernel if inflation else dummy,
                    inflation.cell_radius if inflation else 0,
                    inflation._half if inflation else _NO_HALF, inflation._binary if inflation else False,
                    inflation._static_raw if inflation else dummy,
                    inflation._offset[1] if inflation else 0, inflation._offset[0] if inflation else 0,
                    *(inflation.static_mask() if inflation else (dummy, 0, 0)),
                    bool(inflation is not None and inflation._static is not None),
                    bool(inflation.inflate_unknown) if inflation else False,
                    inflation._scratch if inflation else dummy, listed, self._cells, fused,
                    inflation.static_base if fused and static is not None else dummy,
                    inflation.static_base_t if fused and static is not None else dummy,
                    obstacle._occ if obstacle else _NO_CELLS, obstacle._fresh if obstacle else _NO_CELLS,
                    obstacle.listing if obstacle else _NO_LISTING)
        return True

    def _generic_pass(self, windows: list[CellBounds]) -> None:
        """Recompute the windows layer by layer."""
        master = self.master
        for b in windows:
            master.costs[b.row0:b.row1, b.col0:b.col1] = self.default_value
            for layer in self.layers:
                if not isinstance(layer, InflationLayer):
                    layer.update_costs(master, b)
        for b in windows:
            for layer in self._inflation:
                layer.update_costs(master, b)

    def update(self, robot: Pose, scan: Scan | None) -> CellBounds:
        """Run the bounds pass then the costs pass; return the union of the recomputed windows."""
        self.update_bounds(robot, scan)
        return self.update_costs()


class _ObstacleSettings(BaseModel):
    """Obstacle-layer and footprint settings shared by both costmaps (costmap_2d defaults / the paper's)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    obstacle_range_m: float = Field(2.5, ge=0.0)
    raytrace_range_m: float = Field(3.0, ge=0.0)
    inf_is_invalid: bool = True
    footprint_clearing_enabled: bool = True
    footprint_padding_m: float = Field(0.01, ge=0.0)
    obstacle_layer_name: str = "obstacles_layer"
    keep_grazed_obstacles: bool = False  # deviation from costmap_2d, see docs/ros-deviations.md
    track_unknown_space: bool = False


class LocalCostmapSettings(_ObstacleSettings):
    """Rolling-window local costmap settings: 5 × 5 m at 0.01 m, inflation 0.2 m (docs/ros-deviations.md)."""

    width_m: float = Field(5.0, gt=0.0)
    height_m: float = Field(5.0, gt=0.0)
    resolution: float = Field(0.01, gt=0.0, description="cell side, metres")
    inflation_radius_m: float = Field(0.2, ge=0.0)
    cost_scaling_factor: float = Field(10.0, ge=0.0)
    use_static_layer: bool = False
    use_obstacle_layer: bool = True
    use_inflation_layer: bool = True


class GlobalCostmapSettings(_ObstacleSettings):
    """Global costmap settings: the whole static map, lidar obstacles, inflation 0.4 m, cost_scaling_factor 10."""

    inflation_radius_m: float = Field(0.4, ge=0.0)
    cost_scaling_factor: float = Field(10.0, ge=0.0)
    use_obstacle_layer: bool = True


def costmap_footprint(footprint: Footprint | None, padding_m: float) -> Footprint:
    """Return the padded footprint a costmap uses (default: the Boxer's), as costmap_2d's ``padFootprint``."""
    if footprint is None:
        from ctxnav.world.robot import default_robot

        footprint = default_robot().polygon
    return footprint.padded(padding_m)


def _obstacle_layer(cfg: _ObstacleSettings, footprint: Footprint) -> ObstacleLayer:
    return ObstacleLayer(obstacle_range_m=cfg.obstacle_range_m, raytrace_range_m=cfg.raytrace_range_m,
                         track_unknown_space=cfg.track_unknown_space, inf_is_invalid=cfg.inf_is_invalid,
                         footprint_clearing_enabled=cfg.footprint_clearing_enabled, footprint=footprint,
                         keep_grazed_obstacles=cfg.keep_grazed_obstacles, name=cfg.obstacle_layer_name)


def resampled_map(grid_map: OccupancyMap, resolution: float) -> OccupancyMap:
    """Return the map on a finer grid of ``resolution`` (a whole divisor of its own), each cell split in place.

    This is what costmap_2d's static layer does in a rolling window of another resolution: every master
    cell takes the map cell under its centre.

    Raises:
        ConfigError: the map resolution is not a whole multiple of ``resolution``.
    """
    ratio = grid_map.resolution / resolution
    factor = int(round(ratio))
    if factor < 1 or abs(ratio - factor) > 1e-6:
        raise ConfigError(f"static layer: the map resolution {grid_map.resolution} must be a whole multiple of "
                          f"the costmap field 'resolution' ({resolution})")
    if factor == 1:
        return grid_map
    data = np.repeat(np.repeat(grid_map.data, factor, axis=0), factor, axis=1)
    return dataclasses.replace(grid_map, data=data, resolution=resolution)


_ConfigT = TypeVar("_ConfigT", LocalCostmapSettings, GlobalCostmapSettings)


def _with_overrides(config: _ConfigT, **overrides: float | None) -> _ConfigT:
    """Return the config with the given non-None fields replaced (validated again)."""
    changes = {k: v for k, v in overrides.items() if v is not None}
    if not changes:
        return config
    try:
        return type(config).model_validate({**config.model_dump(), **changes})
    except ValidationError as err:
        field, msg = first_error(err)
        raise ConfigError(f"{type(config).__name__}: field '{field}': {msg}") from err


class LocalCostmap:
    """A rolling window centred on the robot, its origin snapped to the global cell grid.

    The window moves by whole cells, so sensed obstacles are shifted, never resampled. ``costmap`` is
    the master grid itself, updated in place by ``update``: copy it (``costmap.copy()``) to keep a
    snapshot.
    """

    def __init__(self, config: LocalCostmapSettings | None = None, *, footprint: Footprint | None = None,
                 static_map: OccupancyMap | None = None, grid_origin: tuple[float, float] = (0.0, 0.0),
                 size_m: float | None = None, resolution: float | None = None,
                 inflation_radius: float | None = None) -> None:
        """Build the layers.

        Args:
            config: window size, resolution, layers and ranges.
            size_m, resolution, inflation_radius: shortcuts overriding the config's square window side
                (metres), cell side (metres) and inflation radius (metres).
            footprint: the robot's footprint polygon about ``base_link`` (default: the Boxer's); padded by
                ``footprint_padding_m`` as costmap_2d does, its inscribed radius sets the 253 band and the
                obstacle layer clears the cells under it.
            static_map: the map of the static layer (needed when ``use_static_layer``); its origin then
                anchors the cell grid.
            grid_origin: anchor of the cell grid when there is no static map (world metres).

        Raises:
            ConfigError: the static layer is asked for without a map, or the sizes do not fit.
        """
        cfg = _with_overrides(config or LocalCostmapSettings(), width_m=size_m, height_m=size_m,
                              resolution=resolution, inflation_radius_m=inflation_radius)
        self.config = cfg
        res = cfg.resolution
        cols = int(round(cfg.width_m / res))
        rows = int(round(cfg.height_m / res))
        if cols < 1 or rows < 1:
            raise ConfigError(f"local costmap: fields 'width_m'/'height_m' ({cfg.width_m} x {cfg.height_m}) "
                              f"must hold at least one cell of 'resolution' {res}")
        if cfg.use_static_layer and static_map is None:
            raise ConfigError("local costmap: field 'use_static_layer' is true but no static_map was given")
        if static_map is not None and cfg.use_static_layer:
            static_map = resampled_map(static_map, res)
        footprint = costmap_footprint(footprint, cfg.footprint_padding_m)
        self.footprint = footprint
        self._anchor = (float(static_map.origin[0]), float(static_map.origin[1])) if static_map is not None \
            else (float(grid_origin[0]), float(grid_origin[1]))
        self._origin_cell = (-(cols // 2), -(rows // 2))
        default = NO_INFORMATION if cfg.track_unknown_space else FREE_SPACE
        master = Costmap2D(np.full((rows, cols), default, dtype=np.uint8), res,
                           self._anchor[0] + self._origin_cell[0] * res, self._anchor[1] + self._origin_cell[1] * res)
        layers: list[Layer] = []
        static = None
        if cfg.use_static_layer and static_map is not None:
            static = StaticLayer(static_map, track_unknown_space=cfg.track_unknown_space)
            layers.append(static)
        self.obstacle_layer: ObstacleLayer | None = None
        if cfg.use_obstacle_layer:
            self.obstacle_layer = _obstacle_layer(cfg, footprint)
            layers.append(self.obstacle_layer)
        if cfg.use_inflation_layer:
            inflation = InflationLayer(inflation_radius_m=cfg.inflation_radius_m,
                                       inscribed_radius_m=footprint.inscribed_radius_m,
                                       cost_scaling_factor=cfg.cost_scaling_factor)
            if static is not None:
                inflation.set_static_sources(static)
            layers.append(inflation)
        self._layered = LayeredCostmap(master, layers, track_unknown_space=cfg.track_unknown_space)
        self._last_pose: Pose | None = None

    @property
    def costmap(self) -> Costmap2D:
        """The master grid (the same object after every update, not a copy)."""
        return self._layered.master

    @property
    def layers(self) -> tuple[Layer, ...]:
        """The layers in update order."""
        return self._layered.layers

    def update(self, pose: Pose, scan: Scan | None) -> Costmap2D:
        """Centre the window on the robot, sense the scan (taken at ``pose``) and recompute the costs.

        Returns:
            The master costmap (updated in place).
        """
        master = self._layered.master
        res = master.resolution
        col = math.floor((pose.x - self._anchor[0]) / res) - master.size_x // 2
        row = math.floor((pose.y - self._anchor[1]) / res) - master.size_y // 2
        old_col, old_row = self._origin_cell
        if col != old_col or row != old_row:
            self._origin_cell = (col, row)
            self._layered.move_origin(self._anchor[0] + col * res, self._anchor[1] + row * res,
                                      col - old_col, row - old_row)
        self._layered.update(pose, scan)
        self._last_pose = pose
        return master

    def clear(self) -> None:
        """Forget every sensed obstacle and recompute the window now."""
        for layer in self._layered.layers:
            if isinstance(layer, ObstacleLayer):
                layer.reset()
        self._layered.request_full_update()
        self._layered.update(self._last_pose or Pose(0.0, 0.0, 0.0), None)

    def reset_layers(self, robot: Pose, reset_distance_m: float, layer_names: Sequence[str]) -> bool:
        """Clear the named obstacle layers outside the square around the robot (clear_costmap_recovery).

        Returns:
            Whether a layer of this costmap has one of the names (costmap_2d matches the name after the last '/').
        """
        return _reset_layers(self._layered, robot, reset_distance_m, layer_names)


def _reset_layers(layered: LayeredCostmap, robot: Pose, reset_distance_m: float, layer_names: Sequence[str]) -> bool:
    names = set(layer_names)
    hit = False
    for layer in layered.layers:
        if isinstance(layer, ObstacleLayer) and layer.name.rsplit("/", 1)[-1] in names:
            hit = True
            layer.clear_outside(robot, reset_distance_m)
    return hit


class GlobalCostmap:
    """The whole static map plus lidar obstacles, inflated; each update recomputes only the scan's window.

    ``costmap`` is the master grid, updated in place.
    """

    def __init__(self, static_map: OccupancyMap, config: GlobalCostmapSettings | None = None, *,
                 footprint: Footprint | None = None, inflation_radius: float | None = None) -> None:
        """Build and fully compute the costmap of a static map.

        Args:
            static_map: the map (axis-aligned: origin yaw 0).
            config: inflation, ranges, unknown-space handling.
            footprint: the robot's footprint polygon about ``base_link`` (default: the Boxer's); padded by
                ``footprint_padding_m`` as costmap_2d does, its inscribed radius sets the 253 band and the
                obstacle layer clears the cells under it.
            inflation_radius: shortcut overriding the config's inflation radius (metres).

        Raises:
            ConfigError: the map is rotated.
        """
        cfg = _with_overrides(config or GlobalCostmapSettings(), inflation_radius_m=inflation_radius)
        self.config = cfg
        footprint = costmap_footprint(footprint, cfg.footprint_padding_m)
        self.footprint = footprint
        # both layers track unknown space alike, or the obstacle layer's free default would erase the map's
        # unknown cells (the ROS navigation tuning guide gives the same advice)
        static = StaticLayer(static_map, track_unknown_space=cfg.track_unknown_space)
        master = Costmap2D(np.zeros(static.costs.shape, dtype=np.uint8), static.resolution, static.origin_x,
                           static.origin_y)
        layers: list[Layer] = [static]
        self.obstacle_layer: ObstacleLayer | None = None
        if cfg.use_obstacle_layer:
            self.obstacle_layer = _obstacle_layer(cfg, footprint)
            layers.append(self.obstacle_layer)
        inflation = InflationLayer(inflation_radius_m=cfg.inflation_radius_m,
                                   inscribed_radius_m=footprint.inscribed_radius_m,
                                   cost_scaling_factor=cfg.cost_scaling_factor)
        inflation.set_static_sources(static)
        layers.append(inflation)
        self._layered = LayeredCostmap(master, layers, track_unknown_space=cfg.track_unknown_space)
        self._layered.update(Pose(0.0, 0.0, 0.0), None)

    @property
    def costmap(self) -> Costmap2D:
        """The master grid (the same object after every update, not a copy)."""
        return self._layered.master

    @property
    def layers(self) -> tuple[Layer, ...]:
        """The layers in update order."""
        return self._layered.layers

    @property
    def last_bounds(self) -> CellBounds:
        """The window recomputed by the last update."""
        return self._layered.last_bounds

    def update(self, pose: Pose, scan: Scan | None) -> Costmap2D:
        """Sense a scan taken at ``pose`` and recompute the cells it can have changed.

        Returns:
            The master costmap (updated in place).
        """
        self._layered.update(pose, scan)
        return self._layered.master

    def sense(self, pose: Pose, scan: Scan) -> None:
        """Mark and clear a scan taken at ``pose`` without recomputing the costs yet.

        The costs of ``costmap`` lag behind until the next ``refresh`` (or ``update``), which recomputes
        the union of the windows sensed since: the result is the same as updating after every scan, for
        one costs pass instead of one per scan (a planner reading the map at 1 Hz needs no 5 Hz passes).
        """
        self._layered.update_bounds(pose, scan)

    def refresh(self) -> Costmap2D:
        """Recompute the cells that the scans sensed since the last recomputation can have changed.

        Returns:
            The master costmap (updated in place).
        """
        self._layered.update_costs()
        return self._layered.master

    def clear(self) -> None:
        """Forget every sensed obstacle and recompute the whole map now."""
        if self.obstacle_layer is not None:
            self.obstacle_layer.reset()
        self._layered.request_full_update()
        self._layered.update(Pose(0.0, 0.0, 0.0), None)

    def reset_layers(self, robot: Pose, reset_distance_m: float, layer_names: Sequence[str]) -> bool:
        """Clear the named obstacle layers outside the square around the robot (see ``LocalCostmap``)."""
        return _reset_layers(self._layered, robot, reset_distance_m, layer_names)


def _occupancy_translation_table() -> np.ndarray:
    """Return costmap_2d_publisher's cost → OccupancyGrid value table."""
    cost = np.arange(256)
    table = 1 + (97 * (cost - 1)) // 251
    table[0] = 0
    table[INSCRIBED] = 99
    table[LETHAL] = 100
    table[NO_INFORMATION] = -1
    return table.astype(np.int8)


def to_occupancy_grid_values(costs: np.ndarray) -> np.ndarray:
    """Map costs to the nav_msgs/OccupancyGrid scale as costmap_2d publishes them.

    Args:
        costs: uint8 costs of any shape.

    Returns:
        int8 array of the same shape: 0 free, 1..98 inflated (1 + 97·(c − 1) // 251), 99 inscribed,
        100 lethal, −1 unknown.
    """
    return _occupancy_translation_table()[np.asarray(costs, dtype=np.uint8)]


# with ``keep_grazed_obstacles`` a lethal cell survives a clearing beam passing farther than this from its centre
GRAZE_KEEP_CELLS = 0.35
_NO_RETURN_EPS = 1e-4  # costmap_2d's laserScanValidInfCallback puts +inf returns this far inside range_max


@nb.njit(cache=True, inline="always")
def _note(changed, idx, cols):
    """Grow the changed window of the cell's tile by the cell at flat index ``idx``.

    ``changed``: a change record (``_new_change_record``); a tile changed for the first time is listed.
    """
    r = idx // cols
    c = idx - r * cols
    t = changed[0]
    tile = (r // t) * changed[1] + c // t
    k = 4 + 4 * tile
    if changed[k + 2] < 0:
        changed[4 + 4 * changed[2] + changed[3]] = tile
        changed[3] += 1
    changed[k] = min(changed[k], c)
    changed[k + 1] = min(changed[k + 1], r)
    changed[k + 2] = max(changed[k + 2], c)
    changed[k + 3] = max(changed[k + 3], r)


@nb.njit(cache=True)
def _clear_line(flat, cols, x0, y0, x1, y1, max_cells, px, py, ux, uy, keep_dist, changed):
    """Set FREE the cells of costmap_2d's ``raytraceLine`` from (x0, y0) to (x1, y1), both inside the grid.

    As ``costmap_2d.h``: Bresenham along the major axis with the error starting at half the major length,
    the major length scaled down to ``max_cells`` (the raytrace range in cells) when the line is longer,
    the last cell included. ``keep_dist`` >= 0 keeps lethal cells whose centre the beam (from (px, py) in
    cell units along (ux, uy)) misses by more than that many cells (the ``keep_grazed_obstacles`` option).
    """
    dx = x1 - x0
    dy = y1 - y0
    adx = abs(dx)
    ady = abs(dy)
    step_x = 1 if dx > 0 else -1
    step_y = cols if dy > 0 else -cols
    if adx >= ady:
        da, db, off_a, off_b = adx, ady, step_x, step_y
    else:
        da, db, off_a, off_b = ady, adx, step_y, step_x
    dist = math.hypot(dx, dy)
    scale = 1.0 if dist == 0.0 else min(1.0, max_cells / dist)
    end = min(int(scale * da), da)
    offset = y0 * cols + x0
    err = da // 2
    for i in range(end + 1):
        v = flat[offset]
        if v != 0:
            keep = False
            if keep_dist >= 0.0 and v == 254:
                cy = offset // cols
                cx = offset - cy * cols
                keep = abs((cx + 0.5 - px) * uy - (cy + 0.5 - py) * ux) > keep_dist
            if not keep:
                _note(changed, offset, cols)
                flat[offset] = 0
        if i == end:
            break
        offset += off_a
        err += db
        if err >= da:
            offset += off_b
            err -= da


@nb.njit(cache=True)
def _raytrace_scan(grid, origin_x, origin_y, res, sx, sy, cos_yaw, sin_yaw, cos_a, sin_a, ranges, range_min,
                   range_max, obstacle_range, raytrace_range, inf_is_invalid, keep_dist, changed):
    """Clear along every valid beam, then mark the valid returns closer than ``obstacle_range`` (ObstacleLayer).

    A beam is valid when ``range_min <= r < range_max`` (laser_geometry's projection); with ``inf_is_invalid``
    False, +inf beams first become returns just inside ``range_max`` (costmap_2d's laserScanValidInfCallback).
    Clearing (``raytraceFreespace``): the end point is clipped to the grid in world coordinates, the sensor
    cell must be inside the grid. Cells whose value changes grow ``changed`` (cmin, rmin, cmax, rmax).
    """
    rows, cols = grid.shape
    flat = grid.reshape(-1)
    end_x = origin_x + cols * res
    end_y = origin_y + rows * res
    inside = sx >= origin_x and sy >= origin_y and sx < end_x and sy < end_y
    x0 = int((sx - origin_x) / res) if inside else 0
    y0 = int((sy - origin_y) / res) if inside else 0
    max_cells = max(0.0, math.ceil(raytrace_range / res))
    px = (sx - origin_x) / res
    py = (sy - origin_y) / res
    n = ranges.size
    for i in range(n):
        r = ranges[i]
        if not inf_is_invalid and math.isinf(r) and r > 0.0:
            r = range_max - 1e-4
        if not (r >= range_min and r < range_max):
            continue
        if not inside:
            break
        cb = cos_yaw * cos_a[i] - sin_yaw * sin_a[i]
        sb = sin_yaw * cos_a[i] + cos_yaw * sin_a[i]
        x1, y1 = _clipped_end_cell(sx, sy, r * cb, r * sb, origin_x, origin_y, end_x, end_y, res)
        if x1 < 0 or x1 >= cols or y1 >= rows:
            continue
        _clear_line(flat, cols, x0, y0, x1, y1, max_cells, px, py, cb, sb, keep_dist, changed)
    for i in range(n):
        idx = _marked_index(ranges[i], cos_a[i], sin_a[i], cos_yaw, sin_yaw, sx, sy, origin_x, origin_y, res, rows,
                            cols, range_min, range_max, obstacle_range, inf_is_invalid)
        y1 = idx // cols
        x1 = idx - y1 * cols
        if idx >= 0 and grid[y1, x1] != 254:
            _note(changed, idx, cols)
            grid[y1, x1] = 254


@nb.njit(cache=True)
def _marked_index(r, cos_a, sin_a, cos_yaw, sin_yaw, sx, sy, origin_x, origin_y, res, rows, cols, range_min,
                  range_max, obstacle_range, inf_is_invalid):
    """Return the flat index of the cell a beam's return marks, or -1 when it marks none (invalid, too far, off)."""
    if not inf_is_invalid and math.isinf(r) and r > 0.0:
        r = range_max - 1e-4
    if not (r >= range_min and r < range_max and r < obstacle_range):
        return -1
    wx = sx + r * (cos_yaw * cos_a - sin_yaw * sin_a)
    wy = sy + r * (sin_yaw * cos_a + cos_yaw * sin_a)
    if wx < origin_x or wy < origin_y:
        return -1
    x1 = int((wx - origin_x) / res)
    y1 = int((wy - origin_y) / res)
    return y1 * cols + x1 if x1 < cols and y1 < rows else -1


@nb.njit(cache=True)
def _clipped_end_cell(sx, sy, a, b, origin_x, origin_y, end_x, end_y, res):
    """Return the cell (x, y) of a beam's end point clipped to the grid along the beam; x = -1 when it misses.

    As costmap_2d's ``ObstacleLayer::raytraceFreespace``, which clips before tracing.
    """
    wx = sx + a
    wy = sy + b
    if wx < origin_x:
        t = (origin_x - sx) / a
        wx = origin_x
        wy = sy + b * t
    if wy < origin_y:
        t = (origin_y - sy) / b
        wx = sx + a * t
        wy = origin_y
    if wx > end_x:
        t = (end_x - sx) / a
        wx = end_x - 0.001
        wy = sy + b * t
    if wy > end_y:
        t = (end_y - sy) / b
        wx = sx + a * t
        wy = end_y - 0.001
    if wx < origin_x or wy < origin_y:
        return -1, -1
    return int((wx - origin_x) / res), int((wy - origin_y) / res)


@nb.njit(cache=True)
def _beam_lines(origin_x, origin_y, res, rows, cols, sx, sy, cos_yaw, sin_yaw, cos_a, sin_a, ranges, range_min,
                range_max, raytrace_range, inf_is_invalid, lines):
    """Write each beam's clearing line (x1, y1, end, valid) into ``lines`` as ``_raytrace_scan`` traces it."""
    end_x = origin_x + cols * res
    end_y = origin_y + rows * res
    x0 = int((sx - origin_x) / res)
    y0 = int((sy - origin_y) / res)
    max_cells = max(0.0, math.ceil(raytrace_range / res))
    for i in range(ranges.size):
        lines[i, 3] = 0
        r = ranges[i]
        if not inf_is_invalid and math.isinf(r) and r > 0.0:
            r = range_max - 1e-4
        if not (r >= range_min and r < range_max):
            continue
        cb = cos_yaw * cos_a[i] - sin_yaw * sin_a[i]
        sb = sin_yaw * cos_a[i] + cos_yaw * sin_a[i]
        x1, y1 = _clipped_end_cell(sx, sy, r * cb, r * sb, origin_x, origin_y, end_x, end_y, res)
        if x1 < 0 or x1 >= cols or y1 >= rows:
            continue
        dx = x1 - x0
        dy = y1 - y0
        da = max(abs(dx), abs(dy))
        end = da
        # a line no longer than the raytrace range keeps all its cells (hypot(dx, dy) <= max_cells then, and
        # scale is 1); the squares are exact integers in a float64
        if float(dx * dx + dy * dy) > max_cells * max_cells:
            dist = math.hypot(dx, dy)
            scale = 1.0 if dist == 0.0 else min(1.0, max_cells / dist)
            end = min(int(scale * da), da)
        lines[i, 0] = x1
        lines[i, 1] = y1
        lines[i, 2] = end
        lines[i, 3] = 1


@nb.njit(cache=True, inline="always")
def _on_line(cx, cy, x0, y0, x1, y1, end):
    """Return whether cell (cx, cy) is one of the first ``end`` + 1 cells of costmap_2d's line (x0, y0)→(x1, y1)."""
    dx = x1 - x0
    dy = y1 - y0
    adx = abs(dx)
    ady = abs(dy)
    ox = cx - x0
    oy = cy - y0
    if adx >= ady:
        i = ox if dx > 0 else -ox
        m = oy if dy > 0 else -oy
        da = adx
        db = ady
    else:
        i = oy if dy > 0 else -oy
        m = ox if dx > 0 else -ox
        da = ady
        db = adx
    if i < 0 or i > end:
        return False
    if da == 0:
        return m == 0
    # m == (da // 2 + i * db) // da without the division (the numerator is >= 0 and da > 0)
    t = da // 2 + i * db - m * da
    return 0 <= t < da


# odd polynomial t·P(t²) of atan on [0, 1] (least squares on Chebyshev nodes), off by at most 1.8e-6 rad
_ATAN_COEFFS = (0.9999798340122583, -0.3326554827323519, 0.1936703161404245, -0.11665111632322349,
                0.0528234878499181, -0.011770499896161399)
# the bound the candidate beams allow for that error (fifty times it)
_ATAN_SLACK = 1e-4


@nb.njit(cache=True, inline="always")
def _fast_atan2(y, x):
    """Return atan2(y, x) within 1.8e-6 rad (``_ATAN_COEFFS``): a few multiplications instead of libm's call."""
    ax = abs(x)
    ay = abs(y)
    if ax == 0.0 and ay == 0.0:
        return 0.0
    swap = ay > ax
    t = ax / ay if swap else ay / ax
    t2 = t * t
    c0, c1, c2, c3, c4, c5 = _ATAN_COEFFS
    a = t * (c0 + t2 * (c1 + t2 * (c2 + t2 * (c3 + t2 * (c4 + t2 * c5)))))
    if swap:
        a = 0.5 * math.pi - a
    if x < 0.0:
        a = math.pi - a
    return -a if y < 0.0 else a


@nb.njit(cache=True, inline="always")
def _candidate_beams_exact(ex, ey, yaw, mid_angle, angle_inc, n):
    """Return the beams (k0, k1) whose lines may hold the cell at (ex, ey) cells from the sensor (libm's functions).

    Every beam when the cell is within 3 cells of the sensor, else the beams within asin(1.5 / d) of its
    bearing, plus one beam (``_raytrace_scan_fast``); k0 < 0 or k1 >= n wrap in a full-circle scan.
    """
    d = math.hypot(ex, ey)
    if d <= 3.0:
        return 0, n - 1
    two_pi = 2.0 * math.pi
    # bearing relative to the middle beam, in [-pi, pi)
    rel = math.atan2(ey, ex) - yaw - mid_angle
    rel -= two_pi * math.floor((rel + math.pi) / two_pi)
    half = math.asin(min(1.0, 1.5 / d)) / angle_inc + 1.0
    centre = rel / angle_inc + 0.5 * (n - 1)
    return int(math.floor(centre - half)), int(math.ceil(centre + half))


@nb.njit(cache=True, inline="always")
def _candidate_beams(ex, ey, yaw, mid_angle, angle_inc, n):
    """Return beams (k0, k1) that include every beam of ``_candidate_beams_exact``, without its libm calls.

    The bearing comes from ``_fast_atan2`` and the range is widened by its error bound; asin(x) is bounded
    by x / sqrt(1 - x²). Near the bearing's wrap at ±pi, where the two bearings could wrap apart, and near
    3 cells, the exact range is taken. Extra beams are only tested (``_on_line``), so the cleared cells are
    the same.
    """
    d2 = ex * ex + ey * ey
    if d2 <= 9.0 + 1e-6:
        return _candidate_beams_exact(ex, ey, yaw, mid_angle, angle_inc, n)
    two_pi = 2.0 * math.pi
    rel = _fast_atan2(ey, ex) - yaw - mid_angle
    turns = (rel + math.pi) / two_pi
    frac = turns - math.floor(turns)
    if frac < 1e-3 or frac > 1.0 - 1e-3:
        return _candidate_beams_exact(ex, ey, yaw, mid_angle, angle_inc, n)
    rel -= two_pi * math.floor(turns)
    half = (1.5 / math.sqrt(d2 - 2.25) + _ATAN_SLACK) / angle_inc + 1.0
    centre = rel / angle_inc + 0.5 * (n - 1)
    return int(math.floor(centre - half)), int(math.ceil(centre + half))


@nb.njit(cache=True, inline="always")
def _beam_clears(c, r, v, px, py, yaw, mid_angle, angle_inc, n, lines, x0, y0, keep_dist, cos_yaw, sin_yaw, cos_a,
                 sin_a):
    """Return whether cell (c, r) of value ``v`` is on a valid beam's line that clears it (``_raytrace_scan_fast``)."""
    ex = c + 0.5 - px
    ey = r + 0.5 - py
    k0, k1 = _candidate_beams(ex, ey, yaw, mid_angle, angle_inc, n)
    if abs(angle_inc * n - 2.0 * math.pi) > 1e-6:
        # not a full circle: the loop skips the candidates before the first and after the last beam, so they are
        # not visited (every candidate of a cell behind a 270° scan is one, and its modulo costs a division)
        k0 = max(k0, 0)
        k1 = min(k1, n - 1)
    for kk in range(k0, k1 + 1):
        k = kk
        if k < 0 or k >= n:
            # a full-circle scan wraps around
            k = kk % n
            if abs(angle_inc * n - 2.0 * math.pi) > 1e-6:
                continue
        if lines[k, 3] == 0:
            continue
        if _on_line(c, r, x0, y0, lines[k, 0], lines[k, 1], lines[k, 2]):
            if keep_dist >= 0.0 and v == 254:
                ux = cos_yaw * cos_a[k] - sin_yaw * sin_a[k]
                uy = sin_yaw * cos_a[k] + cos_yaw * sin_a[k]
                if abs(ex * uy - ey * ux) > keep_dist:
                    continue
            return True
    return False


@nb.njit(cache=True)
def _raytrace_scan_fast(grid, origin_x, origin_y, res, sx, sy, yaw, cos_yaw, sin_yaw, cos_a, sin_a, angle_min,
                        angle_inc, ranges, range_min, range_max, obstacle_range, raytrace_range, inf_is_invalid,
                        keep_dist, lines, scratch, log, marked, changed, hidden, h_off_r, h_off_c, use_hidden, occ,
                        fresh, listing):
    """Give exactly ``_raytrace_scan``'s grid, visiting only the occupied cells instead of every beam cell.

    A cell is cleared when it is on some valid beam's line (clearing only sets cells free and precedes all
    marking, so the order of beams does not matter). A cell on a beam's line lies within 1.21 cells of the
    beam (half a cell of Bresenham rounding, 0.71 for the cell centres at both ends), so only the beams
    within that angle of the cell's bearing are tested, each in O(1). ``changed`` grows only by cells
    whose final value differs from the value before the scan and, with ``use_hidden``, whose flag
    ``hidden[r + h_off_r, c + h_off_c]`` is 0 (cells under a static lethal cell: the master reads 254 there
    whatever this layer holds).
    A lethal cell that a return of this scan marks is not tested (it ends lethal either way); ``marked`` is a
    zero flat uint8 workspace of the grid's size, left zero.
    ``listing`` (int64, 4) gets (n_occ, lo, hi, n_fresh): ``occ[:n_occ]`` are the flat indices in [lo, hi) of
    the cells nonzero before the scan (``occ`` has the grid's size), ``fresh[:n_fresh]`` (``fresh`` has a
    cell per beam) those this scan set lethal, ascending; lo = hi = 0 when the listed cells are not a flat
    range (the sensor's reach spans part of the rows). Their union holds every nonzero cell in [lo, hi) after
    the scan (``_listed_cells``).
    """
    rows, cols = grid.shape
    n = ranges.size
    listing[:] = 0
    inside = sx >= origin_x and sy >= origin_y and sx < origin_x + cols * res and sy < origin_y + rows * res
    flat = grid.reshape(-1)
    count = 0
    # the cells this scan marks: a lethal one among them ends lethal whether a beam clears it or not
    marks = np.empty(n, dtype=np.int64)
    for i in range(n):
        idx = _marked_index(ranges[i], cos_a[i], sin_a[i], cos_yaw, sin_yaw, sx, sy, origin_x, origin_y, res, rows,
                            cols, range_min, range_max, obstacle_range, inf_is_invalid)
        marks[i] = idx
        if idx >= 0:
            marked[idx] = 1
    if inside:
        _beam_lines(origin_x, origin_y, res, rows, cols, sx, sy, cos_yaw, sin_yaw, cos_a, sin_a, ranges, range_min,
                    range_max, raytrace_range, inf_is_invalid, lines)
        x0 = int((sx - origin_x) / res)
        y0 = int((sy - origin_y) / res)
        px = (sx - origin_x) / res
        py = (sy - origin_y) / res
        reach = math.ceil(raytrace_range / res) + 2
        r_lo = max(0, y0 - reach)
        r_hi = min(rows, y0 + reach + 1)
        c_lo = max(0, x0 - reach)
        c_hi = min(cols, x0 + reach + 1)
        mid_angle = angle_min + 0.5 * (n - 1) * angle_inc
        # occupied cells are few: list them (``_occupied_cells``, in flat order) within reach of the sensor, one
        # range when the reach spans the rows; ``log`` then keeps the cleared ones (never ahead of the list)
        words = flat[:flat.size - flat.size % 8].view(np.uint64)
        m = 0
        if c_lo == 0 and c_hi == cols:
            m = _occupied_cells(flat, words, r_lo * cols, r_hi * cols, False, occ, 0)
            listing[0] = m
            listing[1] = r_lo * cols
            listing[2] = r_hi * cols
        else:
            for r in range(r_lo, r_hi):
                m = _occupied_cells(flat, words, r * cols + c_lo, r * cols + c_hi, False, occ, m)
        for j in range(m):
            idx = occ[j]
            v = flat[idx]
            if v == 254 and marked[idx] != 0:
                continue
            r = idx // cols
            if _beam_clears(idx - r * cols, r, v, px, py, yaw, mid_angle, angle_inc, n, lines, x0, y0, keep_dist,
                            cos_yaw, sin_yaw, cos_a, sin_a):
                scratch[idx] = v
                log[count] = idx
                count += 1
                flat[idx] = 0
    n_fresh = 0
    for i in range(n):
        idx = marks[i]
        if idx < 0:
            continue
        marked[idx] = 0
        y1 = idx // cols
        x1 = idx - y1 * cols
        if grid[y1, x1] != 254:
            grid[y1, x1] = 254
            fresh[n_fresh] = idx
            n_fresh += 1
            if scratch[idx] != 254 and not (use_hidden and hidden[y1 + h_off_r, x1 + h_off_c] != 0):
                _note(changed, idx, cols)
    for j in range(count):
        idx = log[j]
        r = idx // cols
        if flat[idx] != scratch[idx] and not (use_hidden and hidden[r + h_off_r, idx - r * cols + h_off_c] != 0):
            _note(changed, idx, cols)
        scratch[idx] = 0
    fresh[:n_fresh] = np.sort(fresh[:n_fresh])
    listing[3] = n_fresh


_NO_VERTICES = np.zeros((0, 2))  # no footprint to clear (``_sense_and_clear``)


@nb.njit(cache=True)
def _sense_and_clear(grid, origin_x, origin_y, res, sx, sy, yaw, cos_yaw, sin_yaw, cos_a, sin_a, angle_min, angle_inc,
                     ranges, range_min, range_max, obstacle_range, raytrace_range, inf_is_invalid, keep_dist, lines,
                     scratch, log, marked, changed, hidden, h_off_r, h_off_c, use_hidden, occ, fresh, listing, clear,
                     vertices, x, y, robot_yaw):
    """One obstacle-layer bounds pass: reset the change record, ``_raytrace_scan_fast``, then with ``clear``
    ``_clear_polygon`` of ``vertices`` at the robot pose (x, y, robot_yaw); return (``_hit_tiles``, their union).

    The union is (col0, row0, col1, row1) of the changed tiles' windows, (0, 0, 0, 0) when none changed.
    """
    _reset_tiles(changed)
    _raytrace_scan_fast(grid, origin_x, origin_y, res, sx, sy, yaw, cos_yaw, sin_yaw, cos_a, sin_a, angle_min,
                        angle_inc, ranges, range_min, range_max, obstacle_range, raytrace_range, inf_is_invalid,
                        keep_dist, lines, scratch, log, marked, changed, hidden, h_off_r, h_off_c, use_hidden, occ,
                        fresh, listing)
    if clear:
        _clear_polygon(grid, vertices, x, y, robot_yaw, origin_x, origin_y, res, changed)
    hit = _hit_tiles(changed)
    if hit.shape[0] == 0:
        return hit, 0, 0, 0, 0
    c0, r0, c1, r1 = _boxes_union(hit)
    return hit, c0, r0, c1, r1


@nb.njit(cache=True)
def _clear_polygon(grid, vertices, x, y, yaw, origin_x, origin_y, res, changed):
    """Set FREE the cells of a convex robot-frame polygon at pose (x, y, yaw); nothing if a vertex is off the grid."""
    rows, cols = grid.shape
    poly = transform_polygon(vertices, x, y, yaw)
    for i in range(poly.shape[0]):
        if poly[i, 0] < origin_x or poly[i, 1] < origin_y:
            return
        if int((poly[i, 0] - origin_x) / res) >= cols or int((poly[i, 1] - origin_y) / res) >= rows:
            return
    _fill_convex(grid, outline_cells(poly, origin_x, origin_y, res), 0, changed)


@nb.njit(cache=True)
def _fill_convex(grid, outline, value, changed):
    """Set ``value`` in the cells ``convex_fill_cells`` gives for an outline (off the grid skipped); grow ``changed``.

    Each column between the outline's leftmost and rightmost cell, from its lowest to its highest outline
    cell, is visited row by row and only cells of another value are written (most are already free).
    """
    rows, cols = grid.shape
    c_lo = outline[0, 0]
    c_hi = outline[0, 0]
    for k in range(outline.shape[0]):
        c_lo = min(c_lo, outline[k, 0])
        c_hi = max(c_hi, outline[k, 0])
    width = c_hi - c_lo + 1
    lo = np.full(width, np.iinfo(np.int64).max, dtype=np.int64)
    hi = np.full(width, np.iinfo(np.int64).min, dtype=np.int64)
    r_lo = np.iinfo(np.int64).max
    r_hi = np.iinfo(np.int64).min
    for k in range(outline.shape[0]):
        i = outline[k, 0] - c_lo
        r = outline[k, 1]
        lo[i] = min(lo[i], r)
        hi[i] = max(hi[i], r)
        r_lo = min(r_lo, r)
        r_hi = max(r_hi, r)
    # the grid's rows in order (a row's cells are contiguous); the cells off the grid skipped
    i0 = max(0, -c_lo)
    i1 = min(width, cols - c_lo)
    for r in range(max(r_lo, 0), min(r_hi + 1, rows)):
        grow = grid[r]
        if value == 0 and i1 > i0:
            # a vectorised look first: the cells under the robot are mostly free already
            span = grow[c_lo + i0:c_lo + i1]
            top = span[0]
            for j in range(span.size):
                top = max(top, span[j])
            if top == 0:
                continue
        for i in range(i0, i1):
            if lo[i] <= r and r <= hi[i]:
                c = c_lo + i
                if grow[c] != value:
                    _note(changed, r * cols + c, cols)
                    grow[c] = value


@nb.njit(cache=True)
def _clear_outside_square(grid, start_x, start_y, end_x, end_y, value, changed):
    """Set every cell not strictly inside the square (start, end) to ``value`` (CostmapLayer::clearArea)."""
    rows, cols = grid.shape
    for y in range(rows):
        for x in range(cols):
            if start_x < x < end_x and start_y < y < end_y:
                continue
            if grid[y, x] != value:
                _note(changed, y * cols + x, cols)
                grid[y, x] = value


@nb.njit(cache=True)
def _fill(row, value):
    """Set every cell of a 1-D view (an explicit loop: numba's slice assignment is not vectorised)."""
    for j in range(row.size):
        row[j] = value


@nb.njit(cache=True)
def _copy(dst, src):
    """Copy a 1-D view into another of the same size."""
    for j in range(dst.size):
        dst[j] = src[j]


def shift_grid(grid: np.ndarray, dcol: int, drow: int, fill: int) -> None:
    """Move contents in place so that new[r, c] = old[r + drow, c + dcol]; uncovered cells get ``fill``."""
    if not grid.flags.c_contiguous:
        raise ValueError("shift_grid needs a C-contiguous grid")
    _shift(grid, dcol, drow, fill)


@nb.njit(cache=True)
def _shift(grid, dcol, drow, fill):
    """``shift_grid`` of a C-contiguous grid in one compiled call: one flat move, then the uncovered cells refilled."""
    rows, cols = grid.shape
    if abs(dcol) >= cols or abs(drow) >= rows:
        grid.reshape(-1)[:] = fill
        return
    # one flat move shifts every row; the cells that wrapped across a row end are refilled
    k = drow * cols + dcol
    if k != 0:
        _move_flat(grid.reshape(-1), k)
    _fill_entered(grid, dcol, drow, fill)


@intrinsic
def _memmove_cells(typingctx, arr, dst, src, count):
    """memmove ``count`` cells of a C-contiguous 1-D array from index ``src`` to index ``dst`` (a compiled call)."""
    sig = types.void(arr, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        item = context.get_abi_sizeof(context.get_data_type(signature.args[0].dtype))
        dst_ptr = builder.gep(ary.data, [args[1]])
        src_ptr = builder.gep(ary.data, [args[2]])
        cgutils.raw_memmove(builder, dst_ptr, src_ptr, args[3], item)
        return context.get_dummy_value()

    return sig, codegen


@nb.njit(cache=True)
def _move_flat(flat, k):
    """Set new[i] = old[i + k] in place over a C-contiguous 1-D array, with one memmove (0 < |k| < size).

    A numpy (or numba) slice assignment copies an overlapping source to a fresh temporary of the whole size
    first; a memmove called through ctypes costs a few µs of Python per move.
    """
    n = flat.size
    if k > 0:
        _memmove_cells(flat, 0, k, n - k)
    else:
        _memmove_cells(flat, -k, 0, n + k)


@nb.njit(cache=True)
def _fill_entered(grid, dcol, drow, fill):
    """Set ``fill`` in the cells uncovered by a flat move of (dcol, drow) cells: the flat ends, the entered strips.

    One compiled call for what ``entered_strips`` lists (and the flat move's tail or head, which those
    strips hold but for the cells that wrapped across a row end).
    """
    rows, cols = grid.shape
    flat = grid.reshape(-1)
    n = flat.size
    k = drow * cols + dcol
    if k > 0:
        _fill(flat[n - k:], fill)
    elif k < 0:
        _fill(flat[:-k], fill)
    if drow > 0:
        _fill(flat[max(rows - drow, 0) * cols:], fill)
    elif drow < 0:
        _fill(flat[:min(-drow, rows) * cols], fill)
    if dcol > 0:
        for r in range(rows):
            _fill(grid[r, max(cols - dcol, 0):], fill)
    elif dcol < 0:
        for r in range(rows):
            _fill(grid[r, :min(-dcol, cols)], fill)


def entered_strips(shape: tuple[int, int], dcol: int, drow: int) -> list[CellBounds]:
    """Return the windows of the cells that entered a grid of ``shape`` moved by (dcol, drow) cells."""
    rows, cols = shape
    out = []
    if drow > 0:
        out.append(CellBounds(0, max(rows - drow, 0), cols, rows))
    elif drow < 0:
        out.append(CellBounds(0, 0, cols, min(-drow, rows)))
    if dcol > 0:
        out.append(CellBounds(max(cols - dcol, 0), 0, cols, rows))
    elif dcol < 0:
        out.append(CellBounds(0, 0, min(-dcol, cols), rows))
    return out


@nb.njit(cache=True)
def _copy_window(master, source, r0, r1, c0, c1, off_r, off_c, outside):
    """Overwrite master[r0:r1, c0:c1] with the source cells (master cell + offset), ``outside`` off the source."""
    srows, scols = source.shape
    ca = min(max(c0, -off_c), c1)
    cb = max(min(c1, scols - off_c), ca)
    for r in range(r0, r1):
        sr = r + off_r
        if sr < 0 or sr >= srows:
            _fill(master[r, c0:c1], outside)
            continue
        _fill(master[r, c0:ca], outside)
        _fill(master[r, cb:c1], outside)
        _copy(master[r, ca:cb], source[sr, ca + off_c:cb + off_c])


@nb.njit(cache=True)
def _combine_max(master, layer, r0, r1, c0, c1):
    """Combine a layer into the master by maximum; unknown layer cells are skipped, unknown master cells taken."""
    for r in range(r0, r1):
        # 1-D row slices let LLVM vectorise the loop
        mrow = master[r, c0:c1]
        lrow = layer[r, c0:c1]
        for c in range(mrow.size):
            v = lrow[c]
            m = mrow[c]
            mrow[c] = m if v == 255 else (v if m == 255 else max(m, v))


@nb.njit(cache=True, inline="always")
def _stamp_run(out, r, ca, cb, wr0, wr1, wc0, wc1, kernel, radius, half):
    """Max into out[W] the union of the stamps of the sources in row r, columns ca..cb.

    The nearest source of column j is column clamp(j, ca, cb) and kernel rows fall with the column
    distance, so the run needs one pass per kernel row: left tail, constant middle, right tail, each
    limited to the row's nonzero half-width ``half``.
    """
    i0 = max(r - radius, wr0)
    i1 = min(r + radius + 1, wr1)
    for i in range(i0, i1):
        k = i - r + radius
        hw = half[k]
        if hw < 0:
            continue
        krow = kernel[k]
        # row slices of both arrays, so that LLVM vectorises the maxima
        j0 = max(ca - hw, wc0)
        j1 = min(ca, wc1)
        if j1 > j0:
            dst = out[i, j0:j1]
            src = krow[radius + j0 - ca:radius + j1 - ca]
            for j in range(dst.size):
                dst[j] = max(dst[j], src[j])
        centre = krow[radius]
        m0 = max(ca, wc0)
        m1 = min(cb + 1, wc1)
        if m1 > m0:
            mid = out[i, m0:m1]
            for j in range(mid.size):
                mid[j] = max(mid[j], centre)
        j0 = max(cb + 1, wc0)
        j1 = min(cb + hw + 1, wc1)
        if j1 > j0:
            dst = out[i, j0:j1]
            src = krow[radius + j0 - cb:radius + j1 - cb]
            for j in range(dst.size):
                dst[j] = max(dst[j], src[j])


# a chain of binary stamps is at most this many source rows long (its cost grows with the square of its length)
_CHAIN_ROWS = 48


@nb.njit(cache=True)
def _stamp_chains(out, runs, n, wr0, wr1, wc0, wc1, centre, radius, half):
    """Max into out[W] the binary stamps (``_kernel_is_binary``) of the source runs ``runs[:n]`` (row, ca, cb).

    The runs come in row order, each row's left to right. A run's stamp covers columns ca - half[k] ..
    cb + half[k] of kernel row k with 253 and the run itself with ``centre``. Runs of consecutive rows whose
    columns touch (8-connected) are chained, at most ``_CHAIN_ROWS`` rows: on any window row the spans of a
    chain's runs overlap (every half width is >= 0), so their union is one span from the least left end to
    the greatest right end, written once instead of once per run. A vertical wall of h rows costs h + 2R
    spans instead of h·(2R + 1). Every half width must be >= 0.
    """
    nxt = np.full(n, -1, dtype=np.int64)
    head = np.ones(n, dtype=np.bool_)
    length = np.ones(n, dtype=np.int64)
    # link each run to an unlinked run of the row above that touches it (runs of a row are sorted and disjoint)
    p0 = 0
    p1 = 0
    q = 0
    while q < n:
        r = runs[q, 0]
        q1 = q
        while q1 < n and runs[q1, 0] == r:
            q1 += 1
        if p1 > p0 and runs[p0, 0] == r - 1:
            ptr = p0
            for j in range(q, q1):
                a = runs[j, 1]
                b = runs[j, 2]
                while ptr < p1 and runs[ptr, 2] < a - 1:
                    ptr += 1
                p = ptr
                while p < p1 and runs[p, 1] <= b + 1:
                    if nxt[p] < 0 and length[p] < _CHAIN_ROWS:
                        nxt[p] = j
                        head[j] = False
                        length[j] = length[p] + 1
                        break
                    p += 1
        p0 = q
        p1 = q1
        q = q1
    ca = np.empty(_CHAIN_ROWS, dtype=np.int64)
    cb = np.empty(_CHAIN_ROWS, dtype=np.int64)
    for h in range(n):
        if not head[h]:
            continue
        g_n = 0
        j = h
        while j >= 0:
            ca[g_n] = runs[j, 1]
            cb[g_n] = runs[j, 2]
            g_n += 1
            j = nxt[j]
        ra = runs[h, 0]
        for i in range(max(ra - radius, wr0), min(ra + g_n + radius, wr1)):
            # the chain's rows within the stamp's reach of window row i: g with |ra + g - i| <= radius
            lo = ca[max(0, i - radius - ra)]
            hi = lo
            for g in range(max(0, i - radius - ra), min(g_n, i + radius - ra + 1)):
                hw = half[i - ra - g + radius]
                lo = min(lo, ca[g] - hw)
                hi = max(hi, cb[g] + hw)
            j0 = max(lo, wc0)
            j1 = min(hi + 1, wc1)
            if j1 > j0:
                dst = out[i, j0:j1]
                for jj in range(dst.size):
                    dst[jj] = max(dst[jj], np.uint8(253))
        for g in range(g_n):
            r = ra + g
            if wr0 <= r < wr1:
                m0 = max(ca[g], wc0)
                m1 = min(cb[g] + 1, wc1)
                if m1 > m0:
                    mid = out[r, m0:m1]
                    for jj in range(mid.size):
                        mid[jj] = max(mid[jj], centre)


@nb.njit(cache=True)
def _kernel_is_binary(kernel, radius, half):
    """Return whether every nonzero stamp entry but the centre is 253 and each row's are one span around the centre.

    So it is when the inflation radius does not exceed the inscribed radius: the inflation is then a
    dilation by a disk, and ``_stamp_chains`` stamps it.
    """
    for k in range(kernel.shape[0]):
        hw = half[k]
        for d in range(-radius, radius + 1):
            v = kernel[k, radius + d]
            if k == radius and d == 0:
                continue
            if abs(d) <= hw:
                if v != 253:
                    return False
            elif v != 0:
                return False
    return True


@nb.njit(cache=True)
def _kernel_half_widths(kernel, radius):
    """Return, per kernel row, the largest column offset with a nonzero entry (-1: the row is all zero)."""
    half = np.full(kernel.shape[0], -1, dtype=np.int64)
    for k in range(kernel.shape[0]):
        for d in range(radius, -1, -1):
            if kernel[k, radius + d] != 0 or kernel[k, radius - d] != 0:
                half[k] = d
                break
    return half


@nb.njit(cache=True)
def _stamp_sources(master, sr0, sr1, sc0, sc1, wr0, wr1, wc0, wc1, kernel, radius, static_lethal, l_off_r, l_off_c,
                   use_static, out):
    """Max the kernel into out[W] around each lethal master cell of S that borders a non-lethal cell.

    S is [sr0, sr1) × [sc0, sc1), W is [wr0, wr1) × [wc0, wc1); with ``use_static`` cells whose flag
    ``static_lethal[r + l_off_r, c + l_off_c]`` is 1 are skipped, their inflation being precomputed. Sources are taken
    as horizontal runs (walls along rows cost one stamp per run, not per cell).
    """
    half = _kernel_half_widths(kernel, radius)
    _stamp_sources_shaped(master, sr0, sr1, sc0, sc1, wr0, wr1, wc0, wc1, kernel, radius, half,
                          _kernel_is_binary(kernel, radius, half), static_lethal, l_off_r, l_off_c, use_static,
                          _NO_CELLS, -1, _NO_CELLS, out)


# source runs are stamped in batches of this many (a batch's chains end with it: any split is exact)
_RUN_BATCH = 512


@nb.njit(cache=True)
def _stamp_sources_shaped(master, sr0, sr1, sc0, sc1, wr0, wr1, wc0, wc1, kernel, radius, half, binary,
                          static_lethal, l_off_r, l_off_c, use_static, cells, n_cells, starts, out):
    """``_stamp_sources`` given the stamp's row half widths and binary flag (``_kernel_half_widths``, ...).

    With ``n_cells`` >= 0 the lethal cells of S that are not static (with ``use_static``) are among the flat
    indices ``cells[:n_cells]`` (ascending, ``_lethal_cells``; it may list more cells, outside S or static), row
    r's being ``cells[starts[r]:starts[r + 1]]`` (``_row_starts``), so that S is not scanned; with ``n_cells`` < 0
    the master rows of S are scanned for them. A binary stamp whose rows all have cells is stamped by chains of
    runs (``_stamp_chains``), any other run by run (``_stamp_run``).
    """
    chains = binary and half.min() >= 0
    runs = np.empty((_RUN_BATCH, 3), dtype=np.int64)
    n = 0
    cols = master.shape[1]
    if n_cells >= 0:
        for r in range(sr0, sr1):
            start = -1
            prev = -2
            for k in range(starts[r], starts[r + 1]):
                c = cells[k] - r * cols
                if c < sc0:
                    continue
                if c >= sc1:
                    break
                # the static flag last: its mask is large and read here a cell at a time
                if not _is_source(master, r, c) or (use_static and static_lethal[r + l_off_r, c + l_off_c] != 0):
                    continue
                if start >= 0 and c == prev + 1:
                    prev = c
                    continue
                if start >= 0:
                    n = _add_run(out, runs, n, r, start, prev, wr0, wr1, wc0, wc1, kernel, radius, half, chains)
                start = c
                prev = c
            if start >= 0:
                n = _add_run(out, runs, n, r, start, prev, wr0, wr1, wc0, wc1, kernel, radius, half, chains)
        _stamp_runs(out, runs, n, wr0, wr1, wc0, wc1, kernel, radius, half, chains)
        return
    flags = np.empty(max(sc1 - sc0, 0), dtype=np.uint8)
    for r in range(sr0, sr1):
        mrow = master[r, sc0:sc1]
        # a vectorised maximum first: most rows of a window hold no source at all
        top = np.uint8(0)
        if use_static:
            # branch-free (the flags are 0 or 1): a select here mispredicts along walls and does not vectorise
            srow = static_lethal[r + l_off_r, sc0 + l_off_c:sc1 + l_off_c]
            for j in range(mrow.size):
                top = max(top, np.uint8(mrow[j] & ~(srow[j] * np.uint8(255))))
        else:
            for j in range(mrow.size):
                top = max(top, mrow[j])
        if top < 254:
            continue
        _source_flags(master, r, sc0, sc1, static_lethal, l_off_r, l_off_c, use_static, flags)
        start = -1
        for j in range(flags.size + 1):
            if j < flags.size and flags[j] != 0:
                if start < 0:
                    start = sc0 + j
            elif start >= 0:
                n = _add_run(out, runs, n, r, start, sc0 + j - 1, wr0, wr1, wc0, wc1, kernel, radius, half, chains)
                start = -1
    _stamp_runs(out, runs, n, wr0, wr1, wc0, wc1, kernel, radius, half, chains)


@nb.njit(cache=True, inline="always")
def _add_run(out, runs, n, r, ca, cb, wr0, wr1, wc0, wc1, kernel, radius, half, chains):
    """Append the source run (r, ca, cb) to the batch ``runs[:n]``, stamping a full batch first; return the new n."""
    if n == _RUN_BATCH:
        _stamp_runs(out, runs, n, wr0, wr1, wc0, wc1, kernel, radius, half, chains)
        n = 0
    runs[n, 0] = r
    runs[n, 1] = ca
    runs[n, 2] = cb
    return n + 1


@nb.njit(cache=True)
def _stamp_runs(out, runs, n, wr0, wr1, wc0, wc1, kernel, radius, half, chains):
    """Max into out[W] the stamps of the source runs ``runs[:n]`` (row, ca, cb): by chains or run by run."""
    if chains:
        _stamp_chains(out, runs, n, wr0, wr1, wc0, wc1, kernel[radius, radius], radius, half)
        return
    for q in range(n):
        _stamp_run(out, runs[q, 0], runs[q, 1], runs[q, 2], wr0, wr1, wc0, wc1, kernel, radius, half)


@nb.njit(cache=True, inline="always")
def _is_source(master, r, c):
    """Return whether master cell (r, c) is lethal with a non-lethal 4-neighbour (off the grid: lethal).

    ``_source_flags``'s test of one cell (without the static flag).
    """
    rows, cols = master.shape
    lethal = np.uint8(254)
    if master[r, c] != lethal:
        return False
    return ((r > 0 and master[r - 1, c] != lethal) or (r + 1 < rows and master[r + 1, c] != lethal)
            or (c > 0 and master[r, c - 1] != lethal) or (c + 1 < cols and master[r, c + 1] != lethal))


@nb.njit(cache=True)
def _lethal_cells(grid, lo, hi, out):
    """Write into ``out`` the flat indices in [lo, hi), ascending, of the lethal cells of ``grid``; return how many."""
    flat = grid.reshape(-1)
    return _occupied_cells(flat, flat[:flat.size - flat.size % 8].view(np.uint64), lo, hi, True, out, 0)


@nb.njit(cache=True)
def _occupied_cells(flat, words, lo, hi, lethal_only, out, n):
    """Write from ``out[n]`` on the flat indices in [lo, hi), ascending, of the nonzero (``lethal_only``: lethal)
    cells of a grid read flat; return the new count.

    ``words`` is ``flat``'s whole 8-byte words. An obstacle grid's occupied cells are few: it is read 64 bytes
    at a time and a block of zeros skipped, then a word at a time (its nonzero bytes found by their trailing
    zero bits), the last bytes one by one.
    """
    w = lo // 8
    w_hi = min(hi // 8, words.size)
    while w < w_hi:
        if w + 8 <= w_hi:
            ws = words[w:w + 8]
            if ws[0] | ws[1] | ws[2] | ws[3] | ws[4] | ws[5] | ws[6] | ws[7] == 0:
                w += 8
                continue
            k = 8
        else:
            k = 1
        for j in range(w, w + k):
            x = words[j]
            if not _LITTLE_ENDIAN:
                if x == 0:
                    continue
                for i in range(max(8 * j, lo), 8 * j + 8):
                    v = flat[i]
                    if v == 254 if lethal_only else v != 0:
                        out[n] = i
                        n += 1
                continue
            # the word's nonzero bytes, lowest first (little-endian: byte t is cell 8j + t), and nothing else
            while x != 0:
                t = np.int64(trailing_zeros(x)) >> 3
                x &= ~(np.uint64(255) << np.uint64(8 * t))
                i = 8 * j + t
                if i >= lo and (not lethal_only or flat[i] == 254):
                    out[n] = i
                    n += 1
        w += k
    for i in range(max(lo, 8 * w), hi):
        v = flat[i]
        if v == 254 if lethal_only else v != 0:
            out[n] = i
            n += 1
    return n


@nb.njit(cache=True, inline="always")
def _source_flags(master, r, sc0, sc1, static_lethal, l_off_r, l_off_c, use_static, flags):
    """Set flags[j] = 1 where master[r, sc0 + j] is a source of ``_stamp_sources``, else 0.

    A source is lethal, not static (with ``use_static``) and has a non-lethal 4-neighbour in the grid (a
    cell surrounded by lethal cells is never the nearest obstacle of a free cell); a neighbour off the
    grid counts as lethal. Branch-free over the row's interior, so that it vectorises.
    """
    rows, cols = master.shape
    mrow = master[r]
    up = master[r - 1 if r > 0 else r]  # off the grid: the cell itself, lethal wherever it matters
    dn = master[r + 1 if r + 1 < rows else r]
    lethal = np.uint8(254)
    # the interior columns have both row neighbours in the grid
    j_lo = 1 if sc0 == 0 else 0
    j_hi = flags.size - 1 if sc1 == cols else flags.size
    # row slices indexed from 0, so that no index can wrap and LLVM vectorises the loop
    a = sc0 + j_lo
    b = sc0 + j_hi
    m = mrow[a:b]
    u = up[a:b]
    d = dn[a:b]
    left = mrow[a - 1:b - 1]
    right = mrow[a + 1:b + 1]
    out = flags[j_lo:j_hi]
    if use_static:
        srow = static_lethal[r + l_off_r, a + l_off_c:b + l_off_c]
        for j in range(out.size):
            out[j] = (np.uint8(m[j] == lethal) & np.uint8(srow[j] == 0)
                      & (np.uint8(u[j] != lethal) | np.uint8(d[j] != lethal) | np.uint8(left[j] != lethal)
                         | np.uint8(right[j] != lethal)))
    else:
        for j in range(out.size):
            out[j] = (np.uint8(m[j] == lethal)
                      & (np.uint8(u[j] != lethal) | np.uint8(d[j] != lethal) | np.uint8(left[j] != lethal)
                         | np.uint8(right[j] != lethal)))
    for j in (0, flags.size - 1):
        if j_lo <= j < j_hi or j < 0:
            continue
        c = sc0 + j
        flags[j] = (mrow[c] == lethal and not (use_static and static_lethal[r + l_off_r, c + l_off_c] != 0)
                    and ((up[c] != lethal) or (dn[c] != lethal) or (c > 0 and mrow[c - 1] != lethal)
                         or (c + 1 < cols and mrow[c + 1] != lethal)))


@nb.njit(cache=True)
def _inflate_window(master, r0, r1, c0, c1, kernel, radius, half, binary, static_raw, off_r, off_c, static_lethal,
                    l_off_r, l_off_c, use_static, inflate_unknown, scratch, cells, n_cells, starts):
    """Inflate master[r0:r1, c0:c1] from the lethal cells within ``radius`` cells of that window.

    ``static_raw`` is the precomputed inflation of the static cells in map cells (master cell + (off_r,
    off_c); 0 off the map), ``static_lethal`` their mask (master cell + (l_off_r, l_off_c)), both used when
    ``use_static``; ``half`` and ``binary`` describe the stamp (``_kernel_half_widths``, ``_kernel_is_binary``);
    ``cells[:n_cells]`` lists the lethal non-static cells (``starts``: each row's first), or ``n_cells`` < 0
    (``_stamp_sources_shaped``).
    """
    rows, cols = master.shape
    if use_static:
        _copy_window(scratch, static_raw, r0, r1, c0, c1, off_r, off_c, 0)
    else:
        for r in range(r0, r1):
            _fill(scratch[r, c0:c1], 0)
    _stamp_sources_shaped(master, max(r0 - radius, 0), min(r1 + radius, rows), max(c0 - radius, 0),
                          min(c1 + radius, cols), r0, r1, c0, c1, kernel, radius, half, binary, static_lethal,
                          l_off_r, l_off_c, use_static, cells, n_cells, starts, scratch)
    unknown_floor = 1 if inflate_unknown else 253
    for r in range(r0, r1):
        mrow = master[r, c0:c1]
        srow = scratch[r, c0:c1]
        for c in range(mrow.size):
            k = srow[c]
            m = mrow[c]
            mrow[c] = (k if k >= unknown_floor else m) if m == 255 else max(m, k)
