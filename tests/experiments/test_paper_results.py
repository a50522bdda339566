"""The paper's experiment figures beside ours, one row per mission and system."""

from __future__ import annotations

import pandas as pd

from ctxnav.experiments.paper_results import PAPER_EXPERIMENT, paper_comparison_markdown


def _summary(protocol: str, value: float) -> pd.DataFrame:
    rows = [{"protocol": protocol, "mission": m, "system": s, "time_to_completion_s_mean": value,
             "avg_safety_mean": 0.5, "time_below_threshold_s_mean": 1.25, "pp_time_to_completion_s_mean": 9.0,
             "pp_avg_safety_mean": 0.75, "pp_time_below_threshold_s_mean": 0.5}
            for m in (1, 2, 3) for s in ("S0", "S1", "MROS", "MROS_qm")]
    return pd.DataFrame(rows)


def test_each_row_puts_the_papers_figure_before_ours():
    summary = pd.concat([_summary("paper", 30.0), _summary("seeded", 20.0)])
    lines = paper_comparison_markdown(summary, "seeded")
    assert len(lines) == 2 + 12
    assert lines[2] == "| 1 | S0 | 46.5 / 20.0 | 0.916 / 0.500 | 4.50 / 1.25 |"
    assert lines[-1] == "| 3 | MROS_qm | 44.3 / 20.0 | 0.872 / 0.500 | 6.30 / 1.25 |"
    post = paper_comparison_markdown(summary, "paper", prefix="pp_")
    assert post[3] == "| 1 | S1 | 35.6 / 9.0 | 0.819 / 0.750 | 9.60 / 0.50 |"


def test_a_system_we_did_not_run_shows_a_dash():
    summary = _summary("paper", 30.0)
    summary = summary[summary["system"] != "MROS"]
    lines = paper_comparison_markdown(summary, "paper")
    assert "| 2 | MROS | 37.7 / — | 0.877 / — | 5.30 / — |" in lines
    assert set(PAPER_EXPERIMENT) == {1, 2, 3}
