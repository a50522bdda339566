"""Monitor phase of the MAPE-K loop: periodic sampling of the observer columns and moving-average smoothing."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence

# mission times are sums of 0.05 s steps, so 0.30000000000000004 must count as 0.3
TIME_EPS_S = 1e-6


class PeriodicTimer:
    """Fires at a fixed rate from the first time it is asked, without drift and without bursts."""

    __slots__ = ("_first_delay_s", "_next_s", "period_s")

    def __init__(self, period_s: float, *, first_delay_s: float = 0.0) -> None:
        """Store the period; the first firing is ``first_delay_s`` after the first call of ``due``."""
        self.period_s = period_s
        self._first_delay_s = first_delay_s
        self._next_s: float | None = None

    def due(self, t: float) -> bool:
        """Return whether the timer fires at time ``t`` (s); if so, schedule the next firing."""
        if self._next_s is None:
            self._next_s = t + self._first_delay_s
        if t + TIME_EPS_S < self._next_s:
            return False
        # skip missed slots instead of firing several times in a row after a gap
        while self._next_s <= t + TIME_EPS_S:
            self._next_s += self.period_s
        return True


class SlidingMean:
    """Moving average of the last ``size`` samples; non-finite samples occupy a slot but are not averaged."""

    __slots__ = ("_values",)

    def __init__(self, size: int) -> None:
        """Create an empty window of ``size`` samples."""
        self._values: deque[float] = deque(maxlen=size)

    def push(self, value: float) -> None:
        """Add one sample, dropping the oldest once the window is full."""
        self._values.append(value)

    def clear(self) -> None:
        """Forget every sample."""
        self._values.clear()

    def __len__(self) -> int:
        """Return the number of samples held."""
        return len(self._values)

    def mean(self) -> float:
        """Return the mean of the finite samples, NaN when there is none."""
        total = 0.0
        count = 0
        for v in self._values:
            if math.isfinite(v):
                total += v
                count += 1
        return total / count if count else math.nan


class Monitor:
    """Samples named metric columns at a fixed period and smooths each over its last ``window`` samples."""

    __slots__ = ("_timer", "_windows")

    def __init__(self, columns: Iterable[str], *, period_s: float, window: int) -> None:
        """Create one window per column (duplicates merged)."""
        self._timer = PeriodicTimer(period_s)
        self._windows = {c: SlidingMean(window) for c in dict.fromkeys(columns)}

    @property
    def columns(self) -> tuple[str, ...]:
        """Return the monitored columns."""
        return tuple(self._windows)

    def sample(self, t: float, metrics: Mapping[str, float]) -> bool:
        """Record the columns of ``metrics`` if a sample is due at ``t`` (missing column = NaN).

        Returns:
            Whether a sample was taken.
        """
        if not self._timer.due(t):
            return False
        for column, window in self._windows.items():
            value = metrics.get(column, math.nan)
            window.push(float(value) if value is not None else math.nan)
        return True

    def clear(self, columns: Sequence[str]) -> None:
        """Forget the samples of ``columns``."""
        for column in columns:
            self._windows[column].clear()

    def smoothed(self, column: str) -> float:
        """Return the moving average of ``column`` (NaN if no finite sample)."""
        return self._windows[column].mean()
