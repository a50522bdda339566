"""Knowledge base after TOMASys: the function, its designs with quality estimates, the objective.

A YAML description (``version: 1``) lets users add designs, quality attributes and NFRs::

    version: 1
    function: navigate                    # optional, default navigate
    estimates: models                     # optional; relative to this file; a MODELS_DIR or its estimates.json
    quality_attributes:                   # optional, default safety and performance
      - {name: safety}
      - {name: performance, metric: performance}
    utility: performance                  # the QA the Plan maximises
    nfrs:                                 # optional, default safety >= 0.6
      - {qa: safety, min: 0.6}
      - {qa: performance, min: 0.3}
    designs:                              # optional, default every configuration of the estimates file
      - {config: dwa_v1_a0_b0}            # estimates taken from the estimates file
      - {name: teb_slow, config: teb_v2_a1_b1, estimates: {safety: 0.8, performance: 0.5}}
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from ctxnav.adapt.errors import AdaptError
from ctxnav.validation import load_yaml_model

KB_VERSION = 1
SAFETY = "safety"
PERFORMANCE = "performance"
DEFAULT_SAFETY_MIN = 0.6


@dataclass(frozen=True, slots=True)
class QualityAttribute:
    """A quality attribute type (TOMASys QualityAttributeType) and the observer column that measures it."""

    name: str
    metric: str = ""  # observer column; empty means the column named like the attribute

    @property
    def column(self) -> str:
        """Return the observer column that measures this attribute."""
        return self.metric or self.name


DEFAULT_QUALITY_ATTRIBUTES = (QualityAttribute(SAFETY), QualityAttribute(PERFORMANCE))


@dataclass(frozen=True, slots=True)
class FunctionDesign:
    """One way to solve the function: a local-planner configuration with its static quality estimates."""

    name: str
    config: str
    estimates: Mapping[str, float]  # QA name -> campaign average (safety, normalised performance)

    def __post_init__(self) -> None:
        """Freeze the estimates mapping."""
        object.__setattr__(self, "estimates", MappingProxyType({k: float(v) for k, v in self.estimates.items()}))


@dataclass(frozen=True, slots=True)
class Function:
    """The function the robot performs (``navigate``) and the designs that solve it."""

    name: str = "navigate"
    designs: tuple[FunctionDesign, ...] = ()


@dataclass(frozen=True, slots=True)
class NFR:
    """A non-functional requirement: quality attribute ``qa`` must stay at or above ``min_value``."""

    qa: str = SAFETY
    min_value: float = DEFAULT_SAFETY_MIN

    def __str__(self) -> str:
        """Return the requirement as ``qa >= min``."""
        return f"{self.qa} >= {self.min_value:g}"


DEFAULT_NFRS = (NFR(SAFETY, DEFAULT_SAFETY_MIN),)


@dataclass(frozen=True, slots=True)
class Objective:
    """What the function must achieve: its name and the NFRs every grounding must meet."""

    function: str = "navigate"
    nfrs: tuple[NFR, ...] = DEFAULT_NFRS


class GroundingStatus(enum.Enum):
    """Status of the running design with respect to the objective."""

    UNKNOWN = "unknown"  # not reasoned about yet
    OK = "ok"
    IN_ERROR = "in_error"


@dataclass(slots=True)
class FunctionGrounding:
    """The running design, its measured (smoothed) QA values and status; the loop's mutable runtime state."""

    design: FunctionDesign
    since_s: float
    measured: dict[str, float] = field(default_factory=dict)
    status: GroundingStatus = GroundingStatus.UNKNOWN


@dataclass(frozen=True, slots=True)
class KnowledgeBase:
    """The metacontroller's knowledge: quality attributes, the function with its designs, the objective."""

    function: Function
    objective: Objective = Objective()
    quality_attributes: tuple[QualityAttribute, ...] = DEFAULT_QUALITY_ATTRIBUTES
    utility: str = PERFORMANCE  # QA maximised by the Plan among the designs that meet every NFR

    def __post_init__(self) -> None:
        """Check the pieces refer to each other consistently.

        Raises:
            AdaptError: naming the offending field.
        """
        qa_names = [qa.name for qa in self.quality_attributes]
        if len(set(qa_names)) != len(qa_names):
            raise AdaptError(f"quality_attributes: duplicate names in {qa_names}")
        if SAFETY not in qa_names:
            raise AdaptError(f"quality_attributes: '{SAFETY}' is required (the Plan falls back to the safest)")
        if self.utility not in qa_names:
            raise AdaptError(f"utility: '{self.utility}' is not a quality attribute (known: {qa_names})")
        if self.objective.function != self.function.name:
            raise AdaptError(f"objective.function: '{self.objective.function}' is not the function "
                             f"'{self.function.name}'")
        for k, nfr in enumerate(self.objective.nfrs):
            if nfr.qa not in qa_names:
                raise AdaptError(f"nfrs.{k}.qa: '{nfr.qa}' is not a quality attribute (known: {qa_names})")
            if not math.isfinite(nfr.min_value):
                raise AdaptError(f"nfrs.{k}.min: must be a finite number, got {nfr.min_value}")
        designs = self.function.designs
        if not designs:
            raise AdaptError(f"designs: function '{self.function.name}' has no design")
        required = {SAFETY, self.utility, *(n.qa for n in self.objective.nfrs)}
        seen_names: set[str] = set()
        seen_configs: set[str] = set()
        for k, fd in enumerate(designs):
            where = f"designs.{k}"
            if fd.name in seen_names:
                raise AdaptError(f"{where}.name: duplicate design name '{fd.name}'")
            if fd.config in seen_configs:
                raise AdaptError(f"{where}.config: configuration '{fd.config}' already has a design")
            seen_names.add(fd.name)
            seen_configs.add(fd.config)
            for qa, value in fd.estimates.items():
                if qa not in qa_names:
                    raise AdaptError(f"{where}.estimates.{qa}: not a quality attribute (known: {qa_names})")
                if not math.isfinite(value):
                    raise AdaptError(f"{where}.estimates.{qa}: must be a finite number, got {value}")
                if not 0.0 <= value <= 1.0:  # safety and normalised performance both live in [0, 1]
                    raise AdaptError(f"{where}.estimates.{qa}: must be in [0, 1], got {value} (design '{fd.name}')")
            missing = sorted(required - set(fd.estimates))
            if missing:
                raise AdaptError(f"{where}.estimates: missing {missing} (design '{fd.name}')")

    @property
    def configs(self) -> tuple[str, ...]:
        """Return the configurations of the designs, in knowledge-base order."""
        return tuple(fd.config for fd in self.function.designs)

    def design(self, config: str) -> FunctionDesign:
        """Return the design that runs ``config``.

        Raises:
            AdaptError: no design runs that configuration.
        """
        for fd in self.function.designs:
            if fd.config == config:
                return fd
        raise AdaptError(f"configuration '{config}' is not a design of function '{self.function.name}' "
                         f"(known: {', '.join(self.configs)})")

    def quality_attribute(self, name: str) -> QualityAttribute:
        """Return the quality attribute called ``name``.

        Raises:
            AdaptError: no such quality attribute.
        """
        for qa in self.quality_attributes:
            if qa.name == name:
                return qa
        raise AdaptError(f"'{name}' is not a quality attribute")

    @classmethod
    def from_estimates(cls, estimates: Mapping[str, Any], *, configs: Sequence[str] | None = None,
                       nfrs: Sequence[NFR] = DEFAULT_NFRS, function: str = "navigate",
                       quality_attributes: Sequence[QualityAttribute] = DEFAULT_QUALITY_ATTRIBUTES,
                       utility: str = PERFORMANCE) -> KnowledgeBase:
        """Build a knowledge base with one design per configuration from campaign estimates.

        Keys of an estimate that are not quality attributes (e.g. run counts) are ignored.

        Args:
            estimates: configuration -> {"safety": average safety, "performance": normalised performance}, or
            configuration -> ``ctxnav.models.QualityEstimate`` (as ``ctxnav.models.load_estimates`` returns).
            configs: the configurations to include, in this order; default every key of ``estimates``.
            nfrs: the objective's requirements (default safety >= 0.6).
            function: the function name.
            quality_attributes: the QA types; must include safety and ``utility``.
            utility: the QA the Plan maximises.

        Returns:
            The knowledge base; each design is named like its configuration.

        Raises:
            AdaptError: a configuration without estimates, or an inconsistent description.
        """
        names = list(estimates) if configs is None else list(configs)
        qa_names = {qa.name for qa in quality_attributes}
        designs = []
        for config in names:
            if config not in estimates:
                raise AdaptError(f"estimates: no entry for configuration '{config}'")
            try:
                row = estimate_values(estimates[config])
            except AdaptError as err:
                raise AdaptError(f"estimates.{config}: {err}") from err
            values = {qa: float(v) for qa, v in row.items() if qa in qa_names}
            designs.append(FunctionDesign(name=config, config=config, estimates=values))
        return cls(function=Function(function, tuple(designs)), objective=Objective(function, tuple(nfrs)),
                   quality_attributes=tuple(quality_attributes), utility=utility)


class _QualityAttributeSpec(BaseModel):
    """A quality attribute in a knowledge-base file."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    metric: str = ""


class _NFRSpec(BaseModel):
    """An NFR in a knowledge-base file."""

    model_config = ConfigDict(extra="forbid")

    qa: str = Field(min_length=1)
    min: float = Field(allow_inf_nan=False)


class _DesignSpec(BaseModel):
    """A function design in a knowledge-base file."""

    model_config = ConfigDict(extra="forbid")

    config: str = Field(min_length=1)
    name: str = ""  # default: the configuration
    estimates: dict[str, float] = Field(default_factory=dict)


class KnowledgeBaseFile(BaseModel):
    """The YAML description of a knowledge base (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    version: Literal[1]
    function: str = Field(default="navigate", min_length=1)
    estimates: str | None = None
    quality_attributes: list[_QualityAttributeSpec] = Field(
        default_factory=lambda: [_QualityAttributeSpec(name=SAFETY), _QualityAttributeSpec(name=PERFORMANCE)])
    utility: str = PERFORMANCE
    nfrs: list[_NFRSpec] = Field(default_factory=lambda: [_NFRSpec(qa=SAFETY, min=DEFAULT_SAFETY_MIN)])
    designs: list[_DesignSpec] | None = None


def estimate_values(entry: Any) -> dict[str, float]:
    """Return QA name -> value of one configuration's estimate.

    Args:
        entry: a mapping ``{"safety": s, "performance": p, ...}`` or a ``ctxnav.models.QualityEstimate``
            (``avg_safety``, ``performance``).

    Raises:
        AdaptError: neither form.
    """
    if isinstance(entry, Mapping):
        return {str(k): v for k, v in entry.items()}
    if hasattr(entry, "avg_safety") and hasattr(entry, "performance"):
        return {SAFETY: float(entry.avg_safety), PERFORMANCE: float(entry.performance)}
    raise AdaptError(f"expected a mapping qa -> value or a QualityEstimate, got {entry!r}")


def read_estimates(path: Path) -> dict[str, dict[str, float]]:
    """Read the static estimates of a MODELS_DIR (or of its ``estimates.json``) through ``ctxnav.models``.

    Args:
        path: the models directory, or its ``estimates.json``.

    Returns:
        configuration -> {"safety": average safety, "performance": normalised performance}.

    Raises:
        AdaptError: the estimates file is missing or invalid.
    """
    # imported here so that the metacontroller does not pull in the training stack unless a file is read
    from ctxnav.models import ModelFileError, load_estimates

    models_dir = path.parent if path.name == "estimates.json" and not path.is_dir() else path
    try:
        return {config: estimate_values(e) for config, e in load_estimates(models_dir).items()}
    except ModelFileError as err:
        raise AdaptError(str(err)) from err


def load_knowledge(path: str | Path) -> KnowledgeBase:
    """Load a knowledge base from its YAML description.

    Args:
        path: the YAML file; an ``estimates`` path inside it is relative to the file.

    Returns:
        The knowledge base.

    Raises:
        AdaptError: unreadable or malformed file, unknown fields, inconsistent designs or NFRs; the message
            names the file and the field.
    """
    path = Path(path)
    spec = load_yaml_model(path, KnowledgeBaseFile, AdaptError, what="knowledge base",
                           mapping_hint=f"with 'version: {KB_VERSION}'")
    file_estimates: dict[str, dict[str, float]] = {}
    if spec.estimates is not None:
        try:
            file_estimates = read_estimates(path.parent / spec.estimates)
        except AdaptError as err:
            raise AdaptError(f"{path}: field 'estimates': {err}") from err
    specs = spec.designs
    if specs is None:
        if not file_estimates:
            raise AdaptError(f"{path}: field 'designs': no designs and no estimates file to take them from")
        specs = [_DesignSpec(config=c) for c in file_estimates]
    qa_names = {qa.name for qa in spec.quality_attributes}
    designs = []
    for k, ds in enumerate(specs):
        estimates = {qa: v for qa, v in file_estimates.get(ds.config, {}).items() if qa in qa_names}
        for qa, value in ds.estimates.items():
            if qa not in qa_names:
                raise AdaptError(f"{path}: field 'designs.{k}.estimates.{qa}': not a quality attribute "
                                 f"(known: {sorted(qa_names)})")
            estimates[qa] = value
        designs.append(FunctionDesign(name=ds.name or ds.config, config=ds.config, estimates=estimates))
    try:
        return KnowledgeBase(
            function=Function(spec.function, tuple(designs)),
            objective=Objective(spec.function, tuple(NFR(n.qa, n.min) for n in spec.nfrs)),
            quality_attributes=tuple(QualityAttribute(q.name, q.metric) for q in spec.quality_attributes),
            utility=spec.utility)
    except AdaptError as err:
        raise AdaptError(f"{path}: field {err}") from err
