"""The plain TEB penalty rows: the oracle of ``ctxnav.nav.teb_kernels.build_rows``.

``build_rows`` computes every segment's speed and turn rate and every pose's heading cosine and sine once per
call; this is the same penalty code as it was before that, each row computing what it needs itself.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ctxnav.nav.teb_kernels import (
    P_ACC_LIM_THETA,
    P_ACC_LIM_X,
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
    _emit,
    _hinge_interval,
    _omega,
    _pose_distance,
    _velocity,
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


