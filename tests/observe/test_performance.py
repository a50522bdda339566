"""Performance observer: progress along the global plan over a sliding window."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.errors import ObserverError
from ctxnav.observe.performance import (
    PerformanceObserver,
    PlanProgress,
    ProgressWindow,
    arc_lengths,
    check_window,
    project_onto_plan,
)

DT = 0.05


def straight_plan(x0: float = 0.0, x1: float = 20.0, y: float = 0.0, step: float = 0.1) -> GlobalPlan:
    xs = np.arange(x0, x1 + 1e-9, step)
    return GlobalPlan(np.column_stack([xs, np.full_like(xs, y), np.zeros_like(xs)]))


def arc_plan(radius: float, n: int = 400) -> GlobalPlan:
    """Return a half circle of ``radius`` around the origin, counter-clockwise from (radius, 0)."""
    a = np.linspace(0.0, math.pi, n)
    return GlobalPlan(np.column_stack([radius * np.cos(a), radius * np.sin(a), a + math.pi / 2]))


def drive(obs: PerformanceObserver, plan: GlobalPlan | None, positions, t0: float = 0.0) -> list[float]:
    return [obs.update(t0 + k * DT, x, y, plan) for k, (x, y) in enumerate(positions)]


def test_first_update_is_zero() -> None:
    assert PerformanceObserver().update(0.0, 1.0, 0.0, straight_plan()) == 0.0


def test_straight_plan_at_half_speed() -> None:
    obs = PerformanceObserver(window_s=2.0, v_max=1.0)
    values = drive(obs, straight_plan(), [(1.0 + 0.5 * k * DT, 0.0) for k in range(81)])
    assert values[20] == pytest.approx(0.5)  # elapsed window 1 s, 0.5 m
    assert values[40] == pytest.approx(0.5)  # full window
    assert values[80] == pytest.approx(0.5)


def test_lateral_offset_does_not_change_progress() -> None:
    obs = PerformanceObserver()
    values = drive(obs, straight_plan(), [(1.0 + 0.8 * k * DT, 0.4) for k in range(61)])
    assert values[-1] == pytest.approx(0.8)


def test_v_max_normalises() -> None:
    obs = PerformanceObserver(window_s=1.0, v_max=0.5)
    values = drive(obs, straight_plan(), [(1.0 + 0.25 * k * DT, 0.0) for k in range(41)])
    assert values[-1] == pytest.approx(0.5)


def test_standing_still_is_zero() -> None:
    obs = PerformanceObserver()
    assert drive(obs, straight_plan(), [(3.0, 0.2)] * 50)[-1] == 0.0


def test_driving_backwards_is_negative() -> None:
    obs = PerformanceObserver()
    values = drive(obs, straight_plan(), [(5.0 - 0.25 * k * DT, 0.0) for k in range(61)])
    assert values[-1] == pytest.approx(-0.25)


def test_window_forgets_old_progress() -> None:
    obs = PerformanceObserver(window_s=2.0)
    moving = [(1.0 + 0.5 * k * DT, 0.0) for k in range(41)]  # 0..2 s: 1 m
    stopped = [moving[-1]] * 20  # 2.05..3 s: still
    values = drive(obs, straight_plan(), moving + stopped)
    assert values[-1] == pytest.approx(0.25)  # last 2 s (1..3 s): 0.5 m / 2 m


def test_curved_plan_measures_arc_length_on_the_plan() -> None:
    obs = PerformanceObserver(window_s=2.0)
    plan = arc_plan(2.0, n=181)  # a vertex every degree
    # robot on a concentric circle of 2.5 m from 10° to 40° in 2 s: it starts and ends over plan vertices,
    # so the advance is exactly 30 chords of the 2 m plan (while the robot itself drives 1.31 m)
    w = math.radians(30.0) / 2.0
    a0 = math.radians(10.0)
    positions = [(2.5 * math.cos(a0 + w * k * DT), 2.5 * math.sin(a0 + w * k * DT)) for k in range(41)]
    values = drive(obs, plan, positions)
    chord = 2 * 2.0 * math.sin(math.radians(0.5))
    assert values[-1] == pytest.approx(30 * chord / 2.0, abs=1e-9)


def test_replanning_from_the_robot_keeps_progress_continuous() -> None:
    obs = PerformanceObserver(window_s=2.0)
    positions = [(1.0 + 0.5 * k * DT, 0.0) for k in range(81)]
    values = []
    plan = straight_plan()
    for k, (x, y) in enumerate(positions):
        if k % 20 == 0:
            # a fresh plan every second, starting at the robot (so the previous position is behind its start)
            plan = straight_plan(x0=x, y=0.05 * (k // 20))
        values.append(obs.update(k * DT, x, y, plan))
    assert values[40] == pytest.approx(0.5)
    assert values[80] == pytest.approx(0.5)


def test_no_plan_records_no_progress() -> None:
    obs = PerformanceObserver(window_s=2.0)
    values = drive(obs, None, [(1.0 + 0.5 * k * DT, 0.0) for k in range(21)])
    assert values[-1] == 0.0
    # then a plan appears: only the steps along it count
    more = [obs.update(1.0 + k * DT, 1.5 + 0.5 * k * DT, 0.0, straight_plan()) for k in range(1, 21)]
    assert more[-1] == pytest.approx(0.5 / 2.0)


def test_reset_forgets_history() -> None:
    obs = PerformanceObserver()
    drive(obs, straight_plan(), [(1.0 + 0.5 * k * DT, 0.0) for k in range(21)])
    obs.reset()
    assert obs.value() == 0.0
    assert obs.update(0.0, 5.0, 0.0, straight_plan()) == 0.0


def test_bad_inputs_are_rejected() -> None:
    with pytest.raises(ObserverError, match="window must be > 0"):
        PerformanceObserver(window_s=0.0)
    with pytest.raises(ObserverError, match="v_max must be > 0"):
        PerformanceObserver(v_max=-1.0)
    obs = PerformanceObserver()
    obs.update(1.0, 0.0, 0.0, straight_plan())
    with pytest.raises(ObserverError, match="time went backwards"):
        obs.update(0.5, 0.0, 0.0, straight_plan())
    with pytest.raises(ObserverError, match="finite"):
        obs.update(2.0, math.nan, 0.0, straight_plan())


def test_one_progress_feeds_several_windows_exactly_like_separate_observers() -> None:
    long_obs, short_obs = PerformanceObserver(window_s=2.0), PerformanceObserver(window_s=1.0)
    progress, windows = PlanProgress(), (ProgressWindow(2.0, 1.0), ProgressWindow(1.0, 1.0))
    rng = np.random.default_rng(3)
    plan = None
    for k in range(120):
        x, y = 1.0 + 0.4 * k * DT + rng.normal(0.0, 0.01), rng.normal(0.0, 0.05)
        if k % 20 == 5:
            plan = straight_plan(x0=x - 0.3, y=0.02 * k)  # replans, each starting near the robot
        elif k == 70:
            plan = None
        start, advance = progress.step(k * DT, x, y, plan)
        assert (start is None) == (k == 0) and (start is None or start == pytest.approx((k - 1) * DT))
        shared = [w.record(k * DT, start, advance) for w in windows]
        assert shared == [long_obs.update(k * DT, x, y, plan), short_obs.update(k * DT, x, y, plan)], k
    assert windows[1].value() == short_obs.value() != 0.0


def test_check_window_rejects_non_positive_or_infinite_values() -> None:
    check_window(1.0, 0.5)
    with pytest.raises(ObserverError, match="window must be > 0 s, got inf"):
        check_window(math.inf, 1.0)
    with pytest.raises(ObserverError, match=r"v_max must be > 0 m/s, got 0\.0"):
        check_window(1.0, 0.0)


def test_projection_extends_the_end_segments() -> None:
    plan = straight_plan(0.0, 2.0, step=0.5)
    xy = np.ascontiguousarray(plan.xy)
    cum = arc_lengths(xy)
    assert cum[-1] == pytest.approx(2.0)
    assert project_onto_plan(xy, cum, -0.3, 1.0, -1, 20)[0] == pytest.approx(-0.3)
    assert project_onto_plan(xy, cum, 2.4, -1.0, -1, 20)[0] == pytest.approx(2.4)
    assert project_onto_plan(xy, cum, 1.2, 0.3, -1, 20) == (pytest.approx(1.2), 2)


def test_projection_of_a_one_pose_plan_is_zero() -> None:
    xy = np.zeros((1, 2))
    assert project_onto_plan(xy, arc_lengths(xy), 3.0, 4.0, -1, 20) == (0.0, 0)


def test_windowed_search_slides_to_the_robot() -> None:
    plan = straight_plan(0.0, 20.0, step=0.05)
    xy = np.ascontiguousarray(plan.xy)
    cum = arc_lengths(xy)
    s, k = project_onto_plan(xy, cum, 15.02, 0.1, 0, 5)  # hint far behind, window of 5 segments
    assert s == pytest.approx(15.02)
    assert k == 300


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 1.0), st.floats(-0.3, 0.3), st.integers(-20, 20))
def test_windowed_projection_matches_the_full_search(seed: int, frac: float, offset: float,
                                                     shift: int) -> None:
    rng = np.random.default_rng(seed)
    # a gently winding plan, 0.1 m steps
    heading = np.cumsum(rng.normal(0.0, 0.05, 200))
    xy = np.ascontiguousarray(np.column_stack([np.cumsum(0.1 * np.cos(heading)),
                                               np.cumsum(0.1 * np.sin(heading))]))
    cum = arc_lengths(xy)
    k = min(int(frac * 198), 198)
    n = np.array([-np.sin(heading[k]), np.cos(heading[k])])
    p = 0.5 * (xy[k] + xy[k + 1]) + offset * n
    full = project_onto_plan(xy, cum, p[0], p[1], -1, 20)
    hint = min(max(full[1] + shift, 0), 198)
    assert project_onto_plan(xy, cum, p[0], p[1], hint, 20)[0] == pytest.approx(full[0], abs=1e-12)


def test_an_odometry_jump_is_no_progress_and_is_counted():
    import numpy as np

    from ctxnav.nav.planner import GlobalPlan
    from ctxnav.observe.performance import PerformanceObserver

    plan = GlobalPlan(np.array([[x, 0.0, 0.0] for x in np.linspace(0.0, 2e6, 11)]))
    obs = PerformanceObserver(window_s=2.0, v_max=1.0)
    obs.update(0.0, 0.0, 0.0, plan)
    obs.update(1.0, 0.5, 0.0, plan)  # 0.5 m in 1 s: driven
    value = obs.update(1.1, 1e6, 0.0, plan)  # 10⁶ m in 0.1 s: a jump, not progress
    assert obs.jumps == 1
    assert value == pytest.approx(0.5 / (1.0 * 1.1))
    after = obs.update(2.1, 1e6 + 0.5, 0.0, plan)  # driving on from the new position counts again
    # the window keeps the steps that start at 1.0 s (the jump: 0 m) and 1.1 s (0.5 m), spanning 1.1 s
    assert after == pytest.approx(0.5 / 1.1)
