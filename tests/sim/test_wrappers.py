"""The fault wrappers rewrite what the robot senses, reproducibly per seed, and never the world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxnav.sim.robot import Twist
from ctxnav.sim.simulator import Simulator
from ctxnav.sim.wrappers import (
    BeamDropout,
    CommandAudit,
    LidarNoise,
    OdometryJump,
    ScanFault,
    ScanLoss,
    ScanResize,
    SeenObstacleAudit,
)
from ctxnav.world.scenario import load_scenario
from tests.helpers import ROOM_SCENARIO, write_room_scenario


@pytest.fixture()
def sim(tmp_path):
    return Simulator(load_scenario(write_room_scenario(tmp_path, ROOM_SCENARIO)))


def test_noise_keeps_no_returns_and_is_the_same_for_the_same_seed(sim):
    clean, _ = sim.reset(seed=3)
    noisy = LidarNoise(sim, sigma_m=0.05)
    a, _ = noisy.reset(seed=3)
    b, _ = noisy.reset(seed=3)
    assert np.array_equal(a.scan.ranges, b.scan.ranges)
    finite = np.isfinite(clean.scan.ranges)
    assert np.array_equal(np.isfinite(a.scan.ranges), finite)
    diff = a.scan.ranges[finite] - clean.scan.ranges[finite]
    assert 0.03 < np.std(diff) < 0.07 and (a.scan.ranges[finite] >= 0).all()


@pytest.mark.parametrize(("mode", "check"), [("nan", np.isnan), ("inf", np.isposinf), ("zero", lambda r: r == 0.0)])
def test_dropout_replaces_about_p_of_the_beams(sim, mode, check):
    obs, _ = BeamDropout(sim, p=0.25, mode=mode).reset(seed=1)
    share = float(np.mean(check(obs.scan.ranges)))
    assert 0.2 < share < 0.3


def test_a_lost_scan_repeats_the_last_one_with_its_pose(sim):
    lossy = ScanLoss(sim, p=1.0)  # every scan after the first is lost
    first, _ = lossy.reset(seed=0)
    assert first.scan.origin is not None  # where the repeated scan was taken from
    later = lossy.step(Twist(0.3, 0.0))[0]
    later = lossy.step(Twist(0.3, 0.0))[0]
    assert later.scan is first.scan and later.state.pose.x > first.state.pose.x


def test_an_odometry_jump_moves_the_pose_and_the_scan_origin_not_the_robot(sim):
    jumped = OdometryJump(sim, after_s=0.0, dx=2.0, dy=-1.0)
    obs, _ = jumped.reset(seed=0)
    truth = sim.state.pose
    assert (obs.state.pose.x, obs.state.pose.y) == (truth.x + 2.0, truth.y - 1.0)
    clean, _ = sim.reset(seed=0)
    # the lidar's pose moves with the odometry; the ranges are what the robot sees where it really is
    assert (obs.scan.origin.x, obs.scan.origin.y) == (clean.scan.origin.x + 2.0, clean.scan.origin.y - 1.0)
    assert np.array_equal(obs.scan.ranges, clean.scan.ranges)


def test_scan_resize_keeps_the_field_of_view(sim):
    obs, _ = ScanResize(sim, beams=181).reset(seed=0)
    full, _ = sim.reset(seed=0)
    assert obs.scan.ranges.size == 181
    fov = full.scan.angle_increment_rad * (full.scan.ranges.size - 1)
    assert obs.scan.angle_increment_rad * 180 == pytest.approx(fov)
    assert obs.scan.ranges[0] == full.scan.ranges[0] and obs.scan.ranges[-1] == full.scan.ranges[-1]


def test_command_audit_counts_non_finite_commands(sim):
    audit = CommandAudit(sim)
    audit.reset(seed=0)
    audit.step(Twist(0.1, 0.0))
    audit.step(Twist(math.nan, 0.0))
    assert (audit.commands, audit.non_finite_commands) == (2, 1)


@pytest.mark.parametrize("bad", [dict(sigma_m=-1.0), dict(sigma_m=math.inf)])
def test_bad_wrapper_parameters_are_refused(sim, bad):
    with pytest.raises(ValueError):
        LidarNoise(sim, **bad)


def _drive_into_the_east_wall(audited, steps: int = 200):
    audited.reset(seed=0)
    contacts = 0
    before = False
    for _ in range(steps):
        obs = audited.step(Twist(0.5, 0.0))[0]
        contacts += obs.contact and not before
        before = obs.contact
    return contacts


def test_a_contact_with_a_wall_the_lidar_showed_counts_as_seen(sim):
    audited = SeenObstacleAudit(sim)
    contacts = _drive_into_the_east_wall(audited)  # pressing on, the robot touches the wall again and again
    assert contacts >= 1 and (audited.contacts_seen, audited.contacts_unseen) == (contacts, 0)
    assert audited.seen_cells > 100


def test_a_contact_after_the_lidar_went_blind_counts_as_unseen(sim):
    audited = SeenObstacleAudit(ScanFault(sim, after_s=0.0, mode="inf"))
    contacts = _drive_into_the_east_wall(audited)
    assert contacts >= 1 and (audited.contacts_seen, audited.contacts_unseen) == (0, contacts)
    assert audited.seen_cells == 0


def test_seen_returns_are_placed_where_the_beams_ended_not_where_odometry_says(sim):
    # the odometry is 2 m off; the wall seen through it is still the wall the robot touches
    audited = SeenObstacleAudit(OdometryJump(sim, after_s=0.0, dx=2.0, dy=1.0))
    contacts = _drive_into_the_east_wall(audited)
    assert contacts >= 1 and (audited.contacts_seen, audited.contacts_unseen) == (contacts, 0)


def test_returns_beyond_the_obstacle_range_are_not_seen(sim):
    # with a 5 cm obstacle range the wall ahead is never marked: the lidar sits 0.44 m ahead of base_link
    # and 0.085 m behind the nose, so every return from the wall ahead is farther than that
    audited = SeenObstacleAudit(sim, obstacle_range_m=0.05, margin_m=0.0)
    contacts = _drive_into_the_east_wall(audited)
    assert contacts >= 1 and audited.contacts_seen == 0
