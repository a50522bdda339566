"""The move_base stand-in's dynamic_reconfigure config type (no ROS needed; the swaps: tests/live/test_swap.py)."""

from __future__ import annotations

import math

import pytest

from ctxnav.ros1.sim import config_type

pytestmark = pytest.mark.ros1


def test_config_type_has_a_typed_parameter_per_value() -> None:
    t = config_type({"max_vel_x": 0.5, "vx_samples": 5, "flag": True, "base_local_planner": "a/B"})
    types = {p["name"]: p["type"] for p in t.config_description["parameters"]}
    assert types == {"max_vel_x": "double", "vx_samples": "int", "flag": "bool", "base_local_planner": "str"}
    assert t.defaults["vx_samples"] == 5 and t.max["max_vel_x"] == math.inf and t.min["vx_samples"] == -(2**31)
