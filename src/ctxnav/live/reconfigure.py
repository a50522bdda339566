"""The live node's parameter sets, for either ROS: one in flight, its outcome, and the fallback on a refusal.

The core's ``ReconfigurationRequest``\\ s are sent in step order, one at a time (the transport sends one and
reports its answer). An applied last step makes its configuration the one the robot runs. A refused or
timed-out set is logged, the steps left of the same switch are dropped, the core is told what the robot
runs, and the node falls back to the *safest design it can apply*: the knowledge base's design with the
highest static safety estimate that the robot has not refused in this run (with ``same_kind``, only those
of the planner kind the robot runs: a Nav2 controller plugin cannot change kind; move_base can). When that
is refused too, or none is left, the robot keeps what it ran.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ctxnav.adapt.knowledge import KnowledgeBase
from ctxnav.live.core import LiveCore, ReconfigurationRequest
from ctxnav.live.reconfig_map import ParameterValue

APPLIED, REFUSED, TIMEOUT = "applied", "refused", "timeout"
_REL_TOL = 1e-9


def safest_fallback(knowledge: KnowledgeBase | None, candidates: list[str], refused: set[str]) -> str | None:
    """Return the candidate with the highest static safety estimate not refused yet (ties: the first)."""
    if knowledge is None:
        return None
    best: tuple[float, str] | None = None
    for config in candidates:
        if config in refused or config not in knowledge.configs:
            continue
        safety = knowledge.design(config).estimates.get("safety")
        if safety is not None and (best is None or safety > best[0]):
            best = (float(safety), config)
    return best[1] if best else None


def same_value(a: Any, b: ParameterValue) -> bool:
    """Return whether a server's answer ``a`` is the requested value ``b`` (floats up to rounding)."""
    if isinstance(b, bool | str) or isinstance(a, bool | str):
        return type(a) is type(b) and a == b
    try:
        return math.isclose(float(a), float(b), rel_tol=_REL_TOL, abs_tol=1e-12)
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True, slots=True)
class InFlight:
    """The set sent and not answered yet: the transport's handle on it, when it was sent."""

    request: ReconfigurationRequest
    fallback: bool
    handle: Any  # what ``start`` returned: a future, or where a worker thread puts the answer
    started: float  # time.monotonic(), for the timeout
    sent: float  # time.perf_counter(), for the outcome's ms


class Reconfigurer:
    """The queue of parameter sets of a live node: sends them in order, records outcomes, falls back on refusals."""

    def __init__(self, core: LiveCore, knowledge: KnowledgeBase | None, *,
                 start: Callable[[ReconfigurationRequest], Any], publish: Callable[[dict[str, Any]], None],
                 log: Callable[[str], None], same_kind: bool, on_sent: Callable[[InFlight], None] | None = None,
                 cancel: Callable[[Any], None] | None = None) -> None:
        """Send with ``start`` (returning the handle of the set sent), report outcomes with ``publish``.

        ``on_sent`` runs once the set is in flight (where the transport hooks its answer: it may come at
        once); ``cancel`` gets the handle of a set that timed out.
        """
        self.core, self.knowledge = core, knowledge
        self._start, self._on_sent, self._publish, self._log, self._cancel = start, on_sent, publish, log, cancel
        self.same_kind = same_kind
        self.queue: deque[tuple[ReconfigurationRequest, bool]] = deque()  # (request, is a fallback)
        self.inflight: InFlight | None = None
        self.refused: set[str] = set()
        self.confirmed = core.running  # the last configuration the robot applied (or started with)
        self.outcomes: list[dict[str, Any]] = []

    def send(self, requests: tuple[ReconfigurationRequest, ...] | list[ReconfigurationRequest]) -> None:
        """Queue the core's requests for the robot, in order; send the first if none is in flight."""
        for request in requests:
            self.queue.append((request, False))
        self.send_next()

    def send_next(self) -> None:
        """Send the next queued set unless one is in flight."""
        if self.inflight is not None or not self.queue:
            return
        request, fallback = self.queue.popleft()
        handle = self._start(request)
        self.inflight = InFlight(request, fallback, handle, time.monotonic(), time.perf_counter())
        if self._on_sent is not None:
            self._on_sent(self.inflight)

    def complete(self, request: ReconfigurationRequest, result: str, reason: str) -> None:
        """Record the robot's answer to ``request`` (ignored when it is no longer in flight: timed out)."""
        inflight = self.inflight
        if inflight is None or inflight.request is not request:
            return
        self.inflight = None
        self._finish(request, inflight.fallback, result, reason, (time.perf_counter() - inflight.sent) * 1e3)

    def time_out(self, after_s: float, set_timeout_s: float) -> None:
        """Finish the set in flight as timed out once it has waited ``after_s`` (its late answer is ignored)."""
        inflight = self.inflight
        if inflight is None or time.monotonic() - inflight.started < after_s:
            return
        self.inflight = None
        if self._cancel is not None:
            self._cancel(inflight.handle)
        self._finish(inflight.request, inflight.fallback, TIMEOUT, f"no answer within {set_timeout_s:g} s",
                     (time.perf_counter() - inflight.sent) * 1e3)

    def _finish(self, request: ReconfigurationRequest, fallback: bool, result: str, reason: str, ms: float) -> None:
        """Record one set's outcome; on a refusal, tell the core what runs and fall back."""
        if result == APPLIED:
            if request.step == request.steps - 1:
                self.confirmed = request.config
                self.core.set_running(request.config)
            where = f" ({reason})" if reason else ""
            self._log(f"t={request.t:.3f} s: {request.node}: {len(request.parameters)} parameters of "
                      f"{request.config} applied in {ms:.1f} ms{where}")
        else:
            self.refused.add(request.config)
            # the steps after a refused one belong to the same switch: drop them
            self.queue = deque(q for q in self.queue if q[0].config != request.config)
            self._log(f"t={request.t:.3f} s: {request.node}: set for {request.config} {result}: {reason}; "
                      f"the robot runs {self.confirmed}")
            self.core.set_running(self.confirmed)
            if not fallback:
                self._fall_back(request)
        outcome = {**request.to_dict(), "result": result, "robot_reason": reason, "ms": round(ms, 3),
                   "fallback": fallback, "running": self.core.running}
        self.outcomes.append(outcome)
        self._publish(outcome)
        self.send_next()

    def _fall_back(self, refused: ReconfigurationRequest) -> None:
        """Queue the safest design the robot has not refused (of the running planner kind, with ``same_kind``)."""
        mapping = self.core.reconfiguration_map
        if mapping is None:
            return
        if self.same_kind:
            kind = mapping.resolve(self.confirmed).planner
            candidates = [c for c in mapping.configs if mapping.resolve(c).planner == kind]
            which = f"the {kind} designs"
        else:
            candidates, which = list(mapping.configs), "the designs"
        choice = safest_fallback(self.knowledge, candidates, self.refused)
        if choice is None or choice == self.confirmed:
            self._log(f"t={refused.t:.3f} s: fallback: no safer design left to apply; keeping {self.confirmed}")
            return
        self._log(f"t={refused.t:.3f} s: fallback: {choice} (highest static safety of {which} the robot has not "
                  "refused)")
        steps = mapping.steps(choice, self.confirmed)
        for i, step in enumerate(steps):
            self.queue.append((ReconfigurationRequest(refused.stamp_ns, refused.t, choice, self.confirmed, step.node,
                                                      step.parameters, f"fallback after {refused.config} was refused",
                                                      i, len(steps)), True))
