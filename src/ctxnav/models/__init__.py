"""Safety quality models per configuration (paper §IV-B): training, files, run-time prediction."""

from ctxnav.models.errors import ModelError, ModelFileError, TrainingDataError
from ctxnav.models.estimates import QualityEstimate, load_estimates
from ctxnav.models.modelfile import load, read_model_file
from ctxnav.models.quality_model import ForestQualityModel, PolynomialQualityModel, QualityModel
from ctxnav.models.training import TrainingResult, fit_quality_models, train_directory, train_models

__all__ = [
    "ForestQualityModel",
    "ModelError",
    "ModelFileError",
    "PolynomialQualityModel",
    "QualityEstimate",
    "QualityModel",
    "TrainingDataError",
    "TrainingResult",
    "fit_quality_models",
    "load",
    "load_estimates",
    "read_model_file",
    "train_directory",
    "train_models",
]
