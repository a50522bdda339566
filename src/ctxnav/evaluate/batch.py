"""Run an evaluation: plan its runs, reuse the finished ones, run the rest on a backend, write table and figure.

Layout of an evaluation directory::

    DIR/manifest.json                                         what was asked and what is done
    DIR/scenarios/<scenario_type>/scenario.yaml               the generated scenarios (+ map)
    DIR/runs/<config>/<scenario_type>/seed_<n>/summary.json   written last: a run with it is finished
    DIR/runs/<config>/<scenario_type>/seed_<n>/timeseries.parquet
    DIR/failures/<run_id>.json                                runs that raised, with the error
    DIR/table.csv, DIR/table.md, DIR/evaluate.png
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import pandas as pd
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from ctxnav.data.backends import Backend, LocalBackend
from ctxnav.data.campaign import (
    FAILURES,
    MANIFEST,
    RUNS,
    cached_scenario,
    ensure_corridor_scenario,
    ensure_store_scenario,
    record_failure,
    run_is_complete,
    versions,
)
from ctxnav.data.errors import DatasetError
from ctxnav.data.lock import output_lock
from ctxnav.data.outdir import check_output_dir, prepare_output_dir, remove_own_dir
from ctxnav.data.rundir import FIGURE as RUN_FIGURE
from ctxnav.data.rundir import SUMMARY, TIMESERIES, resolve_stack, write_json_atomic
from ctxnav.evaluate.errors import EvaluateError
from ctxnav.evaluate.metrics import run_metrics
from ctxnav.evaluate.score import reference_path_length_m
from ctxnav.evaluate.spec import EvaluateRequest, ScenarioSpec, Scoring
from ctxnav.evaluate.table import RunRecord, build_table, write_tables
from ctxnav.nav.configs import PlannerConfiguration, load_configurations

FORMAT = "ctxnav-evaluate/1"
FIGURE = "evaluate.png"


@dataclass(frozen=True, slots=True)
class EvaluationJob:
    """One run of an evaluation: a configuration on a scenario with a seed."""

    config: str
    scenario_type: str
    scenario_name: str
    family: str | None
    scenario_path: str
    seed: int
    out_dir: str
    config_files: tuple[str, ...] = ()
    figure: bool = False
    robot: str | None = None
    nav_settings: tuple[str, ...] = ()

    @property
    def run_dir(self) -> Path:
        """Directory of the run."""
        return Path(self.out_dir) / RUNS / self.config / self.scenario_type / f"seed_{self.seed}"

    @property
    def run_id(self) -> str:
        """Flat name of the run (for failure records)."""
        return f"{self.config}__{self.scenario_type}__seed_{self.seed}"

    def keys(self) -> dict[str, Any]:
        """Return the keys a finished run's summary must hold to be reused."""
        return {"config": self.config, "scenario": self.scenario_name, "env_type": self.scenario_type,
                "seed": self.seed}

    def stack_keys(self) -> dict[str, Any]:
        """Return the robot and nav-stack keys of the run (the digest changes with the files' contents)."""
        description, _ = resolve_stack(self.robot, self.nav_settings)
        return {"robot": description.name, "nav_settings": list(self.nav_settings),
                "stack_digest": stack_digest(self.robot, self.nav_settings)}


def stack_digest(robot: str | None, nav_settings: tuple[str, ...]) -> str:
    """Return a short digest of the resolved robot description and nav-stack settings."""
    description, settings = resolve_stack(robot, nav_settings)
    # repr of the frozen settings is deterministic: dataclasses, pydantic models, tuples and YAML-ordered dicts
    text = description.model_dump_json() + "\n" + repr(settings)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@lru_cache(maxsize=4)
def cached_configurations(config_files: tuple[str, ...]) -> dict[str, PlannerConfiguration]:
    """Load the configurations once per worker process."""
    return load_configurations(config_files)


def execute_evaluation_job(job: EvaluationJob) -> dict[str, Any]:
    """Run one job into its run directory (via a partial directory); never raises, returns a status record."""
    from ctxnav.data.rundir import RunRequest, execute_run_into

    root = Path(job.out_dir)
    try:
        configurations = cached_configurations(job.config_files)
        configuration = configurations[job.config]
        scenario = cached_scenario(job.scenario_path)
        # the parameters and the stack go into the summary so that a run is only reused with what it ran with
        keys = {"planner": configuration.planner, "config_params": dict(configuration.params), **job.stack_keys()}
        robot, nav = resolve_stack(job.robot, job.nav_settings)
        summary = execute_run_into(RunRequest(scenario=scenario, config=job.config, seed=job.seed, keys=keys,
                                              robot=robot, nav_settings=nav),
                                   job.run_dir, configurations=configurations, figure=job.figure)
        (root / FAILURES / f"{job.run_id}.json").unlink(missing_ok=True)
        return {"run_id": job.run_id, "ok": True, "outcome": summary["outcome"]}
    except Exception as err:  # a failing run is recorded and the evaluation goes on
        return record_failure(root, job.run_id, err, job.keys())


def check_run(job: EvaluationJob, configuration: PlannerConfiguration) -> tuple[bool, str | None]:
    """Return whether the job's finished run can be reused, and why not when a run directory is in the way."""
    where = job.run_dir
    if not where.exists():
        return False, None
    try:
        if not run_is_complete(where):
            return False, f"{where}: the run has no {SUMMARY}"
    except DatasetError as err:  # names the directory already
        return False, str(err)
    summary = json.loads((where / SUMMARY).read_text())
    for key, value in job.keys().items():
        if summary.get(key) != value:
            return False, f"{where}: the run's summary has {key}={summary.get(key)!r}, not {value!r}"
    if summary.get("config_params", dict(configuration.params)) != dict(configuration.params):
        return False, f"{where}: the run used other parameters of {job.config}"
    stack = job.stack_keys()
    # runs written before the stack was recorded ran the default robot and settings
    default = EvaluationJob(**{**_fields(job), "robot": None, "nav_settings": ()}).stack_keys()
    for key, value in stack.items():
        if summary.get(key, default[key]) != value:
            return False, (f"{where}: the run used another robot or nav-stack settings ({key}="
                           f"{summary.get(key, default[key])!r}, not {value!r})")
    if job.figure and not (where / RUN_FIGURE).exists():
        # the figure is drawn from the mission's own result (its obstacles), so the mission runs again
        return False, f"{where}: the run has no {RUN_FIGURE} (asked for with --figures)"
    return True, None


def _fields(job: EvaluationJob) -> dict[str, Any]:
    """Return the job's fields as a dict (slots dataclasses have no ``__dict__``)."""
    return {name: getattr(job, name) for name in job.__dataclass_fields__}


def _scenario_paths(root: Path, scenarios: Sequence[ScenarioSpec]) -> dict[str, Path]:
    """Write the generated scenarios into ``DIR/scenarios`` and return every scenario's YAML by type."""
    paths: dict[str, Path] = {}
    for spec in scenarios:
        if spec.kind == "store":
            assert spec.mission is not None
            path = ensure_store_scenario(root, spec.mission)
        elif spec.kind == "corridor":
            assert spec.width_m is not None and spec.clutter_m2 is not None
            path = ensure_corridor_scenario(root, spec.width_m, spec.clutter_m2)
        else:
            assert spec.path is not None
            path = spec.path.resolve()
        loaded = cached_scenario(str(path))
        if loaded.env_type != spec.scenario_type:  # a hand-edited generated scenario
            raise EvaluateError(f"{path}: env_type is {loaded.env_type!r}, expected {spec.scenario_type!r} "
                                "(delete the file to have it written again)")
        paths[spec.scenario_type] = path
    return paths


def plan_jobs(root: Path, request: EvaluateRequest) -> list[EvaluationJob]:
    """Write the generated scenarios and return the evaluation's jobs in a fixed order."""
    paths = _scenario_paths(root, request.scenarios)
    names = {t: cached_scenario(str(p)).name for t, p in paths.items()}
    return [EvaluationJob(config, spec.scenario_type, names[spec.scenario_type], spec.family,
                          str(paths[spec.scenario_type]), seed, str(root), request.config_files, request.figures,
                          request.robot, request.nav_settings)
            for config in request.configs for spec in request.scenarios for seed in request.seeds]


def check_out_dir(root: Path) -> None:
    """Refuse an output directory that is a file or holds something other than an evaluation.

    Raises:
        EvaluateError: ``root`` is a file, or its manifest is of another format.
    """
    if root.exists() and not root.is_dir():
        raise EvaluateError(f"--out: {root} is a file (give a directory)")
    path = root / MANIFEST
    if not path.exists():
        return
    try:
        fmt = json.loads(path.read_text()).get("format")
    except (OSError, ValueError, AttributeError) as err:
        raise EvaluateError(f"--out: {path} is not a readable manifest (use a new --out)") from err
    if fmt != FORMAT:
        raise EvaluateError(f"--out: {root} holds {fmt or 'something else'}, not an evaluation (use a new --out)")


def write_manifest(root: Path, request: EvaluateRequest, asked: Mapping[str, Any], jobs: Sequence[EvaluationJob],
                   status: Mapping[str, Any]) -> None:
    """Write the manifest: what was asked, what it resolved to, the versions and what is done."""
    paths = {j.scenario_type: Path(j.scenario_path) for j in jobs}
    scenarios = [{"scenario_type": spec.scenario_type, "source": spec.source,
                  "path": _relative(paths[spec.scenario_type], root)} for spec in request.scenarios]
    manifest = {"format": FORMAT, "asked": dict(asked),
                "resolved": {"configs": list(request.configs), "scenarios": scenarios, "seeds": list(request.seeds),
                             "config_files": list(request.config_files), "figures": request.figures,
                             "robot": resolve_stack(request.robot, request.nav_settings)[0].name,
                             "nav_settings": list(request.nav_settings),
                             "stack_digest": stack_digest(request.robot, request.nav_settings),
                             "scoring": dataclasses.asdict(request.scoring)},
                "versions": versions(), "status": dict(status)}
    write_json_atomic(manifest, root / MANIFEST)


def _relative(path: Path, root: Path) -> str:
    """Return ``path`` relative to ``root`` when it lies inside it (the directory may be moved), else as is."""
    return os.path.relpath(path, root) if path.is_relative_to(root) else str(path)


def reference_time_s(job: EvaluationJob, scoring: Scoring) -> float:
    """Return the run's T_opt: its scenario's reference path length over the reference speed (NaN if none)."""
    description, _ = resolve_stack(job.robot, job.nav_settings)
    speed = scoring.speed_mps if scoring.speed_mps is not None else description.limits.max_vel_x
    length = _reference_length(job.scenario_path, scoring.path, job.robot, job.nav_settings)
    return length / speed


@lru_cache(maxsize=256)
def _reference_length(scenario_path: str, kind: str, robot: str | None, nav_settings: tuple[str, ...]) -> float:
    """Return a scenario's reference path length for a robot (computed once per scenario)."""
    description, _ = resolve_stack(robot, nav_settings)
    return reference_path_length_m(cached_scenario(scenario_path), description.polygon, kind)  # type: ignore[arg-type]


def read_records(jobs: Sequence[EvaluationJob], configurations: Mapping[str, PlannerConfiguration],
                 scoring: Scoring | None = None) -> list[RunRecord]:
    """Return the figures of every finished run of the jobs (runs that failed are left out)."""
    scoring = scoring or Scoring()
    records = []
    for job in jobs:
        summary_path = job.run_dir / SUMMARY
        if not summary_path.exists():
            continue
        summary = json.loads(summary_path.read_text())
        frame = pd.read_parquet(job.run_dir / TIMESERIES)
        configuration = configurations[job.config]
        # the speed share is of the speed the run was allowed: a settings file's planner section overrides
        overrides = resolve_stack(job.robot, job.nav_settings)[1].planner_overrides.get(configuration.planner, {})
        effective = dataclasses.replace(configuration, params={**configuration.params, **overrides})
        records.append(RunRecord(config=job.config, planner=configuration.planner, scenario_type=job.scenario_type,
                                 family=job.family, seed=job.seed,
                                 metrics=run_metrics(frame, summary, max_vel_x(effective), clock=scoring.clock,
                                                     t_opt_s=reference_time_s(job, scoring))))
    return records


def max_vel_x(configuration: PlannerConfiguration) -> float:
    """Return the configuration's ``max_vel_x`` (its planner's default when the file does not set it)."""
    if "max_vel_x" in configuration.params:
        return float(configuration.params["max_vel_x"])
    from ctxnav.nav.configs import planner_config

    value = getattr(planner_config(configuration), "max_vel_x", math.nan)
    return float(value)


@dataclass(frozen=True)
class EvaluateReport:
    """What an evaluation call did, and its table."""

    total: int
    reused: int
    ran: int
    failed: int
    table: pd.DataFrame
    out_dir: Path
    failures: list[dict[str, Any]] = field(default_factory=list)
    wall_time_s: float = 0.0


def run_evaluation(out_dir: str | Path, request: EvaluateRequest, *, backend: Backend | None = None,
                   asked: Mapping[str, Any] | None = None, progress: bool = True,
                   warn: Callable[[str], None] = print) -> EvaluateReport:
    """Run (or resume) an evaluation into ``out_dir``; write table.csv, table.md, evaluate.png and the manifest.

    Raises:
        EvaluateError: the output directory cannot hold an evaluation.
        ConfigError: a configuration file does not load.
    """
    t0 = time.perf_counter()
    root = Path(out_dir).absolute()
    check_out_dir(root)
    check_output_dir(root, "evaluate")
    configurations = load_configurations(request.config_files)
    root = prepare_output_dir(root, "evaluate")
    with output_lock(root):  # a second evaluate on the same directory exits naming this one
        jobs = plan_jobs(root, request)
        todo: list[EvaluationJob] = []
        for job in jobs:
            reuse, reason = check_run(job, configurations[job.config])
            if reason is not None:
                warn(f"{reason}; it will be run again")
                remove_own_dir(job.run_dir, "run")
            if not reuse:
                todo.append(job)
        asked = dict(asked or {})
        reused = len(jobs) - len(todo)
        write_manifest(root, request, asked, jobs, {"total": len(jobs), "done": reused, "failed": 0,
                                                    "complete": not todo})
        failures: list[dict[str, Any]] = []
        columns = (TextColumn("[bold]evaluate"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("{task.fields[reused]} reused · [red]{task.fields[failed]} failed"), TimeElapsedColumn(),
                   TextColumn("ETA"), TimeRemainingColumn(), TextColumn("{task.fields[last]}"))
        with Progress(*columns, disable=not progress) as bar:
            task = bar.add_task("runs", total=len(jobs), completed=reused, reused=reused, failed=0, last="")

            def on_done(record: dict[str, Any]) -> None:
                if not record["ok"]:
                    failures.append(record)
                    warn(f"run {record['run_id']} failed: {record['error']}")
                last = f"{record['run_id']}: {record.get('outcome', 'failed')}"
                bar.update(task, advance=1, failed=len(failures), last=last)

            (backend or LocalBackend()).run(execute_evaluation_job, todo, on_done)
        table = build_table(read_records(jobs, configurations, request.scoring))
        write_tables(table, root, note=request.scoring.describe())
        if len(table):
            from ctxnav.evaluate.plot import save_evaluation_figure

            save_evaluation_figure(table, root / FIGURE)
        else:  # every run failed: no figure rather than one of an earlier call
            (root / FIGURE).unlink(missing_ok=True)
        write_manifest(root, request, asked, jobs, {"total": len(jobs), "done": len(jobs) - len(failures),
                                                    "failed": len(failures), "complete": not failures,
                                                    "failed_runs": sorted(f["run_id"] for f in failures)})
        return EvaluateReport(total=len(jobs), reused=reused, ran=len(todo) - len(failures), failed=len(failures),
                              table=table, out_dir=root, failures=failures, wall_time_s=time.perf_counter() - t0)
