"""Nav-stack settings: the packaged paper file, a user's split move_base files, and the errors."""

from __future__ import annotations

import textwrap

import pytest

from ctxnav.nav.errors import NavError
from ctxnav.nav.mission import MissionSettings
from ctxnav.nav.recovery import CLEAR_TYPE, ROTATE_TYPE
from ctxnav.nav.settings import NavSettingsError, load_nav_settings


def test_the_packaged_paper_settings_are_the_mission_defaults() -> None:
    s = load_nav_settings()
    d = MissionSettings()
    assert s.move_base == d.move_base and s.local_costmap == d.local_costmap and s.global_costmap == d.global_costmap
    assert s.recovery_behaviors is None  # move_base's default list
    assert s.global_costmap_period_s == pytest.approx(0.2)
    assert (s.local_costmap.resolution, s.local_costmap.inflation_radius_m, s.local_costmap.obstacle_layer_name) == (
        0.01, 0.2, "obstacles_layer")
    assert (s.global_costmap.inflation_radius_m, s.global_costmap.cost_scaling_factor) == (0.4, 10.0)


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture()
def split_files(tmp_path):
    """A usual move_base package: common costmap params (loaded into both costmaps), local, move_base, DWA."""
    common = _write(tmp_path, "costmap_common_params.yaml", """\
        footprint: [[-0.22, -0.275], [-0.22, 0.275], [0.525, 0.275], [0.525, -0.275]]
        footprint_padding: 0.02
        obstacle_range: 2.0
        raytrace_range: 2.8
        plugins:
          - {name: static_layer, type: "costmap_2d::StaticLayer"}
          - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
          - {name: inflation_layer, type: "costmap_2d::InflationLayer"}
        obstacles:
          observation_sources: laser_scan_sensor
          laser_scan_sensor: {sensor_frame: front_laser, data_type: LaserScan, topic: front/scan,
                              marking: true, clearing: true, inf_is_invalid: true}
        inflation_layer: {inflation_radius: 0.3, cost_scaling_factor: 5.0}
        """)
    local = _write(tmp_path, "local_costmap_params.yaml", """\
        local_costmap:
          global_frame: odom
          robot_base_frame: base_link
          update_frequency: 10.0
          publish_frequency: 5.0
          rolling_window: true
          width: 4.0
          height: 4.0
          resolution: 0.02
          inflation_layer: {inflation_radius: 0.15}
        """)
    glob = _write(tmp_path, "global_costmap_params.yaml", """\
        global_costmap:
          global_frame: map
          update_frequency: 2.0
          static_map: true
        """)
    move_base = _write(tmp_path, "move_base_params.yaml", """\
        controller_frequency: 10.0
        planner_frequency: 0.5
        planner_patience: 3.0
        controller_patience: 8.0
        oscillation_timeout: 10.0
        oscillation_distance: 0.2
        conservative_reset_dist: 2.0
        recovery_behaviors:
          - {name: conservative_reset, type: clear_costmap_recovery/ClearCostmapRecovery}
          - {name: rotate_recovery, type: rotate_recovery/RotateRecovery}
        conservative_reset: {reset_distance: 2.5, layer_names: [obstacles]}
        """)
    dwa = _write(tmp_path, "dwa_local_planner_params.yaml", """\
        DWAPlannerROS:
          max_vel_x: 0.6
          sim_time: 1.5
        """)
    return [f"{common}@local_costmap", f"{common}@global_costmap", local, glob, move_base, dwa]


def test_a_split_move_base_package_translates_field_by_field(split_files) -> None:
    s = load_nav_settings(split_files)
    mb = s.move_base
    assert (mb.controller_frequency_hz, mb.planner_frequency_hz, mb.planner_patience_s, mb.controller_patience_s,
            mb.oscillation_timeout_s, mb.oscillation_distance_m) == (10.0, 0.5, 3.0, 8.0, 10.0, 0.2)
    lc, gc = s.local_costmap, s.global_costmap
    assert (lc.width_m, lc.height_m, lc.resolution, lc.footprint_padding_m) == (4.0, 4.0, 0.02, 0.02)
    # the local file's inflation radius wins over the common one; the scaling factor stays the common one
    assert (lc.inflation_radius_m, lc.cost_scaling_factor) == (0.15, 5.0)
    assert (gc.inflation_radius_m, gc.cost_scaling_factor) == (0.3, 5.0)
    # obstacle_range / raytrace_range found up the namespace tree from the source, as costmap_2d's searchParam
    assert (lc.obstacle_range_m, lc.raytrace_range_m, lc.inf_is_invalid) == (2.0, 2.8, True)
    assert lc.obstacle_layer_name == "obstacles" and lc.use_static_layer
    assert s.global_costmap_period_s == pytest.approx(0.5)
    assert [(r.name, r.type) for r in s.recovery_behaviors] == [("conservative_reset", CLEAR_TYPE),
                                                                ("rotate_recovery", ROTATE_TYPE)]
    assert s.recovery_behaviors[0].clear.reset_distance_m == 2.5
    assert s.recovery_behaviors[0].clear.layer_names == ("obstacles",)
    assert s.planner_overrides == {"dwa": {"max_vel_x": 0.6, "sim_time": 1.5}}
    assert s.costmap_footprint[2] == (0.525, 0.275)


def test_later_files_win_and_move_base_may_be_a_namespace(tmp_path) -> None:
    a = _write(tmp_path, "a.yaml", "move_base: {planner_patience: 7.0, controller_patience: 9.0}\n")
    b = _write(tmp_path, "b.yaml", "planner_patience: 2.0\n")
    s = load_nav_settings(["paper", a, b])
    assert (s.move_base.planner_patience_s, s.move_base.controller_patience_s) == (2.0, 9.0)
    assert s.local_costmap.resolution == 0.01  # the rest from the paper file


@pytest.mark.parametrize(("text", "key"), [
    ("local_costmap: {inflaton_layer: {inflation_radius: 0.2}}\n", "local_costmap.inflaton_layer"),
    ("local_costmap: {obstacles_layer: {scan: {marking: true, clearing: true, obstacle_rnage: 2}}}\n",
     "local_costmap.obstacles_layer.scan.obstacle_rnage"),
    ("controller_frequncy: 20\n", "controller_frequncy"),
    ("controller_frequency: -1\n", "move_base.controller_frequency"),
    ("planner_frequency: -0.5\n", "move_base.planner_frequency"),
    ("local_costmap: {resolution: 0}\n", "local_costmap.resolution"),
    ("global_costmap: {inflation_layer: {inflation_radius: -0.1}}\n",
     "global_costmap.inflation_layer.inflation_radius"),
    ("local_costmap: {rolling_window: false}\n", "local_costmap.rolling_window"),
    ("DWAPlannerROS: {max_vel_xx: 1.0}\n", "DWAPlannerROS.max_vel_xx"),
    ("recovery_behaviors: [{name: back, type: move_slow_and_clear/MoveSlowAndClear}]\n", "recovery_behaviors"),
])
def test_errors_name_the_file_and_the_dotted_key(tmp_path, text, key) -> None:
    bad = _write(tmp_path, "bad.yaml", text)
    with pytest.raises(NavSettingsError) as err:
        load_nav_settings(["paper", bad])
    assert issubclass(NavSettingsError, NavError)
    message = str(err.value)
    assert message.startswith(f"{bad}: field '{key}'"), message
    assert "\n" not in message


def test_unreadable_and_malformed_files(tmp_path) -> None:
    with pytest.raises(NavSettingsError, match="cannot read"):
        load_nav_settings([tmp_path / "missing.yaml"])
    bad = _write(tmp_path, "bad.yaml", "local_costmap: [1, 2\n")
    with pytest.raises(NavSettingsError, match="malformed YAML"):
        load_nav_settings([bad])


def test_an_aggressive_reset_without_distance_keeps_four_circumscribed_radii(tmp_path) -> None:
    f = _write(tmp_path, "mb.yaml", """\
        recovery_behaviors:
          - {name: aggressive_reset, type: clear_costmap_recovery/ClearCostmapRecovery}
        """)
    s = load_nav_settings(["paper", f])
    [spec] = s.recovery_list(circumscribed_radius_m=0.6)
    assert spec.name == "aggressive_reset" and spec.clear.reset_distance_m == pytest.approx(2.4)
