"""``ctxnav ros2 node``: the live core as a ROS 2 node next to Nav2.

Subscriptions (names are options): scan (sensor_msgs/LaserScan, best effort: Nav2's sensor QoS), odometry
(nav_msgs/Odometry, best effort), local costmap (nav_msgs/OccupancyGrid, reliable) and plan (nav_msgs/Path,
reliable). Each message becomes a ``ctxnav.live`` record; a 10 Hz timer ticks the core with the node's
clock (``use_sim_time`` follows ``/clock``), so a decision slot with no scan is skipped and logged.

Each ``ReconfigurationRequest`` is sent, in step order, to ``<node>/set_parameters_atomically`` (all
parameters of a step or none, as the robot must never run half a configuration) with a bounded timeout.
A refused or timed-out set is logged and the node falls back to the *safest design it can apply*: the
knowledge base's design with the highest static safety estimate among those of the planner kind the
robot runs (a Nav2 controller plugin cannot change kind) that the robot has not refused in this run;
when that is refused too, or none is left, the robot keeps what it ran and the core is told so.

Outputs: ``/ctxnav/metrics`` (diagnostic_msgs/DiagnosticArray, one status ``ctxnav observers`` whose
key/values are the row's columns) and ``/ctxnav/adaptation`` (std_msgs/String, one JSON object per
request: the request, ``result`` = applied | refused | timeout, the robot's ``reason`` and ``running``).
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from typing import Any

from ctxnav.adapt.knowledge import KnowledgeBase
from ctxnav.live import LiveCore, LiveError, ReconfigurationRequest
from ctxnav.live.node import LiveNodeBase, silent_topic_line, warm_up
from ctxnav.live.reconfigure import APPLIED, REFUSED, TIMEOUT, InFlight, safest_fallback
from ctxnav.live.settings import NodeSettings
from ctxnav.ros2 import Ros2Error

__all__ = ["APPLIED", "REFUSED", "TIMEOUT", "LiveNode", "NodeSettings", "run_node", "safest_fallback"]
NS = 1_000_000_000
TICK_PERIOD_S = 0.1


class LiveNode(LiveNodeBase):
    """rclpy node around a ``LiveCore``: records in, parameter sets and metrics out."""

    def __init__(self, core: LiveCore, settings: NodeSettings, *, knowledge: KnowledgeBase | None = None,
                 log: Callable[[str], None] = print) -> None:
        """Create the node, its subscriptions, publishers and the tick timer."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import OccupancyGrid, Odometry, Path
        from rclpy.parameter import Parameter
        from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String

        from ctxnav.ros2 import convert

        # a Nav2 controller plugin cannot change kind: the fallback keeps the running one's
        super().__init__(core, settings, convert, knowledge=knowledge, log=log, start=self._start,
                         on_sent=self._on_sent, cancel=lambda future: future.cancel(), same_kind=True)
        self._clients: dict[str, Any] = {}
        self.node = rclpy.create_node(settings.node_name, parameter_overrides=[
            Parameter("use_sim_time", Parameter.Type.BOOL, settings.use_sim_time)])
        reliable = QoSProfile(depth=5, reliability=QoSReliabilityPolicy.RELIABLE)
        best_effort = qos_profile_sensor_data
        self._types = {"scan": "sensor_msgs/msg/LaserScan", "odom": "nav_msgs/msg/Odometry",
                       "costmap": "nav_msgs/msg/OccupancyGrid", "plan": "nav_msgs/msg/Path"}
        for key, msg_type, topic, qos, to_record in (
                ("scan", LaserScan, settings.scan_topic, best_effort, convert.scan_record),
                ("odom", Odometry, settings.odom_topic, best_effort, convert.odom_record),
                ("costmap", OccupancyGrid, settings.costmap_topic, reliable, convert.costmap_record),
                ("plan", Path, settings.plan_topic, reliable, convert.plan_record)):
            self.node.create_subscription(msg_type, topic, self._callback(key, to_record), qos)
        self.pub_metrics = self.node.create_publisher(DiagnosticArray, settings.metrics_topic, 10)
        self.pub_adaptation = self.node.create_publisher(String, settings.adaptation_topic, 10)
        self.node.create_timer(TICK_PERIOD_S, self._tick)

    # --- inputs ---------------------------------------------------------------------------------

    def _callback(self, key: str, to_record: Callable[[Any], Any]) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            self.received[key] += 1
            try:
                record = to_record(msg)
                self._handle(self.core.push(record))
            except LiveError as err:  # a malformed message is dropped and said, the node goes on
                self._drop(key, err)
        return callback

    def _tick(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        if now > 0:
            self._handle(self.core.tick(now))
        self._check_timeout()

    # --- parameter sets ---------------------------------------------------------------------------

    def _client(self, node: str) -> Any:
        from rcl_interfaces.srv import SetParametersAtomically

        if node not in self._clients:
            self._clients[node] = self.node.create_client(SetParametersAtomically,
                                                          f"{node.rstrip('/')}/set_parameters_atomically")
        return self._clients[node]

    def wait_for_services(self, nodes: list[str], deadline: float) -> str | None:
        """Return the first node whose parameter service is not up by ``deadline`` (monotonic s), or None."""
        for node in nodes:
            left = deadline - time.monotonic()
            if not self._client(node).wait_for_service(timeout_sec=max(left, 0.0)):
                return node
        return None

    def _start(self, request: ReconfigurationRequest) -> Any:
        """Send one set to ``<node>/set_parameters_atomically``; return its future."""
        from rcl_interfaces.srv import SetParametersAtomically

        msg = SetParametersAtomically.Request(parameters=[
            self.convert.parameter_msg(k, v) for k, v in request.parameters.items()])
        return self._client(request.node).call_async(msg)

    def _on_sent(self, inflight: InFlight) -> None:
        inflight.handle.add_done_callback(lambda f, r=inflight.request: self._done(r, f))

    def _done(self, request: ReconfigurationRequest, future: Any) -> None:
        inflight = self.sets.inflight
        if inflight is None or inflight.request is not request:
            return  # timed out already (a cancelled future has no result to read)
        result = future.result().result if future.result() is not None else None
        if result is not None and result.successful:
            self.sets.complete(request, APPLIED, "")
        else:
            self.sets.complete(request, REFUSED, result.reason if result is not None else "no response")

    def _check_timeout(self) -> None:
        self.sets.time_out(self.settings.set_timeout_s, self.settings.set_timeout_s)

    # --- running ----------------------------------------------------------------------------------

    def wait_for_topics(self, executor: Any, deadline: float, stop: Callable[[], bool]) -> list[str]:
        """Spin until every topic has delivered a message or ``deadline``; return the silent topics' keys."""
        while time.monotonic() < deadline and not stop():
            if all(self.received.values()):
                return []
            executor.spin_once(timeout_sec=0.05)
        return [k for k, n in self.received.items() if n == 0]

    def silence_reason(self, key: str) -> str:
        """Return why an input topic delivered nothing: no publisher, another message type, or no message."""
        topic = getattr(self.settings, f"{key}_topic")
        infos = self.node.get_publishers_info_by_topic(topic)
        if not infos:
            return "no publisher"
        expected = self._types[key]
        others = sorted({i.topic_type for i in infos if i.topic_type != expected})
        if others and len(others) == len(infos):
            return f"published as {', '.join(others)}, expected {expected}"
        return "a publisher but no message"


def run_node(core: LiveCore, settings: NodeSettings, *, knowledge: KnowledgeBase | None = None,
             log: Callable[[str], None] = print, max_s: float | None = None) -> LiveNode:
    """Run the live node until SIGINT/SIGTERM (or ``max_s``); return it for its outcomes.

    Raises:
        Ros2Error: no message on a topic, or no parameter service of a node the map sets, within
            ``settings.wait_s`` (the message names the topic or node and the domain).
    """
    import os

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    stop = {"now": False}

    def on_signal(signum: int, frame: Any) -> None:
        stop["now"] = True

    warm_up(core)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    live = None
    executor = SingleThreadedExecutor()
    try:
        live = LiveNode(core, settings, knowledge=knowledge, log=log)
        executor.add_node(live.node)
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        deadline = time.monotonic() + settings.wait_s
        silent = live.wait_for_topics(executor, deadline, lambda: stop["now"])
        if silent and not stop["now"]:
            raise Ros2Error(silent_topic_line(settings, silent[0], live.silence_reason(silent[0]),
                                              f"on ROS_DOMAIN_ID={domain}", "ros2 topic list"))
        if core.supervisor is not None and core.reconfiguration_map is not None and not stop["now"]:
            mapping = core.reconfiguration_map
            nodes = sorted({s.node for c in mapping.configs for s in mapping.steps(c, None)})
            missing = live.wait_for_services(nodes, max(deadline, time.monotonic() + 1.0))
            if missing:
                raise Ros2Error(f"{missing}: no set_parameters_atomically service within {settings.wait_s:g} s on "
                                f"ROS_DOMAIN_ID={domain} (is the node running? see --map-file)")
        if stop["now"]:
            return live
        live.log(f"ctxnav ros2 node: running {core.running}; every input topic has delivered")
        end = None if max_s is None else time.monotonic() + max_s
        while not stop["now"] and (end is None or time.monotonic() < end):
            executor.spin_once(timeout_sec=0.1)
        live._handle(core.flush())
        return live
    finally:
        executor.shutdown(timeout_sec=0.5)
        if live is not None:
            live.node.destroy_node()
        for s, handler in previous.items():
            signal.signal(s, handler)
        if rclpy.ok():
            rclpy.shutdown()
