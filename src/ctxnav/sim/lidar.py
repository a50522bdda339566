"""A 2D lidar ray-cast against a static occupancy grid and spawned obstacles (numba-compiled)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy import ndimage

from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import OccupancyMap
from ctxnav.world.robot import LidarDescription
from ctxnav.world.scenario import Obstacle

SHAPE_CYLINDER = 0
SHAPE_BOX = 1
SHAPE_SEGMENT = 2  # an edge of a fixed box or polygon: half_size is its half length, yaw its direction
_SHAPES = {"cylinder": SHAPE_CYLINDER, "box": SHAPE_BOX, "segment": SHAPE_SEGMENT}


@dataclass(frozen=True, slots=True)
class LidarSpec:
    """Simulated lidar: the robot description's beams and ranges plus the simulator's noise settings.

    Noise and dropout are properties of the simulation, not of the robot, so they are not in the robot file.
    """

    beams: int = 720
    fov_rad: float = 1.5 * math.pi
    range_min_m: float = 0.05
    range_max_m: float = 25.0
    noise_std_m: float = 0.0
    dropout_prob: float = 0.0

    @classmethod
    def from_description(cls, lidar: LidarDescription, *, noise_std_m: float = 0.0,
                         dropout_prob: float = 0.0) -> LidarSpec:
        """Return the simulated lidar of a robot description's lidar with the given noise."""
        return cls(lidar.beams, lidar.fov_rad, lidar.range_min_m, lidar.range_max_m, noise_std_m, dropout_prob)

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
    """One laser scan, as sensor_msgs/LaserScan: ranges in metres, +inf for no return (REP 117).

    Bearings are relative to the lidar frame; ``origin`` is that frame's world pose when the scan was taken
    (None: the robot's base pose, e.g. a bag without tf).
    """

    ranges: np.ndarray
    angle_min_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    stamp_s: float = 0.0
    origin: Pose | None = None  # the lidar frame's world pose when the scan was taken (None: the robot pose)

    def angles(self) -> np.ndarray:
        """Return the bearing of every beam relative to the heading."""
        return self.angle_min_rad + self.angle_increment_rad * np.arange(self.ranges.size)


@dataclass(frozen=True, eq=False)
class StaticRayGrid:
    """The static map prepared for ray casting.

    Two exact casters share it: the boundary of the occupied cells merged into axis-aligned segments
    (fast on structured maps, cost independent of ray length), and grid marching with distance-field jumps
    (for maps whose boundary has too many segments, e.g. noisy SLAM maps). Both return the distance to the
    first occupied cell boundary along the beam.
    """

    occupied: np.ndarray  # uint8 (rows, cols), map frame
    clearance_m: np.ndarray  # float64 distance from each cell centre to the nearest occupied cell centre
    resolution: float
    origin: tuple[float, float, float]
    segments: np.ndarray  # (n, 5) [axis (0: y = c, 1: x = c), c, lo, hi, free side (+1 or -1)], map frame

    @classmethod
    def from_map(cls, grid_map: OccupancyMap) -> StaticRayGrid:
        """Build the ray grid of a map (distance field and boundary segments are computed once)."""
        occ = grid_map.occupied_mask()
        if occ.any():
            clearance = ndimage.distance_transform_edt(~occ) * grid_map.resolution
        else:
            clearance = np.full(occ.shape, 1e9)
        occ8 = np.ascontiguousarray(occ, dtype=np.uint8)
        return cls(occ8, np.ascontiguousarray(clearance), grid_map.resolution, grid_map.origin,
                   boundary_segments(occ8, grid_map.resolution))

    @property
    def use_segments(self) -> bool:
        """Whether the segment caster is used (the map boundary is compact enough)."""
        return self.segments.shape[0] <= MAX_SEGMENTS


MAX_SEGMENTS = 6000


def boundary_segments(occ: np.ndarray, res: float) -> np.ndarray:
    """Return the occupied cells' boundary facing free cells as merged axis-aligned segments (map frame)."""
    rows, cols = occ.shape
    padded = np.zeros((rows + 2, cols + 2), dtype=np.int8)
    padded[1:-1, 1:-1] = occ
    out: list[tuple[float, float, float, float, float]] = []
    # horizontal edges on the line y = r * res, between cell rows r - 1 and r
    diff_h = padded[1:, 1:-1] - padded[:-1, 1:-1]  # (rows + 1, cols): +1 occupied above / free below
    for r in range(rows + 1):
        for side in (1, -1):
            run = diff_h[r] == side
            for lo, hi in _runs(run):
                # side +1: occupied above, free below -> free side is -y
                out.append((0.0, r * res, lo * res, hi * res, -float(side)))
    diff_v = padded[1:-1, 1:] - padded[1:-1, :-1]  # (rows, cols + 1): +1 occupied right / free left
    for c in range(cols + 1):
        for side in (1, -1):
            run = diff_v[:, c] == side
            for lo, hi in _runs(run):
                out.append((1.0, c * res, lo * res, hi * res, -float(side)))
    return np.array(out, dtype=np.float64).reshape(-1, 5)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Return [start, end) index pairs of the True runs of a 1D mask."""
    if not mask.any():
        return []
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def pack_obstacles(obstacles: list[Obstacle]) -> np.ndarray:
    """Pack obstacles as float64 rows [shape, x, y, half_size, yaw, bounding_radius]."""
    out = np.zeros((len(obstacles), 6))
    for i, ob in enumerate(obstacles):
        out[i] = (_SHAPES[ob.shape], ob.x, ob.y, 0.5 * ob.size, ob.yaw, ob.radius)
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
def _cast_segments(segments, mx, my, heading, angle_min, angle_inc, beams, range_max, dirs, out):
    """Cast all beams against front-facing boundary segments (map frame); ``out`` holds the minima."""
    two_pi = 2.0 * math.pi
    base = heading + angle_min
    for k in range(segments.shape[0]):
        axis = segments[k, 0]
        c = segments[k, 1]
        lo = segments[k, 2]
        hi = segments[k, 3]
        side = segments[k, 4]
        if axis == 0.0:
            # horizontal: y = c; visible only from its free side
            off = my - c
            if off * side <= 0.0:
                continue
            nearest = min(max(mx, lo), hi) - mx
            if nearest * nearest + off * off > range_max * range_max:
                continue
            ax0 = lo - mx
            ay0 = c - my
            ax1 = hi - mx
            ay1 = c - my
        else:
            off = mx - c
            if off * side <= 0.0:
                continue
            nearest = min(max(my, lo), hi) - my
            if nearest * nearest + off * off > range_max * range_max:
                continue
            ax0 = c - mx
            ay0 = lo - my
            ax1 = c - mx
            ay1 = hi - my
        a0 = math.atan2(ay0, ax0) - base
        a1 = math.atan2(ay1, ax1) - base
        a0 -= two_pi * math.floor(a0 / two_pi)
        a1 -= two_pi * math.floor(a1 / two_pi)
        # the segment subtends less than pi; order its ends so that [first, first + span] is the arc
        span = a1 - a0
        if span < 0.0:
            span += two_pi
        if span > math.pi:
            a0 = a1
            span = two_pi - span
        # beam i points along i * angle_inc from the base; it lies on the arc either as is or one full turn
        # later (the arc starts in [0, 2 pi] and spans at most pi). Beam j of the next turn is not beam j - n
        # unless 2 pi is a whole number n of beam spacings, so each turn gets its own index range.
        for turn in (0.0, two_pi):
            j0 = max(int(math.ceil((a0 - turn) / angle_inc - 1e-9)), 0)
            j1 = min(int(math.floor((a0 + span - turn) / angle_inc + 1e-9)), beams - 1)
            for i in range(j0, j1 + 1):
                t = _ray_segment(axis, c, lo, hi, mx, my, dirs[i, 0], dirs[i, 1])
                if t < out[i]:
                    out[i] = t


@nb.njit(cache=True)
def _ray_segment(axis, c, lo, hi, ox, oy, dx, dy):
    """Return the distance along a unit ray to an axis-aligned segment (axis 0: y = c, 1: x = c), or inf."""
    if axis == 0.0:
        if abs(dy) < 1e-12:
            return math.inf
        t = (c - oy) / dy
        u = ox + t * dx
    else:
        if abs(dx) < 1e-12:
            return math.inf
        t = (c - ox) / dx
        u = oy + t * dy
    if t >= 0.0 and lo - 1e-9 <= u <= hi + 1e-9:
        return t
    return math.inf


# relative tolerance of the ray–circle discriminant (far above rounding, ~1e-12·r of lateral distance)
TANGENT_TOLERANCE = 1e-12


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
    # a tangent beam hits at the tangent point: rounding of the beam direction (a rotation recurrence) and of
    # b² − c leaves an exact tangent a few ulps either side of 0, so only a clearly negative value misses
    if disc < -TANGENT_TOLERANCE * (b * b + r * r) or b > 0.0:
        return math.inf
    return -b - math.sqrt(max(disc, 0.0))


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
def _ray_line(ox, oy, dx, dy, cx, cy, half, yaw):
    """Return the distance along a unit ray to a segment of half length ``half`` through (cx, cy) along yaw, or inf."""
    ux = math.cos(yaw)
    uy = math.sin(yaw)
    denom = dx * uy - dy * ux
    if abs(denom) < 1e-12:
        return math.inf  # a ray along a segment of no width grazes it
    wx = cx - ox
    wy = cy - oy
    t = (wx * uy - wy * ux) / denom
    u = (wx * dy - wy * dx) / denom
    if t >= 0.0 and abs(u) <= half + 1e-12:
        return t
    return math.inf


@nb.njit(cache=True)
def _hit_obstacle(obstacles, k, x, y, dirs, lo, hi, out):
    """Lower ``out[lo..hi]`` to the ranges of obstacle ``k`` along the world-frame beams ``dirs``."""
    for i in range(lo, hi + 1):
        dx = dirs[i, 0]
        dy = dirs[i, 1]
        if obstacles[k, 0] == 0.0:
            t = _ray_circle(x, y, dx, dy, obstacles[k, 1], obstacles[k, 2], obstacles[k, 3])
        elif obstacles[k, 0] == 2.0:
            t = _ray_line(x, y, dx, dy, obstacles[k, 1], obstacles[k, 2], obstacles[k, 3], obstacles[k, 4])
        else:
            t = _ray_box(x, y, dx, dy, obstacles[k, 1], obstacles[k, 2], obstacles[k, 3], obstacles[k, 4])
        if t < out[i]:
            out[i] = t


@nb.njit(cache=True)
def cast_scan(occ, clearance, segments, use_segments, res, map_ox, map_oy, map_yaw, x, y, yaw, angle_min,
              angle_inc, beams, range_min, range_max, obstacles, out):
    """Fill ``out`` with the ranges of one scan from pose (x, y, yaw) in the world frame."""
    cm = math.cos(map_yaw)
    sm = math.sin(map_yaw)
    # sensor origin in the map frame
    wx = x - map_ox
    wy = y - map_oy
    mx = cm * wx + sm * wy
    my = -sm * wx + cm * wy
    # beam directions: world frame in dirs[:, 0:2], map frame in dirs[:, 2:4]; rotating the fixed beam
    # offsets costs four products a beam instead of a cos and a sin
    dirs = np.empty((beams, 4))
    ch = math.cos(yaw + angle_min)
    sh = math.sin(yaw + angle_min)
    ci = math.cos(angle_inc)
    si = math.sin(angle_inc)
    for i in range(beams):
        if i % 64 == 0:
            # re-anchor the recurrence so rounding never accumulates
            ch = math.cos(yaw + angle_min + angle_inc * i)
            sh = math.sin(yaw + angle_min + angle_inc * i)
        dirs[i, 0] = ch
        dirs[i, 1] = sh
        dirs[i, 2] = cm * ch + sm * sh
        dirs[i, 3] = -sm * ch + cm * sh
        ch, sh = ch * ci - sh * si, sh * ci + ch * si
    if use_segments:
        for i in range(beams):
            out[i] = math.inf
        _cast_segments(segments, mx, my, yaw - map_yaw, angle_min, angle_inc, beams, range_max,
                       dirs[:, 2:4], out)
    else:
        for i in range(beams):
            out[i] = _cast_static(occ, clearance, res, mx, my, dirs[i, 2], dirs[i, 3], range_max)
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
            # the sensor is inside the bounding circle: every beam may hit
            _hit_obstacle(obstacles, k, x, y, dirs, 0, beams - 1, out)
            continue
        bearing = math.atan2(oy, ox) - yaw - angle_min
        bearing = bearing - two_pi * math.floor(bearing / two_pi)
        half_width = math.asin(bound / dist)
        # the arc [bearing - half_width, bearing + half_width] lies within (-pi / 2, 5 pi / 2): beams may see it a
        # turn earlier, as is, or a turn later (each turn has its own index range, see _cast_segments)
        for turn in (-two_pi, 0.0, two_pi):
            # the same slack as the segment caster's: a beam exactly tangent to the arc's end stays in range
            lo = max(int(math.ceil((bearing - half_width - turn) / angle_inc - 1e-9)), 0)
            hi = min(int(math.floor((bearing + half_width - turn) / angle_inc + 1e-9)), beams - 1)
            _hit_obstacle(obstacles, k, x, y, dirs, lo, hi, out)
    for i in range(beams):
        if out[i] > range_max:
            out[i] = math.inf
        elif out[i] < range_min:
            out[i] = -math.inf


class Lidar:
    """Simulated 2D lidar bound to one static map; cast against spawned obstacles per scan."""

    def __init__(self, grid: StaticRayGrid, spec: LidarSpec | None = None, *, method: str = "auto") -> None:
        if method not in ("auto", "segments", "grid"):
            raise ValueError(f"lidar method must be auto, segments or grid, got {method!r}")
        self.grid = grid
        self.spec = spec or LidarSpec()
        self._use_segments = grid.use_segments if method == "auto" else method == "segments"
        self._angle_min = self.spec.angle_min_rad
        self._angle_inc = self.spec.angle_increment_rad

    def scan(self, x: float, y: float, yaw: float, obstacles: np.ndarray, *, stamp_s: float = 0.0,
             rng: np.random.Generator | None = None) -> Scan:
        """Return one scan from the sensor's world pose (x, y, yaw); noise and dropout are drawn from ``rng``."""
        spec = self.spec
        out = np.empty(spec.beams)
        g = self.grid
        origin = g.origin
        cast_scan(g.occupied, g.clearance_m, g.segments, self._use_segments, g.resolution, origin[0], origin[1],
                  origin[2], x, y, yaw, self._angle_min, self._angle_inc, spec.beams, spec.range_min_m,
                  spec.range_max_m, obstacles, out)
        if rng is not None and (spec.noise_std_m > 0.0 or spec.dropout_prob > 0.0):
            finite = np.isfinite(out)
            if spec.noise_std_m > 0.0:
                out[finite] += rng.normal(0.0, spec.noise_std_m, int(finite.sum()))
                np.clip(out, spec.range_min_m, None, out=out, where=finite)
            if spec.dropout_prob > 0.0:
                out[rng.random(spec.beams) < spec.dropout_prob] = np.inf
        return Scan(out, self._angle_min, self._angle_inc, spec.range_min_m, spec.range_max_m, stamp_s,
                    Pose(x, y, yaw))
