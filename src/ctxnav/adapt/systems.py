"""The compared systems: ``fixed:<config>``, ``mros`` (no models) and ``mros_qm`` (with models)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ctxnav.adapt.errors import AdaptError
from ctxnav.adapt.knowledge import KnowledgeBase
from ctxnav.adapt.mapek import Metacontroller, MetacontrollerSettings, SafetyPredictor
from ctxnav.nav.mission import Supervisor

FIXED_PREFIX = "fixed:"
MROS = "mros"
MROS_QM = "mros_qm"
DEFAULT_START_CONFIG = "dwa_v1_a0_b0"  # the fastest configuration, as in the paper
VALID_FORMS = f"{FIXED_PREFIX}<config>, {MROS}, {MROS_QM}"
# the paper's names: S0 = the safest fixed configuration, S1 = the fastest
_LABELS = {f"{FIXED_PREFIX}dwa_v2_a1_b0": "S0", f"{FIXED_PREFIX}dwa_v1_a0_b0": "S1", MROS: "MROS",
           MROS_QM: "MROS_qm"}


@dataclass(frozen=True, slots=True)
class SystemSpec:
    """A parsed system string: its kind (``fixed``, ``mros`` or ``mros_qm``) and, if fixed, the config."""

    kind: str
    config: str | None = None


def parse_system(system: str) -> SystemSpec:
    """Parse a system string.

    Args:
        system: ``fixed:<config>``, ``mros`` or ``mros_qm``.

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
    if system in (MROS, MROS_QM):
        return SystemSpec(system)
    raise AdaptError(f"unknown system '{system}' (valid: {VALID_FORMS})")


def system_label(system: str) -> str:
    """Return the paper's name of a system (S0, S1, MROS, MROS_qm), or the string itself for others."""
    return _LABELS.get(system, system)


def start_config(system: str) -> str:
    """Return the configuration a system starts with: its own if fixed, else dwa_v1_a0_b0.

    Raises:
        AdaptError: unknown system string.
    """
    spec = parse_system(system)
    return spec.config if spec.config is not None else DEFAULT_START_CONFIG


def make_supervisor(system: str, *, knowledge: KnowledgeBase, models: Mapping[str, SafetyPredictor] | None = None,
                    start_config: str = DEFAULT_START_CONFIG, settings: MetacontrollerSettings | None = None,
                    allow_partial_models: bool = False) -> Supervisor | None:
    """Build the supervisor of a system.

    Args:
        system: ``fixed:<config>``, ``mros`` or ``mros_qm``.
        knowledge: the knowledge base (designs, estimates, NFRs).
        models: configuration -> quality model; used by ``mros_qm`` only. None with ``mros_qm`` runs on
            static estimates with a warning.
        start_config: the configuration the mission starts with; must be a design for mros/mros_qm.
        settings: loop timing and smoothing.
        allow_partial_models: ``mros_qm`` designs without a model run on their static estimate (see
            ``Metacontroller``).

    Returns:
        None for a fixed system (nothing supervises it), else a ``Metacontroller``.

    Raises:
        AdaptError: unknown system string, or a start configuration that is not a design.
    """
    spec = parse_system(system)
    if spec.kind == "fixed":
        return None
    if spec.kind == MROS:
        return Metacontroller(knowledge, models=None, settings=settings, start_config=start_config)
    # an empty mapping (not None) makes the metacontroller warn that the models are missing
    return Metacontroller(knowledge, models=models if models is not None else {}, settings=settings,
                          start_config=start_config, allow_partial_models=allow_partial_models)
