"""Run-time quality models: scalar and vector safety predictions from plain parameters.

Predictions are clipped to [0, 1], the range of the safety observer, so a model never promises a
safety above 1 or below 0 however far the environment lies outside the training data.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numba
import numpy as np


@runtime_checkable
class QualityModel(Protocol):
    """Predicts a configuration's step safety from one narrowness and one obstacle-density value."""

    config: str
    family: str
    features: tuple[str, str]

    def predict(self, narrowness: float, od: float) -> float:
        """Return the predicted safety in [0, 1] at one environment measurement."""
        ...

    def predict_many(self, narrowness: np.ndarray, od: np.ndarray) -> np.ndarray:
        """Return the predicted safety in [0, 1] at each pair of measurements."""
        ...


def _check_scalar(narrowness: float, od: float) -> None:
    """Raise ValueError unless both inputs are finite."""
    if not (math.isfinite(narrowness) and math.isfinite(od)):
        raise ValueError(f"quality model inputs must be finite, got narrowness={narrowness}, od={od}")


def _check_arrays(narrowness: np.ndarray, od: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return both inputs as float64 arrays of one shape, or raise ValueError."""
    n = np.asarray(narrowness, dtype=np.float64)
    o = np.asarray(od, dtype=np.float64)
    if n.shape != o.shape:
        raise ValueError(f"narrowness and od must have the same shape, got {n.shape} and {o.shape}")
    if not (np.isfinite(n).all() and np.isfinite(o).all()):
        raise ValueError("quality model inputs must be finite")
    return n, o


@dataclass(frozen=True, eq=False)
class PolynomialQualityModel:
    """A polynomial (or linear) safety model evaluated by two-level Horner's rule.

    ``coefficients[i][j]`` multiplies ``u**i * v**j`` with ``u = (narrowness - center[0]) / scale[0]``
    and ``v = (od - center[1]) / scale[1]``; row ``i`` has ``degree - i + 1`` entries. The scalar path
    uses plain Python floats (no array allocation, no dispatch) and the vector path the same operations
    in the same order, so both give bit-identical results.
    """

    config: str
    family: str
    features: tuple[str, str]
    degree: int
    center: tuple[float, float]
    scale: tuple[float, float]
    coefficients: tuple[tuple[float, ...], ...]
    _horner: tuple[tuple[float, ...], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Precompute the coefficient rows in Horner order (highest powers first)."""
        rows = tuple(tuple(float(c) for c in reversed(row)) for row in reversed(self.coefficients))
        object.__setattr__(self, "_horner", rows)

    def predict(self, narrowness: float, od: float) -> float:
        """Return the predicted safety in [0, 1].

        Raises:
            ValueError: If an input is not finite.
        """
        _check_scalar(narrowness, od)
        u = (float(narrowness) - self.center[0]) / self.scale[0]
        v = (float(od) - self.center[1]) / self.scale[1]
        acc = 0.0
        for row in self._horner:
            inner = 0.0
            for c in row:
                inner = inner * v + c
            acc = acc * u + inner
        return min(max(acc, 0.0), 1.0)

    def predict_many(self, narrowness: np.ndarray, od: np.ndarray) -> np.ndarray:
        """Return the predicted safety in [0, 1] for each pair (same shape as the inputs).

        Raises:
            ValueError: If the shapes differ or an input is not finite.
        """
        n, o = _check_arrays(narrowness, od)
        u = (n - self.center[0]) / self.scale[0]
        v = (o - self.center[1]) / self.scale[1]
        acc = np.zeros_like(u)
        for row in self._horner:
            inner = np.zeros_like(v)
            for c in row:
                inner = inner * v + c
            acc = acc * u + inner
        return np.minimum(np.maximum(acc, 0.0), 1.0)


@numba.njit(cache=True)
def _forest_one(
    links: np.ndarray, threshold: np.ndarray, value: np.ndarray, roots: np.ndarray, x0: float, x1: float
) -> float:
    """Return the mean leaf value of all trees at one point (links rows: feature, left, right)."""
    # scikit-learn compares float32 inputs against float64 thresholds; doing the same keeps splits identical.
    f0 = np.float32(x0)
    f1 = np.float32(x1)
    total = 0.0
    for k in range(roots.shape[0]):
        node = roots[k]
        while links[node, 1] >= 0:
            xv = f0 if links[node, 0] == 0 else f1
            node = links[node, 1] if xv <= threshold[node] else links[node, 2]
        total += value[node]
    return total / roots.shape[0]


@numba.njit(cache=True)
def _forest_many(
    links: np.ndarray, threshold: np.ndarray, value: np.ndarray, roots: np.ndarray, x0: np.ndarray, x1: np.ndarray
) -> np.ndarray:
    """Return the mean leaf value of all trees at each point."""
    out = np.empty(x0.shape[0])
    for i in range(x0.shape[0]):
        out[i] = _forest_one(links, threshold, value, roots, x0[i], x1[i])
    return out


@dataclass(frozen=True, eq=False)
class ForestQualityModel:
    """A random-forest safety model evaluated by a compiled tree walk over flat node arrays."""

    config: str
    family: str
    features: tuple[str, str]
    roots: np.ndarray
    feature: np.ndarray
    threshold: np.ndarray
    left: np.ndarray
    right: np.ndarray
    value: np.ndarray
    _links: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Pack feature and child indices into one contiguous array for the kernel."""
        links = np.ascontiguousarray(np.stack([self.feature, self.left, self.right], axis=1), dtype=np.int64)
        object.__setattr__(self, "_links", links)

    def predict(self, narrowness: float, od: float) -> float:
        """Return the predicted safety in [0, 1].

        Raises:
            ValueError: If an input is not finite.
        """
        _check_scalar(narrowness, od)
        p = _forest_one(self._links, self.threshold, self.value, self.roots, float(narrowness), float(od))
        return min(max(p, 0.0), 1.0)

    def predict_many(self, narrowness: np.ndarray, od: np.ndarray) -> np.ndarray:
        """Return the predicted safety in [0, 1] for each pair (same shape as the inputs).

        Raises:
            ValueError: If the shapes differ or an input is not finite.
        """
        n, o = _check_arrays(narrowness, od)
        p = _forest_many(self._links, self.threshold, self.value, self.roots, n.ravel(), o.ravel())
        return np.minimum(np.maximum(p, 0.0), 1.0).reshape(n.shape)


def polynomial_model(
    config: str,
    family: str,
    features: Sequence[str],
    *,
    center: Sequence[float],
    scale: Sequence[float],
    coefficients: Sequence[Sequence[float]],
) -> PolynomialQualityModel:
    """Return a polynomial model from plain parameters (see ``PolynomialQualityModel``)."""
    return PolynomialQualityModel(
        config=config,
        family=family,
        features=(features[0], features[1]),
        degree=len(coefficients) - 1,
        center=(float(center[0]), float(center[1])),
        scale=(float(scale[0]), float(scale[1])),
        coefficients=tuple(tuple(float(c) for c in row) for row in coefficients),
    )


def forest_model(
    config: str,
    features: Sequence[str],
    *,
    roots: Sequence[int],
    feature: Sequence[int],
    threshold: Sequence[float],
    left: Sequence[int],
    right: Sequence[int],
    value: Sequence[float],
) -> ForestQualityModel:
    """Return a forest model from plain node arrays (see ``ForestRegressor.node_arrays``)."""
    return ForestQualityModel(
        config=config,
        family="random_forest",
        features=(features[0], features[1]),
        roots=np.asarray(roots, dtype=np.int64),
        feature=np.asarray(feature, dtype=np.int64),
        threshold=np.asarray(threshold, dtype=np.float64),
        left=np.asarray(left, dtype=np.int64),
        right=np.asarray(right, dtype=np.int64),
        value=np.asarray(value, dtype=np.float64),
    )
