"""Occupancy grid maps in the ROS ``map_server`` format (YAML + PGM/PNG image)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from ctxnav.validation import yaml_error_where
from ctxnav.world.errors import MapError

FREE = 0
OCCUPIED = 100
UNKNOWN = -1

# Pixel values ROS map_saver writes for trinary maps.
_SAVE_FREE, _SAVE_OCCUPIED, _SAVE_UNKNOWN = 254, 0, 205
_MODES = ("trinary", "scale", "raw")
# maps larger than this are refused before their image is decoded (10⁸ cells: 1 km × 1 km at 0.1 m, ~1 GB
# of costmap); $CTXNAV_MAX_MAP_CELLS or load_map(max_cells=...) changes it
MAX_MAP_CELLS = 100_000_000


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2D occupancy grid: ``data[row, col]`` with row 0 at the map origin (bottom), values 0..100 or -1.

    Attributes:
        data: int8 grid, ``FREE`` (0), ``OCCUPIED`` (100), ``UNKNOWN`` (-1), 1..99 in scale mode.
        resolution: cell side in metres.
        origin: pose (x, y, yaw) of the lower-left cell's corner in the world frame.
        occupied_thresh, free_thresh, negate, mode: the map_server fields, kept for a faithful save.
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    negate: bool = False
    mode: str = "trinary"
    _cos: float = field(init=False, repr=False)
    _sin: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_cos", math.cos(self.origin[2]))
        object.__setattr__(self, "_sin", math.sin(self.origin[2]))

    @property
    def height(self) -> int:
        """Number of rows (cells along the map's y axis)."""
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        """Number of columns (cells along the map's x axis)."""
        return int(self.data.shape[1])

    @property
    def size_m(self) -> tuple[float, float]:
        """Map extent (width, height) in metres."""
        return self.width * self.resolution, self.height * self.resolution

    def occupied_mask(self) -> np.ndarray:
        """Return a boolean grid that is True where a cell is occupied (unknown counts as free space)."""
        if self.mode == "trinary":
            return self.data == OCCUPIED
        # scale/raw: a cell is an obstacle from the occupied threshold upwards
        return self.data >= int(round(self.occupied_thresh * 100))

    def world_to_map_frame(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Express world coordinates in the map frame (metres from the origin, along the map axes)."""
        dx = np.asarray(x, dtype=np.float64) - self.origin[0]
        dy = np.asarray(y, dtype=np.float64) - self.origin[1]
        return self._cos * dx + self._sin * dy, -self._sin * dx + self._cos * dy

    def map_frame_to_world(self, mx: np.ndarray | float, my: np.ndarray | float) -> tuple:
        """Express map-frame coordinates in the world frame."""
        mx = np.asarray(mx, dtype=np.float64)
        my = np.asarray(my, dtype=np.float64)
        return (self.origin[0] + self._cos * mx - self._sin * my,
                self.origin[1] + self._sin * mx + self._cos * my)

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Return (col, row) integer indices of the cells containing world points (may lie outside)."""
        mx, my = self.world_to_map_frame(x, y)
        col = np.floor(mx / self.resolution).astype(np.int64)
        row = np.floor(my / self.resolution).astype(np.int64)
        return col, row

    def cell_to_world(self, col: np.ndarray | int, row: np.ndarray | int) -> tuple:
        """Return world coordinates of cell centres."""
        mx = (np.asarray(col, dtype=np.float64) + 0.5) * self.resolution
        my = (np.asarray(row, dtype=np.float64) + 0.5) * self.resolution
        return self.map_frame_to_world(mx, my)

    def in_bounds(self, col: np.ndarray | int, row: np.ndarray | int) -> np.ndarray | bool:
        """Return whether cell indices lie inside the grid."""
        return (col >= 0) & (col < self.width) & (row >= 0) & (row < self.height)


def _field(meta: dict, key: str, kind: type, path: Path, default: object = None):
    """Read and type-check one field of a map YAML."""
    if key not in meta:
        if default is None:
            raise MapError(f"{path}: field '{key}' is missing")
        return default
    value = meta[key]
    try:
        if kind is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, int) and value in (0, 1):
                return bool(value)
            raise TypeError
        if kind is float:
            if isinstance(value, bool):
                raise TypeError
            return float(value)
        if kind is str:
            if not isinstance(value, str):
                raise TypeError
            return value
    except (TypeError, ValueError):
        pass
    else:
        return value
    raise MapError(f"{path}: field '{key}' must be {kind.__name__}, got {value!r}")


def load_map(yaml_path: str | os.PathLike, *, max_cells: int | None = None) -> OccupancyMap:
    """Load a ROS map_server map from its YAML file.

    ``max_cells`` (default ``$CTXNAV_MAX_MAP_CELLS`` or 10⁸) bounds width × height, checked on the image
    header before any pixel is decoded.

    Raises:
        MapError: the YAML or image is missing or malformed, or the image has more cells than allowed; the
            message names file and field.
    """
    path = Path(yaml_path)
    limit = max_cells if max_cells is not None else int(os.environ.get("CTXNAV_MAX_MAP_CELLS", MAX_MAP_CELLS))
    try:
        text = path.read_text()
    except OSError as err:
        raise MapError(f"{path}: cannot read map file ({err.strerror})") from err
    try:
        meta = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise MapError(f"{path}: malformed YAML ({yaml_error_where(err)})") from err
    if not isinstance(meta, dict):
        raise MapError(f"{path}: expected a mapping with fields image, resolution, origin")
    image_name = _field(meta, "image", str, path)
    resolution = _field(meta, "resolution", float, path)
    if not math.isfinite(resolution) or resolution <= 0:
        raise MapError(f"{path}: field 'resolution' must be a positive number, got {meta['resolution']!r}")
    origin = meta.get("origin")
    if (not isinstance(origin, (list, tuple)) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        raise MapError(f"{path}: field 'origin' must be a list [x, y, yaw] of finite numbers, got {origin!r}")
    negate = _field(meta, "negate", bool, path, default=False)
    occ_th = _field(meta, "occupied_thresh", float, path, default=0.65)
    free_th = _field(meta, "free_thresh", float, path, default=0.196)
    if not 0.0 <= free_th <= occ_th <= 1.0:
        raise MapError(f"{path}: fields 'free_thresh' ({free_th}) and 'occupied_thresh' ({occ_th}) "
                       "must satisfy 0 <= free_thresh <= occupied_thresh <= 1")
    mode = _field(meta, "mode", str, path, default="trinary")
    if mode not in _MODES:
        raise MapError(f"{path}: field 'mode' must be one of {', '.join(_MODES)}, got {mode!r}")

    image_path = (path.parent / image_name) if not os.path.isabs(image_name) else Path(image_name)
    try:
        with Image.open(image_path) as img:  # reads the header only
            cells = img.size[0] * img.size[1]
            if cells > limit:
                raise MapError(f"{path}: field 'image': {image_path} is {img.size[0]} × {img.size[1]} = {cells} cells, "
                               f"more than the limit of {limit} (crop the map or raise CTXNAV_MAX_MAP_CELLS)")
            img.load()
            has_alpha = img.mode in ("LA", "RGBA")
            alpha = np.asarray(img.getchannel("A")) if has_alpha else None
            pixels = np.asarray(img.convert("L"), dtype=np.float64)
    except FileNotFoundError as err:
        raise MapError(f"{path}: field 'image': file {image_path} not found") from err
    except Image.DecompressionBombError as err:
        raise MapError(f"{path}: field 'image': {image_path} has more pixels than PIL decodes safely ({err}) "
                       f"(crop the map)") from err
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise MapError(f"{path}: field 'image': {image_path} is not a readable PGM/PNG image") from err

    grid = _pixels_to_grid(pixels, alpha, negate=negate, occ_th=occ_th, free_th=free_th, mode=mode)
    return OccupancyMap(data=np.ascontiguousarray(grid[::-1]), resolution=resolution,
                        origin=(float(origin[0]), float(origin[1]), float(origin[2])),
                        occupied_thresh=occ_th, free_thresh=free_th, negate=negate, mode=mode)


def _pixels_to_grid(pixels: np.ndarray, alpha: np.ndarray | None, *, negate: bool, occ_th: float,
                    free_th: float, mode: str) -> np.ndarray:
    """Convert image pixels (top row first) to occupancy values as map_server does."""
    if mode == "raw":
        return pixels.astype(np.int16).clip(-1, 127).astype(np.int8)
    occ = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    grid = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
    grid[occ > occ_th] = OCCUPIED
    grid[occ < free_th] = FREE
    if mode == "scale":
        mid = (occ >= free_th) & (occ <= occ_th)
        if occ_th > free_th:
            grid[mid] = np.clip(np.rint(99.0 * (occ[mid] - free_th) / (occ_th - free_th)), 1, 99)
        if alpha is not None:
            grid[alpha < 255] = UNKNOWN
    return grid


def save_map(grid_map: OccupancyMap, yaml_path: str | os.PathLike, image_format: str = "pgm") -> Path:
    """Write a map as map_server YAML + image (trinary pixels 254/0/205, like map_saver).

    The YAML and image are written to temporary names and renamed, so a reader never sees half a map.
    """
    path = Path(yaml_path)
    if image_format not in ("pgm", "png"):
        raise MapError(f"{path}: image format must be pgm or png, got {image_format!r}")
    image_path = path.with_suffix("." + image_format)
    data = grid_map.data[::-1]
    if grid_map.mode == "raw":
        pixels = data.astype(np.uint8)
    else:
        pixels = np.full(data.shape, _SAVE_UNKNOWN, dtype=np.uint8)
        occupied_value = OCCUPIED if grid_map.mode == "trinary" else int(round(grid_map.occupied_thresh * 100))
        pixels[data == FREE] = _SAVE_FREE
        pixels[data >= occupied_value] = _SAVE_OCCUPIED
        if grid_map.negate:
            pixels = 255 - pixels
    meta = {
        "image": image_path.name,
        "resolution": float(grid_map.resolution),
        "origin": [float(v) for v in grid_map.origin],
        "negate": int(grid_map.negate),
        "occupied_thresh": float(grid_map.occupied_thresh),
        "free_thresh": float(grid_map.free_thresh),
        "mode": "trinary" if grid_map.mode == "scale" else grid_map.mode,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp_img = image_path.with_name(image_path.name + ".tmp")
    tmp_yaml = path.with_name(path.name + ".tmp")
    Image.fromarray(pixels, mode="L").save(tmp_img, format="PPM" if image_format == "pgm" else "PNG")
    tmp_yaml.write_text(yaml.safe_dump(meta, sort_keys=False))
    os.replace(tmp_img, image_path)
    os.replace(tmp_yaml, path)
    return path
