"""Scikit-learn estimators of the model families, each exportable to plain parameters.

The three CV-chosen families (``linear``, ``polynomial``, ``random_forest``) and the paper's own:
``paper``, ``PolynomialFeatures(5)`` + ``LinearRegression`` on the raw features (no standardisation).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import LinearRegression
from sklearn.model_selection import GroupKFold, cross_validate
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import PolynomialFeatures
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

FAMILIES = ("linear", "polynomial", "random_forest")
PAPER_FAMILY = "paper"
PAPER_DEGREE = 5
DEGREES = (1, 2, 3, 4, 5, 6)


class PolynomialRegressor(RegressorMixin, BaseEstimator):
    """Least-squares polynomial of a given total degree in two standardised features.

    The fitted polynomial is ``sum_{i+j<=degree} coefficients_[i, j] * u**i * v**j`` with
    ``u, v = (X - center_) / scale_``; without standardisation ``center_`` is 0 and ``scale_`` is 1,
    so a degree-1 fit is an ordinary linear regression on the raw features.
    """

    def __init__(self, *, degree: int = 2, standardize: bool = True) -> None:
        """Store the hyper-parameters (scikit-learn convention: no validation here)."""
        self.degree = degree
        self.standardize = standardize

    def fit(self, X: Any, y: Any) -> PolynomialRegressor:
        """Fit the polynomial by least squares.

        Args:
            X: Array of shape (n, 2): narrowness, obstacle density.
            y: Target of shape (n,).

        Returns:
            self.

        Raises:
            ValueError: If ``degree`` is not in 1..6 or the data are not two finite features.
        """
        if not (isinstance(self.degree, int | np.integer) and 1 <= self.degree <= max(DEGREES)):
            raise ValueError(f"degree must be an integer in 1..{max(DEGREES)}, got {self.degree!r}")
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        if X.shape[1] != 2:
            raise ValueError(f"PolynomialRegressor needs exactly 2 features, got {X.shape[1]}")
        if self.standardize:
            center = X.mean(axis=0)
            scale = X.std(axis=0)
            scale[scale == 0.0] = 1.0
        else:
            center, scale = np.zeros(2), np.ones(2)
        self.center_ = center
        self.scale_ = scale
        self.features_ = PolynomialFeatures(degree=int(self.degree), include_bias=False)
        self.regression_ = LinearRegression().fit(self.features_.fit_transform((X - center) / scale), y)
        coefficients = np.zeros((self.degree + 1, self.degree + 1))
        coefficients[0, 0] = self.regression_.intercept_
        for (i, j), c in zip(self.features_.powers_, self.regression_.coef_, strict=True):
            coefficients[i, j] = c
        self.coefficients_ = coefficients
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Return the unclipped polynomial at each row of ``X``.

        Raises:
            sklearn.exceptions.NotFittedError: If called before ``fit``.
        """
        check_is_fitted(self, "coefficients_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self.regression_.predict(self.features_.transform((X - self.center_) / self.scale_))


class PaperPolynomial(RegressorMixin, BaseEstimator):
    """The paper's model: ``make_pipeline(PolynomialFeatures(5), LinearRegression())`` on the raw features.

    After ``fit`` it exposes the same plain parameters as ``PolynomialRegressor`` (``degree``,
    ``center_`` = 0, ``scale_`` = 1, ``coefficients_[i, j]`` of ``narrowness**i * od**j``, the intercept
    in ``[0, 0]``), so it is exported to the same model-file section; ``pipeline_`` is the fitted
    scikit-learn pipeline itself.
    """

    def __init__(self) -> None:
        """No hyper-parameters: the degree is fixed at the paper's 5."""

    @property
    def degree(self) -> int:
        """The polynomial degree (5)."""
        return PAPER_DEGREE

    def fit(self, X: Any, y: Any) -> PaperPolynomial:
        """Fit the pipeline by least squares on (narrowness, obstacle density).

        Raises:
            ValueError: If the data are not two finite features.
        """
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        if X.shape[1] != 2:
            raise ValueError(f"PaperPolynomial needs exactly 2 features, got {X.shape[1]}")
        pipeline: Pipeline = make_pipeline(PolynomialFeatures(PAPER_DEGREE), LinearRegression()).fit(X, y)
        features: PolynomialFeatures = pipeline[0]
        regression: LinearRegression = pipeline[1]
        coefficients = np.zeros((PAPER_DEGREE + 1, PAPER_DEGREE + 1))
        coefficients[0, 0] = regression.intercept_
        for (i, j), c in zip(features.powers_, regression.coef_, strict=True):
            coefficients[i, j] += c  # the bias column's coefficient (0 with an intercept) adds to [0, 0]
        self.pipeline_ = pipeline
        self.center_ = np.zeros(2)
        self.scale_ = np.ones(2)
        self.coefficients_ = coefficients
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Return the pipeline's (unclipped) prediction at each row of ``X``.

        Raises:
            sklearn.exceptions.NotFittedError: If called before ``fit``.
        """
        check_is_fitted(self, "pipeline_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self.pipeline_.predict(X)


class PolynomialDegreeCV(RegressorMixin, BaseEstimator):
    """Polynomial whose degree is chosen by GroupKFold cross-validation over environment datasets.

    The chosen degree is the smallest whose mean fold MSE is within one standard error of the best
    (the one-standard-error rule), so noise alone does not push the degree up; the final polynomial is
    refitted on all the data given to ``fit``.
    """

    def __init__(self, *, degrees: Sequence[int] = DEGREES, n_folds: int = 5, standardize: bool = True) -> None:
        """Store the hyper-parameters (scikit-learn convention: no validation here)."""
        self.degrees = degrees
        self.n_folds = n_folds
        self.standardize = standardize

    def fit(self, X: Any, y: Any, groups: Any = None) -> PolynomialDegreeCV:
        """Choose the degree by grouped cross-validation, then refit on all rows.

        Args:
            X: Array of shape (n, 2).
            y: Target of shape (n,).
            groups: Environment-dataset label of each row; folds never split a group.

        Returns:
            self.

        Raises:
            ValueError: If ``groups`` is missing or has fewer than two distinct values.
        """
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        if groups is None:
            raise ValueError("PolynomialDegreeCV.fit needs groups (the environment dataset of each row)")
        groups = np.asarray(groups)
        n_groups = len(np.unique(groups))
        if n_groups < 2:
            raise ValueError(f"grouped cross-validation needs at least 2 groups, got {n_groups}")
        cv = GroupKFold(n_splits=min(self.n_folds, n_groups))
        means, errors = {}, {}
        # Many tiny least-squares fits: threaded BLAS only adds contention on a shared machine.
        with threadpool_limits(limits=1):
            for degree in self.degrees:
                folds = cross_validate(
                    PolynomialRegressor(degree=int(degree), standardize=self.standardize),
                    X,
                    y,
                    groups=groups,
                    cv=cv,
                    scoring="neg_mean_squared_error",
                )
                mse = -folds["test_score"]
                means[int(degree)] = float(mse.mean())
                errors[int(degree)] = float(mse.std(ddof=1) / np.sqrt(len(mse))) if len(mse) > 1 else 0.0
        best = min(means, key=lambda d: (means[d], d))
        self.degree_ = min(d for d in means if means[d] <= means[best] + errors[best])
        self.cv_mse_ = means
        self.cv_mse_se_ = errors
        self.best_estimator_ = PolynomialRegressor(degree=self.degree_, standardize=self.standardize).fit(X, y)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Return the refitted polynomial at each row of ``X``.

        Raises:
            sklearn.exceptions.NotFittedError: If called before ``fit``.
        """
        check_is_fitted(self, "best_estimator_")
        return self.best_estimator_.predict(X)


class ForestRegressor(RegressorMixin, BaseEstimator):
    """A small random forest whose trees are exported as plain node arrays.

    Kept small (few, shallow trees) so the model file stays in the hundreds of kilobytes and a
    scalar prediction is a few hundred node visits.
    """

    def __init__(
        self, *, n_estimators: int = 20, max_depth: int = 6, min_samples_leaf: int = 20, random_state: int = 0
    ) -> None:
        """Store the hyper-parameters (scikit-learn convention: no validation here)."""
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.random_state = random_state

    def fit(self, X: Any, y: Any) -> ForestRegressor:
        """Fit the forest (single-threaded, so the result depends only on ``random_state``).

        Returns:
            self.
        """
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        self.forest_ = RandomForestRegressor(
            n_estimators=self.n_estimators,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.random_state,
            n_jobs=1,
        ).fit(X, y)
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Return the forest's mean prediction at each row of ``X``.

        Raises:
            sklearn.exceptions.NotFittedError: If called before ``fit``.
        """
        check_is_fitted(self, "forest_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self.forest_.predict(X)

    def node_arrays(self) -> dict[str, list[Any]]:
        """Return all trees as concatenated node arrays with global child indices.

        Returns:
            ``roots`` (first node of each tree), and per node ``feature`` (-1 at leaves), ``threshold``
            (go left when ``float32(x[feature]) <= threshold``, as scikit-learn does), ``left`` and
            ``right`` (-1 at leaves) and ``value`` (mean target of the node's training samples).

        Raises:
            sklearn.exceptions.NotFittedError: If called before ``fit``.
        """
        check_is_fitted(self, "forest_")
        roots, feature, threshold, left, right, value = [], [], [], [], [], []
        for tree in self.forest_.estimators_:
            t = tree.tree_
            offset = len(feature)
            roots.append(offset)
            leaf = t.children_left < 0
            feature += np.where(leaf, -1, t.feature).tolist()
            threshold += np.where(leaf, 0.0, t.threshold).tolist()
            left += np.where(leaf, -1, t.children_left + offset).tolist()
            right += np.where(leaf, -1, t.children_right + offset).tolist()
            value += t.value[:, 0, 0].tolist()
        return {
            "roots": roots,
            "feature": feature,
            "threshold": threshold,
            "left": left,
            "right": right,
            "value": value,
        }


def make_estimator(family: str, *, random_state: int = 0) -> BaseEstimator:
    """Return an unfitted estimator of ``family``.

    Args:
        family: One of ``linear``, ``polynomial``, ``random_forest``, ``paper``.
        random_state: Seed of the random forest (the other families are deterministic).

    Returns:
        The estimator; ``PolynomialDegreeCV`` for ``polynomial`` (its ``fit`` takes ``groups``).

    Raises:
        ValueError: If the family is unknown.
    """
    if family == "linear":
        return PolynomialRegressor(degree=1, standardize=False)
    if family == "polynomial":
        return PolynomialDegreeCV()
    if family == "random_forest":
        return ForestRegressor(random_state=random_state)
    if family == PAPER_FAMILY:
        return PaperPolynomial()
    raise ValueError(f"unknown model family {family!r}; expected one of {', '.join((*FAMILIES, PAPER_FAMILY))}")
