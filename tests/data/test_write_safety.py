"""Writes that cannot be half-done: a full disk, two writers, a killed parent, changed inputs, stale models."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.data import atomic, rundir
from ctxnav.data.backends import SerialBackend, probe_ray_address, worker_count
from ctxnav.data.campaign import CampaignSpec, CorridorMatrix, StoreMatrix, run_is_complete
from ctxnav.data.collect import collect
from ctxnav.data.errors import DatasetError, OutputDirError
from ctxnav.data.lock import LOCK
from ctxnav.errors import WriteError
from tests.helpers import ROOM_SCENARIO, write_room_scenario

runner = CliRunner()
DWA = "dwa_v1_a0_b0"


def full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_in_run_names_the_file_leaves_nothing_and_a_rerun_works(tmp_path, monkeypatch):
    (tmp_path / "scen").mkdir()
    scenario = str(write_room_scenario(tmp_path / "scen", ROOM_SCENARIO))
    out = tmp_path / "r"
    with monkeypatch.context() as m:
        m.setattr(pq, "write_table", full_disk)
        result = runner.invoke(app, ["run", scenario, "--config", "teb_v1_a0_b0", "--out", str(out)])
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert line.startswith(f"error: {out}/timeseries.parquet: cannot write it (No space left on device) (")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scen"]  # no r, no .r.partial
    result = runner.invoke(app, ["run", scenario, "--config", "teb_v1_a0_b0", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["outcome"]


def fake_run(request, out_dir, **kwargs):
    """Write a small complete run directory through the real atomic writers (no mission)."""
    from ctxnav.data.outdir import prepare_output_dir

    out = prepare_output_dir(out_dir, "run")
    rundir.write_parquet_atomic(pd.DataFrame({"t": [0.0], "safety": [1.0]}), out / rundir.TIMESERIES)
    summary = {"outcome": "reached", "rows": 1, **dict(request.keys)}
    if request.fingerprint:
        summary["inputs_fingerprint"] = request.fingerprint
    rundir.write_json_atomic(summary, out / rundir.SUMMARY)
    return summary


def tiny_spec(**kw) -> CampaignSpec:
    return CampaignSpec(configs=[DWA], corridors=CorridorMatrix(widths=[4.0], clutters=[8.0], instances=2),
                        store=StoreMatrix(missions=[], seeds=0), **kw)


def test_a_full_disk_stops_collect_and_a_rerun_resumes(tmp_path, monkeypatch):
    monkeypatch.setattr(rundir, "execute_run", fake_run)
    calls = {"n": 0}
    with monkeypatch.context() as m:
        m.setattr(atomic, "write_text", lambda p, t: _fail_on_summary(p, t, calls))
        with pytest.raises(WriteError, match=r"summary\.json: cannot write it \(No space left on device\)"):
            collect(tmp_path / "d", tiny_spec(), backend=SerialBackend(), progress=False, warn=lambda m: None)
    runs = tmp_path / "d" / "runs"
    assert len([p for p in runs.iterdir() if not p.name.startswith(".")]) == 1  # the first run, whole
    assert not list((tmp_path / "d").rglob("*.tmp"))  # no half-written file
    assert json.loads((tmp_path / "d" / "manifest.json").read_text())["status"]["complete"] is False
    assert not (tmp_path / "d" / LOCK).exists()
    report = collect(tmp_path / "d", tiny_spec(), backend=SerialBackend(), progress=False, warn=lambda m: None)
    assert (report.skipped, report.ran, report.failed) == (1, 1, 0)


def _fail_on_summary(path, text, calls):
    """Write like ``atomic.write_text``, except that the second summary fills the disk halfway through."""
    if Path(path).name == rundir.SUMMARY:
        calls["n"] += 1
        if calls["n"] == 2:
            with atomic.atomic_path(path) as tmp:
                tmp.write_text(text[:5])  # half a file, then the disk is full
                full_disk()
    atomic.write_bytes(path, text.encode())


def test_a_second_collect_exits_naming_the_holder_and_a_stale_lock_is_taken_over(tmp_path, monkeypatch):
    monkeypatch.setattr(rundir, "execute_run", fake_run)
    out = tmp_path / "d"
    collect(out, tiny_spec(), backend=SerialBackend(), progress=False, warn=lambda m: None)
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK).write_text(f"{holder.pid}\n")
        with pytest.raises(OutputDirError, match=rf"in use by another ctxnav process \(PID {holder.pid}\)"):
            collect(out, tiny_spec(), backend=SerialBackend(), progress=False, warn=lambda m: None)
        result = runner.invoke(app, ["collect", "--out", str(out), "--backend", "serial"])
        assert result.exit_code == 2 and f"PID {holder.pid}" in result.output
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone: its lock is stale and taken over
    report = collect(out, tiny_spec(), backend=SerialBackend(), progress=False, warn=lambda m: None)
    assert report.skipped == 2 and not (out / LOCK).exists()


def test_runs_made_with_other_inputs_are_run_again(tmp_path, monkeypatch):
    monkeypatch.setattr(rundir, "execute_run", fake_run)
    configs = tmp_path / "mine.yaml"
    configs.write_text("version: 1\nconfigurations:\n  mine: {planner: dwa, params: {vx_samples: 3}}\n")
    spec = CampaignSpec(configs=["mine"], corridors=CorridorMatrix(widths=[4.0], clutters=[8.0], instances=2),
                        store=StoreMatrix(missions=[], seeds=0), config_files=[str(configs)])
    out = tmp_path / "d"
    assert collect(out, spec, backend=SerialBackend(), progress=False, warn=lambda m: None).ran == 2
    assert collect(out, spec, backend=SerialBackend(), progress=False, warn=lambda m: None).skipped == 2
    configs.write_text("version: 1\nconfigurations:\n  mine: {planner: dwa, params: {vx_samples: 6}}\n")
    warned: list[str] = []
    report = collect(out, spec, backend=SerialBackend(), progress=False, warn=warned.append)
    assert (report.skipped, report.ran) == (0, 2)
    assert all("made with other inputs" in w for w in warned) and len(warned) == 2
    run = next(p for p in (out / "runs").iterdir() if not p.name.startswith("."))
    with pytest.raises(DatasetError, match="made with other inputs"):
        run_is_complete(run, "0" * 20)


def test_workers_are_capped_at_cores_and_memory_with_a_message(monkeypatch):
    from ctxnav.data import backends

    monkeypatch.setattr(backends, "available_cores", lambda: 2)
    monkeypatch.setattr(backends, "available_memory_bytes", lambda: 1024**3)  # 1 GB: 3 workers of 300 MB
    said: list[str] = []
    assert worker_count(1000, warn=said.append) == 2
    assert said == ["--workers 1000 lowered to 2 (2 cores, 1.0 GB memory available at about 300 MB per worker)"]
    monkeypatch.setattr(backends, "available_cores", lambda: 8)
    assert worker_count(None) == 3 and worker_count(2) == 2
    with pytest.raises(DatasetError, match="--workers: 0"):
        worker_count(0)


def test_a_ray_address_that_does_not_answer_fails_in_bounded_time():
    t0 = time.monotonic()
    with pytest.raises(DatasetError, match=r"--address 127\.0\.0\.1:1: no Ray cluster answers there"):
        probe_ray_address("127.0.0.1:1", timeout_s=2.0)
    assert time.monotonic() - t0 < 10.0
    with pytest.raises(DatasetError, match="not HOST:PORT"):
        probe_ray_address("nowhere")


def test_a_killed_parent_takes_its_pool_workers_with_it(tmp_path):
    pids = tmp_path / "pids"
    pids.mkdir()
    script = textwrap.dedent(f"""
        import os, time
        from ctxnav.data.backends import LocalBackend

        def job(k):
            open(os.path.join({str(pids)!r}, str(os.getpid())), "w").close()
            time.sleep(120)
            return {{"ok": True}}

        LocalBackend(2).run(job, [0, 1], lambda r: None)
    """)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")}
    parent = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        deadline = time.monotonic() + 60
        while len(list(pids.iterdir())) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        workers = [int(p.name) for p in pids.iterdir()]
        assert len(workers) == 2
    finally:
        parent.kill()  # SIGKILL: no cleanup code of the parent runs
        parent.wait()
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie waiting for init to reap it is gone for our purposes
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def test_train_removes_model_files_it_did_not_write(tmp_path):
    from ctxnav.data.outdir import write_marker
    from ctxnav.models import train_models
    from ctxnav.models.synthetic import synthetic_campaign

    out = tmp_path / "m"
    out.mkdir()
    write_marker(out, "models")
    (out / "teb_v9_old.json").write_text("{}")  # another campaign's model
    (out / "validation_old.png").write_bytes(b"png")
    (out / "estimates.json").write_text("{}")
    train_models(synthetic_campaign(configs=(DWA,), steps=60, seed=1), out, seed=0, families=("linear",))
    names = {p.name for p in out.iterdir()}
    assert "teb_v9_old.json" not in names and "validation_old.png" not in names
    assert f"{DWA}.json" in names and json.loads((out / "estimates.json").read_text())["configs"]


def _sleepy_job(pids_dir: str, job: int) -> dict:
    open(os.path.join(pids_dir, str(os.getpid())), "w").close()
    # job 0 ends at once, the others would hold their worker for a minute; chosen by job, not by how many pid
    # files a worker sees, because two workers starting together can both see two and both sleep
    time.sleep(0.2 if job == 0 else 60)
    return {"ok": True}


def test_an_interrupt_stops_the_pool_and_its_workers(tmp_path):
    from functools import partial

    from ctxnav.data.backends import LocalBackend

    def interrupt(record):
        raise KeyboardInterrupt  # what Ctrl-C raises in the parent while it waits for results

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        LocalBackend(2).run(partial(_sleepy_job, str(tmp_path)), list(range(6)), interrupt)
    assert time.monotonic() - t0 < 30  # the 60 s job was not waited for
    workers = [int(p.name) for p in tmp_path.iterdir()]
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert workers and not any(_alive(pid) for pid in workers)


def test_a_scenario_that_cannot_be_written_leaves_nothing_and_is_written_on_rerun(tmp_path, monkeypatch):
    from ctxnav.data.campaign import ensure_store_scenario
    from ctxnav.world import store

    real = store.write_store

    def half_then_full(directory, mission):
        real(directory, mission)
        (Path(directory) / "scenario.yaml").write_text("version: 1\nna")  # cut short by the full disk
        full_disk()

    monkeypatch.setattr(store, "write_store", half_then_full)
    with pytest.raises(WriteError, match=r"store_m1: cannot write the scenario \(No space left on device\)"):
        ensure_store_scenario(tmp_path, 1)
    assert not list((tmp_path / "scenarios").iterdir())
    monkeypatch.setattr(store, "write_store", real)
    path = ensure_store_scenario(tmp_path, 1)
    from ctxnav.world.scenario import load_scenario

    assert load_scenario(path).name and sorted(p.name for p in (tmp_path / "scenarios").iterdir()) == ["store_m1"]
