"""ROS 1: one scan through the live node, and a reconfiguration request to the switch applied in ``ctxnav ros1 sim``.

``ros1_scan_ms``: a scan, its odometry and a 500 × 500 local costmap at 0.01 m as ROS 1 wire bytes,
deserialised with the node's genpy classes, converted to records and pushed through the live core running
mros_qm over the 16 configurations (``bench_live``'s inputs and loop, a costmap with every scan: an upper
bound); against ``ObserverSuite.observe`` alone on the same inputs, the two timed alternately.

``ros1_reconfigure_ms``: the simulated robot runs store mission 1 with dwa_v1_a0_b0 at wall-clock pace
(20 Hz control cycles) in a thread; a dynamic_reconfigure client in the same process sends
``/move_base/DWAPlannerROS`` the 13 parameters of another dwa configuration, alternating between two, and
the figure is the time from the call to the swap of the local planner between two control cycles
(``swap_timing``, shared with bench_ros2). The baseline is the same call with the running configuration's
parameters, from the call to the answer (accepted, no swap). A rosmaster on a random loopback port serves
both; everything runs inside ``unshare -n`` when it can (loopback only).
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import scan_timing
from swap_timing import run_child, start_mission, stop_mission, swap_figure, time_swaps, wait_first_cycle

START, OTHER = "dwa_v1_a0_b0", "dwa_v2_a1_b0"
NODE = "/move_base/DWAPlannerROS"


def wire_format() -> scan_timing.WireFormat:
    """Return the ROS 1 wire format of ``scan_timing``: genpy messages and their bytes."""
    from ctxnav.ros1 import convert as c

    return scan_timing.WireFormat(
        c, lambda cells: c.NumpyOccupancyGrid(header=c.Header(), data=cells), c.serialize,
        (lambda b: c.NumpyLaserScan().deserialize(b), lambda b: c.Odometry().deserialize(b),
         lambda b: c.NumpyOccupancyGrid().deserialize(b)))


def measure_scan(repeats: int) -> dict[str, float]:
    """Return the medians (s) of one scan through deserialisation + conversion + core, and of the observers."""
    return scan_timing.measure_scan(wire_format(), repeats)


def measure_reconfigure(samples: int) -> dict[str, list[float]]:
    """Run a rosmaster, the sim and a client in this process; return request → applied and round trips (ms)."""
    port = random.randint(20000, 60000)
    os.environ.update({"ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1"})
    tmp = tempfile.mkdtemp(prefix="bench_ros1_")
    os.environ.setdefault("ROS_HOME", tmp)
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        return _reconfigure(samples)
    finally:
        master.terminate()
        master.wait(timeout=10)
        shutil.rmtree(tmp, ignore_errors=True)


def _reconfigure(samples: int) -> dict[str, list[float]]:
    from ctxnav.live import load_reconfiguration_map
    from ctxnav.observe import ObserverSuite
    from ctxnav.ros1.node import connect_master
    from ctxnav.ros1.sim import MoveBaseParameters, SimRobot

    connect_master(30.0)
    import rospy
    from dynamic_reconfigure.client import Client

    rospy.init_node("ctxnav_bench", disable_signals=True)
    mapping = load_reconfiguration_map("move_base")
    parameters = MoveBaseParameters(mapping, START)
    robot = SimRobot(parameters, ObserverSuite(), log=lambda line: None)
    thread, errors = start_mission(robot, START)
    client = Client(NODE, timeout=30.0)
    for get in (client.get_configuration, client.get_parameter_descriptions, client.get_group_descriptions):
        if get(timeout=30.0) is None:
            raise RuntimeError(f"{NODE}: no configuration within 30 s")
    wait_first_cycle(robot, errors)

    def call(config: str) -> tuple[float, float, bool]:
        params = dict(mapping.resolve(config).parameters.parameters)
        sent = time.perf_counter()
        client.update_configuration(params)
        return sent, time.perf_counter(), True

    times = time_swaps(call, parameters, thread, errors, samples, START, OTHER)
    stop_mission(robot, thread, errors)
    rospy.signal_shutdown("bench done")
    return times


def run(quick: bool = False) -> list[dict]:
    """Measure a scan through the ROS 1 node, and request → applied in the sim against a bare round trip."""
    from ctxnav.ros1 import require_rospy

    require_rospy()  # in this process only to say what is missing; the measurements run in a child
    samples, repeats = (10, 300) if quick else (30, 3000)
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_ros1; "
            f"print('RESULT ' + json.dumps({{**bench_ros1.measure_scan({repeats}), "
            f"**bench_ros1.measure_reconfigure({samples})}}))")
    data, isolated = run_child("bench_ros1", code, timeout_s=900)
    return [scan_timing.scan_figure("ros1_scan_ms", data),
            swap_figure("ros1_reconfigure_ms", data, baseline="update_configuration round trip", isolated=isolated,
                        parameters=13)]
