"""Estimators of the three families: scikit-learn conventions, degree selection, exact export."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from ctxnav.models import estimators
from ctxnav.models.estimators import ForestRegressor, PolynomialDegreeCV, PolynomialRegressor, make_estimator
from ctxnav.models.training import export_model

FEATURES = ("narrowness_1m", "od_front_1m")


def _grouped_data(degree: int, noise: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return 20 groups of 150 rows whose target is a known polynomial of total degree ``degree``."""
    rng = np.random.default_rng(seed)
    n = 1200
    X = np.column_stack([rng.uniform(0.3, 3.6, n), rng.uniform(0.0, 0.8, n)])
    u, v = X[:, 0] - 1.8, X[:, 1] - 0.4
    # A dominant top-degree term so the true degree is clearly identifiable.
    y = 0.4 + 0.1 * u - 0.3 * v + 0.15 * u**degree + 0.2 * (u ** (degree - 1)) * v + rng.normal(0, noise, n)
    groups = np.repeat([f"env/{k}" for k in range(20)], n // 20)
    return X, y, groups


@pytest.mark.parametrize("true_degree", [2, 3, 4, 5])
def test_grouped_cv_recovers_the_true_degree(true_degree: int) -> None:
    X, y, groups = _grouped_data(true_degree, noise=0.01)
    fitted = PolynomialDegreeCV().fit(X, y, groups=groups)
    assert fitted.degree_ == true_degree
    assert set(fitted.cv_mse_) == {1, 2, 3, 4, 5, 6}


def test_degree_cv_folds_never_split_a_group(monkeypatch: pytest.MonkeyPatch) -> None:
    X, y, groups = _grouped_data(2, noise=0.05)
    seen: list[tuple[set[str], set[str]]] = []
    real = estimators.cross_validate

    def spy(estimator, X_, y_, *, groups, cv, scoring):  # type: ignore[no-untyped-def]
        """Record the folds, then run the real cross-validation."""
        for train, test in cv.split(X_, y_, groups):
            seen.append((set(groups[train]), set(groups[test])))
        return real(estimator, X_, y_, groups=groups, cv=cv, scoring=scoring)

    monkeypatch.setattr(estimators, "cross_validate", spy)
    PolynomialDegreeCV(degrees=(1, 2)).fit(X, y, groups=groups)
    assert len(seen) == 10
    for train_groups, test_groups in seen:
        assert train_groups.isdisjoint(test_groups)


def test_linear_is_ordinary_least_squares_on_raw_features() -> None:
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 0.5]])
    y = 0.5 + 0.2 * X[:, 0] - 0.4 * X[:, 1]
    fitted = make_estimator("linear").fit(X, y)
    assert fitted.coefficients_[0, 0] == pytest.approx(0.5)
    assert fitted.coefficients_[1, 0] == pytest.approx(0.2)
    assert fitted.coefficients_[0, 1] == pytest.approx(-0.4)
    assert fitted.center_.tolist() == [0.0, 0.0] and fitted.scale_.tolist() == [1.0, 1.0]


@pytest.mark.parametrize("degree", [1, 3, 6])
def test_horner_export_matches_the_sklearn_pipeline(degree: int) -> None:
    X, y, _ = _grouped_data(3, noise=0.05)
    fitted = PolynomialRegressor(degree=degree).fit(X, y)
    model = export_model(fitted, config="c", family="polynomial", features=FEATURES)
    expected = np.clip(fitted.predict(X), 0.0, 1.0)
    np.testing.assert_allclose(model.predict_many(X[:, 0], X[:, 1]), expected, rtol=0, atol=1e-12)


def test_forest_export_reproduces_sklearn_exactly() -> None:
    X, y, _ = _grouped_data(3, noise=0.05)
    y = np.clip(y, 0.0, 1.0)
    fitted = ForestRegressor(random_state=4).fit(X, y)
    model = export_model(fitted, config="c", family="random_forest", features=FEATURES)
    np.testing.assert_array_equal(model.predict_many(X[:, 0], X[:, 1]), fitted.predict(X))
    arrays = fitted.node_arrays()
    assert len(arrays["roots"]) == 20 and all(len(arrays[k]) == len(arrays["value"]) for k in arrays if k != "roots")


@pytest.mark.parametrize(
    "estimator", [PolynomialRegressor(degree=2), PolynomialDegreeCV(), ForestRegressor()], ids=type
)
def test_predict_before_fit_raises_not_fitted(estimator: object) -> None:
    with pytest.raises(NotFittedError, match="not fitted yet"):
        estimator.predict(np.zeros((2, 2)))  # type: ignore[attr-defined]


def test_constructor_only_stores_keyword_hyper_parameters() -> None:
    est = PolynomialRegressor(degree=4, standardize=False)
    assert est.get_params() == {"degree": 4, "standardize": False}
    assert clone(est).get_params() == est.get_params()
    with pytest.raises(TypeError):
        PolynomialRegressor(4)  # type: ignore[misc]
    fitted = est.fit(np.random.default_rng(0).random((30, 2)), np.random.default_rng(1).random(30))
    assert fitted is est


def test_estimator_input_errors() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"degree must be an integer in 1\.\.6"):
        PolynomialRegressor(degree=7).fit(rng.random((10, 2)), rng.random(10))
    with pytest.raises(ValueError, match="exactly 2 features"):
        PolynomialRegressor().fit(rng.random((10, 3)), rng.random(10))
    with pytest.raises(ValueError, match="needs groups"):
        PolynomialDegreeCV().fit(rng.random((10, 2)), rng.random(10))
    with pytest.raises(ValueError, match="at least 2 groups"):
        PolynomialDegreeCV().fit(rng.random((10, 2)), rng.random(10), groups=np.zeros(10))
    with pytest.raises(ValueError, match="unknown model family 'svm'"):
        make_estimator("svm")
