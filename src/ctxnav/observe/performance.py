"""The performance observer: progress along the global plan over the last T seconds.

performance = (arc length advanced along the plan during the window) / (v_max · window), where the
window is the last ``window_s`` seconds (the elapsed time while less history exists). Driving backwards
along the plan gives a negative value.

The advance is accumulated step by step: at every update the previous and the current position are
both projected onto the *current* plan and the arc-length difference is recorded; the window sums the
recorded steps. With one plan this telescopes to ``s(now) − s(t − T)``; when the plan changes (the
global planner replans at ≥ 1 Hz, from the robot's position), each step is still measured on the plan
the robot was following at that step, so a replan never shows up as a jump of progress.

Projection: the closest point of the plan polyline, with the first segment extended backwards and the
last one extended forwards (a position just behind a fresh plan's start gets a negative arc length
instead of being clamped to 0). The search covers a window of segments around the previous projection
and slides while the minimum lies on its border; a new plan is searched in full once.

``PlanProgress`` does the projections and ``ProgressWindow`` sums a window, so that several windows over the
same run (the suite's 2 s and 1 s) project each position once.
"""

from __future__ import annotations

import math
from collections import deque

import numba as nb
import numpy as np

from ctxnav.nav.planner import GlobalPlan
from ctxnav.observe.errors import ObserverError

_SEARCH_HALF_WINDOW = 20  # segments either side of the previous projection
# an odometry jump: a position change no ground robot drives between two updates (faster than
# JUMP_SPEED_MPS, beyond JUMP_SLACK_M of localisation noise); it counts as no progress
JUMP_SPEED_MPS = 10.0
JUMP_SLACK_M = 0.5
_TIME_EPS_S = 1e-9


@nb.njit(cache=True)
def arc_lengths(xy: np.ndarray) -> np.ndarray:
    """Return the cumulative arc length (N,) at each vertex of a polyline (N, 2)."""
    n = xy.shape[0]
    out = np.zeros(n)
    for k in range(1, n):
        out[k] = out[k - 1] + math.hypot(xy[k, 0] - xy[k - 1, 0], xy[k, 1] - xy[k - 1, 1])
    return out


@nb.njit(cache=True)
def _segment_point(xy, cum, k, n_seg, px, py):
    """Return (squared distance, arc length) of the closest point of segment k (ends extended)."""
    ax = xy[k, 0]
    ay = xy[k, 1]
    dx = xy[k + 1, 0] - ax
    dy = xy[k + 1, 1] - ay
    len2 = dx * dx + dy * dy
    if len2 <= 1e-24:
        ex = px - ax
        ey = py - ay
        return ex * ex + ey * ey, cum[k]
    t = ((px - ax) * dx + (py - ay) * dy) / len2
    if t < 0.0 and k > 0:
        t = 0.0
    if t > 1.0 and k < n_seg - 1:
        t = 1.0
    ex = px - (ax + t * dx)
    ey = py - (ay + t * dy)
    return ex * ex + ey * ey, cum[k] + t * (cum[k + 1] - cum[k])


@nb.njit(cache=True)
def project_onto_plan(xy: np.ndarray, cum: np.ndarray, px: float, py: float, hint: int,
                      half_window: int) -> tuple[float, int]:
    """Return (arc length, segment) of the projection of (px, py); ``hint < 0`` searches the whole plan."""
    n_seg = xy.shape[0] - 1
    if n_seg < 1:
        return 0.0, 0
    if hint < 0:
        lo = 0
        hi = n_seg
    else:
        hint = min(hint, n_seg - 1)
        lo = max(0, hint - half_window)
        hi = min(n_seg, hint + half_window + 1)
    best_d = math.inf
    best_s = 0.0
    best_k = lo
    for k in range(lo, hi):
        d, s = _segment_point(xy, cum, k, n_seg, px, py)
        if d < best_d:
            best_d, best_s, best_k = d, s, k
    # slide the window while the minimum sits on its border (the robot outran the window)
    while best_k == hi - 1 and hi < n_seg:
        d, s = _segment_point(xy, cum, hi, n_seg, px, py)
        if d >= best_d:
            break
        best_d, best_s, best_k = d, s, hi
        hi += 1
    while best_k == lo and lo > 0:
        d, s = _segment_point(xy, cum, lo - 1, n_seg, px, py)
        if d >= best_d:
            break
        best_d, best_s, best_k = d, s, lo - 1
        lo -= 1
    return best_s, best_k


class PlanProgress:
    """Arc length advanced along the followed global plan between consecutive positions."""

    def __init__(self) -> None:
        """Start without history."""
        self.reset()

    def reset(self) -> None:
        """Forget the plan and the last position (start of a new run)."""
        self._plan: GlobalPlan | None = None
        self._xy = np.zeros((0, 2))
        self._cum = np.zeros(0)
        self._hint = -1
        self._s = 0.0
        self._prev: tuple[float, float, float] | None = None  # (t, x, y) of the last update
        self.jumps = 0  # odometry jumps seen since the reset (each recorded as no progress)

    def _take_plan(self, plan: GlobalPlan) -> None:
        """Adopt a new plan: its vertices and cumulative arc lengths."""
        self._plan = plan
        self._xy = np.ascontiguousarray(plan.poses[:, :2], dtype=np.float64)
        self._cum = arc_lengths(self._xy)
        self._hint = -1

    def _project(self, x: float, y: float) -> float:
        """Return the arc length of (x, y) on the current plan and remember where it fell."""
        s, self._hint = project_onto_plan(self._xy, self._cum, x, y, self._hint, _SEARCH_HALF_WINDOW)
        return s

    def step(self, t: float, x: float, y: float, plan: GlobalPlan | None) -> tuple[float | None, float]:
        """Record the position at time ``t``; return (time of the last position, advance since it).

        Both positions are projected onto ``plan`` (None or empty: no progress); the first call returns
        (None, 0.0). An odometry jump (farther than ``JUMP_SLACK_M + JUMP_SPEED_MPS · dt``) advances 0
        and is counted in ``jumps``: a relocalised robot has not driven the distance.

        Raises:
            ObserverError: if time goes backwards or a value is not finite.
        """
        if not (math.isfinite(t) and math.isfinite(x) and math.isfinite(y)):
            raise ObserverError(f"performance update needs finite t, x, y; got {t!r}, {x!r}, {y!r}")
        prev = self._prev
        if prev is not None and t < prev[0]:
            raise ObserverError(f"time went backwards: {t} s after {prev[0]} s")
        jumped = prev is not None and math.hypot(x - prev[1], y - prev[2]) > (
            JUMP_SLACK_M + JUMP_SPEED_MPS * (t - prev[0]))
        self.jumps += int(jumped)
        if plan is None or len(plan) == 0:
            self._plan = None
            advance = 0.0
        else:
            same = self._plan is not None and (plan is self._plan or plan.poses is self._plan.poses)
            if not same:
                self._take_plan(plan)
                if prev is not None:
                    self._s = self._project(prev[1], prev[2])
            if jumped:
                self._hint = -1  # the projection window around the old position means nothing now
            s = self._project(x, y)
            advance = s - self._s if prev is not None and not jumped else 0.0
            self._s = s
        self._prev = (t, x, y)
        return (None if prev is None else prev[0]), advance


class ProgressWindow:
    """The advances of the last ``window_s`` seconds, normalised by ``v_max · window``."""

    def __init__(self, window_s: float, v_max: float) -> None:
        """Store the window length in seconds and the maximum speed in m/s (both checked by the caller)."""
        self.window_s = window_s
        self.v_max = v_max
        self.reset()

    def reset(self) -> None:
        """Forget the history."""
        self._t: float | None = None  # time of the last update
        self._starts: deque[float] = deque()  # start time of each recorded step
        self._advances: deque[float] = deque()  # arc length advanced in that step, metres

    def record(self, t: float, start: float | None, advance: float) -> float:
        """Record the step from ``start`` (None: first update, nothing recorded) to ``t``; return the value."""
        if start is not None:
            self._starts.append(start)
            self._advances.append(advance)
        self._t = t
        horizon = t - self.window_s - _TIME_EPS_S
        starts = self._starts
        while starts and starts[0] < horizon:
            starts.popleft()
            self._advances.popleft()
        return self.value()

    def value(self) -> float:
        """Return the performance of the last update (0.0 before two updates or over a zero-length window)."""
        if not self._starts or self._t is None:
            return 0.0
        span = self._t - self._starts[0]
        if span <= 0.0:
            return 0.0
        return sum(self._advances) / (self.v_max * min(span, self.window_s))


def check_window(window_s: float, v_max: float) -> None:
    """Validate a performance window and speed.

    Raises:
        ObserverError: if either is not positive.
    """
    if not (math.isfinite(window_s) and window_s > 0.0):
        raise ObserverError(f"performance window must be > 0 s, got {window_s!r}")
    if not (math.isfinite(v_max) and v_max > 0.0):
        raise ObserverError(f"v_max must be > 0 m/s, got {v_max!r}")


class PerformanceObserver:
    """Progress along the global plan over a sliding time window, normalised by ``v_max · window``."""

    def __init__(self, window_s: float = 2.0, v_max: float = 1.0) -> None:
        """Store the window length in seconds and the maximum speed in m/s.

        Raises:
            ObserverError: if either is not positive.
        """
        check_window(window_s, v_max)
        self.window_s = float(window_s)
        self.v_max = float(v_max)
        self._progress = PlanProgress()
        self._window = ProgressWindow(self.window_s, self.v_max)

    def reset(self) -> None:
        """Forget the history and the plan (start of a new run)."""
        self._progress.reset()
        self._window.reset()

    def update(self, t: float, x: float, y: float, plan: GlobalPlan | None) -> float:
        """Record the robot position at time ``t`` and return the performance over the window.

        Args:
            t: time in seconds (non-decreasing between calls).
            x: robot x in the plan's frame, metres.
            y: robot y.
            plan: the global plan being followed (None or empty: this step records no progress).

        Returns:
            Advance along the plan in the window divided by ``v_max · window`` (0.0 on the first call).

        Raises:
            ObserverError: if time goes backwards or a value is not finite.
        """
        return self._window.record(t, *self._progress.step(t, x, y, plan))

    def value(self) -> float:
        """Return the performance of the last update (0.0 before two updates or over a zero-length window)."""
        return self._window.value()

    @property
    def jumps(self) -> int:
        """Return the odometry jumps seen since the reset (each recorded as no progress)."""
        return self._progress.jumps
