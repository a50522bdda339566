"""Where a control step's time goes: exclusive CPU time of named methods, summed while a block runs.

``PartTimers`` wraps methods of classes (``{part: [(class, method name), ...]}``) for the duration of a
``with`` block and charges each call's process CPU time to its part, minus the time of the wrapped calls it
made itself (so the parts add up to no more than the whole: move_base's cycle is charged only for its own
Python, not for the local and global planners it calls). The methods are restored on exit, also after an
exception.

A wrapper costs a little on every call (two clock reads and some bookkeeping), paid by whoever called the
wrapped method. That cost is measured once, on a wrapped empty method against the bare one with the same
clock (``overhead_s``), and taken off the callers: a wrapped caller is not charged it, and
``overhead_total_s`` (calls times the cost) is what the caller of the block subtracts from its own time.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Mapping, Sequence
from types import TracebackType
from typing import Any

_CALIBRATION_CALLS = 20_000


class PartTimers:
    """Exclusive CPU seconds and calls per part, collected while the ``with`` block runs."""

    def __init__(self, parts: Mapping[str, Sequence[tuple[type, str]]],
                 clock: Callable[[], float] = time.process_time, overhead_s: float | None = None) -> None:
        """Name the parts and the (class, method) pairs charged to each.

        Args:
            parts: the (class, method name) pairs of each part; a pair may belong to one part only.
            clock: the clock the calls are timed with (seconds).
            overhead_s: a wrapper's cost per call; None measures it with ``clock`` on entering the block.
        """
        self.parts = {name: tuple(methods) for name, methods in parts.items()}
        seen: set[tuple[type, str]] = set()
        for methods in self.parts.values():
            for pair in methods:
                if pair in seen:
                    raise ValueError(f"{pair[0].__name__}.{pair[1]} is named by two parts")
                seen.add(pair)
        self.seconds = {name: 0.0 for name in self.parts}
        self.calls = {name: 0 for name in self.parts}
        self.overhead_s = overhead_s
        self._clock = clock
        self._originals: list[tuple[type, str, Any]] = []
        # the children's time of each open wrapped call, innermost last
        self._stack: list[float] = []

    @property
    def overhead_total_s(self) -> float:
        """What the wrappers cost in all (seconds since the last reset): every timed call times ``overhead_s``."""
        return sum(self.calls.values()) * (self.overhead_s or 0.0)

    def reset(self) -> None:
        """Zero the sums (e.g. after a warm-up run)."""
        for name in self.parts:
            self.seconds[name] = 0.0
            self.calls[name] = 0

    def _wrapped(self, part: str, fn: Callable[..., Any], seconds: dict[str, float], calls: dict[str, int],
                 overhead: float) -> Callable[..., Any]:
        clock = self._clock
        stack = self._stack

        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            stack.append(0.0)
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = clock() - t0
                children = stack.pop()
                seconds[part] += elapsed - children
                calls[part] += 1
                if stack:
                    stack[-1] += elapsed + overhead

        return timed

    def _calibrate(self) -> float:
        """Return a wrapper's cost per call: a wrapped empty method against the bare one, the least of three."""

        class _Probe:
            def call(self) -> None:
                return None

        probe = _Probe()
        bare = probe.call
        scratch_s: dict[str, float] = {"probe": 0.0}
        scratch_n: dict[str, int] = {"probe": 0}
        wrapped = self._wrapped("probe", _Probe.call, scratch_s, scratch_n, 0.0)
        clock = self._clock
        best = float("inf")
        for _ in range(3):
            t0 = clock()
            for _ in range(_CALIBRATION_CALLS):
                bare()
            t1 = clock()
            for _ in range(_CALIBRATION_CALLS):
                wrapped(probe)
            t2 = clock()
            best = min(best, ((t2 - t1) - (t1 - t0)) / _CALIBRATION_CALLS)
        return max(0.0, best)

    def __enter__(self) -> PartTimers:
        """Measure the wrappers' cost if not given, then wrap every named method."""
        if self.overhead_s is None:
            self.overhead_s = self._calibrate()
        for part, methods in self.parts.items():
            for owner, name in methods:
                # the attribute as defined on the class itself: a plain function (an instance method)
                original = owner.__dict__.get(name)
                if not callable(original) or isinstance(original, (staticmethod, classmethod)):
                    self.__exit__(None, None, None)
                    raise AttributeError(f"{owner.__name__} defines no instance method {name!r}")
                self._originals.append((owner, name, original))
                setattr(owner, name, self._wrapped(part, original, self.seconds, self.calls, self.overhead_s))
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Put the original methods back."""
        while self._originals:
            owner, name, original = self._originals.pop()
            setattr(owner, name, original)
        self._stack.clear()
