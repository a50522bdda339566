"""The MAPE-K metacontroller after MROS: monitor, analyze, plan and execute configuration switches.

Semantics, cycle by cycle (``on_cycle`` is called every 50 ms control cycle):

- **Grounding.** The running design is the one whose configuration the mission reports as current. When
  that configuration changes (a switch was applied), a new grounding starts and the smoothing windows of
  the quality attributes are cleared, so the new design is judged only on what it did itself; the
  environment windows (narrowness, obstacle density) are kept, they do not depend on the design.
- **Monitor** every ``monitor_period_s`` (0.1 s = 10 Hz, first sample at the first cycle): the observer
  column of every quality attribute and every quality-model feature is pushed into a moving average of
  the last ``smoothing_samples`` samples (non-finite samples are skipped).
- **Analyze** every ``reasoning_period_s`` (1 s; the paper's protocol ran 0.6 s), first one period after the
  first cycle. The objective is in error when a smoothed measured QA value is below its NFR, or (with models)
  when the predicted safety of the running design in the current (smoothed) environment is below a safety
  NFR. A QA with no finite sample yet is not judged. A measured violation puts the running design in the
  error log (MROS' ``fd_error_log``): it is excluded from the Plan for ``error_memory_s`` (default: the rest
  of the mission), because its static estimates evidently do not hold here.
- **Plan** only when the objective is in error. Expected QA values of a design: the model prediction for
  safety (with models and a known environment), the static campaign estimate otherwise. Among the designs
  not in the error log whose expected values meet every NFR, pick the highest utility (static estimate of
  ``knowledge.utility``, i.e. performance); ties go to the first in knowledge-base order. If none meets
  them, MROS finds no function design and adapts nothing: the running design keeps running in error
  (``no_candidate="keep"``, the default). ``no_candidate="safest"`` (ctxnav's own rule, off by default)
  instead picks the safest (highest expected safety, then utility, then order) among the designs not in the
  error log, or among all designs when every one is logged.
- **Execute** only when the chosen design differs from the running one: log an ``ExecutedAdaptation`` and
  return a ``SwitchRequest`` for the configured executor: ``hot`` (``delay_s = reconfiguration_delay_s``)
  or ``relaunch`` (move_base restarted, ``delay_s = relaunch_s``). MROS executes synchronously: while an
  execution that holds the robot lasts, the loop neither monitors nor reasons; when it is over the new
  design's grounding starts and the next Analyze is one reasoning period later. A design that is in error
  but is still the best choice keeps running (status ``in_error``, no request).

Missing models (a design without one, unless ``allow_partial_models``) or a model that raises or returns
a non-number switch the metacontroller to static estimates for the rest of the mission, with one
``RuntimeWarning`` and ``fallback_reason`` set. ``SafetyPredictor`` is what the loop needs of a model;
``ctxnav.models.QualityModel`` (the trained models) satisfies it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from pydantic import BaseModel, ConfigDict, Field, field_validator

from ctxnav.adapt.errors import AdaptError
from ctxnav.adapt.knowledge import SAFETY, FunctionGrounding, GroundingStatus, KnowledgeBase
from ctxnav.adapt.monitor import Monitor, PeriodicTimer
from ctxnav.nav.mission import EXECUTORS, HOT, RELAUNCH, SwitchRequest

MEASURED = "measured"
PREDICTED = "predicted"
SOURCE_MODELS = "models"
SOURCE_ESTIMATES = "estimates"
RULE_UTILITY = "utility"
RULE_SAFEST = "safest"
NO_CANDIDATE_KEEP = "keep"  # MROS: no function design meets the NFRs, so nothing is adapted
NO_CANDIDATE_SAFEST = "safest"  # ctxnav's own rule: switch to the safest design left
# what the paper's MROS set-up ran: a 0.6 s reasoning period; each switch killed move_base, slept 2 s and
# started it again (the launch took up to 6 s more), so 2 s is the part every relaunch took
PAPER_REASONING_PERIOD_S = 0.6
DEFAULT_RELAUNCH_S = 2.0


class SafetyPredictor(Protocol):
    """What the loop needs of a per-configuration safety model (``ctxnav.models.QualityModel`` is one)."""

    features: tuple[str, str]  # observer columns of the inputs, e.g. ("narrowness_1m", "od_front_1m")

    def predict(self, narrowness: float, od: float) -> float:
        """Return the predicted safety in [0, 1]."""
        ...


class MetacontrollerSettings(BaseModel):
    """Timing and smoothing of the MAPE-K loop."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    reasoning_period_s: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    monitor_period_s: float = Field(default=0.1, gt=0, allow_inf_nan=False)
    smoothing_samples: int = Field(default=5, ge=1)
    reconfiguration_delay_s: float = Field(default=0.0, ge=0, allow_inf_nan=False)  # hot: robot held this long
    error_memory_s: float | None = Field(default=None, ge=0, allow_inf_nan=False)  # None: rest of mission
    executor: str = HOT  # HOT swaps the planner in place; RELAUNCH restarts move_base as the paper's MROS did
    relaunch_s: float = Field(default=DEFAULT_RELAUNCH_S, ge=0, allow_inf_nan=False)  # robot held per relaunch
    no_candidate: str = NO_CANDIDATE_KEEP  # what the Plan does when no design left meets the NFRs

    @field_validator("executor")
    @classmethod
    def _known_executor(cls, value: str) -> str:
        """Refuse an executor other than hot or relaunch."""
        if value not in EXECUTORS:
            raise ValueError(f"unknown executor '{value}' (valid: {', '.join(EXECUTORS)})")
        return value

    @field_validator("no_candidate")
    @classmethod
    def _known_rule(cls, value: str) -> str:
        """Refuse a no-candidate rule other than keep or safest."""
        if value not in (NO_CANDIDATE_KEEP, NO_CANDIDATE_SAFEST):
            raise ValueError(f"unknown no_candidate rule '{value}' (valid: {NO_CANDIDATE_KEEP}, {NO_CANDIDATE_SAFEST})")
        return value

    @property
    def execution_s(self) -> float:
        """Return how long one switch holds the robot with this executor."""
        return self.relaunch_s if self.executor == RELAUNCH else self.reconfiguration_delay_s


@dataclass(frozen=True, slots=True)
class Violation:
    """One NFR found violated by the Analyze phase."""

    source: str  # MEASURED or PREDICTED
    qa: str
    value: float
    min_value: float

    def __str__(self) -> str:
        """Return e.g. ``measured safety 0.512 < 0.6``."""
        return f"{self.source} {self.qa} {self.value:.3f} < {self.min_value:g}"


@dataclass(frozen=True, slots=True)
class Decision:
    """The outcome of one Analyze + Plan cycle (no side effect has happened yet)."""

    running: str
    violations: tuple[Violation, ...]
    measured: Mapping[str, float]  # smoothed measured QA values of the running design (finite ones)
    environment: Mapping[str, float]  # smoothed model inputs; empty without models
    source: str  # SOURCE_MODELS when safety came from the models, else SOURCE_ESTIMATES
    chosen: str | None  # None when the objective is not in error (no Plan) or no design was found
    rule: str | None  # RULE_UTILITY or RULE_SAFEST when a Plan chose a design
    expected_running: Mapping[str, float]
    expected_chosen: Mapping[str, float]

    @property
    def in_error(self) -> bool:
        """Return whether the objective is in error."""
        return bool(self.violations)

    @property
    def measured_error(self) -> bool:
        """Return whether a measured value violates an NFR."""
        return any(v.source == MEASURED for v in self.violations)


@dataclass(frozen=True, slots=True)
class ExecutedAdaptation:
    """One executed adaptation: when, why, from which configuration to which, and the values behind it."""

    t: float
    reason: str
    from_config: str
    to_config: str
    rule: str
    source: str
    predicted_from: Mapping[str, float]  # expected QA values of the design left
    predicted_to: Mapping[str, float]  # expected QA values of the design chosen
    measured: Mapping[str, float]
    environment: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """Return the record as JSON-ready plain data (for summary.json)."""
        return {"t": self.t, "reason": self.reason, "from": self.from_config, "to": self.to_config,
                "rule": self.rule, "source": self.source, "predicted_from": dict(self.predicted_from),
                "predicted_to": dict(self.predicted_to), "measured": dict(self.measured),
                "environment": dict(self.environment)}


class Metacontroller:
    """MAPE-K loop over a knowledge base, optionally with per-design quality models (implements Supervisor)."""

    def __init__(self, knowledge: KnowledgeBase, *, models: Mapping[str, SafetyPredictor] | None = None,
                 settings: MetacontrollerSettings | None = None, start_config: str | None = None,
                 allow_partial_models: bool = False) -> None:
        """Prepare the design table and the monitors.

        Args:
            knowledge: designs, estimates and NFRs.
            models: configuration -> safety model; None runs on static estimates (plain MROS). A mapping
                that lacks a design's model, or holds a broken one, falls back to static estimates with
                one warning.
            settings: timing and smoothing; defaults as in the paper's MROS set-up.
            start_config: if given, checked to be a design of the knowledge base.
            allow_partial_models: designs without a model use their static safety estimate while the others
                use their models (``designs_without_model`` names them); without it a missing model falls back.

        Raises:
            AdaptError: ``start_config`` is not a design.
        """
        self.knowledge = knowledge
        self.settings = settings or MetacontrollerSettings()
        if start_config is not None:
            knowledge.design(start_config)
        designs = knowledge.function.designs
        self._designs = designs
        self._index = {fd.config: i for i, fd in enumerate(designs)}
        self._nfrs = knowledge.objective.nfrs
        # several safety NFRs amount to the strictest one
        self._safety_min = max((n.min_value for n in self._nfrs if n.qa == SAFETY), default=-math.inf)
        self._utility = tuple(fd.estimates[knowledge.utility] for fd in designs)
        self._static_safety = tuple(fd.estimates[SAFETY] for fd in designs)
        self._static_ok = tuple(all(fd.estimates[n.qa] >= n.min_value for n in self._nfrs) for fd in designs)
        self._other_ok = tuple(all(fd.estimates[n.qa] >= n.min_value for n in self._nfrs if n.qa != SAFETY)
                               for fd in designs)
        self._qa_columns = tuple((qa.name, qa.column) for qa in knowledge.quality_attributes)
        self.fallback_reason: str | None = None
        self.designs_without_model: tuple[str, ...] = ()
        self._allow_partial = allow_partial_models
        self._use_models = models is not None
        self._predictors: tuple[tuple[Any, str, str] | None, ...] = ()
        if models is not None:
            self._predictors = self._bind_models(models)
        env_columns = tuple(dict.fromkeys(c for p in self._predictors if p is not None for c in p[1:]))
        self._env_columns = env_columns
        self._monitor = Monitor([c for _, c in self._qa_columns] + list(env_columns),
                                period_s=self.settings.monitor_period_s, window=self.settings.smoothing_samples)
        self._reasoning = PeriodicTimer(self.settings.reasoning_period_s,
                                        first_delay_s=self.settings.reasoning_period_s)
        self._grounding: FunctionGrounding | None = None
        self._running = -1
        self._error_log: dict[int, float] = {}  # design index -> time of its last measured violation
        self._adaptations: list[ExecutedAdaptation] = []
        self._busy_until = -math.inf  # an execution holding the robot lasts until then

    def summary_info(self) -> dict[str, Any]:
        """Return what the run's summary records about the models (used, fallback, designs without one)."""
        without = self.designs_without_model if self._use_models else tuple(fd.config for fd in self._designs)
        return {"models_used": self._use_models, "models_fallback": self.fallback_reason,
                "designs_without_model": list(without)}

    @property
    def uses_models(self) -> bool:
        """Return whether Analyze and Plan currently use the quality models."""
        return self._use_models

    @property
    def grounding(self) -> FunctionGrounding | None:
        """Return the running design's grounding (None before the first cycle)."""
        return self._grounding

    @property
    def adaptations(self) -> tuple[ExecutedAdaptation, ...]:
        """Return every adaptation executed so far, oldest first."""
        return tuple(self._adaptations)

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Run the loop for one control cycle: monitor at its rate, reason at the reasoning period.

        Args:
            t: mission time, s.
            metrics: the observer columns of this cycle.
            current_config: the configuration running now.

        Returns:
            A switch request when an adaptation is executed, else None.

        Raises:
            AdaptError: ``current_config`` is not a design of the knowledge base.
        """
        if t < self._busy_until - 1e-9:
            return None  # the executor is still running: MROS reasons again when it returns
        if self._busy_until > -math.inf:
            self._busy_until = -math.inf
            self._reasoning = PeriodicTimer(self.settings.reasoning_period_s,
                                            first_delay_s=self.settings.reasoning_period_s)
        if self._grounding is None or current_config != self._grounding.design.config:
            self._ground(t, current_config)
        self._monitor.sample(t, metrics)
        if not self._reasoning.due(t):
            return None
        return self.reason(t)

    def reason(self, t: float) -> SwitchRequest | None:
        """Analyze and plan now and execute the result (update grounding, error log, adaptation log).

        Returns:
            A switch request when the chosen design differs from the running one, else None.

        Raises:
            AdaptError: called before the first cycle.
        """
        decision = self.analyze_and_plan(t)
        grounding = self._require_grounding()
        grounding.measured = dict(decision.measured)
        grounding.status = GroundingStatus.IN_ERROR if decision.in_error else GroundingStatus.OK
        if decision.measured_error:
            self._error_log[self._running] = t
        if decision.chosen is None or decision.chosen == decision.running:
            return None
        record = ExecutedAdaptation(t=t, reason="; ".join(str(v) for v in decision.violations),
                            from_config=decision.running, to_config=decision.chosen, rule=decision.rule or "",
                            source=decision.source, predicted_from=decision.expected_running,
                            predicted_to=decision.expected_chosen, measured=decision.measured,
                            environment=decision.environment)
        return self._execute(record)

    def _execute(self, record: ExecutedAdaptation) -> SwitchRequest:
        """Log an adaptation and return its switch request; an execution holding the robot blocks the loop."""
        self._adaptations.append(record)
        hold = self.settings.execution_s
        if hold > 0.0:
            self._busy_until = record.t + hold
        return SwitchRequest(to_config=record.to_config, reason=record.reason, details=record.to_dict(),
                             delay_s=hold, executor=self.settings.executor)

    def analyze_and_plan(self, t: float) -> Decision:
        """Diagnose the objective on the smoothed observations and, if it is in error, choose a design.

        Side-effect free apart from a fallback to static estimates when a model fails.

        Args:
            t: mission time, s (for the error-log memory).

        Returns:
            The decision; ``chosen`` is None when the objective is not in error.

        Raises:
            AdaptError: called before the first cycle.
        """
        self._require_grounding()
        running = self._running
        monitor = self._monitor
        measured = {}
        for name, column in self._qa_columns:
            value = monitor.smoothed(column)
            if value == value:  # NaN: no finite sample yet
                measured[name] = value
        environment: dict[str, float] = {}
        safety = self._static_safety
        source = SOURCE_ESTIMATES
        if self._use_models:
            environment = {c: monitor.smoothed(c) for c in self._env_columns}
            if all(v == v for v in environment.values()):
                predicted = self._predict(environment)
                if predicted is not None:
                    safety, source = predicted, SOURCE_MODELS
        violations = [Violation(MEASURED, n.qa, measured[n.qa], n.min_value)
                      for n in self._nfrs if n.qa in measured and measured[n.qa] < n.min_value]
        if source == SOURCE_MODELS and safety[running] < self._safety_min:
            violations.append(Violation(PREDICTED, SAFETY, safety[running], self._safety_min))
        chosen_config: str | None = None
        rule: str | None = None
        expected_chosen: Mapping[str, float] = {}
        if violations:
            excluded = self._excluded(t)
            if any(v.source == MEASURED for v in violations):
                excluded.add(running)
            if source == SOURCE_MODELS:
                smin, other_ok = self._safety_min, self._other_ok
                ok = [other_ok[i] and safety[i] >= smin for i in range(len(safety))]
            else:
                ok = self._static_ok
            picked = self._plan(safety, ok, excluded)
            if picked is not None:
                chosen, rule = picked
                chosen_config = self._designs[chosen].config
                expected_chosen = self._expected(chosen, safety)
        return Decision(running=self._designs[running].config, violations=tuple(violations), measured=measured,
                        environment=environment, source=source, chosen=chosen_config, rule=rule,
                        expected_running=self._expected(running, safety), expected_chosen=expected_chosen)

    def _plan(self, safety: tuple[float, ...] | list[float], ok: tuple[bool, ...] | list[bool],
              excluded: set[int]) -> tuple[int, str] | None:
        """Return the index of the chosen design and the rule that chose it, or None (MROS: no design found)."""
        utility = self._utility
        best = -1
        for i, fine in enumerate(ok):
            if fine and i not in excluded and (best < 0 or utility[i] > utility[best]):
                best = i
        if best >= 0:
            return best, RULE_UTILITY
        if self.settings.no_candidate == NO_CANDIDATE_KEEP:
            return None
        pool = [i for i in range(len(ok)) if i not in excluded] or range(len(ok))
        # max keeps the first of equal keys, so ties go to knowledge-base order
        return max(pool, key=lambda i: (safety[i], utility[i])), RULE_SAFEST

    def _expected(self, index: int, safety: tuple[float, ...] | list[float]) -> dict[str, float]:
        """Return the expected QA values of a design: static estimates with the (predicted) safety."""
        values = dict(self._designs[index].estimates)
        values[SAFETY] = safety[index]
        return values

    def _excluded(self, t: float) -> set[int]:
        """Return the designs still in the error log at time ``t``."""
        memory = self.settings.error_memory_s
        if memory is None:
            return set(self._error_log)
        return {i for i, logged in self._error_log.items() if t - logged <= memory}

    def _predict(self, environment: Mapping[str, float]) -> list[float] | None:
        """Return every design's predicted safety clipped to [0, 1], or None after falling back."""
        out = []
        for k, predictor in enumerate(self._predictors):
            if predictor is None:  # allowed partial models: this design keeps its static estimate
                out.append(self._static_safety[k])
                continue
            predict, n_col, od_col = predictor
            try:
                value = float(predict(environment[n_col], environment[od_col]))
            except Exception as err:  # any failure of a user model must not stop the mission
                self._fall_back(f"quality model of '{self._designs[k].config}' failed ({err!r})")
                return None
            if not math.isfinite(value):
                self._fall_back(f"quality model of '{self._designs[k].config}' returned {value}")
                return None
            out.append(min(1.0, max(0.0, value)))
        return out

    def _bind_models(self, models: Mapping[str, SafetyPredictor]) -> tuple[tuple[Any, str, str] | None, ...]:
        """Return (predict, narrowness column, OD column) per design (None: no model), or () after falling back."""
        if not models:
            self._fall_back("no quality models given")
            return ()
        missing = [fd.config for fd in self._designs if models.get(fd.config) is None]
        if missing and not self._allow_partial:
            self._fall_back(f"no quality model for {', '.join(missing)}")
            return ()
        self.designs_without_model = tuple(missing)
        if len(missing) == len(self._designs):
            self._fall_back("no design has a quality model")
            return ()
        bound: list[tuple[Any, str, str] | None] = []
        for fd in self._designs:
            model = models.get(fd.config)
            if model is None:
                bound.append(None)
                continue
            features = getattr(model, "features", None)
            predict = getattr(model, "predict", None)
            if (not callable(predict) or not isinstance(features, tuple | list) or len(features) != 2
                    or not all(isinstance(f, str) for f in features)):
                self._fall_back(f"quality model of '{fd.config}' has no predict() or no two feature columns")
                return ()
            bound.append((predict, features[0], features[1]))
        return tuple(bound)

    def _fall_back(self, reason: str) -> None:
        """Switch to static estimates for good and say so once."""
        if self.fallback_reason is not None:
            return
        self.fallback_reason = reason
        self._use_models = False
        warnings.warn(f"metacontroller: {reason}; running on static estimates", RuntimeWarning, stacklevel=3)

    def _require_grounding(self) -> FunctionGrounding:
        """Return the grounding, or raise when no cycle has run yet."""
        if self._grounding is None:
            raise AdaptError("metacontroller: cannot reason before the first cycle (no running design)")
        return self._grounding

    def _ground(self, t: float, config: str) -> None:
        """Start a new grounding for ``config`` and forget the QA samples of the previous design."""
        index = self._index.get(config)
        if index is None:
            raise AdaptError(f"running configuration '{config}' is not a design of function "
                             f"'{self.knowledge.function.name}' (known: {', '.join(self.knowledge.configs)})")
        self._running = index
        self._grounding = FunctionGrounding(design=self._designs[index], since_s=t)
        self._monitor.clear([c for _, c in self._qa_columns])
