"""The simulated controller_server's parameter sets and the node's fallback choice (no ROS needed)."""

from __future__ import annotations

import pytest

from ctxnav.adapt import KnowledgeBase
from ctxnav.live import load_reconfiguration_map
from ctxnav.ros2.sim import ControllerParameters, match_configuration

pytestmark = pytest.mark.ros2


@pytest.fixture(scope="module")
def nav2():
    return load_reconfiguration_map("nav2")


def params(nav2, config: str) -> dict:
    return dict(nav2.resolve(config).parameters.parameters)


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


def test_fallback_is_the_safest_design_not_refused() -> None:
    from ctxnav.ros2.node import safest_fallback

    kb = KnowledgeBase.from_estimates({"a": {"safety": 0.5, "performance": 1.0}, "b": {"safety": 0.9,
                                       "performance": 0.2}, "c": {"safety": 0.7, "performance": 0.5}})
    assert safest_fallback(kb, ["a", "b", "c"], set()) == "b"
    assert safest_fallback(kb, ["a", "b", "c"], {"b"}) == "c"
    assert safest_fallback(kb, ["a"], {"a"}) is None
    assert safest_fallback(None, ["a"], set()) is None
