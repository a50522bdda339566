"""A seen obstacle stays until a beam proves it gone: closed-loop runs with a lidar that goes blind.

A Boxer drives down a 2 m wide corridor towards a wall of boxes that closes it (spawned obstacles, so the
wall lives in the costmaps' obstacle layers only, never in the static map). Once the lidar has seen the
wall, every scan carries no return (all +inf, all NaN, or ``range_max`` 0). costmap_2d's obstacle layer
with ``inf_is_invalid: true`` (the paper's settings) neither marks nor clears with such beams, so the
wall stays lethal, the planners keep the robot off it and the mission ends without contact. The control
case, ``inf_is_invalid: false`` (+inf beams clear up to ``range_max``), erases the wall and drives into it:
that is what makes the other cases meaningful.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ctxnav.nav.configs import load_configurations
from ctxnav.nav.costmap import LETHAL
from ctxnav.nav.mission import MissionResult, MissionRunner
from ctxnav.nav.settings import load_nav_settings
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.sim.simulator import Observation, Simulator
from ctxnav.sim.wrappers import ObservationWrapper, ScanFault
from ctxnav.world.geometry import Pose
from ctxnav.world.scenario import Obstacle, load_scenario
from tests.helpers import box_room, write_room_scenario

WALL_X = 5.5          # centre of the boxes; their face towards the robot is at 5.3
WALL_FACE_X = WALL_X - 0.2
# six 0.4 m boxes from y 0.05 to 1.95: the corridor (walls at y 0 and 2) is closed
WALL = [Obstacle("box", WALL_X, 0.25 + 0.3 * k, 0.4) for k in range(6)]
FAULT_AFTER_S = 3.0   # the lidar has seen the wall by 2.5 s (it lies within obstacle_range 2.5 m)
FACE_Y = (0.3, 1.7)   # the part of the face in front of the robot's lane
FACE_ROWS = 140       # its 1 cm rows in the paper's local costmap
SCENARIO = """version: 1
name: blind_corridor
map: map.yaml
start: [1.0, 1.0, 0.0]
goal: [7.0, 1.0, 0.0]
goal_tolerance: 0.3
timeout_s: 20
obstacles: []
"""


class FixedObstacles(ObservationWrapper):
    """Place ``WALL`` at every reset instead of spawning obstacles."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Reset with the wall as the episode's obstacles."""
        return super().reset(seed=seed, options={**(options or {}), "obstacles": WALL})


class FaceProbe:
    """Record, every cycle, the local costmap's costs around the wall's face and whether the scan had a return."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, np.ndarray | None, bool]] = []

    def observe(self, t: float, state: RobotState, scan: Scan, plan: Any, local_costmap: Any, *,
                contact: bool = False) -> dict[str, float]:
        """Log this cycle; no metric columns."""
        # 3 cells either side of the face (a return on it lands on either side by rounding), the lane's rows
        # looked up at a cell centre: a cell boundary may round either way as the window rolls
        c0, r0 = local_costmap.world_to_cell(WALL_FACE_X - 0.025, FACE_Y[0] + 0.005)
        if not (local_costmap.in_bounds(c0, r0) and local_costmap.in_bounds(c0 + 6, r0 + FACE_ROWS - 1)):
            costs = None  # the face is outside the rolling window (the robot is still far)
        else:
            costs = np.array(local_costmap.costs[r0:r0 + FACE_ROWS, c0:c0 + 7])
        r = scan.ranges
        has_return = bool(np.any(np.isfinite(r) & (r >= scan.range_min_m) & (r < scan.range_max_m)))
        self.rows.append((t, costs, has_return))
        return {}


def lane_closed(costs: np.ndarray) -> bool:
    """Return whether every 5 cm of the face (5 rows of 1 cm cells) holds a lethal cell."""
    return bool(np.all((costs == LETHAL).reshape(-1, 5, costs.shape[1]).any(axis=(1, 2))))


def blind_mission(tmp_path: Path, config: str, mode: str, *, inf_is_invalid: bool = True
                  ) -> tuple[MissionRunner, MissionResult, FaceProbe]:
    """Run the corridor mission with the scan fault from FAULT_AFTER_S; return runner, result and probe."""
    scenario = load_scenario(write_room_scenario(tmp_path, SCENARIO, box_room(8.0, 2.0)))
    settings = load_nav_settings()  # the paper's settings: inf_is_invalid true in both costmaps
    # the probe reads every update of the local costmap, not the 10 Hz publications a subscriber sees
    settings = settings.model_copy(update={"local_costmap_publish_period_s": 0.0})
    if not inf_is_invalid:
        settings = settings.model_copy(update={
            "local_costmap": settings.local_costmap.model_copy(update={"inf_is_invalid": False}),
            "global_costmap": settings.global_costmap.model_copy(update={"inf_is_invalid": False})})
    runner = MissionRunner(scenario, load_configurations(), settings=settings,
                           sim_wrapper=lambda sim: ScanFault(FixedObstacles(sim), after_s=FAULT_AFTER_S, mode=mode))
    probe = FaceProbe()
    return runner, runner.run(config, seed=0, observer=probe), probe


def front_x(runner: MissionRunner, result: MissionResult) -> float:
    """Return the largest x the footprint's front reached (the robot drives along +x)."""
    return max(row["x"] for row in result.rows) + runner.robot.polygon.max_x


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["inf", "range_max_zero", "nan"])
@pytest.mark.parametrize("config", ["dwa_v1_a0_b0", "teb_v1_a0_b0"])
def test_blind_lidar_keeps_the_seen_wall_and_the_robot_off_it(tmp_path: Path, config: str, mode: str) -> None:
    runner, result, probe = blind_mission(tmp_path, config, mode)
    before = [costs for t, costs, _ in probe.rows if t < FAULT_AFTER_S - 1e-9]
    after = [(costs, seen) for t, costs, seen in probe.rows if t >= FAULT_AFTER_S - 1e-9]
    # the wall had been seen across the whole lane before the lidar went blind ...
    assert lane_closed(before[-1])
    seen_lethal = before[-1] == LETHAL
    # ... and from then on no scan has a single valid return (the wrapper really blinded the lidar)
    assert len(after) > 200 and not any(seen for _, seen in after)
    # every face cell seen lethal stays lethal to the end: no beam proved it free
    assert all(np.all(costs[seen_lethal] == LETHAL) for costs, _ in after)
    assert result.contacts == []
    assert result.outcome != "reached"
    assert front_x(runner, result) < WALL_FACE_X
    # the robot drove towards the wall before stopping (not stopped at the start)
    assert max(row["x"] for row in result.rows) > 2.5


@pytest.mark.slow
def test_control_inf_beams_that_clear_erase_the_wall_and_the_robot_hits_it(tmp_path: Path) -> None:
    # inf_is_invalid false: each +inf beam clears up to range_max (laserScanValidInfCallback), the wall included
    runner, result, probe = blind_mission(tmp_path, "dwa_v1_a0_b0", "inf", inf_is_invalid=False)
    before = [costs for t, costs, _ in probe.rows if t < FAULT_AFTER_S - 1e-9]
    assert lane_closed(before[-1])  # seen, as in the blind cases
    assert np.all(probe.rows[-1][1] < LETHAL)
    assert result.contacts
    assert front_x(runner, result) >= WALL_FACE_X - 0.05


class _Recorder:
    """A stand-in simulator that returns a fixed scan at t = 0 and t = 1 s."""

    def __init__(self) -> None:
        self.config = "forwarded"
        self.t = 0.0
        self.scan = Scan(np.array([1.0, np.inf, 2.0]), -0.1, 0.1, 0.05, 10.0)

    def _obs(self) -> Observation:
        return Observation(self.t, RobotState(Pose(0.0, 0.0, 0.0)), self.scan, False)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Start at t = 0."""
        self.t = 0.0
        return self._obs(), {"obstacles": []}

    def step(self, cmd: Twist) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Advance one second."""
        self.t += 1.0
        return self._obs(), 0.5, False, False, {}


@pytest.mark.parametrize(("mode", "ranges", "range_max"), [("inf", [np.inf] * 3, 10.0),
                                                           ("nan", [np.nan] * 3, 10.0),
                                                           ("range_max_zero", [1.0, np.inf, 2.0], 0.0)])
def test_scan_fault_rewrites_only_the_scan_and_only_from_after_s(mode: str, ranges: list[float],
                                                                 range_max: float) -> None:
    inner = _Recorder()
    sim = ScanFault(inner, after_s=0.5, mode=mode)  # type: ignore[arg-type]
    first, info = sim.reset(seed=0)
    assert info == {"obstacles": []}
    np.testing.assert_array_equal(first.scan.ranges, [1.0, np.inf, 2.0])  # before after_s: untouched
    assert first.scan.range_max_m == 10.0
    obs, reward, terminated, truncated, _ = sim.step(Twist())
    np.testing.assert_array_equal(obs.scan.ranges, ranges)
    assert obs.scan.range_max_m == range_max
    assert (obs.t, reward, terminated, truncated, obs.contact) == (1.0, 0.5, False, False, False)
    assert obs.scan.angle_increment_rad == 0.1 and obs.scan.range_min_m == 0.05
    np.testing.assert_array_equal(inner.scan.ranges, [1.0, np.inf, 2.0])  # the simulator's scan is not mutated
    assert sim.config == "forwarded" and sim.unwrapped is inner  # attributes reach the wrapped simulator


def test_scan_fault_rejects_an_unknown_mode() -> None:
    with pytest.raises(ValueError, match="mode must be one of"):
        ScanFault(_Recorder(), mode="zero")  # type: ignore[arg-type]


def test_mission_runner_wraps_its_simulator(tmp_path: Path) -> None:
    scenario = load_scenario(write_room_scenario(tmp_path, SCENARIO, box_room(8.0, 2.0)))
    runner = MissionRunner(scenario, load_configurations(), sim_wrapper=lambda sim: ScanFault(sim, mode="nan"))
    assert isinstance(runner.sim, ScanFault) and isinstance(runner.sim.unwrapped, Simulator)
    assert runner.sim.config.robot == runner.robot
