"""The safety observer (SPEC §6): braking distance against the clearance of the footprint.

``d_brake = v² / (2·a_max)``; ``d_obs`` is the distance from the edge of the rectangular footprint to the
nearest valid lidar return; safety is 1 when ``d_obs ≥ d_brake`` (and when the robot is at rest), else
``d_obs / d_brake``.

Speed: the SPEC writes ``v_x``; this module uses ``|v_x|`` because a robot backing up needs the same
distance to stop, and the clearance is measured all around the footprint anyway (the lidar's blind
sector behind the robot simply contributes no returns).

Lidar returns follow REP 117: ``+inf`` (no return), NaN (invalid measurement) and finite ranges outside
``[range_min, range_max]`` (how pre-REP-117 drivers flag invalid readings; costmap_2d drops them too) are
not returns; ``-inf`` (an object closer than ``range_min``) is a return at ``range_min``, which for a
lidar at the base centre lies inside the footprint, so it reads as contact (``d_obs = 0``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ctxnav.observe.errors import ObserverError
from ctxnav.sim.lidar import Scan
from ctxnav.world.geometry import Footprint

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
    """Return the step safety in [0, 1]: 1 if the robot stops before the nearest return, else d_obs/d_brake.

    Args:
        v: linear speed in m/s (magnitude used).
        d_obs: clearance between the footprint edge and the nearest return in metres (inf: no return).
        a_max: braking deceleration in m/s².

    Returns:
        1.0 at rest or when ``d_obs ≥ d_brake``, otherwise ``d_obs / d_brake``.

    Raises:
        ObserverError: if ``a_max`` is not positive or ``d_obs`` is NaN or negative.
    """
    if not d_obs >= 0.0:
        raise ObserverError(f"d_obs must be >= 0 m (inf for no return), got {d_obs!r}")
    d_brake = braking_distance(v, a_max)
    if d_brake == 0.0 or d_obs >= d_brake:
        return 1.0
    return d_obs / d_brake


@nb.njit(cache=True)
def clearance_kernel(ranges: np.ndarray, angle_min: float, angle_inc: float, range_min: float,
                     range_max: float, half_length: float, half_width: float) -> float:
    """Return the distance from a centred rectangle to the nearest valid return (0 inside, inf if none)."""
    best = math.inf
    circumscribed = math.sqrt(half_length * half_length + half_width * half_width)
    ci = math.cos(angle_inc)
    si = math.sin(angle_inc)
    c = 1.0
    s = 0.0
    for i in range(ranges.shape[0]):
        if i % _REANCHOR_BEAMS == 0:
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
        # every point of the rectangle is within the circumscribed radius of the centre
        if r - circumscribed >= best:
            continue
        dx = abs(r * c) - half_length
        dy = abs(r * s) - half_width
        if dx <= 0.0 and dy <= 0.0:
            return 0.0
        if dx <= 0.0:
            d = dy
        elif dy <= 0.0:
            d = dx
        else:
            d = math.sqrt(dx * dx + dy * dy)
        if d < best:
            best = d
    return best


def footprint_clearance(scan: Scan, footprint: Footprint) -> float:
    """Return ``d_obs``: the distance from the footprint edge to the nearest valid lidar return.

    The lidar sits at the base centre and the footprint is the rectangle of ``footprint`` centred there,
    both in the robot frame.

    Args:
        scan: the laser scan (REP 117 ranges).
        footprint: the rectangular robot footprint.

    Returns:
        Distance in metres; 0.0 if a return lies inside or on the footprint; inf if there is no return.

    Raises:
        ObserverError: if the ranges are not a 1-D array.
    """
    ranges = scan.ranges
    if ranges.ndim != 1:
        raise ObserverError(f"scan ranges must be 1-D, got shape {ranges.shape}")
    return clearance_kernel(ranges, scan.angle_min_rad, scan.angle_increment_rad, scan.range_min_m,
                            scan.range_max_m, 0.5 * footprint.length_m, 0.5 * footprint.width_m)


def footprint_clearance_numpy(scan: Scan, footprint: Footprint) -> float:
    """Return ``d_obs`` by the straightforward numpy computation (test oracle and benchmark baseline)."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    r = np.where(r == -np.inf, scan.range_min_m, r)
    valid = (r >= scan.range_min_m) & (r <= scan.range_max_m)
    if not valid.any():
        return math.inf
    a = scan.angles()[valid]
    rv = r[valid]
    dx = np.maximum(np.abs(rv * np.cos(a)) - 0.5 * footprint.length_m, 0.0)
    dy = np.maximum(np.abs(rv * np.sin(a)) - 0.5 * footprint.width_m, 0.0)
    return float(np.min(np.hypot(dx, dy)))
