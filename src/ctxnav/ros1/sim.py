"""``ctxnav ros1 sim``: ctxnav's simulator and navigation stack as a ROS 1 robot with a move_base stand-in.

The mission runs as ``ctxnav run`` runs it, paced at wall clock × ``rate`` (``ctxnav.live.simrobot``). Every
control cycle the robot publishes ``/clock`` (sim time, from 0), ``/scan``, ``/odom``, ``/tf`` (odom →
base_link), the local costmap (``/move_base/local_costmap/costmap``, nav_msgs/OccupancyGrid with
costmap_2d's value translation) and the global plan (``/move_base/NavfnROS/plan``), stamped with the sim
time of the cycle; with ``record`` every message also goes into a ROS 1 bag at that stamp.

dynamic_reconfigure servers stand in for move_base's (``move_base.cpp``: ``base_local_planner``) and its
local planners' (``/move_base/DWAPlannerROS``, ``/move_base/TebLocalPlannerROS``), each with the
parameters the reconfiguration map (default ``move_base``) names for it; ``ctxnav.live.swap`` decides.
A planner's set is accepted when its parameters after it are exactly those of a ctxnav configuration of
that planner kind; when that kind runs, the configuration is swapped in before the next control cycle (a
hot swap, as ``ctxnav run --system`` does). A ``base_local_planner`` naming the other kind's plugin swaps
in the configuration that planner's server holds, as move_base loads the new plugin, which reads its
parameters. Anything else is refused: the server answers with the parameters it keeps
(dynamic_reconfigure has no refusal, a client sees its values not taken), as the simulator runs ctxnav's
configurations only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from types import SimpleNamespace
from typing import Any

from pydantic import Field

from ctxnav.live.reconfig_map import ParameterValue, ReconfigurationMap
from ctxnav.live.settings import SimRobotSettings as BaseSimRobotSettings
from ctxnav.live.simrobot import SimRobotBase, run_robot
from ctxnav.live.swap import MoveBaseParameters
from ctxnav.observe.suite import ObserverSuite
from ctxnav.ros1 import Ros1Error

__all__ = ["MoveBaseParameters", "SimRobot", "SimRobotSettings", "config_type", "run_sim"]
_INT32 = (-(2**31), 2**31 - 1)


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


class SimRobot(SimRobotBase):
    """The mission's observer and supervisor as a ROS 1 robot: rospy publishers, dynamic_reconfigure servers."""

    def __init__(self, parameters: MoveBaseParameters, suite: ObserverSuite, settings: SimRobotSettings | None = None,
                 log: Callable[[str], None] = print) -> None:
        """Start the publishers and one dynamic_reconfigure server per node (``rospy.init_node`` done)."""
        import rospy
        from dynamic_reconfigure.server import Server
        from tf2_msgs.msg import TFMessage

        from ctxnav.ros1 import convert

        settings = settings or SimRobotSettings()
        if not settings.rate > 0.0:
            raise Ros1Error(f"--rate: must be > 0, got {settings.rate}")
        super().__init__(parameters, suite, settings)
        self.parameters: MoveBaseParameters = parameters
        self.log = log
        self.convert = convert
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

    def wait_until(self, wall_s: float) -> None:
        """Sleep until ``wall_s`` (perf_counter seconds): the servers run in rospy's threads meanwhile."""
        while not self.stop_requested and (left := wall_s - time.perf_counter()) > 0.0:
            time.sleep(min(left, 0.05))

    def serialize(self, msg: Any) -> bytes:
        """Return a message's ROS 1 wire bytes."""
        return self.convert.serialize(msg)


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
    from ctxnav.ros1.node import connect_master

    settings = settings or SimRobotSettings()
    parameters = MoveBaseParameters(reconfiguration_map, config)
    connect_master(wait_s)
    import rospy

    rospy.init_node("ctxnav_sim", disable_signals=True)

    def started(robot_ros: SimRobotBase) -> None:
        nodes = ", ".join(f"{n} ({len(v)})" for n, v in parameters.nodes().items())
        log(f"ctxnav ros1 sim: {scenario.name} with {config} at {settings.rate:g}x wall clock; "
            f"dynamic_reconfigure servers {nodes}")

    try:
        return run_robot(lambda: SimRobot(parameters, ObserverSuite(), settings, log=log), scenario, config,
                         seed=seed, out=out, robot=robot, nav_settings=nav_settings,
                         keys={"transport": "ros1", "rate": settings.rate}, started=started, report_record=True)
    finally:
        rospy.signal_shutdown("ctxnav ros1 sim ended")
