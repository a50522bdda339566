"""The move_base state machine on hand-built sequences of planner answers (move_base.cpp's transitions)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from ctxnav.nav.move_base import MoveBase, MoveBaseParams, NavState, RecoveryTrigger
from ctxnav.nav.recovery import CLEAR_TYPE, ROTATE_TYPE, RecoverySpec, default_recoveries
from ctxnav.sim.robot import Twist
from ctxnav.world.geometry import Pose

DT = 0.05
DEFAULT_LIST = default_recoveries(circumscribed_radius_m=0.6)


class _Run:
    """A recovery stand-in: a clear is done at once, a rotation takes three cycles."""

    def __init__(self, spec: RecoverySpec) -> None:
        self.spec = spec
        self.left = 3 if spec.type == ROTATE_TYPE else 0
        self.done = self.left == 0

    def step(self) -> Twist:
        self.left -= 1
        self.done = self.left <= 0
        return Twist(0.0, 1.0)


@dataclass
class _Script:
    """Planner and controller answers as functions of time; records every call."""

    plan_ok: object = lambda t: True
    control_ok: object = lambda t: True
    plans: list[float] = field(default_factory=list)
    controls: list[float] = field(default_factory=list)
    t: float = 0.0

    def make_plan(self) -> bool:
        self.plans.append(round(self.t, 2))
        return bool(self.plan_ok(self.t))

    def compute_velocity(self) -> Twist | None:
        self.controls.append(round(self.t, 2))
        return Twist(0.5, 0.0) if self.control_ok(self.t) else None


def _machine(script: _Script, params: MoveBaseParams | None = None, recoveries=DEFAULT_LIST) -> MoveBase:
    m = MoveBase(params or MoveBaseParams(), recoveries, make_plan=script.make_plan,
                 compute_velocity=script.compute_velocity, start_recovery=_Run)
    m.start(0.0, Pose(0.0, 0.0, 0.0))
    return m


def _drive(m: MoveBase, script: _Script, seconds: float, *, moving: bool = False):
    """Run cycles for ``seconds``; return (t, state, cmd, recovery started) per cycle until an abort."""
    out = []
    for k in range(int(round(seconds / DT))):
        t = k * DT
        script.t = t
        pose = Pose(0.6 * k * DT, 0.0, 0.0) if moving else Pose(0.0, 0.0, 0.0)
        result = m.cycle(t, pose)
        out.append((round(t, 2), result.state, result.cmd, result.recovery_started, result.aborted))
        if result.aborted:
            break
    return out


def test_defaults_are_move_base_s() -> None:
    p = MoveBaseParams()
    assert (p.controller_frequency_hz, p.planner_frequency_hz, p.planner_patience_s, p.controller_patience_s,
            p.oscillation_timeout_s) == (20.0, 1.0, 5.0, 15.0, 0.0)
    assert [(r.name, r.type) for r in DEFAULT_LIST] == [
        ("conservative_reset", CLEAR_TYPE), ("rotate_recovery", ROTATE_TYPE), ("aggressive_reset", CLEAR_TYPE),
        ("rotate_recovery", ROTATE_TYPE)]
    assert DEFAULT_LIST[0].clear.reset_distance_m == 3.0
    assert DEFAULT_LIST[2].clear.reset_distance_m == pytest.approx(2.4)  # 4 × circumscribed radius
    assert DEFAULT_LIST[0].clear.layer_names == ("obstacles",)
    no_rotation = default_recoveries(circumscribed_radius_m=0.6, clearing_rotation_allowed=False)
    assert [r.name for r in no_rotation] == ["conservative_reset", "aggressive_reset"]


def test_plan_then_control_and_replan_every_second() -> None:
    script = _Script()
    m = _machine(script)
    cycles = _drive(m, script, 3.0)
    # the first cycle plans (PLANNING, zero command), the controller runs from the next
    assert cycles[0][1] is NavState.CONTROLLING and cycles[0][2] == Twist()
    assert script.controls[0] == 0.05 and cycles[1][2] == Twist(0.5, 0.0)
    assert script.plans == [0.0, 1.0, 2.0]


def test_no_valid_command_stops_and_replans_at_once() -> None:
    script = _Script(control_ok=lambda t: abs(t - 1.5) > 1e-6)
    m = _machine(script)
    cycles = _drive(m, script, 2.0)
    at = {t: (state, cmd) for t, state, cmd, _, _ in cycles}
    assert at[1.5][1] == Twist()  # zero velocity published
    assert 1.5 in script.plans  # the planner ran in the same cycle ...
    assert at[1.5][0] is NavState.CONTROLLING and at[1.55][1] == Twist(0.5, 0.0)  # ... and control resumed
    assert m.recoveries_run == []


def test_controller_patience_then_recoveries_in_order_then_abort() -> None:
    script = _Script(control_ok=lambda t: t < 1.0 - 1e-9)
    m = _machine(script)
    cycles = _drive(m, script, 40.0)
    # the last valid command was at 0.95 s: CLEARING once more than 15 s have passed
    first_clearing = next(t for t, state, *_ in cycles if state is NavState.CLEARING)
    assert first_clearing == pytest.approx(16.0)
    started = [(t, name) for t, _, _, name, _ in cycles if name]
    assert [name for _, name in started] == ["conservative_reset", "rotate_recovery", "aggressive_reset",
                                             "rotate_recovery"]
    assert started[0][0] == pytest.approx(16.05)
    # last_valid_control is not renewed by a recovery: each later failure goes straight back to CLEARING
    assert started[-1][0] - started[0][0] < 1.0
    assert cycles[-1][4] and m.trigger is RecoveryTrigger.CONTROLLING
    # a rotation publishes its own commands
    assert any(c[2] == Twist(0.0, 1.0) for c in cycles)


def test_planner_patience_then_recovery() -> None:
    script = _Script(plan_ok=lambda t: False)
    m = _machine(script)
    cycles = _drive(m, script, 8.0)
    # retries at the planner frequency; at 6 s more than 5 s have passed since the goal came
    assert script.plans[:7] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert next(t for t, state, *_ in cycles if state is NavState.CLEARING) == pytest.approx(6.0)
    assert m.trigger is RecoveryTrigger.PLANNING
    assert m.recoveries_run[0] == (pytest.approx(6.05), "conservative_reset")
    assert script.controls == []


def test_a_valid_plan_after_a_planning_recovery_restarts_the_list() -> None:
    script = _Script(plan_ok=lambda t: t > 7.0)
    m = _machine(script)
    _drive(m, script, 9.0)
    assert [name for _, name in m.recoveries_run] == ["conservative_reset"]
    assert m.state is NavState.CONTROLLING and m.recovery_index == 0


def test_oscillation_watchdog_when_enabled() -> None:
    script = _Script()
    m = _machine(script, MoveBaseParams(oscillation_timeout_s=3.0))
    cycles = _drive(m, script, 3.5)
    assert next(t for t, state, *_ in cycles if state is NavState.CLEARING) == pytest.approx(3.05)
    assert m.trigger is RecoveryTrigger.OSCILLATION
    moving = _Script()
    m = _machine(moving, MoveBaseParams(oscillation_timeout_s=3.0))
    assert all(state is not NavState.CLEARING for _, state, *_ in _drive(m, moving, 6.0, moving=True))
    # off by default: standing still with valid commands never recovers
    idle = _Script()
    m = _machine(idle)
    assert all(state is not NavState.CLEARING for _, state, *_ in _drive(m, idle, 30.0))


def test_recovery_disabled_aborts_at_the_first_clearing() -> None:
    script = _Script(control_ok=lambda t: False)
    m = _machine(script, MoveBaseParams(recovery_behavior_enabled=False, controller_patience_s=1.0))
    cycles = _drive(m, script, 5.0)
    assert cycles[-1][4] and m.recoveries_run == []
    assert cycles[-1][0] == pytest.approx(1.1)
