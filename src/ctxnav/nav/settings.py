"""Nav-stack settings in ROS's namespaces: move_base, both costmaps, navfn, the local planners.

A settings file is what rosparam holds under the ``move_base`` node: its root is that namespace, so
move_base's own parameters (``controller_frequency``, ...) may sit at the top level or under
``move_base:``; ``local_costmap:`` / ``global_costmap:`` hold costmap_2d parameters (``width``,
``resolution``, ``footprint_padding``, ``plugins`` and one section per plugin, e.g.
``obstacles_layer: {observation_sources: scan, scan: {...}}``, ``inflation_layer: {...}``);
``NavfnROS:``, ``DWAPlannerROS:`` and ``TebLocalPlannerROS:`` the planners'; recovery behaviours read
their own section by name (``conservative_reset: {reset_distance, layer_names}``). Several files merge
in order (later values win, mappings merge key by key), and ``FILE@NAMESPACE`` loads a file into a
namespace as ``<rosparam ns=...>`` does, so a usual split (``costmap_common_params.yaml`` loaded into
both costmaps, ``local_costmap_params.yaml``, ``move_base_params.yaml``, ``dwa_local_planner_params.yaml``)
translates field by field. ``obstacle_range`` and ``raytrace_range`` are looked up from the observation
source upwards, as costmap_2d's ``searchParam`` does.

Unknown keys and values ROS rejects raise :class:`NavSettingsError` naming the file and the dotted key.
Parameters that only matter to a real robot (frames, topics, the global costmap's publish rate) are accepted
and unused; the local costmap's ``publish_frequency`` sets what the observers see
(``MissionSettings.local_costmap_publish_period_s``).
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ctxnav.nav.costmap import GlobalCostmapSettings, LocalCostmapSettings
from ctxnav.nav.errors import ConfigError, NavError
from ctxnav.nav.global_planner import GlobalPlannerSettings
from ctxnav.nav.mission import MissionSettings
from ctxnav.nav.move_base import MoveBaseParams
from ctxnav.nav.recovery import (
    CLEAR_TYPE,
    RECOVERY_TYPES,
    ROTATE_TYPE,
    ClearCostmapSettings,
    RecoverySpec,
    RotateSettings,
)
from ctxnav.validation import first_error, yaml_error_where

PAPER_SETTINGS = "paper"


class NavSettingsError(NavError):
    """A nav-stack settings file is unreadable, malformed, has an unknown key or a value ROS rejects."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class _Plugin(_Strict):
    name: str = Field(min_length=1)
    type: str = Field(min_length=1)


_STATIC = ("costmap_2d::StaticLayer", "costmap_2d/StaticLayer")
_OBSTACLE = ("costmap_2d::ObstacleLayer", "costmap_2d/ObstacleLayer", "costmap_2d::VoxelLayer")
_INFLATION = ("costmap_2d::InflationLayer", "costmap_2d/InflationLayer")


class ObservationSource(_Strict):
    """One ``observation_sources`` entry of an obstacle layer."""

    topic: str = ""
    sensor_frame: str = ""
    data_type: Literal["LaserScan", "PointCloud", "PointCloud2"] = "LaserScan"
    marking: bool = True
    clearing: bool = False
    inf_is_invalid: bool = False
    obstacle_range: float | None = Field(None, ge=0.0)
    raytrace_range: float | None = Field(None, ge=0.0)
    expected_update_rate: float = Field(0.0, ge=0.0)
    observation_persistence: float = Field(0.0, ge=0.0)
    min_obstacle_height: float = 0.0
    max_obstacle_height: float = 2.0


class ObstacleLayerParams(BaseModel):
    """costmap_2d ``ObstacleLayer`` parameters; the sources named in ``observation_sources`` are sections."""

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)

    enabled: bool = True
    observation_sources: str = ""
    footprint_clearing_enabled: bool = True
    track_unknown_space: bool = False
    combination_method: Literal[0, 1] = 1
    max_obstacle_height: float = 2.0
    obstacle_range: float | None = Field(None, ge=0.0)
    raytrace_range: float | None = Field(None, ge=0.0)

    @model_validator(mode="after")
    def _sources(self) -> ObstacleLayerParams:
        names = self.observation_sources.split()
        for key, value in (self.model_extra or {}).items():
            if key not in names:
                raise ValueError(f"key '{key}': unknown key (not a parameter and not one of observation_sources "
                                 f"{names or '(none)'})")
            _nested(ObservationSource, value, key)
        return self

    def source(self, name: str) -> ObservationSource:
        """Return an observation source's parameters (defaults when it has no section)."""
        raw = (self.model_extra or {}).get(name, {})
        return ObservationSource.model_validate(raw if raw is not None else {})


class InflationLayerParams(_Strict):
    """costmap_2d ``InflationLayer`` parameters (ROS defaults)."""

    enabled: bool = True
    inflation_radius: float = Field(0.55, ge=0.0)
    cost_scaling_factor: float = Field(10.0, ge=0.0)
    inflate_unknown: bool = False


class StaticLayerParams(_Strict):
    """costmap_2d ``StaticLayer`` parameters."""

    enabled: bool = True
    map_topic: str = "map"
    first_map_only: bool = False
    subscribe_to_updates: bool = False
    track_unknown_space: bool = True
    use_maximum: bool = False
    unknown_cost_value: int = Field(-1, ge=-1, le=255)
    lethal_cost_threshold: int = Field(100, ge=0, le=255)
    trinary_costmap: bool = True


class CostmapParams(BaseModel):
    """costmap_2d ``Costmap2DROS`` parameters; every plugin's section is one more key."""

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)

    global_frame: str = "map"
    robot_base_frame: str = "base_link"
    update_frequency: float = Field(5.0, ge=0.0)
    publish_frequency: float = Field(0.0, ge=0.0)
    transform_tolerance: float = Field(0.3, ge=0.0)
    rolling_window: bool = False
    always_send_full_costmap: bool = False
    width: float = Field(10.0, gt=0.0)
    height: float = Field(10.0, gt=0.0)
    resolution: float = Field(0.05, gt=0.0)
    origin_x: float = 0.0
    origin_y: float = 0.0
    footprint: list[list[float]] | str | None = None
    footprint_padding: float = Field(0.01, ge=0.0)
    robot_radius: float | None = Field(None, gt=0.0)
    track_unknown_space: bool = False
    static_map: bool = True  # pre-hydro parameter, used when no plugins are listed
    map_type: Literal["costmap", "voxel"] = "costmap"
    obstacle_range: float | None = Field(None, ge=0.0)
    raytrace_range: float | None = Field(None, ge=0.0)
    inflation_radius: float | None = Field(None, ge=0.0)
    cost_scaling_factor: float | None = Field(None, ge=0.0)
    plugins: list[_Plugin] | None = None

    @model_validator(mode="after")
    def _plugin_sections(self) -> CostmapParams:
        names = {p.name: p.type for p in self.layers()}
        for key, value in (self.model_extra or {}).items():
            kind = names.get(key)
            if kind is None:
                raise ValueError(f"key '{key}': unknown key (not a parameter and not a plugin name {sorted(names)})")
            _nested(_layer_model(kind), value, key)
        for p in self.layers():
            if p.type not in _STATIC + _OBSTACLE + _INFLATION:
                raise ValueError(f"plugin '{p.name}': type '{p.type}' is not supported (supported: "
                                 "costmap_2d::StaticLayer, costmap_2d::ObstacleLayer, costmap_2d::InflationLayer)")
        return self

    def layers(self) -> list[_Plugin]:
        """Return the plugins, or the pre-hydro default layers (static_layer?, obstacle_layer, inflation_layer)."""
        if self.plugins is not None:
            return self.plugins
        out = [_Plugin(name="static_layer", type=_STATIC[0])] if self.static_map else []
        return [*out, _Plugin(name="obstacle_layer", type=_OBSTACLE[0]),
                _Plugin(name="inflation_layer", type=_INFLATION[0])]

    def section(self, plugin: _Plugin) -> BaseModel:
        """Return a plugin's parameters."""
        return _layer_model(plugin.type).model_validate((self.model_extra or {}).get(plugin.name) or {})


def _nested(model: type[BaseModel], value: Any, key: str) -> None:
    """Validate a nested section, re-raising its first error as "key 'KEY.LOC': message"."""
    try:
        model.model_validate(value if value is not None else {})
    except ValidationError as err:
        loc, msg = first_error(err)
        inner = _split_key(msg)
        if inner is not None:
            loc, msg = (inner[0] if loc == "<root>" else f"{loc}.{inner[0]}"), inner[1]
        dotted = key if loc == "<root>" else f"{key}.{loc}"
        raise ValueError(f"key '{dotted}': {msg}") from None


def _split_key(msg: str) -> tuple[str, str] | None:
    """Return (dotted key, message) of a "key 'A.B': message" validator message (pydantic may prefix it)."""
    marker = "key '"
    if marker not in msg:
        return None
    rest = msg.split(marker, 1)[1]
    key, _, tail = rest.partition("': ")
    return key, tail


def _layer_model(kind: str) -> type[BaseModel]:
    if kind in _STATIC:
        return StaticLayerParams
    if kind in _OBSTACLE:
        return ObstacleLayerParams
    return InflationLayerParams


class _RecoveryEntry(_Strict):
    name: str = Field(min_length=1)
    type: str


class MoveBaseSection(_Strict):
    """move_base's own parameters (ROS defaults)."""

    base_global_planner: str = "navfn/NavfnROS"
    base_local_planner: str = "dwa_local_planner/DWAPlannerROS"
    controller_frequency: float = Field(20.0, gt=0.0)
    planner_frequency: float = Field(0.0, ge=0.0)
    planner_patience: float = Field(5.0, ge=0.0)
    controller_patience: float = Field(15.0, ge=0.0)
    max_planning_retries: int = Field(-1, ge=-1)
    oscillation_timeout: float = Field(0.0, ge=0.0)
    oscillation_distance: float = Field(0.5, ge=0.0)
    recovery_behavior_enabled: bool = True
    clearing_rotation_allowed: bool = True
    conservative_reset_dist: float = Field(3.0, ge=0.0)
    shutdown_costmaps: bool = False
    make_plan_clear_costmap: bool = True
    make_plan_add_unreachable_goal: bool = True
    restore_defaults: bool = False
    recovery_behaviors: list[_RecoveryEntry] | None = None


class NavfnSection(_Strict):
    """navfn ``NavfnROS`` parameters."""

    allow_unknown: bool = True
    planner_window_x: float = 0.0
    planner_window_y: float = 0.0
    default_tolerance: float = Field(0.0, ge=0.0)
    visualize_potential: bool = False
    planner_costmap_publish_frequency: float = Field(0.0, ge=0.0)


class ClearSection(_Strict):
    """``clear_costmap_recovery`` parameters of one behaviour."""

    reset_distance: float | None = Field(None, ge=0.0)
    layer_names: list[str] = Field(default_factory=lambda: ["obstacles"])
    force_updating: bool = False
    affected_maps: Literal["local", "global", "both"] = "both"
    invert_area_to_clear: bool = False


class RotateSection(_Strict):
    """``rotate_recovery`` parameters of one behaviour."""

    sim_granularity: float = Field(0.017, gt=0.0)
    frequency: float = Field(20.0, gt=0.0)


class TrajectoryPlannerSection(BaseModel):
    """The ``TrajectoryPlannerROS`` keys rotate_recovery reads (others are accepted and unused)."""

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)

    acc_lim_th: float = Field(3.2, gt=0.0)
    max_rotational_vel: float = Field(1.0, gt=0.0)
    min_in_place_rotational_vel: float = Field(0.4, ge=0.0)
    yaw_goal_tolerance: float = Field(0.05, ge=0.0)


_MOVE_BASE_KEYS = set(MoveBaseSection.model_fields)
_NAMESPACES = {"move_base", "local_costmap", "global_costmap", "NavfnROS", "DWAPlannerROS", "TebLocalPlannerROS",
               "TrajectoryPlannerROS"}
_PLANNER_SECTIONS = {"DWAPlannerROS": "dwa", "TebLocalPlannerROS": "teb"}


def packaged_settings() -> dict[str, Path]:
    """Return the packaged nav-stack settings files by name."""
    root = resources.files("ctxnav") / "configs" / "nav"
    return {Path(str(p)).stem: Path(str(p)) for p in sorted(root.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".yaml")}


def _read(spec: str | Path) -> tuple[Path, str | None, dict[str, Any]]:
    """Return (file, namespace, mapping) of ``FILE`` or ``FILE@NAMESPACE`` (a packaged name works as FILE)."""
    text = str(spec)
    ns = None
    if "@" in text and not Path(text).exists():
        text, ns = text.rsplit("@", 1)
    packaged = packaged_settings()
    path = packaged[text] if text in packaged and not Path(text).exists() else Path(text)
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as err:
        raise NavSettingsError(f"{path}: cannot read nav-stack settings ({err.strerror or err})") from err
    except yaml.YAMLError as err:
        raise NavSettingsError(f"{path}: malformed YAML ({yaml_error_where(err)})") from err
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise NavSettingsError(f"{path}: expected a mapping of ROS parameters (move_base, local_costmap, ...)")
    if ns:
        for part in reversed(ns.strip("/").split("/")):
            raw = {part: raw}
    return path, ns, raw


def _merge(into: dict[str, Any], new: Mapping[str, Any], origin: dict[str, Path], path: Path,
           prefix: str = "") -> None:
    """Merge ``new`` into ``into`` key by key (mappings recursively), noting which file set each dotted key."""
    for key, value in new.items():
        dotted = f"{prefix}{key}"
        origin[dotted] = path
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value, origin, path, dotted + ".")
        else:
            into[key] = copy.deepcopy(value)
            if isinstance(value, dict):
                _note_all(value, origin, path, dotted + ".")


def _note_all(value: Mapping[str, Any], origin: dict[str, Path], path: Path, prefix: str) -> None:
    for key, sub in value.items():
        origin[f"{prefix}{key}"] = path
        if isinstance(sub, dict):
            _note_all(sub, origin, path, f"{prefix}{key}.")


def _fail(origin: Mapping[str, Path], dotted: str, message: str, fallback: Path) -> NavSettingsError:
    """Return the error naming the file that set the longest known prefix of ``dotted``."""
    parts = dotted.split(".")
    path = fallback
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in origin:
            path = origin[".".join(parts[:k])]
            break
    return NavSettingsError(f"{path}: field '{dotted}': {message}")


def _validate(model: type[BaseModel], raw: Any, where: str, origin: Mapping[str, Path], fallback: Path) -> Any:
    try:
        return model.model_validate(raw if raw is not None else {})
    except ValidationError as err:
        loc, msg = first_error(err)
        inner = _split_key(msg)
        if inner is not None:
            loc, msg = (inner[0] if loc == "<root>" else f"{loc}.{inner[0]}"), inner[1]
        dotted = where if loc == "<root>" else f"{where}.{loc}"
        raise _fail(origin, dotted, msg, fallback) from err


def load_nav_settings(files: Sequence[str | Path] | None = None) -> MissionSettings:
    """Return the mission settings of nav-stack YAML files merged in order (none: the packaged paper settings).

    Raises:
        NavSettingsError: unreadable or malformed file, unknown key, or a value ROS rejects (one line
            naming the file and the dotted key).
    """
    specs = list(files) if files else [PAPER_SETTINGS]
    merged: dict[str, Any] = {}
    origin: dict[str, Path] = {}
    last = Path(str(specs[-1]))
    for spec in specs:
        path, _, raw = _read(spec)
        last = path
        top = {}
        for key, value in raw.items():
            if key == "move_base":
                if not isinstance(value, dict):
                    raise NavSettingsError(f"{path}: field 'move_base': expected a mapping")
                for k, v in value.items():
                    top[k] = v
            else:
                top[key] = value
        _merge(merged, top, origin, path)
    return _build(merged, origin, last)


def _build(merged: Mapping[str, Any], origin: Mapping[str, Path], fallback: Path) -> MissionSettings:
    """Translate the merged parameter tree into ``MissionSettings``."""
    move_base_raw = {k: v for k, v in merged.items() if k in _MOVE_BASE_KEYS}
    recovery_names = {e.get("name") for e in (merged.get("recovery_behaviors") or []) if isinstance(e, dict)}
    recovery_names |= {"conservative_reset", "aggressive_reset", "rotate_recovery"}
    for key in merged:
        if key not in _MOVE_BASE_KEYS and key not in _NAMESPACES and key not in recovery_names:
            raise _fail(origin, key, "unknown key (not a move_base parameter, namespace or recovery behaviour)",
                        fallback)
    mb = _validate(MoveBaseSection, move_base_raw, "move_base", origin, fallback)
    if mb.base_global_planner not in ("navfn/NavfnROS", "global_planner/GlobalPlanner"):
        raise _fail(origin, "base_global_planner", f"'{mb.base_global_planner}' is not supported (navfn/NavfnROS)",
                    fallback)
    local = _validate(CostmapParams, merged.get("local_costmap"), "local_costmap", origin, fallback)
    glob = _validate(CostmapParams, merged.get("global_costmap"), "global_costmap", origin, fallback)
    navfn = _validate(NavfnSection, merged.get("NavfnROS"), "NavfnROS", origin, fallback)
    tp = _validate(TrajectoryPlannerSection, merged.get("TrajectoryPlannerROS"), "TrajectoryPlannerROS", origin,
                   fallback)
    if not local.rolling_window:
        raise _fail(origin, "local_costmap.rolling_window", "the local costmap must be a rolling window", fallback)
    local_cfg = _costmap_config(LocalCostmapSettings, local, "local_costmap", origin, fallback, local=True)
    global_cfg = _costmap_config(GlobalCostmapSettings, glob, "global_costmap", origin, fallback, local=False)
    rotate = RotateSettings(acc_lim_theta=tp.acc_lim_th, max_rotational_vel=tp.max_rotational_vel,
                            min_in_place_rotational_vel=tp.min_in_place_rotational_vel)
    recoveries = _recoveries(merged, mb, rotate, origin, fallback)
    overrides: dict[str, dict[str, Any]] = {}
    for section, kind in _PLANNER_SECTIONS.items():
        params = merged.get(section)
        if params is None:
            continue
        if not isinstance(params, dict):
            raise _fail(origin, section, "expected a mapping of planner parameters", fallback)
        _check_planner(kind, section, params, origin, fallback)
        overrides[kind] = dict(params)
    return MissionSettings(
        move_base=MoveBaseParams(controller_frequency_hz=mb.controller_frequency,
                                 planner_frequency_hz=mb.planner_frequency, planner_patience_s=mb.planner_patience,
                                 controller_patience_s=mb.controller_patience,
                                 oscillation_timeout_s=mb.oscillation_timeout,
                                 oscillation_distance_m=mb.oscillation_distance,
                                 recovery_behavior_enabled=mb.recovery_behavior_enabled,
                                 max_planning_retries=mb.max_planning_retries),
        local_costmap=local_cfg, global_costmap=global_cfg,
        global_planner=GlobalPlannerSettings(allow_unknown=navfn.allow_unknown),
        global_costmap_period_s=1.0 / glob.update_frequency if glob.update_frequency > 0 else 0.0,
        # what the observers see; publish_frequency 0 (costmap_2d: never) publishes every update here
        local_costmap_publish_period_s=1.0 / local.publish_frequency if local.publish_frequency > 0 else 0.0,
        recovery_behaviors=recoveries, conservative_reset_dist_m=mb.conservative_reset_dist,
        clearing_rotation_allowed=mb.clearing_rotation_allowed, planner_overrides=overrides,
        costmap_footprint=_footprint(local, "local_costmap", origin, fallback))


def _footprint(cm: CostmapParams, where: str, origin: Mapping[str, Path],
               fallback: Path) -> tuple[tuple[float, float], ...] | None:
    """Return the costmap's own ``footprint`` (None: the robot description's)."""
    fp = cm.footprint
    if fp is None:
        if cm.robot_radius is not None:
            raise _fail(origin, f"{where}.robot_radius", "circular robots are not supported: give a footprint",
                        fallback)
        return None
    if isinstance(fp, str):
        try:
            fp = yaml.safe_load(fp)
        except yaml.YAMLError as err:
            raise _fail(origin, f"{where}.footprint", f"not a list of points ({err})", fallback) from err
    try:
        from ctxnav.world.footprint import Footprint

        Footprint.from_points(fp)
    except (ValueError, TypeError) as err:
        raise _fail(origin, f"{where}.footprint", str(err), fallback) from err
    return tuple((float(x), float(y)) for x, y in fp)


def _costmap_config(cls: type, cm: CostmapParams, where: str, origin: Mapping[str, Path], fallback: Path, *,
                    local: bool) -> Any:
    """Translate costmap_2d parameters into our costmap config."""
    fields: dict[str, Any] = {"footprint_padding_m": cm.footprint_padding,
                              "track_unknown_space": cm.track_unknown_space}
    if local:
        fields.update(width_m=cm.width, height_m=cm.height, resolution=cm.resolution, use_static_layer=False)
    plugins = cm.layers()
    obstacles = [p for p in plugins if p.type in _OBSTACLE]
    inflations = [p for p in plugins if p.type in _INFLATION]
    if len(obstacles) > 1 or len(inflations) > 1:
        raise _fail(origin, f"{where}.plugins", "at most one obstacle and one inflation layer are supported",
                    fallback)
    for p in plugins:
        section = cm.section(p)
        if p.type in _STATIC and local:
            fields["use_static_layer"] = bool(section.enabled)
        elif p.type in _OBSTACLE:
            fields["use_obstacle_layer"] = bool(section.enabled)
            fields["obstacle_layer_name"] = p.name
            fields["footprint_clearing_enabled"] = section.footprint_clearing_enabled
            names = section.observation_sources.split()
            if len(names) > 1:
                raise _fail(origin, f"{where}.{p.name}.observation_sources", "one observation source is supported",
                            fallback)
            source = section.source(names[0]) if names else ObservationSource()
            if names and not (source.marking and source.clearing):
                raise _fail(origin, f"{where}.{p.name}.{names[0]}",
                            "the lidar source must both mark and clear (marking: true, clearing: true)", fallback)
            fields["inf_is_invalid"] = source.inf_is_invalid
            # costmap_2d's searchParam: the source, then the layer, then the costmap namespace
            for key in ("obstacle_range", "raytrace_range"):
                value = next((v for v in (getattr(source, key), getattr(section, key), getattr(cm, key))
                              if v is not None), None)
                if value is not None:
                    fields[f"{key}_m"] = value
        elif p.type in _INFLATION:
            if local:
                fields["use_inflation_layer"] = bool(section.enabled)
            fields["inflation_radius_m"] = section.inflation_radius
            fields["cost_scaling_factor"] = section.cost_scaling_factor
    if not obstacles and "use_obstacle_layer" in cls.model_fields:
        fields["use_obstacle_layer"] = False
    try:
        return cls(**fields)
    except ValidationError as err:
        loc, msg = first_error(err)
        raise _fail(origin, f"{where}.{loc}", msg, fallback) from err


def _recoveries(merged: Mapping[str, Any], mb: MoveBaseSection, rotate: RotateSettings,
                origin: Mapping[str, Path], fallback: Path) -> tuple[RecoverySpec, ...] | None:
    """Return the recovery list with each behaviour's own section applied (None: move_base's default list)."""
    entries = mb.recovery_behaviors
    if entries is None:
        defaults = [("conservative_reset", CLEAR_TYPE), ("rotate_recovery", ROTATE_TYPE),
                    ("aggressive_reset", CLEAR_TYPE), ("rotate_recovery", ROTATE_TYPE)]
        if not mb.clearing_rotation_allowed:
            defaults = [d for d in defaults if d[1] != ROTATE_TYPE]
        if not any(name in merged for name, _ in defaults):
            return None
        entries = [_RecoveryEntry(name=n, type=t) for n, t in defaults]
    names = [e.name for e in entries]
    if len(set(names)) != len(names):
        raise _fail(origin, "recovery_behaviors", f"names must be unique, got {names}", fallback)
    out = []
    for e in entries:
        if e.type not in RECOVERY_TYPES:
            raise _fail(origin, "recovery_behaviors", f"behaviour '{e.name}': type '{e.type}' is not supported "
                        f"(supported: {', '.join(RECOVERY_TYPES)})", fallback)
        if e.type == CLEAR_TYPE:
            sec = _validate(ClearSection, merged.get(e.name), e.name, origin, fallback)
            if sec.invert_area_to_clear:
                raise _fail(origin, f"{e.name}.invert_area_to_clear", "only false is supported", fallback)
            # move_base's default list gives the aggressive reset 4 × the circumscribed radius (None here)
            distance = sec.reset_distance
            if distance is None and e.name == "conservative_reset":
                distance = mb.conservative_reset_dist
            out.append(RecoverySpec(e.name, e.type, clear=ClearCostmapSettings(
                reset_distance_m=distance, layer_names=tuple(sec.layer_names))))
        else:
            sec = _validate(RotateSection, merged.get(e.name), e.name, origin, fallback)
            out.append(RecoverySpec(e.name, e.type, rotate=RotateSettings(
                sim_granularity_rad=sec.sim_granularity, acc_lim_theta=rotate.acc_lim_theta,
                max_rotational_vel=rotate.max_rotational_vel,
                min_in_place_rotational_vel=rotate.min_in_place_rotational_vel)))
    return tuple(out)


def _check_planner(kind: str, section: str, params: Mapping[str, Any], origin: Mapping[str, Path],
                   fallback: Path) -> None:
    """Validate a planner section against its typed config (errors name the file and the key)."""
    from ctxnav.nav.configs import PlannerConfiguration, planner_config

    try:
        planner_config(PlannerConfiguration(name=section, planner=kind, params=dict(params)))
    except ConfigError as err:
        msg = str(err)
        key = msg.split("field '", 1)[1].split("'", 1)[0] if "field '" in msg else ""
        detail = msg.split(":", 2)[-1].strip()
        raise _fail(origin, f"{section}.{key}" if key else section, detail, fallback) from err


def settings_from_args(files: Iterable[str | Path] | None) -> MissionSettings:
    """Return the settings of ``--nav-settings`` values (none given: the packaged paper settings)."""
    return load_nav_settings(list(files or []))
