"""``ctxnav ros1 sim``: ctxnav's simulator and navigation stack as a ROS 1 robot with a move_base stand-in.

The mission runs as ``ctxnav run`` runs it (``MissionRunner``: 20 Hz control cycles, move_base's state
machine, hot swaps between cycles), paced at wall clock × ``rate``. Every control cycle the robot publishes
``/clock`` (sim time, from 0), ``/scan``, ``/odom``, ``/tf`` (odom → base_link), the local costmap
(``/move_base/local_costmap/costmap``, nav_msgs/OccupancyGrid with costmap_2d's value translation) and the
global plan (``/move_base/NavfnROS/plan``), stamped with the sim time of the cycle; with ``record`` every
message also goes into a ROS 1 bag at that stamp.

dynamic_reconfigure servers stand in for move_base's (``move_base.cpp``: ``base_local_planner``) and its
local planners' (``/move_base/DWAPlannerROS``, ``/move_base/TebLocalPlannerROS``), each with the
parameters the reconfiguration map (default ``move_base``) names for it. A planner's set is accepted when
its parameters after it are exactly those of a ctxnav configuration of that planner kind; when that kind
runs, the configuration is swapped in before the next control cycle (a hot swap, as ``ctxnav run
--system`` does). A ``base_local_planner`` naming the other kind's plugin swaps in the configuration
that planner's server holds, as move_base loads the new plugin, which reads its parameters. Anything
else is refused: the server answers with the parameters it keeps (dynamic_reconfigure has no refusal,
a client sees its values not taken), as the simulator runs ctxnav's configurations only.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping
from types import SimpleNamespace
from typing import Any

from pydantic import Field

from ctxnav.live.reconfig_map import ParameterValue, ReconfigurationMap
from ctxnav.live.settings import SimRobotSettings as BaseSimRobotSettings
from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.mission import SwitchRequest
from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.suite import ObserverSuite
from ctxnav.ros1 import Ros1Error
from ctxnav.ros2.sim import Applied, costmap_due, execute_mission, match_configuration
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState

NS = 1_000_000_000
_INT32 = (-(2**31), 2**31 - 1)


class MoveBaseParameters:
    """The local planners' and move_base's reconfigurable parameters and the swap they ask for (no ROS here)."""

    def __init__(self, reconfig: ReconfigurationMap, start_config: str,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        """Hold every planner kind's parameters (the running kind's valued as ``start_config``)."""
        start = reconfig.resolve(start_config)
        self.reconfig = reconfig
        self.kind = start.planner
        self.planner_nodes: dict[str, str] = {}  # node -> planner kind
        self.values: dict[str, dict[str, ParameterValue]] = {}  # kind -> its server's parameters
        self.selections: dict[str, dict[str, dict[str, ParameterValue]]] = {}  # select node -> kind -> values
        for name in reconfig.configs:
            r = reconfig.resolve(name)
            if r.planner not in self.values:  # a kind not running starts as its first configuration
                self.values[r.planner] = dict(r.parameters.parameters)
                self.planner_nodes[r.parameters.node] = r.planner
            if r.select is not None:
                self.selections.setdefault(r.select.node, {})[r.planner] = dict(r.select.parameters)
        self.values[self.kind] = dict(start.parameters.parameters)
        self.selected: dict[str, dict[str, ParameterValue]] = {
            node: dict(kinds[self.kind]) for node, kinds in self.selections.items() if self.kind in kinds}
        self.running = start_config
        self.pending: tuple[str, float] | None = None
        self.applied: list[Applied] = []
        self.refused: list[str] = []
        self.lock = threading.Lock()
        self._clock = clock

    def nodes(self) -> dict[str, dict[str, ParameterValue]]:
        """Return every server's node and its current parameters."""
        out = {node: dict(self.values[kind]) for node, kind in self.planner_nodes.items()}
        out.update({node: dict(values) for node, values in self.selected.items()})
        return out

    def propose(self, node: str, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        """Accept or refuse a set on ``node``; on acceptance, queue the configuration it makes run."""
        with self.lock:
            if node in self.planner_nodes:
                return self._propose_planner(self.planner_nodes[node], changes)
            if node in self.selected:
                return self._propose_selection(node, changes)
            return self._refuse(f"{node}: not a reconfigurable node of this robot")

    def _propose_planner(self, kind: str, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        values = self.values[kind]
        unknown = sorted(k for k in changes if k not in values)
        if unknown:
            return self._refuse(f"not a parameter of the {kind} planner: {', '.join(unknown)}")
        proposed = {**values, **changes}
        current = self.pending[0] if self.pending else self.running
        config = match_configuration(self.reconfig, kind, proposed, current)
        if config is None:
            return self._refuse(f"these parameters match no ctxnav {kind} configuration "
                                "(ctxnav ros1 sim runs only those)")
        self.values[kind] = proposed
        if kind == self._running_kind() and (config != self.running or self.pending is not None):
            self.pending = (config, self._clock())
        return True, config

    def _propose_selection(self, node: str, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        proposed = {**self.selected[node], **changes}
        kinds = [k for k, v in self.selections[node].items() if v == proposed]
        if not kinds:
            return self._refuse(f"{node}: {proposed} selects no planner this robot has")
        kind = kinds[0]
        self.selected[node] = proposed
        if kind != self._running_kind():
            current = self.pending[0] if self.pending else self.running
            config = match_configuration(self.reconfig, kind, self.values[kind], current)
            if config is None:  # cannot happen: a planner's values are always a configuration's
                return self._refuse(f"the {kind} planner's parameters match no configuration")
            self.pending = (config, self._clock())
            return True, config
        return True, self.pending[0] if self.pending else self.running

    def _running_kind(self) -> str:
        config = self.pending[0] if self.pending else self.running
        return self.reconfig.resolve(config).planner

    def _refuse(self, reason: str) -> tuple[bool, str]:
        self.refused.append(reason)
        return False, reason

    def take_switch(self, t: float) -> SwitchRequest | None:
        """Return the swap to make before this control cycle, if a set asked for one."""
        with self.lock:
            if self.pending is None:
                return None
            config, accepted = self.pending
            self.pending = None
            if config == self.running:
                return None
            self.applied.append(Applied(config, accepted, self._clock(), t))
            previous, self.running = self.running, config
        return SwitchRequest(config, "dynamic_reconfigure set", {"from_parameters": True, "previous": previous})


def config_type(values: Mapping[str, ParameterValue]) -> SimpleNamespace:
    """Return a dynamic_reconfigure config type for these parameters, as a ``.cfg`` file would generate it."""
    params, mins, maxs, types = [], {}, {}, {}
    for name, value in values.items():
        if isinstance(value, bool):
            kind, lo, hi = "bool", False, True
        elif isinstance(value, int):
            kind, (lo, hi) = "int", _INT32
        elif isinstance(value, float):
            kind, lo, hi = "double", -math.inf, math.inf
        else:
            kind, lo, hi = "str", "", ""
        ctype = {"bool": "bool", "int": "int", "double": "double", "str": "std::string"}[kind]
        params.append({"name": name, "type": kind, "default": value, "level": 0, "description": name,
                       "min": lo, "max": hi, "edit_method": "", "ctype": ctype, "cconsttype": f"const {ctype}"})
        mins[name], maxs[name], types[name] = lo, hi, kind
    description = {"name": "Default", "type": "", "state": True, "cstate": "true", "id": 0, "parent": 0,
                   "parameters": params, "groups": [], "srcline": 0, "srcfile": "ctxnav", "class": "DEFAULT",
                   "parentclass": "", "parentname": "Default", "field": "default", "upper": "DEFAULT",
                   "lower": "groups"}
    return SimpleNamespace(config_description=description, defaults=dict(values), min=mins, max=maxs,
                           level={k: 0 for k in values}, type=types, all_level=0)


class SimRobotSettings(BaseSimRobotSettings):
    """Topics and pacing of the simulated ROS 1 robot (defaults: move_base's topics)."""

    costmap_topic: str = Field("/move_base/local_costmap/costmap", min_length=1)
    plan_topic: str = Field("/move_base/NavfnROS/plan", min_length=1)


class SimRobot:
    """The mission's observer and supervisor: paces the loop, publishes its inputs, swaps on reconfigurations."""

    def __init__(self, parameters: MoveBaseParameters, suite: ObserverSuite, settings: SimRobotSettings | None = None,
                 log: Callable[[str], None] = print) -> None:
        """Start the publishers and one dynamic_reconfigure server per node (``rospy.init_node`` done)."""
        import rospy
        from dynamic_reconfigure.server import Server
        from tf2_msgs.msg import TFMessage

        from ctxnav.ros1 import convert

        self.settings = settings or SimRobotSettings()
        if not self.settings.rate > 0.0:
            raise Ros1Error(f"--rate: must be > 0, got {self.settings.rate}")
        self.parameters, self.suite, self.log = parameters, suite, log
        self._c = convert
        s = self.settings
        self.pub_clock = rospy.Publisher("/clock", convert.Clock, queue_size=10)
        self.pub_scan = rospy.Publisher(s.scan_topic, convert.LaserScan, queue_size=10)
        self.pub_odom = rospy.Publisher(s.odom_topic, convert.Odometry, queue_size=10)
        self.pub_tf = rospy.Publisher("/tf", TFMessage, queue_size=100)
        # costmap_2d publishes the costmap latched (Costmap2DPublisher: advertise(..., true))
        self.pub_costmap = rospy.Publisher(s.costmap_topic, convert.OccupancyGrid, queue_size=2, latch=True)
        self.pub_plan = rospy.Publisher(s.plan_topic, convert.Path, queue_size=5)
        self.recorder = None
        if s.record is not None:
            from ctxnav.live.record import BagRecorder

            self.recorder = BagRecorder(s.record, 1)
            for topic, cls in ((s.scan_topic, convert.LaserScan), (s.odom_topic, convert.Odometry),
                               ("/tf", TFMessage), (s.costmap_topic, convert.OccupancyGrid),
                               (s.plan_topic, convert.Path)):
                pkg, name = cls._type.split("/")
                self.recorder.add_topic(topic, f"{pkg}/msg/{name}", msgdef=cls._full_text, md5sum=cls._md5sum)
        self.servers = {node: Server(config_type(values), self._on_reconfigure(node, values), namespace=node)
                        for node, values in parameters.nodes().items()}
        self._wall0: float | None = None
        self._next_costmap_t: float | None = None
        self.stop_requested = False

    def costmap_due(self, t: float) -> bool:
        """Return whether the local costmap is published in the cycle at ``t`` (every ``costmap_period_s``)."""
        return costmap_due(self, t)

    def _on_reconfigure(self, node: str, initial: Mapping[str, ParameterValue]) -> Callable[[Any, int], Any]:
        names = list(initial)

        def callback(config: Any, level: int) -> Any:
            current = self.parameters.nodes()[node]
            if level == ~0:  # the server's first call: the robot's own values, whatever the parameter server held
                for k in names:
                    config[k] = current[k]
                return config
            ok, why = self.parameters.propose(node, {k: config[k] for k in names})
            if not ok:
                self.log(f"{node}: set refused: {why}")
                for k in names:  # the robot keeps its parameters and says so in its answer
                    config[k] = current[k]
            return config

        return callback

    # --- StepObserver -----------------------------------------------------------------------------

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None, local_costmap: Costmap2D,
                *, contact: bool = False) -> Mapping[str, float]:
        """Wait for the cycle's wall time, publish (and record) the inputs, return the metrics."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - t / self.settings.rate
        due = self._wall0 + t / self.settings.rate
        while not self.stop_requested and (left := due - time.perf_counter()) > 0.0:
            time.sleep(min(left, 0.05))
        stamp = round(t * NS)
        c, s = self._c, self.settings
        self.pub_clock.publish(c.clock_msg(stamp))
        # the plan's own stamp: when the global planner made it
        messages = [(self.pub_scan, s.scan_topic, c.scan_msg(scan, stamp)),
                    (self.pub_odom, s.odom_topic, c.odom_msg(state, stamp)),
                    (self.pub_tf, "/tf", c.tf_msg(state, stamp)),
                    *(((self.pub_costmap, s.costmap_topic, c.costmap_msg(local_costmap, stamp)),)
                      if self.costmap_due(t) else ()),
                    (self.pub_plan, s.plan_topic,
                     c.plan_msg(plan, round(plan.stamp_s * NS) if plan is not None else stamp))]
        for pub, topic, msg in messages:
            pub.publish(msg)
            if self.recorder is not None:
                self.recorder.write(topic, stamp, c.serialize(msg))
        return self.suite.observe(t, state, scan, plan, local_costmap, contact=contact)

    # --- Supervisor ---------------------------------------------------------------------------------

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Return the swap an accepted reconfiguration asks for (the servers run in rospy's threads)."""
        if self.stop_requested:
            raise KeyboardInterrupt
        return self.parameters.take_switch(t)


def run_sim(scenario: Any, config: str, *, seed: int = 0, out: Any = None,
            reconfiguration_map: ReconfigurationMap, robot: Any = None, nav_settings: Any = None,
            settings: SimRobotSettings | None = None, wait_s: float = 10.0,
            log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run one mission as a ROS 1 robot until it ends (or SIGINT/SIGTERM); with ``out``, write its run directory.

    Returns:
        The summary (``ctxnav run``'s, with ``transport``, ``rate``, ``applied`` and ``refused`` added).

    Raises:
        Ros1Error: no master within ``wait_s``.
    """
    import signal

    from ctxnav.ros1.node import connect_master

    settings = settings or SimRobotSettings()
    parameters = MoveBaseParameters(reconfiguration_map, config)
    connect_master(wait_s)
    import rospy

    rospy.init_node("ctxnav_sim", disable_signals=True)
    holder: dict[str, SimRobot] = {}

    def on_signal(signum: int, frame: Any) -> None:
        if "robot" in holder:
            holder["robot"].stop_requested = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    finished = False
    try:
        robot_ros = SimRobot(parameters, ObserverSuite(), settings, log=log)
        holder["robot"] = robot_ros
        nodes = ", ".join(f"{n} ({len(v)})" for n, v in parameters.nodes().items())
        log(f"ctxnav ros1 sim: {scenario.name} with {config} at {settings.rate:g}x wall clock; "
            f"dynamic_reconfigure servers {nodes}")
        summary = execute_mission(robot_ros, parameters, scenario, config, seed=seed, out=out, robot=robot,
                                  nav_settings=nav_settings, keys={"transport": "ros1", "rate": settings.rate})
        finished = True
        if robot_ros.recorder is not None:
            summary["record"] = {"path": str(robot_ros.recorder.path), "messages": robot_ros.recorder.count}
        return summary
    finally:
        if "robot" in holder and holder["robot"].recorder is not None:
            holder["robot"].recorder.close(keep=finished)
        for s, handler in previous.items():
            signal.signal(s, handler)
        rospy.signal_shutdown("ctxnav ros1 sim ended")
