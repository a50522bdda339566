"""Knowledge base: construction from estimates, validation, and YAML loading with its errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ctxnav.adapt import (
    NFR,
    AdaptError,
    Function,
    FunctionDesign,
    KnowledgeBase,
    Objective,
    QualityAttribute,
    load_knowledge,
)
from ctxnav.models import QualityEstimate

ESTIMATES = {
    "dwa_v1_a0_b0": {"safety": 0.62, "performance": 1.0, "n_runs": 20},
    "dwa_v2_a1_b0": {"safety": 0.81, "performance": 0.55},
}


def write_estimates(directory: Path) -> None:
    """Write a models-package estimates.json with the two configurations of ESTIMATES."""
    directory.mkdir(parents=True, exist_ok=True)
    configs = {c: {"avg_safety": v["safety"], "performance": v["performance"], "mean_time_to_completion_s": 30.0,
                   "n_runs": 4, "n_completed_runs": 4} for c, v in ESTIMATES.items()}
    (directory / "estimates.json").write_text(json.dumps({
        "format": "ctxnav-quality-estimates", "format_version": 1, "source": "test",
        "performance_definition": "test", "configs": configs}))


def test_from_estimates_builds_one_design_per_configuration() -> None:
    kb = KnowledgeBase.from_estimates(ESTIMATES)
    assert kb.configs == ("dwa_v1_a0_b0", "dwa_v2_a1_b0")
    fd = kb.design("dwa_v2_a1_b0")
    assert fd.name == "dwa_v2_a1_b0" and dict(fd.estimates) == {"safety": 0.81, "performance": 0.55}
    assert dict(kb.design("dwa_v1_a0_b0").estimates) == {"safety": 0.62, "performance": 1.0}  # n_runs dropped
    assert kb.function.name == "navigate" and kb.objective.nfrs == (NFR("safety", 0.6),)
    assert str(kb.objective.nfrs[0]) == "safety >= 0.6"
    assert kb.quality_attribute("performance").column == "performance"


def test_from_estimates_honours_configs_order_and_nfrs() -> None:
    kb = KnowledgeBase.from_estimates(ESTIMATES, configs=["dwa_v2_a1_b0"],
                                      nfrs=(NFR("safety", 0.7), NFR("performance", 0.5)))
    assert kb.configs == ("dwa_v2_a1_b0",)
    assert kb.objective.nfrs[1] == NFR("performance", 0.5)
    with pytest.raises(AdaptError, match="estimates: no entry for configuration 'teb_v1_a0_b0'"):
        KnowledgeBase.from_estimates(ESTIMATES, configs=["teb_v1_a0_b0"])


def test_from_estimates_accepts_models_quality_estimates() -> None:
    est = {"dwa_v1_a0_b0": QualityEstimate(config="dwa_v1_a0_b0", avg_safety=0.6, performance=1.0,
                                           mean_time_to_completion_s=30.0, n_runs=4, n_completed_runs=4)}
    kb = KnowledgeBase.from_estimates(est)
    assert dict(kb.design("dwa_v1_a0_b0").estimates) == {"safety": 0.6, "performance": 1.0}
    with pytest.raises(AdaptError, match=r"estimates\.x: expected a mapping qa -> value or a QualityEstimate"):
        KnowledgeBase.from_estimates({"x": 0.5})


def test_design_estimates_are_read_only() -> None:
    fd = FunctionDesign("a", "a", {"safety": 0.5, "performance": 0.5})
    with pytest.raises(TypeError):
        fd.estimates["safety"] = 1.0  # type: ignore[index]


def _kb(designs: tuple[FunctionDesign, ...], **kwargs: object) -> KnowledgeBase:
    """Return a knowledge base of ``designs`` for function navigate."""
    return KnowledgeBase(function=Function("navigate", designs), **kwargs)  # type: ignore[arg-type]


GOOD = FunctionDesign("a", "cfg_a", {"safety": 0.7, "performance": 0.5})


@pytest.mark.parametrize(("designs", "kwargs", "message"), [
    ((), {}, "designs: function 'navigate' has no design"),
    ((GOOD, FunctionDesign("a", "cfg_b", GOOD.estimates)), {}, "designs.1.name: duplicate design name 'a'"),
    ((GOOD, FunctionDesign("b", "cfg_a", GOOD.estimates)), {}, "designs.1.config: configuration 'cfg_a'"),
    ((FunctionDesign("a", "cfg_a", {"safety": 0.7}),), {},
     r"designs.0.estimates: missing \['performance'\] \(design 'a'\)"),
    ((FunctionDesign("a", "cfg_a", {"safety": 0.7, "performance": 0.5, "energy": 1.0}),), {},
     "designs.0.estimates.energy: not a quality attribute"),
    ((FunctionDesign("a", "cfg_a", {"safety": float("nan"), "performance": 0.5}),), {},
     "designs.0.estimates.safety: must be a finite number"),
    ((GOOD,), {"objective": Objective("navigate", (NFR("energy", 0.1),))}, "nfrs.0.qa: 'energy' is not"),
    ((GOOD,), {"objective": Objective("navigate", (NFR("safety", float("inf")),))}, "nfrs.0.min: must be a finite"),
    ((GOOD,), {"objective": Objective("dock")}, "objective.function: 'dock' is not the function 'navigate'"),
    ((GOOD,), {"utility": "energy"}, "utility: 'energy' is not a quality attribute"),
    ((GOOD,), {"quality_attributes": (QualityAttribute("performance"),)}, "quality_attributes: 'safety' is"),
    ((GOOD,), {"quality_attributes": (QualityAttribute("safety"), QualityAttribute("safety"))},
     "quality_attributes: duplicate names"),
])
def test_inconsistent_knowledge_is_rejected(designs: tuple[FunctionDesign, ...], kwargs: dict[str, object],
                                            message: str) -> None:
    with pytest.raises(AdaptError, match=message):
        _kb(designs, **kwargs)


def test_unknown_design_and_quality_attribute() -> None:
    kb = _kb((GOOD,))
    with pytest.raises(AdaptError, match=r"configuration 'nope' is not a design .*known: cfg_a"):
        kb.design("nope")
    with pytest.raises(AdaptError, match="'energy' is not a quality attribute"):
        kb.quality_attribute("energy")


def test_load_full_yaml(tmp_path: Path) -> None:
    path = tmp_path / "kb.yaml"
    path.write_text("""version: 1
quality_attributes:
  - {name: safety}
  - {name: performance, metric: performance_1s}
  - {name: comfort}
utility: performance
nfrs:
  - {qa: safety, min: 0.65}
  - {qa: performance, min: 0.2}
designs:
  - {config: dwa_v1_a0_b0, estimates: {safety: 0.62, performance: 1.0, comfort: 0.4}}
  - {name: careful, config: teb_v2_a1_b1, estimates: {safety: 0.9, performance: 0.4}}
""")
    kb = load_knowledge(path)
    assert kb.configs == ("dwa_v1_a0_b0", "teb_v2_a1_b1")
    assert kb.design("teb_v2_a1_b1").name == "careful"
    assert kb.objective.nfrs == (NFR("safety", 0.65), NFR("performance", 0.2))
    assert kb.quality_attribute("performance").column == "performance_1s"
    assert dict(kb.design("dwa_v1_a0_b0").estimates)["comfort"] == 0.4


def test_load_yaml_with_estimates_file(tmp_path: Path) -> None:
    write_estimates(tmp_path / "models")
    path = tmp_path / "kb.yaml"
    path.write_text("version: 1\nestimates: models\nnfrs: [{qa: safety, min: 0.7}]\n")
    kb = load_knowledge(path)
    assert kb.configs == ("dwa_v1_a0_b0", "dwa_v2_a1_b0")
    assert dict(kb.design("dwa_v2_a1_b0").estimates) == {"safety": 0.81, "performance": 0.55}
    # designs listed explicitly take their estimates from the file, overridden field by field
    path.write_text("version: 1\nestimates: models/estimates.json\n"
                    "designs: [{config: dwa_v2_a1_b0, estimates: {performance: 0.6}}]\n")
    kb = load_knowledge(path)
    assert kb.configs == ("dwa_v2_a1_b0",)
    assert dict(kb.design("dwa_v2_a1_b0").estimates) == {"safety": 0.81, "performance": 0.6}


@pytest.mark.parametrize(("body", "message"), [
    ("version: 1\ndesigns: []\nbogus: 1\n", "field 'bogus': Extra inputs are not permitted"),
    ("version: 2\n", "field 'version': Input should be 1"),
    ("- 1\n- 2\n", "expected a mapping with 'version: 1'"),
    ("version: 1\nnfrs: [{qa: safety}]\n", "field 'nfrs.0.min': Field required"),
    ("version: 1\nnfrs: [{qa: safety, min: .nan}]\n", "field 'nfrs.0.min': Input should be a finite number"),
    ("version: 1\ndesigns: [{config: a, estimates: {safety: 0.7, performance: 0.5}, speed: 2}]\n",
     "field 'designs.0.speed': Extra inputs"),
    ("version: 1\n", "field 'designs': no designs and no estimates file"),
    ("version: 1\ndesigns: [{config: a, estimates: {safety: 0.7}}]\n",
     r"field designs.0.estimates: missing \['performance'\]"),
    ("version: 1\ndesigns: [{config: a, estimates: {safety: 0.7, performance: 0.5, energy: 1}}]\n",
     "field 'designs.0.estimates.energy': not a quality attribute"),
    ("version: 1\nnfrs: [{qa: energy, min: 0.1}]\ndesigns: [{config: a, estimates: {safety: 1, performance: 1}}]\n",
     "field nfrs.0.qa: 'energy' is not a quality attribute"),
    ("version: 1\nestimates: nowhere\n", "field 'estimates': .*nowhere/estimates.json: estimates file does not exist"),
    ("version: [1\n", r"malformed YAML \(line \d+, column \d+"),
])
def test_bad_yaml_names_file_and_field(tmp_path: Path, body: str, message: str) -> None:
    path = tmp_path / "kb.yaml"
    path.write_text(body)
    with pytest.raises(AdaptError, match=f"kb.yaml: {message}"):
        load_knowledge(path)


def test_corrupt_estimates_file_is_reported(tmp_path: Path) -> None:
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "estimates.json").write_text('{"format": "ctxnav-quality-estimates"}')
    path = tmp_path / "kb.yaml"
    path.write_text("version: 1\nestimates: models\n")
    with pytest.raises(AdaptError, match=r"kb.yaml: field 'estimates': .*estimates.json: field 'format_version'"):
        load_knowledge(path)


def test_missing_yaml_file(tmp_path: Path) -> None:
    with pytest.raises(AdaptError, match=r"absent\.yaml: cannot read knowledge base"):
        load_knowledge(tmp_path / "absent.yaml")
