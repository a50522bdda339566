"""Evaluation: configurations × scenarios × seeds into one table of navigation quality, with its figure."""

from ctxnav.evaluate.batch import EvaluateReport, EvaluationJob, run_evaluation
from ctxnav.evaluate.errors import EvaluateError
from ctxnav.evaluate.metrics import (
    RunMetrics,
    average_safety,
    below_half_share,
    contact_count,
    contact_time_s,
    mean_speed_share,
    mission_rows,
    run_metrics,
    time_safety_below_s,
)
from ctxnav.evaluate.spec import EvaluateRequest, ScenarioSpec, parse_configs, parse_scenarios, parse_seeds
from ctxnav.evaluate.table import TABLE_COLUMNS, RunRecord, build_table

__all__ = ["TABLE_COLUMNS", "EvaluateError", "EvaluateReport", "EvaluateRequest", "EvaluationJob", "RunMetrics",
           "RunRecord", "ScenarioSpec", "average_safety", "below_half_share", "build_table", "contact_count",
           "contact_time_s", "mean_speed_share", "mission_rows", "parse_configs", "parse_scenarios", "parse_seeds",
           "run_evaluation", "run_metrics", "time_safety_below_s"]
