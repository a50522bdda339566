"""ROS 2: a reconfiguration request to the switch applied in ``ctxnav ros2 sim``, against a bare parameter round trip.

The simulated robot runs store mission 1 with dwa_v1_a0_b0 at wall-clock pace (20 Hz control cycles) in a
thread; a client node in the same process sends ``/controller_server/set_parameters_atomically`` with the
16 Nav2 parameters of another dwa configuration, alternating between two, and the figure is the time from
the call to the swap of the local planner between two control cycles (one control cycle plus the call at
most). The baseline is the same call with the running configuration's parameters, from the call to the
response (accepted, no swap). Everything runs inside ``unshare -n`` when it can (loopback only, a random
ROS_DOMAIN_ID), so Fast DDS sends nothing off the machine.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

START, OTHER = "dwa_v1_a0_b0", "dwa_v2_a1_b0"
GAP_S = 0.25  # between requests: several control cycles, so each request waits for a fresh one


def measure(samples: int) -> dict[str, object]:
    """Run the sim and the client in this process; return the medians (ms) and the samples."""
    import rclpy
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.executors import SingleThreadedExecutor

    from ctxnav.live import load_reconfiguration_map
    from ctxnav.nav.configs import load_configurations
    from ctxnav.nav.mission import MissionRunner
    from ctxnav.observe import ObserverSuite
    from ctxnav.ros2.convert import parameter_msg
    from ctxnav.ros2.sim import ControllerParameters, SimRobot, SimRobotSettings
    from ctxnav.world.scenario import load_scenario
    from ctxnav.world.store import write_store

    rclpy.init()
    mapping = load_reconfiguration_map("nav2")
    controller = ControllerParameters(mapping, START)
    robot = SimRobot(controller, ObserverSuite(), SimRobotSettings(rate=1.0))
    with tempfile.TemporaryDirectory() as tmp:
        scenario = load_scenario(write_store(Path(tmp), 1))
    runner = MissionRunner(scenario, load_configurations())
    errors: list[BaseException] = []

    def mission() -> None:
        try:
            runner.run(START, seed=0, observer=robot, supervisor=robot)
        except KeyboardInterrupt:
            pass
        except BaseException as err:  # reported by the main thread
            errors.append(err)

    thread = threading.Thread(target=mission, daemon=True)
    thread.start()
    client_node = rclpy.create_node("ctxnav_bench_client")
    client = client_node.create_client(SetParametersAtomically, "/controller_server/set_parameters_atomically")
    executor = SingleThreadedExecutor()
    executor.add_node(client_node)
    if not client.wait_for_service(timeout_sec=30.0):
        raise RuntimeError("controller_server did not come up within 30 s")
    while robot._wall0 is None and not errors:  # the first control cycle (numba-compiled stack) has run
        time.sleep(0.05)

    def call(config: str) -> tuple[float, float, bool]:
        params = [parameter_msg(k, v) for k, v in mapping.resolve(config).parameters.parameters.items()]
        sent = time.perf_counter()
        future = client.call_async(SetParametersAtomically.Request(parameters=params))
        executor.spin_until_future_complete(future, timeout_sec=5.0)
        answered = time.perf_counter()
        ok = future.done() and future.result() is not None and future.result().result.successful
        return sent, answered, bool(ok)

    switch_ms, round_trip_ms = [], []
    target = OTHER
    for _ in range(samples):
        if errors or not thread.is_alive():
            break
        before = len(controller.applied)
        sent, _, ok = call(target)
        deadline = time.perf_counter() + 2.0
        while len(controller.applied) == before and time.perf_counter() < deadline:
            time.sleep(0.0005)
        if ok and len(controller.applied) > before:
            switch_ms.append((controller.applied[-1].applied_wall_s - sent) * 1e3)
            target = START if target == OTHER else OTHER
        time.sleep(GAP_S)
        sent, answered, ok = call(controller.running)
        if ok:
            round_trip_ms.append((answered - sent) * 1e3)
        time.sleep(GAP_S)
    robot.stop_requested = True
    thread.join(timeout=10.0)
    if errors:
        raise errors[0]
    executor.shutdown(timeout_sec=0.5)
    client_node.destroy_node()
    robot.destroy()
    rclpy.shutdown()
    return {"switch_ms": switch_ms, "round_trip_ms": round_trip_ms}


def run(quick: bool = False) -> list[dict]:
    """Measure request → applied in the sim against a bare set_parameters_atomically round trip."""
    from ctxnav.ros2 import require_rclpy

    from harness import result

    require_rclpy()
    samples = 10 if quick else 30
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_ros2; "
            f"print('RESULT ' + json.dumps(bench_ros2.measure({samples})))")
    env = {**os.environ, "ROS_DOMAIN_ID": str(random.randint(1, 200))}
    isolated = shutil.which("unshare") is not None and shutil.which("ip") is not None and subprocess.run(
        ["unshare", "-n", "true"], capture_output=True).returncode == 0
    argv = (["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "bash", sys.executable, "-c", code]
            if isolated else [sys.executable, "-c", code])
    done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600)
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"bench_ros2 child failed ({done.returncode}): {done.stderr[-2000:]}")
    data = json.loads(lines[-1].removeprefix("RESULT "))
    switch, base = data["switch_ms"], data["round_trip_ms"]
    switch_med, base_med = statistics.median(switch), statistics.median(base)
    return [result("ros2_reconfigure_ms", switch_med, "ms", baseline="set_parameters_atomically round trip",
                   baseline_value=round(base_med, 3), ratio=round(switch_med / base_med, 2), target_ms=60.0,
                   samples=len(switch), p90_ms=round(sorted(switch)[int(0.9 * (len(switch) - 1))], 3),
                   max_ms=round(max(switch), 3), isolated=isolated, parameters=16, rate=1.0)]
