"""move_base's recovery behaviours: clear the costmaps (conservative, aggressive) and rotate in place.

As ``clear_costmap_recovery/src/clear_costmap_recovery.cpp`` and ``rotate_recovery/src/rotate_recovery.cpp``
(navigation 1.16). There is no back-up behaviour: move_base's default list is conservative reset, rotate
recovery, aggressive reset, rotate recovery (the rotations only with ``clearing_rotation_allowed``).

The clears act only on obstacle layers whose name (after the last '/') is in ``layer_names``
(ROS default ``["obstacles"]``). The paper's costmaps name their obstacle layer ``obstacles_layer``, so
with the defaults both clears change nothing, as in the paper's runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numba as nb
from pydantic import BaseModel, ConfigDict, Field

from ctxnav.nav.costmap import Costmap2D
from ctxnav.sim.robot import Twist
from ctxnav.world.footprint import Footprint, outline_cells, transform_polygon
from ctxnav.world.geometry import Pose, wrap_angle


@nb.njit(cache=True)
def _outline_cost(costs, origin_x, origin_y, res, vertices, x, y, yaw):
    """Return the highest cost under the footprint outline at (x, y, yaw), or -1 when a cell is lethal,
    unknown or off the grid (base_local_planner ``CostmapModel::footprintCost``)."""
    rows, cols = costs.shape
    cx = int(math.floor((x - origin_x) / res))
    cy = int(math.floor((y - origin_y) / res))
    if cx < 0 or cy < 0 or cx >= cols or cy >= rows:
        return -1
    cells = outline_cells(transform_polygon(vertices, x, y, yaw), origin_x, origin_y, res)
    worst = 0
    for k in range(cells.shape[0]):
        c = cells[k, 0]
        r = cells[k, 1]
        if c < 0 or r < 0 or c >= cols or r >= rows:
            return -1
        v = costs[r, c]
        if v >= 254:
            return -1
        worst = max(worst, int(v))
    return worst


@nb.njit(cache=True)
def _rotation_blocked(costs, origin_x, origin_y, res, vertices, x, y, yaw, dist_left, granularity):
    """Return whether some heading yaw + k·granularity < yaw + dist_left puts the footprint on a lethal cell."""
    sim = 0.0
    while sim < dist_left:
        if _outline_cost(costs, origin_x, origin_y, res, vertices, x, y, yaw + sim) < 0:
            return True
        sim += granularity
    return False


def footprint_cost(costmap: Costmap2D, pose: Pose, footprint: Footprint) -> int:
    """Return the highest cost under the footprint outline, or -1 on a lethal, unknown or off-grid cell."""
    return int(_outline_cost(costmap.costs, costmap.origin_x, costmap.origin_y, costmap.resolution,
                             footprint.vertices, pose.x, pose.y, pose.yaw))


class ClearCostmapSettings(BaseModel):
    """``clear_costmap_recovery`` parameters of one behaviour."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    # None: move_base's default for a reset without its own distance, 4 × the circumscribed radius
    reset_distance_m: float | None = Field(3.0, ge=0.0)
    layer_names: tuple[str, ...] = ("obstacles",)


class RotateSettings(BaseModel):
    """``rotate_recovery`` parameters (its defaults: it reads ``TrajectoryPlannerROS/acc_lim_th``, 3.2)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    sim_granularity_rad: float = Field(0.017, gt=0.0)
    acc_lim_theta: float = Field(3.2, gt=0.0)
    max_rotational_vel: float = Field(1.0, gt=0.0)
    min_in_place_rotational_vel: float = Field(0.4, ge=0.0)
    yaw_goal_tolerance_rad: float = Field(0.10, gt=0.0)


@dataclass(frozen=True, slots=True)
class RecoverySpec:
    """One entry of move_base's ``recovery_behaviors`` list: a name and a type with its parameters."""

    name: str
    type: str  # "clear_costmap_recovery/ClearCostmapRecovery" | "rotate_recovery/RotateRecovery"
    clear: ClearCostmapSettings = field(default_factory=ClearCostmapSettings)
    rotate: RotateSettings = field(default_factory=RotateSettings)


CLEAR_TYPE = "clear_costmap_recovery/ClearCostmapRecovery"
ROTATE_TYPE = "rotate_recovery/RotateRecovery"
RECOVERY_TYPES = (CLEAR_TYPE, ROTATE_TYPE)


def default_recoveries(*, conservative_reset_dist_m: float = 3.0, circumscribed_radius_m: float,
                       clearing_rotation_allowed: bool = True,
                       layer_names: tuple[str, ...] = ("obstacles",)) -> tuple[RecoverySpec, ...]:
    """Return move_base's default list (``MoveBase::loadDefaultRecoveryBehaviors``).

    The aggressive reset keeps the square of side 4 × the circumscribed radius around the robot.
    """
    cons = RecoverySpec("conservative_reset", CLEAR_TYPE, ClearCostmapSettings(
        reset_distance_m=conservative_reset_dist_m, layer_names=layer_names))
    aggr = RecoverySpec("aggressive_reset", CLEAR_TYPE, ClearCostmapSettings(
        reset_distance_m=4.0 * circumscribed_radius_m, layer_names=layer_names))
    rotate = RecoverySpec("rotate_recovery", ROTATE_TYPE)
    if clearing_rotation_allowed:
        return (cons, rotate, aggr, rotate)
    return (cons, aggr)


class RecoveryRun:
    """One behaviour running to completion, one velocity command per control cycle."""

    def __init__(self, spec: RecoverySpec, pose_now: Callable[[], Pose], *, local_costmap: Any,
                 global_costmap: Any | None, footprint: Footprint) -> None:
        """Start the behaviour where ``pose_now()`` puts the robot; a clear acts at once (``done`` is then True).

        Args:
            local_costmap, global_costmap: ``LocalCostmap`` / ``GlobalCostmap`` (anything with
                ``reset_layers`` and, for the local one, ``costmap``).
            footprint: the padded footprint the rotation checks.
        """
        self.spec = spec
        self.pose_now = pose_now
        self.local_costmap = local_costmap
        self.footprint = footprint
        pose = pose_now()
        self.done = False
        self.outcome = ""
        self._start_yaw = pose.yaw
        self._got_180 = False
        if spec.type == CLEAR_TYPE:
            hit = False
            for costmap in (local_costmap, global_costmap):
                if costmap is not None:
                    hit |= bool(costmap.reset_layers(pose, spec.clear.reset_distance_m, spec.clear.layer_names))
            self.outcome = "cleared" if hit else "no_matching_layer"
            self.done = True

    def step(self) -> Twist:
        """Return this cycle's command; sets ``done`` when the behaviour has finished or gave up."""
        if self.done:
            return Twist()
        pose = self.pose_now()
        local_costmap: Costmap2D = self.local_costmap.costmap
        s = self.spec.rotate
        yaw = pose.yaw
        if not self._got_180:
            to_180 = abs(wrap_angle(self._start_yaw + math.pi - yaw))
            dist_left = math.pi + to_180
            if to_180 < s.yaw_goal_tolerance_rad:
                self._got_180 = True
        if self._got_180:
            dist_left = abs(wrap_angle(self._start_yaw - yaw))
            if dist_left <= s.yaw_goal_tolerance_rad:
                self.done, self.outcome = True, "rotated"
                return Twist()
        cm = local_costmap
        if _rotation_blocked(cm.costs, cm.origin_x, cm.origin_y, cm.resolution, self.footprint.vertices, pose.x,
                             pose.y, yaw, dist_left, s.sim_granularity_rad):
            # rotate_recovery gives up as soon as any heading it still has to turn through is in collision
            self.done, self.outcome = True, "blocked"
            return Twist()
        vel = math.sqrt(2.0 * s.acc_lim_theta * dist_left)
        vel = min(max(vel, s.min_in_place_rotational_vel), s.max_rotational_vel)
        return Twist(0.0, vel)
