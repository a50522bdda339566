"""Scenario files: a map, a mission, fixed obstacles, and obstacle spawn areas drawn from a seed.

Version 1 holds spawn areas only; version 2 adds ``fixed_obstacles`` (cylinders, boxes and polygons at
given poses). A fixed obstacle reaches the simulator as one or more ``Obstacle`` pieces exactly as spawned
obstacles do (seen by the lidar, unknown to the planner until sensed), or, with ``static: true``, is drawn
into the static map that the navigation stack loads. The schema is described in ``docs/scenarios.md``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from scipy import ndimage

from ctxnav.validation import load_yaml_model
from ctxnav.world.errors import MapError, ScenarioError
from ctxnav.world.footprint import Footprint, FootprintError, polygon_overlaps_circle, polygon_overlaps_polygon
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OCCUPIED, OccupancyMap, load_map
from ctxnav.world.robot import default_robot

SCENARIO_VERSION = 2  # the newest version; version 1 files still load
MAX_SPAWN_DRAWS = 50  # whole-layout re-draws when a draw blocks every path
MAX_PLACEMENT_TRIES = 400  # tries to place one obstacle inside its area
KEEP_OUT_M = 0.1  # spawned obstacles stay this far from the footprint at the start and at the goal
MAX_SPAWNED = 2_000  # spawned obstacles per scenario: placement is quadratic in the count
MAX_FIXED = 20_000  # fixed obstacles per scenario (a Gazebo field of cylinders holds a few hundred)
# densest packing of discs in the plane (hexagonal): pi / (2 sqrt 3) of the area
_HEX_DENSITY = math.pi / (2.0 * math.sqrt(3.0))


class SpawnArea(BaseModel):
    """An area where obstacles are spawned at run time."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    area: tuple[float, float, float, float] = Field(description="xmin, ymin, xmax, ymax in metres")
    name: str | None = None
    count: int = Field(ge=0)
    shapes: list[Literal["cylinder", "box"]] = Field(default_factory=lambda: ["cylinder", "box"], min_length=1)
    size: tuple[float, float] = (0.3, 0.6)
    min_separation: float = Field(default=1.4, ge=0.0)

    @field_validator("area")
    @classmethod
    def _area_ordered(cls, v: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if not (v[0] < v[2] and v[1] < v[3]):
            raise ValueError("must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
        return v

    @field_validator("size")
    @classmethod
    def _size_ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0 < v[0] <= v[1]:
            raise ValueError("must be [min, max] with 0 < min <= max")
        return v

    @model_validator(mode="after")
    def _count_fits(self) -> SpawnArea:
        most = max_spawn_count(self.area, self.size[0], self.min_separation)
        if self.count > most:
            xmin, ymin, xmax, ymax = self.area
            raise ValueError(f"{self.count} obstacles do not fit in the {xmax - xmin:g} × {ymax - ymin:g} m area "
                             f"at {max(self.min_separation, self.size[0]):g} m spacing (at most {most}; lower "
                             "'count' or enlarge 'area')")
        return self


def max_spawn_count(area: tuple[float, float, float, float], min_size_m: float, min_separation_m: float) -> int:
    """Return how many obstacles an area can hold: discs as wide as the spacing, packed hexagonally.

    The spacing is ``min_separation_m``, or the smallest obstacle when that is wider (obstacles drawn on
    top of each other add nothing), and centres lie in the area, so the discs lie in the area grown by
    half a spacing on each side.
    """
    spacing = max(min_separation_m, min_size_m)
    w = area[2] - area[0] + spacing
    h = area[3] - area[1] + spacing
    return int(_HEX_DENSITY * w * h / (math.pi * 0.25 * spacing * spacing))


class PedestrianSpec(BaseModel):
    """A person walking back and forth between waypoints (reserved for a later issue)."""

    model_config = ConfigDict(extra="forbid")

    waypoints: list[tuple[float, float]] = Field(min_length=2)
    speed: float = Field(default=1.0, gt=0)
    radius: float = Field(default=0.25, gt=0)


class _Fixed(BaseModel):
    """Fields every fixed obstacle has: its pose (metres, radians), a name, and whether it is in the map."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    name: str | None = None
    static: bool = False  # drawn into the static map (known to the planner) instead of sensed


class FixedCylinder(_Fixed):
    """A cylinder standing at (x, y)."""

    shape: Literal["cylinder"]
    radius: float = Field(gt=0)

    def outline(self, sides: int = 32) -> np.ndarray:
        """Return a polygon (sides, 2) that the circle circumscribes (for drawing)."""
        a = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
        return np.column_stack([self.x + self.radius * np.cos(a), self.y + self.radius * np.sin(a)])

    def extent(self) -> np.ndarray:
        """Return points whose hull bounds the obstacle (the bounding square's corners)."""
        r = self.radius
        return np.array([[self.x - r, self.y - r], [self.x + r, self.y - r], [self.x + r, self.y + r],
                         [self.x - r, self.y + r]])

    def pieces(self) -> list[Obstacle]:
        """Return the obstacle as the simulator's pieces."""
        return [Obstacle("cylinder", self.x, self.y, 2.0 * self.radius)]

    def overlaps(self, world_polygon: np.ndarray) -> bool:
        """Return whether the cylinder touches a polygon given in the world frame."""
        return bool(polygon_overlaps_circle(world_polygon, self.x, self.y, self.radius))


class _FixedPolygonal(_Fixed):
    """A fixed obstacle whose outline is a polygon."""

    def outline(self) -> np.ndarray:
        """Return the outline's world-frame vertices (N, 2), counter-clockwise."""
        raise NotImplementedError

    def extent(self) -> np.ndarray:
        """Return points whose hull bounds the obstacle (its vertices)."""
        return self.outline()

    def pieces(self) -> list[Obstacle]:
        """Return the outline as segments: the lidar and contacts see a solid from outside its edges."""
        v = self.outline()
        out = []
        for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
            mid = 0.5 * (a + b)
            out.append(Obstacle("segment", float(mid[0]), float(mid[1]), float(math.hypot(*(b - a))),
                                float(math.atan2(b[1] - a[1], b[0] - a[0]))))
        return out

    def overlaps(self, world_polygon: np.ndarray) -> bool:
        """Return whether the obstacle touches a polygon given in the world frame."""
        return bool(polygon_overlaps_polygon(world_polygon, self.outline()))


class FixedBox(_FixedPolygonal):
    """A box centred at (x, y), ``size`` [length along its x, width along its y] rotated by yaw."""

    shape: Literal["box"]
    size: tuple[float, float]

    @field_validator("size")
    @classmethod
    def _positive(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not (v[0] > 0 and v[1] > 0):
            raise ValueError("must be [length, width] with both > 0")
        return v

    def outline(self) -> np.ndarray:
        """Return the four corners, counter-clockwise."""
        hx, hy = 0.5 * self.size[0], 0.5 * self.size[1]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return local @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])

    def pieces(self) -> list[Obstacle]:
        """Return a square as one box piece, a rectangle as its four edges."""
        if self.size[0] == self.size[1]:
            return [Obstacle("box", self.x, self.y, self.size[0], self.yaw)]
        return super().pieces()


class FixedPolygon(_FixedPolygonal):
    """A simple polygon: ``points`` about the pose (x, y, yaw), in metres."""

    shape: Literal["polygon"]
    points: list[tuple[float, float]] = Field(min_length=3)

    @field_validator("points")
    @classmethod
    def _simple(cls, v: list[tuple[float, float]]) -> list[tuple[float, float]]:
        try:
            Footprint(np.asarray(v, dtype=np.float64))
        except FootprintError as err:
            raise ValueError(str(err).replace("footprint", "polygon")) from None
        return v

    def outline(self) -> np.ndarray:
        """Return the world-frame vertices, counter-clockwise."""
        local = Footprint(np.asarray(self.points, dtype=np.float64)).vertices
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return local @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])


FixedObstacle = Annotated[FixedCylinder | FixedBox | FixedPolygon, Field(discriminator="shape")]


class ScenarioFile(BaseModel):
    """The scenario YAML schema, version 1 or 2 (2 adds ``fixed_obstacles``; see ``docs/scenarios.md``)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    version: Literal[1, 2]
    name: str
    map: str
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    goal_tolerance: float = Field(default=1.0, gt=0)
    timeout_s: float = Field(default=180.0, gt=0)
    obstacles: list[SpawnArea] = Field(default_factory=list)
    fixed_obstacles: list[FixedObstacle] = Field(default_factory=list, max_length=MAX_FIXED)
    fixed_obstacles_static: bool = False  # every fixed obstacle goes into the static map
    pedestrians: list[PedestrianSpec] = Field(default_factory=list)
    env_type: str | None = None

    @field_validator("pedestrians")
    @classmethod
    def _no_pedestrians(cls, v: list[PedestrianSpec]) -> list[PedestrianSpec]:
        if v:
            raise ValueError("pedestrians are not supported yet (remove the list)")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> ScenarioFile:
        if self.version == 1 and (self.fixed_obstacles or self.fixed_obstacles_static):
            raise ValueError("fixed_obstacles need version: 2")
        spawned = sum(area.count for area in self.obstacles)
        if spawned > MAX_SPAWNED:
            raise ValueError(f"the spawn areas hold {spawned} obstacles (at most {MAX_SPAWNED} per scenario)")
        return self

    def is_static(self, obstacle: FixedCylinder | FixedBox | FixedPolygon) -> bool:
        """Return whether a fixed obstacle belongs in the static map."""
        return self.fixed_obstacles_static or obstacle.static

    def sensed_fixed(self) -> list[Obstacle]:
        """Return the simulator's pieces of the fixed obstacles that are not in the static map."""
        return [piece for ob in self.fixed_obstacles if not self.is_static(ob) for piece in ob.pieces()]


@dataclass(frozen=True, slots=True)
class Obstacle:
    """An obstacle the simulator senses: a cylinder (size = diameter), a square box (size = side) rotated by
    yaw, or a segment (size = length) through (x, y) along yaw, an edge of a fixed box or polygon.
    """

    shape: str
    x: float
    y: float
    size: float
    yaw: float = 0.0

    @property
    def radius(self) -> float:
        """Radius of the circle that bounds the obstacle."""
        return 0.5 * self.size if self.shape != "box" else 0.5 * self.size * math.sqrt(2.0)

    def ends(self) -> np.ndarray:
        """Return a segment's two end points (2, 2)."""
        h = 0.5 * self.size
        d = np.array([math.cos(self.yaw), math.sin(self.yaw)]) * h
        return np.array([[self.x, self.y]]) + np.array([-d, d])

    def corners(self) -> np.ndarray:
        """Return a box's corners (4, 2), counter-clockwise (a cylinder's bounding square, unrotated)."""
        h = 0.5 * self.size
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
        return local @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])

    def overlaps(self, world_polygon: np.ndarray) -> bool:
        """Return whether the obstacle touches a polygon given in the world frame."""
        if self.shape == "cylinder":
            return bool(polygon_overlaps_circle(world_polygon, self.x, self.y, 0.5 * self.size))
        if self.shape == "segment":
            return bool(polygon_overlaps_polygon(world_polygon, self.ends()))
        return bool(polygon_overlaps_polygon(world_polygon, self.corners()))


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario: its validated file contents, the static map, and where it came from.

    ``grid_map`` is the map file's grid with the static fixed obstacles drawn in (the map the navigation
    stack loads); a scenario without static fixed obstacles keeps the given map object.
    """

    spec: ScenarioFile
    grid_map: OccupancyMap
    path: Path | None = None

    def __post_init__(self) -> None:
        static = [ob for ob in self.spec.fixed_obstacles if self.spec.is_static(ob)]
        if static:
            object.__setattr__(self, "grid_map", with_fixed_obstacles(self.grid_map, static))

    @property
    def name(self) -> str:
        """Scenario name."""
        return self.spec.name

    @property
    def start(self) -> Pose:
        """Start pose."""
        return Pose(*self.spec.start)

    @property
    def goal(self) -> Pose:
        """Goal pose."""
        return Pose(*self.spec.goal)

    @property
    def env_type(self) -> str:
        """Environment type used as a dataset key (defaults to the scenario name)."""
        return self.spec.env_type or self.spec.name

    @cached_property
    def static_clearance_m(self) -> np.ndarray:
        """Distance in metres from each cell centre to the nearest occupied cell of the static map (cached)."""
        return _static_clearance(self.grid_map)

    @cached_property
    def fixed_clearance_m(self) -> np.ndarray:
        """Distance in metres to the nearest cell of the static map or of a sensed fixed obstacle (cached)."""
        sensed = [ob for ob in self.spec.fixed_obstacles if not self.spec.is_static(ob)]
        if not sensed:
            return self.static_clearance_m
        return _static_clearance(with_fixed_obstacles(self.grid_map, sensed))

    def spawn_obstacles(self, rng: np.random.Generator, footprint: Footprint | None = None, *,
                        static_clearance_m: np.ndarray | None = None) -> list[Obstacle]:
        """Draw the obstacles of every spawn area from ``rng`` (deterministic for a given generator state).

        The fixed obstacles that are not in the static map come first (as the simulator's pieces); spawned
        obstacles keep clear of them. A layout that leaves no footprint-wide path from start to goal is
        re-drawn, up to ``MAX_SPAWN_DRAWS`` times.

        Args:
            rng: generator the layout is drawn from.
            footprint: robot footprint polygon (default: the default robot's).
            static_clearance_m: the static map's distance field if the caller already holds it (the
                simulator's ray grid); defaults to the scenario's cached ``static_clearance_m``.

        Returns:
            The fixed obstacles' pieces, then the spawned obstacles in drawing order.

        Raises:
            ScenarioError: no obstacle layout leaves a path, or an area cannot hold its obstacles.
        """
        fixed = self.spec.sensed_fixed()
        if not self.spec.obstacles:
            return fixed
        footprint = footprint or default_robot().polygon
        clearance = self.static_clearance_m if static_clearance_m is None else static_clearance_m
        if fixed:  # spawned obstacles and the path check keep clear of the fixed ones
            clearance = self.fixed_clearance_m
        return fixed + self._spawn(rng, footprint, clearance,
                                   lambda obs: path_exists(self.grid_map, self.start, self.goal, footprint, obs,
                                                           static_clearance_m=clearance))

    def spawn_obstacles_numpy(self, rng: np.random.Generator, footprint: Footprint | None = None
                              ) -> list[Obstacle]:
        """Draw obstacles as ``spawn_obstacles`` does with full-map distance transforms (test oracle, baseline).

        Raises:
            ScenarioError: as ``spawn_obstacles``.
        """
        fixed = self.spec.sensed_fixed()
        if not self.spec.obstacles:
            return fixed
        footprint = footprint or default_robot().polygon
        clearance = self.fixed_clearance_m if fixed else _static_clearance(self.grid_map)
        return fixed + self._spawn(rng, footprint, clearance,
                                   lambda obs: path_exists_numpy(self.grid_map, self.start, self.goal, footprint,
                                                                 fixed + obs))

    def _spawn(self, rng: np.random.Generator, footprint: Footprint, clearance: np.ndarray,
               reachable: Callable[[list[Obstacle]], bool]) -> list[Obstacle]:
        for _ in range(MAX_SPAWN_DRAWS):
            obstacles = self._draw(rng, footprint, clearance)
            if reachable(obstacles):
                return obstacles
        raise ScenarioError(f"{self._where()}: field 'obstacles': no draw out of {MAX_SPAWN_DRAWS} leaves a "
                            "footprint-wide path from start to goal; lower 'count' or 'min_separation'")

    def _draw(self, rng: np.random.Generator, footprint: Footprint, clearance: np.ndarray) -> list[Obstacle]:
        placed: list[Obstacle] = []
        keep_out = [footprint.padded(KEEP_OUT_M).transformed(p.x, p.y, p.yaw) for p in (self.start, self.goal)]
        for index, area in enumerate(self.spec.obstacles):
            xmin, ymin, xmax, ymax = area.area
            for k in range(area.count):
                shape = area.shapes[k % len(area.shapes)]
                for _ in range(MAX_PLACEMENT_TRIES):
                    size = float(rng.uniform(area.size[0], area.size[1]))
                    x = float(rng.uniform(xmin, xmax))
                    y = float(rng.uniform(ymin, ymax))
                    yaw = float(rng.uniform(-math.pi / 4, math.pi / 4)) if shape == "box" else 0.0
                    obstacle = Obstacle(shape, x, y, size, yaw)
                    if self._placeable(obstacle, placed, keep_out, area.min_separation, footprint, clearance):
                        placed.append(obstacle)
                        break
                else:
                    raise ScenarioError(
                        f"{self._where()}: field 'obstacles[{index}]': cannot place {area.count} obstacles "
                        f"{area.min_separation} m apart in area {list(area.area)}")
        return placed

    def _placeable(self, ob: Obstacle, placed: list[Obstacle], keep_out: list[np.ndarray], separation: float,
                   footprint: Footprint, clearance: np.ndarray) -> bool:
        if any(math.hypot(ob.x - o.x, ob.y - o.y) < separation for o in placed):
            return False
        if any(ob.overlaps(poly) for poly in keep_out):
            return False
        col, row = self.grid_map.world_to_cell(ob.x, ob.y)
        if not self.grid_map.in_bounds(col, row):
            return False
        return bool(clearance[row, col] >= ob.radius)

    def _where(self) -> str:
        return str(self.path) if self.path else self.spec.name


def _static_clearance(grid_map: OccupancyMap) -> np.ndarray:
    """Return the distance in metres from each cell centre to the nearest occupied cell."""
    occupied = grid_map.occupied_mask()
    if not occupied.any():
        return np.full(occupied.shape, np.inf)
    return ndimage.distance_transform_edt(~occupied) * grid_map.resolution


def _obstacle_cells(grid_map: OccupancyMap, ob: Obstacle) -> tuple[np.ndarray, np.ndarray] | None:
    """Return the (rows, cols) of the cells an obstacle covers (centre within half a cell), or None."""
    res = grid_map.resolution
    c0, r0 = grid_map.world_to_cell(ob.x - ob.radius, ob.y - ob.radius)
    c1, r1 = grid_map.world_to_cell(ob.x + ob.radius, ob.y + ob.radius)
    c0, r0 = max(int(c0) - 1, 0), max(int(r0) - 1, 0)
    c1, r1 = min(int(c1) + 1, grid_map.width - 1), min(int(r1) + 1, grid_map.height - 1)
    if c1 < c0 or r1 < r0:
        return None
    cols, rows = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
    wx, wy = grid_map.cell_to_world(cols, rows)
    dx, dy = wx - ob.x, wy - ob.y
    if ob.shape == "cylinder":
        inside = dx * dx + dy * dy <= (0.5 * ob.size + 0.5 * res) ** 2
    elif ob.shape == "segment":
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        along = np.clip(c * dx + s * dy, -0.5 * ob.size, 0.5 * ob.size)
        inside = np.hypot(dx - along * c, dy - along * s) <= 0.5 * res
    else:
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        half = 0.5 * ob.size + 0.5 * res
        inside = (np.abs(lx) <= half) & (np.abs(ly) <= half)
    return rows[inside], cols[inside]


def fixed_obstacle_cells(grid_map: OccupancyMap, ob: FixedCylinder | FixedBox | FixedPolygon
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Return the (rows, cols) of the cells a fixed obstacle fills (centre inside, or within half a cell)."""
    if isinstance(ob, FixedCylinder):
        cells = _obstacle_cells(grid_map, ob.pieces()[0])
        return cells if cells is not None else (np.zeros(0, np.int64), np.zeros(0, np.int64))
    poly = ob.outline()
    res = grid_map.resolution
    # the polygon's bounding box in cells (map frame: the map may be rotated)
    mx, my = grid_map.world_to_map_frame(poly[:, 0], poly[:, 1])
    c0, c1 = max(int(math.floor(mx.min() / res)) - 1, 0), min(int(math.floor(mx.max() / res)) + 1, grid_map.width - 1)
    r0, r1 = max(int(math.floor(my.min() / res)) - 1, 0), min(int(math.floor(my.max() / res)) + 1, grid_map.height - 1)
    if c1 < c0 or r1 < r0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    cols, rows = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
    px, py = grid_map.cell_to_world(cols, rows)
    inside = np.zeros(px.shape, dtype=bool)
    near = np.zeros(px.shape, dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        # even-odd crossings of a ray towards +x, and the distance to the edge
        crosses = (a[1] > py) != (b[1] > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[0] + (py - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        inside ^= crosses & (px < xc)
        d = b - a
        t = np.clip(((px - a[0]) * d[0] + (py - a[1]) * d[1]) / float(d @ d), 0.0, 1.0)
        near |= np.hypot(px - (a[0] + t * d[0]), py - (a[1] + t * d[1])) <= 0.5 * res
    keep = inside | near
    return rows[keep], cols[keep]


def with_fixed_obstacles(grid_map: OccupancyMap, obstacles: list[FixedCylinder | FixedBox | FixedPolygon]
                         ) -> OccupancyMap:
    """Return a copy of the map with the fixed obstacles' cells occupied."""
    data = grid_map.data.copy()
    for ob in obstacles:
        data[fixed_obstacle_cells(grid_map, ob)] = OCCUPIED
    return dataclasses.replace(grid_map, data=data)


def rasterize_obstacles(grid_map: OccupancyMap, obstacles: list[Obstacle]) -> np.ndarray:
    """Return the static occupied mask with the spawned obstacles' cells added."""
    mask = grid_map.occupied_mask().copy()
    for ob in obstacles:
        cells = _obstacle_cells(grid_map, ob)
        if cells is not None:
            mask[cells] = True
    return mask


def _blocked_by_obstacles(grid_map: OccupancyMap, obstacles: list[Obstacle], radius: float) -> np.ndarray:
    """Return the cells closer than ``radius`` to a spawned obstacle's cell (distance between cell centres).

    The distance field of the static map plus obstacles is the minimum of the static field and the
    obstacles' fields, and an obstacle's field only matters within ``radius`` of its cells, so each
    obstacle needs a distance transform of a small window only.
    """
    res = grid_map.resolution
    blocked = np.zeros((grid_map.height, grid_map.width), dtype=bool)
    pad = int(math.ceil(radius / res)) + 1
    for ob in obstacles:
        cells = _obstacle_cells(grid_map, ob)
        if cells is None or cells[0].size == 0:
            continue
        rows, cols = cells
        r0, c0 = max(int(rows.min()) - pad, 0), max(int(cols.min()) - pad, 0)
        r1, c1 = min(int(rows.max()) + pad + 1, grid_map.height), min(int(cols.max()) + pad + 1, grid_map.width)
        window = np.ones((r1 - r0, c1 - c0), dtype=bool)
        window[rows - r0, cols - c0] = False
        # the same expression as the full-map field (sqrt of an integer square, times the resolution)
        blocked[r0:r1, c0:c1] |= ndimage.distance_transform_edt(window) * res < radius
    return blocked


def path_exists(grid_map: OccupancyMap, start: Pose, goal: Pose, footprint: Footprint,
                obstacles: list[Obstacle] | None = None, *, static_clearance_m: np.ndarray | None = None) -> bool:
    """Return whether a disc as wide as the footprint can move from start to goal (8-connected grid).

    Equal to ``path_exists_numpy``; the static map's distance field is reused when given and each
    obstacle adds a distance transform of a small window around it instead of one of the whole map.

    Args:
        grid_map: the static map.
        start: start pose.
        goal: goal pose.
        footprint: robot footprint (the disc is as wide as the footprint).
        obstacles: spawned obstacles.
        static_clearance_m: ``grid_map``'s distance field (``Scenario.static_clearance_m``), computed if None.

    Returns:
        Whether start and goal are free and connected.
    """
    radius = 0.5 * footprint.width_m
    sc, sr = (int(v) for v in grid_map.world_to_cell(start.x, start.y))
    gc, gr = (int(v) for v in grid_map.world_to_cell(goal.x, goal.y))
    if not (grid_map.in_bounds(sc, sr) and grid_map.in_bounds(gc, gr)):
        return False
    clearance = _static_clearance(grid_map) if static_clearance_m is None else static_clearance_m
    free = clearance >= radius
    if obstacles:
        free &= ~_blocked_by_obstacles(grid_map, obstacles, radius)
    if not (free[sr, sc] and free[gr, gc]):
        return False
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    return bool(labels[sr, sc] == labels[gr, gc])


def path_exists_numpy(grid_map: OccupancyMap, start: Pose, goal: Pose, footprint: Footprint,
                      obstacles: list[Obstacle] | None = None) -> bool:
    """Return ``path_exists`` by one distance transform of the whole rasterized map (test oracle, baseline)."""
    mask = rasterize_obstacles(grid_map, obstacles or [])
    clearance = ndimage.distance_transform_edt(~mask) * grid_map.resolution if mask.any() else None
    radius = 0.5 * footprint.width_m
    free = np.ones(mask.shape, dtype=bool) if clearance is None else clearance >= radius
    sc, sr = (int(v) for v in grid_map.world_to_cell(start.x, start.y))
    gc, gr = (int(v) for v in grid_map.world_to_cell(goal.x, goal.y))
    if not (grid_map.in_bounds(sc, sr) and grid_map.in_bounds(gc, gr)):
        return False
    if not (free[sr, sc] and free[gr, gc]):
        return False
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    return bool(labels[sr, sc] == labels[gr, gc])


def load_scenario(path: str | os.PathLike, *, check_reachable: bool = True) -> Scenario:
    """Load and validate a scenario YAML and its map.

    Raises:
        ScenarioError: malformed YAML, a bad field, a missing map, a start or goal inside an obstacle,
            or a goal that the footprint cannot reach in the static map.
    """
    path = Path(path)
    spec = load_yaml_model(path, ScenarioFile, ScenarioError, what="scenario file",
                           mapping_hint="of scenario fields (version, name, map, ...)")
    map_path = Path(spec.map) if os.path.isabs(spec.map) else path.parent / spec.map
    try:
        grid_map = load_map(map_path)
    except MapError as err:
        raise ScenarioError(f"{path}: field 'map': {err}") from err
    check_fixed_inside(spec, grid_map, path)
    scenario = Scenario(spec=spec, grid_map=grid_map, path=path)
    validate_mission(scenario, check_reachable=check_reachable)
    return scenario


def check_fixed_inside(spec: ScenarioFile, grid_map: OccupancyMap, where: Path | str) -> None:
    """Check that every fixed obstacle lies inside the map.

    Raises:
        ScenarioError: naming the first obstacle that reaches outside.
    """
    w, h = grid_map.size_m
    for index, ob in enumerate(spec.fixed_obstacles):
        pts = ob.extent()
        mx, my = grid_map.world_to_map_frame(pts[:, 0], pts[:, 1])
        tol = 1e-9
        if mx.min() < -tol or my.min() < -tol or mx.max() > w + tol or my.max() > h + tol:
            raise ScenarioError(f"{where}: field 'fixed_obstacles.{index}': the {ob.shape} at "
                                f"({ob.x:g}, {ob.y:g}) reaches outside the map (move it inside or enlarge the map)")


def validate_mission(scenario: Scenario, *, footprint: Footprint | None = None,
                     check_reachable: bool = True) -> None:
    """Check that start and goal are free for the footprint and that the goal is reachable.

    Raises:
        ScenarioError: naming the offending field.
    """
    footprint = footprint or default_robot().polygon
    grid_map = scenario.grid_map
    where = scenario._where()
    clearance = scenario.static_clearance_m
    for name, pose in (("start", scenario.start), ("goal", scenario.goal)):
        col, row = grid_map.world_to_cell(pose.x, pose.y)
        if not grid_map.in_bounds(col, row):
            raise ScenarioError(f"{where}: field '{name}': {list(getattr(scenario.spec, name))} is outside the map")
        if clearance[row, col] < footprint.inscribed_radius_m:
            raise ScenarioError(f"{where}: field '{name}': {list(getattr(scenario.spec, name))} is inside an "
                                "obstacle of the map")
    for index, ob in enumerate(scenario.spec.fixed_obstacles):
        for name, pose in (("start", scenario.start), ("goal", scenario.goal)):
            if ob.overlaps(footprint.transformed(pose.x, pose.y, pose.yaw)):
                raise ScenarioError(f"{where}: field 'fixed_obstacles.{index}': the {ob.shape} at ({ob.x:g}, "
                                    f"{ob.y:g}) overlaps the robot's footprint at the {name} (move one of them)")
    fixed = bool(scenario.spec.sensed_fixed())
    if check_reachable and not path_exists(grid_map, scenario.start, scenario.goal, footprint,
                                           static_clearance_m=scenario.fixed_clearance_m if fixed else clearance):
        raise ScenarioError(f"{where}: field 'goal': unreachable from the start for a "
                            f"{footprint.width_m} m wide robot in the static map"
                            + (" with the fixed obstacles" if scenario.spec.fixed_obstacles else ""))


def save_scenario(spec: ScenarioFile, path: str | os.PathLike) -> Path:
    """Write a scenario YAML atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = spec.model_dump(mode="json", exclude_none=True)
    for area in data.get("obstacles", []):
        area["area"] = [float(v) for v in area["area"]]
    if spec.version == 1:  # a version 1 file has no version 2 fields
        data.pop("fixed_obstacles", None)
        data.pop("fixed_obstacles_static", None)
    else:  # one short line per obstacle: the shape first, defaults left out
        data["fixed_obstacles"] = [{"shape": ob.pop("shape"), **{k: v for k, v in ob.items()
                                                                 if not (k in ("yaw", "static") and not v)}}
                                   for ob in data["fixed_obstacles"]]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    os.replace(tmp, path)
    return path
