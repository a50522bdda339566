"""A*/Dijkstra global planner on costmaps: gaps, cheap cells, errors, plan shape, blocked plans."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctxnav.nav.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap2D, GlobalCostmap
from ctxnav.nav.errors import NavError, PlannerError
from ctxnav.nav.global_planner import GlobalPlanner, GlobalPlannerSettings, plan_is_blocked
from ctxnav.nav.planner import GlobalPlan
from ctxnav.world.geometry import Pose
from ctxnav.world.occupancy import FREE, OCCUPIED, OccupancyMap
from ctxnav.world.store import build_store_map

RES = 0.05


def _wall_map(gap: tuple[float, float] | None) -> Costmap2D:
    """A 4 × 4 m room split by a wall at x = 2 m, open where y lies in ``gap``."""
    data = np.full((80, 80), FREE, dtype=np.int8)
    data[:, 39:41] = OCCUPIED
    if gap is not None:
        data[int(gap[0] / RES):int(gap[1] / RES), 39:41] = FREE
    return GlobalCostmap(OccupancyMap(data=data, resolution=RES)).costmap


def _cells(plan: GlobalPlan, costmap: Costmap2D) -> np.ndarray:
    cols, rows = costmap.world_to_cell(plan.xy[:, 0], plan.xy[:, 1])
    return costmap.costs[rows, cols]


def test_path_avoids_the_wall_and_uses_the_gap() -> None:
    costmap = _wall_map(gap=(3.0, 3.8))
    plan = GlobalPlanner().plan(Pose(0.5, 0.5), Pose(3.5, 0.5, 1.0), costmap)
    at_wall = plan.xy[np.abs(plan.xy[:, 0] - 2.0) < 0.05]
    assert len(at_wall) > 0 and np.all((at_wall[:, 1] > 3.0) & (at_wall[:, 1] < 3.8))
    assert np.all(_cells(plan, costmap) < INSCRIBED)


def test_plan_shape_start_goal_spacing_and_yaw() -> None:
    costmap = _wall_map(gap=(3.0, 3.8))
    start, goal = Pose(0.52, 0.61, 2.0), Pose(3.47, 0.33, -1.2)
    plan = GlobalPlanner().plan(start, goal, costmap, stamp_s=4.5)
    assert plan.stamp_s == 4.5
    assert plan.poses[0, :2].tolist() == [0.52, 0.61]
    assert plan.poses[-1].tolist() == [3.47, 0.33, -1.2]
    step = np.hypot(*np.diff(plan.xy, axis=0).T)
    assert np.all(np.abs(step - RES) < 0.01)
    heading = np.arctan2(*np.diff(plan.xy, axis=0).T[::-1])
    assert np.allclose(plan.poses[:-1, 2], heading)
    turn = np.abs(np.angle(np.exp(1j * np.diff(plan.poses[:-1, 2]))))
    assert turn.max() < 0.35  # smoothed: no 45° staircase steps


def test_prefers_lower_cost_cells() -> None:
    costs = np.zeros((60, 100), dtype=np.uint8)
    costs[10:50, 30:70] = 200  # expensive but passable block on the straight line
    costmap = Costmap2D(costs, RES, 0.0, 0.0)
    plan = GlobalPlanner().plan(Pose(0.5, 1.5), Pose(4.5, 1.5), costmap)
    assert np.all(_cells(plan, costmap) == 0)  # goes around: 2 × 1 m detour beats 2 m at 210 per cell
    costs[:, 30:70] = 200  # no way around: crosses the block
    plan = GlobalPlanner().plan(Pose(0.5, 1.5), Pose(4.5, 1.5), costmap)
    assert np.any(_cells(plan, costmap) == 200)


def test_unknown_cells_are_allowed_or_blocked_by_the_flag() -> None:
    costs = np.zeros((40, 80), dtype=np.uint8)
    costs[:, 38:42] = NO_INFORMATION
    costmap = Costmap2D(costs, RES, 0.0, 0.0)
    plan = GlobalPlanner().plan(Pose(0.5, 1.0), Pose(3.5, 1.0), costmap)
    assert np.any(_cells(plan, costmap) == NO_INFORMATION)
    with pytest.raises(PlannerError, match="walled off"):
        GlobalPlanner(GlobalPlannerSettings(allow_unknown=False)).plan(Pose(0.5, 1.0), Pose(3.5, 1.0), costmap)


def test_walled_off_goal_raises() -> None:
    costmap = _wall_map(gap=None)
    with pytest.raises(PlannerError, match=r"no path from start \(0.50, 0.50\) to goal \(3.50, 0.50\).*walled off"):
        GlobalPlanner().plan(Pose(0.5, 0.5), Pose(3.5, 0.5), costmap)
    assert issubclass(PlannerError, NavError)


@pytest.mark.parametrize(("start", "goal", "what"), [
    (Pose(-0.1, 0.5), Pose(3.5, 0.5), "start"),
    (Pose(0.5, 0.5), Pose(3.5, 4.2), "goal"),
])
def test_off_map_start_or_goal_raises(start: Pose, goal: Pose, what: str) -> None:
    with pytest.raises(PlannerError, match=rf"{what} .* is outside the costmap \(x in \[0.00, 4.00\]"):
        GlobalPlanner().plan(start, goal, _wall_map(gap=(3.0, 3.8)))


def test_non_finite_pose_raises() -> None:
    with pytest.raises(PlannerError, match=r"start .* not a finite position"):
        GlobalPlanner().plan(Pose(math.nan, 0.5), Pose(3.5, 0.5), _wall_map(gap=(3.0, 3.8)))


def test_goal_in_obstacle_raises_or_uses_tolerance() -> None:
    costmap = _wall_map(gap=(3.0, 3.8))
    with pytest.raises(PlannerError, match=r"goal \(2.00, 1.00\) lies in an obstacle .*cost 254"):
        GlobalPlanner().plan(Pose(0.5, 0.5), Pose(2.0, 1.0), costmap)
    plan = GlobalPlanner(GlobalPlannerSettings(goal_tolerance_m=0.5)).plan(Pose(0.5, 0.5), Pose(2.0, 1.0, 0.3),
                                                                        costmap)
    end = plan.poses[-1]
    assert costmap.cost_at(end[0], end[1]) < INSCRIBED and math.hypot(end[0] - 2.0, end[1] - 1.0) <= 0.5
    assert end[2] == 0.3


def test_start_next_to_a_wall_still_plans() -> None:
    costmap = _wall_map(gap=(3.0, 3.8))
    start = Pose(1.85, 0.5)  # 0.1 m from the wall face: inscribed
    assert costmap.cost_at(start.x, start.y) == INSCRIBED
    plan = GlobalPlanner().plan(start, Pose(0.5, 2.0), costmap)
    assert plan.poses[0, :2].tolist() == [1.85, 0.5]
    assert np.all(_cells(plan, costmap)[10:] < INSCRIBED)
    assert not plan_is_blocked(plan, costmap, 2.0)


def test_astar_and_dijkstra_find_equally_long_paths() -> None:
    costmap = _wall_map(gap=(3.0, 3.8))
    start, goal = Pose(0.5, 0.5), Pose(3.5, 0.5)
    astar = GlobalPlanner()
    dijkstra = GlobalPlanner(GlobalPlannerSettings(use_dijkstra=True))
    a = astar.plan(start, goal, costmap)
    d = dijkstra.plan(start, goal, costmap)
    length = [float(np.hypot(*np.diff(p.xy, axis=0).T).sum()) for p in (a, d)]
    assert length[0] == pytest.approx(length[1], rel=0.03)
    assert astar.last_expanded < dijkstra.last_expanded


def test_store_plan_stays_clear_and_buffers_are_reused() -> None:
    costmap = GlobalCostmap(build_store_map()).costmap
    planner = GlobalPlanner()
    for _ in range(2):
        plan = planner.plan(Pose(0.0, 0.0), Pose(21.0, 0.0), costmap)
        assert np.all(_cells(plan, costmap) < INSCRIBED)
        assert np.abs(plan.xy[:, 1]).max() < 0.1
    side = planner.plan(Pose(0.0, 0.0), Pose(11.0, 8.0), costmap)
    assert np.all(_cells(side, costmap) < INSCRIBED)


def test_plan_is_blocked_by_an_obstacle_ahead_only() -> None:
    costs = np.zeros((40, 100), dtype=np.uint8)
    costmap = Costmap2D(costs, RES, 0.0, 0.0)
    plan = GlobalPlanner().plan(Pose(0.5, 1.0), Pose(4.5, 1.0), costmap)
    assert not plan_is_blocked(plan, costmap, 2.0)
    costs[20, 40] = LETHAL  # at x = 2.0..2.05 m on the plan, 1.5 m ahead
    assert plan_is_blocked(plan, costmap, 2.0)
    assert not plan_is_blocked(plan, costmap, 1.0)
    # past the robot: no longer ahead
    assert not plan_is_blocked(plan, costmap, 2.0, robot_xy=(3.0, 1.0))
    costs[20, 40] = INSCRIBED
    assert plan_is_blocked(plan, costmap, 2.0)
