"""Recovery behaviours of the mission runner, after move_base: clear costmap, rotate, back up."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.sim.robot import Twist
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose


class RecoveryStage(Enum):
    """The recovery behaviours, tried in this order before a mission is aborted."""

    CLEAR_COSTMAP = "clear_costmap"
    ROTATE = "rotate"
    BACK_UP = "back_up"


RECOVERY_ORDER = (RecoveryStage.CLEAR_COSTMAP, RecoveryStage.ROTATE, RecoveryStage.BACK_UP)


@dataclass(frozen=True, slots=True)
class RecoverySettings:
    """Recovery parameters (move_base-like defaults)."""

    patience_s: float = 2.0  # no valid command for this long starts the next behaviour
    rotate_speed: float = 0.8  # rad/s
    rotate_angle: float = 2.0 * math.pi
    back_up_speed: float = 0.15  # m/s
    back_up_distance: float = 0.3  # m


def footprint_cost(costmap: Costmap2D, pose: Pose, footprint: Footprint, samples_per_edge: int | None = None) -> int:
    """Return the highest cost under the footprint outline (NO_INFORMATION cells and off-map count as 255).

    The outline is sampled at most half a cell apart, so no cell it crosses is skipped.
    """
    corners = footprint.transformed(pose.x, pose.y, pose.yaw)
    n = len(corners)
    if samples_per_edge is None:
        longest = max(footprint.length_m, footprint.width_m)
        samples_per_edge = int(np.ceil(longest / (0.5 * costmap.resolution))) + 1
    f = np.linspace(0.0, 1.0, samples_per_edge, endpoint=False)[:, None]
    pts = np.concatenate([corners[i] + f * (corners[(i + 1) % n] - corners[i]) for i in range(n)])
    col, row = costmap.world_to_cell(pts[:, 0], pts[:, 1])
    inside = costmap.in_bounds(col, row)
    if not inside.all():
        return 255
    return int(costmap.costs[row, col].max())


def rear_sweep_cost(costmap: Costmap2D, pose: Pose, footprint: Footprint, distance_m: float) -> int:
    """Return the highest cost swept by the footprint's rear edge when backing up ``distance_m``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    res = costmap.resolution
    back = np.arange(res, distance_m + 1e-9, 0.5 * res)[:, None]
    across = np.linspace(footprint.min_y, footprint.max_y,
                         max(2, int(footprint.width_m / (0.5 * res)) + 1))[None, :]
    lx = footprint.min_x - back + 0.0 * across
    ly = across + 0.0 * back
    col, row = costmap.world_to_cell(pose.x + c * lx - s * ly, pose.y + s * lx + c * ly)
    inside = costmap.in_bounds(col, row)
    if not inside.all():
        return 255
    return int(costmap.costs[row, col].max()) if back.size else 0


class RecoveryBehaviour:
    """Runs one recovery stage to completion, one velocity command per control cycle."""

    def __init__(self, stage: RecoveryStage, settings: RecoverySettings, start_pose: Pose, dt: float, *,
                 acc_lim_theta: float = 1.0) -> None:
        self.stage = stage
        self.settings = settings
        self.start_pose = start_pose
        self.dt = dt
        self.acc_lim_theta = acc_lim_theta
        self._elapsed = 0.0
        self._turned = 0.0
        self.done = stage is RecoveryStage.CLEAR_COSTMAP

    def command(self, pose: Pose, costmap: Costmap2D, footprint: Footprint, *, w: float = 0.0) -> Twist:
        """Return this cycle's command (``w``: the robot's turn rate now); sets ``done`` when finished or blocked."""
        s = self.settings
        self._elapsed += self.dt
        if self.stage is RecoveryStage.ROTATE:
            step = s.rotate_speed * self.dt
            # like rotate_recovery, refuse only lethal cells: with a 0.2 m local inflation every cell near an
            # obstacle is inscribed (253). The robot keeps turning while it brakes, so every heading it can
            # reach before it stops after this command is checked (at 0.8 rad/s and 1 rad/s², 0.36 rad), not
            # just the next few: stopping on the last free heading turned it into the obstacle.
            w_next = min(max(w, 0.0) + self.acc_lim_theta * self.dt, s.rotate_speed)
            reach = w_next * self.dt + w_next * w_next / (2.0 * self.acc_lim_theta)
            n = max(4, int(math.ceil(reach / step)) + 1)
            blocked = any(footprint_cost(costmap, Pose(pose.x, pose.y, pose.yaw + k * step), footprint) >= LETHAL
                          for k in range(1, n + 1))
            if self._turned >= s.rotate_angle or blocked:
                self.done = True
                return Twist()
            self._turned += step
            return Twist(0.0, s.rotate_speed)
        if self.stage is RecoveryStage.BACK_UP:
            moved = self.start_pose.distance_to(pose)
            remaining = max(0.0, s.back_up_distance - moved)
            # backing up straight, only the rear edge sweeps new ground: the side edges slide along
            # themselves. So a robot already grazing an obstacle at its side can still back away.
            blocked = rear_sweep_cost(costmap, pose, footprint, remaining + 0.05) >= LETHAL
            too_long = self._elapsed > 3.0 * s.back_up_distance / s.back_up_speed
            if moved >= s.back_up_distance or too_long or blocked:
                self.done = True
                return Twist()
            return Twist(-s.back_up_speed, 0.0)
        self.done = True
        return Twist()
