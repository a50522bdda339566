"""The ROS-style navigation stack: costmaps, global planner, DWA and TEB local planners, the mission runner."""

from ctxnav.nav.configs import PlannerConfiguration, get_configuration, load_configurations, make_planner
from ctxnav.nav.costmap import Costmap2D, GlobalCostmap, LocalCostmap
from ctxnav.nav.errors import ConfigError, NavError, PlannerError
from ctxnav.nav.global_planner import GlobalPlanner, plan_is_blocked
from ctxnav.nav.mission import (
    Adaptation,
    ContactEvent,
    MissionResult,
    MissionRunner,
    MissionSettings,
    StepObserver,
    Supervisor,
    SwitchRequest,
)
from ctxnav.nav.move_base import MoveBase, MoveBaseParams, NavState
from ctxnav.nav.planner import GlobalPlan, LocalPlanner, PlannerStatus, VelocityCommand

__all__ = [
    "Adaptation",
    "ConfigError",
    "ContactEvent",
    "Costmap2D",
    "GlobalCostmap",
    "GlobalPlan",
    "GlobalPlanner",
    "LocalCostmap",
    "LocalPlanner",
    "MissionResult",
    "MissionRunner",
    "MissionSettings",
    "MoveBase",
    "MoveBaseParams",
    "NavError",
    "NavState",
    "PlannerConfiguration",
    "PlannerError",
    "PlannerStatus",
    "StepObserver",
    "Supervisor",
    "SwitchRequest",
    "VelocityCommand",
    "get_configuration",
    "load_configurations",
    "make_planner",
    "plan_is_blocked",
]
