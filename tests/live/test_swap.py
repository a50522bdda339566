"""The simulated robot's parameters and the swaps they ask for: Nav2's controller_server and move_base's servers."""

from __future__ import annotations

import pytest

from ctxnav.live import load_reconfiguration_map
from ctxnav.live.swap import ControllerParameters, MoveBaseParameters, match_configuration

DWA, TEB, MOVE_BASE = "/move_base/DWAPlannerROS", "/move_base/TebLocalPlannerROS", "/move_base"
TEB_PLUGIN = {"base_local_planner": "teb_local_planner/TebLocalPlannerROS"}
DWA_PLUGIN = {"base_local_planner": "dwa_local_planner/DWAPlannerROS"}


def params(mapping, config: str) -> dict:
    return dict(mapping.resolve(config).parameters.parameters)


# --- Nav2's controller_server -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def nav2():
    return load_reconfiguration_map("nav2")


def test_a_configurations_parameters_queue_its_swap(nav2) -> None:
    ticks = iter([1.0, 1.025])
    controller = ControllerParameters(nav2, "dwa_v1_a0_b0", clock=lambda: next(ticks))
    assert controller.node == "/controller_server" and "FollowPath.max_vel_x" in controller.values
    ok, config = controller.propose(params(nav2, "dwa_v2_a1_b0"))
    assert (ok, config) == (True, "dwa_v2_a1_b0")
    swap = controller.take_switch(3.5)
    assert swap is not None and swap.to_config == "dwa_v2_a1_b0" and swap.delay_s == 0.0
    assert controller.running == "dwa_v2_a1_b0"
    assert controller.applied[0].applied_wall_s - controller.applied[0].accepted_wall_s == pytest.approx(0.025)
    assert controller.take_switch(3.55) is None


def test_a_set_matching_no_configuration_is_refused_and_changes_nothing(nav2) -> None:
    controller = ControllerParameters(nav2, "dwa_v1_a0_b0")
    before = dict(controller.values)
    ok, reason = controller.propose({"FollowPath.max_vel_x": 0.123})
    assert not ok and "match no ctxnav dwa configuration" in reason
    assert controller.values == before and controller.take_switch(1.0) is None


def test_a_parameter_of_another_controller_is_refused(nav2) -> None:
    controller = ControllerParameters(nav2, "dwa_v1_a0_b0")
    ok, reason = controller.propose(params(nav2, "teb_v2_a1_b1"))
    assert not ok and "not a parameter of the dwa controller" in reason and "FollowPath.weight_obstacle" in reason


def test_configurations_nav2_cannot_tell_apart_resolve_to_the_running_one(nav2) -> None:
    # DWB has no scaling_speed: *_b0 and *_b1 of DWA set the same parameters
    same = params(nav2, "dwa_v2_a1_b1")
    assert same == params(nav2, "dwa_v2_a1_b0")
    assert match_configuration(nav2, "dwa", same, "dwa_v2_a1_b1") == "dwa_v2_a1_b1"
    assert match_configuration(nav2, "dwa", same, "dwa_v1_a0_b0") == "dwa_v2_a1_b0"  # first in the file


# --- move_base and its local planners' dynamic_reconfigure servers --------------------------------------


@pytest.fixture(scope="module")
def move_base():
    return load_reconfiguration_map("move_base")




def test_servers_are_the_planners_and_move_base(move_base) -> None:
    robot = MoveBaseParameters(move_base, "dwa_v1_a0_b0")
    nodes = robot.nodes()
    assert list(nodes) == [DWA, TEB, MOVE_BASE]
    assert nodes[DWA] == params(move_base, "dwa_v1_a0_b0") and nodes[MOVE_BASE] == DWA_PLUGIN
    # the planner not loaded holds the first configuration of its kind, as its plugin would read it
    assert nodes[TEB] == params(move_base, "teb_v1_a0_b0")


def test_a_running_planners_set_queues_its_swap(move_base) -> None:
    ticks = iter([1.0, 1.02])
    robot = MoveBaseParameters(move_base, "dwa_v1_a0_b0", clock=lambda: next(ticks))
    assert robot.propose(DWA, params(move_base, "dwa_v2_a1_b0")) == (True, "dwa_v2_a1_b0")
    swap = robot.take_switch(2.5)
    assert swap is not None and swap.to_config == "dwa_v2_a1_b0" and robot.running == "dwa_v2_a1_b0"
    assert robot.applied[0].applied_wall_s - robot.applied[0].accepted_wall_s == pytest.approx(0.02)
    assert robot.take_switch(2.55) is None


def test_the_other_planner_swaps_in_only_when_move_base_selects_it(move_base) -> None:
    robot = MoveBaseParameters(move_base, "dwa_v1_a0_b0")
    assert robot.propose(TEB, params(move_base, "teb_v2_a1_b1")) == (True, "teb_v2_a1_b1")
    assert robot.take_switch(1.0) is None  # move_base still runs DWA
    assert robot.propose(MOVE_BASE, TEB_PLUGIN) == (True, "teb_v2_a1_b1")
    assert robot.take_switch(1.05).to_config == "teb_v2_a1_b1"
    # back to DWA: the DWA server kept its parameters
    assert robot.propose(MOVE_BASE, DWA_PLUGIN) == (True, "dwa_v1_a0_b0")
    assert robot.take_switch(1.1).to_config == "dwa_v1_a0_b0"


def test_sets_matching_no_configuration_are_refused_and_change_nothing(move_base) -> None:
    robot = MoveBaseParameters(move_base, "dwa_v1_a0_b0")
    before = robot.nodes()
    ok, reason = robot.propose(DWA, {"max_vel_x": 0.123})
    assert not ok and "match no ctxnav dwa configuration" in reason
    ok, reason = robot.propose(DWA, {"weight_obstacle": 50.0})
    assert not ok and "not a parameter of the dwa planner: weight_obstacle" in reason
    ok, reason = robot.propose(MOVE_BASE, {"base_local_planner": "eband_local_planner/EBandPlannerROS"})
    assert not ok and "selects no planner this robot has" in reason
    ok, reason = robot.propose("/amcl", {"x": 1.0})
    assert not ok and "/amcl: not a reconfigurable node" in reason
    assert robot.nodes() == before and robot.take_switch(1.0) is None and len(robot.refused) == 4
