"""Where campaign jobs run: a local process pool (default) or Ray tasks on a cluster."""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

from ctxnav.data.errors import DatasetError

OnDone = Callable[[dict[str, Any]], None]
JobFn = Callable[[Any], dict[str, Any]]  # a picklable top-level function (or functools.partial of one)


class Backend(Protocol):
    """Runs jobs through a job function and reports each status record as it finishes."""

    def run(self, fn: JobFn, jobs: Sequence[Any], on_done: OnDone) -> None:
        """Call ``fn(job)`` for every job; call ``on_done`` with each returned record."""
        ...


class SerialBackend:
    """Run jobs one after the other in this process (tests, debugging)."""

    def run(self, fn: JobFn, jobs: Sequence[Any], on_done: OnDone) -> None:
        """Run every job in order."""
        for job in jobs:
            on_done(fn(job))


class LocalBackend:
    """Run jobs in a pool of worker processes, one job per core by default."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)

    def run(self, fn: JobFn, jobs: Sequence[Any], on_done: OnDone) -> None:
        """Run every job in the pool; results arrive as they finish."""
        if self.workers == 1:
            SerialBackend().run(fn, jobs, on_done)
            return
        method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        with ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context(method)) as pool:
            # keep a bounded number of jobs in flight so an interrupt loses little work
            queue = list(jobs)[::-1]
            running: set[Future] = set()
            while queue or running:
                while queue and len(running) < 2 * self.workers:
                    running.add(pool.submit(fn, queue.pop()))
                finished, running = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    on_done(fut.result())


class RayBackend:
    """Run jobs as Ray tasks (a running cluster at ``address``, or a local Ray instance)."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        self.address = address
        self.workers = workers

    def run(self, fn: JobFn, jobs: Sequence[Any], on_done: OnDone) -> None:
        """Submit every job as a task; results arrive as they finish."""
        try:
            import ray
        except ImportError as err:
            raise DatasetError("the ray backend needs Ray: pip install 'ctxnav[ray]'") from err
        started_here = not ray.is_initialized()
        if started_here:
            kwargs: dict[str, Any] = {"address": self.address, "include_dashboard": False,
                                      "log_to_driver": False, "configure_logging": False}
            if self.address is None and self.workers:
                kwargs["num_cpus"] = self.workers
            ray.init(**kwargs)
        try:
            remote = ray.remote(num_cpus=1)(_call)
            pending = [remote.remote(fn, job) for job in jobs]
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    on_done(ray.get(ref))
        finally:
            if started_here:
                ray.shutdown()


def _call(fn: JobFn, job: Any) -> dict[str, Any]:
    """Apply a job function (the Ray task body)."""
    return fn(job)


def make_backend(name: str, *, workers: int | None = None, address: str | None = None) -> Backend:
    """Return the backend called ``name`` (local, serial or ray).

    Raises:
        DatasetError: unknown backend name.
    """
    table: dict[str, Callable[[], Backend]] = {
        "local": lambda: LocalBackend(workers),
        "serial": SerialBackend,
        "ray": lambda: RayBackend(address, workers),
    }
    if name not in table:
        raise DatasetError(f"unknown backend {name!r} (known: {', '.join(table)})")
    return table[name]()
