"""What an evaluation runs: configurations, scenarios and seeds, parsed from the command line's strings."""

from __future__ import annotations

import glob
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from ctxnav.data.campaign import CorridorMatrix
from ctxnav.evaluate.errors import EvaluateError
from ctxnav.evaluate.score import Clock, PathKind
from ctxnav.nav.configs import PlannerConfiguration
from ctxnav.world.corridor import corridor_env_type

ALL = "all"
FAMILIES = ("store", "corridor")
STORE_MISSIONS = (1, 2, 3)
MAX_SEEDS = 10_000  # a typo like 0-10000000 should fail at once, not plan ten million runs
SCENARIO_HINT = "use store, store:N, corridor, corridor:wW_CC, a scenario YAML, a folder or a glob of them"
MAX_FILES = 10_000  # scenario files one folder or glob may stand for
_SEED_RANGE = re.compile(r"^(\d+)-(\d+)$")
_CORRIDOR = re.compile(r"^w(\d+(?:\.\d+)?)_C(\d+(?:\.\d+)?)$")
_TYPE_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")

ScenarioKind = Literal["store", "corridor", "file"]


@dataclass(frozen=True, slots=True)
class ScenarioSpec:
    """One scenario of an evaluation: its type (the table's row key) and how to get its YAML."""

    scenario_type: str
    kind: ScenarioKind
    source: str  # the command-line string it came from
    mission: int | None = None
    width_m: float | None = None
    clutter_m2: float | None = None
    path: Path | None = None
    group: str | None = None  # the folder or glob a scenario file came from

    @property
    def family(self) -> str | None:
        """The family whose aggregated row pools this scenario's runs: store, corridor, the folder or glob a
        scenario file came from, or None for a scenario file named alone."""
        return self.group if self.kind == "file" else self.kind


@dataclass(frozen=True)
class Scoring:
    """How runs are timed and scored: the clock, and the reference path and speed of T_opt."""

    clock: Clock = "start"
    path: PathKind = "planned"
    speed_mps: float | None = None  # None: the robot's max_vel_x

    def describe(self) -> str:
        """Return one sentence on the clock and T_opt for the table's header."""
        clock = "from the first motion (0.1 m from the start)" if self.clock == "first_motion" else "from the start"
        speed = f"{self.speed_mps:g} m/s" if self.speed_mps is not None else "the robot's max_vel_x"
        return f"Times run {clock}; T_opt is the {self.path} reference path over {speed}."


def parse_scoring(clock: str, path: str, speed_mps: float | None) -> Scoring:
    """Return the scoring options.

    Raises:
        EvaluateError: an unknown clock or path kind, or a speed that is not a finite positive number.
    """
    if clock not in ("start", "first_motion"):
        raise EvaluateError(f"--clock: {clock!r} is not a clock (use start or first_motion)")
    if path not in ("planned", "straight"):
        raise EvaluateError(f"--score-path: {path!r} is not a reference path (use planned or straight)")
    if speed_mps is not None and not (math.isfinite(speed_mps) and speed_mps > 0):
        raise EvaluateError(f"--score-speed: must be a finite speed > 0 m/s, got {speed_mps}")
    return Scoring(clock=clock, path=path, speed_mps=speed_mps)  # type: ignore[arg-type]


@dataclass(frozen=True)
class EvaluateRequest:
    """A parsed evaluation: what runs, plus the strings it was asked with (for the manifest)."""

    configs: tuple[str, ...]
    scenarios: tuple[ScenarioSpec, ...]
    seeds: tuple[int, ...]
    config_files: tuple[str, ...] = ()
    figures: bool = False
    robot: str | None = None  # a packaged robot's name or a robot YAML (None: the Boxer)
    nav_settings: tuple[str, ...] = ()  # nav-stack YAMLs merged in order (none: the packaged paper settings)
    scoring: Scoring = field(default_factory=Scoring)


def parse_configs(text: str, configurations: Mapping[str, PlannerConfiguration]) -> tuple[str, ...]:
    """Return the sorted configuration names of ``all``, a planner kind (``dwa``, ``teb``) or NAME,NAME,...

    Raises:
        EvaluateError: an empty item or an unknown name.
    """
    kinds = sorted({c.planner for c in configurations.values()})
    chosen: set[str] = set()
    for item in (part.strip() for part in text.split(",")):
        if item == ALL:
            chosen |= set(configurations)
        elif item in kinds:
            chosen |= {name for name, c in configurations.items() if c.planner == item}
        elif item in configurations:
            chosen.add(item)
        elif not item:
            raise EvaluateError(f"--configs: empty name in {text!r} (separate names with single commas)")
        else:
            raise EvaluateError(f"--configs: unknown configuration {item!r} (use {', '.join([ALL, *kinds])} "
                                "or names listed by ctxnav configs)")
    return tuple(sorted(chosen))


def parse_seeds(text: str) -> tuple[int, ...]:
    """Return the sorted seeds of ``0-4``, ``0,3,7`` or a mix such as ``0-2,9``.

    Raises:
        EvaluateError: a negative seed, a range that runs backwards, something that is not a seed, or more
            than ``MAX_SEEDS`` seeds.
    """
    seeds: set[int] = set()
    for item in (part.strip() for part in text.split(",")):
        match = _SEED_RANGE.match(item)
        if item.isdigit():
            seeds.add(int(item))
        elif match:
            lo, hi = int(match.group(1)), int(match.group(2))
            if lo > hi:
                raise EvaluateError(f"--seeds: range {item!r} runs backwards (write the smaller seed first, "
                                    f"e.g. {hi}-{lo})")
            if hi - lo >= MAX_SEEDS:
                raise EvaluateError(f"--seeds: range {item!r} has {hi - lo + 1} seeds (at most {MAX_SEEDS})")
            seeds.update(range(lo, hi + 1))
        elif item.startswith("-") and item[1:].replace("-", "").isdigit():
            raise EvaluateError(f"--seeds: negative seed in {item!r} (seeds are integers ≥ 0)")
        else:
            raise EvaluateError(f"--seeds: {item!r} is not a seed (write seeds as 0-4 or 0,3,7)")
        if len(seeds) > MAX_SEEDS:
            raise EvaluateError(f"--seeds: more than {MAX_SEEDS} seeds (evaluate fewer at a time)")
    return tuple(sorted(seeds))


def parse_workers(workers: int | None) -> int | None:
    """Return the worker count (None: one per core).

    Raises:
        EvaluateError: fewer than one worker.
    """
    if workers is not None and workers < 1:
        raise EvaluateError(f"--workers: must be at least 1, got {workers} (leave it out to use every core)")
    return workers


def parse_scenarios(specs: Sequence[str]) -> tuple[ScenarioSpec, ...]:
    """Return the scenarios of ``store``, ``store:N``, ``corridor``, ``corridor:wW_CC``, YAML paths, folders or
    globs of YAML files, in order.

    A scenario asked for twice is kept once.

    Raises:
        EvaluateError: an unknown spec, a missing file, or two different scenarios of one type.
        ScenarioError: a scenario YAML that does not load (the message names the file and field).
    """
    if not specs:
        raise EvaluateError(f"--scenarios: nothing to evaluate ({SCENARIO_HINT})")
    out: dict[str, ScenarioSpec] = {}
    for text in specs:
        for spec in _parse_scenario(text.strip()):
            known = out.get(spec.scenario_type)
            if known is None:
                out[spec.scenario_type] = spec
            elif _identity(known) != _identity(spec):
                raise EvaluateError(f"--scenarios: {_shown(known)!r} and {_shown(spec)!r} are both of scenario type "
                                    f"{spec.scenario_type!r} (give each scenario file its own env_type)")
    return tuple(out.values())


def _shown(spec: ScenarioSpec) -> str:
    """Return how an error names a scenario: its file, or the string it came from."""
    return str(spec.path) if spec.path is not None else spec.source


def _identity(spec: ScenarioSpec) -> tuple[object, ...]:
    """Return what makes two scenario specs the same scenario."""
    path = spec.path.resolve() if spec.path is not None else None
    return spec.kind, spec.mission, spec.width_m, spec.clutter_m2, path


def _parse_scenario(text: str) -> list[ScenarioSpec]:
    """Return the scenarios one command-line string stands for."""
    family, _, detail = text.partition(":")
    if text == "store":
        return [_store(m, text) for m in STORE_MISSIONS]
    if family == "store" and not _looks_like_file(text):
        if not detail.isdigit() or int(detail) not in STORE_MISSIONS:
            raise EvaluateError(f"--scenarios: no store mission {detail!r} in {text!r} (use store:1, store:2 or "
                                "store:3)")
        return [_store(int(detail), text)]
    if text == "corridor":
        # the training corridors of the data campaign
        matrix = CorridorMatrix()
        return [_corridor(w, c, text) for w in matrix.widths for c in matrix.clutters]
    if family == "corridor" and not _looks_like_file(text):
        match = _CORRIDOR.match(detail)
        if match is None:
            raise EvaluateError(f"--scenarios: {text!r} is not a corridor type (write corridor:w3_C4 for width "
                                "3 m and 4 m² per obstacle)")
        width, clutter = float(match.group(1)), float(match.group(2))
        if width <= 0.6 or clutter <= 0:
            raise EvaluateError(f"--scenarios: {text!r}: the width must be > 0.6 m and the clutter > 0 m² "
                                "(e.g. corridor:w3_C4)")
        from ctxnav.world.corridor import check_corridor
        from ctxnav.world.errors import ScenarioError

        try:
            check_corridor(width, clutter)  # a clutter like C0.0000001 asks for more obstacles than fit
        except ScenarioError as err:
            raise EvaluateError(f"--scenarios: {text!r}: {str(err).removeprefix('--clutter: ')}") from None
        return [_corridor(width, clutter, text)]
    if Path(text).is_dir() or glob.has_magic(text):
        # the folder's name (or the glob) names the row that pools its scenarios
        group = Path(text).name if Path(text).is_dir() else text
        specs = [_scenario_file(str(p), source=text, group=group) for p in _scenario_files(text)]
        if any(spec.scenario_type == group for spec in specs) or group in FAMILIES:
            raise EvaluateError(f"--scenarios: {text}: the folder's name {group!r} is also a scenario type (rename "
                                "the folder)")
        return specs
    if _looks_like_file(text):
        return [_scenario_file(text)]
    raise EvaluateError(f"--scenarios: unknown scenario {text!r} ({SCENARIO_HINT})")


def _looks_like_file(text: str) -> bool:
    """Return whether a spec names a file rather than a generated scenario."""
    return text.endswith((".yaml", ".yml")) or "/" in text or Path(text).is_file()


def _scenario_files(text: str) -> list[Path]:
    """Return the scenario YAMLs of a folder (searched recursively) or a glob, sorted; map YAMLs are left out.

    Raises:
        EvaluateError: no scenario file, or more than ``MAX_FILES``.
    """
    if Path(text).is_dir():
        candidates = [p for p in Path(text).rglob("*") if p.suffix in (".yaml", ".yml")]
    else:
        candidates = [Path(p) for p in glob.glob(text, recursive=True)]
    files = sorted(p for p in candidates if p.is_file() and _is_scenario_yaml(p))
    if not files:
        raise EvaluateError(f"--scenarios: {text}: no scenario YAML there (a scenario file has version, map, start "
                            "and goal)")
    if len(files) > MAX_FILES:
        raise EvaluateError(f"--scenarios: {text}: {len(files)} scenario files (at most {MAX_FILES} at a time)")
    return files


def _is_scenario_yaml(path: Path) -> bool:
    """Return whether a YAML file looks like a scenario (not a map_server map or another file)."""
    import yaml

    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return path.name in ("scenario.yaml", "scenario.yml")  # a broken scenario gets its own error later
    return isinstance(data, dict) and {"version", "map", "start", "goal"} <= set(data)


def _store(mission: int, source: str) -> ScenarioSpec:
    """Return the spec of a store mission."""
    return ScenarioSpec(scenario_type=f"store_m{mission}", kind="store", source=source, mission=mission)


def _corridor(width: float, clutter: float, source: str) -> ScenarioSpec:
    """Return the spec of a corridor type."""
    return ScenarioSpec(scenario_type=corridor_env_type(width, clutter), kind="corridor", source=source,
                        width_m=width, clutter_m2=clutter)


def _scenario_file(text: str, source: str | None = None, group: str | None = None) -> ScenarioSpec:
    """Return the spec of a scenario YAML; its type is its env_type, or its name.

    Raises:
        EvaluateError: a missing file, or a type that cannot name a run directory or is reserved.
        ScenarioError: the file does not load.
    """
    from ctxnav.world.scenario import load_scenario

    path = Path(text)
    if not path.is_file():
        raise EvaluateError(f"--scenarios: {text}: no such scenario file (check the path, or use store, store:N, "
                            "corridor or corridor:wW_CC)")
    scenario_type = load_scenario(path).env_type
    if not _TYPE_NAME.match(scenario_type):
        raise EvaluateError(f"{text}: scenario type {scenario_type!r} cannot name a directory (set env_type to "
                            "letters, digits, '_', '.' or '-')")
    if scenario_type in FAMILIES:
        raise EvaluateError(f"{text}: scenario type {scenario_type!r} is the name of an aggregated row (set "
                            "env_type to another name)")
    return ScenarioSpec(scenario_type=scenario_type, kind="file", source=source or text, path=path, group=group)
