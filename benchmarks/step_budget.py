"""Where a control step's time goes: exclusive CPU time of named methods, summed while a block runs.

``PartTimers`` wraps methods of classes (``{part: [(class, method name), ...]}``) for the duration of a
``with`` block and charges each call's process CPU time to its part, minus the time of wrapped calls it
made itself (so the parts add up to no more than the whole: move_base's cycle is charged only for its own
Python, not for the local and global planners it calls). The methods are restored on exit, also after an
exception. The wrappers add two clock reads per call, so a loop measured this way runs a little slower than
the real-time-factor runs; the benchmark measures the budget in runs of its own.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Mapping, Sequence
from types import TracebackType
from typing import Any


class PartTimers:
    """Exclusive CPU seconds and calls per part, collected while the ``with`` block runs."""

    def __init__(self, parts: Mapping[str, Sequence[tuple[type, str]]],
                 clock: Callable[[], float] = time.process_time) -> None:
        """Name the parts and the (class, method) pairs charged to each."""
        self.parts = {name: tuple(methods) for name, methods in parts.items()}
        seen: set[tuple[type, str]] = set()
        for methods in self.parts.values():
            for pair in methods:
                if pair in seen:
                    raise ValueError(f"{pair[0].__name__}.{pair[1]} is named by two parts")
                seen.add(pair)
        self.seconds = {name: 0.0 for name in self.parts}
        self.calls = {name: 0 for name in self.parts}
        self._clock = clock
        self._originals: list[tuple[type, str, Any]] = []
        # the children's time of each open wrapped call, innermost last
        self._stack: list[float] = []

    def reset(self) -> None:
        """Zero the sums (e.g. after a warm-up run)."""
        for name in self.parts:
            self.seconds[name] = 0.0
            self.calls[name] = 0

    def _wrapped(self, part: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        clock = self._clock
        stack = self._stack
        seconds = self.seconds
        calls = self.calls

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
                    stack[-1] += elapsed

        return timed

    def __enter__(self) -> PartTimers:
        """Wrap every named method."""
        for part, methods in self.parts.items():
            for owner, name in methods:
                # the attribute as defined on the class itself: a plain function (an instance method)
                original = owner.__dict__.get(name)
                if not callable(original) or isinstance(original, (staticmethod, classmethod)):
                    self.__exit__(None, None, None)
                    raise AttributeError(f"{owner.__name__} defines no instance method {name!r}")
                self._originals.append((owner, name, original))
                setattr(owner, name, self._wrapped(part, original))
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Put the original methods back."""
        while self._originals:
            owner, name, original = self._originals.pop()
            setattr(owner, name, original)
        self._stack.clear()
