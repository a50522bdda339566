"""Costmaps with costmap_2d semantics: a master grid of 0..255 costs fed by layers."""

from __future__ import annotations

import numpy as np

FREE_SPACE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255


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
