"""ROS 2: one scan through the live node, and a reconfiguration request to the switch applied in ``ctxnav ros2 sim``.

``ros2_scan_ms``: a scan, its odometry and a 500 × 500 local costmap at 0.01 m as CDR bytes
(``rclpy.serialization``), deserialised into rosidl's message classes, converted to records and pushed
through the live core running mros_qm over the 16 configurations (``scan_timing``, shared with bench_ros1);
against ``ObserverSuite.observe`` alone on the same inputs, the two timed alternately.

``ros2_reconfigure_ms``: a reconfiguration request to the switch applied, against a bare parameter round trip.
The simulated robot runs store mission 1 with dwa_v1_a0_b0 at wall-clock pace (20 Hz control cycles) in a
thread (``swap_timing``, shared with bench_ros1); a client node in the same process sends
``/controller_server/set_parameters_atomically`` with the 16 Nav2 parameters of another dwa configuration,
alternating between two, and the figure is the time from the call to the swap of the local planner between
two control cycles (one control cycle plus the call at most). The baseline is the same call with the
running configuration's parameters, from the call to the response (accepted, no swap). Everything runs
inside ``unshare -n`` when it can (loopback only, a random ROS_DOMAIN_ID), so Fast DDS sends nothing off
the machine.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import scan_timing
from swap_timing import run_child, start_mission, stop_mission, swap_figure, time_swaps, wait_first_cycle

START, OTHER = "dwa_v1_a0_b0", "dwa_v2_a1_b0"


def wire_format() -> scan_timing.WireFormat:
    """Return the ROS 2 wire format of ``scan_timing``: rosidl messages and their CDR bytes."""
    import array

    from rclpy.serialization import deserialize_message, serialize_message

    from ctxnav.ros2 import convert as c

    return scan_timing.WireFormat(
        c, lambda cells: c.OccupancyGrid(data=array.array("b", cells.tobytes())), serialize_message,
        (lambda b: deserialize_message(b, c.LaserScan), lambda b: deserialize_message(b, c.Odometry),
         lambda b: deserialize_message(b, c.OccupancyGrid)))


def measure_scan(repeats: int) -> dict[str, float]:
    """Return the medians (s) of one scan through deserialisation + conversion + core, and of the observers."""
    return scan_timing.measure_scan(wire_format(), repeats)


def measure(samples: int) -> dict[str, object]:
    """Run the sim and the client in this process; return request → applied and round trips (ms)."""
    import time

    import rclpy
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.executors import SingleThreadedExecutor

    from ctxnav.live import load_reconfiguration_map
    from ctxnav.observe import ObserverSuite
    from ctxnav.ros2.convert import parameter_msg
    from ctxnav.ros2.sim import ControllerParameters, SimRobot, SimRobotSettings

    rclpy.init()
    mapping = load_reconfiguration_map("nav2")
    controller = ControllerParameters(mapping, START)
    robot = SimRobot(controller, ObserverSuite(), SimRobotSettings(rate=1.0))
    thread, errors = start_mission(robot, START)
    client_node = rclpy.create_node("ctxnav_bench_client")
    client = client_node.create_client(SetParametersAtomically, "/controller_server/set_parameters_atomically")
    executor = SingleThreadedExecutor()
    executor.add_node(client_node)
    if not client.wait_for_service(timeout_sec=30.0):
        raise RuntimeError("controller_server did not come up within 30 s")
    wait_first_cycle(robot, errors)

    def call(config: str) -> tuple[float, float, bool]:
        params = [parameter_msg(k, v) for k, v in mapping.resolve(config).parameters.parameters.items()]
        sent = time.perf_counter()
        future = client.call_async(SetParametersAtomically.Request(parameters=params))
        executor.spin_until_future_complete(future, timeout_sec=5.0)
        answered = time.perf_counter()
        ok = future.done() and future.result() is not None and future.result().result.successful
        return sent, answered, bool(ok)

    times = time_swaps(call, controller, thread, errors, samples, START, OTHER)
    stop_mission(robot, thread, errors)
    executor.shutdown(timeout_sec=0.5)
    client_node.destroy_node()
    robot.destroy()
    rclpy.shutdown()
    return times


def run(quick: bool = False) -> list[dict]:
    """Measure a scan through the ROS 2 node, and request → applied in the sim against a bare round trip."""
    from ctxnav.ros2 import require_rclpy

    require_rclpy()
    samples, repeats = (10, 300) if quick else (30, 3000)
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_ros2; "
            f"print('RESULT ' + json.dumps({{**bench_ros2.measure_scan({repeats}), **bench_ros2.measure({samples})}}))")
    env = {**os.environ, "ROS_DOMAIN_ID": str(random.randint(1, 200))}
    data, isolated = run_child("bench_ros2", code, env=env, timeout_s=900)
    return [scan_timing.scan_figure("ros2_scan_ms", data),
            swap_figure("ros2_reconfigure_ms", data, baseline="set_parameters_atomically round trip",
                        isolated=isolated, parameters=16)]
