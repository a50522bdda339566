"""Quality-model speed: scalar prediction per family, one 16-model reasoning sweep, full-campaign training."""

from __future__ import annotations

import tempfile
import time
from typing import Any

import numpy as np

from ctxnav.models.estimators import ForestRegressor, PolynomialRegressor
from ctxnav.models.synthetic import synthetic_campaign
from ctxnav.models.training import export_model, train_models

from harness import median_seconds, result

CONFIGS = [f"{p}_v{v}_a{a}_b{b}" for p in ("dwa", "teb") for v in (1, 2) for a in (0, 1) for b in (0, 1)]
FEATURES = ("narrowness_1m", "od_front_1m")


def _per_call_us(fn: Any, calls: int, repeats: int) -> float:
    """Return the median microseconds per call of ``fn`` over batches of ``calls`` calls."""

    def batch() -> None:
        """Call ``fn`` ``calls`` times."""
        for _ in range(calls):
            fn()

    return median_seconds(batch, repeats=repeats) / calls * 1e6


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Return µs per scalar predict for each family (vs scikit-learn's predict), and training time."""
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0.3, 3.6, 5000), rng.uniform(0.0, 0.8, 5000)])
    y = np.clip(0.5 + 0.2 * np.tanh(X[:, 0] - 1.6) - 0.6 * X[:, 1] + rng.normal(0, 0.05, 5000), 0, 1)
    calls, repeats = (2000, 5) if quick else (20000, 9)
    figures = []
    fitted = {
        "linear": PolynomialRegressor(degree=1, standardize=False).fit(X, y),
        "polynomial_deg6": PolynomialRegressor(degree=6).fit(X, y),
        "random_forest": ForestRegressor().fit(X, y),
    }
    models = {}
    for name, estimator in fitted.items():
        family = "random_forest" if name == "random_forest" else name.split("_")[0]
        model = export_model(estimator, config="c", family=family, features=FEATURES)
        models[name] = model
        assert np.allclose(model.predict_many(X[:, 0], X[:, 1]), np.clip(estimator.predict(X), 0, 1), atol=1e-12)
        ours = _per_call_us(lambda m=model: m.predict(1.3, 0.2), calls, repeats)
        baseline = _per_call_us(
            lambda e=estimator, r=np.array([[1.3, 0.2]]): e.predict(r), max(20, calls // 100), repeats
        )
        figures.append(
            result(f"model_predict_{name}_us", ours, "us", sklearn_predict_us=round(baseline, 3), ratio=baseline / ours)
        )
    sweep = [models["random_forest"] if i % 2 else models["polynomial_deg6"] for i in range(16)]
    figures.append(
        result(
            "model_sweep_16_us",
            _per_call_us(lambda: [m.predict(1.3, 0.2) for m in sweep], calls // 16, repeats),
            "us",
            note="8 degree-6 polynomials + 8 forests, one reasoning cycle; budget 1000 us",
        )
    )
    configs = CONFIGS[:2] if quick else CONFIGS
    df = synthetic_campaign(configs=configs, steps=400, seed=1)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        train_models(df, out, seed=0)
        elapsed = time.perf_counter() - t0
    figures.append(result("model_train_campaign_s", elapsed, "s", configs=len(configs), rows=len(df)))
    return figures


if __name__ == "__main__":
    import json

    for figure in run(quick=False):
        print(json.dumps(figure))
