"""A recorded ctxnav mission (every cycle's inputs and observer values) and its records for the live core."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores

from ctxnav.adapt import NFR, KnowledgeBase, MetacontrollerSettings, make_supervisor
from ctxnav.live import COSTMAP_2D, CostmapInput, OdometryInput, PlanInput, ScanInput
from ctxnav.nav.configs import load_configurations
from ctxnav.nav.mission import MissionRunner
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe import ObserverSuite
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.scenario import Scenario, ScenarioFile
from tests.helpers import box_room
from tests.observe.test_bag import BASE_NS, STEP_NS, TOPICS, Messages, write_bag

START = "dwa_v1_a0_b0"
# a requirement no design meets, so the loop must adapt at its first reasoning
STRICT = (NFR("safety", 1.5),)
ESTIMATES = {"dwa_v1_a0_b0": {"safety": 0.6, "performance": 1.0},
             "dwa_v2_a1_b0": {"safety": 0.9, "performance": 0.5},
             "teb_v2_a1_b1": {"safety": 0.8, "performance": 0.6}}


@dataclass(frozen=True, eq=False)
class Cycle:
    """What the mission's observers saw in one control cycle."""

    k: int
    t: float
    state: RobotState
    scan: Scan
    plan: GlobalPlan | None
    costs: np.ndarray
    resolution: float
    origin: tuple[float, float]
    metrics: dict[str, float]
    contact: bool
    published: bool  # the mission published a new local costmap in this cycle (what a subscriber receives)


class Recorder:
    """A StepObserver that runs the observer suite and keeps every cycle's inputs."""

    def __init__(self) -> None:
        self.suite = ObserverSuite()
        self.cycles: list[Cycle] = []
        self._last = None

    def observe(self, t, state, scan, plan, local_costmap, *, contact=False):
        metrics = self.suite.observe(t, state, scan, plan, local_costmap, contact=contact)
        published, self._last = local_costmap is not self._last, local_costmap
        self.cycles.append(Cycle(len(self.cycles), t, state, scan, plan, local_costmap.costs.copy(),
                                 local_costmap.resolution, (local_costmap.origin_x, local_costmap.origin_y),
                                 dict(metrics), contact, published))
        return metrics


def strict_supervisor():
    """Return an mros metacontroller whose requirement the start design violates."""
    kb = KnowledgeBase.from_estimates(ESTIMATES, nfrs=STRICT)
    # no design can meet safety 1.5: ctxnav's safest-design rule (not MROS's keep) makes the mission adapt
    return make_supervisor("mros", knowledge=kb, start_config=START,
                           settings=MetacontrollerSettings(no_candidate="safest"))


@dataclass(frozen=True, eq=False)
class Mission:
    cycles: list[Cycle]
    adaptations: list


@pytest.fixture(scope="session")
def mission() -> Mission:
    """Run a 4 m room mission with the strict mros loop, recording every cycle."""
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(1.0, 2.0, 0.0), goal=(5.0, 1.6, 0.0),
                        goal_tolerance=0.5, timeout_s=30.0)
    recorder = Recorder()
    result = MissionRunner(Scenario(spec=spec, grid_map=box_room(6.0, 4.0)), load_configurations()).run(
        START, seed=0, observer=recorder, supervisor=strict_supervisor())
    assert result.outcome == "reached" and not result.contacts
    assert result.adaptations, "the strict requirement must make the mission adapt"
    return Mission(recorder.cycles, list(result.adaptations))


def stamp(c: Cycle) -> int:
    """Return the cycle's stamp in nanoseconds."""
    return BASE_NS + c.k * STEP_NS


def cycle_records(cycles: list[Cycle], *, costmap_every: int | None = None) -> list:
    """Return the mission as live records, in the order a bag of it holds them (scan first).

    The costmap goes with the cycles where the mission published it (None), or with every n-th cycle.
    """
    recs: list = []
    last_plan = None
    for c in cycles:
        s = stamp(c)
        recs.append(ScanInput(s, c.scan.ranges, c.scan.angle_min_rad, c.scan.angle_increment_rad, c.scan.range_min_m,
                              c.scan.range_max_m))
        recs.append(OdometryInput(s, c.state.pose.x, c.state.pose.y, c.state.pose.yaw, c.state.v, c.state.w))
        if (c.published if costmap_every is None else c.k % costmap_every == 0):
            recs.append(CostmapInput(s, c.costs.ravel(), c.costs.shape[1], c.costs.shape[0], c.resolution,
                                     c.origin[0], c.origin[1], encoding=COSTMAP_2D))
        if c.plan is not None and c.plan is not last_plan:
            recs.append(PlanInput(s, c.plan.poses))
            last_plan = c.plan
    return recs


def bag_messages(records: list, msgs: Messages) -> list[tuple[str, str, int, object]]:
    """Return live records as (topic, msgtype, stamp, message) bag records."""
    out = []
    for r in records:
        if isinstance(r, ScanInput):
            topic, msg = "/scan", msgs.scan(r.to_scan(), r.stamp_ns)
        elif isinstance(r, OdometryInput):
            topic, msg = "/odom", msgs.odom(r.to_state(), r.stamp_ns)
        elif isinstance(r, CostmapInput):
            topic, msg = "/move_base/local_costmap/costmap", msgs.grid(r.to_costmap(), r.stamp_ns)
        else:
            topic, msg = "/move_base/NavfnROS/plan", msgs.path(r.to_plan(), r.stamp_ns)
        out.append((topic, TOPICS[topic], r.stamp_ns, msg))
    return out


def write_mission_bag(path: Path, store: Stores, records: list) -> Path:
    """Write live records as a ROS 1 bag (``.bag``) or a ROS 2 bag directory."""
    msgs = Messages(store)
    return write_bag(path, 1 if store == Stores.ROS1_NOETIC else 2, bag_messages(records, msgs), msgs, TOPICS)


@pytest.fixture(scope="session")
def mission_bag(mission: Mission, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Return a ROS 1 bag of the mission with the costmap published every second cycle (10 Hz)."""
    return write_mission_bag(tmp_path_factory.mktemp("bag") / "mission.bag", Stores.ROS1_NOETIC,
                     cycle_records(mission.cycles, costmap_every=2))
