"""The mission runner: outcomes, recovery, hot swaps between two cycles, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxnav.nav.configs import load_configurations
from ctxnav.nav.mission import MissionRunner, MissionSettings, SwitchRequest
from ctxnav.nav.move_base import MoveBaseParams
from ctxnav.nav.planner import PlannerStatus, VelocityCommand
from ctxnav.sim.robot import Twist
from ctxnav.world.scenario import Scenario, ScenarioFile, SpawnArea
from tests.helpers import box_room, record_local_costmaps

CONFIGS = load_configurations()


def room(goal=(5.0, 2.0, 0.0), timeout_s=30.0) -> Scenario:
    spec = ScenarioFile(version=1, name="room", map="m.yaml", start=(1.0, 2.0, 0.0), goal=goal,
                        goal_tolerance=0.5, timeout_s=timeout_s)
    return Scenario(spec=spec, grid_map=box_room(6.0, 4.0))


class ScriptedPlanner:
    """A stand-in local planner that returns a fixed command and status."""

    name = "scripted"

    def __init__(self, twist: Twist, status: PlannerStatus = PlannerStatus.OK) -> None:
        self.twist, self.status, self.calls = twist, status, 0

    def set_plan(self, plan) -> None:
        pass

    def reset(self) -> None:
        pass

    def compute_velocity(self, state, plan, local_costmap) -> VelocityCommand:
        self.calls += 1
        return VelocityCommand(self.twist, self.status)


def runner_with(planner, scenario=None, settings=None) -> MissionRunner:
    runner = MissionRunner(scenario or room(), CONFIGS, settings=settings)
    runner._planners["dwa_v1_a0_b0"] = planner
    return runner


def test_dwa_reaches_the_goal_in_a_room():
    result = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=0)
    assert result.outcome == "reached" and not result.contact
    assert result.rows[-1]["x"] > 4.4
    assert 4.0 < result.time_s < 15.0
    assert result.configs_used == ["dwa_v1_a0_b0"]


def test_driving_into_a_wall_is_a_contact_and_the_mission_goes_on():
    result = runner_with(ScriptedPlanner(Twist(0.0, 0.0)), room()).run("dwa_v1_a0_b0", seed=0)
    assert result.outcome == "timeout" and not result.contacts  # standing still until the timeout
    wall = ScriptedPlanner(Twist(1.0, 0.0))
    result = runner_with(wall, room(goal=(5.0, 3.5, 0.0))).run("dwa_v1_a0_b0", seed=0)
    # pressed against the wall until the timeout: contact events from the first touch on, their time summed
    assert result.outcome == "timeout" and result.contact
    first = next(r["t"] for r in result.rows if r["contact"])
    assert result.contacts[0].t == pytest.approx(first)
    in_contact = sum(1 for r in result.rows[1:] if r["contact"])
    assert result.contact_time_s == pytest.approx(0.05 * in_contact)
    assert sum(e.duration_s for e in result.contacts) == pytest.approx(result.contact_time_s, abs=1e-6)
    strict = runner_with(ScriptedPlanner(Twist(1.0, 0.0)), room(goal=(5.0, 3.5, 0.0)),
                         settings=MissionSettings(stop_on_contact=True)).run("dwa_v1_a0_b0", seed=0)
    assert strict.outcome == "contact" and strict.time_s == pytest.approx(first)


def test_no_valid_command_runs_the_recoveries_then_aborts():
    stuck = ScriptedPlanner(Twist(), PlannerStatus.NO_VALID_COMMAND)
    result = runner_with(stuck).run("dwa_v1_a0_b0", seed=0)
    assert result.outcome == "aborted"
    assert [b for _, b in result.recoveries] == ["conservative_reset", "rotate_recovery", "aggressive_reset",
                                                 "rotate_recovery"]
    # the first behaviour starts once the 15 s controller patience has passed (CLEARING at 15.05 s)
    assert result.recoveries[0][0] == pytest.approx(15.1, abs=1e-6)


def test_standing_still_with_valid_commands_trips_the_oscillation_watchdog():
    idle = ScriptedPlanner(Twist(0.0, 0.0))
    settings = MissionSettings(move_base=MoveBaseParams(oscillation_timeout_s=3.0))
    result = runner_with(idle, settings=settings).run("dwa_v1_a0_b0", seed=0)
    assert result.outcome == "aborted"
    assert result.recoveries[0][0] == pytest.approx(3.1, abs=1e-6)


class SwitchAt:
    """A supervisor that asks for one swap at a given time."""

    def __init__(self, t_switch: float, to: str, delay_s: float = 0.0) -> None:
        self.t_switch, self.to, self.delay_s, self.seen = t_switch, to, delay_s, []

    def on_cycle(self, t, metrics, current):
        self.seen.append((t, current))
        if t >= self.t_switch and current != self.to:
            return SwitchRequest(self.to, "test", {"why": "scheduled"}, delay_s=self.delay_s)
        return None


def test_hot_swap_between_two_cycles_loses_no_command():
    sup = SwitchAt(1.0, "dwa_v2_a1_b0")
    result = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=0, supervisor=sup)
    assert result.outcome == "reached"
    [swap] = result.adaptations
    assert (swap.from_config, swap.to_config, swap.reason) == ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "test")
    assert swap.t == pytest.approx(1.0, abs=1e-6) and swap.details == {"why": "scheduled"}
    configs = [r["config"] for r in result.rows]
    k = next(i for i, r in enumerate(result.rows) if r["config"] == "dwa_v2_a1_b0")
    assert result.rows[k]["t"] == pytest.approx(1.05)
    assert set(configs[:k]) == {"dwa_v1_a0_b0"} and set(configs[k:]) == {"dwa_v2_a1_b0"}
    # the cycle of the swap was driven by the new planner: speed never drops to zero around it
    speeds = [r["v"] for r in result.rows[k - 5:k + 5]]
    assert min(speeds) > 0.1
    assert result.configs_used == ["dwa_v1_a0_b0", "dwa_v2_a1_b0"]
    assert all(c == "dwa_v2_a1_b0" for t, c in sup.seen if t > 1.01)


def test_reconfiguration_delay_holds_the_robot():
    sup = SwitchAt(1.0, "dwa_v2_a1_b0", delay_s=2.0)
    result = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=0, supervisor=sup)
    assert result.outcome == "reached"
    during = [r for r in result.rows if 2.2 <= r["t"] <= 3.0]
    assert max(r["v"] for r in during) < 1e-9
    fast = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=0, supervisor=SwitchAt(1.0, "dwa_v2_a1_b0"))
    assert result.time_s > fast.time_s + 1.5


def test_same_seed_same_rows():
    a = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=3)
    b = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=3)
    assert a.rows == b.rows and a.outcome == b.outcome
    assert all(math.isfinite(r["x"]) for r in a.rows)
    assert np.all(np.diff([r["t"] for r in a.rows]) > 0)


def test_a_reused_runner_repeats_a_fresh_runners_mission():
    # the costmaps are copied from per-runner templates: a mission must not see what an earlier one sensed
    spec = room().spec.model_copy(update={"obstacles": [
        SpawnArea(area=(2.0, 1.0, 4.0, 3.0), count=2, shapes=["cylinder"], size=(0.3, 0.4), min_separation=1.2)]})
    scenario = Scenario(spec=spec, grid_map=box_room(6.0, 4.0))
    fresh = MissionRunner(scenario, CONFIGS).run("dwa_v1_a0_b0", seed=5)
    reused = MissionRunner(scenario, CONFIGS)
    reused.run("dwa_v2_a1_b0", seed=2)
    again = reused.run("dwa_v1_a0_b0", seed=5)
    assert again.rows == fresh.rows and again.replans == fresh.replans and again.outcome == fresh.outcome


def test_the_robot_description_shapes_the_costmaps():
    from ctxnav.world.robot import resolve_robot

    compact = resolve_robot("compact")
    local, global_ = MissionRunner(room(), CONFIGS, robot=compact)._costmaps()
    padded = compact.polygon.padded(0.01)
    assert local.footprint == padded and global_.footprint == padded
    boxer_local, _ = MissionRunner(room(), CONFIGS)._costmaps()
    assert boxer_local.footprint.inscribed_radius_m == pytest.approx(0.23)


class CostmapSpy:
    """An observer recording, per cycle, the publication it saw, which move_base ran and whether a plan existed.

    It also watches the runner's move_base processes (each relaunch builds fresh costmaps) and notes whether
    the publication equals the running move_base's live local costmap at that moment.
    """

    def __init__(self, runner: MissionRunner) -> None:
        self.seen: dict[float, tuple[object, int, bool, bool]] = {}
        self.made = record_local_costmaps(runner)

    def observe(self, t, state, scan, plan, local_costmap, *, contact=False):
        live = self.made[-1].costmap.costs
        self.seen[round(t, 2)] = (local_costmap, len(self.made), np.array_equal(local_costmap.costs, live),
                                  plan is not None)
        return {}


class RelaunchAt(SwitchAt):
    """A supervisor asking once for a relaunch with the new configuration."""

    def on_cycle(self, t, metrics, current):
        request = super().on_cycle(t, metrics, current)
        return None if request is None else SwitchRequest(request.to_config, "test", delay_s=self.delay_s,
                                                          executor="relaunch")


def test_relaunch_holds_the_robot_and_restarts_move_base_afresh():
    runner = MissionRunner(room(), CONFIGS)
    spy = CostmapSpy(runner)
    result = runner.run("dwa_v1_a0_b0", seed=0, supervisor=RelaunchAt(1.0, "dwa_v2_a1_b0", delay_s=2.0), observer=spy)
    assert result.outcome == "reached"
    [swap] = result.adaptations
    assert swap.executor == "relaunch" and swap.execution_s == 2.0
    assert swap.to_dict()["execution_s"] == 2.0
    # zero commands from the switch at 1.0 s to 3.0 s: stopped once the base has braked (its acceleration limit)
    held = [r for r in result.rows if 2.0 <= r["t"] < 3.0 - 1e-9]
    assert held and max(abs(r["v"]) for r in held) < 1e-9 and max(abs(r["w"]) for r in held) < 1e-9
    seen = spy.seen
    # the switch's cycle published its update; while move_base is down nothing is updated nor published
    last = seen[1.0][0]
    assert last.stamp_s == pytest.approx(1.0) and seen[1.0][2]
    assert all(seen[round(1.05 + 0.05 * k, 2)][0] is last for k in range(39))
    # back, the new move_base's fresh costmap publishes on its first update
    back = seen[3.0]
    assert back[1] == 2 and spy.made[1] is not spy.made[0]
    assert back[0] is not last and back[0].stamp_s == pytest.approx(3.0) and back[2]
    # the relaunched move_base has no plan in its first cycle and plans at once
    assert not back[3] and seen[3.05][3]
    assert next(r["nav_state"] for r in result.rows if r["t"] == pytest.approx(3.0)) == "planning"
    fast = MissionRunner(room(), CONFIGS).run("dwa_v1_a0_b0", seed=0, supervisor=SwitchAt(1.0, "dwa_v2_a1_b0"))
    assert result.time_s > fast.time_s + 1.5


def test_an_instant_relaunch_restarts_in_the_same_cycle_and_a_hot_swap_keeps_the_costmap():
    runner = MissionRunner(room(), CONFIGS)
    spy = CostmapSpy(runner)
    runner.run("dwa_v1_a0_b0", seed=0, supervisor=RelaunchAt(1.0, "dwa_v2_a1_b0"), observer=spy)
    seen = spy.seen
    # the new move_base starts in the switch's cycle and its first update publishes at once (stamp 1.0)
    assert seen[1.0][1] == 1 and seen[1.05][1] == 2
    assert seen[1.05][0] is not seen[1.0][0] and seen[1.05][0].stamp_s == pytest.approx(1.0)
    assert seen[1.1][0].stamp_s == pytest.approx(1.1)
    runner = MissionRunner(room(), CONFIGS)
    spy = CostmapSpy(runner)
    runner.run("dwa_v1_a0_b0", seed=0, supervisor=SwitchAt(1.0, "dwa_v2_a1_b0"), observer=spy)
    # one move_base throughout, publishing every 0.1 s and nothing more at the swap
    assert len(spy.made) == 1
    stamps = sorted({round(pub.stamp_s, 6) for pub, _, _, _ in spy.seen.values()})
    assert stamps == [round(0.1 * k, 6) for k in range(len(stamps))]


def test_a_switch_request_refuses_an_unknown_executor_or_a_negative_hold():
    with pytest.raises(ValueError, match="unknown executor 'warp'"):
        SwitchRequest("x", "r", executor="warp")
    with pytest.raises(ValueError, match="delay_s"):
        SwitchRequest("x", "r", delay_s=-1.0)
