"""mros_qm needs a model that loads for every configuration of the knowledge base, unless told otherwise."""

from __future__ import annotations

import json

import pytest

from ctxnav.experiments.experiment import load_knowledge_models
from ctxnav.models.errors import ModelFileError

DWA, TEB = "dwa_v1_a0_b0", "teb_v2_a1_b1"


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory):
    from ctxnav.models import train_models
    from ctxnav.models.synthetic import synthetic_campaign

    out = tmp_path_factory.mktemp("m")
    train_models(synthetic_campaign(configs=(DWA, TEB), steps=60, seed=2), out, seed=0, families=("linear",))
    return out


def test_every_model_loads(models_dir):
    assert set(load_knowledge_models(models_dir, [DWA, TEB])) == {DWA, TEB}


@pytest.mark.parametrize(("content", "why"), [
    ("{not json", "invalid JSON"),
    ("", "invalid JSON"),
    ('{"format": "x"}', "field"),
    (None, "model file does not exist"),
])
def test_a_model_that_does_not_load_is_an_error_naming_the_file(models_dir, tmp_path, content, why):
    broken = tmp_path / "m"
    broken.mkdir()
    for p in models_dir.glob("*.json"):
        (broken / p.name).write_bytes(p.read_bytes())
    if content is None:
        (broken / f"{TEB}.json").unlink()
    else:
        (broken / f"{TEB}.json").write_text(content)
    with pytest.raises(ModelFileError, match=rf"{TEB}\.json: .*{why}.*--allow-partial-models"):
        load_knowledge_models(broken, [DWA, TEB])
    said: list[str] = []
    models = load_knowledge_models(broken, [DWA, TEB], allow_partial=True, warn=said.append)
    assert set(models) == {DWA} and len(said) == 1 and f"{TEB}.json" in said[0]


def test_another_configurations_file_is_refused(models_dir, tmp_path):
    swapped = tmp_path / "m"
    swapped.mkdir()
    for p in models_dir.glob("*.json"):
        (swapped / p.name).write_bytes(p.read_bytes())
    (swapped / f"{TEB}.json").write_bytes((models_dir / f"{DWA}.json").read_bytes())
    with pytest.raises(ModelFileError, match="does not match the file name"):
        load_knowledge_models(swapped, [DWA, TEB])
    assert json.loads((swapped / f"{TEB}.json").read_text())["config"] == DWA


def _fail(job):
    return {"run_id": job.run_id, "ok": False, "error": "RuntimeError: boom"}


def test_an_experiment_whose_runs_all_failed_writes_no_table(tmp_path, monkeypatch):
    from ctxnav.data.backends import SerialBackend
    from ctxnav.experiments import experiment
    from ctxnav.experiments.errors import ExperimentError

    monkeypatch.setattr(experiment, "execute_experiment_job", _fail)
    with pytest.raises(ExperimentError, match=r"none of the 2 runs finished, so no table or figure was written"):
        experiment.run_experiment(tmp_path / "e", models_dir=None, systems=("fixed:dwa_v1_a0_b0",), runs=2,
                                  missions=(1,), backend=SerialBackend(), progress=False, warn=lambda m: None)
    assert not (tmp_path / "e" / "results.csv").exists() and not (tmp_path / "e" / "figure.png").exists()


def test_the_experiment_command_exits_1_when_some_runs_failed(tmp_path, monkeypatch, models_dir):
    from typer.testing import CliRunner

    from ctxnav.cli import app
    from ctxnav.data import backends
    from ctxnav.experiments import experiment

    def fail_mros_qm(job):
        if job.system == "mros_qm":
            return _fail(job)
        _fake_run(job)
        return {"run_id": job.run_id, "ok": True, "outcome": "reached"}

    monkeypatch.setattr(experiment, "execute_experiment_job", fail_mros_qm)
    monkeypatch.setattr(backends, "make_backend", lambda *a, **k: backends.SerialBackend())
    result = CliRunner().invoke(app, ["experiment", "--models", str(models_dir), "--out", str(tmp_path / "e"),
                                      "--runs", "1"])
    assert result.exit_code == 1, result.output
    assert "3 runs failed" in result.output and (tmp_path / "e" / "results.csv").exists()


def _fake_run(job) -> None:
    """Write a finished run for ``job`` without a mission."""
    import pandas as pd

    from ctxnav.data import rundir
    from ctxnav.data.outdir import prepare_output_dir

    out = prepare_output_dir(f"{job.out_dir}/runs/{job.run_id}", "run")
    rundir.write_parquet_atomic(pd.DataFrame({"t": [0.0]}), out / rundir.TIMESERIES)
    rundir.write_json_atomic({"outcome": "reached", "rows": 1, "time_to_completion_s": 10.0, "avg_safety": 0.9,
                              "min_safety": 0.8, "time_below_threshold_s": 0.0, "adaptations": [], "contacts": 0},
                             out / rundir.SUMMARY)
