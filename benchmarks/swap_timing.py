"""What bench_ros1 and bench_ros2 share: the simulated robot's mission in a thread, the request → swap timing loop.

The simulated robot runs store mission 1 at wall-clock pace (20 Hz control cycles) in a thread; a client
in the same process sends the parameters of another configuration, alternating between two, and a sample
is the time from the call to the swap of the local planner between two control cycles. The baseline is
the same call with the running configuration's parameters, from the call to the answer (accepted, no
swap). The measurements run in a child process, inside ``unshare -n`` when it can (loopback only).
"""

from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

GAP_S = 0.25  # between requests: several control cycles, so each request waits for a fresh one


def start_mission(robot: Any, config: str) -> tuple[threading.Thread, list[BaseException]]:
    """Start store mission 1 with ``robot`` as observer and supervisor; return once its first cycle has run."""
    from ctxnav.nav.configs import load_configurations
    from ctxnav.nav.mission import MissionRunner
    from ctxnav.world.scenario import load_scenario
    from ctxnav.world.store import write_store

    with tempfile.TemporaryDirectory() as tmp:
        scenario = load_scenario(write_store(Path(tmp), 1))
    runner = MissionRunner(scenario, load_configurations())
    errors: list[BaseException] = []

    def mission() -> None:
        try:
            runner.run(config, seed=0, observer=robot, supervisor=robot)
        except KeyboardInterrupt:
            pass
        except BaseException as err:  # reported by the main thread
            errors.append(err)

    thread = threading.Thread(target=mission, daemon=True)
    thread.start()
    return thread, errors


def wait_first_cycle(robot: Any, errors: list[BaseException]) -> None:
    """Return once the mission's first control cycle (the numba-compiled stack) has run."""
    while robot._wall0 is None and not errors:
        time.sleep(0.05)


def time_swaps(call: Callable[[str], tuple[float, float, bool]], parameters: Any, thread: threading.Thread,
               errors: list[BaseException], samples: int, start: str, other: str) -> dict[str, list[float]]:
    """Return request → applied (ms) and round trips (ms); ``call(config)`` sends its parameters.

    ``call`` returns (sent, answered) perf_counter seconds and whether the robot accepted the set.
    """
    switch_ms, round_trip_ms = [], []
    target = other
    for _ in range(samples):
        if errors or not thread.is_alive():
            break
        before = len(parameters.applied)
        sent, _, ok = call(target)
        deadline = time.perf_counter() + 2.0
        while len(parameters.applied) == before and time.perf_counter() < deadline:
            time.sleep(0.0005)
        if ok and len(parameters.applied) > before:
            switch_ms.append((parameters.applied[-1].applied_wall_s - sent) * 1e3)
            target = start if target == other else other
        time.sleep(GAP_S)
        sent, answered, ok = call(parameters.running)
        if ok:
            round_trip_ms.append((answered - sent) * 1e3)
        time.sleep(GAP_S)
    return {"switch_ms": switch_ms, "round_trip_ms": round_trip_ms}


def stop_mission(robot: Any, thread: threading.Thread, errors: list[BaseException]) -> None:
    """Stop the mission at its next cycle; raise what it raised."""
    robot.stop_requested = True
    thread.join(timeout=10.0)
    if errors:
        raise errors[0]


def run_child(name: str, code: str, *, env: dict[str, str] | None = None, timeout_s: float) -> tuple[dict, bool]:
    """Run ``code`` in a child (in ``unshare -n`` when it can); return its ``RESULT`` JSON and whether isolated."""
    isolated = shutil.which("unshare") is not None and shutil.which("ip") is not None and subprocess.run(
        ["unshare", "-n", "true"], capture_output=True).returncode == 0
    argv = (["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "bash", sys.executable, "-c", code]
            if isolated else [sys.executable, "-c", code])
    done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=timeout_s)
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"{name} child failed ({done.returncode}): {done.stderr[-2000:]}")
    return json.loads(lines[-1].removeprefix("RESULT ")), isolated


def swap_figure(benchmark: str, data: dict, *, baseline: str, isolated: bool, parameters: int) -> dict:
    """Return the request → applied figure: its median against the round trip's, p90 and max."""
    from harness import result

    switch, base = data["switch_ms"], data["round_trip_ms"]
    switch_med, base_med = statistics.median(switch), statistics.median(base)
    return result(benchmark, switch_med, "ms", baseline=baseline, baseline_value=round(base_med, 3),
                  ratio=round(switch_med / base_med, 2), target_ms=60.0, samples=len(switch),
                  p90_ms=round(sorted(switch)[int(0.9 * (len(switch) - 1))], 3), max_ms=round(max(switch), 3),
                  isolated=isolated, parameters=parameters, rate=1.0)
