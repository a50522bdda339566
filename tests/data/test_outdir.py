"""Output directories: what ctxnav did not write is refused and kept; its own runs are replaced by a rename."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from ctxnav.data import outdir
from ctxnav.data.errors import DatasetError
from ctxnav.data.outdir import (
    MARKER,
    OutputDirError,
    check_output_dir,
    prepare_output_dir,
    remove_own_dir,
    replace_dir_atomically,
    write_marker,
)
from ctxnav.data.rundir import RunRequest, execute_run_into
from tests.data.test_rundir import room

KINDS = ("run", "campaign", "experiment", "models", "analysis", "reproduce")


def user_dir(path: Path) -> Path:
    """Return a directory holding a file of the user's."""
    path.mkdir(parents=True)
    (path / "thesis.txt").write_text("four years of work\n")
    return path


def fake_run(path: Path, text: str = "old") -> Path:
    """Return a marked run directory with a recognisable summary (no simulation)."""
    path.mkdir(parents=True)
    write_marker(path, "run")
    (path / "summary.json").write_text(json.dumps({"outcome": text}))
    (path / "timeseries.parquet").write_bytes(b"PAR1")
    return path


def test_error_is_a_dataset_error_so_the_cli_reports_it():
    assert issubclass(OutputDirError, DatasetError)


def test_new_directory_is_created_and_marked(tmp_path):
    out = prepare_output_dir(tmp_path / "a" / "b", "campaign")
    assert out == (tmp_path / "a" / "b").resolve() and out.is_dir()
    assert json.loads((out / MARKER).read_text()) == {"kind": "campaign", "version": 1}
    assert prepare_output_dir(out, "campaign") == out  # its own directory is reused


def test_empty_directory_is_fine(tmp_path):
    (tmp_path / "e").mkdir()
    assert prepare_output_dir(tmp_path / "e", "models") == (tmp_path / "e").resolve()


@pytest.mark.parametrize("kind", KINDS)
def test_directory_with_a_user_file_is_refused_and_kept(tmp_path, kind):
    d = user_dir(tmp_path / "d")
    with pytest.raises(OutputDirError) as err:
        prepare_output_dir(d, kind)
    assert str(err.value).startswith(f"{d}: holds files ctxnav did not write: thesis.txt (")
    assert (d / "thesis.txt").read_text() == "four years of work\n"
    assert sorted(p.name for p in d.iterdir()) == ["thesis.txt"]  # not even a marker was added


def test_other_kind_of_ctxnav_directory_is_refused(tmp_path):
    prepare_output_dir(tmp_path / "c", "campaign")
    with pytest.raises(OutputDirError, match="is a ctxnav campaign directory, not a run directory"):
        check_output_dir(tmp_path / "c", "run")


def test_run_directory_with_an_added_user_file_is_not_replaceable(tmp_path):
    run = fake_run(tmp_path / "r")
    (run / "notes.txt").write_text("mine")
    with pytest.raises(OutputDirError, match=r"did not write: notes\.txt"):
        check_output_dir(run, "run")
    # directories added to, not replaced, tolerate the user's extra files once they carry the marker
    models = prepare_output_dir(tmp_path / "m", "models")
    (models / "notes.txt").write_text("mine")
    assert check_output_dir(models, "models") == models


def test_unmarked_outputs_of_earlier_versions_are_recognised(tmp_path):
    run = tmp_path / "r"
    run.mkdir()
    for name in ("summary.json", "timeseries.parquet", "trajectory.png"):
        (run / name).write_text("{}")
    assert check_output_dir(run, "run") == run.resolve()
    campaign = tmp_path / "c"
    (campaign / "runs").mkdir(parents=True)
    (campaign / "manifest.json").write_text("{}")
    assert prepare_output_dir(campaign, "campaign") == campaign.resolve()
    assert json.loads((campaign / MARKER).read_text())["kind"] == "campaign"
    # a file whose name ctxnav also writes is not enough to call a directory ours
    lone = tmp_path / "lone"
    lone.mkdir()
    (lone / "trajectory.png").write_bytes(b"png")
    with pytest.raises(OutputDirError, match=r"is not a ctxnav run directory: it holds trajectory\.png"):
        check_output_dir(lone, "run")


def test_corrupt_marker_is_not_trusted(tmp_path):
    d = user_dir(tmp_path / "d")
    (d / MARKER).write_text("not json")
    with pytest.raises(OutputDirError, match=r"thesis\.txt"):
        check_output_dir(d, "campaign")


@pytest.mark.parametrize("given", [".", "..", "../..", "CWD"])
def test_working_directory_and_its_parents_are_never_used(tmp_path, monkeypatch, given):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    for d in (work, work.parent, tmp_path):
        write_marker(d, "run")  # even a marker does not make them replaceable
        (d / "keep.txt").write_text("keep")
    monkeypatch.chdir(work)
    path = str(work) if given == "CWD" else given
    fake_run(tmp_path / "a" / ".new")
    for call in (lambda: check_output_dir(path, "run"), lambda: prepare_output_dir(path, "campaign"),
                 lambda: replace_dir_atomically(tmp_path / "a" / ".new", path, "run")):
        with pytest.raises(OutputDirError) as err:
            call()
        message = str(err.value)
        assert message.startswith(f"{path}: ")
        assert ("is the current directory" if given in (".", "CWD") else "contains the current directory") in message
    for d in (work, work.parent, tmp_path):
        assert (d / "keep.txt").read_text() == "keep"


def test_root_is_never_used(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputDirError, match=r"^/: is the root directory"):
        check_output_dir("/", "run")


@pytest.mark.parametrize("given", ["~", "HOME", "~/.."])
def test_home_and_its_parents_are_never_used(tmp_path, monkeypatch, given):
    home = user_dir(tmp_path / "users" / "me")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(tmp_path)
    path = str(home) if given == "HOME" else given
    with pytest.raises(OutputDirError) as err:
        prepare_output_dir(path, "campaign")
    assert str(err.value).startswith(f"{path}: ")
    assert "home directory" in str(err.value)
    assert sorted(p.name for p in home.iterdir()) == ["thesis.txt"]


def test_a_path_below_home_is_expanded(tmp_path, monkeypatch):
    home = tmp_path / "me"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(tmp_path)
    assert prepare_output_dir("~/runs/r1", "campaign") == (home / "runs" / "r1").resolve()
    assert not (tmp_path / "~").exists()


def test_an_existing_file_is_refused(tmp_path):
    f = tmp_path / "f"
    f.write_text("data")
    with pytest.raises(OutputDirError, match="^" + re.escape(f"{f}: is a file, not a directory")):
        prepare_output_dir(f, "run")
    assert f.read_text() == "data"


def test_a_path_under_a_file_is_refused(tmp_path):
    f = tmp_path / "f"
    f.write_text("data")
    expected = f"{f}/sub/run: {f} is a file, so no directory can be made under it"
    with pytest.raises(OutputDirError, match="^" + re.escape(expected)):
        prepare_output_dir(f / "sub" / "run", "run")
    assert f.read_text() == "data"


def test_replacing_an_earlier_run_leaves_no_partial_or_old_copy(tmp_path):
    fake_run(tmp_path / "r", "old")
    new = fake_run(tmp_path / ".r.partial", "new")
    replace_dir_atomically(new, tmp_path / "r", "run")
    assert json.loads((tmp_path / "r" / "summary.json").read_text()) == {"outcome": "new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_failing_rename_puts_the_earlier_run_back(tmp_path, monkeypatch):
    fake_run(tmp_path / "r", "old")
    partial = fake_run(tmp_path / ".r.partial", "new")
    real_replace = os.replace

    def replace(src, dst):
        if Path(src) == partial:
            raise OSError(28, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(outdir.os, "replace", replace)
    with pytest.raises(OSError, match="No space"):
        replace_dir_atomically(partial, tmp_path / "r", "run")
    monkeypatch.undo()
    assert json.loads((tmp_path / "r" / "summary.json").read_text()) == {"outcome": "old"}
    assert not (tmp_path / ".r.old").exists()


def test_only_a_marked_partial_is_moved_in(tmp_path):
    fake_run(tmp_path / "r", "old")
    stranger = user_dir(tmp_path / "x")
    with pytest.raises(OutputDirError, match="is not a ctxnav run directory"):
        replace_dir_atomically(stranger, tmp_path / "r", "run")
    assert (stranger / "thesis.txt").exists() and (tmp_path / "r" / "summary.json").exists()


def test_a_user_directory_in_the_partial_place_is_not_removed(tmp_path):
    d = user_dir(tmp_path / ".r.partial")
    with pytest.raises(OutputDirError, match="is in the way and was not written by ctxnav"):
        remove_own_dir(d, "run")
    assert (d / "thesis.txt").exists()


# --- whole runs (a short mission in a small room) ---------------------------------------------------------


def test_run_into_a_user_directory_is_refused_before_the_mission(tmp_path, monkeypatch):
    from ctxnav.nav import mission

    def never(self, config, **kwargs):
        raise AssertionError("the mission ran")

    monkeypatch.setattr(mission.MissionRunner, "run", never)
    d = user_dir(tmp_path / "d")
    with pytest.raises(OutputDirError, match=r"thesis\.txt"):
        execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=0), d)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]
    assert sorted(p.name for p in d.iterdir()) == ["thesis.txt"]


def test_stale_user_directory_at_the_partial_name_is_refused(tmp_path):
    d = user_dir(tmp_path / ".r.partial")
    with pytest.raises(OutputDirError, match=r"\.r\.partial: is in the way"):
        execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=0), tmp_path / "r")
    assert (d / "thesis.txt").exists() and not (tmp_path / "r").exists()


def test_rerun_replaces_the_run_and_an_interrupted_rerun_keeps_it(tmp_path, monkeypatch):
    from ctxnav.nav import mission

    out = tmp_path / "r"
    execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=1), out, figure=False)
    execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=2), out, figure=False)
    assert json.loads((out / "summary.json").read_text())["seed"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "summary.json", "timeseries.parquet"]
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def interrupted(self, config, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C in the middle of the mission

    monkeypatch.setattr(mission.MissionRunner, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        execute_run_into(RunRequest(scenario=room(), config="teb_v1_a0_b0", seed=3), out, figure=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]
