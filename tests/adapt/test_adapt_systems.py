"""System strings: parsing, the paper's labels, start configurations, supervisor construction."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.adapt import AdaptError, KnowledgeBase, Metacontroller, MetacontrollerSettings
from ctxnav.adapt.systems import (
    HindsightRun,
    is_stochastic,
    make_supervisor,
    oracle_choice,
    parse_system,
    start_config,
    system_label,
)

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


KB3 = KnowledgeBase.from_estimates({"a": {"safety": 0.7, "performance": 0.9},
                                    "b": {"safety": 0.8, "performance": 0.6},
                                    "c": {"safety": 0.9, "performance": 0.3}})


def draws(seed: int | tuple[int, ...], t_end: float = 6.0) -> list[tuple[float, str]]:
    """Return the switches the random baseline asks for over ``t_end`` seconds of 20 Hz cycles."""
    sup = make_supervisor("random", knowledge=KB3, start_config="a", seed=seed,
                          settings=MetacontrollerSettings(reasoning_period_s=0.5))
    config, out = "a", []
    for k in range(round(t_end / 0.05) + 1):
        request = sup.on_cycle(k * 0.05, {"safety": 1.0, "performance": 1.0}, config)
        if request is not None:
            config = request.to_config
            out.append((round(k * 0.05, 6), config))
    return out


def test_random_baseline_draws_every_reasoning_step_from_the_designs_and_repeats_with_its_seed() -> None:
    first = draws((100, 0))
    assert first == draws((100, 0))
    assert first != draws((100, 1))
    assert first and {c for _, c in first} <= {"a", "b", "c"}
    # draws happen at the reasoning period only, and a draw of the running design asks for nothing
    assert all(round(t / 0.5, 6).is_integer() for t, _ in first)
    assert all(x[1] != y[1] for x, y in itertools.pairwise(first))
    assert is_stochastic("random") and not is_stochastic("mros_qm") and not is_stochastic("oracle")


def hindsight(reached: bool = True, contacts: int = 0, safety: float = 0.8, performance: float = 0.5) -> HindsightRun:
    return HindsightRun(reached, contacts, {"safety": safety, "performance": performance})


def test_oracle_picks_the_safest_run_that_meets_the_nfr() -> None:
    # c is safest but touched an obstacle; b reached cleanly with 0.85 >= 0.6: b
    runs = {"a": hindsight(safety=0.75), "b": hindsight(safety=0.85), "c": hindsight(contacts=1, safety=0.95)}
    assert oracle_choice(KB3, runs) == "b"
    # a tie on measured safety goes to the higher utility estimate (a: 0.9)
    runs["a"] = hindsight(safety=0.85)
    assert oracle_choice(KB3, runs) == "a"
    # none meets 0.6: the safest that reached (b), else the safest of all (c)
    low = {"a": hindsight(safety=0.4), "b": hindsight(safety=0.5), "c": hindsight(reached=False, safety=0.55)}
    assert oracle_choice(KB3, low) == "b"
    assert oracle_choice(KB3, {k: hindsight(reached=False, safety=v.measured["safety"]) for k, v in low.items()}) == "c"
    with pytest.raises(AdaptError, match="no hindsight run of c"):
        oracle_choice(KB3, {"a": hindsight(), "b": hindsight()})
    assert make_supervisor("oracle", knowledge=KB3) is None and system_label("oracle") == "oracle"
