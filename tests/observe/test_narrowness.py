"""Narrowness observer: perpendicular beams, REP 117 handling, the formula and a simulated corridor."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ctxnav.observe.errors import ObserverError
from ctxnav.observe.narrowness import beam_distance, narrowness, perpendicular_beams, perpendicular_distances
from ctxnav.sim.lidar import LidarSpec, Scan
from ctxnav.sim.simulator import Simulator
from ctxnav.world.corridor import write_corridor
from ctxnav.world.geometry import Pose
from ctxnav.world.scenario import load_scenario

LIDAR = LidarSpec()


def test_perpendicular_beams_of_the_default_lidar() -> None:
    assert perpendicular_beams(LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.beams) == (600, 120)


def test_perpendicular_beams_of_a_clockwise_scan() -> None:
    assert perpendicular_beams(-LIDAR.angle_min_rad, -LIDAR.angle_increment_rad, LIDAR.beams) == (120, 600)


def test_perpendicular_beams_pick_the_nearest_beam() -> None:
    # 1° beams starting at -90.4°: +90° falls between beams 180 (89.6°) and 181 (90.6°)
    assert perpendicular_beams(math.radians(-90.4), math.radians(1.0), 200) == (180, 0)


def test_scan_without_side_beams_is_rejected() -> None:
    with pytest.raises(ObserverError, match=r"does not cover the beam at \+90 degrees"):
        perpendicular_beams(math.radians(-80), math.radians(1.0), 161)
    with pytest.raises(ObserverError, match="non-zero increment"):
        perpendicular_beams(0.0, 0.0, 10)


def test_beam_distance_follows_rep117() -> None:
    assert beam_distance(1.5, 0.05, 25.0) == 1.5
    assert beam_distance(math.inf, 0.05, 25.0) == math.inf
    assert beam_distance(math.nan, 0.05, 25.0) == math.inf
    assert beam_distance(30.0, 0.05, 25.0) == math.inf
    assert beam_distance(0.0, 0.05, 25.0) == math.inf
    assert beam_distance(-math.inf, 0.05, 25.0) == 0.05


def test_narrowness_of_a_centred_corridor() -> None:
    # 3 m wide corridor, robot centred: 1.5 m each side
    assert narrowness(1.5, 1.5, 4.0) == pytest.approx(3.0 / 0.55)
    assert narrowness(1.5, 1.5, 2.0) == pytest.approx(3.0 / 0.55)


def test_narrowness_caps_each_side_at_r() -> None:
    assert narrowness(1.5, 1.5, 1.0) == pytest.approx(2.0 / 0.55)
    assert narrowness(0.5, 3.0, 2.0) == pytest.approx(2.5 / 0.55)
    assert narrowness(math.inf, 0.4, 3.0, r_width_m=0.5) == pytest.approx(6.8)


def test_narrowness_rejects_bad_inputs() -> None:
    with pytest.raises(ObserverError, match="r > 0"):
        narrowness(1.0, 1.0, 0.0)
    with pytest.raises(ObserverError, match="r_width > 0"):
        narrowness(1.0, 1.0, 1.0, r_width_m=-1.0)
    with pytest.raises(ObserverError, match="NaN"):
        narrowness(math.nan, 1.0, 1.0)


def test_perpendicular_distances_read_left_and_right() -> None:
    ranges = np.full(720, 5.0)
    ranges[600] = 0.7
    ranges[120] = np.nan
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.range_min_m, LIDAR.range_max_m)
    assert perpendicular_distances(scan) == (0.7, math.inf)


def test_narrowness_in_a_simulated_corridor(tmp_path: Path) -> None:
    scenario = load_scenario(write_corridor(tmp_path, 3.0, 8.0))
    sim = Simulator(scenario)
    obs, _ = sim.reset(seed=0, options={"obstacles": [], "start": Pose(10.0, 0.0, 0.0)})
    d_left, d_right = perpendicular_distances(obs.scan)
    # the shelves start at |y| = 1.5 m, on a cell boundary of the 0.05 m map
    assert d_left == pytest.approx(1.5, abs=1e-6)
    assert d_right == pytest.approx(1.5, abs=1e-6)
    assert narrowness(d_left, d_right, 1.0) == pytest.approx(2.0 / 0.55, abs=1e-5)
    assert narrowness(d_left, d_right, 4.0) == pytest.approx(3.0 / 0.55, abs=1e-5)
