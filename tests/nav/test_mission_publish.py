"""The local costmap as published: the observers see it at the costmap's publish rate, as a subscriber does."""

from __future__ import annotations

import numpy as np
import pytest

from ctxnav.nav.configs import load_configurations
from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.nav.costmap_publisher import CostmapPublisher, PublishedCostmap
from ctxnav.nav.mission import MissionRunner, MissionSettings
from ctxnav.nav.settings import load_nav_settings
from ctxnav.observe import ObserverSuite
from ctxnav.sim.lidar import LidarSpec, Scan
from ctxnav.world.scenario import Scenario, ScenarioFile
from tests.helpers import box_room, record_local_costmaps

CONFIGS = load_configurations()
DT = 0.05


def grid(fill: int = 0) -> Costmap2D:
    return Costmap2D(np.full((4, 4), fill, dtype=np.uint8), 0.5, -1.0, -1.0)


def test_the_first_update_publishes_then_one_update_per_period() -> None:
    publisher = CostmapPublisher(0.1)
    costmap = grid()
    published = [publisher.updated(DT * k, costmap) for k in range(7)]
    assert published == [True, False, True, False, True, False, True]
    assert publisher.latest is not None and publisher.latest.stamp_s == pytest.approx(0.3)
    # a period that is not a multiple of the updates: the first update at or after it
    late = CostmapPublisher(0.07)
    assert [late.updated(DT * k, costmap) for k in range(5)] == [True, False, True, False, True]


def test_a_publication_is_a_read_only_snapshot() -> None:
    publisher = CostmapPublisher(0.1)
    costmap = grid()
    publisher.updated(0.0, costmap)
    first = publisher.latest
    costmap.costs[1, 1] = LETHAL  # the live costmap is updated in place
    assert isinstance(first, PublishedCostmap) and first.costs[1, 1] == 0
    with pytest.raises(ValueError, match="read-only"):
        first.costs[0, 0] = 1
    assert not publisher.updated(0.05, costmap) and publisher.latest is first
    assert publisher.updated(0.1, costmap) and publisher.latest.costs[1, 1] == LETHAL
    assert (first.resolution, first.origin_x, first.origin_y) == (0.5, -1.0, -1.0)


def test_period_zero_publishes_every_update_and_a_restart_publishes_at_once() -> None:
    every = CostmapPublisher(0.0)
    assert all(every.updated(DT * k, grid()) for k in range(4))
    publisher = CostmapPublisher(0.1)
    publisher.updated(0.0, grid())
    held = publisher.latest
    publisher.restart()
    assert publisher.latest is held  # the subscriber keeps the last message
    assert publisher.updated(0.05, grid(LETHAL)) and publisher.latest.costs[0, 0] == LETHAL
    with pytest.raises(ValueError, match="publish period"):
        CostmapPublisher(-0.1)


def test_the_publish_period_comes_from_the_local_costmaps_publish_frequency(tmp_path) -> None:
    assert MissionSettings().local_costmap_publish_period_s == pytest.approx(0.1)
    assert load_nav_settings().local_costmap_publish_period_s == pytest.approx(0.1)  # paper.yaml: 10 Hz
    for frequency, period in ((4.0, 0.25), (0.0, 0.0)):
        path = tmp_path / f"local_{frequency:g}.yaml"
        path.write_text(f"local_costmap: {{publish_frequency: {frequency}}}\n")
        assert load_nav_settings(["paper", path]).local_costmap_publish_period_s == pytest.approx(period)


def room() -> Scenario:
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(1.0, 2.0, 0.0), goal=(5.0, 1.6, 0.0),
                        goal_tolerance=0.5, timeout_s=30.0)
    return Scenario(spec=spec, grid_map=box_room(6.0, 4.0))


class Twin:
    """The observer suite on what the mission hands over, and a second suite on the live costmap of every cycle.

    The second one is today's per-step observer: it reads the running move_base's local costmap as it stands.
    """

    def __init__(self, runner: MissionRunner) -> None:
        self.suite, self.per_step = ObserverSuite(), ObserverSuite()
        self.rows: list[tuple[float, object, object, dict, dict]] = []
        self.made = record_local_costmaps(runner)

    def observe(self, t, state, scan, plan, local_costmap, *, contact=False):
        metrics = self.suite.observe(t, state, scan, plan, local_costmap, contact=contact)
        live = self.made[-1].costmap
        today = self.per_step.observe(t, state, scan, plan, live, contact=contact)
        self.rows.append((t, state, local_costmap, dict(metrics), dict(today)))
        return metrics


def run(period_s: float) -> Twin:
    runner = MissionRunner(room(), CONFIGS, settings=MissionSettings(local_costmap_publish_period_s=period_s))
    twin = Twin(runner)
    assert runner.run("dwa_v1_a0_b0", seed=0, observer=twin).outcome == "reached"
    return twin


OD = [c for c in ObserverSuite().columns if c.startswith("od_")]
_LIDAR = LidarSpec()
SCAN = Scan(np.full(_LIDAR.beams, 2.0), _LIDAR.angle_min_rad, _LIDAR.angle_increment_rad, _LIDAR.range_min_m,
            _LIDAR.range_max_m)  # the densities do not read the scan


def test_density_changes_only_at_publications_and_is_the_density_of_the_published_snapshot() -> None:
    twin = run(0.1)
    rows = twin.rows
    assert len(rows) > 40
    publications = [k for k, r in enumerate(rows) if k == 0 or r[2] is not rows[k - 1][2]]
    # every second 50 ms cycle publishes (10 Hz)
    assert publications == list(range(0, len(rows), 2))
    changed = 0
    for k, (t, state, pub, metrics, today) in enumerate(rows):
        assert isinstance(pub, PublishedCostmap)
        # safety, narrowness and performance are this cycle's, whatever was published
        assert {c: v for c, v in metrics.items() if c not in OD} == {c: v for c, v in today.items() if c not in OD}
        if k in publications:
            # the density of the snapshot at the publication's pose: a fresh suite on a plain copy of it
            assert pub.stamp_s == pytest.approx(t)
            plain = Costmap2D(np.array(pub.costs), pub.resolution, pub.origin_x, pub.origin_y)
            fresh = ObserverSuite().observe(t, state, SCAN, None, plain)
            assert {c: metrics[c] for c in OD} == {c: fresh[c] for c in OD}
            # at a publication the snapshot is the live costmap of this cycle: today's values
            assert {c: metrics[c] for c in OD} == {c: today[c] for c in OD}
        else:
            held = rows[k - 1][3]
            assert {c: metrics[c] for c in OD} == {c: held[c] for c in OD}
            changed += any(metrics[c] != today[c] for c in OD)
    # the robot moves between publications, so a per-step observer would have seen other values
    assert changed > 0


@pytest.mark.parametrize("period_s", [DT, 0.0])
def test_publishing_every_control_cycle_gives_todays_per_step_values(period_s: float) -> None:
    rows = run(period_s).rows
    assert len({id(r[2]) for r in rows}) == len(rows)  # a publication per cycle
    for _, _, _, metrics, today in rows:
        np.testing.assert_equal(metrics, today)
