"""Model files: exact round trip, identical predictions, clean failures on tampered files."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ctxnav.models import ModelFileError, TrainingResult, load, read_model_file
from ctxnav.models.modelfile import write_model_file


def _models_by_family(trained: TrainingResult, tmp_path: Path) -> dict[str, Path]:
    """Write one model file per family (the kept fit of each) and return their paths."""
    from ctxnav.models.training import _model_document

    outcome = next(iter(trained.outcomes.values()))
    paths = {}
    for family, fam in outcome.families.items():
        base = outcome.document.model_dump(mode="json")
        document = _model_document(
            outcome.config, family, fam.best.estimator, tuple(base["features"]), base["training"], base["scores"]
        )
        directory = tmp_path / family
        write_model_file(directory / f"{outcome.config}.json", document)
        paths[family] = directory
    return paths


def test_every_family_round_trips_exactly(trained: TrainingResult, tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    n, od = rng.uniform(0.0, 4.0, 500), rng.uniform(0.0, 1.0, 500)
    outcome = next(iter(trained.outcomes.values()))
    for family, directory in _models_by_family(trained, tmp_path).items():
        before = outcome.families[family].best.model
        after = load(directory)[outcome.config]
        assert after.family == family and after.features == before.features
        np.testing.assert_array_equal(after.predict_many(n, od), before.predict_many(n, od))
        assert [after.predict(a, b) for a, b in zip(n[:50], od[:50], strict=True)] == [
            before.predict(a, b) for a, b in zip(n[:50], od[:50], strict=True)
        ]
        path = directory / f"{outcome.config}.json"
        document = read_model_file(path)
        write_model_file(tmp_path / "again" / path.name, document)
        assert (tmp_path / "again" / path.name).read_bytes() == path.read_bytes()


def test_trained_models_predict_identically_after_load(trained: TrainingResult) -> None:
    assert trained.out_dir is not None
    loaded = load(trained.out_dir)
    assert sorted(loaded) == sorted(trained.models)
    rng = np.random.default_rng(1)
    n, od = rng.uniform(0.0, 4.0, 300), rng.uniform(0.0, 1.0, 300)
    for config, model in trained.models.items():
        np.testing.assert_array_equal(loaded[config].predict_many(n, od), model.predict_many(n, od))
        assert loaded[config].predict(1.2, 0.3) == model.predict(1.2, 0.3)


Mutation = Callable[[dict[str, Any]], None]


def _set(path: str, value: Any) -> Mutation:
    """Return a mutation setting the dotted ``path`` to ``value``."""

    def mutate(doc: dict[str, Any]) -> None:
        """Set the field."""
        *parents, last = path.split(".")
        node: Any = doc
        for p in parents:
            node = node[int(p)] if isinstance(node, list) else node[p]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value

    return mutate


def _delete(path: str) -> Mutation:
    """Return a mutation deleting the dotted ``path``."""

    def mutate(doc: dict[str, Any]) -> None:
        """Delete the field."""
        *parents, last = path.split(".")
        node: Any = doc
        for p in parents:
            node = node[p]
        del node[last]

    return mutate


POLY_CASES: list[tuple[str, Mutation, str]] = [
    ("version", _set("format_version", 2), r"field 'format_version': unsupported version 2"),
    ("format", _set("format", "pickle"), r"field 'format'"),
    ("hash missing", _delete("training.data_sha256"), r"field 'training.data_sha256': Field required"),
    ("hash malformed", _set("training.data_sha256", "abc"), r"field 'training.data_sha256'"),
    ("row length", _set("polynomial.coefficients.1", [0.1]), r"field 'polynomial': coefficients row 1 has 1"),
    ("rows", _set("polynomial.degree", 6), r"field 'polynomial': coefficients has \d rows"),
    ("scale", _set("polynomial.scale", [1.0, 0.0]), r"field 'polynomial': scale must be positive"),
    ("family", _set("family", "svm"), r"field 'family'"),
    ("features", _set("features", ["od_1m", "narrowness_1m"]), r"field '<root>': features must be"),
    ("extra field", _set("exec", "import os"), r"field 'exec': Extra inputs are not permitted"),
    ("config", _set("config", "other"), r"field 'config': 'other' does not match the file name"),
    ("params missing", _delete("polynomial"), r"family polynomial needs 'polynomial' parameters"),
    ("clip", _set("output_clip", [0.0, 2.0]), r"output_clip must be"),
]

FOREST_CASES: list[tuple[str, Mutation, str]] = [
    ("lengths", _set("forest.value", [0.5]), r"field 'forest': value has 1 entries"),
    ("cycle", _set("forest.left.0", 0), r"field 'forest': left\[0\] does not point forward"),
    ("leaf mix", _set("forest.right.0", -1), r"field 'forest': a node must be a leaf"),
    ("feature", _set("forest.feature.0", 5), r"field 'forest': feature must be 0"),
    ("roots", _set("forest.roots.0", 3), r"field 'forest': roots must start at 0"),
    ("nan", _set("forest.threshold.0", float("nan")), r"non-finite number NaN"),
]


@pytest.fixture
def family_dirs(trained: TrainingResult, tmp_path: Path) -> dict[str, Path]:
    """Return one directory per family holding that family's model file."""
    return _models_by_family(trained, tmp_path / "src")


def _tamper(source: Path, tmp_path: Path, mutate: Mutation) -> Path:
    """Copy the model file of ``source`` into a new directory with ``mutate`` applied."""
    path = next(source.glob("*.json"))
    directory = tmp_path / "tampered"
    directory.mkdir()
    doc = json.loads(path.read_text())
    mutate(doc)
    (directory / path.name).write_text(json.dumps(doc))
    return directory


@pytest.mark.parametrize(("name", "mutate", "message"), POLY_CASES, ids=[c[0] for c in POLY_CASES])
def test_tampered_polynomial_file_fails_cleanly(
    family_dirs: dict[str, Path], tmp_path: Path, name: str, mutate: Mutation, message: str
) -> None:
    directory = _tamper(family_dirs["polynomial"], tmp_path, mutate)
    with pytest.raises(ModelFileError, match=message) as info:
        load(directory)
    assert str(info.value).startswith(str(directory)) and "\n" not in str(info.value)


@pytest.mark.parametrize(("name", "mutate", "message"), FOREST_CASES, ids=[c[0] for c in FOREST_CASES])
def test_tampered_forest_file_fails_cleanly(
    family_dirs: dict[str, Path], tmp_path: Path, name: str, mutate: Mutation, message: str
) -> None:
    directory = _tamper(family_dirs["random_forest"], tmp_path, mutate)
    with pytest.raises(ModelFileError, match=message) as info:
        load(directory)
    assert str(info.value).startswith(str(directory)) and "\n" not in str(info.value)


def test_nan_coefficient_fails_cleanly(family_dirs: dict[str, Path], tmp_path: Path) -> None:
    directory = _tamper(family_dirs["linear"], tmp_path, _set("polynomial.coefficients.0.0", float("nan")))
    with pytest.raises(ModelFileError, match=r"\.json: invalid JSON: non-finite number NaN"):
        load(directory)


def test_linear_family_with_higher_degree_fails(family_dirs: dict[str, Path], tmp_path: Path) -> None:
    def mutate(doc: dict[str, Any]) -> None:
        """Replace the parameters by a valid degree-2 polynomial."""
        doc["polynomial"] = {"degree": 2, "center": [0, 0], "scale": [1, 1], "coefficients": [[0, 0, 0], [0, 0], [0]]}

    directory = _tamper(family_dirs["linear"], tmp_path, mutate)
    with pytest.raises(ModelFileError, match="family linear needs degree 1"):
        load(directory)


def test_broken_json_and_missing_directories_fail_cleanly(family_dirs: dict[str, Path], tmp_path: Path) -> None:
    directory = tmp_path / "broken"
    shutil.copytree(family_dirs["linear"], directory)
    path = next(directory.glob("*.json"))
    path.write_text(path.read_text()[:40])
    with pytest.raises(ModelFileError, match=rf"{path.name}: invalid JSON at line \d+ column \d+"):
        load(directory)
    path.write_text("[1, 2]")
    with pytest.raises(ModelFileError, match="field '<root>': expected a JSON object, got list"):
        load(directory)
    with pytest.raises(ModelFileError, match="models directory does not exist"):
        load(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelFileError, match=r"no model files \(<config>.json\) found"):
        load(tmp_path / "empty")
