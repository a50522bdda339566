"""The local-planner contract: every local planner (DWA, TEB, ...) implements ``LocalPlanner``."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ctxnav.sim.robot import RobotState, Twist

if TYPE_CHECKING:
    from ctxnav.nav.costmap import Costmap2D


class PlannerStatus(Enum):
    """Outcome of one local-planning cycle."""

    OK = "ok"  # a valid command was found
    GOAL_REACHED = "goal_reached"  # position and yaw inside tolerance; command is zero
    NO_VALID_COMMAND = "no_valid_command"  # every candidate collides / the band is infeasible


@dataclass(frozen=True, slots=True, eq=False)
class GlobalPlan:
    """A global plan: poses (N, 3) [x, y, yaw] in the world frame from the robot towards the goal."""

    poses: np.ndarray
    stamp_s: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        """Positions (N, 2)."""
        return self.poses[:, :2]

    def __len__(self) -> int:
        return int(self.poses.shape[0])


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """A local planner's answer: the command, the cycle status, and a short reason for logs."""

    twist: Twist
    status: PlannerStatus
    reason: str = ""


@runtime_checkable
class LocalPlanner(Protocol):
    """A local planner plugin (after Nav2's controller interface).

    A planner is configured once by its typed config; ``set_plan`` gives it a new global plan;
    ``compute_velocity`` is called every control cycle; ``reset`` drops internal state (warm starts,
    oscillation flags) e.g. after a recovery. Planners can be swapped between two cycles.
    """

    name: str

    def set_plan(self, plan: GlobalPlan) -> None:
        """Take a new global plan."""
        ...

    def compute_velocity(self, state: RobotState, plan: GlobalPlan, local_costmap: Costmap2D) -> VelocityCommand:
        """Return the velocity command for this control cycle."""
        ...

    def reset(self) -> None:
        """Forget internal state."""
        ...
