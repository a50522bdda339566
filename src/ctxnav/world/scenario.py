"""Scenario files: a map, a mission, and obstacle spawn areas drawn from a seed."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from scipy import ndimage

from ctxnav.validation import load_yaml_model
from ctxnav.world.errors import MapError, ScenarioError
from ctxnav.world.footprint import Footprint, polygon_overlaps_circle, polygon_overlaps_polygon
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OccupancyMap, load_map
from ctxnav.world.robot import default_robot

SCENARIO_VERSION = 1
MAX_SPAWN_DRAWS = 50  # whole-layout re-draws when a draw blocks every path
MAX_PLACEMENT_TRIES = 400  # tries to place one obstacle inside its area
KEEP_OUT_M = 0.1  # spawned obstacles stay this far from the footprint at the start and at the goal


class SpawnArea(BaseModel):
    """An area where obstacles are spawned at run time."""

    model_config = ConfigDict(extra="forbid")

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


class PedestrianSpec(BaseModel):
    """A person walking back and forth between waypoints (reserved for a later issue)."""

    model_config = ConfigDict(extra="forbid")

    waypoints: list[tuple[float, float]] = Field(min_length=2)
    speed: float = Field(default=1.0, gt=0)
    radius: float = Field(default=0.25, gt=0)


class ScenarioFile(BaseModel):
    """The scenario YAML schema, version 1."""

    model_config = ConfigDict(extra="forbid")

    version: Literal[1]
    name: str
    map: str
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    goal_tolerance: float = Field(default=1.0, gt=0)
    timeout_s: float = Field(default=180.0, gt=0)
    obstacles: list[SpawnArea] = Field(default_factory=list)
    pedestrians: list[PedestrianSpec] = Field(default_factory=list)
    env_type: str | None = None

    @model_validator(mode="after")
    def _finite(self) -> ScenarioFile:
        for name in ("start", "goal"):
            if not all(math.isfinite(v) for v in getattr(self, name)):
                raise ValueError(f"{name} must be finite numbers")
        return self


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A spawned obstacle: a cylinder (size = diameter) or a square box (size = side) rotated by yaw."""

    shape: str
    x: float
    y: float
    size: float
    yaw: float = 0.0

    @property
    def radius(self) -> float:
        """Radius of the circle that bounds the obstacle."""
        return 0.5 * self.size if self.shape == "cylinder" else 0.5 * self.size * math.sqrt(2.0)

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
        return bool(polygon_overlaps_polygon(world_polygon, self.corners()))


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario: its validated file contents, the static map, and where it came from."""

    spec: ScenarioFile
    grid_map: OccupancyMap
    path: Path | None = None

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

    def spawn_obstacles(self, rng: np.random.Generator, footprint: Footprint | None = None, *,
                        static_clearance_m: np.ndarray | None = None) -> list[Obstacle]:
        """Draw the obstacles of every spawn area from ``rng`` (deterministic for a given generator state).

        A layout that leaves no footprint-wide path from start to goal is re-drawn, up to
        ``MAX_SPAWN_DRAWS`` times.

        Args:
            rng: generator the layout is drawn from.
            footprint: robot footprint polygon (default: the default robot's).
            static_clearance_m: the static map's distance field if the caller already holds it (the
                simulator's ray grid); defaults to the scenario's cached ``static_clearance_m``.

        Returns:
            The obstacles in drawing order.

        Raises:
            ScenarioError: no obstacle layout leaves a path, or an area cannot hold its obstacles.
        """
        if not self.spec.obstacles:
            return []
        footprint = footprint or default_robot().polygon
        clearance = self.static_clearance_m if static_clearance_m is None else static_clearance_m
        return self._spawn(rng, footprint, clearance,
                           lambda obs: path_exists(self.grid_map, self.start, self.goal, footprint, obs,
                                                   static_clearance_m=clearance))

    def spawn_obstacles_numpy(self, rng: np.random.Generator, footprint: Footprint | None = None
                              ) -> list[Obstacle]:
        """Draw obstacles as ``spawn_obstacles`` does with full-map distance transforms (test oracle, baseline).

        Raises:
            ScenarioError: as ``spawn_obstacles``.
        """
        if not self.spec.obstacles:
            return []
        footprint = footprint or default_robot().polygon
        return self._spawn(rng, footprint, _static_clearance(self.grid_map),
                           lambda obs: path_exists_numpy(self.grid_map, self.start, self.goal, footprint, obs))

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
    else:
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        half = 0.5 * ob.size + 0.5 * res
        inside = (np.abs(lx) <= half) & (np.abs(ly) <= half)
    return rows[inside], cols[inside]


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
    scenario = Scenario(spec=spec, grid_map=grid_map, path=path)
    validate_mission(scenario, check_reachable=check_reachable)
    return scenario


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
    if check_reachable and not path_exists(grid_map, scenario.start, scenario.goal, footprint,
                                           static_clearance_m=clearance):
        raise ScenarioError(f"{where}: field 'goal': unreachable from the start for a "
                            f"{footprint.width_m} m wide robot in the static map")


def save_scenario(spec: ScenarioFile, path: str | os.PathLike) -> Path:
    """Write a scenario YAML atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = spec.model_dump(mode="json", exclude_none=True)
    for area in data.get("obstacles", []):
        area["area"] = [float(v) for v in area["area"]]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    os.replace(tmp, path)
    return path
