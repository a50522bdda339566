"""Monitor phase: fixed-rate timer, NaN-tolerant moving average, column sampling."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ctxnav.adapt.monitor import Monitor, PeriodicTimer, SlidingMean


def test_timer_fires_at_10_hz_on_a_20_hz_clock() -> None:
    timer = PeriodicTimer(0.1)
    t, fired = 0.0, []
    for _ in range(21):
        if timer.due(t):
            fired.append(round(t, 6))
        t += 0.05  # accumulated, as in the simulator
    assert fired == [round(0.1 * k, 6) for k in range(11)]


def test_timer_first_delay_and_no_burst_after_a_gap() -> None:
    timer = PeriodicTimer(1.0, first_delay_s=1.0)
    assert not timer.due(0.5)  # anchors at 0.5 s: first firing at 1.5 s
    assert not timer.due(1.45)
    assert timer.due(1.5)
    assert timer.due(4.2)  # missed 2.5 and 3.5: fires once, next at 4.5
    assert not timer.due(4.3)
    assert timer.due(4.5)


def test_sliding_mean_keeps_the_last_samples_and_skips_nan() -> None:
    window = SlidingMean(3)
    assert math.isnan(window.mean())
    for v in (1.0, 2.0, 3.0, 4.0):
        window.push(v)
    assert window.mean() == 3.0 and len(window) == 3
    window.push(math.nan)
    assert window.mean() == 3.5  # window [3, 4, nan]
    window.push(math.inf)
    window.push(math.nan)
    assert math.isnan(window.mean())
    window.clear()
    assert len(window) == 0


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=30), st.integers(1, 8))
def test_sliding_mean_equals_mean_of_tail(values: list[float], size: int) -> None:
    window = SlidingMean(size)
    for v in values:
        window.push(v)
    tail = values[-size:]
    assert window.mean() == pytest.approx(sum(tail) / len(tail), rel=1e-9, abs=1e-6)


def test_monitor_samples_columns_at_its_period() -> None:
    monitor = Monitor(["safety", "od_1m", "safety"], period_s=0.1, window=2)
    assert monitor.columns == ("safety", "od_1m")
    assert monitor.sample(0.0, {"safety": 1.0, "od_1m": 0.2})
    assert not monitor.sample(0.05, {"safety": 0.0, "od_1m": 0.9})
    assert monitor.sample(0.1, {"safety": 0.5})  # od_1m missing -> NaN sample
    assert monitor.smoothed("safety") == 0.75
    assert monitor.smoothed("od_1m") == 0.2
    monitor.clear(["safety"])
    assert math.isnan(monitor.smoothed("safety")) and monitor.smoothed("od_1m") == 0.2
