"""Campaigns: resume after a kill, corrupt files, failing runs, Ray parity, the dataset API."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ctxnav.data import DatasetError, load, run_summaries
from ctxnav.data.backends import LocalBackend, RayBackend, SerialBackend, make_backend
from ctxnav.data.campaign import CampaignSpec, CorridorMatrix, StoreMatrix, load_spec
from ctxnav.data.collect import collect

TINY = CampaignSpec(configs=["dwa_v1_a0_b0", "dwa_v2_a1_b0"], corridors=CorridorMatrix(widths=[4.0], clutters=[8.0],
                                                                                       instances=2),
                    store=StoreMatrix(missions=[], seeds=0))


def _quiet(_msg: str) -> None:
    pass


def dataset_fingerprint(root: Path) -> dict[str, object]:
    """Return every run file's bytes (summaries without the wall time, which is not deterministic)."""
    out: dict[str, object] = {}
    for run in sorted((root / "runs").iterdir()):
        if run.name.startswith("."):
            continue
        summary = json.loads((run / "summary.json").read_text())
        summary.pop("wall_time_s")
        out[f"{run.name}/summary.json"] = summary
        out[f"{run.name}/timeseries.parquet"] = (run / "timeseries.parquet").read_bytes()
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ref")
    report = collect(root, TINY, backend=SerialBackend(), progress=False, warn=_quiet)
    assert (report.total, report.ran, report.failed) == (4, 4, 0)
    return root


def test_layout_manifest_and_keys(reference):
    manifest = json.loads((reference / "manifest.json").read_text())
    assert manifest["status"] == {"total": 4, "done": 4, "failed": 0, "complete": True, "failed_runs": []}
    assert manifest["spec"]["configs"] == ["dwa_v1_a0_b0", "dwa_v2_a1_b0"]
    assert {"numpy", "numba", "ctxnav"} <= set(manifest["versions"])
    assert len(manifest["jobs"]) == 4
    runs = sorted(p.name for p in (reference / "runs").iterdir())
    assert runs == sorted(j["run_id"] for j in manifest["jobs"])
    summary = json.loads((reference / "runs" / runs[0] / "summary.json").read_text())
    assert {"config", "env_type", "instance", "seed", "outcome", "avg_safety"} <= set(summary)
    assert summary["env_type"] == "corridor_w4_C8"


def test_dataset_api_returns_all_steps_with_keys(reference):
    frame = load(reference)
    assert list(frame.columns[:5]) == ["run_id", "config", "env_type", "instance", "seed"]
    assert {"safety", "narrowness_1m", "od_front_1m", "t"} <= set(frame.columns)
    assert frame["run_id"].nunique() == 4
    only = load(reference, configs=["dwa_v2_a1_b0"])
    assert set(only["config"]) == {"dwa_v2_a1_b0"}
    assert len(only) + len(load(reference, configs=["dwa_v1_a0_b0"])) == len(frame)
    with pytest.raises(DatasetError, match="no finished run matches"):
        load(reference, env_prefix="store")
    assert len(run_summaries(reference)) == 4


def test_resume_skips_finished_runs(reference, tmp_path):
    report = collect(reference, TINY, backend=SerialBackend(), progress=False, warn=_quiet)
    assert (report.skipped, report.ran) == (4, 0)


def test_other_spec_in_same_directory_is_refused(reference):
    other = TINY.model_copy(update={"seed": 5})
    with pytest.raises(DatasetError, match="campaign with another spec"):
        collect(reference, other, backend=SerialBackend(), progress=False, warn=_quiet)


def test_corrupt_parquet_is_detected_and_rerun(reference, tmp_path):
    import shutil

    root = tmp_path / "c"
    shutil.copytree(reference, root)
    victim = sorted((root / "runs").iterdir())[1]
    (victim / "timeseries.parquet").write_bytes(b"PAR1 garbage")
    with pytest.raises(DatasetError, match="corrupt Parquet file"):
        load(root)
    warnings: list[str] = []
    report = collect(root, TINY, backend=SerialBackend(), progress=False, warn=warnings.append)
    assert report.corrupt == [victim.name] and report.ran == 1
    assert any("corrupt run" in w for w in warnings)
    assert dataset_fingerprint(root) == dataset_fingerprint(reference)


def test_failing_run_is_recorded_and_campaign_goes_on(tmp_path, monkeypatch):
    from ctxnav.nav import mission

    original = mission.MissionRunner.run

    def flaky(self, config, **kwargs):
        if config == "dwa_v2_a1_b0":
            raise RuntimeError("planner exploded")
        return original(self, config, **kwargs)

    monkeypatch.setattr(mission.MissionRunner, "run", flaky)
    messages: list[str] = []
    report = collect(tmp_path, TINY, backend=SerialBackend(), progress=False, warn=messages.append)
    assert (report.ran, report.failed) == (2, 2)
    failures = sorted((tmp_path / "failures").iterdir())
    assert len(failures) == 2
    record = json.loads(failures[0].read_text())
    assert record["error"] == "RuntimeError: planner exploded" and record["config"] == "dwa_v2_a1_b0"
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["status"]["failed"] == 2 and not manifest["status"]["complete"]
    # the failed runs are run again on resume; once they succeed their failure records go away
    monkeypatch.setattr(mission.MissionRunner, "run", original)
    report = collect(tmp_path, TINY, backend=SerialBackend(), progress=False, warn=messages.append)
    assert (report.skipped, report.ran, report.failed) == (2, 2, 0)
    assert not list((tmp_path / "failures").iterdir())


@pytest.mark.slow
def test_killed_campaign_resumes_to_the_same_dataset(reference, tmp_path):
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(yaml.safe_dump(TINY.model_dump(mode="json")))
    root = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ctxnav.cli", "collect", "--spec", str(spec_file), "--out", str(root),
           "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        if any((p / "summary.json").exists() for p in root.glob("runs/*")):
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = [p for p in (root / "runs").iterdir() if (p / "summary.json").exists()]
    assert 1 <= len(finished) < 4
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert not [p for p in (root / "runs").iterdir() if p.name.startswith(".")]
    assert dataset_fingerprint(root) == dataset_fingerprint(reference)


@pytest.mark.slow
def test_process_pool_matches_serial(reference, tmp_path):
    collect(tmp_path, TINY, backend=LocalBackend(2), progress=False, warn=_quiet)
    assert dataset_fingerprint(tmp_path) == dataset_fingerprint(reference)


@pytest.mark.slow
def test_ray_backend_matches_local(reference, tmp_path):
    pytest.importorskip("ray", reason="the ray extra is installed by make test")
    collect(tmp_path, TINY, backend=RayBackend(workers=2), progress=False, warn=_quiet)
    assert dataset_fingerprint(tmp_path) == dataset_fingerprint(reference)


def test_spec_yaml_errors_name_the_field(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text("corridors: {widths: [4], instances: -1}\n")
    with pytest.raises(DatasetError, match=r"field 'corridors.instances'"):
        load_spec(path)
    path.write_text("corridors: {widths: [4]}\ncolour: blue\n")
    with pytest.raises(DatasetError, match="field 'colour'"):
        load_spec(path)
    with pytest.raises(DatasetError, match="unknown backend 'slurm'"):
        make_backend("slurm")


def test_not_a_campaign_directory(tmp_path):
    with pytest.raises(DatasetError, match="not a campaign directory"):
        load(tmp_path)
