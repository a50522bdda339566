"""Gazebo SDF import: nested poses, units, state blocks, what is skipped, bad files, the written scenario."""

from __future__ import annotations

import math

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.nav.configs import load_configurations
from ctxnav.nav.mission import MissionRunner
from ctxnav.world.errors import ScenarioError
from ctxnav.world.scenario import load_scenario
from ctxnav.world.sdf import import_sdf, read_sdf

CYL = "<geometry><cylinder><radius>{r}</radius><length>1</length></cylinder></geometry>"
BOX = "<geometry><box><size>{sx} {sy} 1</size></box></geometry>"


def world(body: str, name: str = "w") -> str:
    return f'<?xml version="1.0"?>\n<sdf version="1.6"><world name="{name}">{body}</world></sdf>\n'


def static_model(name: str, pose: str, link_pose: str, collisions: str) -> str:
    return (f"<model name='{name}'><static>true</static><pose>{pose}</pose><link name='l'><pose>{link_pose}</pose>"
            f"{collisions}</link></model>")


def collision(name: str, pose: str, geometry: str, attrs: str = "") -> str:
    return f"<collision name='{name}'><pose{attrs}>{pose}</pose>{geometry}</collision>"


def _read(tmp_path, text: str, **kw):
    path = tmp_path / "w.world"
    path.write_text(text)
    return read_sdf(path, **kw)


def test_model_link_and_collision_poses_compose(tmp_path):
    # model at (1, 0) turned 90°; link 2 m along the model's x -> (1, 2); collision 1 m along the link's x,
    # i.e. world +y -> (1, 3), yaw 90° + 0.3
    body = static_model("m", "1 0 0 0 0 1.5707963267948966", "2 0 0 0 0 0",
                        collision("c", "1 0 0.5 0 0 0.3", BOX.format(sx=0.4, sy=0.8))
                        + collision("d", "0 1 0.5 0 0 0", CYL.format(r=0.2)))
    got = _read(tmp_path, world(body))
    box, cyl = got.obstacles
    assert (box.shape, box.x, box.y, box.yaw, box.size) == ("box", pytest.approx(1.0), pytest.approx(3.0),
                                                            pytest.approx(math.pi / 2 + 0.3), (0.4, 0.8))
    # (0, 1) in the link frame turned 90°: (-1, 0) from the link at (1, 2)
    assert (cyl.shape, cyl.x, cyl.y, cyl.radius) == ("cylinder", pytest.approx(0.0), pytest.approx(2.0), 0.2)
    assert cyl.name == "m::l::d"


def test_nested_models_compose_their_poses(tmp_path):
    inner = static_model("inner", "0 2 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0.5 0 0 0", CYL.format(r=0.1)))
    body = f"<model name='outer'><static>true</static><pose>5 0 0 0 0 3.141592653589793</pose>{inner}</model>"
    (cyl,) = _read(tmp_path, world(body)).obstacles
    assert (cyl.x, cyl.y) == (pytest.approx(5.0), pytest.approx(-2.0))


def test_degrees_and_quaternion_poses(tmp_path):
    body = static_model("a", "0 0 0 0 0 90", "1 0 0 0 0 0", collision("c", "0 0 0.5 0 0 0", CYL.format(r=0.1)))
    body = body.replace("<pose>0 0 0 0 0 90</pose>", "<pose degrees='true'>0 0 0 0 0 90</pose>")
    # a quarter turn about z as x y z qx qy qz qw
    q = f"0 0 0 0 0 {math.sin(math.pi / 4)} {math.cos(math.pi / 4)}"
    body += static_model("b", "0 0 0 0 0 0", "0 0 0 0 0 0",
                         collision("c", q, BOX.format(sx=0.2, sy=0.6), " rotation_format='quat_xyzw'"))
    cyl, box = _read(tmp_path, world(body)).obstacles
    assert (cyl.x, cyl.y) == (pytest.approx(0.0, abs=1e-9), pytest.approx(1.0))
    assert box.yaw == pytest.approx(math.pi / 2)


def test_state_block_overrides_model_and_link_poses(tmp_path):
    body = (static_model("moved", "0 0 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0.5 0 0 0", CYL.format(r=0.1)))
            + static_model("link_moved", "0 0 0 0 0 0", "0 0 0 0 0 0",
                           collision("c", "0.5 0 0.5 0 0 0", CYL.format(r=0.1)))
            + "<state world_name='w'><model name='moved'><pose>3 4 0 0 0 0</pose></model>"
              "<model name='link_moved'><pose>9 9 0 0 0 0</pose><link name='l'><pose>-2 1 0 0 0 1.5707963267948966"
              "</pose></link></model></state>")
    moved, link_moved = _read(tmp_path, world(body)).obstacles
    assert (moved.x, moved.y) == (3.0, 4.0)
    # a link's state pose is its world pose; the collision keeps its pose in the link frame (turned 90°)
    assert (link_moved.x, link_moved.y) == (pytest.approx(-2.0), pytest.approx(1.5))


def test_spheres_are_cut_by_the_scan_plane_and_geometry_off_it_is_skipped(tmp_path):
    body = static_model("s", "0 0 0 0 0 0", "0 0 0 0 0 0",
                        collision("ball", "2 0 0.0 0 0 0", "<geometry><sphere><radius>0.5</radius></sphere></geometry>")
                        + collision("high", "0 0 3 0 0 0", CYL.format(r=0.2))
                        + collision("tilted", "4 0 0.3 1.5707963267948966 0 0", CYL.format(r=0.2)))
    got = _read(tmp_path, world(body), slice_z_m=0.3)
    (ball,) = got.obstacles
    assert ball.radius == pytest.approx(math.sqrt(0.25 - 0.09))
    assert got.skipped == {"geometry off the scan plane": 1, "tilted geometry": 1}


def test_skipped_things_are_counted(tmp_path):
    keep = static_model("k", "0 0 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0.5 0 0 0", CYL.format(r=0.1))
                        + "<collision name='m'><geometry><mesh><uri>a.dae</uri></mesh></geometry></collision>")
    moving = "<model name='cart'><link name='l'>" + collision("c", "0 0 0 0 0 0", CYL.format(r=0.1)) + "</link></model>"
    includes = "<include><uri>model://ground_plane</uri></include><include><uri>model://sun</uri></include>"
    got = _read(tmp_path, world(includes + keep + moving))
    assert got.skipped == {"includes": 2, "mesh geometries": 1, "non-static models": 1}
    assert got.report() == "1 obstacles (1 cylinder); skipped 2 includes, 1 mesh geometries, 1 non-static models"


@pytest.mark.parametrize(("text", "match"), [
    ("<sdf><world", "not an XML file"),
    ("<robot name='r'/>", r"no <sdf><world> element"),
    (world("<include><uri>model://x</uri></include>"), r"no <model> in the world \(1 <include>"),
    (world(static_model("m", "0 0 0 0 0 0", "0 0 0 0 0 0",
                        "<collision name='c'><geometry><mesh><uri>a.dae</uri></mesh></geometry></collision>")),
     "no static cylinder, box or sphere crosses the scan plane .*skipped 1 mesh geometries"),
    (world(static_model("m", "nan 0 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0 0 0 0", CYL.format(r=1)))),
     "pose of model 'm' 'nan 0 0 0 0 0' is not finite"),
    (world(static_model("m", "0 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0 0 0 0", CYL.format(r=1)))),
     "has 5 numbers, not 6"),
    (world(static_model("m", "0 0 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0 0 0 0", CYL.format(r=-1)))),
     "<radius> of collision m::l::c must be > 0"),
])
def test_bad_worlds_are_one_clear_error(tmp_path, text, match):
    with pytest.raises(ScenarioError, match=match):
        _read(tmp_path, text)


FIELD = world("".join(static_model(f"c{i}", f"{x} {y} 0 0 0 0", "0 0 0 0 0 0",
                                   collision("c", "0 0 0.5 0 0 0", CYL.format(r=0.15)))
                      for i, (x, y) in enumerate([(2, 0.8), (2, -0.8), (4, 0), (6, 1.0), (6, -1.0)]))
              + static_model("wall", "4 2.5 0 0 0 0", "0 0 0 0 0 0", collision("c", "0 0 0.5 0 0 0",
                                                                                BOX.format(sx=8, sy=0.2))),
              name="tiny field")


def test_import_writes_a_map_and_a_scenario_that_a_mission_drives(tmp_path):
    (tmp_path / "f.world").write_text(FIELD)
    path, imported = import_sdf(tmp_path / "f.world", tmp_path / "out", start="0,0,0", goal="8,0,0")
    assert imported.report() == "6 obstacles (1 box, 5 cylinders); skipped nothing"
    sc = load_scenario(path)
    assert sc.spec.version == 2 and sc.name == "tiny_field" and len(sc.spec.fixed_obstacles) == 6
    # free floor 3 m around everything: x from the start at 0, y from the lowest cylinder's edge at -1.15
    assert sc.grid_map.origin[:2] == pytest.approx((-3.0, -4.15))
    assert not sc.grid_map.occupied_mask().any()
    result = MissionRunner(sc, load_configurations()).run("dwa_v1_a0_b0", seed=0)
    assert result.outcome == "reached" and not result.contact


def test_cli_import_errors_are_one_line_and_write_nothing(tmp_path):
    (tmp_path / "bad.world").write_text("not xml at all")
    res = CliRunner().invoke(app, ["scenario", "import-sdf", str(tmp_path / "bad.world"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert res.output.strip().count("\n") == 0 and "not an XML file" in res.output
    (tmp_path / "f.world").write_text(FIELD)
    res = CliRunner().invoke(app, ["scenario", "import-sdf", str(tmp_path / "f.world"), "--out", str(tmp_path / "o"),
                                   "--start", "4,0,0"])  # on the middle cylinder
    assert res.exit_code == 2 and "overlaps the robot's footprint at the start" in res.output
    res = CliRunner().invoke(app, ["scenario", "import-sdf", str(tmp_path / "f.world"), "--out", str(tmp_path / "o"),
                                   "--goal", "1,nan,0"])
    assert res.exit_code == 2 and "--goal: '1,nan,0' is not x,y,yaw" in res.output
    assert not (tmp_path / "o").exists()
    res = CliRunner().invoke(app, ["scenario", "import-sdf", str(tmp_path / "f.world"), "--out", str(tmp_path / "o"),
                                   "--static"])
    assert res.exit_code == 0, res.output
    assert "6 obstacles" in res.output
    assert load_scenario(tmp_path / "o" / "scenario.yaml").grid_map.occupied_mask().any()
