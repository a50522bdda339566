"""The command line: help everywhere, scenario commands, one-line errors with exit code 2."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app

runner = CliRunner()


@pytest.mark.parametrize("command", [[], ["scenario"], ["scenario", "corridor"], ["scenario", "store"],
                                     ["scenario", "show"], ["run"], ["configs"], ["observe-bag"], ["collect"],
                                     ["analyze"], ["train"], ["experiment"], ["reproduce"], ["evaluate"],
                                     ["bench"]])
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


@pytest.mark.parametrize("args", [
    ["observe-bag", "{tmp}/missing.bag", "--out", "{tmp}/o.parquet"],
    ["analyze", "{tmp}", "--out", "{tmp}/a"],
    ["train", "{tmp}", "--out", "{tmp}/m"],
    ["collect", "--spec", "{tmp}/nothere.yaml", "--out", "{tmp}/d"],
    ["run", "{tmp}/nothere.yaml", "--config", "dwa_v1_a0_b0", "--out", "{tmp}/r"],
])
def test_pipeline_commands_fail_cleanly_on_bad_input(tmp_path, args):
    result = runner.invoke(app, [a.format(tmp=tmp_path) for a in args])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), result.output


def test_unknown_configuration_is_a_clear_error(tmp_path):
    from ctxnav.world.corridor import write_corridor

    path = write_corridor(tmp_path, 4, 8)
    result = runner.invoke(app, ["run", str(path), "--config", "dwa_v9", "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and "unknown configuration 'dwa_v9'" in result.output
    assert not (tmp_path / "r").exists()


def test_configs_lists_the_sixteen():
    result = runner.invoke(app, ["configs"])
    assert result.exit_code == 0
    names = [f"{p}_v{v}_a{a}_b{b}" for p in ("dwa", "teb") for v in (1, 2) for a in (0, 1) for b in (0, 1)]
    assert all(name in result.output for name in names)
