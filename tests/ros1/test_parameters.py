"""The move_base stand-in's dynamic_reconfigure parameters and the swaps they ask for (no ROS needed)."""

from __future__ import annotations

import math

import pytest

from ctxnav.live import load_reconfiguration_map
from ctxnav.ros1.node import same_value
from ctxnav.ros1.sim import MoveBaseParameters, config_type

pytestmark = pytest.mark.ros1
DWA, TEB, MOVE_BASE = "/move_base/DWAPlannerROS", "/move_base/TebLocalPlannerROS", "/move_base"
TEB_PLUGIN = {"base_local_planner": "teb_local_planner/TebLocalPlannerROS"}
DWA_PLUGIN = {"base_local_planner": "dwa_local_planner/DWAPlannerROS"}


@pytest.fixture(scope="module")
def move_base():
    return load_reconfiguration_map("move_base")


def params(mapping, config: str) -> dict:
    return dict(mapping.resolve(config).parameters.parameters)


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


def test_config_type_has_a_typed_parameter_per_value() -> None:
    t = config_type({"max_vel_x": 0.5, "vx_samples": 5, "flag": True, "base_local_planner": "a/B"})
    types = {p["name"]: p["type"] for p in t.config_description["parameters"]}
    assert types == {"max_vel_x": "double", "vx_samples": "int", "flag": "bool", "base_local_planner": "str"}
    assert t.defaults["vx_samples"] == 5 and t.max["max_vel_x"] == math.inf and t.min["vx_samples"] == -(2**31)


@pytest.mark.parametrize(("answer", "asked", "same"), [(0.30000000000000004, 0.3, True), (0.31, 0.3, False),
                                                      (5, 5, True), (1, True, False), ("a/B", "a/B", True),
                                                      (None, 0.3, False)])
def test_a_servers_answer_matches_the_request_up_to_rounding(answer, asked, same) -> None:
    assert same_value(answer, asked) is same
