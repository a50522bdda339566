"""The compared systems: ``fixed:<config>``, ``mros`` (no models), ``mros_qm`` (with models) and two baselines.

- ``random``: at every reasoning step a design drawn uniformly from every design of the knowledge base
  (the running one included, so a draw may keep it), with the same executor and timing as MROS; seeded,
  so the same seed draws the same designs.
- ``oracle``: one fixed design chosen in hindsight. On a given mission and obstacle layout every design of
  the knowledge base is run as a fixed configuration; the oracle is the design whose run reached the goal
  without a contact and whose time-averaged measured value of every QA meets its NFR, with the highest
  average measured safety (ties: the higher utility estimate, then knowledge-base order). When no run
  qualifies it is the safest run that reached the goal, and failing that the safest run. Its result is
  that fixed run. It bounds what any single configuration could have done on that layout, not what
  switching could do (``docs/protocol.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ctxnav.adapt.errors import AdaptError
from ctxnav.adapt.knowledge import SAFETY, KnowledgeBase
from ctxnav.adapt.mapek import ExecutedAdaptation, Metacontroller, MetacontrollerSettings, SafetyPredictor
from ctxnav.nav.mission import Supervisor, SwitchRequest

FIXED_PREFIX = "fixed:"
MROS = "mros"
MROS_QM = "mros_qm"
RANDOM = "random"
ORACLE = "oracle"
DEFAULT_START_CONFIG = "dwa_v1_a0_b0"  # the fastest configuration, as in the paper
VALID_FORMS = f"{FIXED_PREFIX}<config>, {MROS}, {MROS_QM}, {RANDOM}, {ORACLE}"
# the paper's names: S0 = the safest fixed configuration, S1 = the fastest
_LABELS = {f"{FIXED_PREFIX}dwa_v2_a1_b0": "S0", f"{FIXED_PREFIX}dwa_v1_a0_b0": "S1", MROS: "MROS",
           MROS_QM: "MROS_qm", RANDOM: "random", ORACLE: "oracle"}


@dataclass(frozen=True, slots=True)
class SystemSpec:
    """A parsed system string: its kind (fixed, mros, mros_qm, random, oracle) and, if fixed, the config."""

    kind: str
    config: str | None = None


def parse_system(system: str) -> SystemSpec:
    """Parse a system string.

    Args:
        system: ``fixed:<config>``, ``mros``, ``mros_qm``, ``random`` or ``oracle``.

    Returns:
        The parsed system.

    Raises:
        AdaptError: any other string, or a fixed system without a configuration.
    """
    if system.startswith(FIXED_PREFIX):
        config = system[len(FIXED_PREFIX):].strip()
        if not config:
            raise AdaptError(f"system '{system}': missing configuration after '{FIXED_PREFIX}' "
                             f"(valid: {VALID_FORMS})")
        return SystemSpec("fixed", config)
    if system in (MROS, MROS_QM, RANDOM, ORACLE):
        return SystemSpec(system)
    raise AdaptError(f"unknown system '{system}' (valid: {VALID_FORMS})")


def system_label(system: str) -> str:
    """Return the paper's name of a system (S0, S1, MROS, MROS_qm), or the string itself for others."""
    return _LABELS.get(system, system)


def start_config(system: str) -> str:
    """Return the configuration a system starts with: its own if fixed, else dwa_v1_a0_b0.

    The oracle's configuration is known only in hindsight (``oracle_choice``); this returns the default.

    Raises:
        AdaptError: unknown system string.
    """
    spec = parse_system(system)
    return spec.config if spec.config is not None else DEFAULT_START_CONFIG


def is_stochastic(system: str) -> bool:
    """Return whether a system's runs differ with their seed beyond the simulator's (only ``random``)."""
    return parse_system(system).kind == RANDOM


def make_supervisor(system: str, *, knowledge: KnowledgeBase, models: Mapping[str, SafetyPredictor] | None = None,
                    start_config: str = DEFAULT_START_CONFIG, settings: MetacontrollerSettings | None = None,
                    allow_partial_models: bool = False, seed: int | tuple[int, ...] = 0) -> Supervisor | None:
    """Build the supervisor of a system.

    Args:
        system: ``fixed:<config>``, ``mros``, ``mros_qm``, ``random`` or ``oracle``.
        knowledge: the knowledge base (designs, estimates, NFRs).
        models: configuration -> quality model; used by ``mros_qm`` only. None with ``mros_qm`` runs on
            static estimates with a warning.
        start_config: the configuration the mission starts with; must be a design for mros/mros_qm/random.
        settings: loop timing, smoothing and executor.
        allow_partial_models: ``mros_qm`` designs without a model run on their static estimate (see
            ``Metacontroller``).
        seed: seed of the ``random`` baseline's draws (an int or a tuple of ints).

    Returns:
        None for a fixed system or the oracle (nothing supervises them), else the supervisor.

    Raises:
        AdaptError: unknown system string, or a start configuration that is not a design.
    """
    spec = parse_system(system)
    if spec.kind in ("fixed", ORACLE):
        return None
    if spec.kind == MROS:
        return Metacontroller(knowledge, models=None, settings=settings, start_config=start_config)
    if spec.kind == RANDOM:
        return RandomDesigns(knowledge, seed=seed, settings=settings, start_config=start_config)
    # an empty mapping (not None) makes the metacontroller warn that the models are missing
    return Metacontroller(knowledge, models=models if models is not None else {}, settings=settings,
                          start_config=start_config, allow_partial_models=allow_partial_models)


class RandomDesigns(Metacontroller):
    """The ``random`` baseline: a uniformly drawn design at every reasoning step, executed as MROS would."""

    def __init__(self, knowledge: KnowledgeBase, *, seed: int | tuple[int, ...] = 0,
                 settings: MetacontrollerSettings | None = None, start_config: str | None = None) -> None:
        """Seed the draws; timing and executor are the metacontroller's."""
        super().__init__(knowledge, models=None, settings=settings, start_config=start_config)
        self._rng = np.random.default_rng(np.random.SeedSequence(seed))

    def reason(self, t: float) -> SwitchRequest | None:
        """Draw a design; return a switch request when it is not the running one."""
        grounding = self._require_grounding()
        designs = self.knowledge.function.designs
        chosen = designs[int(self._rng.integers(len(designs)))]
        if chosen.config == grounding.design.config:
            return None
        record = ExecutedAdaptation(t=t, reason="random draw", from_config=grounding.design.config,
                                    to_config=chosen.config, rule=RANDOM, source=RANDOM,
                                    predicted_from=dict(grounding.design.estimates),
                                    predicted_to=dict(chosen.estimates), measured={}, environment={})
        return self._execute(record)


@dataclass(frozen=True, slots=True)
class HindsightRun:
    """What one fixed run of a design on the oracle's layout measured."""

    reached: bool
    contacts: int
    measured: Mapping[str, float]  # QA name -> time-averaged measured value (NaN: no sample)


def oracle_choice(knowledge: KnowledgeBase, runs: Mapping[str, HindsightRun]) -> str:
    """Return the oracle's design: the safest measured run meeting every NFR (see the module docstring).

    Args:
        knowledge: the designs, their utility estimates and the NFRs.
        runs: configuration -> its fixed run on the layout; every design of ``knowledge`` must be there.

    Raises:
        AdaptError: a design of the knowledge base has no run.
    """
    designs = knowledge.function.designs
    missing = [fd.config for fd in designs if fd.config not in runs]
    if missing:
        raise AdaptError(f"oracle: no hindsight run of {', '.join(missing)} (every design must be run first)")
    nfrs = knowledge.objective.nfrs

    def safety(config: str) -> float:
        value = runs[config].measured.get(SAFETY, math.nan)
        return value if math.isfinite(value) else -math.inf

    def meets(config: str) -> bool:
        run = runs[config]
        return run.reached and run.contacts == 0 and all(
            math.isfinite(run.measured.get(n.qa, math.nan)) and run.measured[n.qa] >= n.min_value for n in nfrs)

    order = {fd.config: k for k, fd in enumerate(designs)}
    utility = {fd.config: fd.estimates[knowledge.utility] for fd in designs}
    for pool in ([fd.config for fd in designs if meets(fd.config)],
                 [fd.config for fd in designs if runs[fd.config].reached], [fd.config for fd in designs]):
        if pool:
            return max(pool, key=lambda c: (safety(c), utility[c], -order[c]))
    raise AdaptError("oracle: the knowledge base has no design")
