"""The reproduction report gives both store validations of the chosen models."""

from __future__ import annotations

import pandas as pd

from ctxnav.experiments.reproduce import validation_markdown


def test_both_validations_per_config_and_summarised() -> None:
    scores = pd.DataFrame({
        "config": ["a", "a", "a", "b", "b", "b"], "family": ["paper"] * 6, "sampling": ["bins_100ms"] * 6,
        "split": ["test", "validation", "validation_paper"] * 2, "r2": [0.5, 0.8, 0.9, 0.5, 0.7, None],
        "mse": [0.1, 0.01, 0.02, 0.1, 0.03, None], "chosen": [True] * 6})
    lines = validation_markdown(scores)
    assert "| a | paper | bins_100ms | 0.800 | 0.0100 | 0.900 | 0.0200 |" in lines
    assert "| b | paper | bins_100ms | 0.700 | 0.0300 | – | – |" in lines
    assert any(line.startswith("- Validation, ours: R² average 0.750, minimum 0.700 over 2") for line in lines)
    assert any(line.startswith("- Validation, the paper's: R² average 0.900, minimum 0.900 over 1") for line in lines)
    # a scores.csv of an older training (no paper split, no sampling) still reports ours
    old = scores[scores["split"] != "validation_paper"].drop(columns="sampling")
    lines = validation_markdown(old)
    assert "| a | paper | rows | 0.800 | 0.0100 | – | – |" in lines and "- Validation, the paper's: no scores." in lines
