"""Numba kernels of the TEB planner: distance field, penalty rows with Jacobians, banded LM, band resize.

The optimisation vector interleaves the band as ``[x0, y0, θ0, Δt0, x1, y1, θ1, Δt1, ..., x_{n-1}, y_{n-1},
θ_{n-1}]`` (length ``4n - 1``), so every penalty touches one contiguous window of at most ``WINDOW``
variables and the normal matrix ``JᵀJ`` is banded with half-bandwidth ``WINDOW - 1``.

Each penalty is stored as one row: its weighted residual ``r = sqrt(weight) · e`` (so ``r² = weight · e²``,
teb_local_planner's ``eᵀΩe``), the index of the first variable of its window and the ``WINDOW`` partial
derivatives of ``r`` over that window.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba.extending import overload

from ctxnav.world.footprint import point_polygon_distance

WINDOW = 11  # pose, Δt, pose, Δt, pose: the widest penalty (acceleration)
BANDWIDTH = WINDOW - 1
FAR_M = 100.0  # distance reported where the field has no obstacle at all

# indices into the parameter vector handed to the kernels
P_MAX_VEL_X = 0
P_MAX_VEL_X_BACKWARDS = 1
P_MAX_VEL_THETA = 2
P_ACC_LIM_X = 3
P_ACC_LIM_THETA = 4
P_EPS = 5
P_W_VEL_X = 6
P_W_VEL_THETA = 7
P_W_ACC_X = 8
P_W_ACC_THETA = 9
P_W_NH = 10
P_W_FORWARD = 11
P_W_TIME = 12
P_W_OBSTACLE = 13
P_W_INFLATION = 14
P_MIN_OBSTACLE_DIST = 15
P_INFLATION_DIST = 16
P_W_VIAPOINT = 17
P_START_V = 18
P_START_W = 19
P_START_ACC = 20  # 1 → acceleration penalty from the measured start velocity
P_GOAL_ACC = 21  # 1 → acceleration penalty towards standstill at the band's goal
P_DT_MIN = 22
N_PARAMS = 23

MAX_TRIALS = 10  # damping increases per LM iteration before it gives up (g2o: 10)
CONVERGED_REL = 1e-4  # LM stops once a step lowers ‖r‖² by less than this share
SIGMOID_GAIN = 100.0  # teb_local_planner's fast_sigmoid(100 · Δp·heading) gives v its sign


@nb.njit(cache=True)
def wrap(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True)
def _edt_1d(f: np.ndarray, n: int, d: np.ndarray, v: np.ndarray, z: np.ndarray) -> None:
    """Write the 1-D squared distance transform of ``f[:n]`` into ``d`` (Felzenszwalb–Huttenlocher)."""
    k = 0
    v[0] = 0
    z[0] = -1e30
    z[1] = 1e30
    for q in range(1, n):
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = 1e30
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        d[q] = (q - v[k]) * (q - v[k]) + f[v[k]]


@nb.njit(cache=True)
def squared_edt(seeds: np.ndarray) -> np.ndarray:
    """Return the squared Euclidean distance in cells from every cell to the nearest True cell of ``seeds``."""
    rows, cols = seeds.shape
    big = 1e20
    out = np.empty((rows, cols))
    m = max(rows, cols)
    f = np.empty(m)
    d = np.empty(m)
    v = np.empty(m, dtype=np.int64)
    z = np.empty(m + 1)
    # along columns the distance to the nearest seed is two running sweeps (a binary input needs no parabolas);
    # all columns sweep together, row by row, so memory is read in order
    last = np.full(cols, -1, dtype=np.int64)
    for r in range(rows):
        for c in range(cols):
            if seeds[r, c]:
                last[c] = r
            k = last[c]
            out[r, c] = (r - k) * (r - k) if k >= 0 else big
    last[:] = -1
    for r in range(rows - 1, -1, -1):
        for c in range(cols):
            if seeds[r, c]:
                last[c] = r
            k = last[c]
            if k >= 0:
                e = (k - r) * (k - r)
                if e < out[r, c]:
                    out[r, c] = e
    for r in range(rows):
        for c in range(cols):
            f[c] = out[r, c]
        _edt_1d(f, cols, d, v, z)
        for c in range(cols):
            out[r, c] = d[c]
    return out


@nb.njit(cache=True)
def signed_distance_field(lethal: np.ndarray, resolution: float) -> np.ndarray:
    """Return metres from each cell centre to the nearest lethal rim cell centre, negative inside obstacles.

    The rim is the lethal cells with a free 4-neighbour. The nearest lethal cell of a free cell always lies
    on the rim (a step towards the free cell from any other lethal cell reaches a closer lethal one), so
    one transform seeded with the rim gives free cells their exact distance and lethal cells minus their
    depth below the rim: a rim cell reads 0 and the gradient points out of the obstacle everywhere (a
    band through an obstacle is pushed out).
    """
    rows, cols = lethal.shape
    out = np.empty((rows, cols))
    if not _rim_column_sweeps(lethal, out):
        # no obstacle, or the whole grid is lethal (no free cell to measure depth from)
        out[:, :] = -FAR_M if lethal.any() else FAR_M
        return out
    # rows: the lower envelope of parabolas, in place
    f = np.empty(cols)
    d = np.empty(cols)
    v = np.empty(cols, dtype=np.int64)
    z = np.empty(cols + 1)
    far_sq = (FAR_M / resolution) ** 2
    for r in range(rows):
        for c in range(cols):
            f[c] = out[r, c]
        _edt_1d(f, cols, d, v, z)
        for c in range(cols):
            q = d[c]
            dist = FAR_M if q >= far_sq else math.sqrt(q) * resolution
            out[r, c] = -dist if lethal[r, c] else dist
    return out


# --- the lazy field -------------------------------------------------------------------------------------
# A lazy field is one float64 array of shape (planes, rows, cols): plane 0 holds the values, a row not
# computed yet starts with NaN; the planes after it, read as int32 (``_aux``), hold what a row needs: the rim
# cells by column and the lethal runs by row, laid out as
#   aux[0], aux[1]                 start S of the rim lists, number m of columns with a rim
#   aux[2 + c], aux[3 + c]         the rim list of column c is aux[S + aux[2 + c]:S + aux[3 + c]] (rows ascending)
#   aux[_row_runs(cols) + r], + 1  the lethal runs of row r are pairs [a, b) at _aux_head(rows, cols) + 2 · k
#   aux[_rim_columns(rows, cols) + j]  the j-th column with a rim (ascending)
#   aux[_cursors(rows, cols) + j]  where the j-th rim column's list was last searched (rows nearby are read together)
#   aux[_brackets(rows, cols) + j], aux[_brackets(rows, cols) + cols + j]  the rim rows p < r <= n around the row r
#                                  of that search (-_FAR_ROW / _FAR_ROW: none)
_LETHAL_BYTES_LO = np.uint64(0x0101010101010101)
_LETHAL_BYTES_HI = np.uint64(0x8080808080808080)


@nb.njit(cache=True, inline="always")
def _row_runs(cols: int) -> int:
    """Return the int32 index of the run offsets by row in a lazy field's auxiliary planes."""
    return cols + 3


@nb.njit(cache=True, inline="always")
def _rim_columns(rows: int, cols: int) -> int:
    """Return the int32 index of the list of columns with a rim."""
    return cols + rows + 4


@nb.njit(cache=True, inline="always")
def _cursors(rows: int, cols: int) -> int:
    """Return the int32 index of the rim columns' search cursors."""
    return 2 * cols + rows + 4


@nb.njit(cache=True, inline="always")
def _brackets(rows: int, cols: int) -> int:
    """Return the int32 index of the rim columns' rim rows above and below their last search."""
    return 3 * cols + rows + 4


@nb.njit(cache=True, inline="always")
def _aux_head(rows: int, cols: int) -> int:
    """Return the int32 index of the first lethal run."""
    return 5 * cols + rows + 4


_FAR_ROW = 1 << 29  # a missing rim row above or below (farther than any grid row; differences fit an int32)
# the largest rows and columns of a lazy field: up to there _edt_1d's float intersections, correctly rounded
# rationals with denominators up to 2 · cols, are ordered as the rationals (they lie at least 1 / (2 · cols²)
# apart, over a thousand ulps of the rows² + cols² they can reach), so the rows' integer envelope is the same
EXACT_ENVELOPE_CELLS = 4096


@nb.njit(cache=True)
def lazy_field_shape(rows: int, cols: int) -> tuple[int, int, int]:
    """Return the shape of the float64 array a lazy field of a rows × cols grid lives in.

    A row of ``cols`` cells with ``L`` lethal cells in ``R`` runs keeps ``2R`` run ends and at most ``L`` rim
    cells: ``L + 2R`` is at most ``1.5 · (cols + 1)``, since ``R ≤ L`` and ``R ≤ cols − L + 1``.
    """
    need = _aux_head(rows, cols) + rows * ((3 * cols + 3) // 2)
    per_plane = max(2 * rows * cols, 1)
    return 1 + (need + per_plane - 1) // per_plane, rows, cols


@nb.njit(cache=True, inline="always")
def _run_bytes(flat: np.ndarray, i0: int, i1: int, base: int, value: np.uint8, start: int, aux: np.ndarray,
               at: int, runs: int, cells: int) -> tuple[int, int, int]:
    """Extend the runs of ``value`` over the cells ``flat[i0:i1]`` of the row starting at ``base``, one at a time.

    ``start`` is the column of the open run (-1: none); runs that end are written as pairs at ``aux[at]``.
    Returns (start, runs, cells).
    """
    for i in range(i0, i1):
        if flat[i] == value:
            if start < 0:
                start = i - base
        elif start >= 0:
            aux[at + 2 * runs] = start
            aux[at + 2 * runs + 1] = i - base
            runs += 1
            cells += i - base - start
            start = -1
    return start, runs, cells


@nb.njit(cache=True)
def _lethal_runs(costs: np.ndarray, lethal: int, aux: np.ndarray) -> int:
    """Write the runs of ``lethal`` cells of every row of the uint8 grid into ``aux``; return the number of cells.

    The aligned eight-cell words inside a row are tested at once (a word whose bytes XOR the lethal value are
    all zero is all lethal, one with no zero byte holds none), outside runs four words at a time: the grid is
    mostly free and its obstacles are solid, so only the words at run ends are read cell by cell.
    """
    rows, cols = costs.shape
    n = rows * cols
    flat = costs.reshape(n)
    words = flat[:n // 8 * 8].view(np.uint64)
    pattern = np.uint64(lethal) * _LETHAL_BYTES_LO
    value = np.uint8(lethal)
    roff = _row_runs(cols)
    head = _aux_head(rows, cols)
    runs = 0
    cells = 0
    aux[roff] = 0
    for r in range(rows):
        base = r * cols
        end = base + cols
        w0 = (base + 7) >> 3  # the words [w0, w1) lie inside the row
        w1 = max(end >> 3, w0)
        start, runs, cells = _run_bytes(flat, base, min(8 * w0, end), base, value, -1, aux, head, runs, cells)
        w = w0
        if start < 0:
            # a row whose inside words hold no lethal cell (about half of a store grid's rows) is passed in one
            # sweep without an early exit, which vectorises: a third of the time of the search below
            inner = words[w0:w1]
            some = np.uint64(0)
            for u in range(inner.size):
                t = inner[u] ^ pattern
                some |= (t - _LETHAL_BYTES_LO) & ~t
            if (some & _LETHAL_BYTES_HI) == np.uint64(0):
                w = w1
        while w < w1:
            if start < 0:
                # four words at once while none holds a lethal cell (three quarters of a store grid's words)
                while w + 4 <= w1:
                    t0 = words[w] ^ pattern
                    t1 = words[w + 1] ^ pattern
                    t2 = words[w + 2] ^ pattern
                    t3 = words[w + 3] ^ pattern
                    some = (((t0 - _LETHAL_BYTES_LO) & ~t0) | ((t1 - _LETHAL_BYTES_LO) & ~t1)
                            | ((t2 - _LETHAL_BYTES_LO) & ~t2) | ((t3 - _LETHAL_BYTES_LO) & ~t3))
                    if (some & _LETHAL_BYTES_HI) != 0:
                        break
                    w += 4
                if w >= w1:
                    break
                t = words[w] ^ pattern
                if ((t - _LETHAL_BYTES_LO) & ~t & _LETHAL_BYTES_HI) == 0:
                    w += 1
                    continue
            elif words[w] == pattern:
                w += 1
                continue
            start, runs, cells = _run_bytes(flat, 8 * w, 8 * w + 8, base, value, start, aux, head, runs, cells)
            w += 1
        if 8 * w0 < end:
            start, runs, cells = _run_bytes(flat, 8 * w1, end, base, value, start, aux, head, runs, cells)
        if start >= 0:
            aux[head + 2 * runs] = start
            aux[head + 2 * runs + 1] = cols
            runs += 1
            cells += cols - start
        aux[roff + r + 1] = runs
    return cells


@nb.njit(cache=True)
def _rim_lists(aux: np.ndarray, rows: int, cols: int, cells: int) -> int:
    """Write the rim cells of the lethal runs in ``aux`` as per-column lists of rows; return how many there are.

    A cell of a run is inside (not rim) when its left and right neighbours are in the run and the cells above
    and below are lethal (a neighbour off the grid counts as the cell itself, as in ``_is_rim``): the rim of
    a run is the run minus its intersection with the runs of the rows above and below.
    """
    roff = _row_runs(cols)
    head = _aux_head(rows, cols)
    rim_r = np.empty(max(cells, 1), dtype=np.int32)
    rim_c = np.empty(max(cells, 1), dtype=np.int32)
    nrim = 0
    for r in range(rows):
        up = r - 1 if r > 0 else r
        dn = r + 1 if r < rows - 1 else r
        pu, eu = aux[roff + up], aux[roff + up + 1]
        pd, ed = aux[roff + dn], aux[roff + dn + 1]
        for k in range(aux[roff + r], aux[roff + r + 1]):
            a = aux[head + 2 * k]
            b = aux[head + 2 * k + 1]
            ia = a + 1 if a > 0 else a
            ib = b - 1 if b < cols else b
            while pu < eu and aux[head + 2 * pu + 1] <= ia:
                pu += 1
            while pd < ed and aux[head + 2 * pd + 1] <= ia:
                pd += 1
            iu, jd = pu, pd
            x = a  # the cells [a, x) are decided
            while iu < eu and jd < ed:
                su, tu = aux[head + 2 * iu], aux[head + 2 * iu + 1]
                sd, td = aux[head + 2 * jd], aux[head + 2 * jd + 1]
                lo = max(max(su, sd), ia)
                if lo >= ib:
                    break
                hi = min(min(tu, td), ib)
                if lo < hi:
                    for c in range(x, lo):
                        rim_r[nrim] = r
                        rim_c[nrim] = c
                        nrim += 1
                    x = hi
                if tu <= td:
                    iu += 1
                else:
                    jd += 1
            for c in range(x, b):
                rim_r[nrim] = r
                rim_c[nrim] = c
                nrim += 1
    # counting sort by column (stable: each column's rows stay ascending)
    start = head + 2 * aux[roff + rows]
    aux[0] = start
    for c in range(cols + 1):
        aux[2 + c] = 0
    for j in range(nrim):
        aux[3 + rim_c[j]] += 1
    for c in range(cols):
        aux[3 + c] += aux[2 + c]
    fill = np.empty(cols, dtype=np.int32)
    for c in range(cols):
        fill[c] = aux[2 + c]
    for j in range(nrim):
        c = rim_c[j]
        aux[start + fill[c]] = rim_r[j]
        fill[c] += 1
    listed = _rim_columns(rows, cols)
    cursors = _cursors(rows, cols)
    brackets = _brackets(rows, cols)
    m = 0
    for c in range(cols):
        if aux[3 + c] > aux[2 + c]:
            aux[listed + m] = c
            aux[cursors + m] = start + aux[2 + c]
            # an empty bracket: the first row read searches the list
            aux[brackets + m] = _FAR_ROW
            aux[brackets + cols + m] = -_FAR_ROW
            m += 1
    aux[1] = m
    return nrim


def _aux(field: np.ndarray) -> np.ndarray:
    """Return a lazy field's auxiliary planes as one int32 array."""
    return field[1:].reshape(-1).view(np.int32)


@overload(_aux, inline="always")
def _aux_impl(field):
    return lambda field: field[1:].reshape(-1).view(np.int32)


@nb.njit(cache=True)
def lazy_field_of_costs(costs: np.ndarray, lethal: int, resolution: float, out: np.ndarray) -> np.ndarray:
    """Return ``signed_distance_field(costs == lethal, resolution)`` as a lazy field in ``out`` (rows computed later).

    ``costs`` is a C-contiguous uint8 grid, ``out`` a float64 array of ``lazy_field_shape`` (reused each cycle:
    fresh pages cost more than the field); the field is ``out`` itself and lives there until it is reused. The
    grid is read once to find the rows' lethal runs and their rim cells (the grid is mostly free, the rims
    are few); a row's values are computed the first time ``sample_field`` reads the row (a planning cycle
    reads the rows near its bands only). Every value read equals the eager field's (``complete_field``
    fills the rest); ``resolution`` must be the one the kernels are given.
    """
    rows, cols = costs.shape
    values = out[0]
    if cols < 2 or rows < 1 or max(rows, cols) > EXACT_ENVELOPE_CELLS:
        # the run search reads eight cells at a time along a row: a one-column grid is filled at once; so is a grid
        # too large for the rows' integer envelope to be _edt_1d's float one (see _lazy_row)
        values[:, :] = signed_distance_field(costs == lethal, resolution)
        return out
    aux = _aux(out)
    cells = _lethal_runs(costs, lethal, aux)
    if cells == 0 or _rim_lists(aux, rows, cols, cells) == 0:
        # no obstacle, or the whole grid is lethal (no free cell to measure depth from)
        values[:, :] = -FAR_M if cells > 0 else FAR_M
        return out
    for r in range(rows):
        values[r, 0] = np.nan
    return out


@nb.njit(cache=True)
def lazy_distance_field(lethal: np.ndarray, resolution: float) -> np.ndarray:
    """Return ``signed_distance_field(lethal, resolution)`` as a lazy field (``lazy_field_of_costs``) of a boolean mask.

    The kernels take the lazy field, a float64 array of shape ``lazy_field_shape(rows, cols)``, where they take
    an eager (rows, cols) field (the extra axis tells them at compile time to check rows).
    """
    rows, cols = lethal.shape
    mask = np.ascontiguousarray(lethal).view(np.uint8)
    return lazy_field_of_costs(mask, 1, resolution, np.empty(lazy_field_shape(rows, cols)))


@nb.njit(cache=True)
def _lazy_row(field: np.ndarray, r: int, resolution: float) -> None:
    """Compute row ``r`` of a lazy field: the lower envelope of the parabolas of the columns that have a rim.

    A column's parabola has the height of the squared distance along the column from row ``r`` to the
    column's nearest rim cell; the same envelope of the same parabolas as ``_edt_1d`` (columns without a rim only
    add parabolas that never reach the grid), in integers (exactly ``_edt_1d``'s float decisions on grids of up to
    ``EXACT_ENVELOPE_CELLS`` rows and columns), so the row equals the eager field's bit for bit.
    """
    far_sq = (FAR_M / resolution) ** 2
    rows, cols = field.shape[1], field.shape[2]
    orow = field[0, r]
    aux = _aux(field)
    start = aux[0]
    m = aux[1]
    listed = _rim_columns(rows, cols)
    cursors = _cursors(rows, cols)
    above = _brackets(rows, cols)
    below = above + cols
    # each rim column's nearest rim rows above and below: the rows of a cycle lie close together, so the last
    # search's bracket usually holds; otherwise the search moves on from where it ended, a step or two
    for j in range(m):
        if r > aux[above + j] and r <= aux[below + j]:
            continue
        q = aux[listed + j]
        lo = start + aux[2 + q]
        hi = start + aux[3 + q]
        a = aux[cursors + j]
        while a < hi and aux[a] < r:
            a += 1
        while a > lo and aux[a - 1] >= r:
            a -= 1
        aux[cursors + j] = a
        aux[above + j] = aux[a - 1] if a > lo else -_FAR_ROW
        aux[below + j] = aux[a] if a < hi else _FAR_ROW
    # the squared distance along each rim column to its nearest rim cell (a branch-free loop); a rim column has
    # a rim row on at least one side, so it is at most rows²
    heights = np.empty(m, dtype=np.int64)
    for j in range(m):
        dq = min(aux[below + j] - r, r - aux[above + j])
        heights[j] = dq * dq
    # the lower envelope in integers: every parabola height, apex and intersection numerator is an integer far
    # below 2**53, so _edt_1d's float divisions are correctly rounded rationals whose order (intersections with
    # denominators up to 2 · cols lie at least 1 / (4 · cols²) apart, or are equal and round equal) and whose
    # place against the integer columns are the cross-multiplied integers' (no division on the chain); the
    # values, integers below 2**53, are the same doubles
    v = np.empty(cols, dtype=np.int64)
    fv = np.empty(cols, dtype=np.int64)
    k = -1
    for j in range(m):
        q = np.int64(aux[listed + j])
        aq = heights[j] + q * q
        if k < 0:
            k = 0
            v[0] = q
            fv[0] = aq
            continue
        # _edt_1d's "while s <= z[k]": the new parabola meets v[k]'s at or before v[k] meets v[k - 1]'s
        while k > 0 and (aq - fv[k]) * (v[k] - v[k - 1]) <= (fv[k] - fv[k - 1]) * (q - v[k]):
            k -= 1
        k += 1
        v[k] = q
        fv[k] = aq
    if k < 0:
        for c in range(cols):
            orow[c] = FAR_M
    else:
        # parabola j is the lowest on the columns q with z[j] < q <= z[j + 1], z[j] its intersection with
        # parabola j - 1 (z[0] = -inf, z[k + 1] = +inf): q <= z[j + 1] is q <= floor(z[j + 1]); each parabola's
        # columns in one loop of their own, which vectorises
        q0 = 0
        for j in range(k + 1):
            if j < k:
                q1 = (fv[j + 1] - fv[j]) // (2 * (v[j + 1] - v[j]))
                q1 = min(max(q1, np.int64(-1)), np.int64(cols - 1))
            else:
                q1 = np.int64(cols - 1)
            vj = v[j]
            hj = fv[j] - vj * vj
            for q in range(q0, q1 + 1):
                e = q - vj
                orow[q] = float(e * e + hj)
            q0 = max(q0, q1 + 1)
        # the square roots in a loop of their own, which vectorises
        for q in range(cols):
            d = orow[q]
            orow[q] = FAR_M if d >= far_sq else math.sqrt(d) * resolution
    # lethal cells read minus their distance (depth below the rim)
    roff = _row_runs(cols)
    head = _aux_head(rows, cols)
    for k2 in range(aux[roff + r], aux[roff + r + 1]):
        for c in range(aux[head + 2 * k2], aux[head + 2 * k2 + 1]):
            orow[c] = -orow[c]


def field_values(field: np.ndarray) -> np.ndarray:
    """Return the (rows, cols) values of a field: an eager field itself, a lazy field's first plane."""
    return field if field.ndim == 2 else field[0]


def ensure_row(field: np.ndarray, r: int, resolution: float) -> None:
    """Make row ``r`` of a field readable (compute it if it is still pending; an eager field has none)."""
    if field.ndim == 3 and field[0, r, 0] != field[0, r, 0]:
        _lazy_row(field, r, resolution)


@overload(field_values, inline="always")
def _field_values_impl(field):
    if field.ndim == 2:
        return lambda field: field
    return lambda field: field[0]


@overload(ensure_row, inline="always")
def _ensure_row_impl(field, r, resolution):
    if field.ndim == 2:
        return lambda field, r, resolution: None

    def impl(field, r, resolution):
        if field[0, r, 0] != field[0, r, 0]:
            _lazy_row(field, r, resolution)
    return impl


@nb.njit(cache=True)
def complete_field(field: np.ndarray, resolution: float) -> np.ndarray:
    """Compute every row of a lazy field not read yet; return its (rows, cols) values (the eager field)."""
    values = field_values(field)
    for r in range(values.shape[0]):
        ensure_row(field, r, resolution)
    return values


@nb.njit(cache=True)
def _is_rim(lethal: np.ndarray, r: int, c: int, rows: int, cols: int) -> bool:
    """Return whether cell (r, c) is lethal with a free 4-neighbour inside the grid."""
    if not lethal[r, c]:
        return False
    return not (lethal[r - 1 if r > 0 else r, c] and lethal[r + 1 if r < rows - 1 else r, c]
                and lethal[r, c - 1 if c > 0 else c] and lethal[r, c + 1 if c < cols - 1 else c])


@nb.njit(cache=True)
def _rim_column_sweeps(lethal: np.ndarray, out: np.ndarray) -> bool:
    """Write the squared distance in cells along each column to the nearest rim cell; return whether one exists.

    One array is swept row by row (memory order) in both directions, the rim found on the way down and
    remembered for the way up (a binary input needs no parabolas along the first axis).
    """
    rows, cols = lethal.shape
    big = 1e20
    last = np.full(cols, -1, dtype=np.int64)
    any_rim = False
    for r in range(rows):
        for c in range(cols):
            if _is_rim(lethal, r, c, rows, cols):
                last[c] = r
                any_rim = True
                out[r, c] = 0.0
            else:
                k = last[c]
                out[r, c] = (r - k) * (r - k) if k >= 0 else big
    if not any_rim:
        return False
    last[:] = -1
    for r in range(rows - 1, -1, -1):
        for c in range(cols):
            if out[r, c] == 0.0:
                last[c] = r
            else:
                k = last[c]
                if k >= 0:
                    e = (k - r) * (k - r)
                    if e < out[r, c]:
                        out[r, c] = e
    return True


@nb.njit(cache=True, inline="always")
def sample_field(field: np.ndarray, ox: float, oy: float, res: float, x: float, y: float
                 ) -> tuple[float, float, float]:
    """Return the bilinear interpolation of the field at (x, y) and its gradient (d/dx, d/dy).

    Samples are at cell centres; outside the grid the border value is held (zero gradient). A lazy field's
    rows are computed with ``res``, which must be the resolution the field was built with.
    """
    values = field_values(field)
    rows, cols = values.shape
    u = (x - ox) / res - 0.5
    w = (y - oy) / res - 0.5
    if u < 0.0 or w < 0.0 or u > cols - 1 or w > rows - 1:
        c = min(max(int(round(u)), 0), cols - 1)
        r = min(max(int(round(w)), 0), rows - 1)
        ensure_row(field, r, res)
        return values[r, c], 0.0, 0.0
    c0 = min(int(math.floor(u)), cols - 2) if cols > 1 else 0
    r0 = min(int(math.floor(w)), rows - 2) if rows > 1 else 0
    c1 = min(c0 + 1, cols - 1)
    r1 = min(r0 + 1, rows - 1)
    ensure_row(field, r0, res)
    ensure_row(field, r1, res)
    fx = u - c0
    fy = w - r0
    f00 = values[r0, c0]
    f10 = values[r0, c1]
    f01 = values[r1, c0]
    f11 = values[r1, c1]
    val = (1 - fx) * (1 - fy) * f00 + fx * (1 - fy) * f10 + (1 - fx) * fy * f01 + fx * fy * f11
    gx = ((1 - fy) * (f10 - f00) + fy * (f11 - f01)) / res
    gy = ((1 - fx) * (f01 - f00) + fx * (f11 - f10)) / res
    return val, gx, gy


@nb.njit(cache=True)
def _hinge_interval(value: float, lower: float, upper: float, eps: float) -> tuple[float, float]:
    """Return teb's penaltyBoundToInterval(value, lower, upper, eps) and its derivative."""
    if value < lower + eps:
        return lower + eps - value, -1.0
    if value <= upper - eps:
        return 0.0, 0.0
    return value - (upper - eps), 1.0


@nb.njit(cache=True)
def _velocity(x: np.ndarray, s: int, g: np.ndarray, off: int) -> float:
    """Return the signed speed of the segment whose window starts at ``x[s]``; add dv/dvar into ``g[off:]``."""
    return _velocity_cs(x, s, g, off, math.cos(x[s + 2]), math.sin(x[s + 2]))


@nb.njit(cache=True)
def _velocity_cs(x: np.ndarray, s: int, g: np.ndarray, off: int, ca: float, sa: float) -> float:
    """Return ``_velocity`` given the cosine ``ca`` and sine ``sa`` of the segment's start heading."""
    xa, ya, dt, xb, yb = x[s], x[s + 1], x[s + 3], x[s + 4], x[s + 5]
    dx = xb - xa
    dy = yb - ya
    dist = math.sqrt(dx * dx + dy * dy)
    q = SIGMOID_GAIN * (dx * ca + dy * sa)
    sg = q / (1.0 + abs(q))
    dsg = SIGMOID_GAIN / ((1.0 + abs(q)) * (1.0 + abs(q)))
    v = sg * dist / dt
    ux = dx / dist if dist > 1e-12 else 0.0
    uy = dy / dist if dist > 1e-12 else 0.0
    dvx = (dsg * ca * dist + sg * ux) / dt
    dvy = (dsg * sa * dist + sg * uy) / dt
    g[off + 0] -= dvx
    g[off + 1] -= dvy
    g[off + 2] += dsg * (-dx * sa + dy * ca) * dist / dt
    g[off + 3] -= v / dt
    g[off + 4] += dvx
    g[off + 5] += dvy
    return v


@nb.njit(cache=True)
def _omega(x: np.ndarray, s: int, g: np.ndarray, off: int) -> float:
    """Return the turn rate of the segment whose window starts at ``x[s]``; add dω/dvar into ``g[off:]``."""
    dt = x[s + 3]
    w = wrap(x[s + 6] - x[s + 2]) / dt
    g[off + 2] -= 1.0 / dt
    g[off + 3] -= w / dt
    g[off + 6] += 1.0 / dt
    return w


@nb.njit(cache=True)
def _emit(R: np.ndarray, S: np.ndarray, J: np.ndarray, m: int, start: int, weight: float, err: float,
          derr: float, g: np.ndarray) -> int:
    """Store row ``m``: residual sqrt(weight)·err and its derivatives derr·g; return the next row index."""
    return _emit_sw(R, S, J, m, start, math.sqrt(weight), err, derr, g)


@nb.njit(cache=True)
def _emit_sw(R: np.ndarray, S: np.ndarray, J: np.ndarray, m: int, start: int, sw: float, err: float,
             derr: float, g: np.ndarray) -> int:
    """Store row ``m`` as ``_emit`` does, given the weight's square root ``sw`` (the rows take each root once)."""
    R[m] = sw * err
    S[m] = start
    for k in range(WINDOW):
        J[m, k] = sw * derr * g[k]
    return m + 1


@nb.njit(cache=True, inline="always")
def _pose_distance(footprint: np.ndarray, reach: float, far: float, field: np.ndarray, fox: float, foy: float,
                   fres: float, px: float, py: float, th: float) -> tuple[float, float, float, float]:
    """Return the footprint-model distance at a pose and its gradient (d/dx, d/dy, d/dθ).

    When the field at the pose centre already shows more than ``far`` beyond the model's ``reach`` (plus
    two cells of interpolation error) the footprint is not sampled: (far, 0, 0, 0) is returned, since
    no penalty acts there anyway (the field is 1-Lipschitz).
    """
    centre = sample_field(field, fox, foy, fres, px, py)[0]
    if centre - reach - 2.0 * fres >= far:
        return far, 0.0, 0.0, 0.0
    return _footprint_distance(footprint, field, fox, foy, fres, px, py, math.cos(th), math.sin(th))


@nb.njit(cache=True, inline="always")
def _pose_distance_cs(footprint: np.ndarray, reach: float, far: float, field: np.ndarray, fox: float, foy: float,
                      fres: float, px: float, py: float, c: float, sn: float) -> tuple[float, float, float, float]:
    """Return ``_pose_distance`` at a pose whose heading's cosine ``c`` and sine ``sn`` are known."""
    centre = sample_field(field, fox, foy, fres, px, py)[0]
    if centre - reach - 2.0 * fres >= far:
        return far, 0.0, 0.0, 0.0
    return _footprint_distance(footprint, field, fox, foy, fres, px, py, c, sn)


@nb.njit(cache=True, inline="always")
def _footprint_distance(footprint: np.ndarray, field: np.ndarray, fox: float, foy: float, fres: float, px: float,
                        py: float, c: float, sn: float) -> tuple[float, float, float, float]:
    """Return the smallest field(point) − radius over the footprint model at a pose, and its gradient."""
    best = 1e30
    bgx = 0.0
    bgy = 0.0
    bgt = 0.0
    for k in range(footprint.shape[0]):
        lx, ly, rad = footprint[k, 0], footprint[k, 1], footprint[k, 2]
        d, gx, gy = sample_field(field, fox, foy, fres, px + c * lx - sn * ly, py + sn * lx + c * ly)
        d -= rad
        if d < best:
            best = d
            bgx = gx
            bgy = gy
            bgt = gx * (-sn * lx - c * ly) + gy * (c * lx - sn * ly)
    return best, bgx, bgy, bgt


@nb.njit(cache=True)
def footprint_reach(footprint: np.ndarray) -> float:
    """Return the largest distance from the base centre to the boundary of the footprint model."""
    reach = 0.0
    for k in range(footprint.shape[0]):
        reach = max(reach, math.hypot(footprint[k, 0], footprint[k, 1]) + footprint[k, 2])
    return reach


@nb.njit(cache=True)
def count_rows(n: int, n_via: int) -> int:
    """Return the number of penalty rows of a band of ``n`` poses with ``n_via`` via-points."""
    seg = n - 1
    inner = max(n - 2, 0)
    return 2 * seg + 2 * seg + seg + 2 * inner + 4 + 2 * inner + seg + 2 * n_via


@nb.njit(cache=True)
def build_rows(x: np.ndarray, n: int, p: np.ndarray, footprint: np.ndarray, field: np.ndarray, fox: float,
               foy: float, fres: float, via: np.ndarray, via_pose: np.ndarray, obstacle_bound: np.ndarray,
               R: np.ndarray, S: np.ndarray, J: np.ndarray) -> int:
    """Fill the penalty rows of the band ``x`` (interleaved, ``n`` poses); return the number of rows.

    ``footprint`` rows are (lx, ly, radius) points/circles of the footprint model in the robot frame;
    the obstacle distance of a pose is the minimum over them of field(point) − radius (teb's meaning:
    distance from the model's boundary). ``obstacle_bound[i]`` is the distance below which pose ``i``
    is penalised (``min_obstacle_dist + penalty_epsilon`` unless a passage is narrower, see teb.py).
    ``via[k]`` is attracted by pose ``via_pose[k]``. The rows are the motion rows (``motion_rows``) followed by
    the obstacle and via-point rows (``obstacle_rows``).
    """
    cos_t = np.empty(n)
    sin_t = np.empty(n)
    m = motion_rows(x, n, p, R, S, J, cos_t, sin_t)
    return obstacle_rows(x, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound, R, S, J, m,
                         cos_t, sin_t)


@nb.njit(cache=True)
def motion_rows(x: np.ndarray, n: int, p: np.ndarray, R: np.ndarray, S: np.ndarray, J: np.ndarray,
                cos_t: np.ndarray, sin_t: np.ndarray) -> int:
    """Fill the first rows of ``build_rows`` (speeds, kinematics, time, accelerations); return how many.

    Writes every pose's heading cosine and sine into ``cos_t`` and ``sin_t`` (``obstacle_rows`` reads them).
    """
    g = np.zeros(WINDOW)
    h = np.zeros(WINDOW)
    eps = p[P_EPS]
    # the weights' square roots, once (as _emit takes them row by row)
    sw_vel_x = math.sqrt(p[P_W_VEL_X])
    sw_vel_theta = math.sqrt(p[P_W_VEL_THETA])
    sw_nh = math.sqrt(p[P_W_NH])
    sw_forward = math.sqrt(p[P_W_FORWARD])
    sw_time = math.sqrt(p[P_W_TIME])
    sw_acc_x = math.sqrt(p[P_W_ACC_X])
    sw_acc_theta = math.sqrt(p[P_W_ACC_THETA])
    m = 0
    # every segment's speed and turn rate with their derivatives (as _velocity and _omega write them into a
    # zeroed window) and every pose's heading cosine and sine, computed once: the velocity, acceleration,
    # kinematics and obstacle rows read them several times each
    seg = max(n - 1, 0)
    vel = np.empty(seg)
    omg = np.empty(seg)
    dvel = np.zeros((seg, 7))
    domg = np.zeros((seg, 7))
    for i in range(n):
        cos_t[i] = math.cos(x[4 * i + 2])
        sin_t[i] = math.sin(x[4 * i + 2])
    for i in range(seg):
        vel[i] = _velocity_cs(x, 4 * i, dvel[i], 0, cos_t[i], sin_t[i])
        omg[i] = _omega(x, 4 * i, domg[i], 0)
    for i in range(n - 1):
        s = 4 * i
        # velocity limits
        g[:] = 0.0
        g[:7] = dvel[i]
        v = vel[i]
        e, de = _hinge_interval(v, -p[P_MAX_VEL_X_BACKWARDS], p[P_MAX_VEL_X], eps)
        m = _emit_sw(R, S, J, m, s, sw_vel_x, e, de, g)
        g[:] = 0.0
        g[:7] = domg[i]
        w = omg[i]
        e, de = _hinge_interval(w, -p[P_MAX_VEL_THETA], p[P_MAX_VEL_THETA], eps)
        m = _emit_sw(R, S, J, m, s, sw_vel_theta, e, de, g)
        # non-holonomic kinematics and forward drive
        xa, ya, xb, yb = x[s], x[s + 1], x[s + 4], x[s + 5]
        dx = xb - xa
        dy = yb - ya
        ca, sa, cb, sb = cos_t[i], sin_t[i], cos_t[i + 1], sin_t[i + 1]
        g[:] = 0.0
        f = (ca + cb) * dy - (sa + sb) * dx
        g[0] = sa + sb
        g[1] = -(ca + cb)
        g[2] = -sa * dy - ca * dx
        g[4] = -(sa + sb)
        g[5] = ca + cb
        g[6] = -sb * dy - cb * dx
        m = _emit_sw(R, S, J, m, s, sw_nh, f, 1.0, g)
        g[:] = 0.0
        proj = dx * ca + dy * sa
        if proj < 0.0:
            g[0] = ca
            g[1] = sa
            g[2] = dx * sa - dy * ca
            g[4] = -ca
            g[5] = -sa
            m = _emit_sw(R, S, J, m, s, sw_forward, -proj, 1.0, g)
        else:
            m = _emit_sw(R, S, J, m, s, sw_forward, 0.0, 0.0, g)
        # time optimality
        g[:] = 0.0
        g[0] = 1.0
        m = _emit_sw(R, S, J, m, s + 3, sw_time, x[s + 3], 1.0, g)
    # accelerations between consecutive segments
    for i in range(1, n - 1):
        s = 4 * (i - 1)
        t_sum = x[s + 3] + x[s + 7]
        for angular in range(2):
            g[:] = 0.0
            h[:] = 0.0
            if angular == 0:
                v1 = vel[i - 1]
                h[:7] = dvel[i - 1]
                v2 = vel[i]
                g[4:] = dvel[i]
                lim, wgt = p[P_ACC_LIM_X], sw_acc_x
            else:
                v1 = omg[i - 1]
                h[:7] = domg[i - 1]
                v2 = omg[i]
                g[4:] = domg[i]
                lim, wgt = p[P_ACC_LIM_THETA], sw_acc_theta
            acc = 2.0 * (v2 - v1) / t_sum
            for k in range(WINDOW):
                g[k] = 2.0 * (g[k] - h[k]) / t_sum
            g[3] -= acc / t_sum
            g[7] -= acc / t_sum
            e, de = _hinge_interval(acc, -lim, lim, eps)
            m = _emit_sw(R, S, J, m, s, wgt, e, de, g)
    # acceleration from the measured start velocity and towards standstill at the goal
    for angular in range(2):
        lim = p[P_ACC_LIM_THETA] if angular else p[P_ACC_LIM_X]
        wgt = sw_acc_theta if angular else sw_acc_x
        g[:] = 0.0
        if p[P_START_ACC] > 0.0:
            dt = x[3]
            g[:7] = domg[0] if angular else dvel[0]
            v2 = omg[0] if angular else vel[0]
            v1 = p[P_START_W] if angular else p[P_START_V]
            acc = (v2 - v1) / dt
            for k in range(WINDOW):
                g[k] = g[k] / dt
            g[3] -= acc / dt
            e, de = _hinge_interval(acc, -lim, lim, eps)
            m = _emit_sw(R, S, J, m, 0, wgt, e, de, g)
        else:
            m = _emit_sw(R, S, J, m, 0, 0.0, 0.0, 0.0, g)
        g[:] = 0.0
        s = 4 * (n - 2)
        if p[P_GOAL_ACC] > 0.0:
            dt = x[s + 3]
            g[:7] = domg[n - 2] if angular else dvel[n - 2]
            v1 = omg[n - 2] if angular else vel[n - 2]
            acc = -v1 / dt
            for k in range(WINDOW):
                g[k] = -g[k] / dt
            g[3] -= acc / dt
            e, de = _hinge_interval(acc, -lim, lim, eps)
            m = _emit_sw(R, S, J, m, s, wgt, e, de, g)
        else:
            m = _emit_sw(R, S, J, m, s, 0.0, 0.0, 0.0, g)
    return m


@nb.njit(cache=True)
def obstacle_rows(x: np.ndarray, n: int, p: np.ndarray, footprint: np.ndarray, field: np.ndarray, fox: float,
                  foy: float, fres: float, via: np.ndarray, via_pose: np.ndarray, obstacle_bound: np.ndarray,
                  R: np.ndarray, S: np.ndarray, J: np.ndarray, m: int, cos_t: np.ndarray, sin_t: np.ndarray) -> int:
    """Fill the obstacle and via-point rows of ``build_rows`` from row ``m`` on; return the number of rows.

    ``cos_t`` and ``sin_t`` hold the poses' heading cosines and sines (``motion_rows``).
    """
    g = np.zeros(WINDOW)
    sw_obstacle = math.sqrt(p[P_W_OBSTACLE])
    sw_inflation = math.sqrt(p[P_W_INFLATION])
    sw_via = math.sqrt(p[P_W_VIAPOINT])
    # obstacles: minimum distance and inflation, measured from the footprint model's boundary
    min_d = p[P_MIN_OBSTACLE_DIST]
    infl = p[P_INFLATION_DIST]
    reach = footprint_reach(footprint)
    far = infl
    for i in range(n):
        far = max(far, obstacle_bound[i])
    for i in range(1, n - 1):
        s = 4 * i
        best, bgx, bgy, bgt = _pose_distance_cs(footprint, reach, far, field, fox, foy, fres, x[s], x[s + 1],
                                                cos_t[i], sin_t[i])
        g[:] = 0.0
        g[0] = bgx
        g[1] = bgy
        g[2] = bgt
        bound = obstacle_bound[i]
        if best < bound:
            m = _emit_sw(R, S, J, m, s, sw_obstacle, bound - best, -1.0, g)
        else:
            m = _emit_sw(R, S, J, m, s, 0.0, 0.0, 0.0, g)
        if infl > min_d and best < infl:
            m = _emit_sw(R, S, J, m, s, sw_inflation, infl - best, -1.0, g)
        else:
            m = _emit_sw(R, S, J, m, s, 0.0, 0.0, 0.0, g)
    # segment midpoints: the obstacles of the local costmap are the lidar-lit rims only, so without these
    # rows two poses could sit on either side of a thin rim with the segment between them running through it
    for i in range(n - 1):
        s = 4 * i
        px = 0.5 * (x[s] + x[s + 4])
        py = 0.5 * (x[s + 1] + x[s + 5])
        th = x[s + 2] + 0.5 * wrap(x[s + 6] - x[s + 2])
        best, bgx, bgy, bgt = _pose_distance(footprint, reach, far, field, fox, foy, fres, px, py, th)
        bound = min(obstacle_bound[i], obstacle_bound[i + 1])
        g[:] = 0.0
        if best < bound:
            g[0] = g[4] = 0.5 * bgx
            g[1] = g[5] = 0.5 * bgy
            g[2] = g[6] = 0.5 * bgt
            m = _emit_sw(R, S, J, m, s, sw_obstacle, bound - best, -1.0, g)
        else:
            m = _emit_sw(R, S, J, m, s, 0.0, 0.0, 0.0, g)
    # via-points: squared distance to the attached pose
    for k in range(via.shape[0]):
        s = 4 * via_pose[k]
        for axis in range(2):
            g[:] = 0.0
            g[axis] = 1.0
            m = _emit_sw(R, S, J, m, s, sw_via, x[s + axis] - via[k, axis], 1.0, g)
    return m


@nb.njit(cache=True)
def accumulate_normal(R: np.ndarray, S: np.ndarray, J: np.ndarray, m: int, fixed: np.ndarray,
                      H: np.ndarray, grad: np.ndarray) -> float:
    """Build the banded normal matrix ``H[i, k] = (JᵀJ)[i + k, i]`` and ``grad = Jᵀr``; return ‖r‖².

    Fixed variables get an identity row so the solve leaves them unchanged.
    """
    nvar = grad.size
    H[:, :] = 0.0
    grad[:] = 0.0
    cost = 0.0
    idx = np.empty(WINDOW, dtype=np.int64)
    val = np.empty(WINDOW)
    for row in range(m):
        r = R[row]
        cost += r * r
        if r == 0.0:
            # an inactive hinge contributes nothing (its derivative is zero there too)
            continue
        s = S[row]
        # the row's nonzero derivatives of free variables: a zero one only adds ±0.0 products to H, which leave
        # it as it is (no entry of H is ever -0.0) while the nonzero ones are finite (else every pair as before)
        nnz = 0
        finite = True
        for a in range(WINDOW):
            ia = s + a
            if ia >= nvar or fixed[ia]:
                continue
            ja = J[row, a]
            if ja == 0.0:
                continue
            idx[nnz] = a
            val[nnz] = ja
            nnz += 1
            finite = finite and np.isfinite(ja)
        if not finite:
            _accumulate_row(J, row, s, r, fixed, H, grad)
            continue
        # each pair adds to its own entry of H, in the same order row after row
        for t in range(nnz):
            a = idx[t]
            ja = val[t]
            grad[s + a] += ja * r
            for u in range(t + 1):
                b_ = idx[u]
                H[s + b_, a - b_] += ja * val[u]
    for i in range(nvar):
        if fixed[i]:
            H[i, :] = 0.0
            H[i, 0] = 1.0
            grad[i] = 0.0
    return cost


@nb.njit(cache=True)
def _accumulate_row(J: np.ndarray, row: int, s: int, r: float, fixed: np.ndarray, H: np.ndarray,
                    grad: np.ndarray) -> None:
    """Add one row's products to ``H`` and ``grad`` pair by pair over its window (a row with a non-finite entry)."""
    nvar = grad.size
    for a in range(WINDOW):
        ia = s + a
        if ia >= nvar or fixed[ia]:
            continue
        ja = J[row, a]
        if ja == 0.0:
            continue
        grad[ia] += ja * r
        for b in range(a + 1):
            ib = s + b
            if fixed[ib]:
                continue
            H[ib, a - b] += ja * J[row, b]


@nb.njit(cache=True)
def banded_cholesky_solve(H: np.ndarray, damping: float, rhs: np.ndarray, L: np.ndarray,
                          out: np.ndarray) -> bool:
    """Solve (H + damping·I) out = rhs for a banded SPD ``H`` stored as ``H[j, k] = A[j + k, j]``.

    Returns False when the matrix is not positive definite.
    """
    first_of = np.empty(H.shape[0], dtype=np.int64)
    band_starts(H, L, first_of)
    return banded_cholesky_solve_from(H, damping, rhs, L, out, first_of)


@nb.njit(cache=True)
def band_starts(H: np.ndarray, L: np.ndarray, first_of: np.ndarray) -> None:
    """Write each row's first nonzero column of the banded ``H`` into ``first_of`` and zero ``L`` left of it.

    What ``banded_cholesky_solve_from`` needs of ``H`` besides its entries: computed once per ``H``, for the
    solves at every damping an LM iteration tries (the damping only adds to the diagonal, which is never
    left of a row's first column).
    """
    nvar, width = H.shape
    bw = width - 1
    for i in range(nvar):
        lo = max(0, i - bw)
        first = lo
        while first < i and H[first, i - first] == 0.0 and math.copysign(1.0, H[first, i - first]) > 0.0:
            first += 1
        first_of[i] = first
        for j in range(lo, first):
            L[i, i - j] = 0.0


@nb.njit(cache=True)
def banded_cholesky_solve_from(H: np.ndarray, damping: float, rhs: np.ndarray, L: np.ndarray, out: np.ndarray,
                               first_of: np.ndarray) -> bool:
    """Return ``banded_cholesky_solve(H, damping, rhs, L, out)`` given ``band_starts(H, L, first_of)``.

    ``L``'s entries left of each row's first column must be the +0.0 ``band_starts`` wrote (the factor never
    writes them).
    """
    nvar, width = H.shape
    bw = width - 1
    # L[i, k] = chol[i, i - k]; row i's entries start as A's and take off chol[i, k] · chol[j, k] for k = lo, lo + 1,
    # ... as each chol[i, k] is found: the same subtractions in the same order as one inner product per entry
    # (chol[i, j] = (A[i, j] − Σ_{lo ≤ k < j} chol[i, k] · chol[j, k]) / chol[j, j]). The factor has no entry
    # left of A's first nonzero entry of the row (+0.0 exactly: nothing but +0.0 products is taken off +0.0), so
    # its products, ±0.0, are not taken off (they leave every entry as it is: no entry is ever -0.0, and the
    # entries of a row that passed are finite: a non-finite one makes its row's diagonal fail). Half the
    # variables' rows start well inside the band: an inactive acceleration hinge couples nothing.
    acc = np.empty(width)
    for i in range(nvar):
        first = first_of[i]
        for j in range(first, i + 1):
            acc[i - j] = H[j, i - j]
        acc[0] += damping
        for k in range(first, i):
            lik = acc[i - k] / L[k, 0]
            L[i, i - k] = lik
            for j in range(k + 1, i + 1):
                acc[i - j] -= lik * L[j, j - k]
        a = acc[0]
        if a <= 0.0 or not np.isfinite(a):
            return False
        L[i, 0] = math.sqrt(a)
    for i in range(nvar):
        a = rhs[i]
        for k in range(max(0, i - bw), i):
            a -= L[i, i - k] * out[k]
        out[i] = a / L[i, 0]
    for i in range(nvar - 1, -1, -1):
        a = out[i]
        for k in range(i + 1, min(nvar, i + bw + 1)):
            a -= L[k, k - i] * out[k]
        out[i] = a / L[i, 0]
    return True


@nb.njit(cache=True)
def _clamp_dts(x: np.ndarray, n: int, dt_min: float) -> None:
    """Keep every Δt of the interleaved band above ``dt_min``."""
    for i in range(n - 1):
        if x[4 * i + 3] < dt_min:
            x[4 * i + 3] = dt_min


@nb.njit(cache=True)
def lm_optimize(x: np.ndarray, n: int, fixed: np.ndarray, p: np.ndarray, footprint: np.ndarray,
                field: np.ndarray, fox: float, foy: float, fres: float, via: np.ndarray, via_pose: np.ndarray,
                obstacle_bound: np.ndarray, iterations: int) -> float:
    """Run ``iterations`` Levenberg–Marquardt steps on the interleaved band ``x`` in place; return ‖r‖².

    Damping follows Nielsen's rule (as g2o's Levenberg solver): shrink after a good step, double
    (and double the factor) after each rejected trial, at most ``MAX_TRIALS`` trials per iteration. Stops early once
    a step lowers the cost by less than ``CONVERGED_REL`` of it.

    A trial's rows go into a second set, which becomes the band's on acceptance, so a rejected trial leaves the
    band's rows in place; a trial whose motion rows alone cost at least the band's is rejected without its
    obstacle rows (the rows after them only add squares). Same steps as building every trial in full
    (``tests/reference/teb_reference.py``).
    """
    nvar = x.size
    mmax = count_rows(n, via.shape[0])
    R = np.zeros(mmax)
    S = np.zeros(mmax, dtype=np.int64)
    J = np.zeros((mmax, WINDOW))
    R_trial = np.zeros(mmax)
    S_trial = np.zeros(mmax, dtype=np.int64)
    J_trial = np.zeros((mmax, WINDOW))
    cos_t = np.empty(n)
    sin_t = np.empty(n)
    H = np.zeros((nvar, WINDOW))
    grad = np.zeros(nvar)
    L = np.zeros((nvar, WINDOW))
    step = np.zeros(nvar)
    trial = np.empty(nvar)
    neg = np.empty(nvar)
    first_of = np.empty(nvar, dtype=np.int64)
    dt_min = p[P_DT_MIN]
    m = build_rows(x, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound, R, S, J)
    cost = 0.0
    lam = -1.0
    nu = 2.0
    for _ in range(iterations):
        cost = accumulate_normal(R, S, J, m, fixed, H, grad)
        # the trials of an iteration solve with the same H: its rows' first columns are found once
        band_starts(H, L, first_of)
        if lam < 0.0:
            hmax = 0.0
            for i in range(nvar):
                hmax = max(hmax, H[i, 0])
            lam = 1e-5 * max(hmax, 1e-6)
        for i in range(nvar):
            neg[i] = -grad[i]
        improved = False
        converged = False
        for _trial in range(MAX_TRIALS):
            if not banded_cholesky_solve_from(H, lam, neg, L, step, first_of):
                lam *= nu
                nu *= 2.0
                continue
            predicted = 0.0
            for i in range(nvar):
                predicted += step[i] * (lam * step[i] - grad[i])
            if predicted <= CONVERGED_REL * cost:
                # even the model promises (almost) nothing: the band is at its optimum (its rows are not needed)
                break
            for i in range(nvar):
                trial[i] = x[i] + step[i]
            _clamp_dts(trial, n, dt_min)
            m_new = motion_rows(trial, n, p, R_trial, S_trial, J_trial, cos_t, sin_t)
            new_cost = 0.0
            for row in range(m_new):
                new_cost += R_trial[row] * R_trial[row]
            # (a NaN sum goes on: the full sum is NaN too and rejected below)
            if not new_cost >= cost:
                m_motion = m_new
                m_new = obstacle_rows(trial, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound,
                                      R_trial, S_trial, J_trial, m_new, cos_t, sin_t)
                # the sum goes on in row order, as over the whole set
                for row in range(m_motion, m_new):
                    new_cost += R_trial[row] * R_trial[row]
                if np.isfinite(new_cost) and new_cost < cost and predicted > 0.0:
                    rho = (cost - new_cost) / predicted
                    converged = cost - new_cost <= CONVERGED_REL * cost
                    x[:] = trial
                    cost = new_cost
                    m = m_new
                    R, R_trial = R_trial, R
                    S, S_trial = S_trial, S
                    J, J_trial = J_trial, J
                    lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                    nu = 2.0
                    improved = True
                    break
            lam *= nu
            nu *= 2.0
        if improved and converged:
            # a warm-started band is usually at its optimum already: further steps would not move it
            break
        if not improved:
            break
    for i in range(n):
        x[4 * i + 2] = wrap(x[4 * i + 2])
    return cost


@nb.njit(cache=True)
def band_cost(x: np.ndarray, n: int, p: np.ndarray, footprint: np.ndarray, field: np.ndarray, fox: float,
              foy: float, fres: float, via: np.ndarray, via_pose: np.ndarray, obstacle_bound: np.ndarray) -> float:
    """Return ‖r‖² of the interleaved band."""
    mmax = count_rows(n, via.shape[0])
    R = np.zeros(mmax)
    S = np.zeros(mmax, dtype=np.int64)
    J = np.zeros((mmax, WINDOW))
    m = build_rows(x, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound, R, S, J)
    total = 0.0
    for row in range(m):
        total += R[row] * R[row]
    return total


@nb.njit(cache=True)
def auto_resize(poses: np.ndarray, dts: np.ndarray, dt_ref: float, dt_hysteresis: float, min_samples: int,
                max_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the band resized so that every Δt is near ``dt_ref`` (teb's autoResize, total time kept).

    Deviation from teb: a too long *last* Δt is split or left as is instead of being cut to dt_ref,
    which would silently drop time from the band.
    """
    xs = [poses[i, 0] for i in range(poses.shape[0])]
    ys = [poses[i, 1] for i in range(poses.shape[0])]
    ts = [poses[i, 2] for i in range(poses.shape[0])]
    ds = [dts[i] for i in range(dts.shape[0])]
    modified = True
    rep = 0
    while modified and rep < 100:
        modified = False
        rep += 1
        i = 0
        while i < len(ds):
            n = len(xs)
            if ds[i] > dt_ref + dt_hysteresis and n < max_samples:
                if ds[i] > 2.0 * dt_ref:
                    half = 0.5 * ds[i]
                    ds[i] = half
                    ds.insert(i + 1, half)
                    xs.insert(i + 1, 0.5 * (xs[i] + xs[i + 1]))
                    ys.insert(i + 1, 0.5 * (ys[i] + ys[i + 1]))
                    ts.insert(i + 1, wrap(ts[i] + 0.5 * wrap(ts[i + 1] - ts[i])))
                    modified = True
                    continue
                if i < len(ds) - 1:
                    ds[i + 1] += ds[i] - dt_ref
                    ds[i] = dt_ref
            elif ds[i] < dt_ref - dt_hysteresis and n > min_samples:
                if i < len(ds) - 1:
                    ds[i + 1] += ds[i]
                    ds.pop(i)
                    xs.pop(i + 1)
                    ys.pop(i + 1)
                    ts.pop(i + 1)
                else:
                    ds[i - 1] += ds[i]
                    ds.pop(i)
                    xs.pop(i)
                    ys.pop(i)
                    ts.pop(i)
                modified = True
                continue
            i += 1
    n = len(xs)
    out_p = np.empty((n, 3))
    out_d = np.empty(n - 1)
    for i in range(n):
        out_p[i, 0] = xs[i]
        out_p[i, 1] = ys[i]
        out_p[i, 2] = ts[i]
    for i in range(n - 1):
        out_d[i] = ds[i]
    return out_p, out_d


@nb.njit(cache=True)
def polygon_hits_lethal(costs: np.ndarray, ox: float, oy: float, res: float, x: float, y: float, yaw: float,
                        polygon: np.ndarray, reach: float, lethal: int) -> bool:
    """Return whether a lethal cell centre lies inside or on the footprint polygon at (x, y, yaw).

    ``polygon`` is about ``base_link``; ``reach`` its circumscribed radius.
    """
    rows, cols = costs.shape
    reach += res
    c0 = max(int(math.floor((x - reach - ox) / res)), 0)
    c1 = min(int(math.floor((x + reach - ox) / res)), cols - 1)
    r0 = max(int(math.floor((y - reach - oy) / res)), 0)
    r1 = min(int(math.floor((y + reach - oy) / res)), rows - 1)
    c = math.cos(yaw)
    s = math.sin(yaw)
    for r in range(r0, r1 + 1):
        wy = oy + (r + 0.5) * res - y
        for col in range(c0, c1 + 1):
            if costs[r, col] != lethal:
                continue
            wx = ox + (col + 0.5) * res - x
            # the cell centre in the robot frame
            if point_polygon_distance(polygon, c * wx + s * wy, -s * wx + c * wy) <= 0.0:
                return True
    return False


@nb.njit(cache=True)
def polygon_hits_lethal_rows(costs: np.ndarray, ox: float, oy: float, res: float, x: float, y: float, yaw: float,
                             polygon: np.ndarray, lethal: int, field: np.ndarray) -> bool:
    """Return ``polygon_hits_lethal`` at (x, y, yaw), testing only the cells near the polygon's span of each row.

    A cell centre inside the polygon lies between the leftmost and rightmost points of the outline on its
    row's centre line, and one within ``res`` of the outline within ``res`` of a point of an edge whose
    height is within ``res`` of the line; so the cells outside that span widened by ``res`` are outside the
    polygon by more than ``res`` and the plain test (run on every other lethal cell) rejects them. ``field``
    is the distance field of ``costs == lethal``: a lazy field's lethal runs give the span's lethal cells
    without reading the others (an eager field: the span's cells are read).
    """
    rows, cols = costs.shape
    lazy = field.ndim == 3
    aux = _aux(field) if lazy else np.empty(0, dtype=np.int32)
    roff = _row_runs(cols)
    head = _aux_head(rows, cols)
    n = polygon.shape[0]
    c = math.cos(yaw)
    s = math.sin(yaw)
    vx = np.empty(n)
    vy = np.empty(n)
    y_lo = 1e300
    y_hi = -1e300
    for i in range(n):
        vx[i] = x + c * polygon[i, 0] - s * polygon[i, 1]
        vy[i] = y + s * polygon[i, 0] + c * polygon[i, 1]
        y_lo = min(y_lo, vy[i])
        y_hi = max(y_hi, vy[i])
    m = res
    r0 = max(int(math.floor((y_lo - m - oy) / res - 0.5)), 0)
    r1 = min(int(math.ceil((y_hi + m - oy) / res - 0.5)), rows - 1)
    for r in range(r0, r1 + 1):
        yc = oy + (r + 0.5) * res
        lo_y = yc - m
        hi_y = yc + m
        x_lo = 1e300
        x_hi = -1e300
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            ay, by = vy[i], vy[j]
            if min(ay, by) > hi_y or max(ay, by) < lo_y:
                continue
            ax, bx = vx[i], vx[j]
            dy = by - ay
            if abs(dy) <= 1e-12:
                x_lo = min(x_lo, min(ax, bx))
                x_hi = max(x_hi, max(ax, bx))
                continue
            # the part of the edge inside the strip lo_y..hi_y
            t0 = min(max((lo_y - ay) / dy, 0.0), 1.0)
            t1 = min(max((hi_y - ay) / dy, 0.0), 1.0)
            xa = ax + t0 * (bx - ax)
            xb = ax + t1 * (bx - ax)
            x_lo = min(x_lo, min(xa, xb))
            x_hi = max(x_hi, max(xa, xb))
        if x_lo > x_hi:
            continue
        c0 = max(int(math.floor((x_lo - m - ox) / res - 0.5)), 0)
        c1 = min(int(math.ceil((x_hi + m - ox) / res - 0.5)), cols - 1)
        wy = yc - y
        if lazy:
            for k in range(aux[roff + r], aux[roff + r + 1]):
                a = max(aux[head + 2 * k], c0)
                b = min(aux[head + 2 * k + 1], c1 + 1)
                for col in range(a, b):
                    wx = ox + (col + 0.5) * res - x
                    if point_polygon_distance(polygon, c * wx + s * wy, -s * wx + c * wy) <= 0.0:
                        return True
            continue
        for col in range(c0, c1 + 1):
            if costs[r, col] != lethal:
                continue
            wx = ox + (col + 0.5) * res - x
            # the cell centre in the robot frame (as polygon_hits_lethal)
            if point_polygon_distance(polygon, c * wx + s * wy, -s * wx + c * wy) <= 0.0:
                return True
    return False


@nb.njit(cache=True)
def band_collides(poses: np.ndarray, upto: int, costs: np.ndarray, ox: float, oy: float, res: float,
                  polygon: np.ndarray, reach: float, step_m: float, lethal: int, field: np.ndarray) -> bool:
    """Return whether the footprint polygon hits a lethal cell along poses 1..upto (interpolated every ``step_m``).

    ``field`` is the distance field of ``costs == lethal`` (``polygon_hits_lethal_rows``).
    """
    last = min(upto, poses.shape[0] - 1)
    for i in range(1, last + 1):
        x0, y0, t0 = poses[i - 1, 0], poses[i - 1, 1], poses[i - 1, 2]
        dx = poses[i, 0] - x0
        dy = poses[i, 1] - y0
        dth = wrap(poses[i, 2] - t0)
        k = max(1, int(math.ceil(max(math.hypot(dx, dy) / step_m, abs(dth) / 0.2))))
        # pose 0 is the robot itself: only points after it are checked
        for j in range(1, k + 1):
            f = j / k
            if polygon_hits_lethal_rows(costs, ox, oy, res, x0 + f * dx, y0 + f * dy, t0 + f * dth, polygon, lethal,
                                        field):
                return True
    return False


@nb.njit(cache=True)
def sample_points(field: np.ndarray, ox: float, oy: float, res: float, pts: np.ndarray) -> np.ndarray:
    """Return the field at every point (k, 2)."""
    out = np.empty(pts.shape[0])
    for k in range(pts.shape[0]):
        out[k] = sample_field(field, ox, oy, res, pts[k, 0], pts[k, 1])[0]
    return out


@nb.njit(cache=True, inline="always")
def _search_right(s: np.ndarray, value: float) -> int:
    """Return ``np.searchsorted(s, value, side="right")`` of a nondecreasing array: the first index past ``value``."""
    lo = 0
    hi = s.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if value < s[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@nb.njit(cache=True)
def local_goal_index(poses: np.ndarray, s: np.ndarray, i0: int, lookahead: float, rx: float, ry: float,
                     cutoff: float, x_lo: float, x_hi: float, y_lo: float, y_hi: float, half_width: float,
                     field: np.ndarray, ox: float, oy: float, res: float) -> tuple[int, int]:
    """Return (progress index, goal index) of ``TEBPlanner._local_goal_index`` on a plan's poses and arc lengths.

    The progress index moves to the nearest plan pose within ``lookahead`` + 1 m along the plan; the goal is
    the last pose after it within ``lookahead`` whose run from the progress index stays within ``cutoff`` of
    the robot (rx, ry) and strictly inside (x_lo, x_hi) × (y_lo, y_hi); a goal whose field value is below
    ``half_width`` is pulled back to the last pose after the progress index whose value is at least that (kept
    when there is none). The poses are tested from the goal back, so fewer rows of a lazy field are computed;
    the index is the plain version's, which tests every pose in order.
    """
    window = _search_right(s, s[i0] + lookahead + 1.0)
    best = np.inf
    arg = 0
    for i in range(i0, window):
        d = math.hypot(poses[i, 0] - rx, poses[i, 1] - ry)
        if d < best:  # the first of the nearest, as np.argmin
            best = d
            arg = i - i0
    i0 = i0 + arg
    end = _search_right(s, s[i0] + lookahead)
    size = end - i0
    last = size - 1 if size > 0 else 0
    for j in range(1, size):
        x = poses[i0 + j, 0]
        y = poses[i0 + j, 1]
        near = math.hypot(x - rx, y - ry) <= cutoff
        inside = x > x_lo and x < x_hi and y > y_lo and y < y_hi
        if not (near and inside):
            last = j - 1
            break
    # a goal inside an obstacle cannot be reached: pull it back along the plan to the last free pose before it;
    # the poses are tested from the goal back, so a clear goal samples one point (a lazy field computes only the
    # rows the band reads, not every row the plan crosses)
    if last >= 1 and not sample_field(field, ox, oy, res, float(poses[i0 + last, 0]),
                                      float(poses[i0 + last, 1]))[0] >= half_width:
        for j in range(last - 1, 0, -1):
            if sample_field(field, ox, oy, res, float(poses[i0 + j, 0]), float(poses[i0 + j, 1]))[0] >= half_width:
                last = j
                break
    return i0, i0 + last


@nb.njit(cache=True)
def all_finite(values: np.ndarray) -> bool:
    """Return ``np.isfinite(values).all()`` without the temporary boolean array (one compiled pass, stops early)."""
    for v in values.flat:  # noqa: SIM110 - numba compiles no generator expression inside all()
        if not np.isfinite(v):
            return False
    return True


@nb.njit(cache=True)
def band_min_clearance(poses: np.ndarray, footprint: np.ndarray, field: np.ndarray, ox: float, oy: float,
                       res: float, step_m: float) -> float:
    """Return the smallest footprint-model distance along the band after pose 0 (poses interpolated)."""
    best = 1e30
    for i in range(1, poses.shape[0]):
        x0, y0, t0 = poses[i - 1, 0], poses[i - 1, 1], poses[i - 1, 2]
        dx = poses[i, 0] - x0
        dy = poses[i, 1] - y0
        dth = wrap(poses[i, 2] - t0)
        k = max(1, int(math.ceil(math.hypot(dx, dy) / step_m)))
        for j in range(1, k + 1):
            f = j / k
            px, py, th = x0 + f * dx, y0 + f * dy, t0 + f * dth
            c, s = math.cos(th), math.sin(th)
            for q in range(footprint.shape[0]):
                lx, ly = footprint[q, 0], footprint[q, 1]
                d = sample_field(field, ox, oy, res, px + c * lx - s * ly, py + s * lx + c * ly)[0]
                best = min(best, d - footprint[q, 2])
    return best


@nb.njit(cache=True, inline="always")
def _model_distance(footprint: np.ndarray, field: np.ndarray, ox: float, oy: float, res: float, x: float,
                    y: float, c: float, s: float) -> float:
    """Return the footprint-model distance at a pose given by position and heading cosine/sine."""
    d = 1e30
    for q in range(footprint.shape[0]):
        lx, ly = footprint[q, 0], footprint[q, 1]
        v = sample_field(field, ox, oy, res, x + c * lx - s * ly, y + s * lx + c * ly)[0]
        d = min(d, v - footprint[q, 2])
    return d


@nb.njit(cache=True)
def passage_clearance(poses: np.ndarray, footprint: np.ndarray, field: np.ndarray, ox: float, oy: float,
                      res: float, enough: float, half_range_m: float, step_m: float) -> np.ndarray:
    """Return, per pose, the best footprint-model distance reachable by a sideways shift in free space.

    The shift goes out from the pose on both sides until the model touches an obstacle (so the answer
    belongs to the passage the pose is in, not to a neighbouring one) or ``half_range_m``; poses that
    already have ``enough`` distance are not searched.
    """
    n = poses.shape[0]
    out = np.empty(n)
    k_max = int(half_range_m / step_m)
    reach = footprint_reach(footprint)
    inner = 1e30
    for q in range(footprint.shape[0]):
        inner = min(inner, math.hypot(footprint[q, 0], footprint[q, 1]) - footprint[q, 2])
    for i in range(n):
        c, s = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        best = _model_distance(footprint, field, ox, oy, res, poses[i, 0], poses[i, 1], c, s)
        if best < enough:
            for side in (-1.0, 1.0):
                seen_free = best >= 0.0
                for k in range(1, k_max + 1):
                    shift = side * k * step_m
                    px, py = poses[i, 0] - s * shift, poses[i, 1] + c * shift
                    # the field is 1-Lipschitz (up to two cells of interpolation error, as in _pose_distance):
                    # centre − reach ≤ d ≤ centre + inner, so a shift that surely touches nothing and cannot
                    # beat the best so far needs no footprint samples
                    centre = sample_field(field, ox, oy, res, px, py)[0]
                    if centre - reach - 2.0 * res >= 0.0 and centre + inner + 2.0 * res <= best:
                        seen_free = True
                        continue
                    d = _model_distance(footprint, field, ox, oy, res, px, py, c, s)
                    if d < 0.0 and seen_free:
                        break
                    seen_free = seen_free or d >= 0.0
                    best = max(best, d)
                    if best >= enough:
                        break
        out[i] = best
    return out


@nb.njit(cache=True)
def window_min_along(poses: np.ndarray, values: np.ndarray, half_window_m: float) -> np.ndarray:
    """Return, per pose, the minimum of ``values`` over the poses within ``half_window_m`` along the band."""
    n = poses.shape[0]
    s = np.zeros(n)
    for i in range(1, n):
        s[i] = s[i - 1] + math.hypot(poses[i, 0] - poses[i - 1, 0], poses[i, 1] - poses[i - 1, 1])
    out = np.empty(n)
    for i in range(n):
        best = values[i]
        for j in range(n):
            if abs(s[j] - s[i]) <= half_window_m:
                best = min(best, values[j])
        out[i] = best
    return out


@nb.njit(cache=True)
def attach_via(poses: np.ndarray, via: np.ndarray) -> np.ndarray:
    """Return, for each via-point, the index of the nearest inner pose (monotonic along the band, as teb)."""
    n = poses.shape[0]
    out = np.zeros(via.shape[0], dtype=np.int64)
    if n < 3:
        return out
    start = 1
    for k in range(via.shape[0]):
        best = 1e30
        arg = start
        for i in range(start, n - 1):
            d = math.hypot(poses[i, 0] - via[k, 0], poses[i, 1] - via[k, 1])
            if d < best:
                best = d
                arg = i
        start = arg
        out[k] = arg
    return out


@nb.njit(cache=True)
def passage_bounds(poses: np.ndarray, footprint: np.ndarray, field: np.ndarray, ox: float, oy: float, res: float,
                   full: float, margin: float, half_range_m: float, window_m: float) -> np.ndarray:
    """Return per-pose obstacle bounds: ``full``, capped where a passage cannot give it (see teb.py)."""
    n = poses.shape[0]
    best = passage_clearance(poses, footprint, field, ox, oy, res, full + margin, half_range_m, 0.05)
    out = np.full(n, full)
    if best.min() - margin >= full:
        return out
    local = window_min_along(poses, best, window_m)
    for i in range(n):
        out[i] = max(min(full, local[i] - margin), 0.0)
    return out


@nb.njit(cache=True)
def optimize_band(poses: np.ndarray, dts: np.ndarray, p: np.ndarray, footprint: np.ndarray, field: np.ndarray,
                  fox: float, foy: float, fres: float, via: np.ndarray, dt_ref: float, dt_hysteresis: float,
                  min_samples: int, max_samples: int, outer: int, inner: int, adapt_factor: float, relax: bool,
                  passage_margin: float, passage_half_range_m: float, passage_window_m: float, first_pass: int = 0
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """Run teb's outer loop: resize, obstacle bounds, ``inner`` LM steps, raise the obstacle weight.

    ``p`` is the parameter vector at obstacle multiplier 1 (not modified). Passes ``first_pass`` to
    ``outer - 1`` run, pass ``it`` with the obstacle weight times ``adapt_factor ** it`` (teb: all passes
    from 0; a warm-started band may start later, see teb.py). Returns (poses, dts, ‖r‖² of the last pass).
    """
    q = p.copy()
    w_obstacle = p[P_W_OBSTACLE]
    full = p[P_MIN_OBSTACLE_DIST] + p[P_EPS]
    cost = math.nan
    ref = poses.copy()
    ref_bounds = np.full(ref.shape[0], full)
    start = min(max(first_pass, 0), outer - 1)
    for it in range(start, outer):
        poses, dts = auto_resize(poses, dts, dt_ref, dt_hysteresis, min_samples, max_samples)
        n = poses.shape[0]
        if relax and it == start:
            ref = poses.copy()
            ref_bounds = passage_bounds(poses, footprint, field, fox, foy, fres, full, passage_margin,
                                        passage_half_range_m, passage_window_m)
        # the passage search is the dearest part of a pass: later passes take the bound of the nearest pose
        # of the first one (the band moves little between passes)
        bounds = np.empty(n)
        for i in range(n):
            best = 1e30
            for j in range(ref.shape[0]):
                d = (poses[i, 0] - ref[j, 0]) ** 2 + (poses[i, 1] - ref[j, 1]) ** 2
                if d < best:
                    best = d
                    bounds[i] = ref_bounds[j]
        via_pose = attach_via(poses, via)
        x = np.empty(4 * n - 1)
        for i in range(n):
            x[4 * i] = poses[i, 0]
            x[4 * i + 1] = poses[i, 1]
            x[4 * i + 2] = poses[i, 2]
            if i < n - 1:
                x[4 * i + 3] = dts[i]
        fixed = np.zeros(4 * n - 1, dtype=np.bool_)
        fixed[0:3] = True
        fixed[4 * (n - 1):4 * (n - 1) + 3] = True
        q[P_W_OBSTACLE] = w_obstacle * adapt_factor ** it
        cost = lm_optimize(x, n, fixed, q, footprint, field, fox, foy, fres, via, via_pose, bounds, inner)
        poses = np.empty((n, 3))
        dts = np.empty(n - 1)
        for i in range(n):
            poses[i, 0] = x[4 * i]
            poses[i, 1] = x[4 * i + 1]
            poses[i, 2] = x[4 * i + 2]
            if i < n - 1:
                dts[i] = x[4 * i + 3]
    return poses, dts, cost
