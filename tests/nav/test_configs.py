"""Planner configurations: the 16 shipped ones, user files, errors, the planner registry."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from ctxnav.nav.configs import (
    PlannerConfiguration,
    get_configuration,
    load_configurations,
    make_planner,
    planner_config,
)
from ctxnav.nav.dwa import DWAParams, DWAPlanner
from ctxnav.nav.errors import ConfigError
from ctxnav.nav.planner import LocalPlanner
from ctxnav.world.robot import default_robot

NAMES = [f"{p}_{v}_{a}_{b}" for p, v, a, b in itertools.product(("dwa", "teb"), ("v1", "v2"), ("a0", "a1"),
                                                                  ("b0", "b1"))]


def test_the_sixteen_configurations_follow_the_replication():
    configs = load_configurations()
    assert sorted(configs) == sorted(NAMES)
    for name in NAMES:
        kind, v, a, b = name.split("_")
        cfg = planner_config(configs[name])
        assert configs[name].planner == kind
        assert cfg.max_vel_x == {"v1": 0.8, "v2": 0.6}[v]
        assert (cfg.max_vel_theta, cfg.acc_lim_x, cfg.acc_lim_theta) == (1.0, 1.0, 1.0)
        if kind == "dwa":
            assert isinstance(cfg, DWAParams)
            assert cfg.sim_time == {"a0": 1.0, "a1": 1.7}[a]
            assert cfg.scaling_speed == {"b0": 1.0, "b1": 0.25}[b]
            assert (cfg.vx_samples, cfg.vth_samples, cfg.max_vel_trans) == (5, 10, 1.0)
            assert (cfg.path_distance_bias, cfg.goal_distance_bias) == (32.0, 24.0)
            assert (cfg.min_vel_trans, cfg.min_vel_x) == (0.0, -1.0)
        else:
            assert cfg.weight_obstacle == {"a0": 50.0, "a1": 80.0}[a]
            assert cfg.inflation_dist == {"b0": 0.3, "b1": 0.4}[b]
            assert cfg.min_obstacle_dist == 0.3


@pytest.mark.parametrize("name", ["dwa_v1_a0_b0", "teb_v2_a1_b1"])
def test_make_planner_builds_each_kind(name):
    # the DWA planner takes the robot description; each planner also builds its own default robot
    robot = default_robot() if name.startswith("dwa") else None
    planner = make_planner(load_configurations()[name], robot)
    assert isinstance(planner, LocalPlanner) and planner.name == name.split("_")[0]
    if name.startswith("dwa"):
        assert isinstance(planner, DWAPlanner) and planner.config.sim_time == 1.0
        unpadded = make_planner(load_configurations()[name], robot, footprint_padding=0.0)
        assert abs(unpadded.footprint).max() == 0.525


def test_configuration_is_frozen():
    conf = load_configurations()["dwa_v1_a0_b0"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        conf.name = "x"  # type: ignore[misc]
    with pytest.raises(TypeError):
        conf.params["max_vel_x"] = 2.0  # type: ignore[index]


def test_user_files_add_and_override(tmp_path):
    first = tmp_path / "mine.yaml"
    first.write_text("version: 1\nconfigurations:\n"
                     "  dwa_v1_a0_b0: {planner: dwa, params: {max_vel_x: 0.3}}\n"
                     "  dwa_slow: {planner: dwa, params: {max_vel_x: 0.2, vx_samples: 3}}\n")
    second = tmp_path / "later.yaml"
    second.write_text("version: 1\nconfigurations:\n  dwa_slow: {planner: dwa}\n")
    configs = load_configurations([first, second])
    assert len(configs) == 17
    assert planner_config(configs["dwa_v1_a0_b0"]).max_vel_x == 0.3
    assert planner_config(configs["dwa_v1_a0_b0"]).sim_time == 1.7     # replaced whole, not merged
    assert planner_config(configs["dwa_slow"]) == DWAParams()           # the later file wins
    assert configs["dwa_slow"].source == str(second)


def test_unknown_configuration_lists_known_names():
    configs = load_configurations()
    with pytest.raises(ConfigError, match=r"unknown configuration 'dwa_v3' \(known: dwa_v1_a0_b0, .*teb_v2_a1_b1\)"):
        get_configuration("dwa_v3", configs)
    assert get_configuration("teb_v1_a0_b0", configs).planner == "teb"


@pytest.mark.parametrize(("body", "match"), [
    ("version: 1\nconfigurations:\n  c1: {planner: dwa, params: {max_vel_x: fast}}\n",
     r"bad\.yaml: configuration 'c1': field 'max_vel_x': Input should be a valid number"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa, params: {vx_samples: 0}}\n",
     r"bad\.yaml: configuration 'c1': field 'vx_samples': .*greater than or equal to 1"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa, params: {acc_lim_theta: 21}}\n",
     r"bad\.yaml: configuration 'c1': field 'acc_lim_theta': .*less than or equal to 20"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa, params: {max_speed: 1}}\n",
     r"bad\.yaml: configuration 'c1': field 'max_speed': Extra inputs are not permitted"),
    ("version: 1\nconfigurations:\n  c1: {planner: teb, params: {weight_obstacle: -1}}\n",
     r"bad\.yaml: configuration 'c1': field 'weight_obstacle': .*greater than or equal to 0"),
    ("version: 1\nconfigurations:\n  c1: {planner: mpc}\n",
     r"bad\.yaml: configuration 'c1': field 'planner': unknown planner 'mpc' \(known: dwa, teb\)"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa, params: [1, 2]}\n",
     r"configuration 'c1': field 'params': expected a mapping"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa, extra: 1}\n",
     r"configuration 'c1': unknown field 'extra'"),
    ("version: 1\nconfigurations:\n  c1: dwa\n", r"configuration 'c1': expected a mapping"),
    ("version: 1\nconfigurations:\n  bad name: {planner: dwa}\n", r"configuration name 'bad name' must be"),
    ("version: 2\nconfigurations:\n  c1: {planner: dwa}\n", r"bad\.yaml: field 'version': expected 1, got 2"),
    ("configurations:\n  c1: {planner: dwa}\n", r"field 'version': expected 1, got None"),
    ("version: 1\nconfigurations: {}\n", r"field 'configurations': expected a non-empty mapping"),
    ("version: 1\nconfigs: {}\n", r"unknown top-level field 'configs'"),
    ("- 1\n- 2\n", r"bad\.yaml: expected a mapping with 'version' and 'configurations'"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa\n", r"bad\.yaml: malformed YAML \(line \d+, column \d+\)"),
    ("version: 1\nconfigurations:\n  c1: {planner: dwa}\n  c1: {planner: teb}\n",
     r"bad\.yaml: malformed YAML \(line 4, column 3\): duplicate key 'c1'"),
])
def test_invalid_user_files_name_file_configuration_and_field(tmp_path, body, match):
    path = tmp_path / "bad.yaml"
    path.write_text(body)
    with pytest.raises(ConfigError, match=match):
        load_configurations([path])


def test_missing_user_file(tmp_path):
    with pytest.raises(ConfigError, match=r"nope\.yaml: cannot read configuration file"):
        load_configurations([tmp_path / "nope.yaml"])


def test_make_planner_rejects_unknown_kind_and_bad_params():
    with pytest.raises(ConfigError, match=r"configuration 'x': unknown planner 'rrt' \(known: dwa, teb\)"):
        make_planner(PlannerConfiguration("x", "rrt", {}))
    with pytest.raises(ConfigError, match=r"configuration 'y': field 'sim_time': Input should be greater than 0"):
        make_planner(PlannerConfiguration("y", "dwa", {"sim_time": -1}))
