"""Run a campaign end to end: plan jobs, skip finished runs, run the rest with progress, write the manifest."""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from ctxnav.data.backends import Backend, LocalBackend
from ctxnav.data.campaign import (
    CampaignReport,
    CampaignSpec,
    check_resumable,
    execute_job,
    fingerprint_jobs,
    pending_jobs,
    plan_jobs,
    write_manifest,
)
from ctxnav.data.lock import output_lock
from ctxnav.data.outdir import prepare_output_dir


def collect(data_dir: str | Path, spec: CampaignSpec, *, backend: Backend | None = None, progress: bool = True,
            warn: Callable[[str], None] = print) -> CampaignReport:
    """Run (or resume) a campaign into ``data_dir``; finished runs are never run twice.

    Raises:
        OutputDirError: ``data_dir`` exists and is not a ctxnav campaign directory, or another process is
            writing it (its lock file names the PID).
        WriteError: a file cannot be written (a full disk); the campaign stops, a rerun resumes it.
    """
    t0 = time.perf_counter()
    root = prepare_output_dir(data_dir, "campaign")
    with output_lock(root):
        return _collect(root, spec, backend, progress, warn, t0)


def _collect(root: Path, spec: CampaignSpec, backend: Backend | None, progress: bool, warn: Callable[[str], None],
             t0: float) -> CampaignReport:
    """Run the campaign in a locked directory."""
    from ctxnav.nav.configs import load_configurations

    check_resumable(root, spec)
    configurations = load_configurations(spec.config_files)
    names = spec.configs or sorted(configurations)
    for name in names:
        if name not in configurations:
            from ctxnav.nav.errors import ConfigError

            raise ConfigError(f"campaign spec: unknown configuration {name!r} (known: {', '.join(configurations)})")
    jobs = fingerprint_jobs(plan_jobs(spec, root, names), configurations)
    todo, corrupt = pending_jobs(jobs, root, warn)
    write_manifest(root, spec, jobs, {"total": len(jobs), "done": len(jobs) - len(todo), "failed": 0,
                                      "complete": not todo})
    failures: list[dict] = []
    done = len(jobs) - len(todo)
    backend = backend or LocalBackend()
    columns = (TextColumn("[bold]collect"), BarColumn(), MofNCompleteColumn(),
               TextColumn("[red]{task.fields[failed]} failed"), TimeElapsedColumn(), TextColumn("ETA"),
               TimeRemainingColumn())
    with Progress(*columns, disable=not progress, transient=False) as bar:
        task = bar.add_task("runs", total=len(jobs), completed=done, failed=0)

        def on_done(record: dict) -> None:
            nonlocal done
            done += 1
            if not record["ok"]:
                failures.append(record)
                warn(f"run {record['run_id']} failed: {record['error']}")
            bar.update(task, advance=1, failed=len(failures))

        backend.run(partial(execute_job, data_dir=str(root)), todo, on_done)
    write_manifest(root, spec, jobs, {"total": len(jobs), "done": len(jobs) - len(failures),
                                      "failed": len(failures), "complete": not failures,
                                      "failed_runs": sorted(f["run_id"] for f in failures)})
    return CampaignReport(total=len(jobs), skipped=len(jobs) - len(todo), ran=len(todo) - len(failures),
                          failed=len(failures), corrupt=corrupt, failures=failures,
                          wall_time_s=time.perf_counter() - t0)
