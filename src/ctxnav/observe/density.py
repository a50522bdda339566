"""The obstacle-density observer: occupied share of square windows of the local costmap.

A window is a square of side ``size_m`` aligned with the robot heading, either centred on the robot or
shifted forward so that its rear edge passes through the robot centre. It is sampled on a lattice of
the costmap resolution in the robot frame (sample centres at ``(k + ½)·step`` from the window edge,
``step = size / round(size / resolution)``); each sample is rotated into the world and looks up the
costmap cell that contains it. OD = occupied samples / all samples.

Occupied means ``cost > 0`` (lethal, inscribed or inflated, as in the replication) for a costmap_2d
``uint8`` grid, where 255 (NO_INFORMATION) is not occupied; for a ``nav_msgs/OccupancyGrid`` ``int8``
grid (0..100, -1 unknown) occupied means ``value > 0``. Samples that fall outside the costmap count as
free and stay in the denominator, like unknown space beyond a rolling window: the window always has the
same number of samples, so OD is comparable between steps.

When the windows share one lattice (every edge at a multiple of the resolution from the others, the
default 1-4 m centred and 1-2 m forward windows at 0.05 m), the union is sampled once and each window is
read from per-row prefix sums. On large lattices (0.01 m) runs of samples inside 64 x 64-cell super-blocks
or 16 x 16-cell blocks that are all free or all occupied are counted without looking each sample up (same
samples, same answer); the paper's and the exact densities of a step classify the blocks in one pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np

from ctxnav.nav.costmap import NO_INFORMATION, Costmap2D
from ctxnav.observe.errors import ObserverError

_ALIGN_TOL = 1e-6  # in lattice steps


@dataclass(frozen=True, slots=True)
class DensityWindow:
    """A square window of side ``size_m`` in the robot frame, centred or with its rear edge at the robot."""

    size_m: float
    forward: bool = False

    @property
    def name(self) -> str:
        """Column name: ``od_2m`` or ``od_front_2m``."""
        return f"od_front_{self.size_m:g}m" if self.forward else f"od_{self.size_m:g}m"

    @property
    def x_range_m(self) -> tuple[float, float]:
        """Extent along the heading (robot frame)."""
        return (0.0, self.size_m) if self.forward else (-0.5 * self.size_m, 0.5 * self.size_m)

    @property
    def y_range_m(self) -> tuple[float, float]:
        """Extent across the heading (robot frame)."""
        return -0.5 * self.size_m, 0.5 * self.size_m


@dataclass(frozen=True, slots=True, eq=False)
class _Lattice:
    """Sample lattice in the robot frame: samples at (x0 + (i+½)·step, y0 + (j+½)·step)."""

    x0: float
    y0: float
    step: float
    nx: int
    ny: int
    boxes: np.ndarray  # int64 (k, 4): [i0, i1, j0, j1) of each window in this lattice
    members: tuple[int, ...]  # window index of each box


def _near_int(value: float) -> int | None:
    """Return the nearest integer if ``value`` is within the alignment tolerance of it, else None."""
    k = round(value)
    return int(k) if abs(value - k) <= _ALIGN_TOL else None


def _build_lattices(windows: Sequence[DensityWindow], resolution: float) -> tuple[_Lattice, ...]:
    """Return one shared lattice if all windows align on the resolution, else one lattice per window."""
    x0 = min(w.x_range_m[0] for w in windows)
    y0 = min(w.y_range_m[0] for w in windows)
    boxes = []
    for w in windows:
        (xa, xb), (ya, yb) = w.x_range_m, w.y_range_m
        ends = [_near_int((v - o) / resolution) for v, o in ((xa, x0), (xb, x0), (ya, y0), (yb, y0))]
        if any(e is None for e in ends) or ends[1] <= ends[0] or ends[3] <= ends[2]:
            break
        boxes.append(ends)
    else:
        arr = np.array(boxes, dtype=np.int64)
        return (_Lattice(x0, y0, resolution, int(arr[:, 1].max()), int(arr[:, 3].max()), arr,
                         tuple(range(len(windows)))),)
    out = []
    for k, w in enumerate(windows):
        n = max(1, round(w.size_m / resolution))
        step = w.size_m / n
        out.append(_Lattice(w.x_range_m[0], w.y_range_m[0], step, n, n,
                            np.array([[0, n, 0, n]], dtype=np.int64), (k,)))
    return tuple(out)


@nb.njit(cache=True)
def lattice_counts(costs: np.ndarray, unknown: int, resolution: float, origin_x: float, origin_y: float,
                   x: float, y: float, yaw: float, x0: float, y0: float, step: float, nx: int, ny: int,
                   boxes: np.ndarray, cells: np.ndarray, prefix: np.ndarray, out: np.ndarray) -> None:
    """Count occupied samples of each box of a heading-aligned lattice into ``out``.

    ``cells`` (nx,) and ``prefix`` (nx + 1,) are int64 work arrays.
    """
    rows, cols = costs.shape
    flat = costs.ravel()
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / resolution
    # lattice steps expressed in cell units of the world grid
    di_x = c * step * inv
    di_y = s * step * inv
    f_cols = float(cols)
    f_rows = float(rows)
    n_boxes = boxes.shape[0]
    for k in range(n_boxes):
        out[k] = 0
    prefix[0] = 0
    for j in range(ny):
        v = y0 + (j + 0.5) * step
        u = x0 + 0.5 * step
        gx0 = (x + c * u - s * v - origin_x) * inv
        gy0 = (y + s * u + c * v - origin_y) * inv
        # two passes: branch-free cell indices first (the loop vectorises), then the lookups
        for i in range(nx):
            gx = gx0 + i * di_x
            gy = gy0 + i * di_y
            inside = (gx >= 0.0) & (gx < f_cols) & (gy >= 0.0) & (gy < f_rows)
            # non-negative, so truncation is floor; -1 marks a sample outside the grid
            cells[i] = int(gy) * cols + int(gx) if inside else -1
        acc = 0
        for i in range(nx):
            k = cells[i]
            if k >= 0:
                val = flat[k]
                acc += (val > 0) & (val != unknown)
            prefix[i + 1] = acc
        for k in range(n_boxes):
            if boxes[k, 2] <= j < boxes[k, 3]:
                out[k] += prefix[boxes[k, 1]] - prefix[boxes[k, 0]]


_BS = 4  # log2 of the side, in cells, of the blocks of ``lattice_counts_blocks``
_SBS = 6  # log2 of the side, in cells, of its super-blocks (4 x 4 blocks)
_BLOCKS_MIN_SAMPLES = 20_000  # below this many lattice samples the plain lookup is as fast


@nb.njit(cache=True)
def block_classes(costs: np.ndarray, unknown: int, out: np.ndarray) -> None:
    """Class of each block of cells: 0 all free, 1 all occupied, 2 mixed (edge blocks clipped)."""
    block_classes_pair(costs, unknown, unknown, out, out)


@nb.njit(cache=True)
def block_classes_pair(costs: np.ndarray, unknown_a: int, unknown_b: int, out_a: np.ndarray,
                       out_b: np.ndarray) -> None:
    """``block_classes`` of one grid for two "unknown" values in one pass (``out_b`` may be ``out_a``)."""
    rows, cols = costs.shape
    nbr = out_a.shape[0]
    nbc = out_a.shape[1]
    b = 1 << _BS
    # the constants in the grid's own type, so that the comparisons stay 8-bit and vectorise
    typed = np.empty(3, dtype=costs.dtype)
    typed[0] = 0
    typed[1] = unknown_a
    typed[2] = unknown_b
    zero = typed[0]
    ua = typed[1]
    ub = typed[2]
    sum_a = np.zeros(cols, dtype=np.uint8)
    sum_b = np.zeros(cols, dtype=np.uint8)
    for br in range(nbr):
        sum_a[:] = 0
        sum_b[:] = 0
        r0 = br * b
        r1 = min(rows, r0 + b)
        for r in range(r0, r1):
            row = costs[r]
            for c in range(cols):
                v = row[c]
                positive = v > zero
                sum_a[c] += np.uint8(positive & (v != ua))
                sum_b[c] += np.uint8(positive & (v != ub))
        for bc in range(nbc):
            c0 = bc * b
            c1 = min(cols, c0 + b)
            acc_a = 0
            acc_b = 0
            for c in range(c0, c1):
                acc_a += sum_a[c]
                acc_b += sum_b[c]
            n = (r1 - r0) * (c1 - c0)
            out_a[br, bc] = 0 if acc_a == 0 else (1 if acc_a == n else 2)
            out_b[br, bc] = 0 if acc_b == 0 else (1 if acc_b == n else 2)


@nb.njit(cache=True)
def super_classes(blocks: np.ndarray, out: np.ndarray) -> None:
    """Class of each super-block (4 x 4 blocks, edge ones clipped): its blocks' class when they all share one."""
    nbr, nbc = blocks.shape
    k = 1 << (_SBS - _BS)
    for sr in range(out.shape[0]):
        for sc in range(out.shape[1]):
            first = blocks[sr * k, sc * k]
            cls = first
            for br in range(sr * k, min(nbr, sr * k + k)):
                for bc in range(sc * k, min(nbc, sc * k + k)):
                    if blocks[br, bc] != first:
                        cls = 2
            out[sr, sc] = cls


@nb.njit(cache=True)
def lattice_counts_blocks(costs: np.ndarray, unknown: int, resolution: float, origin_x: float, origin_y: float,
                          x: float, y: float, yaw: float, x0: float, y0: float, step: float, nx: int, ny: int,
                          boxes: np.ndarray, prefix: np.ndarray, out: np.ndarray, blocks: np.ndarray,
                          supers: np.ndarray) -> None:
    """``lattice_counts`` with the same samples and answer, skipping runs of samples in uniform blocks.

    ``blocks`` (uint8, ceil(rows / 16) x ceil(cols / 16)) holds the grid's ``block_classes`` and ``supers``
    (ceil(rows / 64) x ceil(cols / 64)) their ``super_classes``: a run is as long as the uniform super-block,
    else the block, the sample lies in allows. A sample's grid
    coordinates are monotone in its index along a lattice row, so when the first and the last sample of a
    run lie in one all-free or all-occupied block, every sample between does too: the run is counted
    without looking its cells up. Samples in mixed blocks are looked up one by one, as in ``lattice_counts``.
    The running count is kept only at the boxes' edges (``prefix`` holds it per distinct edge), not per sample.
    """
    rows, cols = costs.shape
    flat = costs.ravel()
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / resolution
    di_x = c * step * inv
    di_y = s * step * inv
    f_cols = float(cols)
    f_rows = float(rows)
    n_boxes = boxes.shape[0]
    inv_x = 1.0 / abs(di_x) if di_x != 0.0 else 0.0
    inv_y = 1.0 / abs(di_y) if di_y != 0.0 else 0.0
    for k in range(n_boxes):
        out[k] = 0
    # the distinct box edges along a lattice row, ascending, and each box's two of them
    edges = np.unique(boxes[:, :2])
    n_edges = edges.size
    lo = np.searchsorted(edges, boxes[:, 0])
    hi = np.searchsorted(edges, boxes[:, 1])
    for j in range(ny):
        v = y0 + (j + 0.5) * step
        u = x0 + 0.5 * step
        gx0 = (x + c * u - s * v - origin_x) * inv
        gy0 = (y + s * u + c * v - origin_y) * inv
        acc = 0
        i = 0
        p = 0  # prefix[q] = occupied samples before index edges[q], for q < p
        while i < nx:
            while p < n_edges and edges[p] <= i:
                prefix[p] = acc
                p += 1
            gx = gx0 + i * di_x
            gy = gy0 + i * di_y
            inside = (gx >= 0.0) & (gx < f_cols) & (gy >= 0.0) & (gy < f_rows)
            if not inside:
                i += 1
                continue
            ix = int(gx)
            iy = int(gy)
            cls = supers[iy >> _SBS, ix >> _SBS]
            sh = _SBS
            if cls == 2:
                cls = blocks[iy >> _BS, ix >> _BS]
                sh = _BS
            # the last sample still inside this (super-)block (monotone in i, so the ends decide); a reciprocal
            # may undershoot by one sample, which only ends the run early
            bx0 = float((ix >> sh) << sh)
            by0 = float((iy >> sh) << sh)
            bx1 = min(bx0 + (1 << sh), f_cols)
            by1 = min(by0 + (1 << sh), f_rows)
            room = float(nx - 1 - i)
            if di_x > 0.0:
                room = min(room, (bx1 - gx) * inv_x)
            elif di_x < 0.0:
                room = min(room, (gx - bx0) * inv_x)
            if di_y > 0.0:
                room = min(room, (by1 - gy) * inv_y)
            elif di_y < 0.0:
                room = min(room, (gy - by0) * inv_y)
            e = i + int(room)
            while e > i:
                ex = gx0 + e * di_x
                ey = gy0 + e * di_y
                if (ex >= bx0) & (ex < bx1) & (ey >= by0) & (ey < by1):
                    break
                e -= 1
            if cls == 2:
                # a mixed block: every sample looked up, as in lattice_counts
                for t in range(i, e + 1):
                    if p < n_edges and edges[p] == t:
                        prefix[p] = acc
                        p += 1
                    val = flat[int(gy0 + t * di_y) * cols + int(gx0 + t * di_x)]
                    acc += (val > 0) & (val != unknown)
                i = e + 1
                continue
            # edges inside the run (edges[p] > i: the ones at i are recorded)
            while p < n_edges and edges[p] <= e:
                prefix[p] = acc + cls * (edges[p] - i)
                p += 1
            acc += cls * (e + 1 - i)
            i = e + 1
        while p < n_edges:
            prefix[p] = acc
            p += 1
        for k in range(n_boxes):
            if boxes[k, 2] <= j < boxes[k, 3]:
                out[k] += prefix[hi[k]] - prefix[lo[k]]


def _unknown_value(costs: np.ndarray) -> int:
    """Return the grid's "unknown" value (255 for costmap_2d uint8, -1 for OccupancyGrid int8)."""
    if costs.dtype == np.uint8:
        return NO_INFORMATION
    if costs.dtype == np.int8:
        return -1
    raise ObserverError(f"costmap costs must be uint8 (costmap_2d 0..255) or int8 (OccupancyGrid 0..100), "
                        f"got {costs.dtype}")


class DensitySampler:
    """Obstacle densities of a fixed set of windows at one costmap resolution (sample offsets precomputed)."""

    def __init__(self, windows: Sequence[DensityWindow], resolution: float) -> None:
        """Precompute the sample lattices of ``windows`` for a costmap of ``resolution`` metres per cell.

        Raises:
            ObserverError: if there are no windows, a size is not positive, or the resolution is not.
        """
        if not windows:
            raise ObserverError("DensitySampler needs at least one window")
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ObserverError(f"costmap resolution must be > 0 m, got {resolution!r}")
        for w in windows:
            if not (math.isfinite(w.size_m) and w.size_m > 0.0):
                raise ObserverError(f"density window size must be > 0 m, got {w.size_m!r}")
        self.windows = tuple(windows)
        self.resolution = float(resolution)
        self._lattices = _build_lattices(self.windows, self.resolution)
        self._cells = tuple(np.zeros(la.nx, dtype=np.int64) for la in self._lattices)
        self._prefixes = tuple(np.zeros(la.nx + 1, dtype=np.int64) for la in self._lattices)
        self._counts = tuple(np.zeros(la.boxes.shape[0], dtype=np.int64) for la in self._lattices)
        totals = np.zeros(len(self.windows))
        for la in self._lattices:
            for (i0, i1, j0, j1), k in zip(la.boxes, la.members, strict=True):
                totals[k] = (i1 - i0) * (j1 - j0)
        self._totals = totals
        # block and super-block classes (exact, then paper), sized to the grid on first use
        self._blocks: tuple[np.ndarray, ...] = ()

    @property
    def shared_lattice(self) -> bool:
        """Whether all windows are read from one sampled lattice."""
        return len(self._lattices) == 1

    def sample_counts(self) -> np.ndarray:
        """Return the number of samples of each window (the denominators)."""
        return self._totals.copy()

    def _block_grids(self, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return two sets of (block classes, super-block classes) work arrays for a grid of ``shape`` (rows, cols)."""
        want = (-(-shape[0] >> _BS), -(-shape[1] >> _BS))
        if not self._blocks or self._blocks[0].shape != want:
            supers = (-(-shape[0] >> _SBS), -(-shape[1] >> _SBS))
            self._blocks = (np.zeros(want, dtype=np.uint8), np.zeros(supers, dtype=np.uint8),
                            np.zeros(want, dtype=np.uint8), np.zeros(supers, dtype=np.uint8))
        return self._blocks

    def _grid(self, costs: np.ndarray, count_unknown: bool) -> tuple[np.ndarray, int]:
        """Return the grid to sample and the value that is not occupied besides 0."""
        if costs.ndim != 2:
            raise ObserverError(f"costmap costs must be 2-D [row, col], got shape {costs.shape}")
        unknown = _unknown_value(costs)
        if count_unknown:
            # every non-zero cell counts: int8 -1 reads 255 through a uint8 view, and 0 excludes nothing
            return costs.view(np.uint8), 0
        return costs, unknown

    def _uses_blocks(self) -> bool:
        """Whether the windows are counted by ``lattice_counts_blocks`` (one large shared lattice)."""
        return len(self._lattices) == 1 and self._lattices[0].nx * self._lattices[0].ny >= _BLOCKS_MIN_SAMPLES

    def _block_counts(self, costs: np.ndarray, unknown: int, origin_x: float, origin_y: float, x: float, y: float,
                      yaw: float, blocks: np.ndarray, supers: np.ndarray) -> np.ndarray:
        """Return the densities of the shared lattice from the grid's block classes."""
        la = self._lattices[0]
        counts = self._counts[0]
        lattice_counts_blocks(costs, unknown, self.resolution, origin_x, origin_y, x, y, yaw, la.x0, la.y0,
                              la.step, la.nx, la.ny, la.boxes, self._prefixes[0], counts, blocks, supers)
        return counts / self._totals

    def densities(self, costs: np.ndarray, origin_x: float, origin_y: float, x: float, y: float,
                  yaw: float, *, count_unknown: bool = False) -> np.ndarray:
        """Return the obstacle density of every window for a robot at (x, y, yaw).

        Args:
            costs: grid ``[row, col]`` (row 0 lowest y) at this sampler's resolution; uint8 costmap_2d
                costs or int8 OccupancyGrid values.
            origin_x: world x of the lower-left corner of cell (0, 0).
            origin_y: world y of that corner.
            x: robot x in the world frame.
            y: robot y.
            yaw: robot heading in radians.
            count_unknown: count every non-zero cell, unknown included (the paper's observer).

        Returns:
            float64 array, one density in [0, 1] per window, in the order of ``windows``.

        Raises:
            ObserverError: if the grid is not 2-D uint8/int8.
        """
        costs, unknown = self._grid(costs, count_unknown)
        if self._uses_blocks():
            blocks, supers, _, _ = self._block_grids(costs.shape)
            block_classes(costs, unknown, blocks)
            super_classes(blocks, supers)
            return self._block_counts(costs, unknown, origin_x, origin_y, x, y, yaw, blocks, supers)
        if len(self._lattices) == 1:
            # the shared lattice holds the windows in order: its counts are the numerators as they are
            la = self._lattices[0]
            counts = self._counts[0]
            lattice_counts(costs, unknown, self.resolution, origin_x, origin_y, x, y, yaw, la.x0, la.y0,
                           la.step, la.nx, la.ny, la.boxes, self._cells[0], self._prefixes[0], counts)
            return counts / self._totals
        out = np.empty(len(self.windows))
        for la, cells, prefix, counts in zip(self._lattices, self._cells, self._prefixes, self._counts,
                                             strict=True):
            lattice_counts(costs, unknown, self.resolution, origin_x, origin_y, x, y, yaw, la.x0, la.y0,
                           la.step, la.nx, la.ny, la.boxes, cells, prefix, counts)
            for k, member in enumerate(la.members):
                out[member] = counts[k]
        return out / self._totals

    def densities_pair(self, costs: np.ndarray, origin_x: float, origin_y: float, x: float, y: float, yaw: float,
                       paper_yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``densities(..., yaw)`` and ``densities(..., paper_yaw, count_unknown=True)`` of one grid.

        The same values as the two calls; on a large uint8 lattice both block classifications come from one
        pass over the grid.

        Raises:
            ObserverError: if the grid is not 2-D uint8/int8.
        """
        if not (self._uses_blocks() and costs.ndim == 2 and costs.dtype == np.uint8):
            return (self.densities(costs, origin_x, origin_y, x, y, yaw),
                    self.densities(costs, origin_x, origin_y, x, y, paper_yaw, count_unknown=True))
        blocks, supers, paper_blocks, paper_supers = self._block_grids(costs.shape)
        block_classes_pair(costs, NO_INFORMATION, 0, blocks, paper_blocks)
        super_classes(blocks, supers)
        super_classes(paper_blocks, paper_supers)
        return (self._block_counts(costs, NO_INFORMATION, origin_x, origin_y, x, y, yaw, blocks, supers),
                self._block_counts(costs, 0, origin_x, origin_y, x, y, paper_yaw, paper_blocks, paper_supers))

    def densities_in(self, costmap: Costmap2D, x: float, y: float, yaw: float) -> np.ndarray:
        """Return the window densities on a ``Costmap2D`` (its costs uint8, or int8 0..100).

        Raises:
            ObserverError: if the costmap resolution differs from the sampler's, or the grid is malformed.
        """
        if abs(costmap.resolution - self.resolution) > 1e-9 * self.resolution:
            raise ObserverError(f"costmap resolution {costmap.resolution} m differs from the sampler's "
                                f"{self.resolution} m")
        return self.densities(costmap.costs, costmap.origin_x, costmap.origin_y, x, y, yaw)


def obstacle_density(costmap: Costmap2D, x: float, y: float, yaw: float, size_m: float, *,
                     forward: bool = False) -> float:
    """Return the obstacle density of one heading-aligned window (convenience; builds a sampler).

    Args:
        costmap: local costmap (uint8 costmap_2d costs or int8 OccupancyGrid values).
        x: robot x in the world frame.
        y: robot y.
        yaw: robot heading in radians.
        size_m: window side in metres.
        forward: rear edge through the robot centre instead of centred on it.

    Returns:
        Occupied samples / all samples, in [0, 1].

    Raises:
        ObserverError: on a bad window size, resolution or grid.
    """
    sampler = DensitySampler([DensityWindow(size_m, forward)], costmap.resolution)
    return float(sampler.densities_in(costmap, x, y, yaw)[0])


def obstacle_density_numpy(costmap: Costmap2D, x: float, y: float, yaw: float, size_m: float, *,
                           forward: bool = False) -> float:
    """Return one window's density by direct numpy sampling (test oracle and benchmark baseline)."""
    w = DensityWindow(size_m, forward)
    n = max(1, round(size_m / costmap.resolution))
    step = size_m / n
    u = w.x_range_m[0] + (np.arange(n) + 0.5) * step
    v = w.y_range_m[0] + (np.arange(n) + 0.5) * step
    uu, vv = np.meshgrid(u, v)
    c, s = math.cos(yaw), math.sin(yaw)
    gx = (x + c * uu - s * vv - costmap.origin_x) / costmap.resolution
    gy = (y + s * uu + c * vv - costmap.origin_y) / costmap.resolution
    inside = (gx >= 0) & (gx < costmap.size_x) & (gy >= 0) & (gy < costmap.size_y)
    vals = costmap.costs[gy[inside].astype(np.int64), gx[inside].astype(np.int64)].astype(np.int64)
    unknown = _unknown_value(costmap.costs)
    return float(np.count_nonzero((vals > 0) & (vals != unknown)) / (n * n))
