"""The paper's experiment: store missions × systems × seeded runs, table and bar plots."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from ctxnav.data.backends import Backend, LocalBackend
from ctxnav.data.campaign import run_is_complete
from ctxnav.data.errors import DatasetError
from ctxnav.data.lock import output_lock
from ctxnav.data.outdir import check_output_dir, prepare_output_dir
from ctxnav.data.rundir import SUMMARY
from ctxnav.errors import WriteError

DEFAULT_SYSTEMS = ("fixed:dwa_v2_a1_b0", "fixed:dwa_v1_a0_b0", "mros", "mros_qm")
RESULT_COLUMNS = ("mission", "system", "seed", "outcome", "time_to_completion_s", "avg_safety", "min_safety",
                  "time_below_threshold_s", "adaptations", "contacts")
METRICS = ("time_to_completion_s", "avg_safety", "min_safety", "time_below_threshold_s", "adaptations")


@dataclass(frozen=True, slots=True)
class ExperimentJob:
    """One run of the experiment: a store mission, a system and a seed."""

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

    @property
    def run_id(self) -> str:
        """Directory name of the run."""
        return f"m{self.mission}__{self.system.replace(':', '-')}__s{self.seed}"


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
    settings = MetacontrollerSettings(reconfiguration_delay_s=job.reconfiguration_delay_s)

    def factory():
        if knowledge is None:
            return None
        return make_supervisor(job.system, knowledge=knowledge, models=models, start_config=start_config(job.system),
                               settings=settings, allow_partial_models=job.allow_partial_models)

    return factory


def _with_fingerprints(jobs: Sequence[ExperimentJob]) -> list[ExperimentJob]:
    """Return the jobs with the digest of their inputs: models, configurations, robot, nav settings, scenario."""
    from dataclasses import replace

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
        out.append(replace(job, fingerprint=inputs_fingerprint(
            job.system, job.seed, job.reconfiguration_delay_s, job.allow_partial_models, models[job.models_dir],
            configurations, robot.model_dump(mode="json"), repr(nav), scenarios[job.scenario_path])))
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
        request = RunRequest(scenario=scenario, config=start_config(job.system), seed=job.seed, system=job.system,
                             keys={"mission": job.mission, "system_label": system_label(job.system)},
                             robot=robot, nav_settings=nav, fingerprint=job.fingerprint or None)
        summary = execute_run_into(request, root / "runs" / job.run_id, supervisor_factory=supervisor_factory(job))
        return {"run_id": job.run_id, "ok": True, "outcome": summary["outcome"]}
    except WriteError:  # a full or read-only disk fails every later run too: stop the experiment
        raise
    except Exception as err:  # recorded; the experiment goes on
        return record_failure(root, job.run_id, err)


@dataclass(frozen=True)
class ExperimentResult:
    """The experiment's tables."""

    results: pd.DataFrame
    summary: pd.DataFrame
    wall_time_s: float
    failures: list[dict[str, Any]]


def run_experiment(out_dir: str | Path, *, models_dir: str | Path | None, runs: int = 4,
                   missions: Sequence[int] = (1, 2, 3), systems: Sequence[str] = DEFAULT_SYSTEMS,
                   backend: Backend | None = None, progress: bool = True, reconfiguration_delay_s: float = 0.0,
                   warn: Callable[[str], None] = print, robot: str | None = None,
                   nav_settings: Sequence[str] = (), allow_partial_models: bool = False) -> ExperimentResult:
    """Run (or resume) the experiment and write results.csv, summary.csv, results.md and figure.png.

    Raises:
        OutputDirError: ``out_dir`` exists and is not a ctxnav experiment directory.
    """
    from ctxnav.adapt.systems import parse_system

    t0 = time.perf_counter()
    for system in systems:
        parse_system(system)
    if models_dir is not None and not Path(models_dir).is_dir():
        from ctxnav.experiments.errors import ExperimentError

        raise ExperimentError(f"{models_dir}: models directory not found (run ctxnav train first)")
    check_output_dir(out_dir, "experiment")  # refuse a directory we may not write before reading the models
    if models_dir is not None and any(parse_system(s).kind == "mros_qm" for s in systems):
        from ctxnav.models import load_estimates

        # before any run: every mros_qm run would otherwise find the same broken file
        load_knowledge_models(models_dir, list(load_estimates(models_dir)), allow_partial=allow_partial_models,
                              warn=warn)
    root = prepare_output_dir(out_dir, "experiment")
    with output_lock(root):
        return _run_locked(root, models_dir, runs, missions, systems, backend, progress, reconfiguration_delay_s,
                           warn, robot, nav_settings, allow_partial_models, t0)


def _run_locked(root: Path, models_dir: str | Path | None, runs: int, missions: Sequence[int],
                systems: Sequence[str], backend: Backend | None, progress: bool, reconfiguration_delay_s: float,
                warn: Callable[[str], None], robot: str | None, nav_settings: Sequence[str],
                allow_partial_models: bool, t0: float) -> ExperimentResult:
    """Run the experiment in a locked directory."""
    from ctxnav.data.campaign import ensure_store_scenario

    (root / "runs").mkdir(exist_ok=True)
    jobs = []
    for m in missions:
        path = ensure_store_scenario(root, m)
        for seed in experiment_seeds(runs):
            jobs += [ExperimentJob(m, system, seed, str(path), str(models_dir) if models_dir else None, str(root),
                                   reconfiguration_delay_s, robot, tuple(str(f) for f in nav_settings),
                                   allow_partial_models)
                     for system in systems]
    jobs = _with_fingerprints(jobs)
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
    results = collect_results(root, jobs)
    if results.empty:
        from ctxnav.experiments.errors import ExperimentError

        raise ExperimentError(f"{root}: none of the {len(jobs)} runs finished, so no table or figure was written "
                              f"(see the errors in {root / 'failures'}; rerun the same command to retry)")
    summary = summarize_results(results)
    write_tables(root, results, summary)
    from ctxnav.experiments.plot import save_experiment_figure

    save_experiment_figure(summary, results, root / "figure.png")
    return ExperimentResult(results, summary, time.perf_counter() - t0, failures)


def collect_results(root: Path, jobs: Sequence[ExperimentJob]) -> pd.DataFrame:
    """Return one row per finished run with the result columns."""
    from ctxnav.adapt.systems import system_label

    rows = []
    for job in jobs:
        path = root / "runs" / job.run_id / SUMMARY
        if not path.exists():
            continue
        s = json.loads(path.read_text())
        rows.append({"mission": job.mission, "system": system_label(job.system), "seed": job.seed,
                     "outcome": s["outcome"], "time_to_completion_s": s["time_to_completion_s"],
                     "avg_safety": s["avg_safety"], "min_safety": s["min_safety"],
                     "time_below_threshold_s": s["time_below_threshold_s"], "adaptations": len(s["adaptations"]),
                     "contacts": int(s.get("contacts", s.get("collisions", 0)))})
    return pd.DataFrame(rows, columns=list(RESULT_COLUMNS))


def summarize_results(results: pd.DataFrame) -> pd.DataFrame:
    """Return mean and std of every metric per mission and system, plus outcome counts."""
    order = {label: k for k, label in enumerate(["S0", "S1", "MROS", "MROS_qm"])}
    grouped = results.groupby(["mission", "system"], sort=False)
    summary = grouped[list(METRICS)].agg(["mean", "std"])
    summary.columns = [f"{m}_{stat}" for m, stat in summary.columns]
    summary["runs"] = grouped.size()
    summary["reached"] = grouped["outcome"].apply(lambda o: int((o == "reached").sum()))
    # runs with at least one contact (a contact no longer ends a run)
    summary["contacts"] = grouped["contacts"].apply(lambda c: int((c > 0).sum())) if "contacts" in results else 0
    summary = summary.reset_index()
    summary["_order"] = summary["system"].map(lambda s: order.get(s, len(order)))
    return summary.sort_values(["mission", "_order", "system"]).drop(columns="_order").reset_index(drop=True)


def write_tables(root: Path, results: pd.DataFrame, summary: pd.DataFrame) -> None:
    """Write results.csv, summary.csv and results.md."""
    from ctxnav.data.atomic import write_text

    write_text(root / "results.csv", results.sort_values(["mission", "system", "seed"]).to_csv(
        index=False, float_format="%.4f", lineterminator="\n"))
    write_text(root / "summary.csv", summary.to_csv(index=False, float_format="%.4f", lineterminator="\n"))
    lines = ["# Experiment results (mean ± std per mission and system)", "",
             "| mission | system | runs | reached | runs with contact | time to completion [s] | avg safety | "
             "min safety | time < 0.6 [s] | adaptations |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary.itertuples():
        def ms(name: str, fmt: str = ".2f", row=r) -> str:
            mean, std = getattr(row, f"{name}_mean"), getattr(row, f"{name}_std")
            return f"{mean:{fmt}} ± {0.0 if pd.isna(std) else std:{fmt}}"

        lines.append(f"| {r.mission} | {r.system} | {r.runs} | {r.reached} | {r.contacts} | "
                     f"{ms('time_to_completion_s', '.1f')} | {ms('avg_safety', '.3f')} | {ms('min_safety', '.3f')} | "
                     f"{ms('time_below_threshold_s', '.2f')} | {ms('adaptations', '.1f')} |")
    write_text(root / "results.md", "\n".join(lines) + "\n")
