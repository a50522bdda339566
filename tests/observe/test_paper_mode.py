"""Paper-mode observers against hand-computed scans, beside the exact geometry of the same scans."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.nav.costmap import LETHAL, NO_INFORMATION, Costmap2D
from ctxnav.observe import ObserverSettings, ObserverSuite
from ctxnav.observe.safety import (
    clearance_kernel,
    paper_body_distance,
    paper_body_distances,
    paper_clearance,
    paper_clearance_of,
    paper_safety,
    scan_clearances,
    scan_has_return,
)
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose

# three beams: right (-90°), ahead (0°), left (+90°); the Boxer's lidar sits 0.44 m ahead of base_link
ANGLE_MIN = -0.5 * math.pi
INC = 0.5 * math.pi


def _step(ranges: list[float], *, v: float = 1.0, mode: str = "paper", range_min: float = 0.05,
          costmap: Costmap2D | None = None, yaw: float = 0.0) -> dict[str, float]:
    scan = Scan(np.array(ranges, dtype=float), ANGLE_MIN, INC, range_min, 25.0)
    if costmap is None:
        costmap = Costmap2D(np.zeros((100, 100), np.uint8), 0.05, 2.5, -2.5)
    suite = ObserverSuite(ObserverSettings(mode=mode))
    return suite.observe(0.0, RobotState(Pose(5.0, 0.0, yaw), v=v), scan, None, costmap)


def test_body_model_by_hand() -> None:
    assert paper_body_distance(0.0) == pytest.approx(0.2)
    assert paper_body_distance(math.radians(45)) == pytest.approx(0.2 * math.cos(math.radians(45)))
    assert paper_body_distance(math.radians(-60)) == pytest.approx(0.275 * math.sin(math.radians(60)))
    assert paper_body_distance(math.radians(90)) == pytest.approx(0.275)
    # the split at 54°: the body model jumps from 0.2·cos 54° = 0.118 to 0.275·sin 54° = 0.222
    assert paper_body_distance(math.radians(53.9)) < 0.12 < 0.22 < paper_body_distance(math.radians(54.0))


def test_wall_ahead_at_one_metre() -> None:
    m = _step([math.inf, 1.0, math.inf])
    assert m["d_obs"] == pytest.approx(0.8)  # 1 - 0.2
    assert m["safety"] == pytest.approx(0.8)  # d_brake = 1² / (2·0.5) = 1 m
    # exact: the nose is 0.525 - 0.44 = 0.085 m ahead of the lidar
    assert m["d_obs_exact"] == pytest.approx(0.915) and m["safety_exact"] == pytest.approx(0.915)


def test_side_return() -> None:
    m = _step([0.5, math.inf, math.inf], v=0.5)
    assert m["d_obs"] == pytest.approx(0.225)  # 0.5 - 0.275 at θ = -90°
    assert m["safety"] == pytest.approx(0.9)  # d_brake = 0.5² / (2·0.5) = 0.25 m
    assert m["d_obs_exact"] == pytest.approx(0.225)  # the side of the Boxer is 0.275 m off its centre line
    # narrowness at 1 m: the right beam 0.5 m, the left one open (cap 1 m), over 0.55 m
    assert m["narrowness_1m"] == pytest.approx(1.5 / 0.55) == m["narrowness_1m_exact"]


def test_return_inside_the_body_model_is_a_hit_with_safety_zero() -> None:
    m = _step([math.inf, 0.15, math.inf], v=0.5)
    assert m["d_obs"] == pytest.approx(-0.05)
    assert m["safety"] == 0.0  # the paper: a hit is safety 0 (the quotient would be -0.2)
    assert m["d_obs_exact"] == pytest.approx(0.065) and m["safety_exact"] == pytest.approx(0.26)
    # at rest the quotient is undefined: 0 for a return inside the body model, 1 otherwise
    assert paper_safety(0.0, -0.05) == 0.0 and paper_safety(0.0, 0.3) == 1.0
    # near rest the literal quotient explodes (about -5e32 here); the paper's hit rule keeps it at 0
    assert paper_safety(1e-17, -0.05) == 0.0 and paper_safety(0.5, 0.0) == 0.0
    # backing up: v_x² is the same
    assert paper_safety(-0.5, 0.1) == pytest.approx(0.4)


def test_raw_ranges_are_not_filtered() -> None:
    # a finite range below range_min is used as recorded; the exact observer drops it (REP 117)
    m = _step([math.inf, 0.02, 2.0], v=1.0)
    assert m["d_obs"] == pytest.approx(0.02 - 0.2)
    assert m["d_obs_exact"] == pytest.approx(2.0 - 0.275, abs=1e-9)  # the left return 2 m from the lidar
    assert m["narrowness_1m"] == pytest.approx(2.0 / 0.55)
    # NaN is skipped (numpy's min would make the whole scan NaN), +inf never wins, -inf reads range_min
    assert paper_clearance(np.array([np.nan, 1.0, np.nan]), ANGLE_MIN, INC, 0.05) == pytest.approx(0.8)
    assert paper_clearance(np.array([np.inf, -np.inf, np.inf]), ANGLE_MIN, INC, 0.05) == pytest.approx(-0.15)
    assert paper_clearance(np.array([np.inf, np.nan, np.inf]), ANGLE_MIN, INC, 0.05) == math.inf
    # a NaN side beam reads as open space, as the exact observer does
    assert _step([np.nan, 1.0, np.nan])["narrowness_1m"] == pytest.approx(2.0 / 0.55)


def test_blind_scan_keeps_the_nan_rule() -> None:
    m = _step([math.inf, math.inf, math.inf])
    assert m["scan_valid"] == 0.0
    assert all(math.isnan(m[c]) for c in ("d_obs", "safety", "d_obs_exact", "safety_exact"))


def _forward_half_costmap(value: int, dtype: type) -> Costmap2D:
    costs = np.zeros((100, 100), dtype)
    costs[:, 60:] = value  # x >= 5.5 m: the far half of the forward 1 m window of a robot at x = 5
    return Costmap2D(costs, 0.05, 2.5, -2.5)


@pytest.mark.parametrize(("value", "dtype"), [(NO_INFORMATION, np.uint8), (-1, np.int8)], ids=["uint8", "int8"])
def test_density_counts_unknown_cells(value: int, dtype: type) -> None:
    m = _step([math.inf, 1.0, math.inf], costmap=_forward_half_costmap(value, dtype))
    assert m["od_front_1m"] == 0.5 and m["od_front_1m_exact"] == 0.0
    # the centred 1 m window spans x in [4.5, 5.5]: nothing of it is at x >= 5.5
    assert m["od_1m"] == 0.0 and m["od_2m"] == 0.25


def test_density_rounds_the_heading_to_bins_of_a_tenth_radian() -> None:
    rng = np.random.default_rng(3)
    costmap = Costmap2D(np.where(rng.random((100, 100)) < 0.3, LETHAL, 0).astype(np.uint8), 0.05, 2.5, -2.5)
    binned = _step([math.inf, 1.0, math.inf], costmap=costmap, yaw=0.64)
    exact = _step([math.inf, 1.0, math.inf], costmap=costmap, yaw=0.6, mode="exact")
    for name in ("od_1m", "od_2m", "od_front_1m", "od_front_2m"):
        assert binned[name] == exact[name]  # 0.64 rad reads as the bin at 0.6 rad
    assert any(binned[f"{n}_exact"] != exact[n] for n in ("od_1m", "od_2m", "od_front_1m", "od_front_2m"))


def test_exact_mode_feeds_the_plain_columns() -> None:
    m = _step([math.inf, 0.15, math.inf], v=0.5, mode="exact", costmap=_forward_half_costmap(NO_INFORMATION,
                                                                                             np.uint8))
    settings = ObserverSettings(mode="exact")
    assert all(m[c] == m[f"{c}_exact"] for c in settings.mode_columns())
    assert m["d_obs"] == pytest.approx(0.065) and m["od_front_1m"] == 0.0


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 800), st.floats(-math.pi, 0.0), st.floats(-0.05, 0.05),
       st.floats(0.0, 1.0))
def test_the_body_table_gives_the_clearance_of_the_per_beam_model(seed: int, beams: int, angle_min: float,
                                                                   angle_inc: float, special: float) -> None:
    """The observer's table of the beams' body distances: ``paper_clearance`` bit for bit."""
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(-0.5, 30.0, beams)
    pick = rng.random(beams) < special
    ranges[pick] = rng.choice(np.array([np.inf, -np.inf, np.nan]), int(pick.sum()))
    body = paper_body_distances(angle_min, angle_inc, beams)
    assert np.array_equal(body, [paper_body_distance(angle_min + angle_inc * i) for i in range(beams)])
    got = paper_clearance_of(ranges, body, 0.05)
    assert np.float64(got).tobytes() == np.float64(paper_clearance(ranges, angle_min, angle_inc, 0.05)).tobytes()


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 400), st.floats(0.0, 1.0), st.booleans())
def test_one_call_gives_the_three_scan_values(seed: int, beams: int, blind: float, paper: bool) -> None:
    """``scan_clearances``: ``scan_has_return``, ``clearance_kernel`` and ``paper_clearance_of`` bit for bit."""
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(-0.5, 30.0, beams)
    ranges[rng.random(beams) < blind] = rng.choice(np.array([np.inf, np.nan, 40.0]))
    polygon = np.array([[0.525, -0.275], [0.525, 0.275], [-0.22, 0.275], [-0.22, -0.275]])
    angle_min, angle_inc = -2.3, 0.0131
    body = paper_body_distances(angle_min, angle_inc, beams) if paper else np.zeros(0)
    valid, d_exact, d_paper = scan_clearances(ranges, angle_min, angle_inc, 0.05, 25.0, polygon, 0.44, 0.0, 0.1, body)
    assert valid == scan_has_return(ranges, 0.05, 25.0)
    exact = clearance_kernel(ranges, angle_min, angle_inc, 0.05, 25.0, polygon, 0.44, 0.0, 0.1) if valid else np.nan
    plain = paper_clearance(ranges, angle_min, angle_inc, 0.05) if valid and paper else np.nan
    assert np.float64(d_exact).tobytes() == np.float64(exact).tobytes()
    assert np.float64(d_paper).tobytes() == np.float64(plain).tobytes()
