"""Metacontroller reasoning: one Analyze + Plan cycle over the 16 designs with degree-5 quality models."""

from __future__ import annotations

import itertools
import math

import numpy as np
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from ctxnav.adapt import SAFETY, KnowledgeBase, Metacontroller
from ctxnav.adapt.mapek import SafetyPredictor
from ctxnav.models.quality_model import polynomial_model

from harness import median_seconds, result

DEGREE = 5
FEATURES = ("narrowness_1m", "od_front_1m")
CONFIGS = tuple(f"{p}_v{v}_a{a}_b{b}" for p, v, a, b in itertools.product(("dwa", "teb"), (1, 2), (0, 1), (0, 1)))
START = "dwa_v1_a0_b0"
NFR_SAFETY = 0.6
WINDOW = 5  # smoothing samples, the metacontroller default


def _fit_pipelines(rng: np.random.Generator) -> dict[str, Pipeline]:
    """Fit one PolynomialFeatures(5) + LinearRegression safety model per configuration on synthetic data."""
    pipelines = {}
    for k, config in enumerate(CONFIGS):
        n = rng.uniform(0.0, 3.7, 400)
        od = rng.uniform(0.0, 0.6, 400)
        # designs differ in clutter: at od 0.35 the start design fails the NFR and three designs meet it
        safety = 1.0 - (1.3 - 0.1 * (k % 8)) * od - 0.05 * (3.7 - n) + rng.normal(0.0, 0.03, 400)
        pipelines[config] = make_pipeline(PolynomialFeatures(DEGREE), LinearRegression()).fit(
            np.column_stack([n, od]), safety)
    return pipelines


def _as_model(config: str, pipeline: Pipeline) -> SafetyPredictor:
    """Return the ctxnav polynomial model computing the same polynomial as ``pipeline``."""
    poly: PolynomialFeatures = pipeline[0]
    linear: LinearRegression = pipeline[1]
    rows = [[0.0] * (DEGREE - i + 1) for i in range(DEGREE + 1)]
    for (i, j), c in zip(poly.powers_, linear.coef_, strict=True):
        rows[int(i)][int(j)] += float(c)
    rows[0][0] += float(linear.intercept_)
    return polynomial_model(config, "polynomial", FEATURES, center=(0.0, 0.0), scale=(1.0, 1.0),
                            coefficients=rows)


def _estimates(rng: np.random.Generator) -> dict[str, dict[str, float]]:
    """Return static estimates: average safety 0.6-0.9 and performance 0.3-1.0 per configuration."""
    return {c: {"safety": float(rng.uniform(0.6, 0.9)), "performance": float(rng.uniform(0.3, 1.0))}
            for c in CONFIGS}


def _history(rng: np.random.Generator, cycles: int) -> list[dict[str, float]]:
    """Return 20 Hz observer columns in a cluttered spot (od ~ 0.35, where the fast design fails)."""
    return [{"safety": float(rng.uniform(0.7, 1.0)), "performance": 0.8, "narrowness_1m": float(rng.uniform(1.4, 1.6)),
             "od_front_1m": float(rng.uniform(0.33, 0.37)), "d_obs": 1.0} for _ in range(cycles)]


def naive_reason(estimates: dict[str, dict[str, float]], pipelines: dict[str, Pipeline],
                 samples: list[dict[str, float]], running: str) -> str | None:
    """Return the design to switch to, rebuilding everything and predicting with scikit-learn per design."""
    table = [{"config": c, "safety": estimates[c]["safety"], "performance": estimates[c]["performance"]}
             for c in CONFIGS]
    recent = samples[-WINDOW:]
    measured = float(np.mean([s["safety"] for s in recent]))
    x = np.array([[np.mean([s[FEATURES[0]] for s in recent]), np.mean([s[FEATURES[1]] for s in recent])]])
    for row in table:
        row["predicted"] = float(np.clip(pipelines[row["config"]].predict(x)[0], 0.0, 1.0))
    by_config = {row["config"]: row for row in table}
    measured_error = measured < NFR_SAFETY
    if not (measured_error or by_config[running]["predicted"] < NFR_SAFETY):
        return None
    pool = [r for r in table if not (measured_error and r["config"] == running)]
    fine = [r for r in pool if r["predicted"] >= NFR_SAFETY]
    if fine:
        return max(fine, key=lambda r: r["performance"])["config"]
    return max(pool, key=lambda r: (r["predicted"], r["performance"]))["config"]


def run(quick: bool = False) -> list[dict]:
    """Time Analyze + Plan of the metacontroller against the naive rebuild-and-sklearn version."""
    rng = np.random.default_rng(11)
    pipelines = _fit_pipelines(rng)
    models = {c: _as_model(c, p) for c, p in pipelines.items()}
    estimates = _estimates(rng)
    mc = Metacontroller(KnowledgeBase.from_estimates(estimates), models=models)
    cycles = 21
    history = _history(rng, cycles)
    for k, metrics in enumerate(history[:-1]):
        mc.on_cycle(0.05 * k, metrics, START)
    # every other 20 Hz cycle is sampled at 10 Hz: the naive version sees the same samples
    sampled = history[: cycles - 1: 2]
    t = 0.05 * (cycles - 2)
    decision = mc.analyze_and_plan(t)
    expected = naive_reason(estimates, pipelines, sampled, START)
    if decision.chosen != expected or decision.chosen is None or decision.source != "models":
        raise RuntimeError(f"reasoning disagrees with the naive reference: {decision.chosen} != {expected}")
    fast_s = median_seconds(lambda: mc.analyze_and_plan(t), repeats=300 if quick else 3000, warmup=20)
    naive_s = median_seconds(lambda: naive_reason(estimates, pipelines, sampled, START),
                             repeats=10 if quick else 60, warmup=2)
    clock = [cycles - 1]

    def one_second() -> None:
        for _ in range(20):
            clock[0] += 1
            mc.on_cycle(0.05 * clock[0], history[clock[0] % cycles], START)

    # 20 control cycles hold 10 samples and one reasoning: the loop's amortised cost per control cycle
    cycle_s = median_seconds(one_second, repeats=30 if quick else 300, warmup=2) / 20
    predicted = decision.expected_running[SAFETY]
    return [
        result("reason_cycle_ms", fast_s * 1e3, "ms", designs=len(CONFIGS), degree=DEGREE,
               baseline="rebuild table + sklearn PolynomialFeatures/LinearRegression per design",
               baseline_ms=round(naive_s * 1e3, 4), speedup=round(naive_s / fast_s, 1), target_ms=1.0,
               chosen=decision.chosen, predicted_running=round(predicted, 4) if math.isfinite(predicted) else None),
        result("metacontroller_cycle_ms", cycle_s * 1e3, "ms", note="on_cycle cost per 20 Hz cycle, amortised"),
    ]


if __name__ == "__main__":
    for figure in run():
        print(figure)
