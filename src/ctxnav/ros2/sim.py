"""``ctxnav ros2 sim``: ctxnav's simulator and navigation stack as a ROS 2 robot with a Nav2-like controller_server.

The mission runs as ``ctxnav run`` runs it, paced at wall clock × ``rate`` (``ctxnav.live.simrobot``). Every
control cycle the robot publishes
``/clock`` (sim time, from 0), ``/scan``, ``/odom``, ``/tf`` (odom → base_link, when tf2_msgs is
installed), the local costmap (nav_msgs/OccupancyGrid with costmap_2d's value translation) and ``/plan``,
all stamped with the sim time of the cycle.

A ``controller_server`` node declares the parameters of the reconfiguration map (default ``nav2``) for
the running configuration's planner kind (``FollowPath.max_vel_x``...), valued as that configuration.
A parameter set is accepted when the node's parameters after it are exactly those of a ctxnav
configuration of that kind (``ctxnav.live.swap`` decides); the configuration is then swapped in before the
next control cycle (a hot swap, as ``ctxnav run --system`` does). A set that matches no configuration is
refused with the reason: the simulator runs ctxnav's configurations only, and a refused set leaves every
parameter as it was.
Configurations the map cannot tell apart (Nav2's DWB has no ``scaling_speed``) resolve to the running one
when it matches, else to the first in the configurations file.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from ctxnav.live.reconfig_map import ReconfigurationMap
from ctxnav.live.settings import SimRobotSettings
from ctxnav.live.simrobot import SimRobotBase, run_robot
from ctxnav.live.swap import Applied, ControllerParameters, match_configuration
from ctxnav.observe.suite import ObserverSuite
from ctxnav.ros2 import Ros2Error

__all__ = ["Applied", "ControllerParameters", "SimRobot", "SimRobotSettings", "match_configuration", "run_sim"]


class SimRobot(SimRobotBase):
    """The mission's observer and supervisor as a ROS 2 robot: rclpy publishers, a controller_server node."""

    def __init__(self, parameters: ControllerParameters, suite: ObserverSuite,
                 settings: SimRobotSettings | None = None) -> None:
        """Create the ROS 2 nodes (``ctxnav_sim`` publishing, ``controller_server`` with the parameters)."""
        import rclpy
        from rcl_interfaces.msg import SetParametersResult
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data

        from ctxnav.ros2 import convert

        settings = settings or SimRobotSettings()
        if not settings.rate > 0.0:
            raise Ros2Error(f"--rate: must be > 0, got {settings.rate}")
        super().__init__(parameters, suite, settings)
        self.parameters: ControllerParameters = parameters
        self.convert = convert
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
        s = self.settings
        self.pub_clock = self.node.create_publisher(convert.Clock, "/clock", 10)
        self.pub_scan = self.node.create_publisher(convert.LaserScan, s.scan_topic, qos_profile_sensor_data)
        self.pub_odom = self.node.create_publisher(convert.Odometry, s.odom_topic, reliable)
        # Nav2's Costmap2DPublisher: reliable, transient local, depth 1
        self.pub_costmap = self.node.create_publisher(convert.OccupancyGrid, s.costmap_topic, latched)
        self.pub_plan = self.node.create_publisher(convert.Path, s.plan_topic, reliable)
        self.pub_tf = None
        if convert.tf_available():
            from tf2_convert.msg import TFMessage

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

    def wait_until(self, wall_s: float) -> None:
        """Serve ROS callbacks until ``wall_s`` (perf_counter seconds)."""
        while True:
            left = wall_s - time.perf_counter()
            if left <= 0.0:
                self.executor.spin_once(timeout_sec=0.0)
                return
            self.executor.spin_once(timeout_sec=left)

    def serve(self) -> None:
        """Serve the parameter requests waiting."""
        self.executor.spin_once(timeout_sec=0.0)

    def serialize(self, msg: Any) -> bytes:
        """Return a message's CDR bytes."""
        return self._serialize(msg)

    def destroy(self) -> None:
        """Destroy the nodes."""
        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()
        self.controller.destroy_node()


def run_sim(scenario: Any, config: str, *, seed: int = 0, out: Any = None, rate: float = 1.0,
            reconfiguration_map: ReconfigurationMap, robot: Any = None, nav_settings: Any = None,
            settings: SimRobotSettings | None = None, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run one mission as a ROS 2 robot until it ends (or SIGINT/SIGTERM); with ``out``, write its run directory.

    Returns:
        The summary (``ctxnav run``'s, with ``transport``, ``rate`` and ``applied`` added), also without ``out``.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    settings = settings or SimRobotSettings(rate=rate)
    parameters = ControllerParameters(reconfiguration_map, config)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)

    def started(robot_ros: SimRobotBase) -> None:
        log(f"ctxnav ros2 sim: {scenario.name} with {config} at {settings.rate:g}x wall clock; "
            f"{parameters.node} has {len(parameters.values)} parameters")

    try:
        return run_robot(lambda: SimRobot(parameters, ObserverSuite(), settings), scenario, config, seed=seed,
                         out=out, robot=robot, nav_settings=nav_settings,
                         keys={"transport": "ros2", "rate": settings.rate}, started=started,
                         destroy=lambda r: r.destroy())
    finally:
        if rclpy.ok():
            rclpy.shutdown()
