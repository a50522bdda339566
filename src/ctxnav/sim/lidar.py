"""A 2D lidar ray-cast against a static occupancy grid and spawned obstacles (numba-compiled)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy import ndimage

from ctxnav.world.occupancy import OccupancyMap
from ctxnav.world.scenario import Obstacle

SHAPE_CYLINDER = 0
SHAPE_BOX = 1


@dataclass(frozen=True, slots=True)
class LidarSpec:
    """Lidar geometry and noise (SPEC §2 defaults: 720 beams over 270 degrees, 0.05-25 m)."""

    beams: int = 720
    fov_rad: float = 1.5 * math.pi
    range_min_m: float = 0.05
    range_max_m: float = 25.0
    noise_std_m: float = 0.0
    dropout_prob: float = 0.0

    @property
    def angle_min_rad(self) -> float:
        """Bearing of beam 0 relative to the heading."""
        return -0.5 * self.fov_rad

    @property
    def angle_increment_rad(self) -> float:
        """Angle between consecutive beams (fov / beams, so beam ±90 degrees exists for 720 beams)."""
        return self.fov_rad / self.beams

    def beam_angles(self) -> np.ndarray:
        """Return the bearing of every beam relative to the heading, radians."""
        return self.angle_min_rad + self.angle_increment_rad * np.arange(self.beams)


@dataclass(frozen=True, slots=True, eq=False)
class Scan:
    """One laser scan, as sensor_msgs/LaserScan: ranges in metres, +inf for no return (REP 117)."""

    ranges: np.ndarray
    angle_min_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    stamp_s: float = 0.0

    def angles(self) -> np.ndarray:
        """Return the bearing of every beam relative to the heading."""
        return self.angle_min_rad + self.angle_increment_rad * np.arange(self.ranges.size)


@dataclass(frozen=True, eq=False)
class StaticRayGrid:
    """The static map prepared for ray casting: occupancy plus a distance field for long safe jumps."""

    occupied: np.ndarray  # uint8 (rows, cols), map frame
    clearance_m: np.ndarray  # float64 distance from each cell centre to the nearest occupied cell centre
    resolution: float
    origin: tuple[float, float, float]

    @classmethod
    def from_map(cls, grid_map: OccupancyMap) -> StaticRayGrid:
        """Build the ray grid of a map (the distance field is computed once)."""
        occ = grid_map.occupied_mask()
        if occ.any():
            clearance = ndimage.distance_transform_edt(~occ) * grid_map.resolution
        else:
            clearance = np.full(occ.shape, 1e9)
        return cls(np.ascontiguousarray(occ, dtype=np.uint8), np.ascontiguousarray(clearance),
                   grid_map.resolution, grid_map.origin)


def pack_obstacles(obstacles: list[Obstacle]) -> np.ndarray:
    """Pack obstacles as float64 rows [shape, x, y, half_size, yaw, bounding_radius]."""
    out = np.zeros((len(obstacles), 6))
    for i, ob in enumerate(obstacles):
        out[i] = (SHAPE_CYLINDER if ob.shape == "cylinder" else SHAPE_BOX, ob.x, ob.y, 0.5 * ob.size,
                  ob.yaw, ob.radius)
    return out


@nb.njit(cache=True, fastmath=False)
def _cast_static(occ, clearance, res, ox, oy, dx, dy, max_range):
    """Return the distance along a unit ray (map frame) to the first occupied cell, or inf."""
    rows, cols = occ.shape
    jump_margin = 1.4143 * res
    t = 0.0
    while t < max_range:
        px = ox + t * dx
        py = oy + t * dy
        cx = int(math.floor(px / res))
        cy = int(math.floor(py / res))
        if cx < 0 or cy < 0 or cx >= cols or cy >= rows:
            return math.inf
        if occ[cy, cx]:
            return t
        safe = clearance[cy, cx] - jump_margin
        if safe > res:
            t += safe
            continue
        # one exact grid step to the next cell boundary (Amanatides-Woo)
        tx = math.inf
        ty = math.inf
        if dx > 1e-12:
            tx = ((cx + 1) * res - px) / dx
        elif dx < -1e-12:
            tx = (cx * res - px) / dx
        if dy > 1e-12:
            ty = ((cy + 1) * res - py) / dy
        elif dy < -1e-12:
            ty = (cy * res - py) / dy
        t += min(tx, ty) + 1e-9
    return math.inf


@nb.njit(cache=True)
def _ray_circle(ox, oy, dx, dy, cx, cy, r):
    """Return the entry distance of a ray into a circle, or inf."""
    fx = ox - cx
    fy = oy - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    if c <= 0.0:
        return 0.0
    disc = b * b - c
    if disc < 0.0 or b > 0.0:
        return math.inf
    return -b - math.sqrt(disc)


@nb.njit(cache=True)
def _ray_box(ox, oy, dx, dy, cx, cy, half, yaw):
    """Return the entry distance of a ray into a rotated square (slab method), or inf."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    lx = c * (ox - cx) + s * (oy - cy)
    ly = -s * (ox - cx) + c * (oy - cy)
    ldx = c * dx + s * dy
    ldy = -s * dx + c * dy
    tmin = -math.inf
    tmax = math.inf
    for p, d in ((lx, ldx), (ly, ldy)):
        if abs(d) < 1e-12:
            if p < -half or p > half:
                return math.inf
        else:
            t1 = (-half - p) / d
            t2 = (half - p) / d
            if t1 > t2:
                t1, t2 = t2, t1
            tmin = max(tmin, t1)
            tmax = min(tmax, t2)
    if tmax < max(tmin, 0.0):
        return math.inf
    return max(tmin, 0.0)


@nb.njit(cache=True)
def cast_scan(occ, clearance, res, map_ox, map_oy, map_yaw, x, y, yaw, angle_min, angle_inc, beams,
              range_min, range_max, obstacles, out):
    """Fill ``out`` with the ranges of one scan from pose (x, y, yaw) in the world frame."""
    cm = math.cos(map_yaw)
    sm = math.sin(map_yaw)
    # sensor origin in the map frame
    wx = x - map_ox
    wy = y - map_oy
    mx = cm * wx + sm * wy
    my = -sm * wx + cm * wy
    for i in range(beams):
        a = yaw + angle_min + angle_inc * i - map_yaw
        out[i] = _cast_static(occ, clearance, res, mx, my, math.cos(a), math.sin(a), range_max)
    n_obs = obstacles.shape[0]
    two_pi = 2.0 * math.pi
    for k in range(n_obs):
        ox = obstacles[k, 1] - x
        oy = obstacles[k, 2] - y
        dist = math.sqrt(ox * ox + oy * oy)
        bound = obstacles[k, 5]
        if dist - bound > range_max:
            continue
        if dist <= bound:
            lo = 0
            hi = beams - 1
        else:
            bearing = math.atan2(oy, ox) - yaw - angle_min
            bearing = bearing - two_pi * math.floor(bearing / two_pi)
            half_width = math.asin(bound / dist)
            lo_f = (bearing - half_width) / angle_inc
            hi_f = (bearing + half_width) / angle_inc
            lo = int(math.ceil(lo_f))
            hi = int(math.floor(hi_f))
        for j in range(lo, hi + 1):
            i = j % int(round(two_pi / angle_inc)) if (j < 0 or j >= beams) else j
            if i < 0 or i >= beams:
                continue
            a = yaw + angle_min + angle_inc * i
            dx = math.cos(a)
            dy = math.sin(a)
            if obstacles[k, 0] == 0.0:
                t = _ray_circle(x, y, dx, dy, obstacles[k, 1], obstacles[k, 2], obstacles[k, 3])
            else:
                t = _ray_box(x, y, dx, dy, obstacles[k, 1], obstacles[k, 2], obstacles[k, 3], obstacles[k, 4])
            if t < out[i]:
                out[i] = t
    for i in range(beams):
        if out[i] > range_max:
            out[i] = math.inf
        elif out[i] < range_min:
            out[i] = -math.inf


class Lidar:
    """Simulated 2D lidar bound to one static map; cast against spawned obstacles per scan."""

    def __init__(self, grid: StaticRayGrid, spec: LidarSpec | None = None) -> None:
        self.grid = grid
        self.spec = spec or LidarSpec()

    def scan(self, x: float, y: float, yaw: float, obstacles: np.ndarray, *, stamp_s: float = 0.0,
             rng: np.random.Generator | None = None) -> Scan:
        """Return one scan from the sensor pose; noise and dropout are drawn from ``rng``."""
        spec = self.spec
        out = np.empty(spec.beams)
        g = self.grid
        cast_scan(g.occupied, g.clearance_m, g.resolution, g.origin[0], g.origin[1], g.origin[2],
                  x, y, yaw, spec.angle_min_rad, spec.angle_increment_rad, spec.beams,
                  spec.range_min_m, spec.range_max_m, obstacles, out)
        if rng is not None and (spec.noise_std_m > 0.0 or spec.dropout_prob > 0.0):
            finite = np.isfinite(out)
            if spec.noise_std_m > 0.0:
                out[finite] += rng.normal(0.0, spec.noise_std_m, int(finite.sum()))
                np.clip(out, spec.range_min_m, None, out=out, where=finite)
            if spec.dropout_prob > 0.0:
                out[rng.random(spec.beams) < spec.dropout_prob] = np.inf
        return Scan(out, spec.angle_min_rad, spec.angle_increment_rad, spec.range_min_m, spec.range_max_m,
                    stamp_s)
