"""Many worlds in one batch: runs per minute of ``evaluate`` in one process pool vs one process per run.

Short missions (small fields of fixed cylinders, ``ctxnav scenario field --length 2``) run once through
``run_evaluation`` on a pool of one fresh worker process (its start-up, imports and numba's cached kernels
loaded once, is part of the figure) and once as one ``ctxnav run`` process per mission, the baseline,
measured in the same call. Both use one core, so the ratio is the start-up the pool saves. The per-run
start-up is the baseline's wall time per run minus the pool's wall time per run once its worker is up
(the spacing of its later results).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import ctxnav
from ctxnav.evaluate.batch import run_evaluation
from ctxnav.evaluate.spec import EvaluateRequest, parse_scenarios
from ctxnav.world.field import write_fields

from harness import result

CONFIG = "dwa_v1_a0_b0"


class _OneWorkerPool:
    """A pool of one fresh worker process that records when each result arrives."""

    def __init__(self) -> None:
        self.done_at: list[float] = []

    def run(self, fn: Any, jobs: Sequence[Any], on_done: Any) -> None:
        """Run the jobs in order in one spawned worker."""
        with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
            for record in pool.map(fn, jobs):
                self.done_at.append(time.perf_counter())
                on_done(record)


def _baseline(scenarios: list[Path], out: Path, env: dict[str, str]) -> tuple[float, list[str]]:
    """Return the wall seconds of one ``ctxnav run`` process per scenario, and the processes' last lines."""
    lines = []
    t0 = time.perf_counter()
    for k, path in enumerate(scenarios):
        done = subprocess.run([sys.executable, "-m", "ctxnav.cli", "run", str(path), "--config", CONFIG, "--seed",
                               "0", "--out", str(out / f"run_{k}")], env=env, capture_output=True, text=True,
                              check=True)
        lines.append(done.stdout.strip().splitlines()[-1] if done.stdout.strip() else "")
    return time.perf_counter() - t0, lines


def run(quick: bool = False) -> list[dict]:
    """Measure runs per minute in one pool and one process per run, and the per-run start-up."""
    n = 4 if quick else 8
    src = str(Path(ctxnav.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    with tempfile.TemporaryDirectory(prefix="ctxnav_bench_evaluate_") as tmp:
        root = Path(tmp)
        paths = write_fields(root / "worlds", n, seed=0, length_m=2.0, width_m=3.0, obstacles=2)
        request = EvaluateRequest(configs=(CONFIG,), scenarios=parse_scenarios([str(root / "worlds")]), seeds=(0,))
        pool = _OneWorkerPool()
        t0 = time.perf_counter()
        report = run_evaluation(root / "pooled", request, backend=pool, progress=False, warn=lambda m: None)
        pooled_s = time.perf_counter() - t0
        baseline_s, _ = _baseline(paths, root / "single", env)
    per_run_pool = (pool.done_at[-1] - pool.done_at[0]) / (n - 1)
    per_run_single = baseline_s / n
    rate, base_rate = 60.0 * n / pooled_s, 60.0 * n / baseline_s
    outcomes = report.table.loc[report.table["scenario_type"] != "worlds", "outcomes"].tolist()
    return [result("evaluate_runs_per_min", rate, "runs/min", runs=n, target_ratio=5.0,
                   baseline="one ctxnav run process per mission", baseline_value=round(base_rate, 2),
                   ratio=round(rate / base_rate, 2), pooled_wall_s=round(pooled_s, 2),
                   baseline_wall_s=round(baseline_s, 2), outcomes=outcomes),
            result("evaluate_startup_per_run_s", per_run_single - per_run_pool, "s",
                   baseline="wall time per run in the pool once its worker is up",
                   baseline_value=round(per_run_pool, 3), single_process_per_run_s=round(per_run_single, 3))]
