"""The nav-stack options of the command line: --robot, --nav-settings, --stop-on-contact."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app

runner = CliRunner()


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    out = tmp_path_factory.mktemp("c")
    result = runner.invoke(app, ["scenario", "corridor", "--width", "4", "--clutter", "8", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out / "scenario.yaml"


@pytest.mark.parametrize("command", [["run"], ["collect"], ["experiment"], ["reproduce"]])
def test_every_pipeline_command_takes_robot_and_nav_settings(command):
    result = runner.invoke(app, [*command, "--help"])
    assert "--robot" in result.output and "--nav-settings" in result.output


@pytest.mark.parametrize(("args", "needle"), [
    (["--nav-settings", "BAD"], "field 'controller_frequncy'"),
    (["--robot", "no-such-robot"], "no such robot file"),
])
def test_bad_robot_or_settings_is_one_line_exit_2(tmp_path, corridor, args, needle):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller_frequncy: 20\n")
    args = [str(bad) if a == "BAD" else a for a in args]
    result = runner.invoke(app, ["run", str(corridor), "--config", "dwa_v1_a0_b0", "--out", str(tmp_path / "r"),
                                 *args])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], lines
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_run_with_robot_and_split_settings_writes_contacts(tmp_path, corridor):
    mb = tmp_path / "move_base_params.yaml"
    mb.write_text("controller_patience: 10.0\n")
    result = runner.invoke(app, ["run", str(corridor), "--config", "dwa_v1_a0_b0", "--out", str(tmp_path / "r"),
                                 "--robot", "boxer", "--nav-settings", "paper", "--nav-settings", str(mb),
                                 "--stop-on-contact"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["outcome"] in ("reached", "timeout", "aborted", "contact")
    assert isinstance(summary["contacts"], int) and summary["contact_time_s"] >= 0.0
