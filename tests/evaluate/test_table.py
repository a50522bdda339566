"""Aggregation into table rows, family rows, sorting, rounding and the written files."""

from __future__ import annotations

import math
import random

import pandas as pd

from ctxnav.evaluate.metrics import RunMetrics
from ctxnav.evaluate.table import (
    TABLE_COLUMNS,
    RunRecord,
    aggregate_runs,
    build_table,
    outcome_counts,
    table_csv,
    table_markdown,
)


def metrics(outcome: str = "reached", time_s: float = 30.0, *, contacts: int = 0, contact_s: float = 0.0,
            share: float = 0.8, slow: float = 0.1, below: float = 2.0, safety: float = 0.9) -> RunMetrics:
    return RunMetrics(outcome=outcome, time_to_completion_s=time_s, contacts=contacts, contact_time_s=contact_s,
                      mean_speed_share=share, below_half_share=slow, time_safety_below_s=below, avg_safety=safety)


def test_aggregate_by_hand():
    row = aggregate_runs([metrics(time_s=30.0, share=0.8, below=1.0, safety=0.9),
                          metrics(time_s=34.0, share=0.6, below=2.0, safety=0.8, contacts=1, contact_s=0.15),
                          metrics("timeout", 60.0, share=math.nan, below=6.0, safety=0.7)])
    assert (row["runs"], row["reached"], row["contacts"]) == (3, 2, 1)
    assert row["reach_rate"] == 0.6667
    assert row["contact_time_s"] == 0.15
    assert row["time_to_completion_s"] == 32.0  # over the reached runs only
    assert row["time_to_completion_std_s"] == 2.828  # sqrt((2² + 2²) / 1)
    assert row["mean_speed_share"] == 0.7  # the NaN run (too short to measure) is left out
    assert row["time_safety_below_0_6_s"] == 3.0
    assert row["avg_safety"] == 0.8
    assert row["outcomes"] == "reached:2;timeout:1"


def test_no_reached_run_leaves_the_time_empty():
    row = aggregate_runs([metrics("collision", 5.0)])
    assert row["reached"] == 0 and row["reach_rate"] == 0.0
    assert math.isnan(row["time_to_completion_s"]) and math.isnan(row["time_to_completion_std_s"])


def test_outcome_counts_order():
    counts = outcome_counts(["timeout", "reached", "zzz", "collision", "reached"])
    assert counts == "reached:2;timeout:1;collision:1;zzz:1"


def _records() -> list[RunRecord]:
    out = []
    for config, planner in (("teb_a", "teb"), ("dwa_a", "dwa")):
        for scenario_type, family in (("store_m2", "store"), ("store_m1", "store"), ("corridor_w3_C4", "corridor"),
                                      ("my_shop", None)):
            for seed in (0, 1):
                out.append(RunRecord(config, planner, scenario_type, family, seed,
                                     metrics(time_s=30.0 + seed, share=0.5 + 0.1 * seed, below=1.0 + seed)))
    return out


def test_rows_sorted_with_a_family_row_after_its_types():
    table = build_table(_records())
    assert list(table.columns) == list(TABLE_COLUMNS)
    dwa = table[table["config"] == "dwa_a"]["scenario_type"].tolist()
    # one corridor type: no pooled corridor row; two store missions: a pooled store row after them
    assert dwa == ["corridor_w3_C4", "my_shop", "store_m1", "store_m2", "store"]
    assert table["config"].tolist() == ["dwa_a"] * 5 + ["teb_a"] * 5
    store = table[(table["config"] == "dwa_a") & (table["scenario_type"] == "store")].iloc[0]
    assert (store["runs"], store["reached"], store["time_to_completion_s"]) == (4, 4, 30.5)
    assert store["planner"] == "dwa"
    assert len(build_table(_records(), families=False)) == 8


def test_same_runs_in_any_order_give_the_same_csv():
    records = _records()
    reference = table_csv(build_table(records))
    random.Random(3).shuffle(records)
    assert table_csv(build_table(records)) == reference
    assert reference.splitlines()[0] == ",".join(TABLE_COLUMNS)


def test_csv_and_markdown_show_missing_values():
    table = build_table([RunRecord("dwa_a", "dwa", "store_m1", "store", 0, metrics("timeout", 180.0))])
    line = table_csv(table).splitlines()[1]
    # success, contact and timeout rates, then no score (no reference time given)
    assert line == "dwa_a,dwa,store_m1,1,0,0.0,0,0.0,,,0.8,0.1,2.0,0.9,timeout:1,0.0,0.0,1.0,"
    md = table_markdown(table)
    assert "| dwa_a | dwa | store_m1 | 1 | 0 (0 %) |" in md and "| — |" in md
    assert pd.read_csv(pd.io.common.StringIO(table_csv(table)))["time_to_completion_s"].isna().all()


def test_empty_table_has_the_columns():
    assert list(build_table([]).columns) == list(TABLE_COLUMNS) and len(build_table([])) == 0
