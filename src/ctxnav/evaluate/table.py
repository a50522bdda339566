"""The evaluation table: one row per configuration × scenario type (and family), as CSV and Markdown."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ctxnav.evaluate.metrics import RunMetrics

TABLE_COLUMNS = ("config", "planner", "scenario_type", "runs", "reached", "reach_rate", "contacts", "contact_time_s",
                 "time_to_completion_s", "time_to_completion_std_s", "mean_speed_share", "below_half_share",
                 "time_safety_below_0_6_s", "avg_safety", "outcomes", "success_rate", "contact_rate",
                 "timeout_rate", "score")
# decimals per float column: shares and safety to 1e-4, times to the millisecond; equal inputs then give
# byte-identical CSV files whatever the order the runs finished in
DECIMALS = {"reach_rate": 4, "contact_time_s": 3, "time_to_completion_s": 3, "time_to_completion_std_s": 3,
            "mean_speed_share": 4, "below_half_share": 4, "time_safety_below_0_6_s": 3, "avg_safety": 4,
            "success_rate": 4, "contact_rate": 4, "timeout_rate": 4, "score": 4}
OUTCOME_ORDER = ("reached", "timeout", "aborted", "collision")


@dataclass(frozen=True, slots=True)
class RunRecord:
    """One finished run: its keys and its figures."""

    config: str
    planner: str
    scenario_type: str
    family: str | None
    seed: int
    metrics: RunMetrics


def _mean(values: Iterable[float]) -> float:
    """Return the mean of the finite values (NaN if none); exactly rounded, so the order does not matter."""
    finite = [v for v in values if math.isfinite(v)]
    return math.fsum(finite) / len(finite) if finite else math.nan


def _std(values: Sequence[float]) -> float:
    """Return the sample standard deviation (NaN for fewer than two values)."""
    if len(values) < 2:
        return math.nan
    m = _mean(values)
    return math.sqrt(math.fsum((v - m) ** 2 for v in values) / (len(values) - 1))


def outcome_counts(outcomes: Iterable[str]) -> str:
    """Return outcome counts as ``reached:4;timeout:1`` (known outcomes first, then any other by name)."""
    counts: dict[str, int] = {}
    for outcome in outcomes:
        counts[outcome] = counts.get(outcome, 0) + 1
    order = [o for o in OUTCOME_ORDER if o in counts] + sorted(set(counts) - set(OUTCOME_ORDER))
    return ";".join(f"{o}:{counts[o]}" for o in order)


def aggregate_runs(runs: Sequence[RunMetrics]) -> dict[str, Any]:
    """Return the figures of one table row from its runs (times of completion over reached runs only)."""
    completion = [r.time_to_completion_s for r in runs if r.reached]
    reached = len(completion)
    row: dict[str, Any] = {
        "runs": len(runs),
        "reached": reached,
        "reach_rate": reached / len(runs) if runs else math.nan,
        "contacts": sum(r.contacts for r in runs),
        "contact_time_s": math.fsum(r.contact_time_s for r in runs),
        "time_to_completion_s": _mean(completion),
        "time_to_completion_std_s": _std(completion),
        "mean_speed_share": _mean(r.mean_speed_share for r in runs),
        "below_half_share": _mean(r.below_half_share for r in runs),
        "time_safety_below_0_6_s": _mean(r.time_safety_below_s for r in runs),
        "avg_safety": _mean(r.avg_safety for r in runs),
        "outcomes": outcome_counts(r.outcome for r in runs),
        # the BARN challenge's figures: a success reaches the goal without a contact
        "success_rate": sum(r.success for r in runs) / len(runs) if runs else math.nan,
        "contact_rate": sum(r.contacts > 0 for r in runs) / len(runs) if runs else math.nan,
        "timeout_rate": sum(r.timed_out for r in runs) / len(runs) if runs else math.nan,
        "score": _mean(r.score for r in runs),
    }
    for name, decimals in DECIMALS.items():
        row[name] = round(row[name], decimals) if math.isfinite(row[name]) else math.nan
    return row


def build_table(records: Iterable[RunRecord], *, families: bool = True) -> pd.DataFrame:
    """Return one row per configuration × scenario type, sorted.

    With ``families``, a configuration with runs in two or more scenario types of a family (store missions,
    corridor types, the scenario files of one folder or glob) also gets a row for the family that pools all
    those runs, after the family's types.
    """
    groups: dict[tuple[str, str, str], list[RunRecord]] = {}
    family_of: dict[str, str | None] = {}
    for rec in sorted(records, key=lambda r: (r.config, r.scenario_type, r.seed)):
        groups.setdefault((rec.config, rec.planner, rec.scenario_type), []).append(rec)
        family_of[rec.scenario_type] = rec.family
    rows: list[dict[str, Any]] = []
    for (config, planner, scenario_type), recs in groups.items():
        rows.append({"config": config, "planner": planner, "scenario_type": scenario_type,
                     **aggregate_runs([r.metrics for r in recs]), "_group": family_of[scenario_type] or scenario_type,
                     "_pooled": 0})
    if families:
        pooled: dict[tuple[str, str, str], list[RunRecord]] = {}
        for (config, planner, scenario_type), recs in groups.items():
            family = family_of[scenario_type]
            if family is not None:
                pooled.setdefault((config, planner, family), []).extend(recs)
        for (config, planner, family), recs in pooled.items():
            if len({r.scenario_type for r in recs}) > 1:
                rows.append({"config": config, "planner": planner, "scenario_type": family,
                             **aggregate_runs([r.metrics for r in recs]), "_group": family, "_pooled": 1})
    table = pd.DataFrame(rows, columns=[*TABLE_COLUMNS, "_group", "_pooled"])
    table = table.sort_values(["config", "_group", "_pooled", "scenario_type"], kind="stable")
    pooled_types = sorted(set(table.loc[table["_pooled"] == 1, "scenario_type"]))
    table = table.drop(columns=["_group", "_pooled"]).reset_index(drop=True)
    table.attrs["pooled"] = pooled_types  # the figure marks these rows
    return table


def write_text_atomic(text: str, path: Path) -> None:
    """Write text to a temporary name, then rename it into place."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def table_csv(table: pd.DataFrame) -> str:
    """Return the table as CSV text (empty cells for figures without runs, e.g. the time when none reached)."""
    return table.to_csv(index=False, lineterminator="\n")


def _fmt(value: Any, decimals: int) -> str:
    """Format a number for the Markdown table (a dash when missing)."""
    if isinstance(value, float) and not math.isfinite(value):
        return "—"
    return f"{value:.{decimals}f}"


def table_markdown(table: pd.DataFrame, *, title: str = "Evaluation", note: str = "") -> str:
    """Return the table as Markdown with units in the header (``note``: how the clock and score were set)."""
    lines = [f"# {title}", "",
             "Speed shares are over the rows after the first 1.5 s, relative to the configuration's max_vel_x; "
             "time to completion is over the reached runs (mean ± std). Success is reaching the goal without a "
             "contact; score is the BARN challenge's success · T_opt / clip(T, 2 T_opt, 8 T_opt), at most 0.5 "
             "(docs/evaluate.md)." + (f" {note}" if note else ""), "",
             "| config | planner | scenario type | runs | reached | contacts | contact time [s] | "
             "time to completion [s] | mean speed share | below half speed | time safety < 0.6 [s] | "
             "avg safety | success | contact runs | timeouts | score | outcomes |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in table.itertuples(index=False):
        completion = _fmt(r.time_to_completion_s, 1)
        if math.isfinite(r.time_to_completion_std_s):
            completion += f" ± {r.time_to_completion_std_s:.1f}"
        lines.append(f"| {r.config} | {r.planner} | {r.scenario_type} | {r.runs} | {r.reached} "
                     f"({100 * r.reach_rate:.0f} %) | {r.contacts} | {_fmt(r.contact_time_s, 2)} | {completion} | "
                     f"{_fmt(r.mean_speed_share, 3)} | {_fmt(r.below_half_share, 3)} | "
                     f"{_fmt(r.time_safety_below_0_6_s, 2)} | {_fmt(r.avg_safety, 3)} | {_pct(r.success_rate)} | "
                     f"{_pct(r.contact_rate)} | {_pct(r.timeout_rate)} | {_fmt(r.score, 3)} | {r.outcomes} |")
    return "\n".join(lines) + "\n"


def _pct(value: float) -> str:
    """Format a share as a whole percentage (a dash when missing)."""
    return "—" if not math.isfinite(value) else f"{100 * value:.0f} %"


def write_tables(table: pd.DataFrame, out_dir: Path, *, note: str = "") -> tuple[Path, Path]:
    """Write ``table.csv`` and ``table.md`` into ``out_dir``; return their paths."""
    csv_path, md_path = out_dir / "table.csv", out_dir / "table.md"
    write_text_atomic(table_csv(table), csv_path)
    write_text_atomic(table_markdown(table, note=note), md_path)
    return csv_path, md_path
