"""Named local-planner configurations (the paper's 16): loaded from YAML, validated, turned into planners.

File format (the package ships ``ctxnav/configs/configurations.yaml``; user files look the same)::

    version: 1
    configurations:
      dwa_v1_a0_b0:
        planner: dwa             # a key of PLANNER_KINDS
        params: {max_vel_x: 0.8, sim_time: 1.0}   # the planner's typed config fields (ROS names)

A configuration in a later file replaces the one of the same name entirely (params are not merged).
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import yaml
from pydantic import BaseModel, ValidationError

from ctxnav.nav.errors import ConfigError
from ctxnav.validation import first_error, planner_parameter_problem

if TYPE_CHECKING:
    from ctxnav.nav.planner import LocalPlanner
    from ctxnav.world.robot import RobotDescription

__all__ = ["PACKAGE_FILE", "PLANNER_KINDS", "PlannerConfiguration", "get_configuration", "load_configurations",
           "make_planner", "planner_config"]

FORMAT_VERSION = 1
PACKAGE_FILE = "configurations.yaml"
# planner kind -> (module, typed config class, planner class); modules are imported only when used
PLANNER_KINDS: Mapping[str, tuple[str, str, str]] = MappingProxyType({
    "dwa": ("ctxnav.nav.dwa", "DWAParams", "DWAPlanner"),
    "teb": ("ctxnav.nav.teb", "TEBParams", "TEBPlanner"),
})
_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass(frozen=True)
class PlannerConfiguration:
    """One named configuration: the planner kind and its parameters (ROS names), as read from ``source``."""

    name: str
    planner: str
    params: Mapping[str, Any]
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))


def planner_config(configuration: PlannerConfiguration) -> BaseModel:
    """Return the typed, validated config (``DWAParams``, ``TEBParams``, ...) of a configuration.

    Raises:
        ConfigError: unknown planner kind, missing planner module, or an invalid parameter (the message
            names the file, the configuration and the field).
    """
    config_cls, _ = _planner_classes(configuration)
    prefix = f"{configuration.source}: " if configuration.source else ""
    try:
        typed = config_cls(**configuration.params)
    except ValidationError as err:
        where, msg = first_error(err)
        field_part = f" field '{where}':" if where != "<root>" else ""
        raise ConfigError(f"{prefix}configuration '{configuration.name}':{field_part} {msg}") from err
    # ROS's dynamic_reconfigure ranges and the bounds that keep a cycle's work finite
    problem = planner_parameter_problem(configuration.planner, configuration.params)
    if problem is not None:
        raise ConfigError(f"{prefix}configuration '{configuration.name}': field '{problem[0]}': {problem[1]}")
    return typed


def make_planner(configuration: PlannerConfiguration, robot: RobotDescription | None = None,
                 **options: Any) -> LocalPlanner:
    """Return a ready local planner for a configuration and robot (None: the planner's default robot).

    ``options`` go to the planner's constructor as keywords (e.g. DWA's ``footprint_padding``, the local
    costmap's setting).

    Raises:
        ConfigError: as :func:`planner_config`.
    """
    _, planner_cls = _planner_classes(configuration)
    return planner_cls(planner_config(configuration), robot, **options)


def load_configurations(extra_files: Iterable[str | Path] = ()) -> dict[str, PlannerConfiguration]:
    """Return every configuration by name: the package file first, then each user file in order.

    Args:
        extra_files: user YAML files of the package file's format; they may add or replace names.

    Returns:
        Name → configuration, each validated against its planner's typed config.

    Raises:
        ConfigError: unreadable or malformed file, unknown planner, or invalid value (naming the file,
            the configuration and the field).
    """
    package = resources.files("ctxnav") / "configs" / PACKAGE_FILE
    configurations = _parse(package.read_text(encoding="utf-8"), f"ctxnav/configs/{PACKAGE_FILE}")
    for path in extra_files:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as err:
            raise ConfigError(f"{path}: cannot read configuration file ({err.strerror or err})") from err
        configurations.update(_parse(text, str(path)))
    return configurations


def get_configuration(name: str, configurations: Mapping[str, PlannerConfiguration]) -> PlannerConfiguration:
    """Return the configuration called ``name``.

    Raises:
        ConfigError: ``unknown configuration 'x' (known: ...)``.
    """
    try:
        return configurations[name]
    except KeyError:
        known = ", ".join(sorted(configurations)) or "none"
        raise ConfigError(f"unknown configuration '{name}' (known: {known})") from None


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that rejects duplicate mapping keys (a silent overwrite is almost always a typo)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        """Build a mapping, raising on a repeated key."""
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key '{key}'", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _parse(text: str, source: str) -> dict[str, PlannerConfiguration]:
    """Return the validated configurations of one file's text."""
    try:
        doc = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass: no code runs
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err)
        raise ConfigError(f"{source}: malformed YAML{where}: {problem}") from err
    if not isinstance(doc, dict):
        raise ConfigError(f"{source}: expected a mapping with 'version' and 'configurations'")
    unknown = sorted(set(doc) - {"version", "configurations"})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level field '{unknown[0]}' (allowed: version, configurations)")
    if doc.get("version") != FORMAT_VERSION:
        raise ConfigError(f"{source}: field 'version': expected {FORMAT_VERSION}, got {doc.get('version')!r}")
    entries = doc.get("configurations")
    if not isinstance(entries, dict) or not entries:
        raise ConfigError(f"{source}: field 'configurations': expected a non-empty mapping of name -> entry")
    out: dict[str, PlannerConfiguration] = {}
    for name, entry in entries.items():
        if not isinstance(name, str) or not _NAME.match(name):
            raise ConfigError(f"{source}: configuration name {name!r} must be letters, digits, '_', '.' or '-'")
        out[name] = _parse_entry(name, entry, source)
    return out


def _parse_entry(name: str, entry: Any, source: str) -> PlannerConfiguration:
    """Return one validated configuration entry."""
    where = f"{source}: configuration '{name}'"
    if not isinstance(entry, dict):
        raise ConfigError(f"{where}: expected a mapping with 'planner' and 'params'")
    unknown = sorted(set(entry) - {"planner", "params"})
    if unknown:
        raise ConfigError(f"{where}: unknown field '{unknown[0]}' (allowed: planner, params)")
    kind = entry.get("planner")
    if kind not in PLANNER_KINDS:
        raise ConfigError(f"{where}: field 'planner': unknown planner {kind!r} (known: {', '.join(PLANNER_KINDS)})")
    params = entry.get("params", {})
    if params is None:
        params = {}
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise ConfigError(f"{where}: field 'params': expected a mapping of parameter name -> value")
    configuration = PlannerConfiguration(name=name, planner=kind, params=params, source=source)
    planner_config(configuration)
    return configuration


def _planner_classes(configuration: PlannerConfiguration) -> tuple[type[BaseModel], type]:
    """Return (typed config class, planner class) of a configuration's planner, importing its module."""
    try:
        module_name, config_name, planner_name = PLANNER_KINDS[configuration.planner]
    except KeyError:
        raise ConfigError(f"configuration '{configuration.name}': unknown planner '{configuration.planner}' "
                          f"(known: {', '.join(PLANNER_KINDS)})") from None
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ConfigError(f"configuration '{configuration.name}': planner '{configuration.planner}' is not "
                          f"available ({err})") from err
    return getattr(module, config_name), getattr(module, planner_name)
