"""Collision tests of the rectangular footprint against grid cells, cylinders and boxes (numba)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _rect_overlaps_square(x, y, c, s, hl, hw, qx, qy, qh):
    """Return whether a rotated rectangle overlaps an axis-aligned square (separating axis test)."""
    dx = qx - x
    dy = qy - y
    # axes of the square (world x and y)
    ex = abs(c) * hl + abs(s) * hw
    ey = abs(s) * hl + abs(c) * hw
    if abs(dx) > ex + qh or abs(dy) > ey + qh:
        return False
    # axes of the rectangle
    lx = c * dx + s * dy
    ly = -s * dx + c * dy
    proj = qh * (abs(c) + abs(s))
    if abs(lx) > hl + proj:
        return False
    return abs(ly) <= hw + proj


@nb.njit(cache=True)
def _rect_overlaps_box(x, y, c, s, hl, hw, bx, by, bh, byaw):
    """Return whether the footprint overlaps a rotated square box (separating axis test)."""
    bc = math.cos(byaw)
    bs = math.sin(byaw)
    dx = bx - x
    dy = by - y
    axes = ((c, s), (-s, c), (bc, bs), (-bs, bc))
    for ax, ay in axes:
        r1 = hl * abs(ax * c + ay * s) + hw * abs(-ax * s + ay * c)
        r2 = bh * abs(ax * bc + ay * bs) + bh * abs(-ax * bs + ay * bc)
        if abs(dx * ax + dy * ay) > r1 + r2:
            return False
    return True


@nb.njit(cache=True)
def _rect_overlaps_circle(x, y, c, s, hl, hw, cx, cy, r):
    """Return whether the footprint overlaps a circle."""
    dx = cx - x
    dy = cy - y
    lx = c * dx + s * dy
    ly = -s * dx + c * dy
    qx = min(max(lx, -hl), hl)
    qy = min(max(ly, -hw), hw)
    return (lx - qx) ** 2 + (ly - qy) ** 2 <= r * r


@nb.njit(cache=True)
def footprint_collides(occ, clearance, res, map_ox, map_oy, map_yaw, x, y, yaw, hl, hw, obstacles):
    """Return whether the footprint at (x, y, yaw) overlaps an occupied cell or a spawned obstacle."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    for k in range(obstacles.shape[0]):
        ox = obstacles[k, 1]
        oy = obstacles[k, 2]
        bound = obstacles[k, 5]
        if (ox - x) ** 2 + (oy - y) ** 2 > (bound + hl + hw) ** 2:
            continue
        if obstacles[k, 0] == 0.0:
            if _rect_overlaps_circle(x, y, c, s, hl, hw, ox, oy, obstacles[k, 3]):
                return True
        elif _rect_overlaps_box(x, y, c, s, hl, hw, ox, oy, obstacles[k, 3], obstacles[k, 4]):
            return True
    # static map in the map frame
    cm = math.cos(map_yaw)
    sm = math.sin(map_yaw)
    wx = x - map_ox
    wy = y - map_oy
    mx = cm * wx + sm * wy
    my = -sm * wx + cm * wy
    myaw = yaw - map_yaw
    mc = math.cos(myaw)
    ms = math.sin(myaw)
    rows, cols = occ.shape
    cx = int(math.floor(mx / res))
    cy = int(math.floor(my / res))
    radius = math.sqrt(hl * hl + hw * hw)
    if 0 <= cx < cols and 0 <= cy < rows and clearance[cy, cx] > radius + 1.5 * res:
        return False
    ext = int(math.ceil(radius / res)) + 1
    half = 0.5 * res
    for r in range(cy - ext, cy + ext + 1):
        for q in range(cx - ext, cx + ext + 1):
            if r < 0 or q < 0 or r >= rows or q >= cols:
                continue
            if occ[r, q] and _rect_overlaps_square(mx, my, mc, ms, hl, hw, (q + 0.5) * res,
                                                   (r + 0.5) * res, half):
                return True
    return False


def collides(grid, x: float, y: float, yaw: float, half_length: float, half_width: float,
             obstacles: np.ndarray) -> bool:
    """Return whether a footprint pose collides with a ``StaticRayGrid`` or packed obstacles."""
    return bool(footprint_collides(grid.occupied, grid.clearance_m, grid.resolution, grid.origin[0],
                                   grid.origin[1], grid.origin[2], x, y, yaw, half_length, half_width,
                                   obstacles))
