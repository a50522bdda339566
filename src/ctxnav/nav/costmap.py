"""Costmaps with costmap_2d semantics: a master grid of 0..255 costs fed by layers.

Layers follow Nav2's two-phase contract: every layer first grows the window of cells that must be
recomputed (``update_bounds``), then writes its costs into the master grid inside that window
(``update_costs``). ``LocalCostmap`` is the rolling window the local planners read; ``GlobalCostmap``
covers the whole static map and recomputes only the window the last scan touched; it can also take scans
(``sense``) and recompute their windows together when the planner reads it (``refresh``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol, TypeVar, runtime_checkable

import numba as nb
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ctxnav.nav.errors import ConfigError
from ctxnav.sim.lidar import Scan
from ctxnav.validation import first_error
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import UNKNOWN, OccupancyMap

FREE_SPACE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255
# the former default footprint (0.40 x 0.55 m, centred) until callers pass the robot description's polygon
_FORMER_DEFAULT_FOOTPRINT = Footprint.rectangle(0.40, 0.55)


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
        """Follow the moved window; the whole window is copied again at the next update."""
        self._offset = (self._offset[0] + dcol, self._offset[1] + drow)
        self._needs_full = True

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


class ObstacleLayer:
    """Lidar obstacles (costmap_2d ``ObstacleLayer``): clear along every beam, then mark the returns.

    Each beam clears the cells on its Bresenham line from the sensor cell to the return cell (both
    included), or to ``raytrace_range_m`` for +inf beams and longer returns; then every finite return
    closer than ``obstacle_range_m`` marks its cell LETHAL. NaN, −inf and returns below ``range_min``
    are ignored; returns beyond ``range_max`` count as no return. The sensor sits at the robot centre.
    Deliberate difference: ROS scales the clearing length in whole cells along the major axis; here the
    end point is placed at ``raytrace_range_m`` in metres first (at most one cell apart).
    """

    def __init__(self, *, obstacle_range_m: float = 2.5, raytrace_range_m: float = 3.0,
                 track_unknown_space: bool = False, name: str = "obstacle") -> None:
        """Store the ranges; the grid is allocated by ``match_size``."""
        self.name = name
        self.obstacle_range_m = float(obstacle_range_m)
        self.raytrace_range_m = float(raytrace_range_m)
        self.track_unknown_space = track_unknown_space
        self.default_value = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.grid = np.zeros((0, 0), dtype=np.uint8)
        self._shift_scratch = self.grid
        self._master: Costmap2D | None = None
        self._trig_key: tuple[int, float, float] | None = None
        self._cos = np.zeros(0)
        self._sin = np.zeros(0)
        self._touched = np.zeros(4, dtype=np.int64)

    def match_size(self, master: Costmap2D) -> None:
        """Allocate an empty grid of the master's size."""
        self._master = master
        self.grid = np.full(master.costs.shape, self.default_value, dtype=np.uint8)
        self._shift_scratch = np.empty_like(self.grid)

    def update_origin(self, master: Costmap2D, dcol: int, drow: int) -> None:
        """Shift the sensed cells so that they stay at their world positions; new cells start empty."""
        _shift_grid(self.grid, dcol, drow, self.default_value, self._shift_scratch)

    def mark_and_clear(self, scan: Scan, x: float, y: float, yaw: float) -> CellBounds:
        """Raytrace and mark one scan taken from the sensor pose (x, y, yaw); return the touched cells."""
        master = self._master
        if master is None:
            raise ConfigError(f"{self.name}: layer used before match_size")
        ranges = scan.ranges
        key = (ranges.size, scan.angle_min_rad, scan.angle_increment_rad)
        if key != self._trig_key:
            angles = scan.angles()
            self._cos, self._sin, self._trig_key = np.cos(angles), np.sin(angles), key
        out = self._touched
        _raytrace_scan(self.grid, master.origin_x, master.origin_y, master.resolution, x, y, math.cos(yaw),
                       math.sin(yaw), self._cos, self._sin, ranges, scan.range_min_m, scan.range_max_m,
                       self.obstacle_range_m, self.raytrace_range_m, out)
        return CellBounds(*out.tolist())

    def update_bounds(self, robot: Pose, scan: Scan | None, bounds: CellBounds) -> CellBounds:
        """Sense the scan from its lidar pose (the robot pose when the scan has none); grow ``bounds``."""
        if scan is None:
            return bounds
        sensor = scan.origin or robot
        return bounds.union(self.mark_and_clear(scan, sensor.x, sensor.y, sensor.yaw))

    def update_costs(self, master: Costmap2D, bounds: CellBounds) -> None:
        """Combine the sensed cells into the master by maximum (unknown cells never overwrite)."""
        _combine_max(master.costs, self.grid, bounds.row0, bounds.row1, bounds.col0, bounds.col1)

    def reset(self) -> None:
        """Forget every sensed cell (the recovery behaviour "clear costmaps")."""
        self.grid.fill(self.default_value)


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
        self.kernel = np.zeros((1, 1), dtype=np.uint8)
        self.cell_radius = 0
        self._scratch = np.zeros((0, 0), dtype=np.uint8)
        self._static: StaticLayer | None = None
        self._static_raw = np.zeros((1, 1), dtype=np.uint8)  # map cells
        self._static_lethal = np.zeros((1, 1), dtype=np.uint8)  # map cells
        self._lethal_win = np.zeros((1, 1), dtype=np.uint8)  # the mask, master-aligned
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
                       self._lethal_win, False, raw)
        self._static_raw = raw

    def match_size(self, master: Costmap2D) -> None:
        """Build the stamp for the master's resolution and locate the master on the static grid."""
        self.kernel = inflation_kernel(master.resolution, self.inflation_radius_m, self.inscribed_radius_m,
                                       self.cost_scaling_factor)
        self.cell_radius = self.kernel.shape[0] // 2
        self._scratch = np.zeros(master.costs.shape, dtype=np.uint8)
        if self._static is not None:
            s = self._static
            self._offset = _grid_offset(master, s.origin_x, s.origin_y, s.resolution, self.name)
            self._lethal_win = np.zeros(master.costs.shape, dtype=np.uint8)
            self._refresh_static_window()

    def update_origin(self, master: Costmap2D, dcol: int, drow: int) -> None:
        """Follow the moved window."""
        self._offset = (self._offset[0] + dcol, self._offset[1] + drow)
        if self._static is not None:
            self._refresh_static_window()

    def _refresh_static_window(self) -> None:
        """Copy the static lethal mask under the master window (the static inflation is read in place)."""
        rows, cols = self._lethal_win.shape
        dcol, drow = self._offset
        _copy_window(self._lethal_win, self._static_lethal, 0, rows, 0, cols, drow, dcol, 0)

    def update_bounds(self, robot: Pose, scan: Scan | None, bounds: CellBounds) -> CellBounds:
        """Grow ``bounds`` by the inflation radius: costs change that far from any changed cell."""
        return bounds.expanded(self.cell_radius)

    def update_costs(self, master: Costmap2D, bounds: CellBounds) -> None:
        """Inflate the master inside ``bounds`` from the lethal cells within one radius of it."""
        _inflate_window(master.costs, bounds.row0, bounds.row1, bounds.col0, bounds.col1, self.kernel,
                        self.cell_radius, self._static_raw, self._offset[1], self._offset[0], self._lethal_win,
                        self._static is not None,
                        self.inflate_unknown, self._scratch)

    def reset(self) -> None:
        """Nothing sensed to forget."""


class LayeredCostmap:
    """A master costmap and its ordered layers (after costmap_2d's ``LayeredCostmap``)."""

    def __init__(self, master: Costmap2D, layers: Sequence[Layer], *, track_unknown_space: bool = False) -> None:
        """Bind the layers to the master grid; the first ``update`` recomputes every cell."""
        self.master = master
        self.layers = tuple(layers)
        self.default_value = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.last_bounds = NO_BOUNDS
        for layer in self.layers:
            layer.match_size(master)
        self._full_pending = True
        self._pending = NO_BOUNDS

    def request_full_update(self) -> None:
        """Recompute every cell at the next update."""
        self._full_pending = True

    def move_origin(self, origin_x: float, origin_y: float, dcol: int, drow: int) -> None:
        """Move the master origin by (dcol, drow) cells to (origin_x, origin_y) and tell the layers."""
        self.master.origin_x = origin_x
        self.master.origin_y = origin_y
        for layer in self.layers:
            layer.update_origin(self.master, dcol, drow)
        self._full_pending = True
        # a window sensed before the move is in the old cell coordinates: recompute everything instead
        self._pending = CellBounds.full(self.master)

    def update_bounds(self, robot: Pose, scan: Scan | None) -> CellBounds:
        """Run the bounds pass (the layers take the scan) and add its window to the pending one; return it."""
        master = self.master
        bounds = CellBounds.full(master) if self._full_pending else NO_BOUNDS
        self._full_pending = False
        for layer in self.layers:
            bounds = layer.update_bounds(robot, scan, bounds)
        self._pending = self._pending.union(bounds.clipped(master.size_x, master.size_y))
        return self._pending

    def update_costs(self) -> CellBounds:
        """Run the costs pass over the pending window; return the recomputed window.

        Every master cell is a function of the layers within the inflation radius (the inflation is exact),
        so one costs pass over the union of several bounds passes gives the costs that one costs pass after
        each of them would.
        """
        master = self.master
        bounds = self._pending
        self._pending = NO_BOUNDS
        if not bounds.empty:
            master.costs[bounds.row0:bounds.row1, bounds.col0:bounds.col1] = self.default_value
            for layer in self.layers:
                layer.update_costs(master, bounds)
        self.last_bounds = bounds
        return bounds

    def update(self, robot: Pose, scan: Scan | None) -> CellBounds:
        """Run the bounds pass then the costs pass; return the recomputed window."""
        self.update_bounds(robot, scan)
        return self.update_costs()


class LocalCostmapConfig(BaseModel):
    """Rolling-window local costmap settings (SPEC §2: 5 × 5 m, inflation 0.2 m, 0.05 m cells)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    width_m: float = Field(5.0, gt=0.0)
    height_m: float = Field(5.0, gt=0.0)
    resolution: float = Field(0.05, gt=0.0, description="cell side, metres")
    inflation_radius_m: float = Field(0.2, ge=0.0)
    cost_scaling_factor: float = Field(10.0, ge=0.0)
    obstacle_range_m: float = Field(2.5, ge=0.0)
    raytrace_range_m: float = Field(3.0, ge=0.0)
    track_unknown_space: bool = False
    use_static_layer: bool = False
    use_obstacle_layer: bool = True
    use_inflation_layer: bool = True


class GlobalCostmapConfig(BaseModel):
    """Global costmap settings: the whole static map, lidar obstacles, inflation 0.4 m (SPEC §2)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    inflation_radius_m: float = Field(0.4, ge=0.0)
    cost_scaling_factor: float = Field(10.0, ge=0.0)
    obstacle_range_m: float = Field(2.5, ge=0.0)
    raytrace_range_m: float = Field(3.0, ge=0.0)
    track_unknown_space: bool = False
    use_obstacle_layer: bool = True


_ConfigT = TypeVar("_ConfigT", LocalCostmapConfig, GlobalCostmapConfig)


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

    def __init__(self, config: LocalCostmapConfig | None = None, *, footprint: Footprint | None = None,
                 static_map: OccupancyMap | None = None, grid_origin: tuple[float, float] = (0.0, 0.0),
                 size_m: float | None = None, resolution: float | None = None,
                 inflation_radius: float | None = None) -> None:
        """Build the layers.

        Args:
            config: window size, resolution, layers and ranges.
            size_m, resolution, inflation_radius: shortcuts overriding the config's square window side
                (metres), cell side (metres) and inflation radius (metres).
            footprint: robot footprint; its inscribed radius sets the 253 band (default SPEC footprint).
            static_map: the map of the static layer (needed when ``use_static_layer``); its origin then
                anchors the cell grid.
            grid_origin: anchor of the cell grid when there is no static map (world metres).

        Raises:
            ConfigError: the static layer is asked for without a map, or the sizes do not fit.
        """
        cfg = _with_overrides(config or LocalCostmapConfig(), width_m=size_m, height_m=size_m,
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
        footprint = footprint or _FORMER_DEFAULT_FOOTPRINT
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
            self.obstacle_layer = ObstacleLayer(obstacle_range_m=cfg.obstacle_range_m,
                                                raytrace_range_m=cfg.raytrace_range_m,
                                                track_unknown_space=cfg.track_unknown_space)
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
        """Forget every sensed obstacle (recovery "clear costmaps") and recompute the window now."""
        for layer in self._layered.layers:
            if isinstance(layer, ObstacleLayer):
                layer.reset()
        self._layered.request_full_update()
        self._layered.update(self._last_pose or Pose(0.0, 0.0, 0.0), None)


class GlobalCostmap:
    """The whole static map plus lidar obstacles, inflated; each update recomputes only the scan's window.

    ``costmap`` is the master grid, updated in place.
    """

    def __init__(self, static_map: OccupancyMap, config: GlobalCostmapConfig | None = None, *,
                 footprint: Footprint | None = None, inflation_radius: float | None = None) -> None:
        """Build and fully compute the costmap of a static map.

        Args:
            static_map: the map (axis-aligned: origin yaw 0).
            config: inflation, ranges, unknown-space handling.
            footprint: robot footprint; its inscribed radius sets the 253 band (default SPEC footprint).
            inflation_radius: shortcut overriding the config's inflation radius (metres).

        Raises:
            ConfigError: the map is rotated.
        """
        cfg = _with_overrides(config or GlobalCostmapConfig(), inflation_radius_m=inflation_radius)
        self.config = cfg
        footprint = footprint or _FORMER_DEFAULT_FOOTPRINT
        # both layers track unknown space alike, or the obstacle layer's free default would erase the map's
        # unknown cells (the ROS navigation tuning guide gives the same advice)
        static = StaticLayer(static_map, track_unknown_space=cfg.track_unknown_space)
        master = Costmap2D(np.zeros(static.costs.shape, dtype=np.uint8), static.resolution, static.origin_x,
                           static.origin_y)
        layers: list[Layer] = [static]
        self.obstacle_layer: ObstacleLayer | None = None
        if cfg.use_obstacle_layer:
            self.obstacle_layer = ObstacleLayer(obstacle_range_m=cfg.obstacle_range_m,
                                                raytrace_range_m=cfg.raytrace_range_m,
                                                track_unknown_space=cfg.track_unknown_space)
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


# a lethal cell survives a clearing beam that passes farther than this from its centre (in cells)
GRAZE_KEEP_CELLS = 0.35


@nb.njit(cache=True)
def _clear_line(flat, rows, cols, x0, y0, x1, y1, px, py, ux, uy, keep_dist):
    """Set FREE the Bresenham cells from (x0, y0) (inside the grid) to (x1, y1), stopping at the grid edge.

    The cells are costmap_2d's (minor offset after i major steps = (major//2 + i·minor) // major), found
    with exact fixed-point arithmetic instead of the error-term branch, which keeps the loop free of
    data-dependent branches.

    Deliberate difference from costmap_2d: a LETHAL cell is cleared only when the beam itself (from the
    sensor at (px, py) in cell units along the unit direction (ux, uy)) passes within ``keep_dist`` cells of
    the cell centre. A Bresenham line also visits cells the beam only grazes; ROS clears those, which
    erases the corners of obstacles seen earlier (robots then drive into them). Beams through a cell's core
    still clear it, so obstacles that moved away are still removed.
    """
    dx = x1 - x0
    dy = y1 - y0
    adx = abs(dx)
    ady = abs(dy)
    sx = 1 if dx >= 0 else -1
    sy = 1 if dy >= 0 else -1
    if adx >= ady:
        major, minor = adx, ady
        major_room = cols - 1 - x0 if sx > 0 else x0
        minor_room = rows - 1 - y0 if sy > 0 else y0
        major_step, minor_step = sx, sy * cols
    else:
        major, minor = ady, adx
        major_room = rows - 1 - y0 if sy > 0 else y0
        minor_room = cols - 1 - x0 if sx > 0 else x0
        major_step, minor_step = sy * cols, sx
    start = y0 * cols + x0
    if major == 0:
        flat[start] = 0
        return
    half = major // 2
    n = min(major, major_room)
    slope = 0
    if minor > 0:
        n = min(n, ((minor_room + 1) * major - half - 1) // minor)
        # rounded up, so that floor((frac + i·slope) / 2^32) equals the exact integer quotient
        slope = ((minor << 32) + major - 1) // major
    frac = ((half << 32) + major - 1) // major
    for i in range(n + 1):
        idx = start + i * major_step + ((frac + i * slope) >> 32) * minor_step
        if flat[idx] == 254:
            cy = idx // cols
            cx = idx - cy * cols
            if abs((cx + 0.5 - px) * uy - (cy + 0.5 - py) * ux) > keep_dist:
                continue
        flat[idx] = 0


@nb.njit(cache=True)
def _raytrace_scan(grid, origin_x, origin_y, res, sx, sy, cos_yaw, sin_yaw, cos_a, sin_a, ranges, range_min,
                   range_max, obstacle_range, raytrace_range, touched):
    """Clear every beam's cells, then mark the returns; write the touched window into ``touched``."""
    rows, cols = grid.shape
    flat = grid.reshape(-1)
    x0 = int(math.floor((sx - origin_x) / res))
    y0 = int(math.floor((sy - origin_y) / res))
    inside = x0 >= 0 and y0 >= 0 and x0 < cols and y0 < rows
    cmin = x0
    cmax = x0
    rmin = y0
    rmax = y0
    n = ranges.size
    last_x = -(1 << 62)
    last_y = -(1 << 62)
    # clearing first for every beam, then marking, so that a later beam never erases an earlier return
    for i in range(n):
        r = ranges[i]
        if math.isnan(r) or r < range_min:
            continue
        d = raytrace_range if (r > range_max or r > raytrace_range) else r
        cb = cos_yaw * cos_a[i] - sin_yaw * sin_a[i]
        sb = sin_yaw * cos_a[i] + cos_yaw * sin_a[i]
        x1 = int(math.floor((sx + d * cb - origin_x) / res))
        y1 = int(math.floor((sy + d * sb - origin_y) / res))
        if x1 == last_x and y1 == last_y:
            # same end cell as the previous beam: the same Bresenham line, already cleared
            continue
        last_x = x1
        last_y = y1
        cmin = min(cmin, x1)
        cmax = max(cmax, x1)
        rmin = min(rmin, y1)
        rmax = max(rmax, y1)
        if inside:
            _clear_line(flat, rows, cols, x0, y0, x1, y1, (sx - origin_x) / res, (sy - origin_y) / res, cb, sb,
                        GRAZE_KEEP_CELLS)
    for i in range(n):
        r = ranges[i]
        if not (r >= range_min and r <= range_max and r < obstacle_range):
            continue
        cb = cos_yaw * cos_a[i] - sin_yaw * sin_a[i]
        sb = sin_yaw * cos_a[i] + cos_yaw * sin_a[i]
        x1 = int(math.floor((sx + r * cb - origin_x) / res))
        y1 = int(math.floor((sy + r * sb - origin_y) / res))
        if x1 >= 0 and y1 >= 0 and x1 < cols and y1 < rows:
            grid[y1, x1] = 254
    touched[0] = max(cmin, 0)
    touched[1] = max(rmin, 0)
    touched[2] = min(cmax + 1, cols)
    touched[3] = min(rmax + 1, rows)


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


@nb.njit(cache=True)
def _shift_grid(grid, dcol, drow, fill, scratch):
    """Move contents so that new[r, c] = old[r + drow, c + dcol]; uncovered cells get ``fill``."""
    rows, cols = grid.shape
    flat = grid.reshape(-1)
    if abs(dcol) >= cols or abs(drow) >= rows:
        _fill(flat, fill)
        return
    old = scratch.reshape(-1)
    _copy(old, flat)
    # one flat copy moves every row; the cells that wrapped across a row end are refilled below
    k = drow * cols + dcol
    lo = max(0, -k)
    hi = min(flat.size, flat.size - k)
    _copy(flat[lo:hi], old[lo + k:hi + k])
    _fill(flat[:lo], fill)
    _fill(flat[hi:], fill)
    if drow > 0:
        _fill(flat[(rows - drow) * cols:], fill)
    elif drow < 0:
        _fill(flat[:-drow * cols], fill)
    if dcol != 0:
        c0 = cols - dcol if dcol > 0 else 0
        c1 = cols if dcol > 0 else -dcol
        for r in range(rows):
            _fill(grid[r, c0:c1], fill)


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
def _stamp_run(out, r, ca, cb, wr0, wr1, wc0, wc1, kernel, radius):
    """Max into out[W] the union of the stamps of the sources in row r, columns ca..cb.

    The nearest source of column j is column clamp(j, ca, cb) and kernel rows fall with the column
    distance, so the run needs one pass per kernel row: left tail, constant middle, right tail.
    """
    i0 = max(r - radius, wr0)
    i1 = min(r + radius + 1, wr1)
    j0 = max(ca - radius, wc0)
    j1 = min(cb + radius + 1, wc1)
    m0 = max(ca, j0)
    m1 = min(cb + 1, j1)
    for i in range(i0, i1):
        krow = kernel[i - r + radius]
        orow = out[i]
        for j in range(j0, min(ca, j1)):
            orow[j] = max(orow[j], krow[radius + j - ca])
        centre = krow[radius]
        mid = out[i, m0:m1]
        for j in range(mid.size):
            mid[j] = max(mid[j], centre)
        for j in range(max(cb + 1, j0), j1):
            orow[j] = max(orow[j], krow[radius + j - cb])


@nb.njit(cache=True)
def _stamp_sources(master, sr0, sr1, sc0, sc1, wr0, wr1, wc0, wc1, kernel, radius, static_lethal, use_static, out):
    """Max the kernel into out[W] around each lethal master cell of S that borders a non-lethal cell.

    S is [sr0, sr1) × [sc0, sc1), W is [wr0, wr1) × [wc0, wc1); with ``use_static`` cells set in the
    master-aligned ``static_lethal`` are skipped, their inflation being precomputed. Sources are taken
    as horizontal runs (walls along rows cost one stamp per run, not per cell).
    """
    rows, cols = master.shape
    for r in range(sr0, sr1):
        mrow = master[r, sc0:sc1]
        # a vectorised maximum first: most rows of a window hold no source at all
        top = np.uint8(0)
        if use_static:
            srow = static_lethal[r, sc0:sc1]
            for j in range(mrow.size):
                top = max(top, mrow[j] if srow[j] == 0 else np.uint8(0))
        else:
            for j in range(mrow.size):
                top = max(top, mrow[j])
        if top < 254:
            continue
        start = -1
        for c in range(sc0, sc1):
            source = master[r, c] == 254 and not (use_static and static_lethal[r, c] != 0)
            # a cell surrounded by lethal cells is never the nearest obstacle of a free cell
            if source and not ((r > 0 and master[r - 1, c] != 254) or (r + 1 < rows and master[r + 1, c] != 254)
                               or (c > 0 and master[r, c - 1] != 254)
                               or (c + 1 < cols and master[r, c + 1] != 254)):
                source = False
            if source:
                if start < 0:
                    start = c
            elif start >= 0:
                _stamp_run(out, r, start, c - 1, wr0, wr1, wc0, wc1, kernel, radius)
                start = -1
        if start >= 0:
            _stamp_run(out, r, start, sc1 - 1, wr0, wr1, wc0, wc1, kernel, radius)


@nb.njit(cache=True)
def _inflate_window(master, r0, r1, c0, c1, kernel, radius, static_raw, off_r, off_c, static_lethal, use_static,
                    inflate_unknown, scratch):
    """Inflate master[r0:r1, c0:c1] from the lethal cells within ``radius`` cells of that window.

    ``static_raw`` is the precomputed inflation of the static cells in map cells (master cell + (off_r,
    off_c); 0 off the map), ``static_lethal`` their mask, master-aligned (both used when ``use_static``).
    """
    rows, cols = master.shape
    if use_static:
        _copy_window(scratch, static_raw, r0, r1, c0, c1, off_r, off_c, 0)
    else:
        for r in range(r0, r1):
            _fill(scratch[r, c0:c1], 0)
    _stamp_sources(master, max(r0 - radius, 0), min(r1 + radius, rows), max(c0 - radius, 0),
                   min(c1 + radius, cols), r0, r1, c0, c1, kernel, radius, static_lethal, use_static, scratch)
    unknown_floor = 1 if inflate_unknown else 253
    for r in range(r0, r1):
        mrow = master[r, c0:c1]
        srow = scratch[r, c0:c1]
        for c in range(mrow.size):
            k = srow[c]
            m = mrow[c]
            mrow[c] = (k if k >= unknown_floor else m) if m == 255 else max(m, k)
