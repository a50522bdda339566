"""``ctxnav ros2 sim``: ctxnav's simulator and navigation stack as a ROS 2 robot with a Nav2-like controller_server.

The mission runs as ``ctxnav run`` runs it (``MissionRunner``: 20 Hz control cycles, move_base's state
machine, hot swaps between cycles), paced at wall clock × ``rate``. Every control cycle the robot publishes
``/clock`` (sim time, from 0), ``/scan``, ``/odom``, ``/tf`` (odom → base_link, when tf2_msgs is
installed), the local costmap (nav_msgs/OccupancyGrid with costmap_2d's value translation) and ``/plan``,
all stamped with the sim time of the cycle.

A ``controller_server`` node declares the parameters of the reconfiguration map (default ``nav2``) for
the running configuration's planner kind (``FollowPath.max_vel_x``...), valued as that configuration.
A parameter set is accepted when the node's parameters after it are exactly those of a ctxnav
configuration of that kind; the configuration is then swapped in before the next control cycle (a hot
swap, as ``ctxnav run --system`` does). A set that matches no configuration is refused with the reason:
the simulator runs ctxnav's configurations only, and a refused set leaves every parameter as it was.
Configurations the map cannot tell apart (Nav2's DWB has no ``scaling_speed``) resolve to the running one
when it matches, else to the first in the configurations file.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ctxnav.live.reconfig_map import ParameterValue, ReconfigurationMap
from ctxnav.live.settings import SimRobotSettings
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.mission import SwitchRequest
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.suite import ObserverSuite
from ctxnav.ros2 import Ros2Error
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState

NS = 1_000_000_000
_REL_TOL = 1e-9  # parameter values are compared as the map computes them, up to float rounding


@dataclass(frozen=True, slots=True)
class Applied:
    """One swap the robot made: when the set was accepted and when the planner was swapped (wall, s)."""

    config: str
    accepted_wall_s: float
    applied_wall_s: float
    t: float


def match_configuration(reconfig: ReconfigurationMap, kind: str, values: Mapping[str, ParameterValue],
                        running: str) -> str | None:
    """Return the configuration of planner ``kind`` whose parameters are ``values`` (running first), or None."""
    matches = []
    for name in reconfig.configs:
        resolved = reconfig.resolve(name)
        if resolved.planner != kind:
            continue
        wanted = resolved.parameters.parameters
        if wanted.keys() == values.keys() and all(_same(wanted[k], values[k]) for k in wanted):
            matches.append(name)
    if not matches:
        return None
    return running if running in matches else matches[0]


def _same(a: ParameterValue, b: ParameterValue) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=_REL_TOL, abs_tol=1e-12)


class ControllerParameters:
    """The controller_server's planner parameters and the swap they ask for (no ROS here)."""

    def __init__(self, reconfig: ReconfigurationMap, start_config: str,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        """Hold the start configuration's parameters (the map must cover it)."""
        resolved = reconfig.resolve(start_config)
        self.reconfig = reconfig
        self.kind = resolved.planner
        self.node = resolved.parameters.node
        self.values: dict[str, ParameterValue] = dict(resolved.parameters.parameters)
        self.running = start_config
        self.pending: tuple[str, float] | None = None  # (configuration, accepted at wall s)
        self.applied: list[Applied] = []
        self.refused: list[str] = []
        self._clock = clock

    def propose(self, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        """Accept or refuse a set of parameters; on acceptance, queue the configuration they make."""
        unknown = [k for k in changes if k not in self.values]
        if unknown:
            reason = f"not a parameter of the {self.kind} controller: {', '.join(sorted(unknown))}"
            self.refused.append(reason)
            return False, reason
        proposed = {**self.values, **changes}
        config = match_configuration(self.reconfig, self.kind, proposed, self.pending[0] if self.pending
                                     else self.running)
        if config is None:
            reason = f"these parameters match no ctxnav {self.kind} configuration (ctxnav ros2 sim runs only those)"
            self.refused.append(reason)
            return False, reason
        self.values = proposed
        if config != self.running or self.pending is not None:
            self.pending = (config, self._clock())
        return True, config

    def take_switch(self, t: float) -> SwitchRequest | None:
        """Return the swap to make before this control cycle, if a set asked for one."""
        if self.pending is None:
            return None
        config, accepted = self.pending
        self.pending = None
        if config == self.running:
            return None
        self.applied.append(Applied(config, accepted, self._clock(), t))
        previous, self.running = self.running, config
        return SwitchRequest(config, f"{self.node} parameters set", {"from_parameters": True, "previous": previous})


class SimRobot:
    """The mission's observer and supervisor: paces the loop, publishes its inputs, swaps on parameter sets."""

    def __init__(self, parameters: ControllerParameters, suite: ObserverSuite,
                 settings: SimRobotSettings | None = None) -> None:
        """Create the ROS 2 nodes (``ctxnav_sim`` publishing, ``controller_server`` with the parameters)."""
        import rclpy
        from rcl_interfaces.msg import SetParametersResult
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        from ctxnav.ros2 import convert

        self.settings = settings or SimRobotSettings()
        if not self.settings.rate > 0.0:
            raise Ros2Error(f"--rate: must be > 0, got {self.settings.rate}")
        self.parameters = parameters
        self.suite = suite
        self._convert = convert
        self._clock_type = Clock
        namespace, _, node_name = parameters.node.rpartition("/")
        self.controller = rclpy.create_node(node_name or "controller_server", namespace=namespace or "/")
        self.controller.declare_parameters("", [(k, v) for k, v in parameters.values.items()])

        def on_set(params: list[Parameter]) -> SetParametersResult:
            ok, why = parameters.propose({p.name: p.value for p in params})
            return SetParametersResult(successful=ok, reason="" if ok else why)

        self.controller.add_on_set_parameters_callback(on_set)
        self.node = rclpy.create_node("ctxnav_sim")
        reliable = QoSProfile(depth=5, reliability=QoSReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        msgs = convert
        s = self.settings
        self.pub_clock = self.node.create_publisher(Clock, "/clock", 10)
        self.pub_scan = self.node.create_publisher(msgs.LaserScan, s.scan_topic, qos_profile_sensor_data)
        self.pub_odom = self.node.create_publisher(msgs.Odometry, s.odom_topic, reliable)
        # Nav2's Costmap2DPublisher: reliable, transient local, depth 1
        self.pub_costmap = self.node.create_publisher(msgs.OccupancyGrid, s.costmap_topic, latched)
        self.pub_plan = self.node.create_publisher(msgs.Path, s.plan_topic, reliable)
        self.pub_tf = None
        if convert.tf_available():
            from tf2_msgs.msg import TFMessage

            self.pub_tf = self.node.create_publisher(TFMessage, "/tf", 100)
        self.recorder = None
        if s.record is not None:
            from rclpy.serialization import serialize_message

            from ctxnav.live.record import BagRecorder

            self._serialize = serialize_message
            self.recorder = BagRecorder(s.record, 2)
            for topic, msgtype in ((s.scan_topic, "sensor_msgs/msg/LaserScan"), (s.odom_topic, "nav_msgs/msg/Odometry"),
                                   (s.costmap_topic, "nav_msgs/msg/OccupancyGrid"), (s.plan_topic, "nav_msgs/msg/Path"),
                                   *((("/tf", "tf2_msgs/msg/TFMessage"),) if self.pub_tf is not None else ())):
                self.recorder.add_topic(topic, msgtype)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.executor.add_node(self.controller)
        self._wall0: float | None = None
        self._next_costmap_t: float | None = None
        self.stop_requested = False

    # --- StepObserver -----------------------------------------------------------------------------

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None, local_costmap: Costmap2D,
                *, contact: bool = False) -> Mapping[str, float]:
        """Wait for the cycle's wall time (serving ROS meanwhile), publish the inputs, return the metrics."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - t / self.settings.rate
        due = self._wall0 + t / self.settings.rate
        self.spin_until(due)
        stamp = round(t * NS)
        c = self._convert
        self.pub_clock.publish(self._clock_type(clock=c.time_msg(stamp)))
        s = self.settings
        # the plan's own stamp: when the global planner made it
        messages = [(self.pub_scan, s.scan_topic, c.scan_msg(scan, stamp)),
                    (self.pub_odom, s.odom_topic, c.odom_msg(state, stamp)),
                    *(((self.pub_tf, "/tf", c.tf_msg(state, stamp)),) if self.pub_tf is not None else ()),
                    *(((self.pub_costmap, s.costmap_topic, c.costmap_msg(local_costmap, stamp)),)
                      if costmap_due(self, t) else ()),
                    (self.pub_plan, s.plan_topic,
                     c.plan_msg(plan, round(plan.stamp_s * NS) if plan is not None else stamp))]
        for pub, topic, msg in messages:
            pub.publish(msg)
            if self.recorder is not None:
                # every message at the cycle's stamp: the order observe-bag reads it in
                self.recorder.write(topic, stamp, self._serialize(msg))
        return self.suite.observe(t, state, scan, plan, local_costmap, contact=contact)

    # --- Supervisor ---------------------------------------------------------------------------------

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Serve pending parameter requests; return the swap an accepted set asks for."""
        if self.stop_requested:
            raise KeyboardInterrupt
        self.executor.spin_once(timeout_sec=0.0)
        return self.parameters.take_switch(t)

    def spin_until(self, wall_s: float) -> None:
        """Serve ROS callbacks until ``wall_s`` (perf_counter seconds)."""
        while True:
            left = wall_s - time.perf_counter()
            if left <= 0.0:
                self.executor.spin_once(timeout_sec=0.0)
                return
            self.executor.spin_once(timeout_sec=left)

    def destroy(self) -> None:
        """Destroy the nodes."""
        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()
        self.controller.destroy_node()


def costmap_due(robot: Any, t: float) -> bool:
    """Return whether a simulated robot publishes its local costmap in the cycle at ``t``.

    The first cycle publishes; then one cycle per ``settings.costmap_period_s`` of sim time, as costmap_2d's
    publish loop does at ``publish_frequency`` (it publishes the costmap of the latest update).
    """
    period = robot.settings.costmap_period_s
    if period <= 0.0:
        return True
    if robot._next_costmap_t is not None and t < robot._next_costmap_t - 1e-9:
        return False
    nxt = t if robot._next_costmap_t is None else robot._next_costmap_t
    while nxt <= t + 1e-9:
        nxt += period
    robot._next_costmap_t = nxt
    return True


def run_sim(scenario: Any, config: str, *, seed: int = 0, out: Any = None, rate: float = 1.0,
            reconfiguration_map: ReconfigurationMap, robot: Any = None, nav_settings: Any = None,
            settings: SimRobotSettings | None = None, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run one mission as a ROS 2 robot until it ends (or SIGINT/SIGTERM); with ``out``, write its run directory.

    Returns:
        The summary (``ctxnav run``'s, with ``transport``, ``rate`` and ``applied`` added), also without ``out``.
    """
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    settings = settings or SimRobotSettings(rate=rate)
    parameters = ControllerParameters(reconfiguration_map, config)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    holder: dict[str, SimRobot] = {}

    def on_signal(signum: int, frame: Any) -> None:
        if "robot" in holder:
            holder["robot"].stop_requested = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    finished = False
    try:
        robot_ros = SimRobot(parameters, ObserverSuite(), settings)
        holder["robot"] = robot_ros
        log(f"ctxnav ros2 sim: {scenario.name} with {config} at {settings.rate:g}x wall clock; "
            f"{parameters.node} has {len(parameters.values)} parameters")
        summary = execute_mission(robot_ros, parameters, scenario, config, seed=seed, out=out, robot=robot,
                                  nav_settings=nav_settings, keys={"transport": "ros2", "rate": settings.rate})
        finished = True
        return summary
    finally:
        if "robot" in holder:
            if holder["robot"].recorder is not None:
                holder["robot"].recorder.close(keep=finished)
            holder["robot"].destroy()
        for s, handler in previous.items():
            signal.signal(s, handler)
        if rclpy.ok():
            rclpy.shutdown()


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
