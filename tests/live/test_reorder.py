"""Records arriving out of stamp order reach the core in stamp order after the hold window."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.live.reorder import ReorderBuffer


def test_a_late_odometry_is_released_before_the_next_scan() -> None:
    buf = ReorderBuffer(0.03)
    buf.add(0.000, 100, "scan@100")
    buf.add(0.001, 150, "scan@150")  # the next cycle's scan overtakes this cycle's odometry
    buf.add(0.002, 100, "odom@100")
    assert buf.release(0.029) == []  # nothing held 30 ms yet
    # scan@100 is due; odom@100 is stamped with it and goes after it (equal stamps: arrival order)
    assert buf.release(0.030) == ["scan@100", "odom@100"]
    assert buf.release(0.031) == ["scan@150"] and len(buf) == 0


def test_a_zero_window_passes_records_through() -> None:
    buf = ReorderBuffer(0.0)
    buf.add(5.0, 200, "a")
    assert buf.release(5.0) == ["a"]
    buf.add(5.1, 100, "late")
    assert buf.release(5.1) == ["late"]  # a record older than what was released still goes, at once


def test_drain_releases_everything_in_stamp_order() -> None:
    buf = ReorderBuffer(10.0)
    for arrival, stamp in ((0.0, 3), (0.1, 1), (0.2, 2)):
        buf.add(arrival, stamp, stamp)
    assert buf.drain() == [1, 2, 3] and buf.release(100.0) == []


def test_a_negative_window_is_refused() -> None:
    with pytest.raises(ValueError, match="window_s"):
        ReorderBuffer(-0.1)


@given(st.lists(st.tuples(st.floats(0, 1), st.integers(0, 50)), max_size=30), st.floats(0, 0.2))
def test_released_items_are_in_stamp_order_and_none_is_lost(items, window) -> None:
    buf = ReorderBuffer(window)
    out: list[int] = []
    arrivals = sorted(items)
    for k, (arrival, stamp) in enumerate(arrivals):
        buf.add(arrival, stamp, (stamp, k))
        batch = buf.release(arrival)
        assert [s for s, _ in batch] == sorted(s for s, _ in batch)
        out.extend(batch)
    out.extend(buf.drain())
    assert sorted(out) == sorted((s, k) for k, (_, s) in enumerate(arrivals))
