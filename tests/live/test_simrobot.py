"""What ctxnav's simulated ROS robot puts on its topics each control cycle."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ctxnav.live.settings import SimRobotSettings
from ctxnav.live.simrobot import SimRobotBase
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.costmap_publisher import CostmapPublisher
from ctxnav.observe import ObserverSettings, ObserverSuite
from ctxnav.sim.lidar import LidarSpec, Scan
from ctxnav.sim.robot import RobotState
from ctxnav.world.geometry import Pose


class _Topic:
    """A publisher stand-in that keeps what it was given."""

    def __init__(self) -> None:
        self.sent: list = []

    def publish(self, msg) -> None:
        self.sent.append(msg)


class _Robot(SimRobotBase):
    """A robot with stand-in publishers and message functions that return their inputs."""

    def __init__(self) -> None:
        super().__init__(SimpleNamespace(), ObserverSuite(ObserverSettings()), SimRobotSettings(rate=1e6))
        self.pub_clock, self.pub_scan, self.pub_odom, self.pub_costmap, self.pub_plan = (_Topic() for _ in range(5))
        self.pub_tf = None
        self.recorder = None
        self.convert = SimpleNamespace(clock_msg=lambda stamp: stamp, scan_msg=lambda scan, stamp: stamp,
                                       odom_msg=lambda state, stamp: stamp, plan_msg=lambda plan, stamp: stamp,
                                       costmap_msg=lambda costmap, stamp: (costmap, stamp))

    def wait_until(self, wall_s: float) -> None:
        """Never wait."""


def test_the_costmap_topic_carries_exactly_the_missions_publications():
    spec = LidarSpec()
    scan = Scan(np.full(spec.beams, 2.0), spec.angle_min_rad, spec.angle_increment_rad, spec.range_min_m,
                spec.range_max_m)
    state = RobotState(Pose(0.0, 0.0, 0.0), 0.5)
    live = Costmap2D(np.zeros((500, 500), np.uint8), 0.01, -2.5, -2.5)
    publisher = CostmapPublisher(0.1)  # the mission's publisher at 10 Hz, updated every 50 ms cycle
    robot = _Robot()
    for k in range(6):
        t = 0.05 * k
        publisher.updated(t, live)
        robot.observe(t, state, scan, None, publisher.latest)
    assert len(robot.pub_scan.sent) == 6
    # the cycles at 0, 0.1 and 0.2 s published: the same objects the observers saw, at their cycles' stamps
    assert [stamp for _, stamp in robot.pub_costmap.sent] == [0, 100_000_000, 200_000_000]
    assert [grid.stamp_s for grid, _ in robot.pub_costmap.sent] == [0.0, 0.1, 0.2]
