"""The mission runner: start to goal with the 20 Hz control loop, recovery, outcomes and configuration switches.

A switch is executed in one of two ways (``SwitchRequest.executor``):

- ``hot``: the new local planner takes over between two control cycles with the plan it inherits; move_base
  keeps running (its costmaps, plan and recovery state stay). ``delay_s`` > 0 additionally holds the robot
  still that long and re-sends the goal when it is over.
- ``relaunch``: as the paper's MROS executor did on ROS 1, move_base is killed and started again with the
  new configuration. The robot gets no command for ``delay_s`` (the relaunch time); while move_base is down
  nothing updates its costmaps. When it is back, it starts with a fresh local planner, fresh local and
  global costmaps (static map only: obstacles must be observed again), no plan and a fresh state machine
  that takes the goal afresh (PLANNING, recovery list from its start).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from pydantic import BaseModel, ConfigDict, Field

from ctxnav.nav.configs import PlannerConfiguration, get_configuration, make_planner
from ctxnav.nav.costmap import Costmap2D, GlobalCostmap, GlobalCostmapSettings, LocalCostmap, LocalCostmapSettings
from ctxnav.nav.costmap_publisher import CostmapPublisher
from ctxnav.nav.errors import PlannerError
from ctxnav.nav.global_planner import GlobalPlanner, GlobalPlannerSettings, plan_is_blocked
from ctxnav.nav.move_base import MoveBase, MoveBaseParams, NavState
from ctxnav.nav.planner import GlobalPlan, LocalPlanner, PlannerStatus
from ctxnav.nav.recovery import RecoveryRun, RecoverySpec, default_recoveries
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.sim.simulator import SimSettings, Simulator
from ctxnav.world.footprint import Footprint
from ctxnav.world.robot import RobotDescription, default_robot
from ctxnav.world.scenario import Scenario


class StepObserver(Protocol):
    """Computes metrics (safety, narrowness, ...) every control cycle; implemented by ``ctxnav.observe``.

    ``local_costmap`` is the local costmap as last published (a ``PublishedCostmap``, the same object
    until the next publication at ``MissionSettings.local_costmap_publish_period_s``), as a node subscribed
    to the costmap topic sees it; the other inputs are this cycle's.
    """

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None,
                local_costmap: Costmap2D, *, contact: bool = False) -> Mapping[str, float]:
        """Return the metric values of this cycle (column name -> value); ``contact``: the robot touches an obstacle."""
        ...


HOT = "hot"
RELAUNCH = "relaunch"
EXECUTORS = (HOT, RELAUNCH)


@dataclass(frozen=True, slots=True)
class SwitchRequest:
    """A supervisor's request to switch the local planner configuration before the next cycle."""

    to_config: str
    reason: str
    details: Mapping[str, Any] = field(default_factory=dict)
    delay_s: float = 0.0  # robot held still this long after the switch (the relaunch time with RELAUNCH)
    executor: str = HOT  # HOT: swap the planner in the running move_base; RELAUNCH: restart move_base

    def __post_init__(self) -> None:
        """Refuse an unknown executor or a negative or non-finite hold."""
        if self.executor not in EXECUTORS:
            raise ValueError(f"unknown executor {self.executor!r} (valid: {', '.join(EXECUTORS)})")
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0.0):
            raise ValueError(f"delay_s must be a finite number >= 0, got {self.delay_s!r}")


class Supervisor(Protocol):
    """Decides configuration switches during a mission; implemented by ``ctxnav.adapt`` (MAPE-K)."""

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Return a switch request, or None to keep the running configuration."""
        ...


Outcome = str  # "reached" | "timeout" | "aborted" | "contact" (only with stop_on_contact)
OUTCOMES = ("reached", "timeout", "aborted", "contact")


@dataclass(frozen=True, slots=True)
class Adaptation:
    """One configuration swap: when, from what, to what, and why."""

    t: float
    from_config: str
    to_config: str
    reason: str
    details: Mapping[str, Any] = field(default_factory=dict)
    executor: str = HOT
    execution_s: float = 0.0  # how long the robot was held still for this switch

    def to_dict(self) -> dict[str, Any]:
        """Return the record as plain data for summary.json."""
        return {"t": round(self.t, 3), "from": self.from_config, "to": self.to_config, "reason": self.reason,
                **{k: _plain(v) for k, v in self.details.items()}, "executor": self.executor,
                "execution_s": round(self.execution_s, 6)}


def _plain(value: Any) -> Any:
    """Convert numpy scalars to Python numbers for JSON."""
    if hasattr(value, "item"):
        return value.item()
    return value


class MissionSettings(BaseModel):
    """Navigation-stack settings of a mission: move_base, both costmaps, the global planner, recoveries.

    The defaults are the paper's ROS set-up (``configs/nav/paper.yaml``; ``ctxnav.nav.settings`` builds
    this from a nav-stack YAML in ROS's namespaces).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, arbitrary_types_allowed=True)

    move_base: MoveBaseParams = Field(default_factory=MoveBaseParams)
    # the local costmap carries the static map as in the paper (resampled to its resolution when the map's
    # cells are a whole multiple of it; otherwise it is lidar-only)
    local_costmap: LocalCostmapSettings = Field(default_factory=lambda: LocalCostmapSettings(use_static_layer=True))
    global_costmap: GlobalCostmapSettings = Field(default_factory=GlobalCostmapSettings)
    global_planner: GlobalPlannerSettings = Field(default_factory=GlobalPlannerSettings)
    global_costmap_period_s: float = Field(0.2, gt=0.0)  # global costmap update_frequency 5 Hz
    # local costmap publish_frequency 10 Hz: the observers see the costmap as last published
    # (0: every update; see ctxnav.nav.costmap_publisher)
    local_costmap_publish_period_s: float = Field(0.1, ge=0.0)
    # None: move_base's default list (conservative reset, rotate, aggressive reset, rotate)
    recovery_behaviors: tuple[RecoverySpec, ...] | None = None
    conservative_reset_dist_m: float = Field(3.0, ge=0.0)
    clearing_rotation_allowed: bool = True
    clearable_layers: tuple[str, ...] = ("obstacles",)  # clear_costmap_recovery's layer_names
    # planner kind ("dwa", "teb") -> parameters overriding every configuration's of that kind
    # (the DWAPlannerROS / TebLocalPlannerROS sections of a nav-stack YAML)
    planner_overrides: Mapping[str, Mapping[str, Any]] = Field(default_factory=dict)
    # the costmaps' own footprint parameter (None: the robot description's polygon)
    costmap_footprint: tuple[tuple[float, float], ...] | None = None
    log_every_n_cycles: int = Field(1, ge=1)  # 20 Hz control -> 20 Hz time series
    stop_on_contact: bool = False  # end the mission at the first contact (outcome "contact")
    # deviation from move_base (off): replan at once when the plan ahead crosses an inscribed cell
    replan_when_plan_blocked: bool = False
    plan_block_lookahead_m: float = Field(2.0, gt=0.0)

    def recovery_list(self, circumscribed_radius_m: float) -> tuple[RecoverySpec, ...]:
        """Return the recovery behaviours to run, in order."""
        if self.recovery_behaviors is not None:
            # a clear without its own reset_distance other than the conservative one: move_base's 4 × circumscribed
            return tuple(dataclasses.replace(r, clear=r.clear.model_copy(
                update={"reset_distance_m": 4.0 * circumscribed_radius_m})) if r.clear.reset_distance_m is None else r
                for r in self.recovery_behaviors)
        return default_recoveries(conservative_reset_dist_m=self.conservative_reset_dist_m,
                                  circumscribed_radius_m=circumscribed_radius_m,
                                  clearing_rotation_allowed=self.clearing_rotation_allowed,
                                  layer_names=self.clearable_layers)


@dataclass(frozen=True, slots=True)
class ContactEvent:
    """One contact: the time of the first observation in contact, how long it lasted (steps in contact × dt), where."""

    t: float
    duration_s: float
    x: float
    y: float

    def to_dict(self) -> dict[str, float]:
        """Return the event as plain data for summary.json."""
        return {"t": round(self.t, 3), "duration_s": round(self.duration_s, 3), "x": round(self.x, 3),
                "y": round(self.y, 3)}


@dataclass(frozen=True, eq=False)
class MissionResult:
    """What a mission produced: outcome, time series rows, swaps, recoveries and contacts."""

    outcome: Outcome
    time_s: float
    rows: list[dict[str, Any]]
    adaptations: list[Adaptation]
    recoveries: list[tuple[float, str]]
    configs_used: list[str]
    obstacles: list[Any]
    replans: int
    contacts: list[ContactEvent] = field(default_factory=list)
    contact_time_s: float = 0.0

    @property
    def contact(self) -> bool:
        """Whether the robot touched an obstacle at any time."""
        return bool(self.contacts)


class MissionRunner:
    """Drive a robot from start to goal through a scenario with the ROS-style stack.

    Every control cycle: lidar scan (from the simulator step), local costmap update (published to the
    observer at its publish rate), global costmap sensing at its update rate, observers, supervisor
    (which may hot-swap the local planner between two cycles), one cycle of the move_base machine
    (``ctxnav.nav.move_base``), simulator step. A contact does not end the mission (unless
    ``stop_on_contact``): it is logged and the mission goes on until the goal, the timeout or an abort.
    """

    def __init__(self, scenario: Scenario, configurations: Mapping[str, PlannerConfiguration], *,
                 robot: RobotDescription | None = None, settings: MissionSettings | None = None,
                 sim_config: SimSettings | None = None,
                 sim_wrapper: Callable[[Simulator], Simulator] | None = None) -> None:
        """Build the simulator for ``robot``; ``sim_wrapper`` wraps it (e.g. ``ctxnav.sim.wrappers.ScanFault``)."""
        self.scenario = scenario
        self.configurations = configurations
        self.settings = settings or MissionSettings()
        self.robot = robot or (sim_config.robot if sim_config is not None else default_robot())
        sim = Simulator(scenario, (sim_config or SimSettings()).model_copy(update={"robot": self.robot}))
        self.sim = sim_wrapper(sim) if sim_wrapper is not None else sim
        self._planners: dict[str, LocalPlanner] = {}
        self._global_template: GlobalCostmap | None = None
        self._local_template: LocalCostmap | None = None

    def planner_for(self, name: str) -> LocalPlanner:
        """Return the (cached) local planner of a configuration; planners are built once and reset on swap."""
        if name not in self._planners:
            configuration = get_configuration(name, self.configurations)
            overrides = self.settings.planner_overrides.get(configuration.planner, {})
            if overrides:
                configuration = dataclasses.replace(configuration, params={**configuration.params, **overrides})
            # ROS planners use the costmap's footprint, which costmap_2d pads by footprint_padding
            self._planners[name] = make_planner(configuration, self.robot,
                                                footprint_padding=self.settings.local_costmap.footprint_padding_m)
        return self._planners[name]

    def _costmaps(self) -> tuple[LocalCostmap, GlobalCostmap]:
        """Return fresh copies of the mission's costmaps (built once per runner: inflating the map is costly)."""
        s = self.settings
        grid_map = self.scenario.grid_map
        polygon = (Footprint.from_points(s.costmap_footprint) if s.costmap_footprint is not None
                   else self.robot.polygon)
        if self._local_template is None:
            cfg = s.local_costmap
            if cfg.use_static_layer and not _static_fits(grid_map, cfg.resolution):
                cfg = cfg.model_copy(update={"use_static_layer": False})
            self._local_template = LocalCostmap(cfg, footprint=polygon, static_map=grid_map if cfg.use_static_layer
                                                else None)
        if self._global_template is None:
            self._global_template = GlobalCostmap(grid_map, s.global_costmap, footprint=polygon)
        return copy.deepcopy(self._local_template), copy.deepcopy(self._global_template)

    def run(self, config: str, *, seed: int, observer: StepObserver | None = None,
            supervisor: Supervisor | None = None) -> MissionResult:
        """Run one mission with ``config`` as the starting configuration."""
        s = self.settings
        scenario = self.scenario
        goal = scenario.goal
        dt = self.sim.config.dt_s
        local_cm, global_cm = self._costmaps()
        # the local costmap's topic, for the observer only (a publisher without subscribers changes nothing)
        publisher = CostmapPublisher(s.local_costmap_publish_period_s) if observer is not None else None
        # an obstacle spawned next to the goal must not make replanning fail
        global_planner = GlobalPlanner(s.global_planner.model_copy(
            update={"goal_tolerance_m": min(0.5, scenario.spec.goal_tolerance)}))
        current = config
        planner = self.planner_for(current)
        planner.reset()
        obs, info = self.sim.reset(seed=seed)
        state = obs.state
        now = {"t": 0.0, "state": state, "plan": None}

        def make_plan() -> bool:
            try:
                plan = global_planner.plan(now["state"].pose, goal, global_cm.refresh(), stamp_s=now["t"])
            except PlannerError:
                return False
            now["plan"] = plan
            now["planner"].set_plan(plan)
            return True

        def compute_velocity() -> Twist | None:
            plan = now["plan"]
            if plan is None:
                return None
            answer = now["planner"].compute_velocity(now["state"], plan, local_cm.costmap)
            if answer.status is PlannerStatus.NO_VALID_COMMAND:
                return None
            return answer.twist

        def start_recovery(spec: RecoverySpec) -> RecoveryRun:
            now["planner"].reset()
            return RecoveryRun(spec, lambda: now["state"].pose, local_costmap=local_cm, global_costmap=global_cm,
                               footprint=local_cm.footprint)

        now["planner"] = planner
        machine = MoveBase(s.move_base, s.recovery_list(local_cm.footprint.circumscribed_radius_m),
                           make_plan=make_plan, compute_velocity=compute_velocity, start_recovery=start_recovery)
        machine.start(0.0, state.pose)
        machines = [machine]  # one per move_base process (a relaunch starts a new one)

        def relaunch_move_base(t: float, pose: Any) -> tuple[LocalCostmap, GlobalCostmap, MoveBase]:
            """Start move_base again: fresh costmaps, no plan, a reset planner, a new machine taking the goal."""
            local, global_ = self._costmaps()
            if publisher is not None:
                publisher.restart()  # a new Costmap2DROS publishes on its first update
            now["plan"] = None
            now["planner"].reset()
            fresh = MoveBase(s.move_base, s.recovery_list(local.footprint.circumscribed_radius_m),
                             make_plan=make_plan, compute_velocity=compute_velocity, start_recovery=start_recovery)
            fresh.start(t, pose)
            machines.append(fresh)
            return local, global_, fresh

        last_global_t = -math.inf
        rows: list[dict[str, Any]] = []
        adaptations: list[Adaptation] = []
        used = [current]
        hold_until = -1.0
        relaunching = False  # move_base is down for a relaunch until hold_until
        contacts: list[ContactEvent] = []
        contact_start: tuple[float, float, float] | None = None
        outcome: Outcome | None = None
        cycle = 0
        truncated = False
        while outcome is None:
            t = obs.t
            pose = state.pose
            now["t"], now["state"] = t, state
            touching = obs.contact
            if touching:
                if contact_start is None:
                    contact_start = (t, pose.x, pose.y)
            elif contact_start is not None:
                contacts.append(ContactEvent(contact_start[0], t - contact_start[0], contact_start[1],
                                             contact_start[2]))
                contact_start = None
            if touching and s.stop_on_contact:
                outcome = "contact"
            elif pose.distance_to(goal) <= scenario.spec.goal_tolerance:
                outcome = "reached"
            elif truncated:
                outcome = "timeout"
            if relaunching and t >= hold_until - 1e-9:
                relaunching = False
                local_cm, global_cm, machine = relaunch_move_base(t, pose)
            if not relaunching:  # while move_base is down nothing updates (nor publishes) its costmaps
                local_cm.update(pose, obs.scan)
                if publisher is not None:
                    publisher.updated(t, local_cm.costmap)
                if t - last_global_t >= s.global_costmap_period_s - 1e-9:
                    # the scan marks the global costmap now; its costs are recomputed when the planner reads them
                    global_cm.sense(pose, obs.scan)
                    last_global_t = t
            metrics: Mapping[str, float] = {}
            if observer is not None:
                assert publisher is not None and publisher.latest is not None  # the first update publishes
                metrics = observer.observe(t, state, obs.scan, now["plan"], publisher.latest, contact=touching)
            if cycle % s.log_every_n_cycles == 0 or outcome is not None:
                rows.append({"t": round(t, 4), "x": pose.x, "y": pose.y, "yaw": pose.yaw, "v": state.v,
                             "w": state.w, "config": current, **metrics, "contact": touching,
                             "nav_state": machine.state.value})
            if outcome is not None:
                break
            if supervisor is not None:
                request = supervisor.on_cycle(t, metrics, current)
                if request is not None and request.to_config != current:
                    new_planner = self.planner_for(request.to_config)
                    new_planner.reset()
                    relaunch = request.executor == RELAUNCH
                    if now["plan"] is not None and not relaunch:
                        new_planner.set_plan(now["plan"])
                    adaptations.append(Adaptation(t, current, request.to_config, request.reason, request.details,
                                                  request.executor, request.delay_s))
                    current, planner = request.to_config, new_planner
                    now["planner"] = planner
                    if current not in used:
                        used.append(current)
                    hold_until = t + request.delay_s
                    if relaunch and request.delay_s > 0.0:
                        relaunching = True
                    elif relaunch:  # an instant relaunch: move_base is back for this cycle
                        local_cm, global_cm, machine = relaunch_move_base(t, pose)
                        local_cm.update(pose, obs.scan)
                        if publisher is not None:
                            publisher.updated(t, local_cm.costmap)
                        global_cm.sense(pose, obs.scan)
                        last_global_t = t
                    elif request.delay_s > 0.0:
                        # the goal is re-sent when the hold is over
                        machine.start(hold_until, pose)
            if t < hold_until - 1e-9:
                cmd = Twist()
            else:
                if (s.replan_when_plan_blocked and machine.state is NavState.CONTROLLING and now["plan"] is not None
                        and plan_is_blocked(now["plan"], local_cm.costmap, s.plan_block_lookahead_m,
                                            robot_xy=(pose.x, pose.y))):
                    make_plan()
                result = machine.cycle(t, pose)
                if result.aborted:
                    outcome = "aborted"
                    break
                cmd = result.cmd
            obs, _, _, truncated, _ = self.sim.step(cmd)
            state = obs.state
            cycle += 1
        if contact_start is not None:
            # an event still open at the end lasts through the last observed step
            contacts.append(ContactEvent(contact_start[0], obs.t + dt - contact_start[0], contact_start[1],
                                         contact_start[2]))
        contact_time = sum(e.duration_s for e in contacts)
        return MissionResult(outcome=outcome, time_s=obs.t, rows=rows, adaptations=adaptations,
                             recoveries=[r for m in machines for r in m.recoveries_run], configs_used=used,
                             obstacles=info["obstacles"], replans=sum(m.plans for m in machines), contacts=contacts,
                             contact_time_s=round(contact_time, 6))


def _static_fits(grid_map: Any, resolution: float) -> bool:
    """Return whether the local costmap can carry the map: axis-aligned, cells a whole multiple of its own."""
    ratio = grid_map.resolution / resolution
    return grid_map.origin[2] == 0.0 and ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) < 1e-6
