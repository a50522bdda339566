"""ObserverSuite: every observer column, one call per control step, live on the simulator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.nav.costmap_publisher import PublishedCostmap
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe import ObserverError, ObserverSettings, ObserverSuite
from ctxnav.observe.density import obstacle_density_numpy
from ctxnav.observe.safety import footprint_clearance_numpy
from ctxnav.sim.lidar import LidarSpec, Scan
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.sim.simulator import Simulator
from ctxnav.world.corridor import write_corridor
from ctxnav.world.geometry import Pose
from ctxnav.world.scenario import load_scenario

SPEC_COLUMNS = ["d_obs", "safety", "scan_valid", "performance", "performance_1s", "narrowness_1m", "narrowness_2m",
                "narrowness_3m", "narrowness_4m", "od_1m", "od_2m", "od_3m", "od_4m", "od_front_1m",
                "od_front_2m"]
EXACT_COLUMNS = ["d_obs_exact", "safety_exact", "narrowness_1m_exact", "narrowness_2m_exact", "narrowness_3m_exact",
                 "narrowness_4m_exact", "od_1m_exact", "od_2m_exact", "od_3m_exact", "od_4m_exact",
                 "od_front_1m_exact", "od_front_2m_exact"]
LIDAR = LidarSpec()
EXACT = ObserverSettings(mode="exact")


def plan_along_x() -> GlobalPlan:
    xs = np.arange(0.0, 30.0, 0.05)
    return GlobalPlan(np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)]))


def test_columns_are_the_spec_columns() -> None:
    assert list(ObserverSettings().columns()) == SPEC_COLUMNS + EXACT_COLUMNS
    assert list(ObserverSuite().columns) == SPEC_COLUMNS + EXACT_COLUMNS
    assert list(ObserverSuite(EXACT).columns) == SPEC_COLUMNS + EXACT_COLUMNS


def test_settings_are_validated() -> None:
    with pytest.raises(ValidationError, match="extra_forbidden"):
        ObserverSettings(a_maxx=1.0)
    with pytest.raises(ValidationError, match="greater than 0"):
        ObserverSettings(a_max=0.0)
    with pytest.raises(ValidationError, match="od_sizes_m must be a non-empty list"):
        ObserverSettings(od_sizes_m=())
    with pytest.raises(ValidationError, match="duplicate"):
        ObserverSettings(narrowness_ranges_m=(1.0, 1.0))
    with pytest.raises(ValidationError, match="must differ"):
        ObserverSettings(performance_short_window_s=2.0)
    assert ObserverSettings().footprint.width_m == 0.55
    # narrowness divides by the footprint polygon's width unless r_width_m is given
    assert ObserverSettings().narrowness_width_m == pytest.approx(0.55)
    assert ObserverSettings(r_width_m=0.5).narrowness_width_m == 0.5


def test_one_step_by_hand() -> None:
    ranges = np.full(LIDAR.beams, np.inf)
    ranges[360] = 0.7  # ahead of the lidar at 0.44 m: d_obs = 0.44 + 0.7 - 0.525 (the Boxer's nose) = 0.615
    ranges[600] = 1.2  # left
    ranges[120] = 2.5  # right
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.range_min_m, LIDAR.range_max_m)
    costs = np.zeros((100, 100), np.uint8)
    costs[:, 50:] = LETHAL  # x > 5 m occupied; robot at x = 5
    costmap = Costmap2D(costs, 0.05, 2.5, -2.5)
    suite = ObserverSuite(EXACT)
    m = suite.observe(0.0, RobotState(Pose(5.0, 0.0, 0.0), v=1.0), scan, plan_along_x(), costmap)
    assert list(m) == SPEC_COLUMNS + EXACT_COLUMNS
    assert all(m[c] == m[f"{c}_exact"] for c in EXACT.mode_columns())
    assert m["d_obs"] == pytest.approx(0.615)
    assert m["safety"] == pytest.approx(0.615)  # d_brake = 1 m
    assert m["scan_valid"] == 1.0
    assert m["performance"] == 0.0 and m["performance_1s"] == 0.0
    assert m["narrowness_1m"] == pytest.approx(2.0 / 0.55)
    assert m["narrowness_2m"] == pytest.approx(3.2 / 0.55)
    assert m["narrowness_4m"] == pytest.approx(3.7 / 0.55)
    assert [m[f"od_{s}m"] for s in (1, 2, 3, 4)] == [0.5, 0.5, 0.5, 0.5]
    assert m["od_front_1m"] == 1.0 and m["od_front_2m"] == 1.0
    m2 = suite.observe(0.05, RobotState(Pose(5.02, 0.0, 0.0), v=0.4), scan, plan_along_x(), costmap)
    assert m2["performance"] == pytest.approx(0.02 / 0.05)
    assert m2["safety"] == 1.0  # d_brake = 0.16 m < 0.615 m


def test_a_publication_holds_its_densities_until_the_next_and_a_plain_costmap_does_not() -> None:
    ranges = np.full(LIDAR.beams, 3.0)
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, LIDAR.range_min_m, LIDAR.range_max_m)
    costs = np.zeros((100, 100), np.uint8)
    costs[:, 50:] = LETHAL  # x > 5 m occupied
    live = Costmap2D(costs, 0.05, 2.5, -2.5)
    first = PublishedCostmap.snapshot(live, 0.0)
    suite = ObserverSuite(EXACT)
    at_5 = suite.observe(0.0, RobotState(Pose(5.0, 0.0, 0.0), v=0.5), scan, plan_along_x(), first)
    assert at_5["od_1m"] == 0.5 and at_5["od_front_1m"] == 1.0
    # the robot moves 0.5 m back; the subscriber still holds the publication's values (computed at x = 5 m)
    back = RobotState(Pose(4.5, 0.0, 0.0), v=0.5)
    held = suite.observe(0.05, back, scan, plan_along_x(), first)
    assert all(held[c] == at_5[c] for c in held if c.startswith("od_"))
    assert held["performance"] != at_5["performance"]  # the rest is this step's
    # the live costmap changes in place: the publication does not, a plain costmap is read as it stands
    live.costs[:, :] = 0
    again = suite.observe(0.1, back, scan, plan_along_x(), first)
    assert all(again[c] == at_5[c] for c in again if c.startswith("od_"))
    assert suite.observe(0.15, back, scan, plan_along_x(), live)["od_4m"] == 0.0
    # the next publication: its density at the pose of the call that first sees it
    second = PublishedCostmap(costs.copy(), 0.05, 2.5, -2.5, 0.2)
    fresh = suite.observe(0.2, back, scan, plan_along_x(), second)
    assert fresh["od_1m"] == 0.0 and fresh["od_4m"] == 0.0
    costs[:, 45:] = LETHAL  # x > 4.75 m: what a third publication carries
    third = PublishedCostmap(costs.copy(), 0.05, 2.5, -2.5, 0.3)
    assert suite.observe(0.3, back, scan, plan_along_x(), third)["od_1m"] == pytest.approx(0.25)
    # a new run forgets the held values
    suite.reset()
    assert suite.observe(0.0, RobotState(Pose(5.0, 0.0, 0.0)), scan, plan_along_x(), third)["od_1m"] == 0.75


def test_reset_clears_performance() -> None:
    scan = Scan(np.full(720, np.inf), LIDAR.angle_min_rad, LIDAR.angle_increment_rad, 0.05, 25.0)
    costmap = Costmap2D(np.zeros((10, 10), np.uint8), 0.05, 0.0, 0.0)
    suite = ObserverSuite()
    plan = plan_along_x()
    suite.observe(0.0, RobotState(Pose(1.0, 0.0)), scan, plan, costmap)
    moved = suite.observe(0.5, RobotState(Pose(1.5, 0.0)), scan, plan, costmap)
    assert moved["performance"] == pytest.approx(1.0)
    suite.reset()
    assert suite.observe(0.0, RobotState(Pose(1.5, 0.0)), scan, plan, costmap)["performance"] == 0.0
    # no return at all: no clearance and no safety (flagged), the corridor reads as wide as the cap allows
    m = suite.observe(0.05, RobotState(Pose(1.5, 0.0), v=1.0), scan, plan, costmap)
    assert math.isnan(m["d_obs"]) and math.isnan(m["safety"]) and m["scan_valid"] == 0.0
    assert m["narrowness_3m"] == pytest.approx(6.0 / 0.55)


def test_scan_without_side_beams_is_rejected() -> None:
    narrow = Scan(np.ones(100), -0.5, 0.01, 0.05, 25.0)
    costmap = Costmap2D(np.zeros((10, 10), np.uint8), 0.05, 0.0, 0.0)
    with pytest.raises(ObserverError, match="does not cover"):
        ObserverSuite().observe(0.0, RobotState(Pose(0.0, 0.0)), narrow, None, costmap)


def test_live_in_the_simulated_corridor(tmp_path: Path) -> None:
    scenario = load_scenario(write_corridor(tmp_path, 3.0, 8.0))
    sim = Simulator(scenario)
    obs, _ = sim.reset(seed=0, options={"obstacles": [], "start": Pose(6.0, 0.0, 0.0)})
    grid = scenario.grid_map
    costmap = Costmap2D(np.where(grid.occupied_mask(), LETHAL, 0).astype(np.uint8), grid.resolution,
                        grid.origin[0], grid.origin[1])
    suite = ObserverSuite(EXACT)
    plan = plan_along_x()
    rows = []
    for _ in range(60):
        rows.append(suite.observe(obs.t, obs.state, obs.scan, plan, costmap))
        obs, *_ = sim.step(Twist(0.5, 0.0))
    last = rows[-1]
    # shelves at |y| >= 1.5 m: 1.5 m each side, 1.5 - 0.275 m of lateral clearance
    assert last["narrowness_4m"] == pytest.approx(3.0 / 0.55, abs=1e-5)
    assert last["d_obs"] == pytest.approx(1.5 - 0.275, abs=1e-6)
    assert last["safety"] == 1.0
    # after the 1 s ramp to 0.5 m/s: 2 s window covers 0.95..2.95 s
    assert last["performance_1s"] == pytest.approx(0.5, abs=1e-9)
    # the 4 m window spans y in [-2, 2]: shelves cover |y| >= 1.5, i.e. a quarter of it
    assert last["od_4m"] == pytest.approx(0.25)
    assert last["od_2m"] == 0.0


def test_suite_matches_the_numpy_oracles() -> None:
    rng = np.random.default_rng(7)
    settings = EXACT
    suite = ObserverSuite(settings)
    for k in range(10):
        ranges = rng.uniform(0.1, 6.0, LIDAR.beams)
        ranges[rng.random(LIDAR.beams) < 0.3] = np.inf
        scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, 0.05, 25.0)
        x, y, yaw = 5.0 + 0.03 * k, rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi)
        costs = np.where(rng.random((100, 100)) < 0.2, LETHAL, 0).astype(np.uint8)
        costmap = Costmap2D(costs, 0.05, x - 2.5 + 0.011, y - 2.5 - 0.017)
        m = suite.observe(0.05 * k, RobotState(Pose(x, y, yaw), v=0.7), scan, plan_along_x(), costmap)
        d_obs = footprint_clearance_numpy(scan, settings.robot)
        assert m["d_obs"] == pytest.approx(d_obs, abs=1e-12)
        assert m["safety"] == pytest.approx(min(1.0, d_obs / (0.49 / 1.0)), abs=1e-12)
        for w in settings.density_windows():
            oracle = obstacle_density_numpy(costmap, x, y, yaw, w.size_m, forward=w.forward)
            assert abs(m[w.name] - oracle) <= 1.0 / round(w.size_m / 0.05) ** 2


def test_safety_is_zero_while_in_contact() -> None:
    suite = ObserverSuite()
    ranges = np.full(LIDAR.beams, np.inf)
    ranges[360] = 3.0
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, 0.05, 25.0)
    costmap = Costmap2D(np.zeros((20, 20), dtype=np.uint8), 0.05, -0.5, -0.5)
    state = RobotState(Pose(0.0, 0.0, 0.0), v=0.0)
    assert suite.observe(0.0, state, scan, None, costmap)["safety"] == 1.0
    assert suite.observe(0.05, state, scan, None, costmap, contact=True)["safety"] == 0.0


def _blind_step(ranges: np.ndarray, range_min: float = 0.05, range_max: float = 25.0, *, v: float = 1.0,
                contact: bool = False) -> dict[str, float]:
    """Return one step's metrics of a fresh suite on a scan with the given ranges and interval."""
    scan = Scan(ranges, LIDAR.angle_min_rad, LIDAR.angle_increment_rad, range_min, range_max)
    costmap = Costmap2D(np.zeros((10, 10), np.uint8), 0.05, 0.0, 0.0)
    return ObserverSuite(EXACT).observe(0.0, RobotState(Pose(0.2, 0.2), v=v), scan, plan_along_x(), costmap,
                                        contact=contact)


@pytest.mark.parametrize(("ranges", "range_min", "range_max"), [
    (np.full(720, np.inf), 0.05, 25.0),      # no return on any beam (REP 117)
    (np.zeros(720), 0.05, 25.0),             # every range below range_min: pre-REP-117 "invalid"
    (np.full(720, 1.0), 2.0, 1.0),           # range_max < range_min: no range can be valid
    (np.full(720, np.nan), 0.05, 25.0),      # invalid measurements
    (np.full(720, 25.0), 0.05, 25.0),        # all at range_max: the costmaps' interval excludes it
    (np.full(720, 3.0), 0.05, 0.0),          # range_max 0 (a broken driver)
], ids=["all_inf", "all_zero", "max_below_min", "all_nan", "all_at_max", "range_max_zero"])
def test_scan_without_a_return_gives_nan_safety_not_one(ranges: np.ndarray, range_min: float,
                                                          range_max: float) -> None:
    m = _blind_step(ranges, range_min, range_max)
    assert m["scan_valid"] == 0.0
    assert math.isnan(m["d_obs"]) and math.isnan(m["safety"])
    # at rest too: "stopped, so safe" would still be a claim about a world the lidar did not see
    assert math.isnan(_blind_step(ranges, range_min, range_max, v=0.0)["safety"])
    # a contact is known without the lidar
    assert _blind_step(ranges, range_min, range_max, contact=True)["safety"] == 0.0


def test_one_return_makes_the_scan_valid() -> None:
    ranges = np.full(720, np.nan)
    ranges[360] = 1.0  # ahead: d_obs = 0.44 + 1.0 - 0.525 = 0.915 m; d_brake at 1 m/s = 1 m
    m = _blind_step(ranges)
    assert m["scan_valid"] == 1.0
    assert m["d_obs"] == pytest.approx(0.915) and m["safety"] == pytest.approx(0.915)
    # -inf is a detection closer than range_min (REP 117), inside the footprint here: contact, not blindness
    ranges[360] = -np.inf
    m = _blind_step(ranges)
    assert m["scan_valid"] == 1.0 and m["d_obs"] == 0.0 and m["safety"] == 0.0


@pytest.mark.parametrize("mode", ["paper", "exact"])
def test_a_new_scan_geometry_gives_a_fresh_suites_values(mode: str) -> None:
    # the ±90° beams and the paper's body distances are kept per scan geometry: a scan of other beams must not
    # be read with the first scan's tables
    rng = np.random.default_rng(5)
    costmap = Costmap2D(np.zeros((100, 100), np.uint8), 0.05, 2.5, -2.5)
    state = RobotState(Pose(5.0, 0.0, 0.0), v=0.8)
    wide = Scan(rng.uniform(0.3, 4.0, LIDAR.beams), LIDAR.angle_min_rad, LIDAR.angle_increment_rad,
                LIDAR.range_min_m, LIDAR.range_max_m)
    narrow = Scan(rng.uniform(0.3, 4.0, 361), -math.pi / 2, math.pi / 360, LIDAR.range_min_m, LIDAR.range_max_m)
    settings = ObserverSettings(mode=mode)
    suite = ObserverSuite(settings)
    suite.observe(0.0, state, wide, plan_along_x(), costmap)
    again = suite.observe(0.05, state, narrow, plan_along_x(), costmap)
    fresh = ObserverSuite(settings).observe(0.05, state, narrow, plan_along_x(), costmap)
    keys = [c for c in again if not c.startswith("performance")]
    assert [again[c] for c in keys] == [fresh[c] for c in keys]
    back = suite.observe(0.1, state, wide, plan_along_x(), costmap)
    fresh_wide = ObserverSuite(settings).observe(0.1, state, wide, plan_along_x(), costmap)
    assert [back[c] for c in keys] == [fresh_wide[c] for c in keys]
