"""The reconfiguration map: which parameters of which robot node realise each ctxnav configuration.

File format (version 1; the package ships ``ctxnav/configs/reconfig/{move_base,nav2}.yaml``)::

    version: 1
    name: move_base                      # what the map drives (for logs)
    configurations: all                  # or a list of configuration names
    planners:                            # one entry per planner kind the robot runs
      dwa:
        node: /move_base/DWAPlannerROS   # the node (ROS 1: dynamic_reconfigure server) to set
        prefix: ""                       # prepended to every parameter name (Nav2: "FollowPath.")
        select:                          # optional: set on another node when switching to this kind
          node: /move_base
          parameters: {base_local_planner: dwa_local_planner/DWAPlannerROS}
        parameters:                      # ctxnav parameter -> robot parameter(s)
          max_vel_x: max_vel_x           #   the same value under this name
          path_distance_bias:            #   several names, each value × factor
            - {name: PathDist.scale, factor: 0.05}
          scaling_speed: null            #   no equivalent on this robot: never set

Every parameter a covered configuration names must have an entry (``null`` is an entry), every entry
must be a field of the planner's typed configuration, and every name in ``configurations`` must be a
configuration: a map cannot silently drop or invent a parameter.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr

from ctxnav.live.errors import LiveError
from ctxnav.nav.configs import PLANNER_KINDS, PlannerConfiguration, load_configurations, planner_config
from ctxnav.nav.errors import NavError
from ctxnav.validation import load_yaml_model

FORMAT_VERSION = 1
PACKAGED_MAPS = ("move_base", "nav2")
DEFAULT_MAP = "move_base"
ParameterValue = bool | int | float | str


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class TargetSpec(_Strict):
    """One robot parameter fed by a ctxnav parameter: its name and the factor applied to the value."""

    name: StrictStr = Field(min_length=1)
    factor: StrictFloat | StrictInt = 1


class SelectSpec(_Strict):
    """Parameters set on another node to make the robot run this planner kind."""

    node: StrictStr = Field(min_length=1)
    parameters: dict[StrictStr, StrictStr | StrictFloat | StrictInt | bool] = Field(min_length=1)


class PlannerSpec(_Strict):
    """How one planner kind is reached on the robot."""

    node: StrictStr = Field(min_length=1)
    prefix: StrictStr = ""
    select: SelectSpec | None = None
    parameters: dict[StrictStr, StrictStr | TargetSpec | list[StrictStr | TargetSpec] | None]


class MapFile(_Strict):
    """The YAML document of a reconfiguration map."""

    version: Literal[1]
    name: StrictStr = Field(min_length=1)
    description: StrictStr = ""
    configurations: Literal["all"] | list[StrictStr] = "all"
    planners: dict[StrictStr, PlannerSpec] = Field(min_length=1)


@dataclass(frozen=True, slots=True)
class NodeParameters:
    """Parameters to set on one node, in the order the robot should receive them."""

    node: str
    parameters: Mapping[str, ParameterValue]


@dataclass(frozen=True, slots=True)
class ResolvedConfiguration:
    """What one configuration means on the robot: planner parameters, plus the selection of its kind."""

    config: str
    planner: str
    parameters: NodeParameters
    select: NodeParameters | None
    unmapped: tuple[str, ...]  # ctxnav parameters this robot has no equivalent for


class ReconfigurationMap:
    """A validated map from configuration names to robot parameter sets."""

    def __init__(self, name: str, source: str, resolved: Mapping[str, ResolvedConfiguration]) -> None:
        """Hold the resolved configurations (use ``load_reconfiguration_map`` to build one)."""
        self.name = name
        self.source = source
        self._resolved = MappingProxyType(dict(resolved))

    @property
    def configs(self) -> tuple[str, ...]:
        """Return the configuration names the map covers."""
        return tuple(self._resolved)

    def resolve(self, config: str) -> ResolvedConfiguration:
        """Return the robot parameters of ``config``.

        Raises:
            LiveError: the map does not cover ``config``.
        """
        found = self._resolved.get(config)
        if found is None:
            raise LiveError(f"{self.source}: configuration '{config}' is not in this reconfiguration map "
                            f"(covered: {', '.join(self._resolved)})")
        return found

    def steps(self, to_config: str, from_config: str | None) -> tuple[NodeParameters, ...]:
        """Return the parameter sets that switch the robot from ``from_config`` to ``to_config``, in order.

        The planner's own parameters come first, then its selection when the planner kind changes, so a
        newly loaded planner (ROS 1 move_base reloads its plugin on ``base_local_planner``) reads its new
        parameters when it starts.
        """
        to = self.resolve(to_config)
        same_kind = from_config is not None and from_config in self._resolved \
            and self._resolved[from_config].planner == to.planner
        if to.select is None or same_kind:
            return (to.parameters,)
        return (to.parameters, to.select)


def packaged_map_path(name: str) -> Path:
    """Return the path of a packaged map (``move_base`` or ``nav2``)."""
    return Path(str(resources.files("ctxnav") / "configs" / "reconfig" / f"{name}.yaml"))


def load_reconfiguration_map(source: str | Path | None = None,
                             configurations: Mapping[str, PlannerConfiguration] | None = None
                             ) -> ReconfigurationMap:
    """Load, validate and resolve a reconfiguration map.

    Args:
        source: a packaged map's name (``move_base``, ``nav2``), a YAML path, or None for ``move_base``.
        configurations: the ctxnav configurations (default: the packaged ``configurations.yaml``).

    Raises:
        LiveError: one line naming the file and the field: unreadable file, malformed YAML, unknown key,
            wrong type, unknown configuration or planner kind, a configuration parameter without an
            entry, an entry that is not a parameter of the planner, a factor on a non-numeric value.
    """
    source = DEFAULT_MAP if source is None else source
    path = packaged_map_path(str(source)) if str(source) in PACKAGED_MAPS else Path(source)
    document = load_yaml_model(path, MapFile, LiveError, what="reconfiguration map",
                               mapping_hint="with version, name and planners")
    if configurations is None:
        try:
            configurations = load_configurations()
        except NavError as err:
            raise LiveError(f"{path}: cannot load the configurations: {err}") from err
    return ReconfigurationMap(document.name, str(path), _resolve_all(path, document, configurations))


def _resolve_all(path: Path, document: MapFile, configurations: Mapping[str, PlannerConfiguration]
                 ) -> dict[str, ResolvedConfiguration]:
    """Resolve every covered configuration, checking the planner specs against the typed configs."""
    for kind, spec in document.planners.items():
        if kind not in PLANNER_KINDS:
            raise LiveError(f"{path}: field 'planners.{kind}': unknown planner kind "
                            f"(known: {', '.join(PLANNER_KINDS)})")
        fields = _config_fields(kind)
        for key in spec.parameters:
            if key not in fields:
                raise LiveError(f"{path}: field 'planners.{kind}.parameters.{key}': not a parameter of the "
                                f"{kind} planner (known: {', '.join(sorted(fields))})")
    if document.configurations == "all":
        names = [n for n, c in configurations.items() if c.planner in document.planners]
    else:
        names = list(document.configurations)
        for i, name in enumerate(names):
            if name not in configurations:
                raise LiveError(f"{path}: field 'configurations.{i}': unknown configuration '{name}' "
                                f"(see ctxnav configs)")
    # the robot keeps a parameter one configuration set and the next one does not name, so every
    # configuration of a kind sets every parameter any of them names (unnamed: ctxnav's typed default)
    named: dict[str, list[str]] = {}
    for name in names:
        cfg = configurations[name]
        if cfg.planner not in document.planners:
            raise LiveError(f"{path}: field 'configurations': configuration '{name}' runs planner "
                            f"'{cfg.planner}', which the map has no entry for under 'planners'")
        keys = named.setdefault(cfg.planner, [])
        keys.extend(k for k in cfg.params if k not in keys)
    resolved = {}
    for name in names:
        cfg = configurations[name]
        spec = document.planners[cfg.planner]
        typed = planner_config(cfg)
        params: dict[str, ParameterValue] = {}
        unmapped = []
        for key in named[cfg.planner]:
            if key not in spec.parameters:
                raise LiveError(f"{path}: field 'planners.{cfg.planner}.parameters': no entry for '{key}', "
                                f"which configuration '{name}' sets (map it, or write '{key}: null' when "
                                "the robot has no equivalent)")
            entry = spec.parameters[key]
            if entry is None:
                unmapped.append(key)
                continue
            value = getattr(typed, key)
            for target in entry if isinstance(entry, list) else [entry]:
                params[spec.prefix + _name(target)] = _scaled(path, cfg.planner, key, target, value)
        select = NodeParameters(spec.select.node, MappingProxyType(dict(spec.select.parameters))) \
            if spec.select is not None else None
        resolved[name] = ResolvedConfiguration(name, cfg.planner, NodeParameters(spec.node,
                                                                                 MappingProxyType(params)),
                                               select, tuple(unmapped))
    return resolved


def _name(target: str | TargetSpec) -> str:
    """Return a target's parameter name."""
    return target if isinstance(target, str) else target.name


def _scaled(path: Path, kind: str, key: str, target: str | TargetSpec, value: ParameterValue) -> ParameterValue:
    """Return the value a target receives: the configuration's value, times the factor if one is given."""
    if isinstance(target, str) or target.factor == 1:
        return value
    if isinstance(value, bool) or not isinstance(value, float):
        raise LiveError(f"{path}: field 'planners.{kind}.parameters.{key}': a factor needs a real-valued "
                        f"parameter, '{key}' is {type(value).__name__}")
    out = float(value) * float(target.factor)
    if not math.isfinite(out):
        raise LiveError(f"{path}: field 'planners.{kind}.parameters.{key}': factor gives {out}")
    return out


def _config_fields(kind: str) -> frozenset[str]:
    """Return the parameter names of a planner kind's typed configuration."""
    module, config_name, _ = PLANNER_KINDS[kind]
    config_cls = getattr(importlib.import_module(module), config_name)
    return frozenset(config_cls.model_fields)
