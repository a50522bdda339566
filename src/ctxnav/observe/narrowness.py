"""The narrowness observer: free width across the heading from the two perpendicular beams.

``N_r = (min(d_left, r) + min(d_right, r)) / r_width`` where ``d_left`` / ``d_right`` are the ranges of
the beams nearest to +90° / -90° (REP 103: left is counter-clockwise) and ``r`` caps the range.

Ranges follow REP 117: ``+inf`` (no return), NaN (invalid measurement) and finite ranges outside
``[range_min, range_max]`` count as "no return" and read as the cap ``r`` (nothing was seen, as in the
replication, which capped the raw range); ``-inf`` (an object closer than ``range_min``) reads as
``range_min``.

The paper's node (paper mode, :func:`paper_beam_distance`) capped the raw ranges of beams 120 and 600 of
its 720 (the beams at ±90°; other scans use :func:`perpendicular_beams`) and divided by the robot width,
0.55 m (:data:`PAPER_WIDTH_M`): a finite range outside ``[range_min, range_max]`` is used as recorded,
``+inf`` reads as the cap, ``-inf`` as ``range_min``, and NaN as the cap (``min(nan, r)`` would give NaN
in numpy; we read it as "nothing seen", as the REP 117 reading does).
"""

from __future__ import annotations

import math

from ctxnav.observe.errors import ObserverError
from ctxnav.sim.lidar import Scan


def perpendicular_beams(angle_min_rad: float, angle_increment_rad: float, beams: int) -> tuple[int, int]:
    """Return the indices (left, right) of the beams nearest to +90° and -90° of the heading.

    Args:
        angle_min_rad: bearing of beam 0.
        angle_increment_rad: angle between consecutive beams (may be negative for clockwise scans).
        beams: number of beams.

    Returns:
        (index of the beam nearest +π/2, index of the beam nearest -π/2).

    Raises:
        ObserverError: if the increment is zero/non-finite or the scan does not cover ±90°.
    """
    finite = math.isfinite(angle_increment_rad) and math.isfinite(angle_min_rad)
    if not (finite and angle_increment_rad != 0.0):
        raise ObserverError(f"scan angle_min {angle_min_rad!r} / angle_increment {angle_increment_rad!r} "
                            "must be finite with a non-zero increment")
    out = []
    for target in (0.5 * math.pi, -0.5 * math.pi):
        i = round((target - angle_min_rad) / angle_increment_rad)
        if not 0 <= i < beams:
            angle_max = angle_min_rad + angle_increment_rad * (beams - 1)
            raise ObserverError(f"scan from {angle_min_rad:.4f} to {angle_max:.4f} rad does not cover the "
                                f"beam at {math.degrees(target):+.0f} degrees needed for narrowness")
        out.append(int(i))
    return out[0], out[1]


def beam_distance(r: float, range_min_m: float, range_max_m: float) -> float:
    """Return the distance a REP 117 range stands for: inf for no/invalid return, range_min for -inf."""
    if r == -math.inf:
        return range_min_m
    if range_min_m <= r <= range_max_m:
        return float(r)
    return math.inf


PAPER_WIDTH_M = 0.55  # the paper's narrowness divisor (the Boxer's width)


def paper_beam_distance(r: float, range_min_m: float) -> float:
    """Return what a raw range stands for in paper mode: the range as recorded, inf for NaN, range_min for -inf."""
    if r == -math.inf:
        return range_min_m
    if math.isnan(r):
        return math.inf
    return float(r)


def perpendicular_distances(scan: Scan) -> tuple[float, float]:
    """Return (d_left, d_right) in metres from the beams nearest ±90°, inf where there is no return.

    Args:
        scan: the laser scan.

    Returns:
        Distances to the left (+90°) and right (-90°) returns.

    Raises:
        ObserverError: if the scan does not cover ±90°.
    """
    left, right = perpendicular_beams(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges.shape[0])
    return (beam_distance(scan.ranges[left], scan.range_min_m, scan.range_max_m),
            beam_distance(scan.ranges[right], scan.range_min_m, scan.range_max_m))


def narrowness(d_left: float, d_right: float, r_m: float, r_width_m: float = 0.55) -> float:
    """Return ``N_r = (min(d_left, r) + min(d_right, r)) / r_width``.

    Args:
        d_left: distance to the left return in metres (inf: none).
        d_right: distance to the right return in metres (inf: none).
        r_m: the range cap r in metres, > 0.
        r_width_m: the robot width in metres, > 0.

    Returns:
        The narrowness (dimensionless; small = narrow).

    Raises:
        ObserverError: if ``r_m`` or ``r_width_m`` is not positive, or a distance is NaN.
    """
    if not (r_m > 0.0 and r_width_m > 0.0):
        raise ObserverError(f"narrowness needs r > 0 and r_width > 0, got r={r_m!r}, r_width={r_width_m!r}")
    if math.isnan(d_left) or math.isnan(d_right):
        raise ObserverError("narrowness distances must not be NaN (use inf for no return)")
    return (min(d_left, r_m) + min(d_right, r_m)) / r_width_m
