"""Shared timing helpers of the speed benchmarks: medians, ratios against a same-run baseline."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def median_seconds(fn: Callable[[], object], *, repeats: int, warmup: int = 3) -> float:
    """Return the median wall time in seconds of ``repeats`` calls of ``fn`` after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def result(benchmark: str, value: float, unit: str, **extra: Any) -> dict[str, Any]:
    """Return one benchmark figure as the JSON object ``ctxnav bench --json`` prints."""
    return {"benchmark": benchmark, "value": round(float(value), 6), "unit": unit, **extra}
