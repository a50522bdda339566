"""Safety observer: braking distance, footprint clearance from REP 117 scans, and the safety formula."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.observe.errors import ObserverError
from ctxnav.observe.safety import (
    _BOX_MARGIN_M,
    _REANCHOR_BEAMS,
    braking_distance,
    clearance_kernel,
    footprint_clearance,
    footprint_clearance_numpy,
    safety,
)
from ctxnav.sim.lidar import LidarSpec, Scan
from ctxnav.world.footprint import point_polygon_distance
from ctxnav.world.robot import LidarDescription, RobotDescription, default_robot

LIDAR = LidarSpec()
# the Boxer: nose 0.525 m ahead of base_link, tail 0.22 m behind, 0.275 m to each side; lidar 0.44 m ahead
FOOTPRINT = default_robot()
AHEAD, LEFT, DIAG_LEFT, BACK_RIGHT = 360, 600, 480, 0  # beams at 0°, +90°, +45°, -135°


def scan_with(beams: dict[int, float]) -> Scan:
    """Return a 720-beam scan with no return except the given beams."""
    ranges = np.full(LIDAR.beams, np.inf)
    for i, r in beams.items():
        ranges[i] = r
    return Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.range_min_m, LIDAR.range_max_m)


def test_braking_distance_is_v_squared_over_two_a() -> None:
    assert braking_distance(1.0, 0.5) == pytest.approx(1.0)
    assert braking_distance(0.5) == pytest.approx(0.25)
    assert braking_distance(0.8, 1.0) == pytest.approx(0.32)


def test_backing_up_brakes_like_driving_forward() -> None:
    assert braking_distance(-0.5) == braking_distance(0.5)
    assert safety(-1.0, 0.5) == pytest.approx(0.5)


def test_safety_at_rest_is_one_unless_in_contact() -> None:
    assert safety(0.0, 0.3) == 1.0
    assert safety(0.0, 0.0) == 0.0


def test_safety_is_one_outside_the_braking_distance() -> None:
    # v = 1 m/s, a = 0.5 -> d_brake = 1 m
    assert safety(1.0, 2.0) == 1.0
    assert safety(1.0, 1.0) == 1.0
    assert safety(1.0, math.inf) == 1.0


def test_safety_is_the_ratio_inside_the_braking_distance() -> None:
    assert safety(1.0, 0.25) == pytest.approx(0.25)
    # v = 0.8, a = 0.5 -> d_brake = 0.64
    assert safety(0.8, 0.32) == pytest.approx(0.5)


def test_safety_is_zero_on_contact_at_speed() -> None:
    assert safety(0.6, 0.0) == 0.0


def test_safety_rejects_bad_inputs() -> None:
    with pytest.raises(ObserverError, match="a_max must be > 0"):
        safety(1.0, 1.0, a_max=0.0)
    with pytest.raises(ObserverError, match="d_obs must be >= 0"):
        safety(1.0, math.nan)
    with pytest.raises(ObserverError, match="d_obs must be >= 0"):
        safety(1.0, -0.1)


def test_clearance_ahead_is_measured_from_the_nose_and_the_lidar_mount() -> None:
    # the return lies 0.44 + 1 m ahead of base_link, the nose 0.525 m: 0.915 m
    assert footprint_clearance(scan_with({AHEAD: 1.0}), FOOTPRINT) == pytest.approx(0.915, abs=1e-12)


def test_clearance_left_is_range_minus_half_width() -> None:
    # the return at (0.44, 1.0) about base_link, beside the 0.275 m side
    assert footprint_clearance(scan_with({LEFT: 1.0}), FOOTPRINT) == pytest.approx(0.725, abs=1e-12)


def test_clearance_diagonal_is_distance_to_the_corner() -> None:
    # the return at (0.44 + 0.70711, 0.70711) against the front left corner (0.525, 0.275)
    expected = math.hypot(0.44 + math.sqrt(0.5) - 0.525, math.sqrt(0.5) - 0.275)
    assert footprint_clearance(scan_with({DIAG_LEFT: 1.0}), FOOTPRINT) == pytest.approx(expected, abs=1e-12)


def test_clearance_behind_the_lidar_reaches_the_tail_corner() -> None:
    # beam 0 points at -135°: the return at (0.44 - 0.70711, -0.70711) against the rear right corner (-0.22, -0.275)
    expected = math.hypot(0.44 - math.sqrt(0.5) + 0.22, -math.sqrt(0.5) + 0.275)
    assert footprint_clearance(scan_with({BACK_RIGHT: 1.0}), FOOTPRINT) == pytest.approx(expected, abs=1e-12)


def test_a_turned_lidar_places_its_returns_by_its_yaw() -> None:
    robot = RobotDescription(name="side", footprint=FOOTPRINT.footprint,
                             lidar=LidarDescription(pose=(0.44, 0.0, math.pi / 2)))
    # the lidar looks left: its beam straight ahead returns at (0.44, 1.0) about base_link
    assert footprint_clearance(scan_with({AHEAD: 1.0}), robot) == pytest.approx(0.725, abs=1e-12)


def test_clearance_takes_the_nearest_return() -> None:
    scan = scan_with({AHEAD: 3.0, LEFT: 0.5, 100: 2.0})
    assert footprint_clearance(scan, FOOTPRINT) == pytest.approx(0.225, abs=1e-12)


def test_clearance_is_zero_for_a_return_inside_or_on_the_footprint() -> None:
    assert footprint_clearance(scan_with({AHEAD: 0.06}), FOOTPRINT) == 0.0
    # on the nose: zero up to the rounding of the beam angle
    assert footprint_clearance(scan_with({AHEAD: 0.085}), FOOTPRINT) == pytest.approx(0.0, abs=1e-12)


def test_clearance_counts_minus_inf_as_contact() -> None:
    assert footprint_clearance(scan_with({AHEAD: -np.inf, LEFT: 1.0}), FOOTPRINT) == 0.0


def test_clearance_is_inf_without_returns() -> None:
    assert footprint_clearance(scan_with({}), FOOTPRINT) == math.inf


def test_clearance_ignores_nan_and_out_of_range_readings() -> None:
    scan = scan_with({AHEAD: math.nan, 100: 0.0, 200: 0.01, 300: 30.0, LEFT: 2.0})
    assert footprint_clearance(scan, FOOTPRINT) == pytest.approx(2.0 - 0.275, abs=1e-12)


def test_clearance_rejects_two_dimensional_ranges() -> None:
    scan = Scan(np.ones((2, 360)), LIDAR.angle_min_rad, LIDAR.angle_increment_rad, 0.05, 25.0)
    with pytest.raises(ObserverError, match="1-D"):
        footprint_clearance(scan, FOOTPRINT)


special = st.one_of(st.floats(0.0, 30.0), st.sampled_from([math.inf, -math.inf, math.nan]))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.dictionaries(st.integers(0, 719), special, max_size=40),
       st.floats(0.1, 1.0), st.floats(0.1, 1.0), st.floats(0.0, 1.0), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
       st.floats(-math.pi, math.pi))
def test_clearance_matches_the_numpy_oracle(seed: int, overrides: dict[int, float], length: float, width: float,
                                            rear_share: float, lx: float, ly: float, lyaw: float) -> None:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.0, 8.0, 720)
    ranges[rng.random(720) < 0.5] = np.inf
    for i, r in overrides.items():
        ranges[i] = r
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.range_min_m, LIDAR.range_max_m)
    rear = rear_share * length
    footprint = ((-rear, -width / 2), (length - rear, -width / 2), (length - rear, width / 2), (-rear, width / 2))
    robot = RobotDescription(name="r", footprint=footprint, lidar=LidarDescription(pose=(lx, ly, lyaw)))
    expected = footprint_clearance_numpy(scan, robot)
    got = footprint_clearance(scan, robot)
    assert got == pytest.approx(expected, abs=1e-9) or (math.isinf(got) and math.isinf(expected))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 9), st.floats(0.1, 0.6), st.floats(-0.3, 0.3),
       st.floats(-math.pi, math.pi))
def test_clearance_of_any_star_shaped_footprint_matches_the_numpy_oracle(seed: int, corners: int, radius: float,
                                                                       lx: float, lyaw: float) -> None:
    """The bounding-box shortcut skips only returns that cannot be nearer, whatever the footprint's shape."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, corners))
    if np.diff(np.r_[angles, angles[0] + 2 * math.pi]).max() >= math.pi:  # keep the centre inside
        angles = np.linspace(0.0, 2 * math.pi, corners, endpoint=False) + angles[0]
    radii = radius * rng.uniform(0.3, 1.0, corners)  # concave for most draws
    footprint = tuple((float(r * math.cos(a)), float(r * math.sin(a))) for r, a in zip(radii, angles, strict=True))
    ranges = rng.uniform(0.0, 3.0, 720)
    ranges[rng.random(720) < 0.3] = np.inf
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.range_min_m, LIDAR.range_max_m)
    robot = RobotDescription(name="r", footprint=footprint, lidar=LidarDescription(pose=(lx, 0.0, lyaw)))
    expected = footprint_clearance_numpy(scan, robot)
    got = footprint_clearance(scan, robot)
    assert got == pytest.approx(expected, abs=1e-9) or (math.isinf(got) and math.isinf(expected))


def clearance_in_order(ranges: np.ndarray, angle_min: float, angle_inc: float, range_min: float, range_max: float,
                       polygon: np.ndarray, lidar_x: float, lidar_y: float, lidar_yaw: float) -> float:
    """The clearance scanned beam by beam in order, each pruned by the best so far (the kernel before groups)."""
    best = math.inf
    reach = max(math.hypot(px - lidar_x, py - lidar_y) for px, py in polygon)
    x_lo, x_hi = polygon[:, 0].min(), polygon[:, 0].max()
    y_lo, y_hi = polygon[:, 1].min(), polygon[:, 1].max()
    cm, sm = math.cos(lidar_yaw), math.sin(lidar_yaw)
    ci, si = math.cos(angle_inc), math.sin(angle_inc)
    c, s = 1.0, 0.0
    for i in range(ranges.shape[0]):
        if i % _REANCHOR_BEAMS == 0:
            a = angle_min + angle_inc * i
            c, s = math.cos(a), math.sin(a)
        else:
            c, s = c * ci - s * si, s * ci + c * si
        r = float(ranges[i])
        if r == -math.inf:
            r = range_min
        elif not (range_min <= r <= range_max):
            continue
        if r - reach >= best:
            continue
        qx, qy = r * c, r * s
        px = lidar_x + cm * qx - sm * qy
        py = lidar_y + sm * qx + cm * qy
        ex = max(x_lo - px, 0.0, px - x_hi)
        ey = max(y_lo - py, 0.0, py - y_hi)
        if math.sqrt(ex * ex + ey * ey) - _BOX_MARGIN_M >= best:
            continue
        d = point_polygon_distance(polygon, px, py)
        if d <= 0.0:
            return 0.0
        best = min(best, d)
    return best


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 800), st.sampled_from([0.0, 0.3, 0.9, 1.0]),
       st.dictionaries(st.integers(0, 799), special, max_size=20), st.integers(3, 8), st.floats(-0.3, 0.5),
       st.floats(-math.pi, math.pi), st.sampled_from([(0.05, 25.0), (0.5, 4.0), (3.0, 1.0)]))
def test_clearance_by_nearest_group_first_equals_the_scan_in_order(
        seed: int, beams: int, no_return: float, overrides: dict[int, float], corners: int, lx: float,
        lyaw: float, interval: tuple[float, float]) -> None:
    """Groups of beams visited nearest first, far groups skipped whole: the same value bit for bit."""
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.0, 6.0, beams)
    ranges[rng.random(beams) < no_return] = np.inf
    if beams and rng.random() < 0.3:  # equal ranges: ties between beams and between groups
        ranges[:] = np.round(ranges, 1)
    for i, r in overrides.items():
        if i < beams:
            ranges[i] = r
    angles = np.linspace(0.0, 2 * math.pi, corners, endpoint=False) + rng.uniform(0.0, 1.0)
    radii = rng.uniform(0.1, 0.6, corners)
    polygon = np.ascontiguousarray([(r * math.cos(a), r * math.sin(a)) for r, a in zip(radii, angles, strict=True)])
    angle_min, angle_inc = -rng.uniform(0.5, math.pi), rng.uniform(0.001, 0.05) * rng.choice([-1.0, 1.0])
    range_min, range_max = interval
    args = (ranges, angle_min, angle_inc, range_min, range_max, polygon, lx, 0.0, lyaw)
    got, expected = clearance_kernel(*args), clearance_in_order(*args)
    assert np.float64(got).tobytes() == np.float64(expected).tobytes()
