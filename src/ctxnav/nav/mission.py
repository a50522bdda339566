"""The mission runner: start to goal with the 20 Hz control loop, recovery, outcomes and hot swaps."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from ctxnav.nav.configs import PlannerConfiguration, get_configuration, make_planner
from ctxnav.nav.costmap import Costmap2D, GlobalCostmap, GlobalCostmapConfig, LocalCostmap, LocalCostmapConfig
from ctxnav.nav.errors import PlannerError
from ctxnav.nav.global_planner import GlobalPlanner, GlobalPlannerConfig, plan_is_blocked
from ctxnav.nav.planner import GlobalPlan, LocalPlanner, PlannerStatus
from ctxnav.nav.recovery import RECOVERY_ORDER, RecoveryBehaviour, RecoverySettings, RecoveryStage
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.sim.simulator import SimConfig, Simulator
from ctxnav.world.scenario import Scenario


class StepObserver(Protocol):
    """Computes metrics (safety, narrowness, ...) every control cycle; implemented by ``ctxnav.observe``."""

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None,
                local_costmap: Costmap2D) -> Mapping[str, float]:
        """Return the metric values of this cycle (column name -> value)."""
        ...


@dataclass(frozen=True, slots=True)
class SwitchRequest:
    """A supervisor's request to hot-swap the local planner configuration before the next cycle."""

    to_config: str
    reason: str
    details: Mapping[str, Any] = field(default_factory=dict)
    delay_s: float = 0.0  # robot held still this long after the swap (ROS 1 move_base relaunch); 0 = hot swap


class Supervisor(Protocol):
    """Decides configuration switches during a mission; implemented by ``ctxnav.adapt`` (MAPE-K)."""

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Return a switch request, or None to keep the running configuration."""
        ...


Outcome = str  # "reached" | "collision" | "timeout" | "aborted"
OUTCOMES = ("reached", "collision", "timeout", "aborted")


@dataclass(frozen=True, slots=True)
class Adaptation:
    """One configuration swap: when, from what, to what, and why."""

    t: float
    from_config: str
    to_config: str
    reason: str
    details: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the record as plain data for summary.json."""
        return {"t": round(self.t, 3), "from": self.from_config, "to": self.to_config, "reason": self.reason,
                **{k: _plain(v) for k, v in self.details.items()}}


def _plain(value: Any) -> Any:
    """Convert numpy scalars to Python numbers for JSON."""
    if hasattr(value, "item"):
        return value.item()
    return value


@dataclass(frozen=True)
class MissionSettings:
    """Navigation-stack settings of a mission (SPEC §2, §4 defaults)."""

    controller_frequency_hz: float = 20.0
    replan_period_s: float = 1.0
    plan_block_lookahead_m: float = 2.0
    local_costmap_size_m: float = 5.0
    local_costmap_resolution_m: float = 0.05
    local_inflation_radius_m: float = 0.2
    global_inflation_radius_m: float = 0.4
    # Nav2's value: a gentler decay than ROS's 10 keeps global plans out of gaps barely wider than the robot
    global_cost_scaling_factor: float = 3.0
    # the local costmap also carries the static map (shelf interiors, walls beyond the lidar's marking range)
    # when the map is axis-aligned at the local resolution; otherwise it is lidar-only
    local_static_layer: bool = True
    global_costmap_period_s: float = 0.2
    log_every_n_cycles: int = 1  # 20 Hz control -> 20 Hz time series
    # move_base's oscillation watchdog: not moving this far within the timeout starts a recovery
    # (ROS default timeout 0 = off; 10 s as in common move_base configurations)
    oscillation_timeout_s: float = 10.0
    oscillation_distance_m: float = 0.5
    recovery: RecoverySettings = field(default_factory=RecoverySettings)


@dataclass(frozen=True, eq=False)
class MissionResult:
    """What a mission produced: outcome, time series rows, swaps and recoveries."""

    outcome: Outcome
    time_s: float
    rows: list[dict[str, Any]]
    adaptations: list[Adaptation]
    recoveries: list[tuple[float, str]]
    configs_used: list[str]
    obstacles: list[Any]
    replans: int
    collision: bool


class MissionRunner:
    """Drive a robot from start to goal through a scenario with the ROS-style stack.

    Every control cycle: lidar scan (from the simulator step), costmap updates, replanning at
    ``replan_period_s`` or when the plan is blocked, observers, supervisor (which may hot-swap the local
    planner between two cycles), local planner, simulator step.
    """

    def __init__(self, scenario: Scenario, configurations: Mapping[str, PlannerConfiguration], *,
                 settings: MissionSettings | None = None, sim_config: SimConfig | None = None) -> None:
        self.scenario = scenario
        self.configurations = configurations
        self.settings = settings or MissionSettings()
        self.sim = Simulator(scenario, sim_config)
        self.robot = self.sim.config.robot
        self._planners: dict[str, LocalPlanner] = {}
        self._global_template: GlobalCostmap | None = None
        self._local_template: LocalCostmap | None = None

    def planner_for(self, name: str) -> LocalPlanner:
        """Return the (cached) local planner of a configuration; planners are built once and reset on swap."""
        if name not in self._planners:
            self._planners[name] = make_planner(get_configuration(name, self.configurations), self.robot)
        return self._planners[name]

    def run(self, config: str, *, seed: int, observer: StepObserver | None = None,
            supervisor: Supervisor | None = None) -> MissionResult:
        """Run one mission with ``config`` as the starting configuration."""
        s = self.settings
        scenario = self.scenario
        goal = scenario.goal
        footprint = self.robot.polygon
        dt = self.sim.config.dt_s
        grid_map = scenario.grid_map
        if self._local_template is None:
            static = (s.local_static_layer and grid_map.origin[2] == 0.0
                      and abs(grid_map.resolution - s.local_costmap_resolution_m) < 1e-12)
            # the local static layer translates and inflates the whole map: also once per runner
            self._local_template = LocalCostmap(
                LocalCostmapConfig(width_m=s.local_costmap_size_m, height_m=s.local_costmap_size_m,
                                   resolution=s.local_costmap_resolution_m,
                                   inflation_radius_m=s.local_inflation_radius_m, use_static_layer=static),
                footprint=footprint, static_map=grid_map if static else None)
        local_cm = copy.deepcopy(self._local_template)
        if self._global_template is None:
            # inflating the whole static map is the costliest part of a mission's set-up: do it once per runner
            self._global_template = GlobalCostmap(
                grid_map, GlobalCostmapConfig(inflation_radius_m=s.global_inflation_radius_m,
                                              cost_scaling_factor=s.global_cost_scaling_factor), footprint=footprint)
        global_cm = copy.deepcopy(self._global_template)
        # an obstacle spawned next to the goal must not make replanning fail
        global_planner = GlobalPlanner(GlobalPlannerConfig(goal_tolerance_m=min(0.5, scenario.spec.goal_tolerance)))
        current = config
        planner = self.planner_for(current)
        planner.reset()
        obs, info = self.sim.reset(seed=seed)
        state = obs.state
        local_cm.update(state.pose, obs.scan)
        global_cm.update(state.pose, obs.scan)
        plan = global_planner.plan(state.pose, goal, global_cm.costmap)
        planner.set_plan(plan)
        last_plan_t = 0.0
        last_global_t = 0.0
        replans = 1
        rows: list[dict[str, Any]] = []
        adaptations: list[Adaptation] = []
        recoveries: list[tuple[float, str]] = []
        used = [current]
        hold_until = -1.0
        failing_since: float | None = None
        recovery_index = 0
        trigger = ""  # what started the current recovery sequence: "controlling" or "oscillation"
        anchor_pose, anchor_t = state.pose, 0.0
        behaviour: RecoveryBehaviour | None = None
        outcome: Outcome | None = None
        cycle = 0
        truncated = False
        while outcome is None:
            t = obs.t
            pose = state.pose
            if obs.collision:
                outcome = "collision"
            elif pose.distance_to(goal) <= scenario.spec.goal_tolerance:
                outcome = "reached"
            elif truncated:
                outcome = "timeout"
            local_cm.update(pose, obs.scan)
            if t - last_global_t >= s.global_costmap_period_s - 1e-9:
                # the scan marks the global costmap now; its costs are recomputed when the planner reads them
                global_cm.sense(pose, obs.scan)
                last_global_t = t
            metrics = observer.observe(t, state, obs.scan, plan, local_cm.costmap) if observer else {}
            if cycle % s.log_every_n_cycles == 0 or outcome is not None:
                rows.append({"t": round(t, 4), "x": pose.x, "y": pose.y, "yaw": pose.yaw, "v": state.v,
                             "w": state.w, "config": current, **metrics, "collision": bool(obs.collision)})
            if outcome is not None:
                break
            if supervisor is not None:
                request = supervisor.on_cycle(t, metrics, current)
                if request is not None and request.to_config != current:
                    new_planner = self.planner_for(request.to_config)
                    new_planner.reset()
                    new_planner.set_plan(plan)
                    adaptations.append(Adaptation(t, current, request.to_config, request.reason, request.details))
                    current, planner = request.to_config, new_planner
                    if current not in used:
                        used.append(current)
                    hold_until = t + request.delay_s
            blocked = plan_is_blocked(plan, local_cm.costmap, s.plan_block_lookahead_m, robot_xy=(pose.x, pose.y))
            if t - last_plan_t >= s.replan_period_s - 1e-9 or blocked:
                try:
                    plan = global_planner.plan(pose, goal, global_cm.refresh())
                    planner.set_plan(plan)
                    replans += 1
                except PlannerError:
                    pass  # keep following the last plan; recovery handles a robot that stays stuck
                last_plan_t = t
            if pose.distance_to(anchor_pose) >= s.oscillation_distance_m:
                anchor_pose, anchor_t = pose, t
                if trigger == "oscillation":
                    recovery_index = 0
            start_recovery = False
            if t < hold_until:
                cmd = Twist()
                anchor_t = t  # a reconfiguration pause is not a lack of progress
            elif behaviour is not None:
                cmd = behaviour.command(pose, local_cm.costmap, footprint, w=state.w)
                anchor_t = t  # recovering is not oscillating
                if behaviour.done:
                    behaviour = None
                    failing_since = None
                    planner.reset()
            else:
                answer = planner.compute_velocity(state, plan, local_cm.costmap)
                cmd = answer.twist
                if answer.status is PlannerStatus.NO_VALID_COMMAND:
                    failing_since = t if failing_since is None else failing_since
                    if t - failing_since >= s.recovery.patience_s - 1e-9:
                        start_recovery, trigger = True, "controlling"
                else:
                    failing_since = None
                    if trigger == "controlling":
                        recovery_index = 0
                if not start_recovery and t - anchor_t >= s.oscillation_timeout_s - 1e-9:
                    start_recovery, trigger = True, "oscillation"
            if start_recovery:
                if recovery_index >= len(RECOVERY_ORDER):
                    outcome = "aborted"
                    break
                stage = RECOVERY_ORDER[recovery_index]
                recovery_index += 1
                recoveries.append((t, stage.value))
                failing_since = None
                anchor_pose, anchor_t = pose, t
                cmd = Twist()
                if stage is RecoveryStage.CLEAR_COSTMAP:
                    local_cm.clear()
                else:
                    behaviour = RecoveryBehaviour(stage, s.recovery, pose, dt,
                                                  acc_lim_theta=self.robot.limits.acc_lim_theta)
            obs, _, _, truncated, _ = self.sim.step(cmd)
            state = obs.state
            cycle += 1
        return MissionResult(outcome=outcome, time_s=obs.t, rows=rows, adaptations=adaptations,
                             recoveries=recoveries, configs_used=used, obstacles=info["obstacles"],
                             replans=replans, collision=outcome == "collision")
