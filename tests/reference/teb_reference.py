"""The plain TEB kernels: the oracles of ``ctxnav.nav.teb_kernels.build_rows``, ``accumulate_normal``,
``lm_optimize`` and ``banded_cholesky_solve``.

``build_rows`` computes every segment's speed and turn rate and every pose's heading cosine and sine once per
call; ``build_rows_plain`` is the same penalty code as it was before that, each row computing what it needs itself.
``accumulate_normal_plain`` adds every pair of a row's window to the normal matrix, zero or not;
``lm_optimize_plain`` builds every trial's rows in full into the one set of rows (and rebuilds the band's rows
after a failed iteration); ``banded_cholesky_solve_plain`` computes each factor entry as one inner product.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ctxnav.nav.teb_kernels import (
    CONVERGED_REL,
    MAX_TRIALS,
    P_ACC_LIM_THETA,
    P_ACC_LIM_X,
    P_DT_MIN,
    P_EPS,
    P_GOAL_ACC,
    P_INFLATION_DIST,
    P_MAX_VEL_THETA,
    P_MAX_VEL_X,
    P_MAX_VEL_X_BACKWARDS,
    P_MIN_OBSTACLE_DIST,
    P_START_ACC,
    P_START_V,
    P_START_W,
    P_W_ACC_THETA,
    P_W_ACC_X,
    P_W_FORWARD,
    P_W_INFLATION,
    P_W_NH,
    P_W_OBSTACLE,
    P_W_TIME,
    P_W_VEL_THETA,
    P_W_VEL_X,
    P_W_VIAPOINT,
    WINDOW,
    _clamp_dts,
    _emit,
    _hinge_interval,
    _omega,
    _pose_distance,
    _velocity,
    accumulate_normal,
    build_rows,
    count_rows,
    footprint_reach,
    wrap,
)


@nb.njit
def build_rows_plain(x: np.ndarray, n: int, p: np.ndarray, footprint: np.ndarray, field: np.ndarray, fox: float,
               foy: float, fres: float, via: np.ndarray, via_pose: np.ndarray, obstacle_bound: np.ndarray,
               R: np.ndarray, S: np.ndarray, J: np.ndarray) -> int:
    """Fill the penalty rows of the band ``x`` (interleaved, ``n`` poses); return the number of rows.

    ``footprint`` rows are (lx, ly, radius) points/circles of the footprint model in the robot frame;
    the obstacle distance of a pose is the minimum over them of field(point) − radius (teb's meaning:
    distance from the model's boundary). ``obstacle_bound[i]`` is the distance below which pose ``i``
    is penalised (``min_obstacle_dist + penalty_epsilon`` unless a passage is narrower, see teb.py).
    ``via[k]`` is attracted by pose ``via_pose[k]``.
    """
    g = np.zeros(WINDOW)
    h = np.zeros(WINDOW)
    eps = p[P_EPS]
    m = 0
    for i in range(n - 1):
        s = 4 * i
        # velocity limits
        g[:] = 0.0
        v = _velocity(x, s, g, 0)
        e, de = _hinge_interval(v, -p[P_MAX_VEL_X_BACKWARDS], p[P_MAX_VEL_X], eps)
        m = _emit(R, S, J, m, s, p[P_W_VEL_X], e, de, g)
        g[:] = 0.0
        w = _omega(x, s, g, 0)
        e, de = _hinge_interval(w, -p[P_MAX_VEL_THETA], p[P_MAX_VEL_THETA], eps)
        m = _emit(R, S, J, m, s, p[P_W_VEL_THETA], e, de, g)
        # non-holonomic kinematics and forward drive
        xa, ya, ta, xb, yb, tb = x[s], x[s + 1], x[s + 2], x[s + 4], x[s + 5], x[s + 6]
        dx = xb - xa
        dy = yb - ya
        ca, sa, cb, sb = math.cos(ta), math.sin(ta), math.cos(tb), math.sin(tb)
        g[:] = 0.0
        f = (ca + cb) * dy - (sa + sb) * dx
        g[0] = sa + sb
        g[1] = -(ca + cb)
        g[2] = -sa * dy - ca * dx
        g[4] = -(sa + sb)
        g[5] = ca + cb
        g[6] = -sb * dy - cb * dx
        m = _emit(R, S, J, m, s, p[P_W_NH], f, 1.0, g)
        g[:] = 0.0
        proj = dx * ca + dy * sa
        if proj < 0.0:
            g[0] = ca
            g[1] = sa
            g[2] = dx * sa - dy * ca
            g[4] = -ca
            g[5] = -sa
            m = _emit(R, S, J, m, s, p[P_W_FORWARD], -proj, 1.0, g)
        else:
            m = _emit(R, S, J, m, s, p[P_W_FORWARD], 0.0, 0.0, g)
        # time optimality
        g[:] = 0.0
        g[0] = 1.0
        m = _emit(R, S, J, m, s + 3, p[P_W_TIME], x[s + 3], 1.0, g)
    # accelerations between consecutive segments
    for i in range(1, n - 1):
        s = 4 * (i - 1)
        t_sum = x[s + 3] + x[s + 7]
        for angular in range(2):
            g[:] = 0.0
            h[:] = 0.0
            if angular == 0:
                v1 = _velocity(x, s, h, 0)
                v2 = _velocity(x, s + 4, g, 4)
                lim, wgt = p[P_ACC_LIM_X], p[P_W_ACC_X]
            else:
                v1 = _omega(x, s, h, 0)
                v2 = _omega(x, s + 4, g, 4)
                lim, wgt = p[P_ACC_LIM_THETA], p[P_W_ACC_THETA]
            acc = 2.0 * (v2 - v1) / t_sum
            for k in range(WINDOW):
                g[k] = 2.0 * (g[k] - h[k]) / t_sum
            g[3] -= acc / t_sum
            g[7] -= acc / t_sum
            e, de = _hinge_interval(acc, -lim, lim, eps)
            m = _emit(R, S, J, m, s, wgt, e, de, g)
    # acceleration from the measured start velocity and towards standstill at the goal
    for angular in range(2):
        lim = p[P_ACC_LIM_THETA] if angular else p[P_ACC_LIM_X]
        wgt = p[P_W_ACC_THETA] if angular else p[P_W_ACC_X]
        g[:] = 0.0
        if p[P_START_ACC] > 0.0:
            dt = x[3]
            v2 = _omega(x, 0, g, 0) if angular else _velocity(x, 0, g, 0)
            v1 = p[P_START_W] if angular else p[P_START_V]
            acc = (v2 - v1) / dt
            for k in range(WINDOW):
                g[k] = g[k] / dt
            g[3] -= acc / dt
            e, de = _hinge_interval(acc, -lim, lim, eps)
            m = _emit(R, S, J, m, 0, wgt, e, de, g)
        else:
            m = _emit(R, S, J, m, 0, 0.0, 0.0, 0.0, g)
        g[:] = 0.0
        s = 4 * (n - 2)
        if p[P_GOAL_ACC] > 0.0:
            dt = x[s + 3]
            v1 = _omega(x, s, g, 0) if angular else _velocity(x, s, g, 0)
            acc = -v1 / dt
            for k in range(WINDOW):
                g[k] = -g[k] / dt
            g[3] -= acc / dt
            e, de = _hinge_interval(acc, -lim, lim, eps)
            m = _emit(R, S, J, m, s, wgt, e, de, g)
        else:
            m = _emit(R, S, J, m, s, 0.0, 0.0, 0.0, g)
    # obstacles: minimum distance and inflation, measured from the footprint model's boundary
    min_d = p[P_MIN_OBSTACLE_DIST]
    infl = p[P_INFLATION_DIST]
    reach = footprint_reach(footprint)
    far = infl
    for i in range(n):
        far = max(far, obstacle_bound[i])
    for i in range(1, n - 1):
        s = 4 * i
        best, bgx, bgy, bgt = _pose_distance(footprint, reach, far, field, fox, foy, fres, x[s], x[s + 1], x[s + 2])
        g[:] = 0.0
        g[0] = bgx
        g[1] = bgy
        g[2] = bgt
        bound = obstacle_bound[i]
        if best < bound:
            m = _emit(R, S, J, m, s, p[P_W_OBSTACLE], bound - best, -1.0, g)
        else:
            m = _emit(R, S, J, m, s, 0.0, 0.0, 0.0, g)
        if infl > min_d and best < infl:
            m = _emit(R, S, J, m, s, p[P_W_INFLATION], infl - best, -1.0, g)
        else:
            m = _emit(R, S, J, m, s, 0.0, 0.0, 0.0, g)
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
            m = _emit(R, S, J, m, s, p[P_W_OBSTACLE], bound - best, -1.0, g)
        else:
            m = _emit(R, S, J, m, s, 0.0, 0.0, 0.0, g)
    # via-points: squared distance to the attached pose
    for k in range(via.shape[0]):
        s = 4 * via_pose[k]
        for axis in range(2):
            g[:] = 0.0
            g[axis] = 1.0
            m = _emit(R, S, J, m, s, p[P_W_VIAPOINT], x[s + axis] - via[k, axis], 1.0, g)
    return m


@nb.njit
def banded_cholesky_solve_plain(H: np.ndarray, damping: float, rhs: np.ndarray, L: np.ndarray,
                          out: np.ndarray) -> bool:
    """Solve (H + damping·I) out = rhs as ``banded_cholesky_solve`` did: each factor entry one inner product."""
    nvar, width = H.shape
    bw = width - 1
    # L[i, k] = chol[i, i - k]
    for i in range(nvar):
        lo = max(0, i - bw)
        for j in range(lo, i + 1):
            a = H[j, i - j]
            if i == j:
                a += damping
            kmin = max(lo, j - bw)
            for k in range(kmin, j):
                a -= L[i, i - k] * L[j, j - k]
            if i == j:
                if a <= 0.0 or not np.isfinite(a):
                    return False
                L[i, 0] = math.sqrt(a)
            else:
                L[i, i - j] = a / L[j, 0]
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


@nb.njit
def lm_optimize_plain(x: np.ndarray, n: int, fixed: np.ndarray, p: np.ndarray, footprint: np.ndarray,
                field: np.ndarray, fox: float, foy: float, fres: float, via: np.ndarray, via_pose: np.ndarray,
                obstacle_bound: np.ndarray, iterations: int) -> float:
    """Run ``iterations`` LM steps on ``x`` in place as ``lm_optimize`` did: each trial builds all rows in one set."""
    nvar = x.size
    mmax = count_rows(n, via.shape[0])
    R = np.zeros(mmax)
    S = np.zeros(mmax, dtype=np.int64)
    J = np.zeros((mmax, WINDOW))
    H = np.zeros((nvar, WINDOW))
    grad = np.zeros(nvar)
    L = np.zeros((nvar, WINDOW))
    step = np.zeros(nvar)
    trial = np.empty(nvar)
    neg = np.empty(nvar)
    dt_min = p[P_DT_MIN]
    m = build_rows(x, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound, R, S, J)
    cost = 0.0
    lam = -1.0
    nu = 2.0
    for _ in range(iterations):
        cost = accumulate_normal(R, S, J, m, fixed, H, grad)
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
            if not banded_cholesky_solve_plain(H, lam, neg, L, step):
                lam *= nu
                nu *= 2.0
                continue
            for i in range(nvar):
                trial[i] = x[i] + step[i]
            _clamp_dts(trial, n, dt_min)
            m_new = build_rows(trial, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound,
                               R, S, J)
            new_cost = 0.0
            for row in range(m_new):
                new_cost += R[row] * R[row]
            predicted = 0.0
            for i in range(nvar):
                predicted += step[i] * (lam * step[i] - grad[i])
            if predicted <= CONVERGED_REL * cost:
                # even the model promises (almost) nothing: the band is at its optimum
                break
            if np.isfinite(new_cost) and new_cost < cost and predicted > 0.0:
                rho = (cost - new_cost) / predicted
                converged = cost - new_cost <= CONVERGED_REL * cost
                x[:] = trial
                cost = new_cost
                m = m_new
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
            # rows currently hold the last rejected trial: restore them for the caller's next pass
            m = build_rows(x, n, p, footprint, field, fox, foy, fres, via, via_pose, obstacle_bound, R, S, J)
            break
    for i in range(n):
        x[4 * i + 2] = wrap(x[4 * i + 2])
    return cost


@nb.njit
def accumulate_normal_plain(R: np.ndarray, S: np.ndarray, J: np.ndarray, m: int, fixed: np.ndarray,
                      H: np.ndarray, grad: np.ndarray) -> float:
    """Build ``H`` and ``grad`` as ``accumulate_normal`` did: every pair of a row's window, zero or not."""
    nvar = grad.size
    H[:, :] = 0.0
    grad[:] = 0.0
    cost = 0.0
    for row in range(m):
        r = R[row]
        cost += r * r
        if r == 0.0:
            # an inactive hinge contributes nothing (its derivative is zero there too)
            continue
        s = S[row]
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
    for i in range(nvar):
        if fixed[i]:
            H[i, :] = 0.0
            H[i, 0] = 1.0
            grad[i] = 0.0
    return cost
