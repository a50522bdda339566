"""The paper's experiment results (means of its runs 1-4 per mission) and a table of ours beside them."""

from __future__ import annotations

import math

import pandas as pd

# mission -> system -> (time to completion s, average safety, time with safety < 0.6 s), as the paper's
# Gazebo runs measured them (the means of runs 1-4 behind its bar plots)
PAPER_EXPERIMENT: dict[int, dict[str, tuple[float, float, float]]] = {
    1: {"S0": (46.5, 0.916, 4.5), "S1": (35.6, 0.819, 9.6), "MROS": (43.1, 0.922, 4.0), "MROS_qm": (42.8, 0.925, 3.05)},
    2: {"S0": (46.2, 0.891, 5.1), "S1": (35.0, 0.767, 11.7), "MROS": (37.7, 0.877, 5.3), "MROS_qm": (43.6, 0.913, 4.2)},
    3: {"S0": (46.5, 0.842, 8.6), "S1": (35.5, 0.679, 15.9), "MROS": (41.5, 0.856, 7.6), "MROS_qm": (44.3, 0.872, 6.3)},
}
SYSTEMS = ("S0", "S1", "MROS", "MROS_qm")


def _cell(value: float, digits: int) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def paper_comparison_markdown(summary: pd.DataFrame, protocol: str, *, prefix: str = "") -> list[str]:
    """Return a table of the paper's and our time, average safety and time under 0.6 per mission and system.

    Args:
        summary: the experiment's ``summary.csv`` rows (``protocol``, ``mission``, ``system`` and the
            ``*_mean`` columns).
        protocol: which protocol's rows to show.
        prefix: ``"pp_"`` for the post-processed variant's columns.
    """
    rows = summary[summary["protocol"] == protocol] if "protocol" in summary else summary
    ours = {(int(r.mission), r.system): r for r in rows.itertuples(index=False)}
    lines = ["| mission | system | time [s] paper / ours | avg safety paper / ours | time < 0.6 [s] paper / ours |",
             "|---|---|---|---|---|"]
    for mission, systems in PAPER_EXPERIMENT.items():
        for system in SYSTEMS:
            t, s, b = systems[system]
            r = ours.get((mission, system))
            get = (lambda c, r=r: float(getattr(r, f"{prefix}{c}_mean"))) if r is not None else (lambda c: math.nan)
            lines.append(f"| {mission} | {system} | {t:.1f} / {_cell(get('time_to_completion_s'), 1)} | "
                         f"{s:.3f} / {_cell(get('avg_safety'), 3)} | "
                         f"{b:.2f} / {_cell(get('time_below_threshold_s'), 2)} |")
    return lines
