"""move_base as an explicit state machine: PLANNING, CONTROLLING, CLEARING (``move_base/src/move_base.cpp``).

``MoveBase.cycle`` is one ``executeCycle`` followed by what the planner thread does before the next one
(planning is instantaneous here, so a plan asked for in one cycle is followed from the next, as in ROS):

- CONTROLLING: the oscillation watchdog (``oscillation_timeout`` > 0: no ``oscillation_distance`` of motion
  for that long) switches to CLEARING. A valid local command is published and renews
  ``last_valid_control``; no valid command publishes zero velocity and goes to PLANNING (a replan at once),
  or, once ``controller_patience`` has passed since the last valid command, to CLEARING.
- PLANNING: the planner runs at once when woken, then every 1/``planner_frequency`` s while it fails; a
  plan found switches to CONTROLLING; no plan for ``planner_patience`` s switches to CLEARING. While
  CONTROLLING the planner keeps replanning every 1/``planner_frequency`` s (a failure keeps the old plan).
- CLEARING: the next recovery behaviour of the list runs (a rotation over several cycles), then PLANNING;
  with the list exhausted (or recovery disabled) the goal is aborted. A valid plan after a planning-
  triggered recovery, a valid command after a control-triggered one, or motion after an oscillation-
  triggered one restart the list from its first behaviour.

Goal checking is the mission's (its goal tolerance); move_base asks the local planner.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

from pydantic import BaseModel, ConfigDict, Field

from ctxnav.nav.recovery import RecoveryRun, RecoverySpec
from ctxnav.sim.robot import Twist
from ctxnav.world.geometry import Pose

_EPS = 1e-9


class NavState(Enum):
    """move_base's ``MoveBaseState``."""

    PLANNING = "planning"
    CONTROLLING = "controlling"
    CLEARING = "clearing"


class RecoveryTrigger(Enum):
    """move_base's ``RecoveryTrigger``: what sent the machine to CLEARING."""

    PLANNING = "planning"
    CONTROLLING = "controlling"
    OSCILLATION = "oscillation"


class MoveBaseParams(BaseModel):
    """move_base parameters: the paper's (ROS defaults, but ``planner_frequency`` 1 Hz; watchdog off)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    controller_frequency_hz: float = Field(20.0, gt=0.0)
    planner_frequency_hz: float = Field(1.0, ge=0.0)  # 0: plan only when the goal is new or the controller fails
    planner_patience_s: float = Field(5.0, ge=0.0)
    controller_patience_s: float = Field(15.0, ge=0.0)
    oscillation_timeout_s: float = Field(0.0, ge=0.0)  # 0: watchdog off
    oscillation_distance_m: float = Field(0.5, ge=0.0)
    recovery_behavior_enabled: bool = True
    max_planning_retries: int = Field(-1, ge=-1)  # -1: unlimited, bounded by the patience only


@dataclass(frozen=True, slots=True)
class CycleResult:
    """What one cycle produced."""

    cmd: Twist
    state: NavState
    aborted: bool = False
    recovery_started: str | None = None  # name of the behaviour started this cycle
    replanned: bool = False


class MoveBase:
    """The move_base state machine, driven once per control cycle by the mission loop.

    The callbacks: ``make_plan()`` returns whether the global planner found a plan (the mission keeps
    it and hands it to the local planner); ``compute_velocity()`` returns the local planner's command,
    or None when it found no valid command; ``start_recovery(spec)`` starts a behaviour and returns its run.
    """

    def __init__(self, params: MoveBaseParams, recoveries: Sequence[RecoverySpec], *,
                 make_plan: Callable[[], bool], compute_velocity: Callable[[], Twist | None],
                 start_recovery: Callable[[RecoverySpec], RecoveryRun]) -> None:
        """Bind the parameters, the recovery list and the callbacks; ``start`` begins a goal."""
        self.params = params
        self.recoveries = tuple(recoveries)
        self._make_plan = make_plan
        self._compute_velocity = compute_velocity
        self._start_recovery = start_recovery
        self.state = NavState.PLANNING
        self.recovery_index = 0
        self.trigger: RecoveryTrigger | None = None
        self.recovery: RecoveryRun | None = None
        self.recoveries_run: list[tuple[float, str]] = []
        self.plans = 0
        self._new_plan = False
        self._run_planner = True
        self._next_plan_t = 0.0
        self._last_valid_plan = 0.0
        self._last_valid_control = 0.0
        self._last_oscillation_reset = 0.0
        self._oscillation_pose = Pose(0.0, 0.0, 0.0)
        self._planning_retries = 0

    def start(self, t: float, pose: Pose) -> None:
        """Begin a new goal at time ``t`` (``executeCb``): PLANNING, timers reset, the planner woken."""
        self.state = NavState.PLANNING
        self.recovery_index = 0
        self.trigger = None
        self.recovery = None
        self._new_plan = False
        self._wake_planner(t)
        self._last_valid_plan = t
        self._last_valid_control = t
        self._last_oscillation_reset = t
        self._oscillation_pose = pose
        self._planning_retries = 0

    def _wake_planner(self, t: float) -> None:
        self._run_planner = True
        self._next_plan_t = t

    def cycle(self, t: float, pose: Pose) -> CycleResult:
        """Run one control cycle at time ``t`` with the robot at ``pose``; return the command to publish."""
        p = self.params
        if pose.distance_to(self._oscillation_pose) >= p.oscillation_distance_m:
            self._last_oscillation_reset = t
            self._oscillation_pose = pose
            if self.trigger is RecoveryTrigger.OSCILLATION:
                self.recovery_index = 0
        if self._new_plan:
            # the new plan goes to the controller (the mission already set it); a valid plan ends planning trouble
            self._new_plan = False
            if self.trigger is RecoveryTrigger.PLANNING:
                self.recovery_index = 0
        cmd = Twist()
        started: str | None = None
        if self.state is NavState.PLANNING:
            self._run_planner = True
        elif self.state is NavState.CONTROLLING:
            cmd = self._control(t)
        else:
            result = self._clear(t, pose)
            if result is None:
                return CycleResult(Twist(), self.state, aborted=True)
            cmd, started = result
        replanned = self._planner_step(t)
        return CycleResult(cmd, self.state, recovery_started=started, replanned=replanned)

    def _control(self, t: float) -> Twist:
        p = self.params
        if p.oscillation_timeout_s > 0.0 and t > self._last_oscillation_reset + p.oscillation_timeout_s + _EPS:
            self.state = NavState.CLEARING
            self.trigger = RecoveryTrigger.OSCILLATION
        cmd = self._compute_velocity()
        if cmd is not None:
            self._last_valid_control = t
            if self.trigger is RecoveryTrigger.CONTROLLING:
                self.recovery_index = 0
            return cmd
        if t > self._last_valid_control + p.controller_patience_s + _EPS:
            self.state = NavState.CLEARING
            self.trigger = RecoveryTrigger.CONTROLLING
        else:
            # no valid command: stop and replan at once
            self._last_valid_plan = t
            self._planning_retries = 0
            self.state = NavState.PLANNING
            self._wake_planner(t)
        return Twist()

    def _clear(self, t: float, pose: Pose) -> tuple[Twist, str | None] | None:
        """Run the CLEARING state; None when every behaviour has been tried (abort)."""
        started = None
        if self.recovery is None:
            if not (self.params.recovery_behavior_enabled and self.recovery_index < len(self.recoveries)):
                self._run_planner = False
                return None
            spec = self.recoveries[self.recovery_index]
            self.recovery_index += 1
            self.recovery = self._start_recovery(spec)
            self.recoveries_run.append((t, spec.name))
            started = spec.name
        run = self.recovery
        cmd = run.step() if not run.done else Twist()
        if run.done:
            self.recovery = None
            self._last_oscillation_reset = t
            self._last_valid_plan = t
            self._planning_retries = 0
            self.state = NavState.PLANNING
            self._wake_planner(t)
        return cmd, started

    def _planner_step(self, t: float) -> bool:
        """Do what the planner thread does before the next cycle; return whether it planned."""
        p = self.params
        if self.state is NavState.CLEARING or not self._run_planner or t < self._next_plan_t - _EPS:
            return False
        ok = self._make_plan()
        self.plans += 1
        self._next_plan_t = t + 1.0 / p.planner_frequency_hz if p.planner_frequency_hz > 0.0 else float("inf")
        if p.planner_frequency_hz <= 0.0:
            self._run_planner = False
        if ok:
            self._last_valid_plan = t
            self._planning_retries = 0
            self._new_plan = True
            self.state = NavState.CONTROLLING
        elif self.state is NavState.PLANNING:
            self._planning_retries += 1
            too_many = 0 <= p.max_planning_retries < self._planning_retries
            if t > self._last_valid_plan + p.planner_patience_s + _EPS or too_many:
                self.state = NavState.CLEARING
                self.trigger = RecoveryTrigger.PLANNING
                self._run_planner = False
        return True
