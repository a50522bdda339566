"""Run-time models: clipping, input checks, scalar/vector agreement, the QualityModel contract."""

from __future__ import annotations

import numpy as np
import pytest

from ctxnav.models import ForestQualityModel, PolynomialQualityModel, QualityModel, TrainingResult
from ctxnav.models.quality_model import forest_model, polynomial_model


def _poly() -> PolynomialQualityModel:
    """Return a hand-written degree-2 polynomial model."""
    # s = 0.5 + 0.1·u − 0.2·v + 0.05·u² with u = (n − 1)/2, v = od/0.5.
    return polynomial_model(
        "c", "polynomial", ("narrowness_1m", "od_front_1m"),
        center=(1.0, 0.0), scale=(2.0, 0.5), coefficients=[[0.5, -0.2, 0.0], [0.1, 0.0], [0.05]],
    )  # fmt: skip


def _stump() -> ForestQualityModel:
    """Return a hand-written forest of two stumps."""
    # Two one-split trees: od <= 0.25 → 0.9 else 0.3; narrowness <= 1.0 → 0.2 else 0.8.
    return forest_model(
        "c", ("narrowness_1m", "od_front_1m"),
        roots=[0, 3], feature=[1, -1, -1, 0, -1, -1], threshold=[0.25, 0, 0, 1.0, 0, 0],
        left=[1, -1, -1, 4, -1, -1], right=[2, -1, -1, 5, -1, -1], value=[0.6, 0.9, 0.3, 0.5, 0.2, 0.8],
    )  # fmt: skip


def test_polynomial_by_hand() -> None:
    model = _poly()
    # n = 3, od = 0.25: u = 1, v = 0.5 → 0.5 + 0.1 − 0.1 + 0.05 = 0.55.
    assert model.predict(3.0, 0.25) == pytest.approx(0.55, abs=1e-15)
    assert model.predict_many(np.array([3.0]), np.array([0.25]))[0] == model.predict(3.0, 0.25)


def test_forest_by_hand() -> None:
    model = _stump()
    assert model.predict(0.5, 0.1) == pytest.approx((0.9 + 0.2) / 2)
    assert model.predict(2.0, 0.5) == pytest.approx((0.3 + 0.8) / 2)
    assert model.predict(1.0, 0.25) == pytest.approx((0.9 + 0.2) / 2)  # thresholds go left when equal


@pytest.mark.parametrize("make", [_poly, _stump])
def test_predictions_are_clipped_and_scalar_equals_vector(make: object) -> None:
    model = make()  # type: ignore[operator]
    rng = np.random.default_rng(0)
    n, od = rng.uniform(-50, 50, 1000), rng.uniform(-5, 5, 1000)
    many = model.predict_many(n, od)
    assert many.min() >= 0.0 and many.max() <= 1.0
    assert [model.predict(a, b) for a, b in zip(n, od, strict=True)] == many.tolist()
    assert model.predict_many(n.reshape(10, 100), od.reshape(10, 100)).shape == (10, 100)
    assert isinstance(model, QualityModel)


@pytest.mark.parametrize("make", [_poly, _stump])
def test_bad_inputs_raise(make: object) -> None:
    model = make()  # type: ignore[operator]
    with pytest.raises(ValueError, match="must be finite"):
        model.predict(float("nan"), 0.1)
    with pytest.raises(ValueError, match="must be finite"):
        model.predict_many(np.array([1.0]), np.array([np.inf]))
    with pytest.raises(ValueError, match=r"same shape, got \(2,\) and \(3,\)"):
        model.predict_many(np.zeros(2), np.zeros(3))


def test_trained_models_expose_the_contract(trained: TrainingResult) -> None:
    for config, model in trained.models.items():
        assert model.config == config
        assert model.features == ("narrowness_1m", "od_front_1m")
        assert isinstance(model.predict(1.5, 0.2), float)
