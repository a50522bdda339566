"""ctxnav's simulator run as a ROS robot, the part no middleware touches: pacing, what each cycle publishes, the run.

The mission runs as ``ctxnav run`` runs it (``MissionRunner``: 20 Hz control cycles, move_base's state
machine, hot swaps between cycles), paced at wall clock × ``rate``. Every control cycle the robot publishes
``/clock`` (sim time, from 0), the scan, the odometry, ``/tf`` (odom → base_link, when the transport has
it), the local costmap (when the mission's costmap publisher publishes it: the local costmap's
``publish_frequency`` of the nav settings, ``configs/nav/paper.yaml``: 10 Hz) and the
global plan (at its own stamp: when the global planner made it), all stamped with the sim time of the
cycle; with ``record`` every message also goes into a bag at that stamp. A transport's robot subclasses
``SimRobotBase`` with its publishers, how it waits and how it serialises.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from ctxnav.live.settings import SimRobotSettings
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.mission import SwitchRequest
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.suite import ObserverSuite
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState

NS = 1_000_000_000


class Publisher(Protocol):
    """A ROS publisher: rospy's and rclpy's both have ``publish``."""

    def publish(self, msg: Any) -> None:
        """Send one message."""


class Swaps(Protocol):
    """The robot's parameters (``ctxnav.live.swap``): the swap an accepted set asks for, what ran, what was refused."""

    applied: list[Any]
    refused: list[str]

    def take_switch(self, t: float) -> SwitchRequest | None:
        """Return the swap to make before this control cycle."""


class SimRobotBase:
    """The mission's observer and supervisor: paces the loop, publishes its inputs, swaps on accepted sets.

    A subclass sets the publishers (``pub_tf`` None when it has no /tf), ``convert`` (a module of
    ``MessageConverter`` functions), ``recorder`` and ``wait_until`` / ``serialize`` / ``serve``.
    """

    pub_clock: Publisher
    pub_scan: Publisher
    pub_odom: Publisher
    pub_tf: Publisher | None
    pub_costmap: Publisher
    pub_plan: Publisher
    convert: Any
    recorder: Any

    def __init__(self, parameters: Swaps, suite: ObserverSuite, settings: SimRobotSettings) -> None:
        """Hold the robot's parameters and the observers (the mission's, once it runs: ``suite`` is replaced)."""
        self.parameters, self.suite, self.settings = parameters, suite, settings
        self._wall0: float | None = None
        self._last_costmap: Costmap2D | None = None  # the publication last put on the topic
        self.stop_requested = False

    def wait_until(self, wall_s: float) -> None:
        """Return at ``wall_s`` (perf_counter seconds), or before when asked to stop."""
        raise NotImplementedError

    def serialize(self, msg: Any) -> bytes:
        """Return a message's wire bytes, for the bag."""
        raise NotImplementedError

    def serve(self) -> None:
        """Serve the parameter requests waiting (nothing when the middleware's threads serve them)."""

    def costmap_due(self, local_costmap: Costmap2D) -> bool:
        """Return whether the costmap handed to the observer is a new publication (publish it on the topic).

        The mission hands its observer the local costmap as last published, one object per publication, so
        the topic carries exactly the mission's publications and what a subscriber sees is what the
        mission's own observers saw.
        """
        if local_costmap is self._last_costmap:
            return False
        self._last_costmap = local_costmap
        return True

    # --- StepObserver -----------------------------------------------------------------------------

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None, local_costmap: Costmap2D,
                *, contact: bool = False) -> Mapping[str, float]:
        """Wait for the cycle's wall time, publish (and record) the inputs, return the metrics."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - t / self.settings.rate
        self.wait_until(self._wall0 + t / self.settings.rate)
        stamp = round(t * NS)
        c, s = self.convert, self.settings
        self.pub_clock.publish(c.clock_msg(stamp))
        # the plan's own stamp: when the global planner made it
        messages = [(self.pub_scan, s.scan_topic, c.scan_msg(scan, stamp)),
                    (self.pub_odom, s.odom_topic, c.odom_msg(state, stamp)),
                    *(((self.pub_tf, "/tf", c.tf_msg(state, stamp)),) if self.pub_tf is not None else ()),
                    *(((self.pub_costmap, s.costmap_topic, c.costmap_msg(local_costmap, stamp)),)
                      if self.costmap_due(local_costmap) else ()),
                    (self.pub_plan, s.plan_topic,
                     c.plan_msg(plan, round(plan.stamp_s * NS) if plan is not None else stamp))]
        for pub, topic, msg in messages:
            pub.publish(msg)
            if self.recorder is not None:
                # every message at the cycle's stamp: the order observe-bag reads it in
                self.recorder.write(topic, stamp, self.serialize(msg))
        return self.suite.observe(t, state, scan, plan, local_costmap, contact=contact)

    # --- Supervisor ---------------------------------------------------------------------------------

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Serve pending parameter requests; return the swap an accepted set asks for."""
        if self.stop_requested:
            raise KeyboardInterrupt
        self.serve()
        return self.parameters.take_switch(t)


def run_robot(make_robot: Callable[[], SimRobotBase], scenario: Any, config: str, *, seed: int, out: Any,
              robot: Any, nav_settings: Any, keys: Mapping[str, Any], started: Callable[[SimRobotBase], None],
              destroy: Callable[[SimRobotBase], None] | None = None, report_record: bool = False) -> dict[str, Any]:
    """Run one mission with the robot ``make_robot`` makes until it ends (or SIGINT/SIGTERM); return its summary.

    ``started`` logs the robot up; the bag is kept only when the mission ended; ``destroy`` ends the robot's
    nodes; with ``report_record`` the summary names the bag.
    """
    holder: dict[str, SimRobotBase] = {}

    def on_signal(signum: int, frame: Any) -> None:
        if "robot" in holder:
            holder["robot"].stop_requested = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    finished = False
    try:
        robot_ros = make_robot()
        holder["robot"] = robot_ros
        started(robot_ros)
        summary = execute_mission(robot_ros, robot_ros.parameters, scenario, config, seed=seed, out=out, robot=robot,
                                  nav_settings=nav_settings, keys=keys)
        finished = True
        if report_record and robot_ros.recorder is not None:
            summary["record"] = {"path": str(robot_ros.recorder.path), "messages": robot_ros.recorder.count}
        return summary
    finally:
        if "robot" in holder:
            if holder["robot"].recorder is not None:
                holder["robot"].recorder.close(keep=finished)
            if destroy is not None:
                destroy(holder["robot"])
        for s, handler in previous.items():
            signal.signal(s, handler)


def execute_mission(robot_ros: Any, parameters: Any, scenario: Any, config: str, *, seed: int, out: Any, robot: Any,
                    nav_settings: Any, keys: Mapping[str, Any]) -> dict[str, Any]:
    """Run the mission with ``robot_ros`` as observer and supervisor; return ``ctxnav run``'s summary.

    ``robot_ros`` takes the mission's observer suite as ``suite``; ``parameters`` lists the swaps it
    made (``applied``) and the sets it refused (``refused``), added to the summary.
    """
    import tempfile
    from pathlib import Path

    from ctxnav.data.rundir import RunRequest, execute_run, execute_run_into

    def wrap(suite: ObserverSuite) -> Any:
        robot_ros.suite = suite
        return robot_ros

    request = RunRequest(scenario=scenario, config=config, seed=seed, robot=robot, nav_settings=nav_settings,
                         keys=dict(keys))
    kwargs = {"supervisor_factory": lambda: robot_ros, "observer_wrapper": wrap}
    if out is not None:
        summary = execute_run_into(request, out, **kwargs)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            summary = execute_run(request, Path(tmp) / "run", figure=False, **kwargs)
    summary["applied"] = [{"config": a.config, "t": round(a.t, 3),
                           "accepted_to_applied_ms": round((a.applied_wall_s - a.accepted_wall_s) * 1e3, 3)}
                          for a in parameters.applied]
    summary["refused"] = list(parameters.refused)
    return summary
