"""Predicted-vs-measured safety scatter plots on the validation runs, one PNG per planner family."""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ctxnav.models.training import ConfigOutcome

MAX_POINTS = 4000  # per panel; a deterministic subsample keeps files small and plotting fast


def plot_validation(outcomes: Mapping[str, ConfigOutcome], out_dir: Path) -> list[Path]:
    """Write ``validation_<planner>.png`` (one panel per configuration) for configs with validation rows.

    Args:
        outcomes: Per-configuration training outcomes.
        out_dir: Directory of the PNGs.

    Returns:
        The written files, sorted by planner family (``dwa``, ``teb``, ...).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ctxnav.models.modelfile import write_bytes_atomic

    by_planner: dict[str, list[ConfigOutcome]] = {}
    for config, outcome in sorted(outcomes.items()):
        if len(outcome.validation_measured):
            by_planner.setdefault(config.split("_")[0], []).append(outcome)
    written = []
    for planner, group in sorted(by_planner.items()):
        cols = min(4, len(group))
        rows = math.ceil(len(group) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(max(3.2 * cols, 5.0), 3.2 * rows + 0.4), squeeze=False)
        for ax, outcome in zip(axes.flat, group, strict=False):
            measured, predicted = outcome.validation_measured, outcome.validation_predicted
            step = max(1, len(measured) // MAX_POINTS)
            ax.scatter(measured[::step], predicted[::step], s=3, alpha=0.3, linewidths=0, rasterized=True)
            ax.plot([0, 1], [0, 1], color="black", linewidth=0.8)
            r2 = outcome.families[outcome.chosen].validation_r2
            ax.set_title(f"{outcome.config}\n{outcome.chosen}, R²={r2:.2f}", fontsize=8)
            ax.set_xlim(-0.02, 1.02)
            ax.set_ylim(-0.02, 1.02)
            ax.set_xlabel("measured safety", fontsize=7)
            ax.set_ylabel("predicted safety", fontsize=7)
            ax.tick_params(labelsize=6)
        for ax in list(axes.flat)[len(group) :]:
            ax.set_visible(False)
        fig.suptitle(f"{planner.upper()}: predicted vs measured safety (store runs)", fontsize=9)
        fig.tight_layout()
        buffer = io.BytesIO()
        # No Software/date metadata: same data → byte-identical PNG.
        fig.savefig(buffer, format="png", dpi=110, metadata={"Software": None})
        plt.close(fig)
        path = out_dir / f"validation_{planner}.png"
        write_bytes_atomic(path, buffer.getvalue())
        written.append(path)
    return written
