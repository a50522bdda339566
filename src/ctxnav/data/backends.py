"""Where campaign jobs run: a local process pool (default) or Ray tasks on a cluster."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

from ctxnav.data.errors import DatasetError

OnDone = Callable[[dict[str, Any]], None]
JobFn = Callable[[Any], dict[str, Any]]  # a picklable top-level function (or functools.partial of one)
Warn = Callable[[str], None]
# what one worker needs: a mission's costmaps, planner and time series (measured peak ~235 MB at 0.01 m)
WORKER_MEMORY_BYTES = 300 * 1024**2
RAY_CONNECT_TIMEOUT_S = 10.0
_PR_SET_PDEATHSIG = 1  # prctl option: the signal a process gets when its parent dies (Linux)


def _stderr_warning(message: str) -> None:
    sys.stderr.write(f"warning: {message}\n")


def available_cores() -> int:
    """Return the cores this process may run on (its CPU affinity, else the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def available_memory_bytes() -> int | None:
    """Return the memory available for new processes (``MemAvailable`` of /proc/meminfo), or None if unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def worker_count(asked: int | None, *, warn: Warn | None = None) -> int:
    """Return the workers to start: ``asked`` (default: every core) lowered to the cores and memory available.

    Raises:
        DatasetError: ``asked`` is below 1.
    """
    if asked is not None and asked < 1:
        raise DatasetError(f"--workers: {asked} is not a worker count (give 1 or more)")
    cores = available_cores()
    memory = available_memory_bytes()
    by_memory = max(1, memory // WORKER_MEMORY_BYTES) if memory is not None else cores
    cap = min(cores, by_memory)
    if asked is None:
        return cap
    if asked > cap:
        why = f"{cores} cores" + (f", {memory / 1024**3:.1f} GB memory available at about "
                                  f"{WORKER_MEMORY_BYTES / 1024**2:.0f} MB per worker" if memory is not None else "")
        (warn or _stderr_warning)(f"--workers {asked} lowered to {cap} ({why})")
        return cap
    return asked


def _die_with_parent(parent: int) -> None:
    """Pool initializer: end this worker when the parent dies, even by ``kill -9`` (Linux prctl)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    # Ctrl-C reaches the whole process group: the parent stops the pool, a worker must not print a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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

    def __init__(self, workers: int | None = None, *, warn: Warn | None = None) -> None:
        """Start no process yet; ``workers`` (default: every core) is lowered to the cores and memory available.

        Raises:
            DatasetError: ``workers`` is below 1.
        """
        self.workers = worker_count(workers, warn=warn)

    def run(self, fn: JobFn, jobs: Sequence[Any], on_done: OnDone) -> None:
        """Run every job in the pool; results arrive as they finish.

        Workers end with the parent (even when it is killed); an interrupt or a failing ``on_done`` cancels
        the jobs not yet started.
        """
        workers = min(self.workers, max(1, len(jobs)))  # never more processes than jobs
        if workers == 1:
            SerialBackend().run(fn, jobs, on_done)
            return
        method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(method),
                                   initializer=_die_with_parent, initargs=(os.getpid(),))
        try:
            # keep a bounded number of jobs in flight so an interrupt loses little work
            queue = list(jobs)[::-1]
            running: set[Future] = set()
            while queue or running:
                while queue and len(running) < 2 * workers:
                    running.add(pool.submit(fn, queue.pop()))
                finished, running = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    on_done(fut.result())
        except BaseException:
            procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:  # the jobs they were running are redone on resume
                proc.terminate()
            raise
        pool.shutdown(wait=True)


class RayBackend:
    """Run jobs as Ray tasks (a running cluster at ``address``, or a local Ray instance)."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        """Remember the cluster; an address is probed now, so a dead one fails before any output is written.

        Raises:
            DatasetError: nothing answers at ``address`` within ``RAY_CONNECT_TIMEOUT_S``.
        """
        if address not in (None, "auto", "local"):
            probe_ray_address(address)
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


def probe_ray_address(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Check that something answers at a Ray address (``host:port`` or ``ray://host:port``) within ``timeout_s``.

    ``ray.init`` retries an address that does not answer for ever; this fails in bounded time instead.

    Raises:
        DatasetError: the address is malformed or nothing accepts a connection there.
    """
    target = address.removeprefix("ray://")
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise DatasetError(f"--address {address}: not HOST:PORT or ray://HOST:PORT (give the head node's address)")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as err:
        raise DatasetError(f"--address {address}: no Ray cluster answers there within {timeout_s:g} s "
                           f"({err.strerror or err}) (start one with 'ray start --head' or fix the address)") from err


def _call(fn: JobFn, job: Any) -> dict[str, Any]:
    """Apply a job function (the Ray task body)."""
    return fn(job)


def make_backend(name: str, *, workers: int | None = None, address: str | None = None,
                 warn: Warn | None = None) -> Backend:
    """Return the backend called ``name`` (local, serial or ray); ``warn`` hears when ``workers`` is lowered.

    Raises:
        DatasetError: unknown backend name, or ``workers`` below 1.
    """
    table: dict[str, Callable[[], Backend]] = {
        "local": lambda: LocalBackend(workers, warn=warn),
        "serial": SerialBackend,
        "ray": lambda: RayBackend(address, workers),
    }
    if name not in table:
        raise DatasetError(f"unknown backend {name!r} (known: {', '.join(table)})")
    return table[name]()
