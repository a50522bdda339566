"""The command line: help everywhere, scenario commands, one-line errors with exit code 2."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app

runner = CliRunner()


@pytest.mark.parametrize("command", [[], ["scenario"], ["scenario", "corridor"], ["scenario", "store"],
                                     ["scenario", "show"], ["run"], ["configs"], ["observe-bag"], ["collect"],
                                     ["analyze"], ["train"], ["experiment"], ["reproduce"], ["bench"]])
def test_every_command_has_help(command):
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0, result.output
    assert "Usage" in result.output


def test_corridor_store_and_show(tmp_path):
    result = runner.invoke(app, ["scenario", "corridor", "--width", "3", "--clutter", "4", "--seed", "2",
                                 "--out", str(tmp_path / "c")])
    assert result.exit_code == 0, result.output
    assert {p.name for p in (tmp_path / "c").iterdir()} == {"scenario.yaml", "map.yaml", "map.pgm"}
    result = runner.invoke(app, ["scenario", "store", "--mission", "3", "--out", str(tmp_path / "s")])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["scenario", "show", str(tmp_path / "s" / "scenario.yaml"), "--out",
                                 str(tmp_path / "s.png")])
    assert result.exit_code == 0, result.output
    assert "11 obstacles" in result.output
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_scenario_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: x\nmap: nothere.yaml\nstart: [0, 0, 0]\ngoal: [1, 0, 0]\n")
    result = runner.invoke(app, ["scenario", "show", str(bad), "--out", str(tmp_path / "x.png")])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "field 'map'" in lines[0]
    assert "Traceback" not in result.output
    assert not (tmp_path / "x.png").exists()


def test_store_mission_out_of_range_exits_2(tmp_path):
    result = runner.invoke(app, ["scenario", "store", "--mission", "4", "--out", str(tmp_path)])
    assert result.exit_code == 2


def test_unknown_benchmark_exits_2():
    result = runner.invoke(app, ["bench", "warp"])
    assert result.exit_code == 2 and "unknown benchmark 'warp'" in result.output
