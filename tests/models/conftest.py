"""Shared fixtures of the models tests: a small synthetic campaign and one trained models directory."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from ctxnav.models import TrainingResult, train_models
from ctxnav.models.synthetic import synthetic_campaign

CONFIGS = ("dwa_v1_a0_b0", "teb_v2_a1_b1")


@pytest.fixture(scope="session")
def campaign() -> pd.DataFrame:
    """Return 2 configs × (20 corridor datasets + 3 store missions) × 120 steps."""
    return synthetic_campaign(configs=CONFIGS, steps=120, seed=3)


@pytest.fixture(scope="session")
def trained(campaign: pd.DataFrame, tmp_path_factory: pytest.TempPathFactory) -> TrainingResult:
    """Return the result of training on the campaign, written to a session temp directory."""
    out: Path = tmp_path_factory.mktemp("models")
    return train_models(campaign, out, seed=0)
