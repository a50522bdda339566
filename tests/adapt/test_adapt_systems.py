"""System strings: parsing, the paper's labels, start configurations, supervisor construction."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.adapt import AdaptError, KnowledgeBase, Metacontroller, MetacontrollerSettings
from ctxnav.adapt.systems import make_supervisor, parse_system, start_config, system_label

KB = KnowledgeBase.from_estimates({"dwa_v1_a0_b0": {"safety": 0.6, "performance": 1.0},
                                   "dwa_v2_a1_b0": {"safety": 0.8, "performance": 0.5}})


class ConstModel:
    """A model predicting a constant safety."""

    features = ("narrowness_1m", "od_front_1m")

    def predict(self, narrowness: float, od: float) -> float:
        """Return 0.9."""
        return 0.9


@pytest.mark.parametrize(("system", "label"), [
    ("fixed:dwa_v2_a1_b0", "S0"), ("fixed:dwa_v1_a0_b0", "S1"), ("mros", "MROS"), ("mros_qm", "MROS_qm"),
    ("fixed:teb_v1_a0_b0", "fixed:teb_v1_a0_b0"), ("my_system", "my_system")])
def test_system_labels(system: str, label: str) -> None:
    assert system_label(system) == label


def test_start_configurations() -> None:
    assert start_config("fixed:teb_v2_a1_b1") == "teb_v2_a1_b1"
    assert start_config("mros") == "dwa_v1_a0_b0"
    assert start_config("mros_qm") == "dwa_v1_a0_b0"


@pytest.mark.parametrize(("system", "message"), [
    ("mros-qm", r"unknown system 'mros-qm' \(valid: fixed:<config>, mros, mros_qm, random, oracle\)"),
    ("", "unknown system ''"),
    ("fixed:", "system 'fixed:': missing configuration after 'fixed:'"),
    ("MROS", "unknown system 'MROS'")])
def test_unknown_systems_list_the_valid_forms(system: str, message: str) -> None:
    with pytest.raises(AdaptError, match=message):
        parse_system(system)
    with pytest.raises(AdaptError, match=message):
        start_config(system)
    with pytest.raises(AdaptError, match=message):
        make_supervisor(system, knowledge=KB)


@given(st.text(min_size=1).filter(lambda s: s.strip() != ""))
def test_fixed_round_trip(config: str) -> None:
    spec = parse_system(f"fixed:{config}")
    assert spec.kind == "fixed" and spec.config == config.strip()


def test_make_supervisor() -> None:
    assert make_supervisor("fixed:dwa_v2_a1_b0", knowledge=KB) is None
    mros = make_supervisor("mros", knowledge=KB, models={"dwa_v1_a0_b0": ConstModel()})
    assert isinstance(mros, Metacontroller) and not mros.uses_models and mros.fallback_reason is None
    qm = make_supervisor("mros_qm", knowledge=KB, models={c: ConstModel() for c in KB.configs},
                         settings=MetacontrollerSettings(reasoning_period_s=0.5))
    assert isinstance(qm, Metacontroller) and qm.uses_models and qm.settings.reasoning_period_s == 0.5
    with pytest.warns(RuntimeWarning, match="no quality models given; running on static estimates"):
        qm = make_supervisor("mros_qm", knowledge=KB, models=None)
    assert isinstance(qm, Metacontroller) and not qm.uses_models
    with pytest.raises(AdaptError, match="configuration 'teb_v1_a0_b0' is not a design"):
        make_supervisor("mros", knowledge=KB, start_config="teb_v1_a0_b0")
