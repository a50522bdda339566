"""Robot description files: the packaged robots and every way a file can be wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from ctxnav.world.errors import RobotError
from ctxnav.world.robot import default_robot, load_robot, packaged_robots, resolve_robot

GOOD = """version: 1
name: test
footprint: [[-0.2, -0.2], [-0.2, 0.2], [0.3, 0.2], [0.3, -0.2]]
lidar: {pose: [0.2, 0.0, 0.0], beams: 360}
limits: {max_vel_x: 0.5}
"""


def test_default_is_the_boxer() -> None:
    robot = default_robot()
    assert robot.name == "boxer"
    assert robot.polygon.max_x == pytest.approx(0.525) and robot.polygon.min_x == pytest.approx(-0.22)
    assert robot.lidar.pose == (0.44, 0.0, 0.0) and robot.lidar.beams == 720
    assert robot.limits.acc_lim_x == 1.0


def test_every_packaged_robot_loads() -> None:
    robots = packaged_robots()
    assert {"boxer", "compact"} <= set(robots)
    for name in robots:
        assert resolve_robot(name).name == name


def test_a_robot_file_loads(tmp_path: Path) -> None:
    path = tmp_path / "r.yaml"
    path.write_text(GOOD)
    robot = resolve_robot(path)
    assert robot.limits.max_vel_x == 0.5 and robot.polygon.inscribed_radius_m == pytest.approx(0.2)


@pytest.mark.parametrize(("text", "match"), [
    ("name: [", "malformed YAML"),
    ("- 1\n", "expected a mapping"),
    (GOOD.replace("name: test", "name: test\ncolour: red"), "field 'colour'"),
    (GOOD.replace("[[-0.2, -0.2], [-0.2, 0.2], [0.3, 0.2], [0.3, -0.2]]", "[[0, 0], [1, 1]]"),
     "field 'footprint'.*open"),
    (GOOD.replace("[[-0.2, -0.2], [-0.2, 0.2], [0.3, 0.2], [0.3, -0.2]]", "[[0, 0], [1, 1], [1, 0], [0, 1]]"),
     "field 'footprint'.*self-intersecting"),
    (GOOD.replace("pose: [0.2, 0.0, 0.0]", "pose: [2.0, 0.0, 0.0]"), "outside the footprint"),
    (GOOD.replace("max_vel_x: 0.5", "max_vel_x: -0.5"), "field 'limits.max_vel_x'"),
    (GOOD.replace("max_vel_x: 0.5", "acc_lim_x: .nan"), "field 'limits.acc_lim_x'"),
    (GOOD.replace("beams: 360", "beams: 360, range_min_m: 30"), "range_min_m"),
    (GOOD.replace("version: 1", "version: 2"), "field 'version'"),
])
def test_bad_robot_files_name_the_file_and_field(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(RobotError, match=match) as info:
        load_robot(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_robot_names_the_packaged_ones(tmp_path: Path) -> None:
    with pytest.raises(RobotError, match="boxer"):
        resolve_robot(tmp_path / "nope.yaml")


def test_cli_lists_and_shows_robots(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from ctxnav.cli import app

    runner = CliRunner()
    listed = runner.invoke(app, ["robots"])
    assert listed.exit_code == 0 and "boxer" in listed.output and "compact" in listed.output
    shown = runner.invoke(app, ["robots", "boxer"])
    assert shown.exit_code == 0 and '"pose"' in shown.output
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("max_vel_x: 0.5", "max_vel_x: 0"))
    failed = runner.invoke(app, ["robots", str(bad)])
    assert failed.exit_code == 2 and "limits.max_vel_x" in failed.output
