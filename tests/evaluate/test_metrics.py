"""Per-run figures, checked against values worked out by hand on a 10-row frame at 0.5 s steps."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from ctxnav.evaluate.metrics import (
    average_safety,
    below_half_share,
    contact_count,
    contact_time_s,
    mean_speed_share,
    mission_rows,
    run_metrics,
    time_safety_below_s,
    time_step_s,
)

MAX_VEL_X = 0.8


@pytest.fixture
def frame() -> pd.DataFrame:
    # t = 0.0 .. 4.5; the rows from t = 1.5 on are rows 3..9
    return pd.DataFrame({
        "t": [0.5 * k for k in range(10)],
        "v": [0.0, 0.2, 0.4, 0.8, 0.8, 0.2, -0.4, 0.8, 0.3, 0.0],
        "safety": [1.0, 0.9, 0.7, 0.5, 0.55, 0.6, 0.8, 0.2, 1.0, 1.0],
        "contact": [False, False, False, True, True, False, False, False, False, False],
        "collision": [False] * 10,
    })


def test_time_step_and_mission_rows(frame):
    assert time_step_s(frame) == 0.5
    assert time_step_s(frame.iloc[:1]) == 0.0
    assert len(mission_rows(frame, 3.0)) == 7  # t = 0 .. 3.0, the end row included
    assert len(mission_rows(frame, 10.0)) == 10


def test_mean_speed_share_skips_the_start_and_uses_abs(frame):
    # |v| of rows 3..9: 0.8 + 0.8 + 0.2 + 0.4 + 0.8 + 0.3 + 0.0 = 3.3 over 7 rows, / 0.8
    assert mean_speed_share(frame, MAX_VEL_X) == pytest.approx(3.3 / 7 / 0.8)
    assert mean_speed_share(frame, MAX_VEL_X, startup_s=0.0) == pytest.approx((0.2 + 0.4 + 3.3) / 10 / 0.8)


def test_below_half_share_is_strict(frame):
    # below 0.4 m/s among rows 3..9: 0.2, 0.3, 0.0 (0.4 itself is not below)
    assert below_half_share(frame, MAX_VEL_X) == pytest.approx(3 / 7)


def test_speed_figures_are_nan_for_a_mission_shorter_than_the_start_up(frame):
    short = frame.iloc[:3]  # t = 0, 0.5, 1.0
    assert math.isnan(mean_speed_share(short, MAX_VEL_X))
    assert math.isnan(below_half_share(short, MAX_VEL_X))


def test_time_with_safety_below_threshold(frame):
    # 0.5, 0.55 and 0.2 are below 0.6 (0.6 itself is not): 3 rows × 0.5 s
    assert time_safety_below_s(frame) == pytest.approx(1.5)
    assert time_safety_below_s(frame, threshold=0.9) == pytest.approx(3.0)  # 6 rows below 0.9 (not the 0.9 row)


def test_average_safety(frame):
    assert average_safety(frame) == pytest.approx(7.25 / 10)
    with_gap = frame.assign(safety=[math.nan, *frame["safety"].iloc[1:]])
    assert average_safety(with_gap) == pytest.approx(6.25 / 9)
    assert math.isnan(average_safety(frame.drop(columns="safety")))


def test_contacts_prefer_the_new_summary_fields():
    assert contact_count({"contacts": 3, "collisions": 1}) == 3
    assert contact_count({"collisions": 1}) == 1
    assert contact_count({}) == 0


def test_contact_time_from_summary_then_contact_column_then_collision_column(frame):
    assert contact_time_s(frame, {"contact_time_s": 0.7}) == pytest.approx(0.7)
    assert contact_time_s(frame, {}) == pytest.approx(1.0)  # 2 contact rows × 0.5 s
    old = frame.drop(columns="contact").assign(collision=[False] * 9 + [True])
    assert contact_time_s(old, {"collisions": 1}) == pytest.approx(0.5)
    assert contact_time_s(frame.drop(columns=["contact", "collision"]), {}) == 0.0


def test_run_metrics_only_counts_rows_until_the_end(frame):
    m = run_metrics(frame, {"outcome": "timeout", "time_to_completion_s": 3.0, "collisions": 0}, MAX_VEL_X)
    assert m.outcome == "timeout" and not m.reached and m.time_to_completion_s == 3.0
    # rows 3..6: |v| 0.8, 0.8, 0.2, 0.4 -> 2.2 / 4 / 0.8
    assert m.mean_speed_share == pytest.approx(2.2 / 4 / 0.8)
    assert m.below_half_share == pytest.approx(1 / 4)
    assert m.time_safety_below_s == pytest.approx(1.0)  # 0.5 and 0.55
    assert m.avg_safety == pytest.approx(5.05 / 7)
    assert (m.contacts, m.contact_time_s) == (0, pytest.approx(1.0))
    full = run_metrics(frame, {"outcome": "reached", "time_to_completion_s": 4.5, "contacts": 1,
                               "contact_time_s": 0.25}, MAX_VEL_X)
    assert full.reached and (full.contacts, full.contact_time_s) == (1, 0.25)
    assert full.mean_speed_share == pytest.approx(3.3 / 7 / 0.8)
