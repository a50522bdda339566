"""The live core: timestamped robot inputs in, observer rows and reconfiguration requests out.

Middleware-neutral: a transport (ROS 1, ROS 2, a bag replay) copies each message into a record of
``ctxnav.live.records`` and pushes it; nothing here reads a clock, so the same records in the same order
give the same rows and requests.

Semantics:

- **Time.** The core's clock is the newest stamp it has received (``watermark``). ``t`` in the rows is
  seconds since ``time_origin_ns`` (default: the first stamp received).
- **Rows.** One row per scan (or per ``observe_period_s`` when set), computed once the watermark has
  passed the scan's stamp (a later record or ``tick``; ``flush`` at the end), from the newest odometry,
  costmap and plan stamped at or before the scan. Records with the scan's own stamp count as before, as
  in ``observe-bag``; so a replay of a bag gives ``observe-bag``'s rows. Scans before all three other
  inputs have arrived, and scans older than the last observed one, give no row.
- **Rates.** A costmap message is converted once, when it arrives; its obstacle densities are computed on
  the first row that uses it and held on the later rows until the next message (the paper's density node
  subscribed to the costmap topic; ``ctxnav.observe.suite``). Every row computes the scan's observers
  (safety, narrowness) and performance afresh.
- **Adaptation.** For a fresh row the MAPE-K loop (the ``Supervisor``: monitor every cycle at its own
  rate, reason at its period) sees the row's metrics; a switch it executes becomes the map's
  ``ReconfigurationRequest``\\ s. A row whose scan is older than ``scan_max_age_s`` or whose costmap is older
  than ``costmap_max_age_s`` (relative to the watermark) is not shown to the loop; when a reasoning slot
  falls on such a row, or passes while no scan arrives, the row says ``decision = skipped`` with the reason,
  and a log line says the same.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from ctxnav.adapt.monitor import PeriodicTimer
from ctxnav.live.errors import LiveError
from ctxnav.live.reconfig_map import ParameterValue, ReconfigurationMap
from ctxnav.live.records import CostmapInput, InputRecord, OdometryInput, PlanInput, ScanInput
from ctxnav.nav.costmap_publisher import PublishedCostmap
from ctxnav.nav.mission import Supervisor
from ctxnav.observe.errors import ObserverError
from ctxnav.observe.suite import ObserverSettings, ObserverSuite

NS = 1_000_000_000
KEEP = "keep"
SWITCH = "switch"
SKIPPED = "skipped"
# columns after observe-bag's: what the core decided on this row
DECISION_COLUMNS = ("config", "scan_age_s", "costmap_age_s", "decision", "skip_reason")


class LiveSettings(BaseModel):
    """Rates and staleness limits of the live core."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scan_max_age_s: float = Field(0.5, gt=0.0, allow_inf_nan=False,
                                  description="no adaptation on a scan older than this (relative to the latest stamp)")
    costmap_max_age_s: float = Field(1.0, gt=0.0, allow_inf_nan=False,
                                     description="no adaptation on a costmap older than this")
    observe_period_s: float = Field(0.0, ge=0.0, allow_inf_nan=False,
                                    description="observer period; 0: every scan")
    apply_on_request: bool = Field(True, description="take a requested configuration as running at once; "
                                                     "False: only when the transport calls set_running")


@dataclass(frozen=True, slots=True)
class ReconfigurationRequest:
    """Parameters to set on one robot node, one step of switching to a configuration."""

    stamp_ns: int
    t: float
    config: str
    from_config: str
    node: str
    parameters: Mapping[str, ParameterValue]
    reason: str
    step: int  # 0-based position in this switch's steps
    steps: int
    details: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the request as JSON-ready plain data."""
        return {"stamp_ns": self.stamp_ns, "t": self.t, "config": self.config, "from": self.from_config,
                "node": self.node, "parameters": dict(self.parameters), "reason": self.reason, "step": self.step,
                "steps": self.steps, "details": _plain(self.details)}


@dataclass(frozen=True, slots=True)
class LiveOutput:
    """What one push, tick or flush produced: metric rows, requests to send, log lines."""

    rows: tuple[dict[str, Any], ...] = ()
    requests: tuple[ReconfigurationRequest, ...] = ()
    log: tuple[str, ...] = ()


class _History:
    """Converted messages of one input, ordered by stamp; equal stamps keep arrival order."""

    __slots__ = ("_stamps", "_values", "received")

    def __init__(self) -> None:
        self._stamps: list[int] = []
        self._values: list[Any] = []
        self.received = False

    def add(self, stamp_ns: int, value: Any) -> None:
        """Insert a message after every one stamped at or before it."""
        i = bisect.bisect_right(self._stamps, stamp_ns)
        self._stamps.insert(i, stamp_ns)
        self._values.insert(i, value)
        self.received = True

    def at(self, stamp_ns: int) -> tuple[int, Any] | None:
        """Return (stamp, value) of the newest message stamped at or before ``stamp_ns``."""
        i = bisect.bisect_right(self._stamps, stamp_ns)
        if i == 0:
            return None
        return self._stamps[i - 1], self._values[i - 1]

    def prune(self, stamp_ns: int) -> None:
        """Forget what no scan at or after ``stamp_ns`` can use."""
        i = bisect.bisect_right(self._stamps, stamp_ns) - 1
        if i > 0:
            del self._stamps[:i]
            del self._values[:i]


class LiveCore:
    """Observers and the MAPE-K loop over timestamped records, emitting reconfiguration requests."""

    def __init__(self, *, start_config: str, supervisor: Supervisor | None = None,
                 reconfiguration_map: ReconfigurationMap | None = None, reasoning_period_s: float | None = None,
                 observer_settings: ObserverSettings | None = None, settings: LiveSettings | None = None,
                 time_origin_ns: int | None = None) -> None:
        """Prepare the observer suite and the adaptation loop.

        Args:
            start_config: the configuration the robot runs at the start.
            supervisor: the MAPE-K loop (``adapt.systems.make_supervisor``); None observes only.
            reconfiguration_map: turns a switch into node parameters; required with a supervisor.
            reasoning_period_s: the supervisor's reasoning period, which marks decision slots in the rows
                (default: ``supervisor.settings.reasoning_period_s`` when it has one).
            observer_settings: the observers' settings (robot, a_max, v_max...).
            settings: staleness limits and rates.
            time_origin_ns: the stamp of ``t = 0`` (default: the first stamp received).

        Raises:
            LiveError: a supervisor without a map, or a start configuration the map does not cover.
        """
        self.settings = settings or LiveSettings()
        self.suite = ObserverSuite(observer_settings)
        self.supervisor = supervisor
        self.reconfiguration_map = reconfiguration_map
        if supervisor is not None:
            if reconfiguration_map is None:
                raise LiveError("a live core with a supervisor needs a reconfiguration map")
            reconfiguration_map.resolve(start_config)
            if reasoning_period_s is None:
                reasoning_period_s = getattr(getattr(supervisor, "settings", None), "reasoning_period_s", None)
        self._slots = (PeriodicTimer(reasoning_period_s, first_delay_s=reasoning_period_s)
                       if supervisor is not None and reasoning_period_s else None)
        self._observe_timer = (PeriodicTimer(self.settings.observe_period_s)
                               if self.settings.observe_period_s > 0.0 else None)
        self.running = start_config
        self.columns = ("t", "x", "y", "yaw", "v", "w", *self.suite.columns, "stamp_ns", *DECISION_COLUMNS)
        self._origin_ns = time_origin_ns
        self._watermark_ns: int | None = None
        self._odom = _History()
        self._costmap = _History()
        self._plan = _History()
        self._pending: list[ScanInput] = []
        self._last_scan_ns: int | None = None  # the last observed scan
        self._received_scan_ns: int | None = None  # the newest scan received (observed or pending)
        self._scan_max_ns = round(self.settings.scan_max_age_s * NS)
        self._costmap_max_ns = round(self.settings.costmap_max_age_s * NS)
        self.requests_sent: list[ReconfigurationRequest] = []
        self._fallback_logged = False

    # --- inputs -------------------------------------------------------------------------------------

    def push(self, record: InputRecord) -> LiveOutput:
        """Take one record; observe the scans its stamp completes and run the loop on them.

        Raises:
            LiveError: a record of an unknown type or with a malformed field (the message names it).
        """
        out = _Collector()
        late = isinstance(record, ScanInput) and self._last_scan_ns is not None \
            and record.stamp_ns < self._last_scan_ns
        if isinstance(record, ScanInput) and not late:
            # a scan that has arrived counts as the latest scan before it is observed
            seen = self._received_scan_ns
            self._received_scan_ns = record.stamp_ns if seen is None else max(seen, record.stamp_ns)
        self._advance(record.stamp_ns, out)
        if isinstance(record, ScanInput):
            if late:
                assert self._last_scan_ns is not None
                out.log.append(f"t={self._t(record.stamp_ns):.3f} s: scan dropped: older than the last observed "
                               f"scan ({(self._last_scan_ns - record.stamp_ns) / NS:.3f} s)")
            else:
                self._pending.append(record)
        elif isinstance(record, OdometryInput):
            self._odom.add(record.stamp_ns, record.to_state())
        elif isinstance(record, CostmapInput):
            # one message, one publication: the suite computes its densities once and holds them
            grid = record.to_costmap()
            self._costmap.add(record.stamp_ns, PublishedCostmap(grid.costs, grid.resolution, grid.origin_x,
                                                                grid.origin_y, record.stamp_ns / NS))
        elif isinstance(record, PlanInput):
            self._plan.add(record.stamp_ns, record.to_plan())
        else:
            raise LiveError(f"unknown input record type {type(record).__name__}")
        return out.freeze()

    def push_all(self, records: Iterable[InputRecord]) -> LiveOutput:
        """Push several records and flush; return everything they produced."""
        out = _Collector()
        for record in records:
            out.extend(self.push(record))
        out.extend(self.flush())
        return out.freeze()

    def tick(self, stamp_ns: int) -> LiveOutput:
        """Advance the clock without a message (a transport's timer): pending scans, skipped decisions."""
        out = _Collector()
        self._advance(stamp_ns, out)
        return out.freeze()

    def flush(self) -> LiveOutput:
        """Observe every pending scan now (the end of a replay)."""
        out = _Collector()
        self._observe_pending(None, out)
        return out.freeze()

    def set_running(self, config: str) -> None:
        """Record the configuration the robot actually runs (after a set was applied or refused)."""
        if self.reconfiguration_map is not None:
            self.reconfiguration_map.resolve(config)
        self.running = config

    # --- internals ----------------------------------------------------------------------------------

    def _t(self, stamp_ns: int) -> float:
        """Return seconds since the time origin."""
        return (stamp_ns - (self._origin_ns if self._origin_ns is not None else stamp_ns)) * 1e-9

    def _advance(self, stamp_ns: int, out: _Collector) -> None:
        """Move the watermark to ``stamp_ns`` if it is newer; observe the scans it completes."""
        stamp_ns = int(stamp_ns)
        if self._origin_ns is None:
            self._origin_ns = stamp_ns
        if self._watermark_ns is not None and stamp_ns <= self._watermark_ns:
            return
        self._watermark_ns = stamp_ns
        self._observe_pending(stamp_ns, out)
        latest = self._received_scan_ns
        if self._slots is not None and self._last_scan_ns is not None and latest is not None \
                and stamp_ns - latest > self._scan_max_ns:
            # no scan since (now - scan_max_age): a reasoning slot up to then that no scan served is skipped
            t = self._t(stamp_ns)
            if self._slots.due(self._t(stamp_ns - self._scan_max_ns)):
                reason = f"scan {_seconds(stamp_ns - latest)} s old (> {self.settings.scan_max_age_s:g} s)"
                out.rows.append(self._skip_row(stamp_ns, reason))
                out.log.append(f"t={t:.3f} s: decision skipped: {reason}")

    def _observe_pending(self, before_ns: int | None, out: _Collector) -> None:
        """Observe the pending scans stamped before ``before_ns`` (all when None), oldest first."""
        if not self._pending:
            return
        self._pending.sort(key=lambda s: s.stamp_ns)
        ready = [s for s in self._pending if before_ns is None or s.stamp_ns < before_ns]
        self._pending = [s for s in self._pending if before_ns is not None and s.stamp_ns >= before_ns]
        for scan in ready:
            self._observe(scan, out)

    def _observe(self, record: ScanInput, out: _Collector) -> None:
        """Compute one row and, on fresh data, run the adaptation loop."""
        stamp = record.stamp_ns
        if self._last_scan_ns is not None and stamp < self._last_scan_ns:
            return
        odom, grid, plan = self._odom.at(stamp), self._costmap.at(stamp), self._plan.at(stamp)
        if odom is None or grid is None or plan is None:
            return  # as observe-bag: no row before every input has arrived
        t = self._t(stamp)
        if self._observe_timer is not None and not self._observe_timer.due(t):
            return
        self._last_scan_ns = stamp
        state, costmap = odom[1], grid[1]
        try:
            metrics = self.suite.observe(t, state, record.to_scan(), plan[1], costmap)
        except ObserverError as err:
            raise LiveError(f"scan at {stamp} ns (t={t:.3f} s): {err}") from err
        for history in (self._odom, self._costmap, self._plan):
            history.prune(stamp)
        watermark = self._watermark_ns if self._watermark_ns is not None else stamp
        scan_age = (watermark - stamp) / NS
        costmap_age = (watermark - grid[0]) / NS
        p = state.pose
        row: dict[str, Any] = {"t": t, "x": p.x, "y": p.y, "yaw": p.yaw, "v": state.v, "w": state.w, **metrics,
                               "stamp_ns": stamp, "config": self.running, "scan_age_s": scan_age,
                               "costmap_age_s": costmap_age, "decision": "", "skip_reason": ""}
        out.rows.append(row)
        if self.supervisor is None:
            return
        slot = self._slots is not None and self._slots.due(t)
        stale = self._staleness(watermark - stamp, watermark - grid[0])
        if stale:
            if slot:
                row["decision"], row["skip_reason"] = SKIPPED, stale
                out.log.append(f"t={t:.3f} s: decision skipped: {stale}")
            return
        request = self.supervisor.on_cycle(t, metrics, self.running)
        fallback = getattr(self.supervisor, "fallback_reason", None)
        if fallback is not None and not self._fallback_logged:
            # the metacontroller warns once; the transport's log must say it too
            self._fallback_logged = True
            out.log.append(f"t={t:.3f} s: metacontroller: {fallback}; running on static estimates")
        if request is None or request.to_config == self.running:
            if slot:
                row["decision"] = KEEP
            return
        row["decision"] = SWITCH
        self._emit(stamp, t, request.to_config, request.reason, dict(request.details), out)

    def _staleness(self, scan_age_ns: int, costmap_age_ns: int) -> str:
        """Return why the data are too old to adapt on, or '' when they are fresh."""
        if scan_age_ns > self._scan_max_ns:
            return f"scan {_seconds(scan_age_ns)} s old (> {self.settings.scan_max_age_s:g} s)"
        if costmap_age_ns > self._costmap_max_ns:
            return f"costmap {_seconds(costmap_age_ns)} s old (> {self.settings.costmap_max_age_s:g} s)"
        return ""

    def _emit(self, stamp: int, t: float, to_config: str, reason: str, details: dict[str, Any],
              out: _Collector) -> None:
        """Turn a switch into the map's requests, in order, and take the new configuration as running."""
        assert self.reconfiguration_map is not None
        steps = self.reconfiguration_map.steps(to_config, self.running)
        for i, step in enumerate(steps):
            request = ReconfigurationRequest(stamp, t, to_config, self.running, step.node, step.parameters, reason,
                                             i, len(steps), details)
            out.requests.append(request)
            self.requests_sent.append(request)
        out.log.append(f"t={t:.3f} s: switch {self.running} -> {to_config} ({reason}): "
                       + ", ".join(f"{s.node} ({len(s.parameters)} parameters)" for s in steps))
        if self.settings.apply_on_request:
            self.running = to_config

    def _skip_row(self, stamp_ns: int, reason: str) -> dict[str, Any]:
        """Return a row for a decision skipped while no scan arrived (observer columns NaN)."""
        odom = self._odom.at(stamp_ns)
        grid = self._costmap.at(stamp_ns)
        p, v, w = (odom[1].pose, odom[1].v, odom[1].w) if odom is not None else (None, math.nan, math.nan)
        row: dict[str, Any] = {"t": self._t(stamp_ns), "x": p.x if p else math.nan, "y": p.y if p else math.nan,
                               "yaw": p.yaw if p else math.nan, "v": v, "w": w}
        row.update({c: math.nan for c in self.suite.columns})
        assert self._received_scan_ns is not None
        row.update({"stamp_ns": stamp_ns, "config": self.running,
                    "scan_age_s": (stamp_ns - self._received_scan_ns) / NS,
                    "costmap_age_s": (stamp_ns - grid[0]) / NS if grid is not None else math.nan,
                    "decision": SKIPPED, "skip_reason": reason})
        return row


class _Collector:
    """Mutable accumulator of one call's output."""

    __slots__ = ("log", "requests", "rows")

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.requests: list[ReconfigurationRequest] = []
        self.log: list[str] = []

    def extend(self, other: LiveOutput) -> None:
        """Append another output."""
        self.rows.extend(other.rows)
        self.requests.extend(other.requests)
        self.log.extend(other.log)

    def freeze(self) -> LiveOutput:
        """Return the immutable output."""
        return LiveOutput(tuple(self.rows), tuple(self.requests), tuple(self.log))


def _seconds(ns: int) -> str:
    """Return nanoseconds as seconds with every digit that matters (0.5, 0.500000001)."""
    return f"{ns / NS:.9f}".rstrip("0").rstrip(".")


def _plain(value: Any) -> Any:
    """Return JSON-ready plain data (mappings and sequences copied, numbers as floats)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, bool | int | str) or value is None:
        return value
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)
