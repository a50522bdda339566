"""Reconfiguration maps: the shipped move_base and Nav2 defaults, and one-line errors naming file and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from ctxnav.live import LiveError, load_reconfiguration_map
from ctxnav.live.reconfig_map import packaged_map_path
from ctxnav.nav.configs import load_configurations

DWA_PARAMS = {"max_vel_x", "sim_time", "scaling_speed", "vx_samples", "vth_samples", "path_distance_bias",
              "goal_distance_bias", "min_vel_trans", "min_vel_x", "max_vel_trans", "max_vel_theta", "acc_lim_x",
              "acc_lim_theta"}


def test_move_base_map_sets_every_parameter_under_its_ros_name() -> None:
    m = load_reconfiguration_map("move_base")
    assert set(m.configs) == set(load_configurations())
    dwa = m.resolve("dwa_v2_a1_b1")
    assert dwa.parameters.node == "/move_base/DWAPlannerROS" and set(dwa.parameters.parameters) == DWA_PARAMS
    assert (dwa.parameters.parameters["max_vel_x"], dwa.parameters.parameters["sim_time"],
            dwa.parameters.parameters["scaling_speed"]) == (0.6, 1.7, 0.25)
    assert dict(dwa.select.parameters) == {"base_local_planner": "dwa_local_planner/DWAPlannerROS"}
    teb = m.resolve("teb_v1_a1_b1")
    assert teb.parameters.node == "/move_base/TebLocalPlannerROS" and teb.unmapped == ()
    assert (teb.parameters.parameters["weight_obstacle"], teb.parameters.parameters["inflation_dist"]) == (80.0, 0.4)
    assert [s.node for s in m.steps("teb_v1_a1_b1", "dwa_v2_a1_b1")] == ["/move_base/TebLocalPlannerROS",
                                                                          "/move_base"]
    assert [s.node for s in m.steps("dwa_v1_a0_b0", "dwa_v2_a1_b1")] == ["/move_base/DWAPlannerROS"]
    assert [s.node for s in m.steps("dwa_v1_a0_b0", None)] == ["/move_base/DWAPlannerROS", "/move_base"]


def test_nav2_map_uses_dwb_names_and_lists_what_has_no_equivalent() -> None:
    m = load_reconfiguration_map("nav2")
    dwa = m.resolve("dwa_v1_a0_b0")
    p = dwa.parameters.parameters
    assert dwa.parameters.node == "/controller_server" and dwa.select is None
    assert dwa.unmapped == ("scaling_speed",)
    # DWA's sampling and limits under DWB's names; braking limits as DWB's negative decelerations
    assert (p["FollowPath.max_vel_x"], p["FollowPath.max_speed_xy"], p["FollowPath.min_speed_xy"]) == (0.8, 1.0, 0.0)
    assert (p["FollowPath.vx_samples"], p["FollowPath.vtheta_samples"], p["FollowPath.sim_time"]) == (5, 10, 1.0)
    assert (p["FollowPath.acc_lim_x"], p["FollowPath.decel_lim_x"], p["FollowPath.decel_lim_theta"]) == (1.0, -1.0,
                                                                                                        -1.0)
    # resolution · bias at Nav2's 0.05 m: 0.05 · 32 and 0.05 · 24
    assert p["FollowPath.PathDist.scale"] == p["FollowPath.PathAlign.scale"] == pytest.approx(1.6)
    assert p["FollowPath.GoalDist.scale"] == p["FollowPath.GoalAlign.scale"] == pytest.approx(1.2)
    assert not any(k.endswith("scaling_speed") for k in p)
    teb = m.resolve("teb_v2_a0_b1").parameters.parameters
    assert teb == {"FollowPath.max_vel_x": 0.6, "FollowPath.weight_obstacle": 50.0, "FollowPath.inflation_dist": 0.4,
                   "FollowPath.min_obstacle_dist": 0.3, "FollowPath.max_vel_theta": 1.0,
                   "FollowPath.acc_lim_x": 1.0, "FollowPath.acc_lim_theta": 1.0}
    # without a 'select' a change of planner kind is the planner's parameters alone
    assert len(m.steps("teb_v2_a0_b1", "dwa_v1_a0_b0")) == 1


MINIMAL = """version: 1
name: test
configurations: [dwa_v1_a0_b0]
planners:
  dwa:
    node: /move_base/DWAPlannerROS
    parameters: {max_vel_x: max_vel_x, sim_time: sim_time, scaling_speed: null, vx_samples: vx_samples,
                 vth_samples: vth_samples, path_distance_bias: path_distance_bias,
                 goal_distance_bias: goal_distance_bias, min_vel_trans: min_vel_trans, min_vel_x: min_vel_x,
                 max_vel_trans: max_vel_trans, max_vel_theta: max_vel_theta, acc_lim_x: acc_lim_x,
                 acc_lim_theta: acc_lim_theta}
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "reconfig.yaml"
    path.write_text(text)
    return path


def test_a_minimal_map_loads(tmp_path: Path) -> None:
    m = load_reconfiguration_map(write(tmp_path, MINIMAL))
    assert m.configs == ("dwa_v1_a0_b0",) and m.name == "test"
    assert m.resolve("dwa_v1_a0_b0").unmapped == ("scaling_speed",)
    with pytest.raises(LiveError, match=r"reconfig\.yaml: configuration 'dwa_v2_a1_b0' is not in this "
                                        r"reconfiguration map \(covered: dwa_v1_a0_b0\)"):
        m.resolve("dwa_v2_a1_b0")


@pytest.mark.parametrize(("old", "new", "message"), [
    ("configurations: [dwa_v1_a0_b0]", "configurations: [dwa_v1_a0_b0, dwa_fast]",
     r"field 'configurations\.1': unknown configuration 'dwa_fast' \(see ctxnav configs\)"),
    ("name: test", "name: test\ncolour: red", r"field 'colour': Extra inputs are not permitted"),
    ("max_vel_x: max_vel_x,", "max_vel_x: max_vel_x, max_speed: max_speed,",
     r"field 'planners\.dwa\.parameters\.max_speed': not a parameter of the dwa planner \(known: "),
    ("max_vel_x: max_vel_x,", "", r"field 'planners\.dwa\.parameters': no entry for 'max_vel_x', which "
                                  r"configuration 'dwa_v1_a0_b0' sets \(map it, or write 'max_vel_x: null'"),
    ("node: /move_base/DWAPlannerROS", "node: 5", r"field 'planners\.dwa\.node': Input should be a valid string"),
    ("version: 1", "version: 2", r"field 'version': Input should be 1"),
    ("  dwa:", "  mpc:", r"field 'planners\.mpc': unknown planner kind \(known: dwa, teb\)"),
    ("vx_samples: vx_samples,", "vx_samples: {name: vx_samples, factor: 2.0},",
     r"field 'planners\.dwa\.parameters\.vx_samples': a factor needs a real-valued parameter, 'vx_samples' is int"),
    ("sim_time: sim_time,", "sim_time: {name: sim_time, factor: fast},",
     r"field 'planners\.dwa\.parameters\.sim_time\..*': Input should be"),
    ("configurations: [dwa_v1_a0_b0]", "configurations: [teb_v1_a0_b0]",
     r"field 'configurations': configuration 'teb_v1_a0_b0' runs planner 'teb', which the map has no entry"),
])
def test_bad_maps_give_one_line_naming_file_and_field(tmp_path: Path, old: str, new: str, message: str) -> None:
    assert old in MINIMAL
    path = write(tmp_path, MINIMAL.replace(old, new))
    with pytest.raises(LiveError, match=message) as info:
        load_reconfiguration_map(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text


def test_unreadable_and_malformed_maps(tmp_path: Path) -> None:
    with pytest.raises(LiveError, match=r"nope\.yaml: cannot read reconfiguration map"):
        load_reconfiguration_map(tmp_path / "nope.yaml")
    with pytest.raises(LiveError, match=r"reconfig\.yaml: malformed YAML \(line 2, column 1: expected"):
        load_reconfiguration_map(write(tmp_path, "version: [1\n"))
    with pytest.raises(LiveError, match=r"reconfig\.yaml: expected a mapping with version, name and planners"):
        load_reconfiguration_map(write(tmp_path, "- 1\n"))


def test_user_configurations_are_covered(tmp_path: Path) -> None:
    extra = tmp_path / "mine.yaml"
    extra.write_text("version: 1\nconfigurations:\n  dwa_slow:\n    planner: dwa\n    params: {max_vel_x: 0.3}\n")
    configurations = load_configurations([extra])
    m = load_reconfiguration_map("move_base", configurations)
    p = m.resolve("dwa_slow").parameters.parameters
    # the robot keeps what the previous configuration set, so unnamed parameters get ctxnav's defaults
    assert p["max_vel_x"] == 0.3 and set(p) == DWA_PARAMS and p["sim_time"] == 1.7


def test_packaged_maps_are_files() -> None:
    assert packaged_map_path("move_base").is_file() and packaged_map_path("nav2").is_file()
