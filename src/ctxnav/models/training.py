"""Training protocol of the safety models (paper §IV-B) and the outputs of ``ctxnav train``.

Per configuration: rows of corridor runs, split by environment dataset (env_type, instance) into
train/test ``n_splits`` times; each family is fitted on every split's training part and the split with
the best test R² is kept (the best, not the last fitted). The family used at run time is the one with
the best mean test R² over the splits (a grouped cross-validation); store runs are only scored.

The paper's family (``families=("paper",)``, ``ctxnav train --family paper``) follows the paper's own
protocol instead: successful runs only (``ctxnav.data.dataset.successful_runs``), 100 ms mean bins
(``bin_runs``), ``GroupKFold`` over run groups (``paper_group_splits``) and the split with the best test
R² kept. It is trained on its own and never mixed with the CV-chosen families, whose scores stand on
other samples. ``scores.csv`` names the family and the sampling (``rows``: every logged step;
``bins_100ms``) of every score.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.metrics import mean_squared_error, r2_score
from threadpoolctl import threadpool_limits

from ctxnav.data.backends import LocalBackend
from ctxnav.data.outdir import check_output_dir, prepare_output_dir
from ctxnav.models.errors import TrainingDataError
from ctxnav.models.estimates import QualityEstimate, compute_estimates, write_estimates
from ctxnav.models.estimators import (
    FAMILIES,
    PAPER_FAMILY,
    ForestRegressor,
    PaperPolynomial,
    PolynomialDegreeCV,
    PolynomialRegressor,
    make_estimator,
)
from ctxnav.models.modelfile import (
    ESTIMATES_FILE,
    FORMAT,
    FORMAT_VERSION,
    ModelFile,
    build_model,
    write_model_file,
    write_text_atomic,
)
from ctxnav.models.quality_model import QualityModel
from ctxnav.models.splits import DatasetSplit, EnvironmentDataset, environment_splits, paper_group_splits

DEFAULT_FEATURES = ("narrowness_1m", "od_front_1m")
TARGET = "safety"
RUN_KEYS = ("run_id", "config", "env_type", "instance", "seed")
TRAINING_PREFIX = "corridor"
VALIDATION_PREFIX = "store"
SCORE_COLUMNS = ("config", "family", "sampling", "split", "r2", "mse", "n_train", "n_test", "chosen", "cv_r2", "cv_mse",
                 "degree")
ROWS = "rows"  # every logged step of every finished run
BINS = "bins_100ms"  # the paper's: successful runs, 100 ms mean bins


@dataclass(frozen=True)
class SplitFit:
    """One family fitted on one split's training part and scored on its test part."""

    split: DatasetSplit
    estimator: Any
    model: QualityModel
    r2: float
    mse: float
    n_train: int
    n_test: int
    degree: int | None


@dataclass(frozen=True)
class FamilyOutcome:
    """The kept (best-test-score) fit of one family plus the scores of every split."""

    family: str
    best: SplitFit
    split_r2: tuple[float, ...]
    split_mse: tuple[float, ...]
    validation_r2: float | None
    validation_mse: float | None
    n_validation: int
    paper_validation_r2: float | None = None
    paper_validation_mse: float | None = None
    n_paper_validation: int = 0

    @property
    def cv_r2(self) -> float:
        """Return the mean test R² over all splits (the family-selection score)."""
        return float(np.mean(self.split_r2))

    @property
    def cv_mse(self) -> float:
        """Return the mean test MSE over all splits."""
        return float(np.mean(self.split_mse))


@dataclass(frozen=True)
class ConfigOutcome:
    """Everything trained for one configuration."""

    config: str
    chosen: str
    families: Mapping[str, FamilyOutcome]
    document: ModelFile
    validation_measured: np.ndarray
    validation_predicted: np.ndarray


@dataclass(frozen=True)
class TrainingResult:
    """Models, scores and estimates of one training; ``out_dir`` is None until written."""

    models: Mapping[str, QualityModel]
    outcomes: Mapping[str, ConfigOutcome]
    scores: pd.DataFrame
    estimates: Mapping[str, QualityEstimate]
    features: tuple[str, str]
    seed: int
    out_dir: Path | None = None
    sampling: str = ROWS


def _check_frame(df: pd.DataFrame, features: tuple[str, str]) -> pd.DataFrame:
    """Return the frame's needed columns in canonical row order, or raise TrainingDataError."""
    if not isinstance(df, pd.DataFrame):
        raise TrainingDataError(f"training data must be a pandas DataFrame, got {type(df).__name__}")
    if len(features) != 2 or not (features[0].startswith("narrowness_") and features[1].startswith("od_")):
        raise TrainingDataError(f"features must be (narrowness_*, od_*), got {tuple(features)}")
    needed = [*RUN_KEYS, "t", TARGET, *features]
    optional = [c for c in ("outcome", "contact", "collision") if c in df.columns]
    for column in needed:
        if column not in df.columns:
            raise TrainingDataError(f"training data: column '{column}' is missing")
    if "scan_valid" in df.columns:
        # rows flagged as a scan without a return carry NaN safety by design: they measured nothing
        df = df[pd.to_numeric(df["scan_valid"], errors="coerce") != 0.0]
    frame = df[needed + optional].copy()
    for column in ("run_id", "config", "env_type", "instance", "seed"):
        frame[column] = frame[column].astype(str)
    for column in ("t", TARGET, *features):
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(values)
        if bad.any():
            run = frame["run_id"].iloc[int(np.argmax(bad))]
            raise TrainingDataError(
                f"training data: column '{column}' has {int(bad.sum())} non-finite values (run {run})"
            )
        frame[column] = values
    if frame.empty:
        raise TrainingDataError("training data: the DataFrame has no rows")
    return frame.sort_values(["run_id", "t"], kind="mergesort").reset_index(drop=True)


def _dataset_labels(frame: pd.DataFrame) -> np.ndarray:
    """Return the ``env_type/instance`` label of every row."""
    return (frame["env_type"] + "/" + frame["instance"]).to_numpy()


def _data_sha256(frame: pd.DataFrame, features: tuple[str, str]) -> str:
    """Return the sha256 of the rows' run keys, time, features and target in canonical order."""
    digest = hashlib.sha256()
    for column in RUN_KEYS:
        digest.update(column.encode() + b"\0" + "\x1f".join(frame[column]).encode() + b"\0")
    for column in ("t", *features, TARGET):
        digest.update(column.encode() + b"\0" + np.ascontiguousarray(frame[column], dtype="<f8").tobytes())
    return digest.hexdigest()


def _split_seed(seed: int, index: int) -> int:
    """Return the random-forest seed of one split, independent of configuration order."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def _score(y: np.ndarray, predicted: np.ndarray) -> tuple[float, float]:
    """Return (R², MSE) of predictions."""
    return float(r2_score(y, predicted)), float(mean_squared_error(y, predicted))


def fit_split(
    family: str,
    frame: pd.DataFrame,
    split: DatasetSplit,
    *,
    config: str,
    features: tuple[str, str],
    seed: int,
) -> SplitFit:
    """Fit one family on a split's training datasets and score the clipped model on its test datasets.

    Args:
        family: Model family name.
        frame: Rows of one configuration (canonical order, from the training pool).
        split: Which environment datasets train and test.
        config: Configuration name.
        features: (narrowness column, OD column).
        seed: Training seed.

    Returns:
        The fit with its test R² and MSE.

    Raises:
        TrainingDataError: If a side of the split has no rows.
    """
    labels = _dataset_labels(frame)
    train = np.isin(labels, [d.label for d in split.train])
    test = np.isin(labels, [d.label for d in split.test])
    if not train.any() or not test.any():
        raise TrainingDataError(f"config {config}: split {split.index} has an empty train or test side")
    X = frame[list(features)].to_numpy(dtype=np.float64)
    y = frame[TARGET].to_numpy(dtype=np.float64)
    estimator = make_estimator(family, random_state=_split_seed(seed, split.index))
    if isinstance(estimator, PolynomialDegreeCV):
        estimator.fit(X[train], y[train], groups=labels[train])
    else:
        estimator.fit(X[train], y[train])
    model = export_model(estimator, config=config, family=family, features=features)
    r2, mse = _score(y[test], model.predict_many(X[test, 0], X[test, 1]))
    degree = (estimator.degree_ if isinstance(estimator, PolynomialDegreeCV)
              else estimator.degree if isinstance(estimator, PaperPolynomial) else None)
    return SplitFit(split, estimator, model, r2, mse, int(train.sum()), int(test.sum()), degree)


def run_family_protocol(
    family: str,
    frame: pd.DataFrame,
    splits: Sequence[DatasetSplit],
    *,
    config: str,
    features: tuple[str, str],
    seed: int,
    on_split: Callable[[], None] | None = None,
) -> list[SplitFit]:
    """Fit one family on every split and return the fits, best test R² first (ties: earlier split).

    Args:
        family: Model family name.
        frame: Rows of one configuration's training pool (canonical order).
        splits: The repeated dataset splits.
        config: Configuration name.
        features: (narrowness column, OD column).
        seed: Training seed.
        on_split: Called after each split (progress reporting).

    Returns:
        All fits, ordered by decreasing test R²; element 0 is the kept model.
    """
    fits = []
    with threadpool_limits(limits=1):
        for split in splits:
            fits.append(fit_split(family, frame, split, config=config, features=features, seed=seed))
            if on_split is not None:
                on_split()
    return sorted(fits, key=lambda f: (-f.r2, f.split.index))


def export_model(estimator: Any, *, config: str, family: str, features: tuple[str, str]) -> QualityModel:
    """Return the run-time model of a fitted estimator, built through the model-file schema.

    Going through the same document as ``save``/``load`` guarantees the in-memory model and the
    loaded one evaluate identical parameters.

    Args:
        estimator: A fitted ``PolynomialRegressor``, ``PolynomialDegreeCV`` or ``ForestRegressor``.
        config: Configuration name.
        family: Family name recorded in the model.
        features: (narrowness column, OD column).

    Returns:
        The run-time model.
    """
    training = {
        "data_sha256": "0" * 64,
        "target": TARGET,
        "n_rows": 0,
        "seed": 0,
        "split_index": 0,
        "train_datasets": [],
        "test_datasets": [],
    }
    return build_model(_model_document(config, family, estimator, features, training))


def _versions() -> dict[str, str]:
    """Return the versions of the packages that produced a model."""
    versions = {}
    for package in ("ctxnav", "numpy", "scikit-learn"):
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = "unknown"
    return versions


def _model_document(
    config: str,
    family: str,
    estimator: Any,
    features: tuple[str, str],
    training: dict[str, Any],
    scores: dict[str, Any] | None = None,
) -> ModelFile:
    """Return the plain-data model document of a fitted estimator."""
    payload: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "config": config,
        "family": family,
        "features": list(features),
        "output_clip": [0.0, 1.0],
        "training": training,
        "scores": scores or {},
        "versions": _versions(),
    }
    if isinstance(estimator, ForestRegressor):
        payload["forest"] = estimator.node_arrays()
    else:
        poly: PolynomialRegressor | PaperPolynomial = (
            estimator.best_estimator_ if isinstance(estimator, PolynomialDegreeCV) else estimator
        )
        payload["polynomial"] = {
            "degree": int(poly.degree),
            "center": poly.center_.tolist(),
            "scale": poly.scale_.tolist(),
            "coefficients": [poly.coefficients_[i, : poly.degree - i + 1].tolist() for i in range(poly.degree + 1)],
        }
    return ModelFile.model_validate(payload)


def _score_entry(r2: float | None, mse: float | None, n_rows: int) -> dict[str, Any]:
    """Return one score record."""
    return {"r2": r2, "mse": mse, "n_rows": n_rows}


def paper_validation_rows(validation: pd.DataFrame) -> np.ndarray:
    """Return the mask of the paper's validation rows: one store run per configuration, one shared layout.

    That is the first store mission (by ``env_type``) at its first instance (the first seed): the campaign
    gives every configuration the same seed there, hence the same obstacle layout, so all configurations
    are validated on one layout as the paper's 16 were.
    """
    if validation.empty:
        return np.zeros(0, dtype=bool)
    env = sorted(validation["env_type"].unique())[0]
    at_env = validation["env_type"] == env
    instance = sorted(validation.loc[at_env, "instance"].unique(), key=lambda i: (len(i), i))[0]
    return (at_env & (validation["instance"] == instance)).to_numpy()


def _paper_validation_score(estimator: Any, X: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None]:
    """Return (R², MSE) of the estimator on the paper's validation rows, predictions and targets clipped at 1.

    The paper clipped both at 1 from above only: its safety is at most 1 but may be negative, and so may
    its polynomial's prediction. The raw estimator is used here, not the run-time model (clipped to [0, 1]).
    """
    if len(y) < 2:
        return None, None
    return _score(np.minimum(y, 1.0), np.minimum(estimator.predict(X), 1.0))


def _train_config(
    config: str,
    pool: pd.DataFrame,
    validation: pd.DataFrame,
    *,
    features: tuple[str, str],
    seed: int,
    families: Sequence[str],
    n_splits: int,
    n_test: int | None,
    on_split: Callable[[], None] | None,
    sampling: str = ROWS,
) -> ConfigOutcome:
    """Run the protocol for one configuration and build its chosen model document."""
    datasets = sorted(
        {EnvironmentDataset(e, i) for e, i in zip(pool["env_type"], pool["instance"], strict=True)},
        key=lambda d: (d.env_type, d.instance),
    )
    if sampling == BINS:
        return _finish_config(config, pool, validation, paper_group_splits(datasets, n_folds=n_splits),
                              features=features, seed=seed, families=families, on_split=on_split, sampling=sampling)
    # one held-out dataset per split and two left to train on: the family and degree are chosen by grouped
    # cross-validation over the training datasets, which needs two groups
    if len(datasets) < 3:
        raise TrainingDataError(
            f"config {config}: needs corridor runs in at least 3 environment datasets (one held out, two for "
            f"grouped cross-validation), got {len(datasets)} (collect more corridor instances)"
        )
    n_test_sets = n_test if n_test is not None else min(max(1, round(len(datasets) / 5)), len(datasets) - 2)
    if not 1 <= n_test_sets <= len(datasets) - 2:
        raise TrainingDataError(f"config {config}: n_test must be in [1, {len(datasets) - 2}] for {len(datasets)} "
                                f"datasets (two must stay for grouped cross-validation), got {n_test_sets}")
    splits = environment_splits(datasets, n_splits=n_splits, n_test=n_test_sets, seed=seed)
    return _finish_config(config, pool, validation, splits, features=features, seed=seed, families=families,
                          on_split=on_split, sampling=sampling)


def _finish_config(
    config: str,
    pool: pd.DataFrame,
    validation: pd.DataFrame,
    splits: Sequence[DatasetSplit],
    *,
    features: tuple[str, str],
    seed: int,
    families: Sequence[str],
    on_split: Callable[[], None] | None,
    sampling: str,
) -> ConfigOutcome:
    """Fit every family on the splits, keep each family's best split, choose by CV and build the document."""
    Xv = validation[list(features)].to_numpy(dtype=np.float64)
    yv = validation[TARGET].to_numpy(dtype=np.float64)
    paper_rows = paper_validation_rows(validation)
    outcomes: dict[str, FamilyOutcome] = {}
    predictions: dict[str, np.ndarray] = {}
    for family in families:
        fits = run_family_protocol(family, pool, splits, config=config, features=features, seed=seed, on_split=on_split)
        by_index = sorted(fits, key=lambda f: f.split.index)
        best = fits[0]
        v_r2 = v_mse = None
        predictions[family] = best.model.predict_many(Xv[:, 0], Xv[:, 1])
        if len(yv):
            v_r2, v_mse = _score(yv, predictions[family])
        p_r2, p_mse = _paper_validation_score(best.estimator, Xv[paper_rows], yv[paper_rows])
        outcomes[family] = FamilyOutcome(
            family=family,
            best=best,
            split_r2=tuple(f.r2 for f in by_index),
            split_mse=tuple(f.mse for f in by_index),
            validation_r2=v_r2,
            validation_mse=v_mse,
            n_validation=len(yv),
            paper_validation_r2=p_r2,
            paper_validation_mse=p_mse,
            n_paper_validation=int(paper_rows.sum()),
        )
    chosen = max(families, key=lambda f: (outcomes[f].cv_r2, -families.index(f)))
    kept = outcomes[chosen].best
    scores = {
        f: {
            "cv_r2": o.cv_r2,
            "cv_mse": o.cv_mse,
            "test": _score_entry(o.best.r2, o.best.mse, o.best.n_test),
            "validation": _score_entry(o.validation_r2, o.validation_mse, o.n_validation),
            "degree": o.best.degree,
        }
        for f, o in outcomes.items()
    }
    training = {
        "data_sha256": _data_sha256(pool, features),
        "target": TARGET,
        "n_rows": kept.n_train,
        "seed": seed,
        "split_index": kept.split.index,
        "train_datasets": [d.label for d in kept.split.train],
        "test_datasets": [d.label for d in kept.split.test],
        "sampling": sampling,
    }
    document = _model_document(config, chosen, kept.estimator, features, training, scores)
    return ConfigOutcome(
        config=config,
        chosen=chosen,
        families=outcomes,
        document=document,
        validation_measured=yv,
        validation_predicted=predictions[chosen],
    )


def _scores_frame(outcomes: Mapping[str, ConfigOutcome], sampling: str = ROWS) -> pd.DataFrame:
    """Return the scores table: one row per configuration × family × split.

    Splits: ``test`` (the kept split's held-out corridors), ``validation`` (ours: every store run, all
    missions, seeds and layouts) and ``validation_paper`` (the paper's: one store run per configuration
    on one shared layout, predictions and targets clipped at 1; see ``paper_validation_rows``).
    """
    rows = []
    for config, outcome in outcomes.items():
        for family, o in outcome.families.items():
            common = {"config": config, "family": family, "sampling": sampling, "n_train": o.best.n_train}
            extra = {"chosen": family == outcome.chosen, "cv_r2": o.cv_r2, "cv_mse": o.cv_mse, "degree": o.best.degree}
            rows.append(
                {**common, "split": "test", "r2": o.best.r2, "mse": o.best.mse, "n_test": o.best.n_test, **extra}
            )
            rows.append(
                {
                    **common,
                    "split": "validation",
                    "r2": o.validation_r2,
                    "mse": o.validation_mse,
                    "n_test": o.n_validation,
                    **extra,
                }
            )
            rows.append(
                {
                    **common,
                    "split": "validation_paper",
                    "r2": o.paper_validation_r2,
                    "mse": o.paper_validation_mse,
                    "n_test": o.n_paper_validation,
                    **extra,
                }
            )
    frame = pd.DataFrame(rows, columns=list(SCORE_COLUMNS))
    frame["degree"] = frame["degree"].astype("Int64")
    frame[["r2", "mse"]] = frame[["r2", "mse"]].astype(float)
    return frame


def fit_quality_models(
    df: pd.DataFrame,
    *,
    features: Sequence[str] = DEFAULT_FEATURES,
    seed: int = 0,
    families: Sequence[str] = FAMILIES,
    n_splits: int = 5,
    n_test: int | None = None,
    progress: bool = False,
    workers: int | None = None,
) -> TrainingResult:
    """Train one safety model per configuration in memory (no files written).

    Args:
        df: All time steps of all runs (time-series columns plus run keys).
        features: (narrowness column, OD column).
        seed: Seed of the splits and the random forests.
        families: Families to fit; the best on grouped CV is used per configuration.
        n_splits: Repetitions of the dataset split.
        n_test: Test datasets per split; default one fifth of the datasets (4 of 20).
        progress: Show a progress bar.
        workers: Worker processes, one configuration each at a time (default: every core, lowered to the
            cores and memory available as ``ctxnav.data.backends.worker_count`` does); 1 trains in this
            process. The results do not depend on it.

    Returns:
        The result with ``out_dir`` None.

    Raises:
        TrainingDataError: If columns are missing, values non-finite, a family unknown, or there are no
            corridor runs.
        DatasetError: ``workers`` is below 1.
    """
    features = (str(features[0]), str(features[1])) if len(features) == 2 else tuple(features)
    families = list(families)
    paper = PAPER_FAMILY in families
    if paper and len(families) > 1:
        raise TrainingDataError(f"the {PAPER_FAMILY} family trains on its own samples and splits: give it alone, "
                                f"not with {', '.join(f for f in families if f != PAPER_FAMILY)}")
    unknown = [f for f in families if f not in (*FAMILIES, PAPER_FAMILY)]
    if unknown or not families:
        raise TrainingDataError(f"unknown model families {unknown}; expected some of {', '.join(FAMILIES)}, "
                                f"or {PAPER_FAMILY} alone")
    # Canonical order (simplest first): outputs and tie-breaks do not depend on how families were listed.
    families = [PAPER_FAMILY] if paper else [f for f in FAMILIES if f in families]
    sampling = BINS if paper else ROWS
    frame = _check_frame(df, features)  # type: ignore[arg-type]
    pool_all = frame[frame["env_type"].str.startswith(TRAINING_PREFIX)]
    if pool_all.empty:
        raise TrainingDataError(f"training data: no corridor runs (env_type starting '{TRAINING_PREFIX}')")
    samples = _paper_samples(frame, features) if paper else frame  # type: ignore[arg-type]
    is_training = samples["env_type"].str.startswith(TRAINING_PREFIX)
    is_validation = samples["env_type"].str.startswith(VALIDATION_PREFIX)
    pool = samples[is_training]
    if pool.empty:
        raise TrainingDataError("training data: no successful corridor run (outcome reached, no contact)")
    configs = sorted(pool["config"].unique())
    n_workers = min(LocalBackend(workers).workers, len(configs))  # checks ``workers``; never more than configs

    def job_of(config: str) -> _ConfigJob:
        return _ConfigJob(
            config=config,
            pool=pool[pool["config"] == config].reset_index(drop=True),
            validation=samples[is_validation & (samples["config"] == config)].reset_index(drop=True),
            features=features,  # type: ignore[arg-type]
            seed=seed,
            families=tuple(families),
            n_splits=n_splits,
            n_test=n_test,
            sampling=sampling,
        )

    finished: dict[str, ConfigOutcome] = {}
    steps = len(families) * n_splits  # progress steps of one configuration
    # Small least-squares problems: threaded BLAS only adds contention on a shared 2-core machine.
    with threadpool_limits(limits=1), _progress(progress, total=len(configs) * steps) as advance:
        if n_workers == 1:
            for config in configs:  # one configuration's rows at a time
                finished[config] = _run_config_job(job_of(config), on_split=advance)
        else:
            def on_done(record: dict[str, Any]) -> None:
                finished[record["config"]] = record["outcome"]
                for _ in range(steps if advance is not None else 0):
                    advance()  # type: ignore[misc]

            # each job carries only its configuration's rows; a fit depends on nothing but its job (its
            # seeds are derived from ``seed`` and the split index), so the pool's order changes no output
            LocalBackend(n_workers).run(_config_job, [job_of(config) for config in configs], on_done)
    outcomes = {config: finished[config] for config in configs}  # sorted order, not the order they finished
    return TrainingResult(
        models={c: build_model(o.document) for c, o in outcomes.items()},
        outcomes=outcomes,
        scores=_scores_frame(outcomes, sampling),
        estimates=compute_estimates(pool_all),
        features=features,  # type: ignore[arg-type]
        seed=seed,
        sampling=sampling,
    )


@dataclass(frozen=True)
class _ConfigJob:
    """One configuration's training work: its rows and the protocol's options (sent to a worker)."""

    config: str
    pool: pd.DataFrame
    validation: pd.DataFrame
    features: tuple[str, str]
    seed: int
    families: tuple[str, ...]
    n_splits: int
    n_test: int | None
    sampling: str


def _run_config_job(job: _ConfigJob, *, on_split: Callable[[], None] | None = None) -> ConfigOutcome:
    """Train one configuration of a job."""
    return _train_config(job.config, job.pool, job.validation, features=job.features, seed=job.seed,
                         families=list(job.families), n_splits=job.n_splits, n_test=job.n_test, on_split=on_split,
                         sampling=job.sampling)


def _config_job(job: _ConfigJob) -> dict[str, Any]:
    """Pool job function: train one configuration and return its record (``config``, ``outcome``)."""
    # a worker started by spawn inherits no limit; the fits must run as in the serial path
    with threadpool_limits(limits=1):
        return {"config": job.config, "outcome": _run_config_job(job)}


def _paper_samples(frame: pd.DataFrame, features: tuple[str, str]) -> pd.DataFrame:
    """Return the paper's samples: successful runs only, 100 ms mean bins of the target and features."""
    from ctxnav.data.dataset import bin_runs, successful_runs
    from ctxnav.errors import CtxnavError

    try:
        binned = bin_runs(successful_runs(frame), [TARGET, *features], keys=RUN_KEYS)
    except CtxnavError as err:
        raise TrainingDataError(f"training data: {err}") from err
    return binned.sort_values(["run_id", "t"], kind="mergesort").reset_index(drop=True)


class _progress:
    """Context manager yielding an ``advance()`` callback of a rich progress bar, or None when quiet."""

    def __init__(self, enabled: bool, *, total: int) -> None:
        """Remember whether to show the bar and how many steps it counts."""
        self._enabled = enabled
        self._total = total
        self._bar: Any = None

    def __enter__(self) -> Callable[[], None] | None:
        """Start the bar and return its advance callback (None when disabled)."""
        if not self._enabled:
            return None
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self._bar = Progress(TextColumn("training models"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
        self._bar.start()
        task = self._bar.add_task("train", total=self._total)
        return lambda: self._bar.advance(task)

    def __exit__(self, *exc: object) -> None:
        """Stop the bar."""
        if self._bar is not None:
            self._bar.stop()


def write_outputs(result: TrainingResult, out_dir: str | os.PathLike[str]) -> TrainingResult:
    """Write model files, ``scores.csv``, ``estimates.json``, ``report.md`` and validation plots.

    Args:
        result: An in-memory training result.
        out_dir: The models directory (created if needed).

    Returns:
        The result with ``out_dir`` set.

    Raises:
        OutputDirError: ``out_dir`` exists and is not a ctxnav models directory.
    """
    from ctxnav.models.plot import plot_validation
    from ctxnav.models.report import write_report

    directory = prepare_output_dir(out_dir, "models")
    for config, outcome in result.outcomes.items():
        write_model_file(directory / f"{config}.json", outcome.document)
    write_text_atomic(directory / "scores.csv", result.scores.to_csv(index=False, lineterminator="\n"))
    write_estimates(directory / ESTIMATES_FILE, dict(result.estimates), source="corridor training runs")
    plots = plot_validation(result.outcomes, directory)
    write_report(directory / "report.md", result, plots)
    # a model file or plot of an earlier training that this one did not write would be loaded as if current
    written = {f"{config}.json" for config in result.outcomes} | {ESTIMATES_FILE} | {Path(p).name for p in plots}
    for stale in [*directory.glob("*.json"), *directory.glob("validation_*.png")]:
        if stale.name not in written:
            stale.unlink(missing_ok=True)
    return TrainingResult(
        models=result.models,
        outcomes=result.outcomes,
        scores=result.scores,
        estimates=result.estimates,
        features=result.features,
        seed=result.seed,
        out_dir=directory,
        sampling=result.sampling,
    )


def train_models(
    df: pd.DataFrame,
    out_dir: str | os.PathLike[str],
    *,
    features: Sequence[str] = DEFAULT_FEATURES,
    seed: int = 0,
    families: Sequence[str] = FAMILIES,
    n_splits: int = 5,
    n_test: int | None = None,
    progress: bool = False,
    workers: int | None = None,
) -> TrainingResult:
    """Train one safety model per configuration and write everything to ``out_dir``.

    Args:
        df: All time steps of all runs (time-series columns plus run keys ``run_id, config, env_type,
            instance, seed``); corridor runs train, store runs validate.
        out_dir: The models directory.
        features: (narrowness column, OD column), default ``("narrowness_1m", "od_front_1m")``.
        seed: Seed of the splits and the random forests; same data and seed give identical files.
        families: Families to fit (``linear``, ``polynomial``, ``random_forest``), or ``("paper",)`` alone
            for the paper's protocol (successful runs, 100 ms bins, GroupKFold over run groups).
        n_splits: Repetitions of the dataset split (paper: 5).
        n_test: Test datasets per split; default one fifth of the datasets (paper: 4 of 20).
        progress: Show a progress bar.
        workers: Worker processes (default: every core, lowered to the cores and memory available; 1: this
            process); the files do not depend on it.

    Returns:
        The training result with ``out_dir`` set.

    Raises:
        TrainingDataError: If the data cannot be used for training.
        OutputDirError: ``out_dir`` exists and is not a ctxnav models directory (checked before training).
    """
    check_output_dir(out_dir, "models")
    result = fit_quality_models(
        df, features=features, seed=seed, families=families, n_splits=n_splits, n_test=n_test, progress=progress,
        workers=workers,
    )
    return write_outputs(result, out_dir)


def train_directory(
    data_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str], **options: Any
) -> TrainingResult:
    """Load a campaign directory with ``ctxnav.data.load`` and train on it (``ctxnav train``).

    Args:
        data_dir: The campaign directory.
        out_dir: The models directory.
        **options: Keyword options of ``train_models`` (``progress`` defaults to True here).

    Returns:
        The training result.
    """
    from ctxnav.data import load as load_campaign  # lazy: the data layer is optional at import time

    options.setdefault("progress", True)
    return train_models(load_campaign(data_dir), out_dir, **options)
