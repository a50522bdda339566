"""Recovery behaviours: rotate and back up refuse lethal cells, a robot grazing a wall can still back away."""

from __future__ import annotations

import numpy as np

from ctxnav.nav.costmap import LETHAL, Costmap2D
from ctxnav.nav.recovery import (
    RecoveryBehaviour,
    RecoverySettings,
    RecoveryStage,
    footprint_cost,
    rear_sweep_cost,
)
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose

FP = Footprint.rectangle(0.40, 0.55)  # centred on base_link


def grid_with(cells: list[tuple[int, int]]) -> Costmap2D:
    costs = np.zeros((100, 100), dtype=np.uint8)
    for col, row in cells:
        costs[row, col] = LETHAL
    return Costmap2D(costs, 0.05, 0.0, 0.0)


def test_footprint_cost_sees_a_lethal_cell_under_the_outline():
    # robot at (2.5, 2.5) facing +x: its left edge is the line y = 2.775
    cm = grid_with([(50, 55)])  # the cell spanning y in [2.75, 2.80]
    assert footprint_cost(cm, Pose(2.5, 2.5, 0.0), FP) == LETHAL
    assert footprint_cost(cm, Pose(2.5, 2.4, 0.0), FP) == 0


def test_back_up_sweeps_only_the_rear_edge():
    side = grid_with([(50, 55)])  # grazing the left side
    assert rear_sweep_cost(side, Pose(2.5, 2.5, 0.0), FP, 0.35) == 0
    behind = grid_with([(col, row) for col in (42, 43) for row in range(45, 56)])  # a wall 0.2 m behind the rear
    assert rear_sweep_cost(behind, Pose(2.5, 2.5, 0.0), FP, 0.35) == LETHAL
    b = RecoveryBehaviour(RecoveryStage.BACK_UP, RecoverySettings(), Pose(2.5, 2.5, 0.0), 0.05)
    assert b.command(Pose(2.5, 2.5, 0.0), behind, FP).v == 0.0 and b.done
    b = RecoveryBehaviour(RecoveryStage.BACK_UP, RecoverySettings(), Pose(2.5, 2.5, 0.0), 0.05)
    cmd = b.command(Pose(2.5, 2.5, 0.0), side, FP)
    assert cmd.v < 0.0 and not b.done
    # done after backing up the set distance
    assert b.command(Pose(2.19, 2.5, 0.0), side, FP).v == 0.0 and b.done


def test_rotate_turns_a_full_circle_in_free_space_and_stops_before_a_corner_hits():
    free = grid_with([])
    settings = RecoverySettings(rotate_speed=1.0)
    b = RecoveryBehaviour(RecoveryStage.ROTATE, settings, Pose(2.5, 2.5, 0.0), 0.05)
    yaw, cycles = 0.0, 0
    while not b.done and cycles < 1000:
        cmd = b.command(Pose(2.5, 2.5, yaw), free, FP)
        yaw += cmd.w * 0.05
        cycles += 1
    assert abs(yaw - 2 * np.pi) < 0.06
    # a cell just outside the front-left corner: turning left swings the corner into it
    near = grid_with([(53, 56)])  # the corner passes (2.657, 2.802) after 0.15 rad
    b = RecoveryBehaviour(RecoveryStage.ROTATE, settings, Pose(2.5, 2.5, 0.0), 0.05)
    assert footprint_cost(near, Pose(2.5, 2.5, 0.0), FP) == 0
    assert b.command(Pose(2.5, 2.5, 0.0), near, FP).w == 0.0 and b.done


def test_rotate_stops_early_enough_to_brake_before_a_corner_hits():
    # the robot only slows down at acc_lim_theta: at 1 rad/s and 1 rad/s² it turns 0.5 rad more after the stop
    # command, so the behaviour must look that far ahead (it used to check 4 steps, 0.2 rad, and turned into it)
    cm = grid_with([(47, 56)])  # centre (2.375, 2.825): the front-left corner reaches it after about 1 rad
    settings = RecoverySettings(rotate_speed=1.0)
    b = RecoveryBehaviour(RecoveryStage.ROTATE, settings, Pose(2.5, 2.5, 0.0), 0.05, acc_lim_theta=1.0)
    yaw, w, dt = 0.0, 0.0, 0.05
    for _ in range(400):
        target = 0.0 if b.done else b.command(Pose(2.5, 2.5, yaw), cm, FP, w=w).w
        w = min(max(target, w - dt), w + dt)  # the robot follows the command at 1 rad/s²
        yaw += w * dt
        assert footprint_cost(cm, Pose(2.5, 2.5, yaw), FP) < LETHAL, yaw
        if b.done and w == 0.0:
            break
    assert b.done and w == 0.0 and 0.3 < yaw < 1.2
