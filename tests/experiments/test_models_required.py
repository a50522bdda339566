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
