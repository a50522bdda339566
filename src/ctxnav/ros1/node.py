"""``ctxnav ros1 node``: the live core as a ROS 1 node next to move_base.

Subscriptions (names are options, defaults as move_base): scan (sensor_msgs/LaserScan), odometry
(nav_msgs/Odometry), local costmap (nav_msgs/OccupancyGrid) and plan (nav_msgs/Path). rospy delivers each
topic in its own thread; every message becomes a ``ctxnav.live`` record on one queue, which the main
thread pushes into the core in arrival order, and a 10 Hz tick with the node's clock (``/use_sim_time``
follows ``/clock``) lets a decision slot with no scan be skipped and logged.

Each ``ReconfigurationRequest`` goes, in step order, to the dynamic_reconfigure server at its node (the
client first waits, bounded, for the server's configuration and descriptions, then calls
``update_configuration``, itself bounded by ``--set-timeout``). The server answers with the configuration
it runs: a parameter that did not take the requested value means the robot refused the set. A planner
whose server is not up (move_base runs another local planner, whose plugin has not been loaded) gets
its parameters on the parameter server, where the plugin reads them when move_base loads it on the
following ``base_local_planner`` step. A refused or timed-out set is logged and the node falls back to the
safest design it can apply: the knowledge base's design with the highest static safety estimate that the
robot has not refused in this run (move_base can change planner kind); when that is refused too, or none
is left, the robot keeps what it ran and the core is told so.

Outputs: ``/ctxnav/metrics`` (diagnostic_msgs/DiagnosticArray, one status ``ctxnav observers`` whose
key/values are the row's columns) and ``/ctxnav/adaptation`` (std_msgs/String, one JSON object per
request and outcome), and with ``out`` the rows, requests and log written when the node stops.
"""

from __future__ import annotations

import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

from pydantic import Field

from ctxnav.adapt.knowledge import KnowledgeBase
from ctxnav.live import LiveCore, LiveError, ReconfigurationRequest
from ctxnav.live.node import LiveNodeBase, silent_topic_line, warm_up
from ctxnav.live.reconfigure import APPLIED, REFUSED, TIMEOUT, InFlight, same_value
from ctxnav.live.reorder import ReorderBuffer
from ctxnav.live.settings import NodeSettings as BaseNodeSettings
from ctxnav.ros1 import Ros1Error

__all__ = ["APPLIED", "REFUSED", "TIMEOUT", "LiveNode", "NodeSettings", "connect_master", "run_node", "same_value",
           "warm_up"]
NS = 1_000_000_000
TICK_PERIOD_S = 0.1
TYPES = {"scan": "sensor_msgs/LaserScan", "odom": "nav_msgs/Odometry", "costmap": "nav_msgs/OccupancyGrid",
         "plan": "nav_msgs/Path"}


class NodeSettings(BaseNodeSettings):
    """Topics, waits and timeouts of the live node (defaults: move_base's topics)."""

    costmap_topic: str = Field("/move_base/local_costmap/costmap", min_length=1)
    plan_topic: str = Field("/move_base/NavfnROS/plan", min_length=1)
    wait_s: float = Field(10.0, gt=0.0)  # for the master, the first message of every topic and the servers
    set_timeout_s: float = Field(2.0, gt=0.0)  # for one reconfiguration (configuration wait + update)
    reorder_window_s: float = Field(0.03, ge=0.0)  # records held this long to be pushed in stamp order


def master_uri() -> str:
    """Return the master URI this process uses."""
    return os.environ.get("ROS_MASTER_URI", "http://localhost:11311")


def connect_master(wait_s: float) -> None:
    """Return once the ROS master answers; raise after ``wait_s`` seconds.

    Raises:
        Ros1Error: no master answered at ``ROS_MASTER_URI`` within ``wait_s``.
    """

    from ctxnav.ros1.env import activate

    activate()
    import rosgraph

    deadline = time.monotonic() + wait_s
    master = rosgraph.Master("/ctxnav_probe")
    while True:
        try:
            master.getPid()
            return
        except (OSError, rosgraph.MasterException):
            if time.monotonic() >= deadline:
                raise Ros1Error(f"ROS_MASTER_URI={master_uri()}: no master within {wait_s:g} s (start roscore, "
                                "or point ROS_MASTER_URI at the robot's master)") from None
            time.sleep(0.1)


class _SetCall:
    """One dynamic_reconfigure call in a worker thread (rospy's service call blocks); ``outcome`` once answered."""

    def __init__(self, thread: threading.Thread) -> None:
        """Hold the thread, not started yet."""
        self.thread = thread
        self.outcome: tuple[str, str] | None = None


class LiveNode(LiveNodeBase):
    """rospy node around a ``LiveCore``: records in, dynamic_reconfigure sets and metrics out."""

    def __init__(self, core: LiveCore, settings: NodeSettings, *, knowledge: KnowledgeBase | None = None,
                 log: Callable[[str], None] = print) -> None:
        """Subscribe and advertise (``rospy.init_node`` done)."""
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import String

        from ctxnav.ros1 import convert

        # move_base can load either planner kind: the fallback may change it
        super().__init__(core, settings, convert, knowledge=knowledge, log=log, start=self._start,
                         on_sent=lambda f: f.handle.thread.start(), same_kind=False)
        self.settings: NodeSettings = settings
        self.records: queue.Queue[Any] = queue.Queue()  # (topic key, record or error, arrival s)
        self.reorder = ReorderBuffer(settings.reorder_window_s)
        self.per_record_ms: list[float] = []
        self._clients: dict[str, Any] = {}
        for key, cls, topic, to_record in (
                ("scan", convert.NumpyLaserScan, settings.scan_topic, convert.scan_record),
                ("odom", convert.Odometry, settings.odom_topic, convert.odom_record),
                ("costmap", convert.NumpyOccupancyGrid, settings.costmap_topic, convert.costmap_record),
                ("plan", convert.Path, settings.plan_topic, convert.plan_record)):
            rospy.Subscriber(topic, cls, self._callback(key, to_record), queue_size=20, tcp_nodelay=True)
        self.pub_metrics = rospy.Publisher(settings.metrics_topic, DiagnosticArray, queue_size=50)
        self.pub_adaptation = rospy.Publisher(settings.adaptation_topic, String, queue_size=50)

    # --- inputs (rospy threads) ---------------------------------------------------------------------

    def _callback(self, key: str, to_record: Callable[[Any], Any]) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            self.received[key] += 1
            try:
                self.records.put((key, to_record(msg), time.monotonic()))
            except (LiveError, AttributeError, TypeError, ValueError) as err:
                self.records.put((key, err, time.monotonic()))
        return callback

    # --- the main thread ----------------------------------------------------------------------------

    def process(self, timeout_s: float, *, final: bool = False) -> None:
        """Push the records due into the core in stamp order (waiting up to ``timeout_s`` for one to arrive).

        A malformed message is dropped and said at once; with ``final`` every held record is pushed.
        """
        try:
            item = self.records.get(timeout=timeout_s) if timeout_s > 0 else self.records.get_nowait()
        except queue.Empty:
            item = None
        while item is not None:
            key, record, arrived = item
            if isinstance(record, Exception):
                self._drop(key, record)
            else:
                self.reorder.add(arrived, record.stamp_ns, (key, record))
            try:
                item = self.records.get_nowait()
            except queue.Empty:
                item = None
        due = self.reorder.drain() if final else self.reorder.release(time.monotonic())
        for key, record in due:
            started = time.perf_counter()
            try:
                self._handle(self.core.push(record))
            except LiveError as err:  # a malformed message is dropped and said, the node goes on
                self._drop(key, err)
            if key == "scan":
                self.per_record_ms.append((time.perf_counter() - started) * 1e3)

    def tick(self) -> None:
        """Advance the core to the node's clock; finish or time out the set in flight."""
        import rospy

        now = rospy.get_rostime()
        now_ns = int(now.secs) * NS + int(now.nsecs)
        if now_ns > 0:
            self._handle(self.core.tick(now_ns))
        self._check_inflight()

    # --- reconfiguration ----------------------------------------------------------------------------

    def server_up(self, node: str) -> bool:
        """Return whether a dynamic_reconfigure server answers at ``node`` (its set_parameters service)."""
        import rosgraph

        try:
            rosgraph.Master("/ctxnav").lookupService(f"{node.rstrip('/')}/set_parameters")
        except (rosgraph.MasterException, OSError):
            return False
        return True

    def client(self, node: str, timeout_s: float) -> Any:
        """Return the dynamic_reconfigure client of ``node`` once it has the server's configuration.

        Raises:
            Ros1Error: no server, or no configuration and descriptions, within ``timeout_s``.
        """
        import rospy
        from dynamic_reconfigure.client import Client

        deadline = time.monotonic() + timeout_s
        client = self._clients.get(node)
        if client is None:
            try:
                client = Client(node, timeout=max(timeout_s, 0.01))
            except rospy.ROSException:
                raise Ros1Error(f"{node}: no dynamic_reconfigure server within {timeout_s:g} s") from None
            self._clients[node] = client
        # update_configuration waits without a bound for descriptions that never come: wait here, bounded
        for what, get in (("configuration", client.get_configuration),
                          ("parameter descriptions", client.get_parameter_descriptions),
                          ("group descriptions", client.get_group_descriptions)):
            if get(timeout=max(deadline - time.monotonic(), 0.01)) is None:
                raise Ros1Error(f"{node}: the dynamic_reconfigure server sent no {what} within {timeout_s:g} s")
        return client

    def apply(self, request: ReconfigurationRequest) -> tuple[str, str]:
        """Send one request step; return (applied | refused | timeout, the robot's reason)."""
        import rospy
        from dynamic_reconfigure import DynamicReconfigureCallbackException, DynamicReconfigureParameterException

        params = dict(request.parameters)
        if request.node in self._planner_nodes() and not self.server_up(request.node):
            # a planner move_base has not loaded (or has unloaded): its plugin reads these when it is loaded
            for name, value in params.items():
                rospy.set_param(f"{request.node.rstrip('/')}/{name}", value)
            return APPLIED, "on the parameter server (no dynamic_reconfigure server: planner not loaded)"
        try:
            client = self.client(request.node, self.settings.set_timeout_s)
            answer = client.update_configuration(params)
        except Ros1Error as err:
            return TIMEOUT, str(err)
        except (DynamicReconfigureCallbackException, DynamicReconfigureParameterException,
                rospy.ServiceException) as err:
            return REFUSED, str(err)
        wrong = [f"{k}={answer.get(k)!r} (asked {v!r})" for k, v in params.items() if not same_value(answer.get(k), v)]
        if wrong:
            return REFUSED, "the server kept " + ", ".join(wrong[:3]) + (" ..." if len(wrong) > 3 else "")
        return APPLIED, ""

    def _planner_nodes(self) -> set[str]:
        """Return the nodes of the map's planners (not those that only select one)."""
        mapping = self.core.reconfiguration_map
        if mapping is None:
            return set()
        return {mapping.resolve(c).parameters.node for c in mapping.configs}

    def _start(self, request: ReconfigurationRequest) -> _SetCall:
        """Return the call of one set in a worker thread (started once it is in flight)."""
        def work() -> None:
            try:
                call.outcome = self.apply(request)
            except Exception as err:  # anything the client raises is the robot's answer, reported as such
                call.outcome = (REFUSED, f"{type(err).__name__}: {err}")

        call = _SetCall(threading.Thread(target=work, name=f"ctxnav-set-{request.node}", daemon=True))
        return call

    def _check_inflight(self) -> None:
        inflight: InFlight | None = self.sets.inflight
        if inflight is None:
            return
        if inflight.handle.outcome is not None:
            self.sets.complete(inflight.request, *inflight.handle.outcome)
        else:  # the thread may still hang in the service call; its answer is ignored
            self.sets.time_out(self.settings.set_timeout_s + 0.5, self.settings.set_timeout_s)

    # --- start-up -----------------------------------------------------------------------------------

    def silence_reason(self, key: str) -> str:
        """Return why an input topic delivered nothing: no publisher, another message type, or no message."""
        import rosgraph

        topic = getattr(self.settings, f"{key}_topic")
        master = rosgraph.Master("/ctxnav")
        try:
            publishers = dict(master.getSystemState()[0])
            types = dict(master.getTopicTypes())
        except (rosgraph.MasterException, OSError):
            return "no answer from the master"
        if not publishers.get(topic):
            return "no publisher"
        if types.get(topic) not in (None, TYPES[key]):
            return f"published as {types[topic]}, expected {TYPES[key]}"
        return "a publisher but no message"

    def expect_servers(self, deadline: float) -> None:
        """Wait for the servers of the running planner and of every selection; raise naming the missing one."""
        mapping = self.core.reconfiguration_map
        assert mapping is not None
        running = mapping.resolve(self.core.running)
        nodes = [running.parameters.node, *sorted({r.select.node for r in map(mapping.resolve, mapping.configs)
                                                   if r.select is not None})]
        for node in dict.fromkeys(nodes):
            left = deadline - time.monotonic()
            try:
                self.client(node, max(left, 1.0))
            except Ros1Error as err:
                raise Ros1Error(f"{err} (is move_base running? see --map-file)") from None


def run_node(core: LiveCore, settings: NodeSettings, *, knowledge: KnowledgeBase | None = None,
             log: Callable[[str], None] = print, max_s: float | None = None) -> LiveNode:
    """Run the live node until SIGINT/SIGTERM (or ``max_s``); return it for its rows and outcomes.

    Raises:
        Ros1Error: no master, no message on a topic, or no dynamic_reconfigure server of a node the map
            sets, within ``settings.wait_s`` (the message names the master, topic or node).
    """
    connect_master(settings.wait_s)
    import rosgraph
    import rospy

    if settings.use_sim_time:
        # as `rosparam set /use_sim_time true` before the node starts: rospy reads it in init_node
        rosgraph.Master("/ctxnav").setParam("/use_sim_time", True)
    stop = {"now": False}

    def on_signal(signum: int, frame: Any) -> None:
        stop["now"] = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    warm_up(core)
    rospy.init_node(settings.node_name, disable_signals=True)
    live: LiveNode | None = None
    try:
        live = LiveNode(core, settings, knowledge=knowledge, log=log)
        deadline = time.monotonic() + settings.wait_s
        while time.monotonic() < deadline and not stop["now"] and not all(live.received.values()):
            time.sleep(0.05)
        silent = [k for k, n in live.received.items() if n == 0]
        if silent and not stop["now"]:
            raise Ros1Error(silent_topic_line(settings, silent[0], live.silence_reason(silent[0]),
                                              f"at ROS_MASTER_URI={master_uri()}", "rostopic list"))
        if core.supervisor is not None and not stop["now"]:
            live.expect_servers(max(deadline, time.monotonic() + 1.0))
        if stop["now"]:
            return live
        live.log(f"ctxnav ros1 node: running {core.running}; every input topic has delivered")
        end = None if max_s is None else time.monotonic() + max_s
        next_tick = time.monotonic()
        while not stop["now"] and (end is None or time.monotonic() < end):
            live.process(timeout_s=0.02)
            if time.monotonic() >= next_tick:
                next_tick += TICK_PERIOD_S
                live.tick()
        live.process(timeout_s=0.0, final=True)
        live._handle(core.flush())
        return live
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        rospy.signal_shutdown("ctxnav ros1 node stopped")

