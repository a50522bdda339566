"""Contact tests of the footprint polygon against grid cells, cylinders, boxes and segments (numba).

All geometry comes from ``ctxnav.world.footprint``: the footprint is the robot description's polygon
about ``base_link``, an occupied cell is a square polygon, a box a rotated square polygon and a cylinder
a disc, and a segment (an edge of a fixed box or polygon) a polygon of two vertices. Touching counts as
contact.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ctxnav.world.footprint import (
    point_polygon_distance,
    polygon_overlaps_circle,
    polygon_overlaps_polygon,
    transform_polygon,
)

# half the diagonal of a unit square: a point farther than this (times the side) from a square's centre
# cannot touch it
_HALF_DIAGONAL = 0.5 * math.sqrt(2.0)


@nb.njit(cache=True)
def _square(cx: float, cy: float, half: float, yaw: float, out: np.ndarray) -> np.ndarray:
    """Fill ``out`` (4, 2) with the counter-clockwise corners of a square rotated by ``yaw``."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    for i in range(4):
        lx = half if i == 1 or i == 2 else -half
        ly = half if i >= 2 else -half
        out[i, 0] = cx + c * lx - s * ly
        out[i, 1] = cy + s * lx + c * ly
    return out


@nb.njit(cache=True)
def _segment(cx: float, cy: float, half: float, yaw: float, out: np.ndarray) -> np.ndarray:
    """Fill ``out`` (2, 2) with the ends of a segment (a polygon of two vertices)."""
    dx = half * math.cos(yaw)
    dy = half * math.sin(yaw)
    out[0, 0] = cx - dx
    out[0, 1] = cy - dy
    out[1, 0] = cx + dx
    out[1, 1] = cy + dy
    return out


@nb.njit(cache=True)
def polygon_touches_grid(poly: np.ndarray, occ: np.ndarray, res: float) -> bool:
    """Return whether a polygon in grid coordinates (metres from the grid corner) touches an occupied cell."""
    rows, cols = occ.shape
    c0 = max(int(math.floor(poly[:, 0].min() / res)), 0)
    c1 = min(int(math.floor(poly[:, 0].max() / res)), cols - 1)
    r0 = max(int(math.floor(poly[:, 1].min() / res)), 0)
    r1 = min(int(math.floor(poly[:, 1].max() / res)), rows - 1)
    half = 0.5 * res
    reach = _HALF_DIAGONAL * res
    cell = np.empty((4, 2))
    for r in range(r0, r1 + 1):
        for q in range(c0, c1 + 1):
            if not occ[r, q]:
                continue
            qx = (q + 0.5) * res
            qy = (r + 0.5) * res
            d = point_polygon_distance(poly, qx, qy)
            if d <= 0.0:
                return True  # the cell centre is inside
            if d > reach:
                continue
            if polygon_overlaps_polygon(poly, _square(qx, qy, half, 0.0, cell)):
                return True
    return False


@nb.njit(cache=True)
def footprint_contact(occ, clearance, res, map_ox, map_oy, map_yaw, x, y, yaw, vertices, circumscribed,
                      obstacles):
    """Return whether the footprint polygon at (x, y, yaw) touches an occupied cell or a spawned obstacle.

    ``vertices`` is the polygon about ``base_link``; ``circumscribed`` its circumscribed radius, which
    lets far obstacles and poses far from walls (by the map's distance field) skip the exact test.
    """
    world = transform_polygon(vertices, x, y, yaw)
    box = np.empty((4, 2))
    seg = np.empty((2, 2))
    for k in range(obstacles.shape[0]):
        ox = obstacles[k, 1]
        oy = obstacles[k, 2]
        if (ox - x) ** 2 + (oy - y) ** 2 > (obstacles[k, 5] + circumscribed) ** 2:
            continue
        if obstacles[k, 0] == 0.0:
            if polygon_overlaps_circle(world, ox, oy, obstacles[k, 3]):
                return True
        elif obstacles[k, 0] == 2.0:
            if polygon_overlaps_polygon(world, _segment(ox, oy, obstacles[k, 3], obstacles[k, 4], seg)):
                return True
        elif polygon_overlaps_polygon(world, _square(ox, oy, obstacles[k, 3], obstacles[k, 4], box)):
            return True
    # static map: the pose in the map frame
    cm = math.cos(map_yaw)
    sm = math.sin(map_yaw)
    wx = x - map_ox
    wy = y - map_oy
    mx = cm * wx + sm * wy
    my = -sm * wx + cm * wy
    rows, cols = occ.shape
    cx = int(math.floor(mx / res))
    cy = int(math.floor(my / res))
    # the field is measured between cell centres: base_link may sit half a diagonal off its cell's centre
    # and the nearest occupied cell reaches half a diagonal towards it
    if 0 <= cx < cols and 0 <= cy < rows and clearance[cy, cx] > circumscribed + 1.5 * res:
        return False
    return polygon_touches_grid(transform_polygon(vertices, mx, my, yaw - map_yaw), occ, res)


def collides(grid, x: float, y: float, yaw: float, vertices: np.ndarray, circumscribed: float,
             obstacles: np.ndarray) -> bool:
    """Return whether a footprint pose touches a ``StaticRayGrid`` or packed obstacles."""
    return bool(footprint_contact(grid.occupied, grid.clearance_m, grid.resolution, grid.origin[0],
                                  grid.origin[1], grid.origin[2], x, y, yaw, vertices, circumscribed,
                                  obstacles))
