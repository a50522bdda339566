"""The loop benchmark's step budget: each part is charged its own time, never its wrapped callees'."""

from __future__ import annotations

import pytest
from benchmarks.step_budget import PartTimers


class _FakeClock:
    """A clock that moves only when the code under test says so."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _classes(clock: _FakeClock):
    class Inner:
        def work(self) -> str:
            clock.t += 2.0
            return "inner"

    class Outer:
        def __init__(self) -> None:
            self.inner = Inner()

        def work(self) -> str:
            clock.t += 1.0
            out = self.inner.work()
            clock.t += 4.0
            return out

    return Inner, Outer


def test_a_caller_is_charged_its_own_time_without_its_wrapped_callees():
    clock = _FakeClock()
    inner_cls, outer_cls = _classes(clock)
    outer = outer_cls()
    with PartTimers({"outer": [(outer_cls, "work")], "inner": [(inner_cls, "work")]}, clock=clock) as timers:
        assert outer.work() == "inner"
        assert outer.work() == "inner"
        outer.inner.work()
    # outer: 2 × (1 + 4); inner: 3 × 2 (twice through outer, once directly)
    assert timers.seconds == {"outer": 10.0, "inner": 6.0}
    assert timers.calls == {"outer": 2, "inner": 3}
    timers.reset()
    assert timers.seconds == {"outer": 0.0, "inner": 0.0} and timers.calls == {"outer": 0, "inner": 0}


def test_a_wrappers_cost_is_taken_off_its_caller_and_counted_once_per_call():
    clock = _FakeClock()
    inner_cls, outer_cls = _classes(clock)
    outer = outer_cls()
    with PartTimers({"outer": [(outer_cls, "work")], "inner": [(inner_cls, "work")]}, clock=clock,
                    overhead_s=0.5) as timers:
        outer.work()
        outer.work()
        outer.inner.work()
    # outer: 2 × (7 − (2 + 0.5)); inner unchanged; five timed calls
    assert timers.seconds == {"outer": 9.0, "inner": 6.0}
    assert timers.overhead_total_s == 2.5
    timers.reset()
    assert timers.overhead_total_s == 0.0


def test_the_measured_cost_of_a_wrapper_is_small_and_not_negative():
    clock = _FakeClock()
    inner_cls, _ = _classes(clock)
    # a clock that never moves measures no cost
    with PartTimers({"inner": [(inner_cls, "work")]}, clock=clock) as timers:
        assert timers.overhead_s == 0.0
    with PartTimers({"inner": [(inner_cls, "work")]}) as timers:
        assert 0.0 <= timers.overhead_s < 1e-4 and timers.overhead_total_s == 0.0


def test_the_methods_are_restored_after_the_block_and_after_an_error():
    clock = _FakeClock()
    inner_cls, outer_cls = _classes(clock)
    original = inner_cls.__dict__["work"]
    with pytest.raises(RuntimeError), PartTimers({"inner": [(inner_cls, "work")]}, clock=clock):
        assert inner_cls.__dict__["work"] is not original
        raise RuntimeError("boom")
    assert inner_cls.__dict__["work"] is original
    # an exception inside a wrapped call is still charged, and the stack does not leak into the next call
    clock.t = 0.0

    class Failing:
        def work(self) -> None:
            clock.t += 3.0
            raise ValueError("no")

    with PartTimers({"f": [(Failing, "work")], "outer": [(outer_cls, "work")]}, clock=clock) as timers:
        with pytest.raises(ValueError):
            Failing().work()
        outer_cls().work()
    assert timers.seconds == {"f": 3.0, "outer": 7.0}


def test_a_method_named_twice_or_missing_is_refused_and_nothing_stays_wrapped():
    clock = _FakeClock()
    inner_cls, outer_cls = _classes(clock)
    with pytest.raises(ValueError, match="two parts"):
        PartTimers({"a": [(inner_cls, "work")], "b": [(inner_cls, "work")]})
    original = outer_cls.__dict__["work"]
    with (pytest.raises(AttributeError, match="no instance method 'nothing'"),
          PartTimers({"a": [(outer_cls, "work")], "b": [(inner_cls, "nothing")]})):
        pass
    assert outer_cls.__dict__["work"] is original


def test_the_loop_budget_names_methods_that_exist():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        from bench_loop import STEP_PARTS
    finally:
        sys.path.pop(0)
    # entering and leaving wraps and restores every part's methods (a renamed method fails here, not in a run)
    with PartTimers(STEP_PARTS) as timers:
        pass
    assert set(timers.seconds) == set(STEP_PARTS)
