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
read from per-row prefix sums. On large lattices (0.01 m) a rectangle of samples whose cells span a
rectangle of 8 x 8-cell blocks that are all free or all occupied (summed-area tables over the block
classes tell) is counted without looking each sample up (same samples, same answer); the paper's and the
exact densities of a step classify the blocks in one pass over the blocks their two lattices can reach.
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


# log2 of the side, in cells, of the blocks of ``lattice_counts_sat``: 8 x 8 blocks find uniform ground closer to
# the obstacles' edges than 16 x 16 (about a third fewer lookups), and a block's 8 column sums are one 64-bit word
_BS = 3  # ``block_sats_pair`` reads 2**_BS column sums as one uint64: the side must stay 8
_LEAF = 64  # a mixed rectangle of at most this many samples is looked up sample by sample, not halved
_SAT_MIN_SAMPLES = 20_000  # below this many lattice samples the plain lookup is as fast
_LANE = 16  # bits of each of the four block counts packed in a ``block_sats`` entry
_STACK = 96  # rectangles pending in ``lattice_counts_sat`` (depth first: one more per halving, log2 of the samples)


@nb.njit(cache=True)
def block_sats(costs: np.ndarray, unknown: int, out: np.ndarray) -> None:
    """Summed-area tables of the grid's all-free and all-occupied blocks of 8 x 8 cells, packed in ``out``.

    ``out`` is uint64 (nbr + 1, nbc + 1) with nbr = ceil(rows / 8), nbc = ceil(cols / 8); edge blocks are
    clipped to the grid. ``out[r, c]`` holds four 16-bit counts of the blocks in block rows < r and columns
    < c (``_LANE`` bits each, lowest first): free and occupied for ``unknown``, then the same two again
    (``block_sats_pair`` with both values ``unknown``). The entries wrap modulo 2**64; a rectangle's
    differences are exact while each of its counts stays below 2**16 (``lattice_counts_sat``).
    """
    block_sats_pair(costs, unknown, unknown, out)


@nb.njit(cache=True)
def block_sats_pair(costs: np.ndarray, unknown_a: int, unknown_b: int, out: np.ndarray) -> None:
    """``block_sats`` of one grid for two "unknown" values in one pass over it (``unknown_a`` in the low lanes)."""
    block_sats_window(costs, unknown_a, unknown_b, out, 0, out.shape[0] - 1, 0, out.shape[1] - 1)


@nb.njit(cache=True)
def block_sats_window(costs: np.ndarray, unknown_a: int, unknown_b: int, out: np.ndarray, br0: int, br1: int,
                      bc0: int, bc1: int) -> None:
    """``block_sats_pair`` valid for the rectangles of blocks within block rows [br0, br1) and columns [bc0, bc1).

    Only those blocks are classified (the blocks outside count in neither class), so the tables answer a
    rectangle of blocks inside the window as ``block_sats_pair`` does; their entries outside
    ``[br0, br1] x [bc0, bc1]`` are left as they were.
    """
    rows, cols = costs.shape
    b = 1 << _BS
    # the constants in the grid's own type, so that the comparisons stay 8-bit and vectorise
    typed = np.empty(3, dtype=costs.dtype)
    typed[0] = 0
    typed[1] = unknown_a
    typed[2] = unknown_b
    zero = typed[0]
    ua = typed[1]
    ub = typed[2]
    # per column: occupied cells in this block row (<= 8); a block of 8 whole columns reads its 8 sums as one
    # 64-bit word (0: all free, 8 rows x 0x0101...01: all occupied), the clipped last block column one by one
    whole = cols >> _BS
    nbc = out.shape[1] - 1
    sum_a = np.zeros(nbc * b, dtype=np.uint8)
    sum_b = np.zeros(nbc * b, dtype=np.uint8)
    words_a = sum_a.view(np.uint64)
    words_b = sum_b.view(np.uint64)
    if br0 >= br1 or bc0 >= bc1:
        return
    c_lo = bc0 * b
    c_hi = min(cols, bc1 * b)
    for bc in range(bc0, bc1 + 1):
        out[br0, bc] = 0
    # the window's columns as slices indexed from 0: an index known to be non-negative needs no wraparound
    # check, so the comparisons vectorise
    span_a = sum_a[c_lo:c_hi]
    span_b = sum_b[c_lo:c_hi]
    width = c_hi - c_lo
    n_blocks = bc1 - bc0
    n_whole = max(0, min(bc1, whole) - bc0)
    incs = np.empty(n_blocks, dtype=np.uint64)
    whole_a = words_a[bc0:bc0 + n_whole]
    whole_b = words_b[bc0:bc0 + n_whole]
    lane_full_a = np.uint64(_LANE)
    lane_free_b = np.uint64(2 * _LANE)
    lane_full_b = np.uint64(3 * _LANE)
    for br in range(br0, br1):
        span_a[:] = 0
        span_b[:] = 0
        r0 = br * b
        r1 = min(rows, r0 + b)
        for r in range(r0, r1):
            row = costs[r, c_lo:c_hi]
            for c in range(width):
                v = row[c]
                positive = v > zero
                span_a[c] += np.uint8(positive & (v != ua))
                span_b[c] += np.uint8(positive & (v != ub))
        out[br + 1, bc0] = 0
        n_rows = r1 - r0
        full_word = np.uint64(n_rows) * np.uint64(0x0101010101010101)
        # each block's classes as one increment of the four 16-bit lanes (the whole blocks in a loop of their own,
        # without branches, so that it vectorises), then the row's running sums added to the row above
        for k in range(n_whole):
            wa = whole_a[k]
            wb = whole_b[k]
            incs[k] = (np.uint64(wa == 0) | (np.uint64(wa == full_word) << lane_full_a)
                       | (np.uint64(wb == 0) << lane_free_b) | (np.uint64(wb == full_word) << lane_full_b))
        for bc in range(bc0 + n_whole, bc1):
            c0 = bc * b
            c1 = min(cols, c0 + b)
            acc_a = 0
            acc_b = 0
            for c in range(c0, c1):
                acc_a += sum_a[c]
                acc_b += sum_b[c]
            n = n_rows * (c1 - c0)
            incs[bc - bc0] = (np.uint64(acc_a == 0) | (np.uint64(acc_a == n) << lane_full_a)
                              | (np.uint64(acc_b == 0) << lane_free_b) | (np.uint64(acc_b == n) << lane_full_b))
        above = out[br, bc0 + 1:bc1 + 1]
        below = out[br + 1, bc0 + 1:bc1 + 1]
        run = np.uint64(0)
        for k in range(n_blocks):
            run += incs[k]
            below[k] = above[k] + run


@nb.njit(cache=True)
def lattice_cell_bounds(resolution: float, origin_x: float, origin_y: float, x: float, y: float, yaw: float,
                        x0: float, y0: float, step: float, nx: int, ny: int) -> tuple[float, float, float, float]:
    """Return the least and greatest grid x and y (cell units) of a lattice's samples (``lattice_counts_sat``'s).

    Its four corner samples by the same expressions: a sample's coordinates are monotone in its row and its
    column, so the corners bound every sample.
    """
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / resolution
    di_x = c * step * inv
    di_y = s * step * inv
    u = x0 + 0.5 * step
    lo_x = lo_y = math.inf
    hi_x = hi_y = -math.inf
    for j in (0, ny - 1):
        v = y0 + (j + 0.5) * step
        row_x = (x + c * u - s * v - origin_x) * inv
        row_y = (y + s * u + c * v - origin_y) * inv
        for i in (0, nx - 1):
            gx = row_x + i * di_x
            gy = row_y + i * di_y
            lo_x = min(lo_x, gx)
            hi_x = max(hi_x, gx)
            lo_y = min(lo_y, gy)
            hi_y = max(hi_y, gy)
    return lo_x, hi_x, lo_y, hi_y


@nb.njit(cache=True)
def _block_span(lo: float, hi: float, cells: int) -> tuple[int, int]:
    """Return the blocks [b0, b1) that hold the cells in [0, cells) with a coordinate in [lo, hi] (may be empty)."""
    if not (hi >= 0.0 and lo < cells):
        return 0, 0
    return int(max(lo, 0.0)) >> _BS, (int(min(hi, cells - 1.0)) >> _BS) + 1


@nb.njit(cache=True, inline="always")
def _put_rect(stack: np.ndarray, k: int, i0: int, i1: int, j0: int, j1: int) -> None:
    """Write the rectangle of samples [i0, i1) x [j0, j1) into slot ``k`` of ``lattice_counts_sat``'s stack."""
    stack[k, 0] = i0
    stack[k, 1] = i1
    stack[k, 2] = j0
    stack[k, 3] = j1


@nb.njit(cache=True)
def _occupied_table(costs: np.ndarray, unknown: int) -> np.ndarray:
    """Return 1 or 0 for every byte of a grid cell: whether the value it holds is occupied (> 0, not ``unknown``)."""
    # one table load per sample instead of two comparisons; the bytes read as the grid's own type
    values = np.empty(256, dtype=costs.dtype)
    raw = values.view(np.uint8)
    for q in range(256):
        raw[q] = q
    table = np.empty(256, dtype=np.int64)
    for q in range(256):
        val = values[q]
        table[q] = (val > 0) & (val != unknown)
    return table


@nb.njit(cache=True)
def lattice_counts_sat(costs: np.ndarray, unknown: int, resolution: float, origin_x: float, origin_y: float,
                       x: float, y: float, yaw: float, x0: float, y0: float, step: float, nx: int, ny: int,
                       boxes: np.ndarray, out: np.ndarray, sats: np.ndarray, lanes: int) -> None:
    """``lattice_counts`` with the same samples and answer, counting rectangles of samples in uniform blocks at once.

    ``sats`` holds the grid's ``block_sats`` (``block_sats_pair``), whose tables for ``unknown`` are its first
    (``lanes`` 0) or its second two lanes (``lanes`` 1). The lattice is cut at the boxes' edges into rectangles of
    samples; a rectangle is counted in one step when the blocks of its four corner samples span a rectangle
    of blocks that are all free or all occupied. A sample's grid coordinates are computed as in
    ``lattice_counts`` and are monotone in its column and in its row index (each rounding step is), so every
    sample of the rectangle lies between its corners: same samples, same answer. Otherwise the rectangle is
    halved across its longer side (depth first), and one of at most ``_LEAF`` samples, or one whose blocks
    hold no uniform block (nor then can its halves'), is looked up sample by sample as in
    ``lattice_counts``; so is a small rectangle with a corner off the grid.
    """
    rows, cols = costs.shape
    # the cells as bytes, so that a cell's value indexes ``occupied`` (int8 -1 reads 255)
    flat = costs.ravel().view(np.uint8)
    occupied = _occupied_table(costs, unknown)
    c = math.cos(yaw)
    s = math.sin(yaw)
    inv = 1.0 / resolution
    # lattice steps expressed in cell units of the world grid
    di_x = c * step * inv
    di_y = s * step * inv
    f_cols = float(cols)
    f_rows = float(rows)
    n_boxes = boxes.shape[0]
    # each lattice row's first sample, by the expressions of lattice_counts (the same cells)
    row_x = np.empty(ny)
    row_y = np.empty(ny)
    u = x0 + 0.5 * step
    for j in range(ny):
        v = y0 + (j + 0.5) * step
        row_x[j] = (x + c * u - s * v - origin_x) * inv
        row_y[j] = (y + s * u + c * v - origin_y) * inv
    # each lattice column's offset from its row's first sample (the same products as ``i * di_x``)
    col_x = np.empty(nx)
    col_y = np.empty(nx)
    for i in range(nx):
        col_x[i] = i * di_x
        col_y[i] = i * di_y
    # the distinct box edges along a row (x) and a column (y), ascending, and each box's four of them
    edges_x = np.unique(boxes[:, :2])
    edges_y = np.unique(boxes[:, 2:])
    n_x = edges_x.size - 1
    n_y = edges_y.size - 1
    # this lattice's two counts of a rectangle's packed entry: the free blocks at `free_at`, the full ones above
    free_at = np.uint64(2 * _LANE * lanes)
    full_at = np.uint64(2 * _LANE * lanes + _LANE)
    lane_mask = np.uint64((1 << _LANE) - 1)
    cut = np.zeros(n_y * n_x, dtype=np.int64)  # each cut rectangle's count
    stack = np.empty((_STACK, 4), dtype=np.int64)
    for p in range(n_y):
        for q in range(n_x):
            _put_rect(stack, 0, edges_x[q], edges_x[q + 1], edges_y[p], edges_y[p + 1])
            sp = 1
            acc = 0
            while sp > 0:
                sp -= 1
                i0 = stack[sp, 0]
                i1 = stack[sp, 1]
                j0 = stack[sp, 2]
                j1 = stack[sp, 3]
                area = (i1 - i0) * (j1 - j0)
                # the corner samples' grid coordinates bound every sample's (monotone in i and in j)
                ax = row_x[j0] + i0 * di_x
                bx = row_x[j0] + (i1 - 1) * di_x
                cx = row_x[j1 - 1] + i0 * di_x
                dx = row_x[j1 - 1] + (i1 - 1) * di_x
                ay = row_y[j0] + i0 * di_y
                by = row_y[j0] + (i1 - 1) * di_y
                cy = row_y[j1 - 1] + i0 * di_y
                dy = row_y[j1 - 1] + (i1 - 1) * di_y
                lo_x = min(min(ax, bx), min(cx, dx))
                hi_x = max(max(ax, bx), max(cx, dx))
                lo_y = min(min(ay, by), min(cy, dy))
                hi_y = max(max(ay, by), max(cy, dy))
                inside = (lo_x >= 0.0) & (hi_x < f_cols) & (lo_y >= 0.0) & (hi_y < f_rows)
                look_up = False
                if inside:
                    # non-negative, so truncation is floor (the cells of lattice_counts)
                    bx0 = int(lo_x) >> _BS
                    by0 = int(lo_y) >> _BS
                    bx1 = int(hi_x) >> _BS
                    by1 = int(hi_y) >> _BS
                    blocks = (bx1 - bx0 + 1) * (by1 - by0 + 1)
                    # the rectangle of blocks' four counts at once, exact in each lane below 2**16 blocks (in a
                    # larger rectangle a lane may wrap, but it stays below ``blocks``: never a uniform verdict,
                    # and a rectangle looked up is exact whatever the counts)
                    d = sats[by1 + 1, bx1 + 1] - sats[by0, bx1 + 1] - sats[by1 + 1, bx0] + sats[by0, bx0]
                    n_free = np.int64((d >> free_at) & lane_mask)
                    if n_free == blocks:
                        continue
                    n_full = np.int64((d >> full_at) & lane_mask)
                    if n_full == blocks:
                        acc += area
                        continue
                    # the halves' blocks are among these: with no uniform block here, halving cannot find one
                    look_up = area <= _LEAF or (n_free == 0 and n_full == 0)
                elif (hi_x < 0.0) | (lo_x >= f_cols) | (hi_y < 0.0) | (lo_y >= f_rows):
                    continue  # wholly off the grid: free
                else:
                    look_up = area <= _LEAF
                if look_up:
                    for j in range(j0, j1):
                        gxr = row_x[j]
                        gyr = row_y[j]
                        if inside:
                            for t in range(i0, i1):
                                # an unsigned index needs no wraparound check
                                acc += occupied[flat[np.uint64(int(gyr + col_y[t]) * cols + int(gxr + col_x[t]))]]
                        else:
                            for t in range(i0, i1):
                                gx = gxr + col_x[t]
                                gy = gyr + col_y[t]
                                if (gx >= 0.0) & (gx < f_cols) & (gy >= 0.0) & (gy < f_rows):
                                    acc += occupied[flat[np.uint64(int(gy) * cols + int(gx))]]
                    continue
                # halve across the longer side; the first half is taken next
                if i1 - i0 >= j1 - j0:
                    m = (i0 + i1) >> 1
                    _put_rect(stack, sp, m, i1, j0, j1)
                    _put_rect(stack, sp + 1, i0, m, j0, j1)
                else:
                    m = (j0 + j1) >> 1
                    _put_rect(stack, sp, i0, i1, m, j1)
                    _put_rect(stack, sp + 1, i0, i1, j0, m)
                sp += 2
            cut[p * n_x + q] = acc
    lo_i = np.searchsorted(edges_x, boxes[:, 0])
    hi_i = np.searchsorted(edges_x, boxes[:, 1])
    lo_j = np.searchsorted(edges_y, boxes[:, 2])
    hi_j = np.searchsorted(edges_y, boxes[:, 3])
    for k in range(n_boxes):
        total = 0
        for p in range(lo_j[k], hi_j[k]):
            for q in range(lo_i[k], hi_i[k]):
                total += cut[p * n_x + q]
        out[k] = total


@nb.njit(cache=True)
def density_pair_counts(costs: np.ndarray, resolution: float, origin_x: float, origin_y: float, x: float, y: float,
                        yaw: float, paper_yaw: float, x0: float, y0: float, step: float, nx: int, ny: int,
                        boxes: np.ndarray, out: np.ndarray, paper_out: np.ndarray, sats: np.ndarray) -> None:
    """Count a uint8 grid's exact (at ``yaw``) and paper (unknown counted, at ``paper_yaw``) samples of a lattice.

    ``lattice_counts_sat`` twice, the block tables of both from one pass over only the blocks that the two
    lattices' samples can fall in (``lattice_cell_bounds``); no rectangle of samples reaches beyond them.
    """
    rows, cols = costs.shape
    a = lattice_cell_bounds(resolution, origin_x, origin_y, x, y, yaw, x0, y0, step, nx, ny)
    p = lattice_cell_bounds(resolution, origin_x, origin_y, x, y, paper_yaw, x0, y0, step, nx, ny)
    bc0, bc1 = _block_span(min(a[0], p[0]), max(a[1], p[1]), cols)
    br0, br1 = _block_span(min(a[2], p[2]), max(a[3], p[3]), rows)
    block_sats_window(costs, NO_INFORMATION, 0, sats, br0, br1, bc0, bc1)
    lattice_counts_sat(costs, NO_INFORMATION, resolution, origin_x, origin_y, x, y, yaw, x0, y0, step, nx, ny,
                       boxes, out, sats, 0)
    lattice_counts_sat(costs, 0, resolution, origin_x, origin_y, x, y, paper_yaw, x0, y0, step, nx, ny, boxes,
                       paper_out, sats, 1)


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
        self._pair_counts = (np.zeros(len(self.windows), dtype=np.int64), np.zeros(len(self.windows), dtype=np.int64))
        totals = np.zeros(len(self.windows))
        for la in self._lattices:
            for (i0, i1, j0, j1), k in zip(la.boxes, la.members, strict=True):
                totals[k] = (i1 - i0) * (j1 - j0)
        self._totals = totals
        # packed summed-area tables of the block classes (exact, then paper), sized to the grid on first use
        self._sats = np.zeros((0, 0), dtype=np.uint64)

    @property
    def shared_lattice(self) -> bool:
        """Whether all windows are read from one sampled lattice."""
        return len(self._lattices) == 1

    def sample_counts(self) -> np.ndarray:
        """Return the number of samples of each window (the denominators)."""
        return self._totals.copy()

    def _sat_grid(self, shape: tuple[int, ...]) -> np.ndarray:
        """Return the ``block_sats`` work array for a grid of ``shape`` (rows, cols)."""
        want = (-(-shape[0] >> _BS) + 1, -(-shape[1] >> _BS) + 1)
        if self._sats.shape != want:
            self._sats = np.zeros(want, dtype=np.uint64)
        return self._sats

    def _grid(self, costs: np.ndarray, count_unknown: bool) -> tuple[np.ndarray, int]:
        """Return the grid to sample and the value that is not occupied besides 0."""
        if costs.ndim != 2:
            raise ObserverError(f"costmap costs must be 2-D [row, col], got shape {costs.shape}")
        unknown = _unknown_value(costs)
        if count_unknown:
            # every non-zero cell counts: int8 -1 reads 255 through a uint8 view, and 0 excludes nothing
            return costs.view(np.uint8), 0
        return costs, unknown

    def _uses_sats(self) -> bool:
        """Whether the windows are counted by ``lattice_counts_sat`` (one large shared lattice)."""
        return len(self._lattices) == 1 and self._lattices[0].nx * self._lattices[0].ny >= _SAT_MIN_SAMPLES

    def _sat_counts(self, costs: np.ndarray, unknown: int, origin_x: float, origin_y: float, x: float, y: float,
                    yaw: float, sats: np.ndarray) -> np.ndarray:
        """Return the densities of the shared lattice from the grid's block-class tables."""
        la = self._lattices[0]
        counts = self._counts[0]
        lattice_counts_sat(costs, unknown, self.resolution, origin_x, origin_y, x, y, yaw, la.x0, la.y0,
                           la.step, la.nx, la.ny, la.boxes, counts, sats, 0)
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
        if self._uses_sats():
            sats = self._sat_grid(costs.shape)
            block_sats(costs, unknown, sats)
            return self._sat_counts(costs, unknown, origin_x, origin_y, x, y, yaw, sats)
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
        pass over the blocks the two lattices can reach (``density_pair_counts``).

        Raises:
            ObserverError: if the grid is not 2-D uint8/int8.
        """
        if not (self._uses_sats() and costs.ndim == 2 and costs.dtype == np.uint8):
            return (self.densities(costs, origin_x, origin_y, x, y, yaw),
                    self.densities(costs, origin_x, origin_y, x, y, paper_yaw, count_unknown=True))
        sats = self._sat_grid(costs.shape)
        la = self._lattices[0]
        counts, paper_counts = self._pair_counts
        density_pair_counts(costs, self.resolution, origin_x, origin_y, x, y, yaw, paper_yaw, la.x0, la.y0, la.step,
                            la.nx, la.ny, la.boxes, counts, paper_counts, sats)
        return counts / self._totals, paper_counts / self._totals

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
