"""Planar geometry: poses, angles and rotated rectangles (the robot footprint is ``ctxnav.world.footprint``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position in metres, yaw in radians (REP 103, counter-clockwise)."""

    x: float
    y: float
    yaw: float = 0.0

    def as_array(self) -> np.ndarray:
        """Return the pose as a float64 array [x, y, yaw]."""
        return np.array([self.x, self.y, self.yaw], dtype=np.float64)

    def distance_to(self, other: Pose) -> float:
        """Return the Euclidean distance to another pose in metres."""
        return math.hypot(other.x - self.x, other.y - self.y)


def footprint_corners(x: float, y: float, yaw: float, half_length: float, half_width: float) -> np.ndarray:
    """Return the corners (4, 2) of a rectangle centred at (x, y) rotated by yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[half_length, half_width], [-half_length, half_width],
                      [-half_length, -half_width], [half_length, -half_width]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([x, y])
