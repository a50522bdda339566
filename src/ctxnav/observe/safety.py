"""The safety observer: braking distance against the clearance of the footprint.

``d_brake = v² / (2·a_max)``; ``d_obs`` is the distance from the outline of the footprint polygon (about
``base_link``) to the nearest valid lidar return, the returns placed by the lidar's mount pose about
``base_link``; safety is 0 when ``d_obs`` is 0 (a return on or inside the footprint: contact), 1 when
``d_obs ≥ d_brake`` (and when the robot is at rest), else ``d_obs / d_brake``.

Speed: the paper writes ``v_x``; this module uses ``|v_x|`` because a robot backing up needs the same
distance to stop, and the clearance is measured all around the footprint anyway (the lidar's blind
sector behind the robot simply contributes no returns).

Lidar returns follow REP 117: ``+inf`` (no return), NaN (invalid measurement) and finite ranges outside
``[range_min, range_max]`` (how pre-REP-117 drivers flag invalid readings; costmap_2d drops them too) are
not returns; ``-inf`` (an object closer than ``range_min``) is a return at ``range_min``, which for a
lidar inside the body lies inside the footprint, so it reads as contact (``d_obs = 0``).

A scan without a single return (all ``+inf`` or NaN, every range outside its interval, or
``range_max < range_min``) says nothing about the clearance: :func:`scan_has_return` flags it, and the
observer suite then reports NaN for ``d_obs`` and ``safety`` instead of the 1.0 an empty world would give.

The paper's own node (paper mode, :func:`paper_clearance` and :func:`paper_safety`) measured ``d_obs``
differently: ``min_i (r_i - d_robot(θ_i))`` over the raw ranges in the lidar's own frame, with the body
model ``d_robot(θ) = 0.2·|cos θ|`` for ``|θ| < 54°`` else ``0.275·|sin θ|``, and safety
``min(1, d_obs / d_brake)`` with the signed odometry ``v_x``. "Raw" here: no ``[range_min, range_max]``
filter (a finite range below ``range_min`` or beyond ``range_max`` is used as it is); ``+inf`` is kept and
never wins the minimum; NaN is skipped (``numpy.min`` over the array would return NaN for the whole scan
and Python's ``min`` would depend on where the NaN sits, neither of which says anything about clearance);
``-inf`` (closer than ``range_min``, REP 117) reads as ``range_min``. ``d_obs`` may be negative (a return
inside the body model); the paper defines safety as 0 when the robot hits an obstacle, and in its body model
``d_obs ≤ 0`` is that hit, so the paper's safety is 0 there (without it the quotient explodes near rest,
to about -1e31 at ``|v_x|`` ~ 1e-17 m/s).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ctxnav.observe.errors import ObserverError
from ctxnav.sim.lidar import Scan
from ctxnav.world.footprint import point_polygon_distance
from ctxnav.world.robot import RobotDescription

_BOX_MARGIN_M = 1e-9  # far above the rounding of a box distance, far below any distance that matters
_REANCHOR_BEAMS = 32  # re-evaluate cos/sin exactly this often; the rotation recurrence drifts ~1 ulp per beam


def braking_distance(v: float, a_max: float = 0.5) -> float:
    """Return the distance in metres needed to stop from speed ``v`` at deceleration ``a_max``.

    Args:
        v: linear speed in m/s (its magnitude is used: backing up brakes too).
        a_max: braking deceleration in m/s², > 0.

    Returns:
        ``v² / (2·a_max)`` in metres.

    Raises:
        ObserverError: if ``a_max`` is not positive.
    """
    if not a_max > 0.0:
        raise ObserverError(f"a_max must be > 0 m/s², got {a_max!r}")
    return v * v / (2.0 * a_max)


def safety(v: float, d_obs: float, a_max: float = 0.5) -> float:
    """Return the step safety in [0, 1]: 0 in contact, 1 if the robot stops in time, else d_obs / d_brake.

    Args:
        v: linear speed in m/s (magnitude used).
        d_obs: clearance between the footprint edge and the nearest return in metres (inf: no return).
        a_max: braking deceleration in m/s².

    Returns:
        0.0 when ``d_obs`` is 0 (contact, moving or not), 1.0 at rest or when ``d_obs ≥ d_brake``,
        otherwise ``d_obs / d_brake``.

    Raises:
        ObserverError: if ``a_max`` is not positive or ``d_obs`` is NaN or negative.
    """
    if not d_obs >= 0.0:
        raise ObserverError(f"d_obs must be >= 0 m (inf for no return), got {d_obs!r}")
    d_brake = braking_distance(v, a_max)
    if d_obs == 0.0:
        return 0.0
    if d_brake == 0.0 or d_obs >= d_brake:
        return 1.0
    return d_obs / d_brake


@nb.njit(cache=True)
def scan_has_return(ranges: np.ndarray, range_min: float, range_max: float) -> bool:
    """Return whether a scan has a return: a finite ``range_min <= r < range_max`` or a -inf (closer than range_min).

    The interval is laser_geometry's (and the costmaps'): a range at ``range_max`` is no return.
    """
    for i in range(ranges.shape[0]):
        r = ranges[i]
        if r == -math.inf or (range_min <= r < range_max):
            return True
    return False


@nb.njit(cache=True)
def _group_clearance(ranges: np.ndarray, g: int, angle_min: float, angle_inc: float, ci: float, si: float,
                     range_min: float, range_max: float, polygon: np.ndarray, lidar_x: float, lidar_y: float,
                     cm: float, sm: float, reach: float, box: tuple[float, float, float, float], best: float) -> float:
    """Return ``min(best, d)`` over the valid returns of beam group ``g`` (``_REANCHOR_BEAMS`` beams), 0 inside.

    The beams' bearings start exactly at the group's first beam and turn by the rotation recurrence.
    """
    x_lo, x_hi, y_lo, y_hi = box
    c = 1.0
    s = 0.0
    i0 = g * _REANCHOR_BEAMS
    for i in range(i0, min(ranges.shape[0], i0 + _REANCHOR_BEAMS)):
        if i == i0:
            a = angle_min + angle_inc * i
            c = math.cos(a)
            s = math.sin(a)
        else:
            c, s = c * ci - s * si, s * ci + c * si
        r = ranges[i]
        if r == -math.inf:
            r = range_min
        elif not (range_min <= r <= range_max):
            continue
        if r - reach >= best:
            continue
        qx = r * c
        qy = r * s
        px = lidar_x + cm * qx - sm * qy
        py = lidar_y + sm * qx + cm * qy
        ex = max(x_lo - px, 0.0, px - x_hi)
        ey = max(y_lo - py, 0.0, py - y_hi)
        if math.sqrt(ex * ex + ey * ey) - _BOX_MARGIN_M >= best:
            continue
        d = point_polygon_distance(polygon, px, py)
        if d <= 0.0:
            return 0.0
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def clearance_kernel(ranges: np.ndarray, angle_min: float, angle_inc: float, range_min: float,
                     range_max: float, polygon: np.ndarray, lidar_x: float, lidar_y: float,
                     lidar_yaw: float) -> float:
    """Return the distance from a footprint polygon to the nearest valid return (0 inside, inf if none).

    ``polygon`` is about ``base_link``; the returns are in the lidar frame, mounted at
    (``lidar_x``, ``lidar_y``, ``lidar_yaw``) about ``base_link``.
    """
    # every point of the polygon is within this distance of the lidar: a return farther than best + reach
    # cannot be nearer than best
    reach = 0.0
    for k in range(polygon.shape[0]):
        reach = max(reach, math.hypot(polygon[k, 0] - lidar_x, polygon[k, 1] - lidar_y))
    # the polygon lies in its bounding box, so a return's distance to the box bounds its distance to the
    # polygon from below (for a rectangular footprint it is that distance): only returns whose box distance
    # could beat the best so far need the polygon (the margin keeps a rounding difference from skipping a tie)
    box = (polygon[:, 0].min(), polygon[:, 0].max(), polygon[:, 1].min(), polygon[:, 1].max())
    cm = math.cos(lidar_yaw)
    sm = math.sin(lidar_yaw)
    ci = math.cos(angle_inc)
    si = math.sin(angle_inc)
    # the nearest valid return of each group of beams (a group starts its bearings afresh, so it can be skipped
    # whole): the group of the nearest return is scanned first, so the best starts small and the other groups
    # are skipped whole or prune most of their beams; the minimum does not depend on the order of the groups
    n_groups = -(-ranges.shape[0] // _REANCHOR_BEAMS)
    if n_groups == 0:
        return math.inf
    near = np.empty(n_groups)
    for g in range(n_groups):
        m = math.inf
        for i in range(g * _REANCHOR_BEAMS, min(ranges.shape[0], (g + 1) * _REANCHOR_BEAMS)):
            r = ranges[i]
            if r == -math.inf:
                r = range_min
            elif not (range_min <= r <= range_max):
                continue
            m = min(m, r)
        near[g] = m
    first = np.argmin(near)
    best = math.inf
    if near[first] == math.inf:
        return best
    for k in range(-1, n_groups):
        g = first if k < 0 else k
        if (k >= 0 and g == first) or near[g] - reach >= best:
            continue  # every return of the group is at least as far as the best (as each beam's own test)
        best = _group_clearance(ranges, g, angle_min, angle_inc, ci, si, range_min, range_max, polygon, lidar_x,
                                lidar_y, cm, sm, reach, box, best)
        if best <= 0.0:
            return 0.0
    return best


PAPER_BODY_FRONT_M = 0.2  # the paper's body model: half-length along the beam within ±54°
PAPER_BODY_SIDE_M = 0.275  # and half-width beyond
PAPER_BODY_SPLIT_RAD = math.radians(54.0)


@nb.njit(cache=True)
def paper_body_distance(theta: float) -> float:
    """Return the paper's body model ``d_robot(θ)``: ``0.2·|cos θ|`` for ``|θ| < 54°``, else ``0.275·|sin θ|``."""
    if abs(theta) < PAPER_BODY_SPLIT_RAD:
        return PAPER_BODY_FRONT_M * abs(math.cos(theta))
    return PAPER_BODY_SIDE_M * abs(math.sin(theta))


@nb.njit(cache=True)
def paper_clearance(ranges: np.ndarray, angle_min: float, angle_inc: float, range_min: float) -> float:
    """Return the paper's ``d_obs = min_i (r_i - d_robot(θ_i))`` over raw ranges (inf if every range is +inf/NaN).

    ``θ_i = angle_min + i·angle_inc`` is the bearing in the lidar's own frame; NaN is skipped, -inf reads
    as ``range_min``, every other value (also outside ``[range_min, range_max]``) is used as recorded.
    """
    best = math.inf
    for i in range(ranges.shape[0]):
        r = ranges[i]
        if math.isnan(r) or r == math.inf:
            continue
        if r == -math.inf:
            r = range_min
        d = r - paper_body_distance(angle_min + angle_inc * i)
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def paper_body_distances(angle_min: float, angle_inc: float, beams: int) -> np.ndarray:
    """Return ``d_robot(θ_i)`` of every beam ``θ_i = angle_min + i·angle_inc`` (the values ``paper_clearance`` uses)."""
    out = np.empty(beams)
    for i in range(beams):
        out[i] = paper_body_distance(angle_min + angle_inc * i)
    return out


@nb.njit(cache=True)
def paper_clearance_of(ranges: np.ndarray, body: np.ndarray, range_min: float) -> float:
    """Return ``paper_clearance`` with the beams' body distances given (``paper_body_distances`` of the scan).

    Why: the scan's geometry is fixed, so the observer computes the 720 cosines and sines once, not every step.
    """
    best = math.inf
    for i in range(ranges.shape[0]):
        r = ranges[i]
        if math.isnan(r) or r == math.inf:
            continue
        if r == -math.inf:
            r = range_min
        d = r - body[i]
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def scan_clearances(ranges: np.ndarray, angle_min: float, angle_inc: float, range_min: float, range_max: float,
                    polygon: np.ndarray, lidar_x: float, lidar_y: float, lidar_yaw: float,
                    body: np.ndarray) -> tuple[bool, float, float]:
    """Return ``scan_has_return``, ``clearance_kernel`` and ``paper_clearance_of`` (with ``body``) of one scan.

    Both clearances are NaN on a scan without a return; the paper's is NaN too when ``body`` is empty
    (exact mode). Why one call: the observer needs the three every step, and each compiled call costs its
    argument checks.
    """
    if not scan_has_return(ranges, range_min, range_max):
        return False, math.nan, math.nan
    d_exact = clearance_kernel(ranges, angle_min, angle_inc, range_min, range_max, polygon, lidar_x, lidar_y,
                               lidar_yaw)
    d_paper = paper_clearance_of(ranges, body, range_min) if body.shape[0] > 0 else math.nan
    return True, d_exact, d_paper


def paper_safety(v_x: float, d_obs: float, a_max: float = 0.5) -> float:
    """Return the paper's safety ``min(1, d_obs / d_brake)`` with ``d_brake = v_x² / (2·a_max)``.

    A return on or inside the body model (``d_obs ≤ 0``) is a hit: 0.0, as the paper defines it. At rest
    (``d_brake = 0``) the quotient is undefined: 1.0 for ``d_obs > 0``.

    Raises:
        ObserverError: if ``a_max`` is not positive or ``d_obs`` is NaN.
    """
    if math.isnan(d_obs):
        raise ObserverError("d_obs must not be NaN (inf for no return)")
    if d_obs <= 0.0:
        return 0.0
    d_brake = braking_distance(v_x, a_max)
    if d_brake == 0.0:
        return 1.0
    return min(1.0, d_obs / d_brake)


def footprint_clearance(scan: Scan, robot: RobotDescription) -> float:
    """Return ``d_obs``: the distance from the footprint outline to the nearest valid lidar return.

    The returns are in the lidar frame, which sits at ``robot.lidar.pose`` about ``base_link`` (the scan
    is the robot's own lidar, so its mount comes from the description); the footprint is
    ``robot.polygon`` about ``base_link``.

    Args:
        scan: the laser scan (REP 117 ranges).
        robot: the robot description (footprint polygon and lidar pose).

    Returns:
        Distance in metres; 0.0 if a return lies inside or on the footprint; inf if there is no return.

    Raises:
        ObserverError: if the ranges are not a 1-D array.
    """
    ranges = scan.ranges
    if ranges.ndim != 1:
        raise ObserverError(f"scan ranges must be 1-D, got shape {ranges.shape}")
    lx, ly, lyaw = robot.lidar.pose
    return clearance_kernel(ranges, scan.angle_min_rad, scan.angle_increment_rad, scan.range_min_m,
                            scan.range_max_m, robot.polygon.vertices, lx, ly, lyaw)


def footprint_clearance_numpy(scan: Scan, robot: RobotDescription) -> float:
    """Return ``d_obs`` by the straightforward per-return polygon distance (test oracle and benchmark baseline)."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    r = np.where(r == -np.inf, scan.range_min_m, r)
    valid = (r >= scan.range_min_m) & (r <= scan.range_max_m)
    if not valid.any():
        return math.inf
    a = scan.angles()[valid]
    rv = r[valid]
    lx, ly, lyaw = robot.lidar.pose
    px = lx + rv * np.cos(a + lyaw)
    py = ly + rv * np.sin(a + lyaw)
    d = min(robot.polygon.distance_to(float(x), float(y)) for x, y in zip(px, py, strict=True))
    return max(d, 0.0)
