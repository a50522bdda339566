"""The paper's experiment: store missions × systems × seeded runs, table and bar plots."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from ctxnav.data.backends import Backend, LocalBackend
from ctxnav.data.campaign import run_is_complete
from ctxnav.data.errors import DatasetError
from ctxnav.data.lock import output_lock
from ctxnav.data.outdir import check_output_dir, prepare_output_dir
from ctxnav.data.rundir import SUMMARY
from ctxnav.errors import WriteError
from ctxnav.experiments.diagnosis import DIAGNOSTIC_METRICS, execution_windows, run_diagnostics

PAPER = "paper"
SEEDED = "seeded"
PROTOCOLS = (PAPER, SEEDED)
PAPER_SYSTEMS = ("fixed:dwa_v2_a1_b0", "fixed:dwa_v1_a0_b0", "mros", "mros_qm")
DEFAULT_SYSTEMS = PAPER_SYSTEMS
BASELINES = ("random", "oracle")
ALL_SYSTEMS = (*PAPER_SYSTEMS, *BASELINES)
LAYOUT_SEED = 100  # the paper protocol's one layout per mission; the seeded protocol's first seed
RESULT_COLUMNS = ("protocol", "run", "mission", "system", "seed", "config", "outcome", "time_to_completion_s",
                  "avg_safety", "min_safety", "time_below_threshold_s", "adaptations", "contacts", "execution_s",
                  "pp_time_to_completion_s", "pp_avg_safety", "pp_time_below_threshold_s", *DIAGNOSTIC_METRICS)
METRICS = ("time_to_completion_s", "avg_safety", "min_safety", "time_below_threshold_s", "adaptations")
PP_METRICS = ("pp_time_to_completion_s", "pp_avg_safety", "pp_time_below_threshold_s")


class ProtocolSettings(BaseModel):
    """How an experiment is run: layouts, runs, which runs are averaged, and how MROS executes.

    ``paper``: one obstacle layout per mission (seed ``LAYOUT_SEED``) shared by every system and run, 5
    runs of which runs 1-4 are averaged, the relaunch executor, a 0.6 s reasoning period. ``seeded``: run k
    uses seed ``LAYOUT_SEED + k`` (its own layout, the same for every system), every run averaged, the hot
    swap, a 1 s reasoning period. ``docs/protocol.md`` describes both.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: Literal["paper", "seeded"]
    runs: int = Field(ge=1)
    executor: Literal["hot", "relaunch"]
    reasoning_period_s: float = Field(gt=0.0)
    relaunch_s: float = Field(2.0, ge=0.0)
    reconfiguration_delay_s: float = Field(0.0, ge=0.0)

    @property
    def shared_layout(self) -> bool:
        """Return whether every run of a mission uses the same layout."""
        return self.name == PAPER

    def seed(self, run: int) -> int:
        """Return the simulator seed (layout and sensor noise) of run ``run``."""
        return LAYOUT_SEED if self.shared_layout else LAYOUT_SEED + run

    def averaged(self, run: int) -> bool:
        """Return whether run ``run`` enters the averages (the paper protocol drops its first run)."""
        return run >= 1 if self.name == PAPER else True


def protocol_settings(name: str, *, runs: int | None = None, relaunch_s: float | None = None,
                      reconfiguration_delay_s: float = 0.0) -> ProtocolSettings:
    """Return a protocol's settings; ``runs`` and ``relaunch_s`` override its defaults.

    Raises:
        ExperimentError: an unknown protocol, fewer than 2 runs for the paper protocol (run 0 is dropped),
            fewer than 1 run, or a relaunch time that is negative or not finite.
    """
    from ctxnav.adapt.mapek import DEFAULT_RELAUNCH_S, PAPER_REASONING_PERIOD_S
    from ctxnav.experiments.errors import ExperimentError

    relaunch = DEFAULT_RELAUNCH_S if relaunch_s is None else relaunch_s
    if not (math.isfinite(relaunch) and relaunch >= 0.0):
        raise ExperimentError(f"--relaunch-time: {relaunch!r} is not a finite number >= 0 s (give the seconds the "
                              "robot is held per relaunch)")
    if name == PAPER:
        n = 5 if runs is None else runs
        if n < 2:
            raise ExperimentError(f"--runs: the paper protocol averages runs 1-{n - 1} and drops run 0, so it needs "
                                  f"at least 2 runs, got {n} (give --runs 2 or more, or omit it for 5)")
        return ProtocolSettings(name=PAPER, runs=n, executor="relaunch", reasoning_period_s=PAPER_REASONING_PERIOD_S,
                                relaunch_s=relaunch, reconfiguration_delay_s=reconfiguration_delay_s)
    if name == SEEDED:
        n = 4 if runs is None else runs
        if n < 1:
            raise ExperimentError(f"--runs: {n} is less than 1 (give at least one run)")
        return ProtocolSettings(name=SEEDED, runs=n, executor="hot", reasoning_period_s=1.0, relaunch_s=relaunch,
                                reconfiguration_delay_s=reconfiguration_delay_s)
    raise ExperimentError(f"--protocol: unknown protocol '{name}' (valid: {', '.join(PROTOCOLS)})")


@dataclass(frozen=True, slots=True)
class ExperimentJob:
    """One run of the experiment: a store mission, a system, a seed and a run index under a protocol."""

    mission: int
    system: str
    seed: int
    scenario_path: str
    models_dir: str | None
    out_dir: str
    reconfiguration_delay_s: float = 0.0
    robot: str | None = None  # a packaged robot's name or a robot YAML (None: the Boxer)
    nav_settings: tuple[str, ...] = ()  # nav-stack YAMLs merged in order (none: paper.yaml)
    allow_partial_models: bool = False  # mros_qm: designs without a loadable model keep their static estimate
    fingerprint: str = ""  # digest of the run's inputs; a finished run with another digest is run again
    protocol: str = SEEDED
    run: int = 0  # the run's index (seeds the random baseline's draws)
    executor: str = "hot"
    reasoning_period_s: float = 1.0
    relaunch_s: float = 2.0
    config: str | None = None  # the oracle's configuration, chosen in hindsight

    @property
    def run_id(self) -> str:
        """Directory name of the run (one directory serves every run of a deterministic system on one layout)."""
        from ctxnav.adapt.systems import is_stochastic, parse_system

        name = self.system.replace(":", "-")
        # a fixed configuration's run depends on the seed alone, so both protocols share it
        if self.protocol == SEEDED or parse_system(self.system).kind == "fixed":
            return f"m{self.mission}__{name}__s{self.seed}"
        suffix = f"__r{self.run}" if is_stochastic(self.system) else ""
        return f"{self.protocol}__m{self.mission}__{name}__layout{self.seed}{suffix}"


def load_knowledge_models(models_dir: str | Path, configs: Sequence[str], *, allow_partial: bool = False,
                          warn: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Return configuration -> quality model for every configuration the knowledge base uses.

    Each configuration needs ``<config>.json`` in ``models_dir`` that loads (valid JSON, schema, finite
    numbers, its own configuration name). With ``allow_partial`` a file that does not load is a warning and
    the configuration is left out (its design runs on its static estimate).

    Raises:
        ModelFileError: a configuration's model file is missing or does not load (naming the file), and
            ``allow_partial`` is False.
    """
    from ctxnav.models.errors import ModelFileError
    from ctxnav.models.modelfile import build_model, read_model_file

    models: dict[str, Any] = {}
    for config in configs:
        path = Path(models_dir) / f"{config}.json"
        try:
            if not path.is_file():
                raise ModelFileError(f"{path}: model file does not exist")
            models[config] = build_model(read_model_file(path))
        except ModelFileError as err:
            if not allow_partial:
                raise ModelFileError(f"{err} (mros_qm needs a model for every configuration of the knowledge "
                                     f"base: run ctxnav train again, or pass --allow-partial-models)") from None
            if warn is not None:
                warn(f"{err}; design '{config}' runs on its static estimate (--allow-partial-models)")
    return models


def experiment_seeds(runs: int, base: int = 100) -> list[int]:
    """Return the seeds every system runs with (the same obstacle draws for every system)."""
    return [base + k for k in range(runs)]


def supervisor_factory(job: ExperimentJob) -> Callable[[], Any]:
    """Return a factory of the job's supervisor (built inside the worker process)."""
    from ctxnav.adapt.knowledge import KnowledgeBase
    from ctxnav.adapt.mapek import MetacontrollerSettings
    from ctxnav.adapt.systems import make_supervisor, start_config

    models: dict[str, Any] | None = None
    estimates: dict[str, Any] = {}
    if job.models_dir:
        from ctxnav.models import load_estimates

        estimates = load_estimates(job.models_dir)
        if job.system == "mros_qm":
            models = load_knowledge_models(job.models_dir, list(estimates), allow_partial=job.allow_partial_models)
    knowledge = KnowledgeBase.from_estimates(estimates) if estimates else None
    settings = MetacontrollerSettings(reconfiguration_delay_s=job.reconfiguration_delay_s, executor=job.executor,
                                      reasoning_period_s=job.reasoning_period_s, relaunch_s=job.relaunch_s)

    def factory():
        if knowledge is None:
            return None
        return make_supervisor(job.system, knowledge=knowledge, models=models, start_config=start_config(job.system),
                               settings=settings, allow_partial_models=job.allow_partial_models,
                               seed=(job.seed, job.run))

    return factory


def check_knowledge(models_dir: str | Path, systems: Sequence[str]) -> list[str]:
    """Return the knowledge base's designs after checking that the systems can run on it.

    Raises:
        ExperimentError: ``estimates.json`` lacks the design an adaptive system starts with, or names a
            configuration ctxnav does not know.
        ModelFileError: ``estimates.json`` is missing or does not load.
    """
    from ctxnav.adapt.systems import DEFAULT_START_CONFIG, parse_system
    from ctxnav.experiments.errors import ExperimentError
    from ctxnav.models import load_estimates
    from ctxnav.nav.configs import load_configurations

    path = Path(models_dir) / "estimates.json"
    designs = list(load_estimates(models_dir))
    adaptive = [s for s in systems if parse_system(s).kind in ("mros", "mros_qm", "random")]
    if adaptive and DEFAULT_START_CONFIG not in designs:
        raise ExperimentError(f"{path}: the knowledge base has no design '{DEFAULT_START_CONFIG}', the configuration "
                              f"{', '.join(adaptive)} start with (known: {', '.join(designs) or 'none'}; train on a "
                              f"campaign that ran {DEFAULT_START_CONFIG})")
    unknown = sorted(set(designs) - set(load_configurations()))
    if unknown:
        raise ExperimentError(f"{path}: designs {', '.join(unknown)} are not configurations ctxnav knows (train on "
                              f"a campaign of the packaged configurations)")
    return designs


def check_paper_models(models_dir: str | Path, designs: Sequence[str]) -> None:
    """Check that every model file of the knowledge base is of the paper's family (the paper protocol's models).

    Raises:
        ExperimentError: a model file of another family (naming it).
    """
    from ctxnav.experiments.errors import ExperimentError
    from ctxnav.models.estimators import PAPER_FAMILY
    from ctxnav.models.modelfile import read_model_file

    for config in designs:
        path = Path(models_dir) / f"{config}.json"
        if not path.is_file():
            continue  # load_knowledge_models names a missing file
        family = read_model_file(path).family
        if family != PAPER_FAMILY:
            raise ExperimentError(f"{path}: model family '{family}', but the paper protocol runs the paper's family "
                                  f"(train with --family paper, or run --protocol seeded)")


def _with_fingerprints(jobs: Sequence[ExperimentJob]) -> list[ExperimentJob]:
    """Return the jobs with the digest of their inputs: models, configurations, robot, nav settings, scenario."""
    from dataclasses import replace

    from ctxnav.adapt.systems import is_stochastic, parse_system
    from ctxnav.data.rundir import file_digest, inputs_fingerprint, resolve_stack
    from ctxnav.nav.configs import load_configurations

    configurations = {name: (c.planner, dict(c.params)) for name, c in sorted(load_configurations().items())}
    models: dict[str | None, str] = {None: ""}
    scenarios: dict[str, str] = {}
    out = []
    for job in jobs:
        if job.models_dir not in models:
            models[job.models_dir] = file_digest(*sorted(Path(job.models_dir).glob("*.json")))
        if job.scenario_path not in scenarios:
            scenario = Path(job.scenario_path)
            scenarios[job.scenario_path] = file_digest(scenario, *sorted(scenario.parent.glob("map.*")))
        robot, nav = resolve_stack(job.robot, job.nav_settings)
        parts: tuple[Any, ...] = (
            job.system, job.seed, job.reconfiguration_delay_s, job.allow_partial_models, models[job.models_dir],
            configurations, robot.model_dump(mode="json"), repr(nav), scenarios[job.scenario_path])
        supervised = parse_system(job.system).kind != "fixed"
        if supervised and ((job.protocol, job.executor, job.reasoning_period_s) != (SEEDED, "hot", 1.0)
                           or is_stochastic(job.system)):
            # the seeded runs of the paper's systems keep their earlier digests (a resume does not rerun them)
            parts += (job.protocol, job.run if is_stochastic(job.system) else 0, job.executor,
                      job.reasoning_period_s, job.relaunch_s if job.executor == "relaunch" else None)
        out.append(replace(job, fingerprint=inputs_fingerprint(*parts)))
    return out


def execute_experiment_job(job: ExperimentJob) -> dict[str, Any]:
    """Run one experiment job into ``runs/<run_id>``; never raises, returns a status record."""
    from ctxnav.adapt.systems import start_config, system_label
    from ctxnav.data.campaign import cached_scenario, record_failure
    from ctxnav.data.rundir import RunRequest, execute_run_into, resolve_stack

    root = Path(job.out_dir)
    try:
        scenario = cached_scenario(job.scenario_path)
        robot, nav = resolve_stack(job.robot, job.nav_settings)
        keys = {"mission": job.mission, "system_label": system_label(job.system)}
        if job.protocol != SEEDED and not job.system.startswith("fixed:"):
            keys.update(protocol=job.protocol, run=job.run)  # a fixed run serves both protocols: no keys
        request = RunRequest(scenario=scenario, config=start_config(job.system), seed=job.seed, system=job.system,
                             keys=keys,
                             robot=robot, nav_settings=nav, fingerprint=job.fingerprint or None)
        summary = execute_run_into(request, root / "runs" / job.run_id, supervisor_factory=supervisor_factory(job))
        return {"run_id": job.run_id, "ok": True, "outcome": summary["outcome"]}
    except WriteError:  # a full or read-only disk fails every later run too: stop the experiment
        raise
    except Exception as err:  # recorded; the experiment goes on
        return record_failure(root, job.run_id, err)


def run_oracle(scenario: Any, out_dir: str | Path, *, seed: int, models_dir: str | Path, robot: Any = None,
               nav_settings: Any = None, configurations: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run the oracle on one scenario and seed: every design fixed, then the one chosen in hindsight.

    The candidates run in a temporary directory; the chosen design's run (deterministic, so the same as
    its candidate run) is written to ``out_dir`` with the candidates' figures in its summary (``oracle``).

    Raises:
        ExperimentError: the knowledge base names a configuration ctxnav does not know.
    """
    import tempfile

    from ctxnav.adapt.knowledge import KnowledgeBase
    from ctxnav.adapt.systems import HindsightRun, oracle_choice
    from ctxnav.data.rundir import TIMESERIES, RunRequest, execute_run, execute_run_into
    from ctxnav.models import load_estimates

    kb = KnowledgeBase.from_estimates(load_estimates(models_dir))
    check_knowledge(models_dir, ["oracle"])
    runs: dict[str, HindsightRun] = {}
    with tempfile.TemporaryDirectory(prefix="ctxnav-oracle-") as tmp:
        for fd in kb.function.designs:
            run_dir = Path(tmp) / fd.config
            s = execute_run(RunRequest(scenario=scenario, config=fd.config, seed=seed, robot=robot,
                                       nav_settings=nav_settings), run_dir, configurations=configurations,
                            figure=False)
            frame = pd.read_parquet(run_dir / TIMESERIES)
            means = {qa.name: float(pd.to_numeric(frame[qa.column], errors="coerce").mean())
                     if qa.column in frame else math.nan for qa in kb.quality_attributes}
            runs[fd.config] = HindsightRun(s["outcome"] == "reached", int(s.get("contacts", 0)),
                                           {**means, "safety": float(s["avg_safety"])})
    chosen = oracle_choice(kb, runs)
    info = {"chosen": chosen, "candidates": {c: {"reached": r.reached, "contacts": r.contacts,
                                                 **{qa: round(v, 6) for qa, v in r.measured.items()}}
                                             for c, r in runs.items()}}
    return execute_run_into(RunRequest(scenario=scenario, config=chosen, seed=seed, system="oracle",
                                       keys={"oracle": info}, robot=robot, nav_settings=nav_settings), out_dir,
                            configurations=configurations)


@dataclass(frozen=True)
class ExperimentResult:
    """The experiment's tables."""

    results: pd.DataFrame
    summary: pd.DataFrame
    wall_time_s: float
    failures: list[dict[str, Any]]
    claims: list[dict[str, Any]] = field(default_factory=list)


@dataclass(frozen=True)
class ExperimentPlan:
    """One protocol of an experiment: its settings, the models it runs on and the systems it compares."""

    protocol: ProtocolSettings
    models_dir: str | None
    systems: tuple[str, ...] = DEFAULT_SYSTEMS


def run_experiment(out_dir: str | Path, *, models_dir: str | Path | None, runs: int | None = 4,
                   missions: Sequence[int] = (1, 2, 3), systems: Sequence[str] = DEFAULT_SYSTEMS,
                   backend: Backend | None = None, progress: bool = True, reconfiguration_delay_s: float = 0.0,
                   warn: Callable[[str], None] = print, robot: str | None = None,
                   nav_settings: Sequence[str] = (), allow_partial_models: bool = False, protocol: str = SEEDED,
                   relaunch_s: float | None = None) -> ExperimentResult:
    """Run (or resume) the experiment under one protocol; see ``run_plans``.

    Raises:
        ExperimentError: an unknown protocol or a bad run count or relaunch time (before anything is written).
        OutputDirError: ``out_dir`` exists and is not a ctxnav experiment directory.
    """
    settings = protocol_settings(protocol, runs=runs, relaunch_s=relaunch_s,
                                 reconfiguration_delay_s=reconfiguration_delay_s)
    plan = ExperimentPlan(settings, str(models_dir) if models_dir is not None else None, tuple(systems))
    return run_plans(out_dir, [plan], missions=missions, backend=backend, progress=progress, warn=warn, robot=robot,
                     nav_settings=nav_settings, allow_partial_models=allow_partial_models)


def run_plans(out_dir: str | Path, plans: Sequence[ExperimentPlan], *, missions: Sequence[int] = (1, 2, 3),
              backend: Backend | None = None, progress: bool = True, warn: Callable[[str], None] = print,
              robot: str | None = None, nav_settings: Sequence[str] = (),
              allow_partial_models: bool = False) -> ExperimentResult:
    """Run (or resume) every plan and write results.csv, summary.csv, results.md, claims.json and the figures.

    Raises:
        ExperimentError: a models directory that is missing, a knowledge base without the configured designs,
            or (paper protocol) models of another family than the paper's; checked before anything is written.
        OutputDirError: ``out_dir`` exists and is not a ctxnav experiment directory.
    """
    from ctxnav.adapt.systems import parse_system
    from ctxnav.experiments.errors import ExperimentError

    t0 = time.perf_counter()
    designs: dict[str | None, list[str]] = {None: []}
    for plan in plans:
        for system in plan.systems:
            parse_system(system)
        models_dir = plan.models_dir
        if models_dir is not None and not Path(models_dir).is_dir():
            raise ExperimentError(f"{models_dir}: models directory not found (run ctxnav train first)")
    check_output_dir(out_dir, "experiment")  # refuse a directory we may not write before reading the models
    for plan in plans:
        if plan.models_dir is not None:
            designs[plan.models_dir] = check_knowledge(plan.models_dir, plan.systems)
    for plan in plans:
        if plan.models_dir is not None and "mros_qm" in plan.systems:
            # before any run: every mros_qm run would otherwise find the same broken file
            load_knowledge_models(plan.models_dir, designs[plan.models_dir], allow_partial=allow_partial_models,
                                  warn=warn)
            if plan.protocol.name == PAPER:
                check_paper_models(plan.models_dir, designs[plan.models_dir])
    root = prepare_output_dir(out_dir, "experiment")
    with output_lock(root):
        return _run_locked(root, plans, designs, missions, backend, progress, warn, robot, nav_settings,
                           allow_partial_models, t0)


@dataclass(frozen=True, slots=True)
class _Slot:
    """One row of the results: a protocol's run of a system on a mission (the oracle's is filled in hindsight)."""

    protocol: ProtocolSettings
    mission: int
    run: int
    system: str
    job: ExperimentJob | None  # None for the oracle
    hindsight: tuple[ExperimentJob, ...] = ()  # the oracle's fixed runs of every design


def _run_locked(root: Path, plans: Sequence[ExperimentPlan], designs: dict[str | None, list[str]],
                missions: Sequence[int], backend: Backend | None, progress: bool, warn: Callable[[str], None],
                robot: str | None, nav_settings: Sequence[str], allow_partial_models: bool,
                t0: float) -> ExperimentResult:
    """Run the experiment in a locked directory."""
    from ctxnav.data.campaign import ensure_store_scenario

    (root / "runs").mkdir(exist_ok=True)
    slots: list[_Slot] = []
    for plan in plans:
        p = plan.protocol
        for m in missions:
            path = ensure_store_scenario(root, m)
            for run in range(p.runs):
                common = dict(scenario_path=str(path), models_dir=plan.models_dir, out_dir=str(root),
                              reconfiguration_delay_s=p.reconfiguration_delay_s, robot=robot,
                              nav_settings=tuple(str(f) for f in nav_settings),
                              allow_partial_models=allow_partial_models, protocol=p.name, run=run,
                              executor=p.executor, reasoning_period_s=p.reasoning_period_s, relaunch_s=p.relaunch_s)
                for system in plan.systems:
                    if system == "oracle":
                        hindsight = tuple(ExperimentJob(m, f"fixed:{d}", p.seed(run), **common)
                                          for d in designs[plan.models_dir])
                        slots.append(_Slot(p, m, run, system, None, hindsight))
                    else:
                        slots.append(_Slot(p, m, run, system, ExperimentJob(m, system, p.seed(run), **common)))
    unique: dict[str, ExperimentJob] = {}
    for slot in slots:
        for j in (slot.job,) if slot.job is not None else slot.hindsight:
            unique.setdefault(j.run_id, j)
    jobs = _with_fingerprints(list(unique.values()))
    todo = []
    for job in jobs:
        try:
            done = run_is_complete(root / "runs" / job.run_id, job.fingerprint)
        except DatasetError as err:
            warn(f"{err}; it will be run again")
            done = False
        if not done:
            todo.append(job)
    failures: list[dict[str, Any]] = []
    columns = (TextColumn("[bold]experiment"), BarColumn(), MofNCompleteColumn(),
               TextColumn("[red]{task.fields[failed]} failed"), TimeElapsedColumn(), TextColumn("ETA"),
               TimeRemainingColumn())
    with Progress(*columns, disable=not progress) as bar:
        task = bar.add_task("runs", total=len(jobs), completed=len(jobs) - len(todo), failed=0)

        def on_done(record: dict[str, Any]) -> None:
            if not record["ok"]:
                failures.append(record)
                warn(f"run {record['run_id']} failed: {record['error']}")
            bar.update(task, advance=1, failed=len(failures))

        (backend or LocalBackend()).run(execute_experiment_job, todo, on_done)
    results, hindsight = collect_slots(root, slots, designs)
    if results.empty:
        from ctxnav.experiments.errors import ExperimentError

        raise ExperimentError(f"{root}: none of the {len(jobs)} runs finished, so no table or figure was written "
                              f"(see the errors in {root / 'failures'}; rerun the same command to retry)")
    summary = summarize_results(results)
    write_tables(root, results, summary)
    from ctxnav.data.atomic import write_text

    if not hindsight.empty:
        write_text(root / "hindsight.csv", hindsight.to_csv(index=False, float_format="%.4f", lineterminator="\n"))
    from ctxnav.experiments.claims import protocol_claims, write_claims

    claims = [c for name in dict.fromkeys(summary["protocol"]) for c in
              protocol_claims(summary[summary["protocol"] == name], name)]
    write_claims(root / "claims.json", claims)
    from ctxnav.experiments.plot import save_experiment_figure

    for k, name in enumerate(dict.fromkeys(summary["protocol"])):
        ps, pr = summary[summary["protocol"] == name], results[results["protocol"] == name]
        save_experiment_figure(ps, pr[pr["averaged"]], root / f"figure_{name}.png")
        if k == 0:
            save_experiment_figure(ps, pr[pr["averaged"]], root / "figure.png")
    return ExperimentResult(results.drop(columns="averaged"), summary, time.perf_counter() - t0, failures, claims)


def _run_figures(root: Path, job: ExperimentJob, cache: dict[str, dict[str, Any] | None],
                 qa_columns: Mapping[str, str]) -> dict[str, Any] | None:
    """Return a finished run's summary with its post-processed figures and QA means (None: not finished)."""
    if job.run_id in cache:
        return cache[job.run_id]
    run_dir = root / "runs" / job.run_id
    path = run_dir / SUMMARY
    if not path.exists():
        cache[job.run_id] = None
        return None
    s = json.loads(path.read_text())
    from ctxnav.data.rundir import TIMESERIES

    frame = pd.read_parquet(run_dir / TIMESERIES)
    s = {**s, **postprocess(frame, s), **run_diagnostics(frame, s), "qa_means": {
        qa: float(pd.to_numeric(frame[c], errors="coerce").mean()) if c in frame else math.nan
        for qa, c in qa_columns.items()}}
    cache[job.run_id] = s
    return s


def postprocess(frame: pd.DataFrame, summary: Mapping[str, Any]) -> dict[str, float]:
    """Return the paper's post-processed figures of a run: execution windows dropped, held time subtracted.

    Rows with ``t`` inside ``[t_a, t_a + execution_s)`` of an adaptation are left out of the average safety
    and the time below the threshold; the time to completion loses the mean execution time × the number of
    adaptations (with every execution as long as the relaunch time, the total time held).
    """
    threshold = float(summary.get("safety_threshold", 0.6))
    adaptations = summary.get("adaptations", [])
    held = [float(a.get("execution_s", 0.0)) for a in adaptations]
    t = frame["t"].to_numpy(dtype=float)
    keep = ~execution_windows(t, adaptations)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    safety = frame["safety"].to_numpy(dtype=float)[keep] if "safety" in frame else np.array([])
    safety = safety[~np.isnan(safety)]
    ttc = float(summary["time_to_completion_s"]) - (float(np.mean(held)) * len(held) if held else 0.0)
    return {"execution_s": round(float(sum(held)), 3), "pp_time_to_completion_s": round(ttc, 3),
            "pp_avg_safety": round(float(np.mean(safety)), 6) if safety.size else math.nan,
            "pp_time_below_threshold_s": round(float(np.sum(safety < threshold)) * dt, 3) if safety.size else math.nan}


def collect_slots(root: Path, slots: Sequence[_Slot], designs: Mapping[str | None, Sequence[str]]
                  ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Return one row per finished slot (the oracle's from its hindsight runs) and the hindsight table."""
    from ctxnav.adapt.knowledge import KnowledgeBase
    from ctxnav.adapt.systems import HindsightRun, oracle_choice, start_config, system_label
    from ctxnav.models import load_estimates

    cache: dict[str, dict[str, Any] | None] = {}
    hindsight_cache: dict[str, dict[str, Any] | None] = {}  # with the QA means the oracle needs
    kbs: dict[str | None, KnowledgeBase] = {}
    rows, hindsight = [], []
    for slot in slots:
        p = slot.protocol
        base = {"protocol": p.name, "run": slot.run, "mission": slot.mission, "system": system_label(slot.system),
                "seed": p.seed(slot.run), "averaged": p.averaged(slot.run)}
        if slot.job is not None:
            s = _run_figures(root, slot.job, cache, {})
            if s is not None:
                rows.append({**base, "config": start_config(slot.system), **_result_fields(s)})
            continue
        models_dir = slot.hindsight[0].models_dir if slot.hindsight else None
        if models_dir not in kbs:
            kbs[models_dir] = KnowledgeBase.from_estimates(load_estimates(models_dir)) if models_dir else None
        kb = kbs[models_dir]
        if kb is None:
            continue
        qa_columns = {qa.name: qa.column for qa in kb.quality_attributes}
        found = {j.system.split(":", 1)[1]: _run_figures(root, j, hindsight_cache, qa_columns)
                 for j in slot.hindsight}
        if any(v is None for v in found.values()):
            continue  # a hindsight run failed: the oracle cannot be told
        runs = {c: HindsightRun(v["outcome"] == "reached", int(v.get("contacts", 0)),
                                {**v["qa_means"], "safety": float(v["avg_safety"])}) for c, v in found.items()}
        chosen = oracle_choice(kb, runs)
        rows.append({**base, "config": chosen, **_result_fields(found[chosen])})
        for c, r in runs.items():
            hindsight.append({"protocol": p.name, "mission": slot.mission, "seed": p.seed(slot.run), "run": slot.run,
                              "config": c, "reached": r.reached, "contacts": r.contacts,
                              **{f"mean_{qa}": v for qa, v in r.measured.items()}, "chosen": c == chosen})
    frame = pd.DataFrame(rows, columns=[*RESULT_COLUMNS, "averaged"])
    table = pd.DataFrame(hindsight)
    if not table.empty:
        # the paper protocol's runs share one layout: its hindsight is the same for every run
        table = table.drop_duplicates(subset=["protocol", "mission", "seed", "config"]).drop(columns="run")
    return frame, table


def _result_fields(s: Mapping[str, Any]) -> dict[str, Any]:
    """Return the result columns of a run's (post-processed) summary."""
    return {"outcome": s["outcome"], "time_to_completion_s": s["time_to_completion_s"], "avg_safety": s["avg_safety"],
            "min_safety": s["min_safety"], "time_below_threshold_s": s["time_below_threshold_s"],
            "adaptations": len(s["adaptations"]), "contacts": int(s.get("contacts", s.get("collisions", 0))),
            **{k: s[k] for k in ("execution_s", *PP_METRICS, *DIAGNOSTIC_METRICS)}}


def summarize_results(results: pd.DataFrame) -> pd.DataFrame:
    """Return mean and std of every metric per protocol, mission and system over the averaged runs.

    A table without ``protocol`` or ``averaged`` columns is one seeded protocol with every run averaged.
    """
    order = {label: k for k, label in enumerate(["S0", "S1", "MROS", "MROS_qm", "random", "oracle"])}
    results = results.copy()
    if "protocol" not in results:
        results["protocol"] = SEEDED
    if "averaged" in results:
        results = results[results["averaged"].astype(bool)]
    metrics = [m for m in (*METRICS, "execution_s", *PP_METRICS, *DIAGNOSTIC_METRICS) if m in results]
    grouped = results.groupby(["protocol", "mission", "system"], sort=False)
    summary = grouped[metrics].agg(["mean", "std"])
    summary.columns = [f"{m}_{stat}" for m, stat in summary.columns]
    summary["runs"] = grouped.size()
    summary["reached"] = grouped["outcome"].apply(lambda o: int((o == "reached").sum()))
    # runs with at least one contact (a contact no longer ends a run)
    summary["contacts"] = grouped["contacts"].apply(lambda c: int((c > 0).sum())) if "contacts" in results else 0
    summary = summary.reset_index()
    summary["_order"] = summary["system"].map(lambda s: order.get(s, len(order)))
    summary["_p"] = summary["protocol"].map(lambda p: PROTOCOLS.index(p) if p in PROTOCOLS else len(PROTOCOLS))
    return (summary.sort_values(["_p", "mission", "_order", "system"]).drop(columns=["_order", "_p"])
            .reset_index(drop=True))


def write_tables(root: Path, results: pd.DataFrame, summary: pd.DataFrame) -> None:
    """Write results.csv, summary.csv and results.md (one section per protocol; the post-processed variant apart)."""
    from ctxnav.data.atomic import write_text

    out = results.drop(columns=[c for c in ("averaged",) if c in results])
    sort = [c for c in ("protocol", "mission", "system", "run", "seed") if c in out]
    write_text(root / "results.csv", out.sort_values(sort).to_csv(index=False, float_format="%.4f",
                                                                 lineterminator="\n"))
    write_text(root / "summary.csv", summary.to_csv(index=False, float_format="%.4f", lineterminator="\n"))
    write_text(root / "results.md", "\n".join(results_markdown(summary)) + "\n")


PROTOCOL_TITLES = {
    PAPER: "paper protocol (one layout per mission for every system and run, runs 1-4 of 5 averaged, move_base "
           "relaunched per switch, reasoning every 0.6 s)",
    SEEDED: "seeded protocol (run k on its own layout, seed 100 + k, shared by every system; hot swap, reasoning "
            "every 1 s)"}


def results_markdown(summary: pd.DataFrame) -> list[str]:
    """Return the results tables as Markdown lines: per protocol, raw, then the paper's post-processing."""
    lines = ["# Experiment results (mean ± std per mission and system over the averaged runs)", ""]
    for name in dict.fromkeys(summary["protocol"]):
        part = summary[summary["protocol"] == name]
        lines += [f"## {PROTOCOL_TITLES.get(name, name)}", "",
                  "| mission | system | runs | reached | runs with contact | time to completion [s] | avg safety | "
                  "min safety | time < 0.6 [s] | adaptations |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in part.itertuples():
            lines.append(f"| {r.mission} | {r.system} | {r.runs} | {r.reached} | {r.contacts} | "
                         f"{_ms(r, 'time_to_completion_s', '.1f')} | {_ms(r, 'avg_safety', '.3f')} | "
                         f"{_ms(r, 'min_safety', '.3f')} | {_ms(r, 'time_below_threshold_s', '.2f')} | "
                         f"{_ms(r, 'adaptations', '.1f')} |")
        lines.append("")
        if name == PAPER and "pp_avg_safety_mean" in part:
            lines += ["Post-processed as the paper did (a separate variant, not the figures above): the rows of each "
                      "relaunch window dropped, the mean execution time × adaptations subtracted from the time to "
                      "completion.", "",
                      "| mission | system | time to completion [s] | avg safety | time < 0.6 [s] |",
                      "|---|---|---|---|---|"]
            for r in part.itertuples():
                lines.append(f"| {r.mission} | {r.system} | {_ms(r, 'pp_time_to_completion_s', '.1f')} | "
                             f"{_ms(r, 'pp_avg_safety', '.3f')} | {_ms(r, 'pp_time_below_threshold_s', '.2f')} |")
            lines.append("")
    return lines


def _ms(row: Any, name: str, fmt: str) -> str:
    """Return ``mean ± std`` of a summary row's metric."""
    mean, std = getattr(row, f"{name}_mean"), getattr(row, f"{name}_std")
    return f"{mean:{fmt}} ± {0.0 if pd.isna(std) else std:{fmt}}"
