"""Outputs of a training: scores.csv, report.md, validation plots, byte-identical reruns."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from PIL import Image

from ctxnav.models import TrainingResult, train_models
from ctxnav.models.report import PAPER_VALIDATION

COLUMNS = ["config", "family", "sampling", "split", "r2", "mse", "n_train", "n_test"]


def test_scores_csv_has_one_row_per_config_family_split(trained: TrainingResult) -> None:
    assert trained.out_dir is not None
    scores = pd.read_csv(trained.out_dir / "scores.csv")
    assert list(scores.columns[:8]) == COLUMNS
    assert set(scores["sampling"]) == {"rows"}
    assert len(scores) == 2 * 3 * 3
    assert set(scores["split"]) == {"test", "validation", "validation_paper"}
    assert not scores.duplicated(["config", "family", "split"]).any()
    chosen = scores[scores["chosen"]]
    assert (chosen.groupby("config")["family"].nunique() == 1).all() and len(chosen) == 2 * 3
    for config, outcome in trained.outcomes.items():
        assert set(chosen.loc[chosen["config"] == config, "family"]) == {outcome.chosen}
    validation = scores[scores["split"] == "validation"]
    assert (validation["n_test"] == 3 * 120).all()
    # the paper's validation: one store run per configuration (store_m1, its first seed)
    assert (scores.loc[scores["split"] == "validation_paper", "n_test"] == 120).all()
    assert validation["r2"].between(-1, 1).all() and (validation["mse"] > 0).all()


def test_report_lists_every_config_and_the_paper_figures(trained: TrainingResult) -> None:
    assert trained.out_dir is not None
    report = (trained.out_dir / "report.md").read_text()
    for config, outcome in trained.outcomes.items():
        assert f"| {config} | {outcome.chosen} |" in report
    assert (
        f"| paper (§IV-B) | 16 | {PAPER_VALIDATION.r2_avg:.3f} | 0.740 | 0.920 | 0.0071 | 0.0045 | 0.0114 |" in report
    )
    assert "![validation_dwa](validation_dwa.png)" in report


def test_validation_plot_per_planner_family(trained: TrainingResult) -> None:
    assert trained.out_dir is not None
    for planner in ("dwa", "teb"):
        with Image.open(trained.out_dir / f"validation_{planner}.png") as image:
            assert image.format == "PNG" and image.width > 100


def test_same_data_and_seed_give_byte_identical_files(
    trained: TrainingResult, campaign: pd.DataFrame, tmp_path: Path
) -> None:
    assert trained.out_dir is not None
    again = train_models(campaign.sample(frac=1.0, random_state=1), tmp_path, seed=0)
    assert again.out_dir is not None
    names = sorted(p.name for p in trained.out_dir.iterdir())
    assert names == sorted(p.name for p in tmp_path.iterdir())
    assert "estimates.json" in names and "dwa_v1_a0_b0.json" in names
    for name in names:
        assert (tmp_path / name).read_bytes() == (trained.out_dir / name).read_bytes(), name


def test_no_store_runs_gives_empty_validation(campaign: pd.DataFrame, tmp_path: Path) -> None:
    corridor = campaign[campaign["env_type"].str.startswith("corridor")]
    result = train_models(corridor, tmp_path, families=("linear",))
    scores = pd.read_csv(tmp_path / "scores.csv")
    validation = scores[scores["split"] == "validation"]
    assert validation["r2"].isna().all() and (validation["n_test"] == 0).all()
    assert "No validation (store) runs" in (tmp_path / "report.md").read_text()
    assert not list(tmp_path.glob("*.png")) and len(result.models) == 2


def test_train_directory_uses_the_data_loader(
    campaign: pd.DataFrame, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys
    import types

    from ctxnav.models import train_directory

    seen = []
    fake = types.ModuleType("ctxnav.data")
    fake.load = lambda data_dir: seen.append(data_dir) or campaign  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "ctxnav.data", fake)
    result = train_directory("DATA", tmp_path, families=("linear",), progress=False)
    assert seen == ["DATA"] and sorted(result.models) == sorted(campaign["config"].unique())


def test_progress_bar_counts_every_fit(
    campaign: pd.DataFrame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    train_models(campaign, tmp_path, families=("linear",), n_splits=2, progress=True)
    out = capsys.readouterr().out
    assert "training models" in out and "4/4" in out
