"""Recovery behaviours: clears act on named obstacle layers only; rotate_recovery turns a full circle or gives up."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxnav.nav.costmap import FREE_SPACE, LETHAL, Costmap2D, LocalCostmap, LocalCostmapSettings
from ctxnav.nav.recovery import (
    CLEAR_TYPE,
    ROTATE_TYPE,
    ClearCostmapSettings,
    RecoveryRun,
    RecoverySpec,
    footprint_cost,
)
from ctxnav.sim.lidar import Scan
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose

FP = Footprint.rectangle(0.6, 0.4)


def _two_returns() -> Scan:
    """Returns at 0.5 m (inside any reset square) and 2.0 m (outside a 3 m one) straight ahead and behind."""
    return Scan(np.array([0.5, 2.0]), 0.0, math.pi, 0.05, 25.0)


def _sensed(name: str = "obstacles_layer") -> LocalCostmap:
    local = LocalCostmap(LocalCostmapSettings(obstacle_layer_name=name, obstacle_range_m=2.5), footprint=FP)
    local.update(Pose(0.0, 0.0, 0.0), _two_returns())
    return local


def _lethal_at(local: LocalCostmap, x: float, y: float) -> bool:
    col, row = local.costmap.world_to_cell(x, y)
    return bool((local.costmap.costs[row - 1:row + 2, col - 1:col + 2] == LETHAL).any())


def _clear(local: LocalCostmap, reset_distance: float, names: tuple[str, ...]) -> RecoveryRun:
    spec = RecoverySpec("conservative_reset", CLEAR_TYPE,
                        ClearCostmapSettings(reset_distance_m=reset_distance, layer_names=names))
    run = RecoveryRun(spec, lambda: Pose(0.0, 0.0, 0.0), local_costmap=local, global_costmap=None, footprint=FP)
    local.update(Pose(0.0, 0.0, 0.0), None)
    return run


def test_the_default_clear_matches_no_layer_of_the_paper_s_costmaps() -> None:
    local = _sensed()
    before = local.costmap.costs.copy()
    run = _clear(local, 3.0, ("obstacles",))
    assert run.done and run.outcome == "no_matching_layer"
    np.testing.assert_array_equal(local.costmap.costs, before)


def test_conservative_reset_clears_outside_the_square_on_a_named_layer() -> None:
    local = _sensed()
    assert _lethal_at(local, 0.5, 0.0) and _lethal_at(local, -2.0, 0.0)
    run = _clear(local, 3.0, ("obstacles_layer",))
    assert run.outcome == "cleared"
    assert _lethal_at(local, 0.5, 0.0)  # inside the 3 × 3 m square: kept
    assert not _lethal_at(local, -2.0, 0.0)  # outside: reset (to unknown, which reads as free)
    col, row = local.costmap.world_to_cell(-2.0, 0.0)
    assert local.costmap.costs[row, col] == FREE_SPACE


def test_aggressive_reset_keeps_only_the_small_square() -> None:
    local = _sensed("obstacles")
    _clear(local, 4 * 0.1, ("obstacles",))  # a 0.4 m square: the return at 0.5 m lies outside
    assert not _lethal_at(local, 0.5, 0.0) and not _lethal_at(local, -2.0, 0.0)


def _rotate(costmap: Costmap2D, yaw0: float = 0.0) -> tuple[RecoveryRun, list[float]]:
    """Run rotate_recovery on a fixed costmap, integrating its commands at 20 Hz; return the run and the rates."""
    state = {"pose": Pose(2.5, 2.5, yaw0)}

    class _Local:
        def __init__(self, cm: Costmap2D) -> None:
            self.costmap = cm

    run = RecoveryRun(RecoverySpec("rotate_recovery", ROTATE_TYPE), lambda: state["pose"],
                      local_costmap=_Local(costmap), global_costmap=None, footprint=FP)
    rates = []
    for _ in range(400):
        cmd = run.step()
        if run.done:
            break
        rates.append(cmd.w)
        p = state["pose"]
        state["pose"] = Pose(p.x, p.y, p.yaw + cmd.w * 0.05)
    return run, rates


def test_rotate_recovery_turns_a_full_circle_in_free_space() -> None:
    run, rates = _rotate(Costmap2D(np.zeros((100, 100), np.uint8), 0.05, 0.0, 0.0))
    assert run.outcome == "rotated"
    turned = sum(rates) * 0.05
    assert 2 * math.pi - 0.1 - 0.06 <= turned <= 2 * math.pi + 0.06
    assert max(rates) == pytest.approx(1.0) and min(rates) >= 0.4  # max_rotational_vel, min_in_place


def test_rotate_recovery_gives_up_when_any_remaining_heading_collides() -> None:
    costs = np.zeros((100, 100), np.uint8)
    costs[50, 57] = LETHAL  # 0.35 m ahead: clear of the front edge (0.3 m), inside the corners' 0.36 m sweep
    run, rates = _rotate(Costmap2D(costs, 0.05, 0.0, 0.0))
    assert run.outcome == "blocked" and rates == []


def test_footprint_cost_is_negative_on_lethal_unknown_or_off_grid() -> None:
    cm = Costmap2D(np.zeros((100, 100), np.uint8), 0.05, 0.0, 0.0)
    assert footprint_cost(cm, Pose(2.5, 2.5, 0.0), FP) == 0
    cm.costs[54, 50] = LETHAL  # the cell of y = 2.7 (the left edge), x = 2.5
    assert footprint_cost(cm, Pose(2.5, 2.5, 0.0), FP) == -1
    cm.costs[54, 50] = 255
    assert footprint_cost(cm, Pose(2.5, 2.5, 0.0), FP) == -1
    assert footprint_cost(cm, Pose(0.1, 2.5, 0.0), FP) == -1
