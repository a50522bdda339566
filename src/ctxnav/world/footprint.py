"""The robot footprint: one polygon about ``base_link`` and every geometric question asked of it.

The simulator's contacts, the costmaps' footprint clearing and inscribed radius, DWA's obstacle critic,
the recovery behaviours, TEB's polygon model and the exact safety observer all use this module, so the
robot has one shape everywhere. The conventions are costmap_2d's (``footprint.cpp``, ``costmap_math.cpp``):
the polygon is given in the robot frame (REP 103: x forward, y left) about ``base_link``, which need not
be its centre; padding moves every vertex outwards along both axes; the inscribed radius is the distance
from ``base_link`` to the nearest edge and the circumscribed radius the distance to the farthest vertex.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from ctxnav.errors import CtxnavError

__all__ = ["Footprint", "FootprintError", "convex_fill_cells", "outline_cells", "point_polygon_distance",
           "polygon_overlaps_circle", "polygon_overlaps_polygon", "transform_polygon"]


class FootprintError(CtxnavError, ValueError):
    """A footprint polygon is open, degenerate, self-intersecting or not finite."""


@dataclass(frozen=True, eq=False)
class Footprint:
    """A simple polygon about ``base_link`` (metres, counter-clockwise vertices, last edge implied)."""

    vertices: np.ndarray

    def __post_init__(self) -> None:
        verts = _validated(self.vertices)
        verts.setflags(write=False)
        object.__setattr__(self, "vertices", verts)

    @classmethod
    def rectangle(cls, length_m: float, width_m: float, *, rear_m: float | None = None) -> Footprint:
        """Return an axis-aligned rectangle whose back lies ``rear_m`` behind ``base_link`` (default: centred)."""
        rear = 0.5 * length_m if rear_m is None else rear_m
        hw = 0.5 * width_m
        return cls(np.array([[-rear, -hw], [length_m - rear, -hw], [length_m - rear, hw], [-rear, hw]]))

    @classmethod
    def from_points(cls, points: Sequence[Sequence[float]]) -> Footprint:
        """Return the footprint of a ROS ``footprint`` list ``[[x, y], ...]`` (a repeated first point is dropped)."""
        try:
            arr = np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise FootprintError(f"footprint must be a list of [x, y] points ({err})") from err
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise FootprintError(f"footprint must be a list of [x, y] points, got shape {arr.shape}")
        if arr.shape[0] > 3 and np.array_equal(arr[0], arr[-1]):
            arr = arr[:-1]
        return cls(arr)

    def __len__(self) -> int:
        return int(self.vertices.shape[0])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Footprint) and np.array_equal(self.vertices, other.vertices)

    def __hash__(self) -> int:
        return hash(self.vertices.tobytes())

    def __repr__(self) -> str:
        return f"Footprint({self.vertices.round(4).tolist()})"

    @property
    def min_x(self) -> float:
        """Rearmost extent (negative behind ``base_link``), m."""
        return float(self.vertices[:, 0].min())

    @property
    def max_x(self) -> float:
        """Foremost extent, m."""
        return float(self.vertices[:, 0].max())

    @property
    def min_y(self) -> float:
        """Rightmost extent, m."""
        return float(self.vertices[:, 1].min())

    @property
    def max_y(self) -> float:
        """Leftmost extent, m."""
        return float(self.vertices[:, 1].max())

    @property
    def length_m(self) -> float:
        """Extent along x, m."""
        return self.max_x - self.min_x

    @property
    def width_m(self) -> float:
        """Extent along y, m."""
        return self.max_y - self.min_y

    @property
    def area_m2(self) -> float:
        """Polygon area, m²."""
        return abs(_signed_area(self.vertices))

    @property
    def inscribed_radius_m(self) -> float:
        """Distance from ``base_link`` to the nearest edge (costmap_2d's inscribed radius)."""
        return min(_segment_distance(0.0, 0.0, *a, *b) for a, b in self.edges())

    @property
    def circumscribed_radius_m(self) -> float:
        """Distance from ``base_link`` to the farthest vertex (costmap_2d's circumscribed radius)."""
        return float(np.hypot(self.vertices[:, 0], self.vertices[:, 1]).max())

    def edges(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Return the edges as (start, end) vertex pairs, the closing edge last."""
        v = self.vertices
        return [(v[i], v[(i + 1) % len(v)]) for i in range(len(v))]

    def padded(self, padding_m: float) -> Footprint:
        """Return the footprint grown by ``padding_m`` as costmap_2d's ``padFootprint`` does (per axis, by sign)."""
        if padding_m == 0.0:
            return self
        v = self.vertices
        return Footprint(v + padding_m * np.sign(v))

    def scaled(self, factor: float) -> Footprint:
        """Return the footprint scaled about ``base_link``."""
        return self if factor == 1.0 else Footprint(self.vertices * factor)

    def transformed(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Return the vertices (N, 2) in the world frame for the robot at (x, y, yaw)."""
        return transform_polygon(self.vertices, x, y, yaw)

    def contains(self, px: float, py: float) -> bool:
        """Return whether a point in the robot frame lies inside the polygon (or on its outline)."""
        return bool(point_polygon_distance(self.vertices, px, py) <= 0.0)

    def distance_to(self, px: float, py: float) -> float:
        """Return the signed distance of a robot-frame point to the outline (negative inside), m."""
        return float(point_polygon_distance(self.vertices, px, py))


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    length_sq = dx * dx + dy * dy
    t = 0.0 if length_sq == 0.0 else min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / length_sq))
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """Return whether segments ab and cd share a point (touching counts)."""

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    def on(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> bool:
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if ((o1 > 0) != (o2 > 0)) and ((o3 > 0) != (o4 > 0)) and o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return ((o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d)) or (o3 == 0 and on(c, d, a))
            or (o4 == 0 and on(c, d, b)))


def _validated(vertices: np.ndarray) -> np.ndarray:
    """Return the vertices as a counter-clockwise float64 (N, 2) copy, or raise ``FootprintError``."""
    v = np.array(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise FootprintError(f"footprint must be a list of [x, y] points, got shape {v.shape}")
    if v.shape[0] < 3:
        raise FootprintError(f"footprint is open: a polygon needs at least 3 points, got {v.shape[0]}")
    if not np.isfinite(v).all():
        raise FootprintError("footprint has a non-finite coordinate")
    n = v.shape[0]
    for i in range(n):
        if np.array_equal(v[i], v[(i + 1) % n]):
            raise FootprintError(f"footprint points {i} and {(i + 1) % n} coincide")
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # adjacent edges share a vertex
            if _segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                raise FootprintError(f"footprint is self-intersecting (edges {i} and {j} cross)")
    area = _signed_area(v)
    if abs(area) < 1e-9:
        raise FootprintError("footprint has no area (its points are collinear)")
    return v if area > 0 else v[::-1].copy()


# ---------------------------------------------------------------------------------------------------------
# compiled kernels (also callable from Python); polygons are (N, 2) float64 arrays, last edge implied


@numba.njit(cache=True)
def transform_polygon(vertices: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """Return robot-frame vertices moved to the pose (x, y, yaw)."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    out = np.empty_like(vertices)
    for i in range(vertices.shape[0]):
        vx = vertices[i, 0]
        vy = vertices[i, 1]
        out[i, 0] = x + c * vx - s * vy
        out[i, 1] = y + s * vx + c * vy
    return out


@numba.njit(cache=True)
def point_polygon_distance(poly: np.ndarray, px: float, py: float) -> float:
    """Return the signed distance of a point to a polygon's outline: negative inside, 0 on it."""
    n = poly.shape[0]
    best = np.inf
    inside = False
    for i in range(n):
        ax = poly[i, 0]
        ay = poly[i, 1]
        bx = poly[(i + 1) % n, 0]
        by = poly[(i + 1) % n, 1]
        dx = bx - ax
        dy = by - ay
        length_sq = dx * dx + dy * dy
        t = ((px - ax) * dx + (py - ay) * dy) / length_sq
        t = min(1.0, max(0.0, t))
        d = math.hypot(px - (ax + t * dx), py - (ay + t * dy))
        if d < best:
            best = d
        # even-odd crossing test of a ray towards +x
        if (ay > py) != (by > py):
            xc = ax + (py - ay) * dx / dy
            if px < xc:
                inside = not inside
    if best == 0.0:
        return 0.0
    return -best if inside else best


@numba.njit(cache=True)
def _segments_intersect(ax, ay, bx, by, cx, cy, dx, dy):
    """Return whether segments ab and cd share a point."""
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if o1 * o2 < 0.0 and o3 * o4 < 0.0:
        return True
    if o1 == 0.0 and min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by):
        return True
    if o2 == 0.0 and min(ax, bx) <= dx <= max(ax, bx) and min(ay, by) <= dy <= max(ay, by):
        return True
    if o3 == 0.0 and min(cx, dx) <= ax <= max(cx, dx) and min(cy, dy) <= ay <= max(cy, dy):
        return True
    return o4 == 0.0 and min(cx, dx) <= bx <= max(cx, dx) and min(cy, dy) <= by <= max(cy, dy)


@numba.njit(cache=True)
def polygon_overlaps_polygon(a: np.ndarray, b: np.ndarray) -> bool:
    """Return whether two polygons (same frame) share a point: crossing edges or one inside the other."""
    na = a.shape[0]
    nb = b.shape[0]
    for i in range(na):
        ax = a[i, 0]
        ay = a[i, 1]
        bx = a[(i + 1) % na, 0]
        by = a[(i + 1) % na, 1]
        for j in range(nb):
            if _segments_intersect(ax, ay, bx, by, b[j, 0], b[j, 1], b[(j + 1) % nb, 0], b[(j + 1) % nb, 1]):
                return True
    if point_polygon_distance(b, a[0, 0], a[0, 1]) <= 0.0:
        return True
    return point_polygon_distance(a, b[0, 0], b[0, 1]) <= 0.0


@numba.njit(cache=True)
def polygon_overlaps_circle(poly: np.ndarray, cx: float, cy: float, r: float) -> bool:
    """Return whether a polygon and a disc share a point."""
    return point_polygon_distance(poly, cx, cy) <= r


@numba.njit(cache=True)
def _line_cells(x0: int, y0: int, x1: int, y1: int, out: np.ndarray, count: int) -> int:
    """Append the cells of a Bresenham line (both ends included) to ``out``; return the new count."""
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    sx = 1 if x1 >= x0 else -1
    sy = 1 if y1 >= y0 else -1
    err = dx - dy
    x = x0
    y = y0
    while True:
        if count >= out.shape[0]:
            return count
        out[count, 0] = x
        out[count, 1] = y
        count += 1
        if x == x1 and y == y1:
            return count
        e2 = 2 * err
        if e2 > -dy:
            err -= dy
            x += sx
        if e2 < dx:
            err += dx
            y += sy


@numba.njit(cache=True)
def outline_cells(world_poly: np.ndarray, origin_x: float, origin_y: float, resolution: float) -> np.ndarray:
    """Return the (col, row) cells (K, 2) of a world polygon's outline, edge by edge (costmap_2d's polygonOutlineCells).

    Cells may lie outside a grid: callers clip. Vertices are mapped to cells by flooring.
    """
    n = world_poly.shape[0]
    cols = np.empty(n, dtype=np.int64)
    rows = np.empty(n, dtype=np.int64)
    total = 0
    for i in range(n):
        cols[i] = int(math.floor((world_poly[i, 0] - origin_x) / resolution))
        rows[i] = int(math.floor((world_poly[i, 1] - origin_y) / resolution))
    for i in range(n):
        j = (i + 1) % n
        total += max(abs(cols[j] - cols[i]), abs(rows[j] - rows[i])) + 1
    out = np.empty((total, 2), dtype=np.int64)
    count = 0
    for i in range(n):
        j = (i + 1) % n
        count = _line_cells(cols[i], rows[i], cols[j], rows[j], out, count)
    return out[:count]


@numba.njit(cache=True)
def convex_fill_cells(world_poly: np.ndarray, origin_x: float, origin_y: float, resolution: float) -> np.ndarray:
    """Return the (col, row) cells (K, 2) covered by a convex world polygon, outline included.

    As costmap_2d's convexFillCells: every column between the outline's leftmost and rightmost cell is
    filled between the outline's lowest and highest cell in that column.
    """
    cells = outline_cells(world_poly, origin_x, origin_y, resolution)
    c_lo = cells[:, 0].min()
    c_hi = cells[:, 0].max()
    width = c_hi - c_lo + 1
    lo = np.full(width, np.iinfo(np.int64).max, dtype=np.int64)
    hi = np.full(width, np.iinfo(np.int64).min, dtype=np.int64)
    for k in range(cells.shape[0]):
        i = cells[k, 0] - c_lo
        r = cells[k, 1]
        if r < lo[i]:
            lo[i] = r
        if r > hi[i]:
            hi[i] = r
    total = 0
    for i in range(width):
        if hi[i] >= lo[i]:
            total += hi[i] - lo[i] + 1
    out = np.empty((total, 2), dtype=np.int64)
    count = 0
    for i in range(width):
        for r in range(lo[i], hi[i] + 1):
            out[count, 0] = c_lo + i
            out[count, 1] = r
            count += 1
    return out
