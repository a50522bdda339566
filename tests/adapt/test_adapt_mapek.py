"""MAPE-K loop: analyze on measured/predicted safety, plan by utility or safety, timing, smoothing, fallback."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from ctxnav.adapt import (
    NFR,
    AdaptError,
    GroundingStatus,
    KnowledgeBase,
    Metacontroller,
    MetacontrollerSettings,
)

ESTIMATES = {
    "fast": {"safety": 0.70, "performance": 0.90},
    "mid": {"safety": 0.75, "performance": 0.60},
    "safe": {"safety": 0.90, "performance": 0.30},
}
FEATURES = ("narrowness_1m", "od_front_1m")
DT = 0.05


class LineModel:
    """Safety model ``1 - slope * od`` (narrowness ignored), counting its calls."""

    def __init__(self, slope: float, features: tuple[str, str] = FEATURES) -> None:
        """Store the slope and the feature columns."""
        self.features = features
        self.slope = slope
        self.calls = 0

    def predict(self, narrowness: float, od: float) -> float:
        """Return 1 - slope * od."""
        self.calls += 1
        return 1.0 - self.slope * od


class RaisingModel:
    """A model whose prediction always fails."""

    features = FEATURES

    def predict(self, narrowness: float, od: float) -> float:
        """Raise."""
        raise ValueError("coefficients corrupt")


class NanModel:
    """A model that predicts NaN."""

    features = FEATURES

    def predict(self, narrowness: float, od: float) -> float:
        """Return NaN."""
        return math.nan


def kb(nfrs: tuple[NFR, ...] = (NFR("safety", 0.6),)) -> KnowledgeBase:
    """Return the three-design knowledge base of these tests."""
    return KnowledgeBase.from_estimates(ESTIMATES, nfrs=nfrs)


def line_models() -> dict[str, LineModel]:
    """Return models with od = 0.3 -> fast 0.4, mid 0.7, safe 0.85; od = 0.1 -> 0.8, 0.9, 0.95."""
    return {"fast": LineModel(2.0), "mid": LineModel(1.0), "safe": LineModel(0.5)}


def metrics(safety: float = 1.0, od: float = 0.1, performance: float = 0.8) -> dict[str, float]:
    """Return one cycle's observer columns."""
    return {"safety": safety, "performance": performance, "narrowness_1m": 1.5, "od_front_1m": od,
            "od_1m": od, "d_obs": 2.0}


def drive(mc: Metacontroller, columns: Callable[[float], Mapping[str, float]], config: str, t_end: float,
          t_start: float = 0.0) -> tuple[list[tuple[float, str]], str]:
    """Run 20 Hz cycles from t_start to t_end, applying switches; return (time, new config) per switch."""
    switches = []
    for k in range(round(t_start / DT), round(t_end / DT) + 1):
        t = k * DT
        request = mc.on_cycle(t, columns(t), config)
        if request is not None:
            config = request.to_config
            switches.append((round(t, 6), config))
    return switches, config


def test_switches_away_when_predicted_safety_drops_below_nfr() -> None:
    mc = Metacontroller(kb(), models=line_models())
    switches, _ = drive(mc, lambda t: metrics(od=0.1 if t < 2.2 else 0.3), "fast", 5.0)
    # reasoning at 2 s still sees od 0.1 only; at 3 s the window holds od 0.3 (fast 0.4 < 0.6);
    # mid (0.7) and safe (0.85) meet the NFR, mid has the higher utility
    assert switches == [(3.0, "mid")]
    record = mc.adaptations[0]
    assert record.reason == "predicted safety 0.400 < 0.6"
    assert record.source == "models" and record.rule == "utility"
    assert record.predicted_from["safety"] == pytest.approx(0.4)
    assert record.predicted_to == pytest.approx({"safety": 0.7, "performance": 0.6})
    assert record.measured == pytest.approx({"safety": 1.0, "performance": 0.8})
    assert record.environment == pytest.approx({"narrowness_1m": 1.5, "od_front_1m": 0.3})


def test_keeps_the_design_while_predicted_and_measured_safety_meet_the_nfr() -> None:
    mc = Metacontroller(kb(), models=line_models())
    switches, _ = drive(mc, lambda t: metrics(od=0.1), "fast", 6.0)
    assert switches == []
    assert mc.adaptations == ()
    assert mc.grounding is not None and mc.grounding.status is GroundingStatus.OK


def test_no_switch_back_once_the_environment_is_benign_again() -> None:
    mc = Metacontroller(kb(), models=line_models())
    switches, config = drive(mc, lambda t: metrics(od=0.3 if t < 2.0 else 0.1), "fast", 6.0)
    # MROS adapts only when the objective is in error; mid stays fine in the open, so it stays
    assert switches == [(1.0, "mid")] and config == "mid"


SAFEST = MetacontrollerSettings(no_candidate="safest")


def test_mros_adapts_nothing_when_no_design_meets_the_nfr() -> None:
    mc = Metacontroller(kb(), models=line_models())
    # od 0.9: fast 0 (clipped), mid 0.1, safe 0.55 -> all below 0.6: MROS finds no function design
    switches, _ = drive(mc, lambda t: metrics(od=0.9), "fast", 3.0)
    assert switches == []
    assert mc.grounding is not None and mc.grounding.status is GroundingStatus.IN_ERROR
    decision = mc.analyze_and_plan(3.0)
    assert decision.in_error and decision.chosen is None and decision.rule is None


def test_picks_the_safest_when_no_design_meets_the_nfr_with_ctxnavs_rule() -> None:
    mc = Metacontroller(kb(), models=line_models(), settings=SAFEST)
    # od 0.9: fast 0 (clipped), mid 0.1, safe 0.55 -> all below 0.6
    switches, _ = drive(mc, lambda t: metrics(od=0.9), "fast", 1.0)
    assert switches == [(1.0, "safe")]
    assert mc.adaptations[0].rule == "safest"
    assert mc.adaptations[0].predicted_from["safety"] == 0.0


def test_a_blocked_robot_walks_the_designs_that_meet_the_nfr_then_stays() -> None:
    # in contact every design measures safety 0: each is logged in turn (MROS' fd_error_log); by their
    # estimates fast, mid and safe all meet 0.6, so the walk is fast -> mid -> safe, then no design is left
    mc = Metacontroller(kb(), models=None)
    switches, _ = drive(mc, lambda t: metrics(safety=0.0), "fast", 6.0)
    assert switches == [(1.0, "mid"), (2.0, "safe")]
    # with the models only the designs predicted to meet 0.6 in this environment are candidates
    mc = Metacontroller(kb(), models=line_models())
    switches, _ = drive(mc, lambda t: metrics(safety=0.0, od=0.3), "fast", 6.0)
    assert switches == [(1.0, "mid"), (2.0, "safe")]
    mc = Metacontroller(kb(), models=line_models())
    # od 0.45: fast 0.1, mid 0.55, safe 0.775 -> safe alone is a candidate; once it is logged nothing is left
    switches, _ = drive(mc, lambda t: metrics(safety=0.0, od=0.45), "fast", 6.0)
    assert switches == [(1.0, "safe")]


def test_running_safest_design_in_error_keeps_running_without_request() -> None:
    mc = Metacontroller(kb(), models=line_models())
    switches, _ = drive(mc, lambda t: metrics(od=0.9), "safe", 3.0)
    assert switches == []
    assert mc.grounding is not None and mc.grounding.status is GroundingStatus.IN_ERROR


def test_without_models_reacts_only_to_measured_safety() -> None:
    mc = Metacontroller(kb(), models=None)
    # a cluttered environment alone does nothing without models
    assert drive(mc, lambda t: metrics(od=0.9), "fast", 4.0)[0] == []
    mc = Metacontroller(kb(), models=None)
    switches, _ = drive(mc, lambda t: metrics(safety=0.5, od=0.1), "fast", 1.0)
    # fast failed here (error log); by static estimates mid and safe meet 0.6, mid has the higher utility
    assert switches == [(1.0, "mid")]
    record = mc.adaptations[0]
    assert record.reason == "measured safety 0.500 < 0.6"
    assert record.source == "estimates" and record.environment == {}
    assert record.predicted_to == {"safety": 0.75, "performance": 0.6}


def test_without_models_walks_down_the_designs_that_failed() -> None:
    mc = Metacontroller(kb(), models=None)
    switches, _ = drive(mc, lambda t: metrics(safety=0.5), "fast", 3.0)
    # fast fails at 1 s, mid (fresh window after the swap) fails at 2 s, safe is left
    assert switches == [(1.0, "mid"), (2.0, "safe")]
    # safe fails too at 3 s: every design is in the error log, the safest of all is safe itself
    assert mc.grounding is not None and mc.grounding.status is GroundingStatus.IN_ERROR


def test_error_memory_lets_a_failed_design_back_in() -> None:
    mc = Metacontroller(kb(), settings=MetacontrollerSettings(error_memory_s=1.5))
    switches, _ = drive(mc, lambda t: metrics(safety=0.5), "fast", 3.0)
    # at 3 s fast (logged at 1 s) has been forgotten, mid (2 s) is still logged: fast again
    assert switches == [(1.0, "mid"), (2.0, "safe"), (3.0, "fast")]


def test_measured_violation_excludes_the_running_design_even_if_predicted_fine() -> None:
    mc = Metacontroller(kb(), models=line_models())
    switches, _ = drive(mc, lambda t: metrics(safety=0.4, od=0.1), "fast", 1.0)
    assert switches == [(1.0, "mid")]
    assert mc.adaptations[0].reason == "measured safety 0.400 < 0.6"


def test_performance_nfr_restricts_the_candidates() -> None:
    knowledge = kb(nfrs=(NFR("safety", 0.6), NFR("performance", 0.5)))
    assert drive(Metacontroller(knowledge, models=line_models()), lambda t: metrics(od=0.45), "fast", 1.0)[0] == []
    mc = Metacontroller(knowledge, models=line_models(), settings=SAFEST)
    # od 0.45: fast 0.1, mid 0.55, safe 0.775 -> only safe meets safety, but safe's performance 0.3 < 0.5
    switches, _ = drive(mc, lambda t: metrics(od=0.45), "fast", 1.0)
    assert switches == [(1.0, "safe")]
    assert mc.adaptations[0].rule == "safest"
    mc = Metacontroller(knowledge, models=None)
    switches, _ = drive(mc, lambda t: metrics(performance=0.2), "fast", 1.0)
    assert switches == [(1.0, "mid")]
    assert mc.adaptations[0].reason == "measured performance 0.200 < 0.5"


def test_reasons_at_the_reasoning_period_not_every_cycle() -> None:
    models = line_models()
    mc = Metacontroller(kb(), models=models)
    drive(mc, lambda t: metrics(), "fast", 3.0)
    assert [m.calls for m in models.values()] == [3, 3, 3]  # at 1, 2 and 3 s out of 61 cycles
    models = line_models()
    mc = Metacontroller(kb(), models=models, settings=MetacontrollerSettings(reasoning_period_s=0.5))
    drive(mc, lambda t: metrics(), "fast", 3.0)
    assert [m.calls for m in models.values()] == [6, 6, 6]


def test_reasoning_period_holds_with_accumulated_float_time() -> None:
    models = line_models()
    mc = Metacontroller(kb(), models=models)
    t = 0.0
    for _ in range(200):  # 0 .. 9.95 s by repeated addition, as a simulator clock does
        mc.on_cycle(t, metrics(), "fast")
        t += DT
    assert models["fast"].calls == 9


def test_monitor_samples_at_10_hz_and_smooths_over_the_window() -> None:
    mc = Metacontroller(kb())

    def columns(t: float) -> dict[str, float]:
        k = round(t / DT)
        # odd cycles (not sampled at 10 Hz) report 0; sampled ones 1.0 except 0.0 at 0.8 s
        return metrics(safety=0.0 if k % 2 or k == 16 else 1.0)

    switches, _ = drive(mc, columns, "fast", 1.0)
    # window of 0.6 .. 1.0 s = [1, 1, 0, 1, 1] -> 0.8 >= 0.6: the spike is smoothed away
    assert switches == []
    assert mc.grounding is not None and mc.grounding.measured["safety"] == pytest.approx(0.8)
    mc = Metacontroller(kb(), settings=MetacontrollerSettings(smoothing_samples=3))
    switches, _ = drive(mc, columns, "fast", 1.0)
    # window of 0.8 .. 1.0 s = [0, 1, 1] -> 0.667, still fine
    assert mc.grounding is not None and mc.grounding.measured["safety"] == pytest.approx(2 / 3)
    mc = Metacontroller(kb(), settings=MetacontrollerSettings(smoothing_samples=1))
    switches, _ = drive(mc, lambda t: metrics(safety=0.0 if round(t / DT) == 20 else 1.0), "fast", 1.0)
    assert switches == [(1.0, "mid")]


def test_missing_and_nan_metrics_are_not_judged() -> None:
    mc = Metacontroller(kb(), models=line_models())
    switches, _ = drive(mc, lambda t: {"safety": math.nan}, "fast", 2.0)
    assert switches == []
    assert mc.grounding is not None and mc.grounding.measured == {}


def test_swap_clears_the_measured_window_of_the_new_design() -> None:
    mc = Metacontroller(kb())
    switches, _ = drive(mc, lambda t: metrics(safety=0.5 if t <= 1.0 else 0.9), "fast", 2.0)
    # mid's grounding starts at 1.05 s with its own samples only (0.9), so no second switch at 2 s
    assert switches == [(1.0, "mid")]
    assert mc.grounding is not None and mc.grounding.since_s == pytest.approx(1.05)
    assert mc.grounding.design.config == "mid"
    assert mc.grounding.measured["safety"] == pytest.approx(0.9)


def test_switch_request_carries_record_and_delay() -> None:
    mc = Metacontroller(kb(), settings=MetacontrollerSettings(reconfiguration_delay_s=2.5))
    request = None
    for k in range(21):
        request = mc.on_cycle(k * DT, metrics(safety=0.3), "fast") or request
    assert request is not None
    assert request.to_config == "mid" and request.delay_s == 2.5
    assert request.reason == "measured safety 0.300 < 0.6"
    record = mc.adaptations[0]
    assert request.details == record.to_dict()
    data = json.loads(json.dumps(record.to_dict()))
    assert data == {"t": 1.0, "reason": "measured safety 0.300 < 0.6", "from": "fast", "to": "mid",
                    "rule": "utility", "source": "estimates",
                    "predicted_from": {"safety": 0.7, "performance": 0.9},
                    "predicted_to": {"safety": 0.75, "performance": 0.6},
                    "measured": {"safety": pytest.approx(0.3), "performance": pytest.approx(0.8)},
                    "environment": {}}


def test_raising_model_falls_back_once_with_a_message() -> None:
    models: dict[str, object] = {**line_models(), "mid": RaisingModel()}
    mc = Metacontroller(kb(), models=models)  # type: ignore[arg-type]
    assert mc.uses_models
    with pytest.warns(RuntimeWarning, match=r"quality model of 'mid' failed .*coefficients corrupt.*static"):
        switches, _ = drive(mc, lambda t: metrics(od=0.3), "fast", 1.0)
    assert not mc.uses_models and mc.fallback_reason is not None and "mid" in mc.fallback_reason
    # from then on static estimates: od 0.3 with measured safety 1.0 is no error any more
    assert switches == []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert drive(mc, lambda t: metrics(safety=0.5), "fast", 2.0, t_start=1.05)[0] == [(2.0, "mid")]
    assert mc.adaptations[-1].source == "estimates"


def test_nan_prediction_falls_back() -> None:
    mc = Metacontroller(kb(), models={**line_models(), "safe": NanModel()})  # type: ignore[dict-item]
    with pytest.warns(RuntimeWarning, match="quality model of 'safe' returned nan"):
        drive(mc, lambda t: metrics(), "fast", 1.0)
    assert not mc.uses_models


def test_missing_models_fall_back_at_construction() -> None:
    models = line_models()
    del models["safe"]
    with pytest.warns(RuntimeWarning, match="no quality model for safe; running on static estimates"):
        mc = Metacontroller(kb(), models=models)
    assert not mc.uses_models and mc.fallback_reason == "no quality model for safe"
    with pytest.warns(RuntimeWarning, match="no quality models given"):
        Metacontroller(kb(), models={})


def test_model_without_features_falls_back() -> None:
    bad = LineModel(1.0)
    bad.features = ("narrowness_1m",)  # type: ignore[assignment]
    with pytest.warns(RuntimeWarning, match="quality model of 'mid' has no predict"):
        mc = Metacontroller(kb(), models={**line_models(), "mid": bad})
    assert not mc.uses_models


def test_no_models_by_design_is_silent() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mc = Metacontroller(kb(), models=None)
    assert not mc.uses_models and mc.fallback_reason is None


def test_unknown_configurations_are_rejected() -> None:
    with pytest.raises(AdaptError, match="configuration 'dwa_v9' is not a design of function 'navigate'"):
        Metacontroller(kb(), start_config="dwa_v9")
    mc = Metacontroller(kb())
    with pytest.raises(AdaptError, match=r"running configuration 'teb_x' is not a design .*known: fast, mid"):
        mc.on_cycle(0.0, metrics(), "teb_x")
    with pytest.raises(AdaptError, match="cannot reason before the first cycle"):
        Metacontroller(kb()).analyze_and_plan(0.0)


def test_settings_forbid_unknown_fields() -> None:
    with pytest.raises(ValidationError, match="reasoning_period"):
        MetacontrollerSettings(reasoning_period=2.0)  # type: ignore[call-arg]
    with pytest.raises(ValidationError, match="greater than 0"):
        MetacontrollerSettings(reasoning_period_s=0.0)


def reference_choice(estimates: Mapping[str, Mapping[str, float]], predicted: Mapping[str, float],
                     running: str, measured_safety: float, nfr: float, no_candidate: str) -> str | None:
    """Return the design the spec prescribes, written out plainly (the oracle of the fast loop)."""
    measured_error = measured_safety < nfr
    if not (measured_error or predicted[running] < nfr):
        return None
    candidates = [c for c in estimates if predicted[c] >= nfr and not (measured_error and c == running)]
    if candidates:
        best = max(estimates[c]["performance"] for c in candidates)
        return next(c for c in candidates if estimates[c]["performance"] == best)
    if no_candidate == "keep":
        return None
    pool = [c for c in estimates if not (measured_error and c == running)]
    top = max((predicted[c], estimates[c]["performance"]) for c in pool)
    return next(c for c in pool if (predicted[c], estimates[c]["performance"]) == top)


@settings(max_examples=60, deadline=None)
@given(slopes=st.lists(st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, 3.0]), min_size=4, max_size=4),
       perfs=st.lists(st.sampled_from([0.2, 0.4, 0.6, 0.8]), min_size=4, max_size=4),
       od=st.sampled_from([0.05, 0.2, 0.35, 0.5]), measured=st.sampled_from([0.3, 0.59, 0.6, 1.0]),
       running=st.integers(0, 3), no_candidate=st.sampled_from(["keep", "safest"]))
def test_plan_matches_the_plain_reference(slopes: list[float], perfs: list[float], od: float, measured: float,
                                          running: int, no_candidate: str) -> None:
    names = ["a", "b", "c", "d"]
    estimates = {n: {"safety": 0.7, "performance": p} for n, p in zip(names, perfs, strict=True)}
    models = {n: LineModel(s) for n, s in zip(names, slopes, strict=True)}
    mc = Metacontroller(KnowledgeBase.from_estimates(estimates), models=models,
                        settings=MetacontrollerSettings(no_candidate=no_candidate))
    for k in range(21):
        mc.on_cycle(k * DT, metrics(safety=measured, od=od), names[running])
    decision = mc.analyze_and_plan(1.0)
    # the oracle starts from the smoothed inputs so that it checks Analyze + Plan, not float rounding
    od_mean = decision.environment["od_front_1m"]
    predicted = {n: min(1.0, max(0.0, 1.0 - s * od_mean)) for n, s in zip(names, slopes, strict=True)}
    expected = reference_choice(estimates, predicted, names[running], decision.measured["safety"], 0.6,
                                no_candidate)
    assert decision.chosen == expected


def test_partial_models_keep_the_static_estimate_of_the_designs_without_one() -> None:
    models = line_models()
    del models["mid"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback warning: partial models are allowed
        mc = Metacontroller(kb(), models=models, allow_partial_models=True)
    assert mc.uses_models and mc.designs_without_model == ("mid",)
    assert mc.summary_info() == {"models_used": True, "models_fallback": None, "designs_without_model": ["mid"]}
    mc.on_cycle(0.0, metrics(od=0.3), "fast")
    decision = mc.analyze_and_plan(0.0)
    assert decision.source == "models"
    static_mid = kb().design("mid").estimates["safety"]
    assert decision.expected_running["safety"] == pytest.approx(0.4)  # fast's model at od 0.3
    assert mc._predict({"narrowness_1m": 1.5, "od_front_1m": 0.3})[1] == static_mid


def test_without_partial_models_a_missing_model_falls_back_for_every_design() -> None:
    models = line_models()
    del models["mid"]
    with pytest.warns(RuntimeWarning, match="no quality model for mid"):
        mc = Metacontroller(kb(), models=models)
    assert mc.summary_info()["designs_without_model"] == ["fast", "mid", "safe"]


def test_relaunch_executor_holds_the_loop_for_the_relaunch_time() -> None:
    settings = MetacontrollerSettings(executor="relaunch", relaunch_s=2.0, reasoning_period_s=0.6)
    mc = Metacontroller(kb(), settings=settings)
    requests = []
    config = "fast"
    for k in range(round(6.0 / DT) + 1):
        t = k * DT
        request = mc.on_cycle(t, metrics(safety=0.5), config)
        if request is not None:
            requests.append((round(t, 6), request))
            config = request.to_config
    # fast fails at 0.6 s; the relaunch runs to 2.6 s, mid's grounding starts then and is judged one period
    # later (3.2 s); safe is then the only design left, and after its relaunch (to 5.2 s) fails at 5.8 s
    assert [(t, r.to_config) for t, r in requests] == [(0.6, "mid"), (3.2, "safe")]
    assert all(r.executor == "relaunch" and r.delay_s == 2.0 for _, r in requests)
    assert mc.grounding is not None and mc.grounding.design.config == "safe"
    assert mc.grounding.since_s == pytest.approx(5.2)
    assert mc.grounding.status is GroundingStatus.IN_ERROR


def test_a_hot_swap_without_a_hold_keeps_reasoning_at_its_period() -> None:
    switches, _ = drive(Metacontroller(kb(), settings=MetacontrollerSettings(reasoning_period_s=0.6)),
                        lambda t: metrics(safety=0.5), "fast", 2.0)
    assert switches == [(0.6, "mid"), (1.2, "safe")]


def test_executor_and_relaunch_time_are_checked() -> None:
    with pytest.raises(ValidationError, match="unknown executor 'warp'"):
        MetacontrollerSettings(executor="warp")
    with pytest.raises(ValidationError, match="greater than or equal to 0"):
        MetacontrollerSettings(relaunch_s=-1.0)
    with pytest.raises(ValidationError, match="unknown no_candidate rule"):
        MetacontrollerSettings(no_candidate="first")
    assert MetacontrollerSettings(executor="relaunch", relaunch_s=3.0).execution_s == 3.0
    assert MetacontrollerSettings(reconfiguration_delay_s=1.5).execution_s == 1.5
