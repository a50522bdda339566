"""Differential-drive robot: state and the kinematic step under a robot description's limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ctxnav.world.geometry import Pose, wrap_angle
from ctxnav.world.robot import RobotLimits


@dataclass(frozen=True, slots=True)
class Twist:
    """A velocity command or measurement: linear m/s along x, angular rad/s about z."""

    v: float = 0.0
    w: float = 0.0


@dataclass(frozen=True, slots=True)
class RobotState:
    """Pose and measured velocity of the robot at one instant."""

    pose: Pose
    v: float = 0.0
    w: float = 0.0


def step_diff_drive(state: RobotState, cmd: Twist, spec: RobotLimits, dt: float) -> RobotState:
    """Advance the robot by ``dt`` seconds: clip the command to the limits, ramp by the accelerations, move."""
    dv = spec.acc_lim_x * dt
    dw = spec.acc_lim_theta * dt
    v = _clip(_clip(cmd.v, spec.min_vel_x, spec.max_vel_x), state.v - dv, state.v + dv)
    w = _clip(_clip(cmd.w, -spec.max_vel_theta, spec.max_vel_theta), state.w - dw, state.w + dw)
    return RobotState(integrate_unicycle(state.pose, v, w, dt), v, w)


def _clip(value: float, lo: float, hi: float) -> float:
    """Return ``min(max(value, lo), hi)`` (the same value, NaN and signed zero included, without two calls)."""
    if lo > value:
        value = lo
    if hi < value:
        value = hi
    return value


def integrate_unicycle(pose: Pose, v: float, w: float, dt: float) -> Pose:
    """Move a pose along the exact arc of constant (v, w) for dt seconds."""
    yaw = pose.yaw
    if abs(w) < 1e-9:
        return Pose(pose.x + v * dt * math.cos(yaw), pose.y + v * dt * math.sin(yaw), yaw)
    new_yaw = yaw + w * dt
    r = v / w
    return Pose(pose.x + r * (math.sin(new_yaw) - math.sin(yaw)),
                pose.y - r * (math.cos(new_yaw) - math.cos(yaw)), wrap_angle(new_yaw))
