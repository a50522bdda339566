"""The command line: help everywhere, scenario commands, one-line errors with exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from tests.helpers import ROOM_SCENARIO, write_room_scenario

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


def room_scenario(tmp_path: Path) -> str:
    """Write the small room scenario in its own directory and return its path."""
    (tmp_path / "scen").mkdir()
    return str(write_room_scenario(tmp_path / "scen", ROOM_SCENARIO))


def one_error_line(result) -> str:
    """Return the single error line of a command that failed with exit code 2."""
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    return lines[0]


def test_run_refuses_a_directory_with_a_user_file(tmp_path):
    scenario = room_scenario(tmp_path)
    d = tmp_path / "d"
    d.mkdir()
    (d / "thesis.txt").write_text("four years\n")
    result = runner.invoke(app, ["run", scenario, "--config", "teb_v1_a0_b0", "--out", str(d)])
    line = one_error_line(result)
    assert line.startswith(f"error: {d}: holds files ctxnav did not write: thesis.txt (")
    assert line.endswith("nothing was deleted)")
    assert [p.name for p in d.iterdir()] == ["thesis.txt"] and (d / "thesis.txt").read_text() == "four years\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "scen"]


@pytest.mark.parametrize(("out", "why"), [
    (".", "is the current directory"),
    ("..", "contains the current directory"),
    ("../..", "contains the current directory"),
    ("~", "is the home directory"),
    ("HOME", "is the home directory"),
    ("f", "is a file, not a directory"),
    ("f/sub", "/a/b/f is a file, so no directory can be made under it"),
])
def test_run_refuses_an_out_it_must_never_replace(tmp_path, monkeypatch, out, why):
    scenario = room_scenario(tmp_path)
    work, home = tmp_path / "a" / "b", tmp_path / "home"
    for d in (work, home):
        d.mkdir(parents=True)
    for d in (work, work.parent, home):
        (d / ".ctxnav").write_text('{"kind": "run", "version": 1}')  # a marker does not make them replaceable
        (d / "keep.txt").write_text("keep")
    (work / "f").write_text("a file")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(work)
    given = str(home) if out == "HOME" else out
    result = runner.invoke(app, ["run", scenario, "--config", "teb_v1_a0_b0", "--out", given])
    line = one_error_line(result)
    assert line.startswith(f"error: {given}: ") and why in line
    for d in (work, work.parent, home):
        assert (d / "keep.txt").read_text() == "keep"
    assert (work / "f").read_text() == "a file"
    assert sorted(p.name for p in work.iterdir()) == [".ctxnav", "f", "keep.txt"]


def test_run_refuses_another_kind_of_ctxnav_directory(tmp_path):
    from ctxnav.data.outdir import prepare_output_dir

    campaign = prepare_output_dir(tmp_path / "c", "campaign")
    (campaign / "manifest.json").write_text("{}")
    result = runner.invoke(app, ["run", room_scenario(tmp_path), "--config", "teb_v1_a0_b0", "--out", str(campaign)])
    assert "is a ctxnav campaign directory, not a run directory" in one_error_line(result)
    assert (campaign / "manifest.json").read_text() == "{}"


def test_run_replaces_its_own_earlier_run(tmp_path):
    scenario = room_scenario(tmp_path)
    out = tmp_path / "r"
    for seed in ("1", "2"):
        result = runner.invoke(app, ["run", scenario, "--config", "teb_v1_a0_b0", "--seed", seed, "--out", str(out)])
        assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["seed"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r", "scen"]  # no .r.partial, no .r.old


class NoJobsBackend:
    """A backend that fails the test if a command gets as far as running jobs."""

    def run(self, fn, jobs, on_done):
        raise AssertionError("the command ran jobs in a directory it should have refused")


@pytest.mark.parametrize("args", [
    ["collect", "--quick", "--out", "{out}"],
    ["analyze", "{tmp}/nodata", "--out", "{out}"],
    ["train", "{tmp}/nodata", "--out", "{out}"],
    ["experiment", "--models", "{tmp}/models", "--out", "{out}"],
    ["reproduce", "--quick", "--out", "{out}"],
])
def test_pipeline_commands_refuse_a_directory_with_a_user_file(tmp_path, monkeypatch, args):
    from ctxnav.data import backends

    monkeypatch.setattr(backends, "make_backend", lambda *a, **k: NoJobsBackend())
    (tmp_path / "models").mkdir()
    out = tmp_path / "d"
    out.mkdir()
    (out / "thesis.txt").write_text("four years\n")
    result = runner.invoke(app, [a.format(tmp=tmp_path, out=out) for a in args])
    line = one_error_line(result)
    assert line.startswith(f"error: {out}: holds files ctxnav did not write: thesis.txt (")
    assert [p.name for p in out.iterdir()] == ["thesis.txt"]


def test_reproduce_refuses_a_stage_directory_before_collecting(tmp_path, monkeypatch):
    from ctxnav.data import backends
    from ctxnav.data.outdir import prepare_output_dir

    monkeypatch.setattr(backends, "make_backend", lambda *a, **k: NoJobsBackend())
    prepare_output_dir(tmp_path / "out", "reproduce")  # an earlier reproduction, then the user's notes in it
    (tmp_path / "out" / "models").mkdir()
    (tmp_path / "out" / "models" / "notes.md").write_text("mine")
    result = runner.invoke(app, ["reproduce", "--quick", "--out", str(tmp_path / "out")])
    line = one_error_line(result)
    assert line.startswith(f"error: {tmp_path / 'out' / 'models'}: holds files ctxnav did not write: notes.md")
    assert (tmp_path / "out" / "models" / "notes.md").read_text() == "mine"


def test_collect_resumes_in_its_own_campaign_directory(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("configs: [dwa_v1_a0_b0]\ncorridors: {widths: [4.0], clutters: [8.0], instances: 0}\n"
                    "store: {missions: [], seeds: 0}\n")
    for _ in range(2):
        result = runner.invoke(app, ["collect", "--spec", str(spec), "--out", str(tmp_path / "data"),
                                     "--backend", "serial"])
        assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "data" / ".ctxnav").read_text()) == {"kind": "campaign", "version": 1}


def test_python_dash_m_ctxnav_is_the_command_line():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "ctxnav", "configs"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "dwa_v1_a0_b0" in out.stdout and "teb_v2_a1_b1" in out.stdout
