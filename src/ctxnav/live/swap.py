"""The simulated robot's reconfigurable parameters and the swap a set asks for, for either ROS (no ROS here).

A set is accepted when a planner's parameters after it are exactly those of a ctxnav configuration of its
kind (the simulator runs ctxnav's configurations only; configurations the map cannot tell apart resolve to
the running one when it matches, else to the first in the configurations file). An accepted set that makes
another configuration run is swapped in before the next control cycle (``take_switch``: a hot swap, as
``ctxnav run --system`` does); anything else is refused with the reason and changes nothing.

``ControllerParameters`` is Nav2's controller_server (one node, one planner kind); ``MoveBaseParameters``
is move_base with its local planners' dynamic_reconfigure servers, where ``base_local_planner`` selects
the kind.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ctxnav.live.reconfig_map import ParameterValue, ReconfigurationMap
from ctxnav.nav.mission import SwitchRequest

_REL_TOL = 1e-9  # parameter values are compared as the map computes them, up to float rounding


@dataclass(frozen=True, slots=True)
class Applied:
    """One swap the robot made: when the set was accepted and when the planner was swapped (wall, s)."""

    config: str
    accepted_wall_s: float
    applied_wall_s: float
    t: float


def match_configuration(reconfig: ReconfigurationMap, kind: str, values: Mapping[str, ParameterValue],
                        running: str) -> str | None:
    """Return the configuration of planner ``kind`` whose parameters are ``values`` (running first), or None."""
    matches = []
    for name in reconfig.configs:
        resolved = reconfig.resolve(name)
        if resolved.planner != kind:
            continue
        wanted = resolved.parameters.parameters
        if wanted.keys() == values.keys() and all(_same(wanted[k], values[k]) for k in wanted):
            matches.append(name)
    if not matches:
        return None
    return running if running in matches else matches[0]


def _same(a: ParameterValue, b: ParameterValue) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=_REL_TOL, abs_tol=1e-12)


class _Swaps:
    """The configuration running, the one an accepted set asks for, and the swaps and refusals so far."""

    def __init__(self, start_config: str, clock: Callable[[], float]) -> None:
        """Start running ``start_config``."""
        self.running = start_config
        self.pending: tuple[str, float] | None = None  # (configuration, accepted at wall s)
        self.applied: list[Applied] = []
        self.refused: list[str] = []
        self._clock = clock

    def _refuse(self, reason: str) -> tuple[bool, str]:
        self.refused.append(reason)
        return False, reason

    def _current(self) -> str:
        """Return the configuration that runs once the pending swap is made."""
        return self.pending[0] if self.pending else self.running

    def _take(self, t: float, reason: str) -> SwitchRequest | None:
        """Return the pending swap (None when there is none, or it is to what runs) and make it."""
        if self.pending is None:
            return None
        config, accepted = self.pending
        self.pending = None
        if config == self.running:
            return None
        self.applied.append(Applied(config, accepted, self._clock(), t))
        previous, self.running = self.running, config
        return SwitchRequest(config, reason, {"from_parameters": True, "previous": previous})


class ControllerParameters(_Swaps):
    """The controller_server's planner parameters and the swap they ask for."""

    def __init__(self, reconfig: ReconfigurationMap, start_config: str,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        """Hold the start configuration's parameters (the map must cover it)."""
        super().__init__(start_config, clock)
        resolved = reconfig.resolve(start_config)
        self.reconfig = reconfig
        self.kind = resolved.planner
        self.node = resolved.parameters.node
        self.values: dict[str, ParameterValue] = dict(resolved.parameters.parameters)

    def propose(self, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        """Accept or refuse a set of parameters; on acceptance, queue the configuration they make."""
        unknown = [k for k in changes if k not in self.values]
        if unknown:
            return self._refuse(f"not a parameter of the {self.kind} controller: {', '.join(sorted(unknown))}")
        proposed = {**self.values, **changes}
        config = match_configuration(self.reconfig, self.kind, proposed, self._current())
        if config is None:
            return self._refuse(f"these parameters match no ctxnav {self.kind} configuration (ctxnav ros2 sim runs "
                                "only those)")
        self.values = proposed
        if config != self.running or self.pending is not None:
            self.pending = (config, self._clock())
        return True, config

    def take_switch(self, t: float) -> SwitchRequest | None:
        """Return the swap to make before this control cycle, if a set asked for one."""
        return self._take(t, f"{self.node} parameters set")


class MoveBaseParameters(_Swaps):
    """The local planners' and move_base's reconfigurable parameters and the swap they ask for.

    The servers run in rospy's threads and the mission in its own: ``lock`` guards every change.
    """

    def __init__(self, reconfig: ReconfigurationMap, start_config: str,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        """Hold every planner kind's parameters (the running kind's valued as ``start_config``)."""
        super().__init__(start_config, clock)
        start = reconfig.resolve(start_config)
        self.reconfig = reconfig
        self.kind = start.planner
        self.planner_nodes: dict[str, str] = {}  # node -> planner kind
        self.values: dict[str, dict[str, ParameterValue]] = {}  # kind -> its server's parameters
        self.selections: dict[str, dict[str, dict[str, ParameterValue]]] = {}  # select node -> kind -> values
        for name in reconfig.configs:
            r = reconfig.resolve(name)
            if r.planner not in self.values:  # a kind not running starts as its first configuration
                self.values[r.planner] = dict(r.parameters.parameters)
                self.planner_nodes[r.parameters.node] = r.planner
            if r.select is not None:
                self.selections.setdefault(r.select.node, {})[r.planner] = dict(r.select.parameters)
        self.values[self.kind] = dict(start.parameters.parameters)
        self.selected: dict[str, dict[str, ParameterValue]] = {
            node: dict(kinds[self.kind]) for node, kinds in self.selections.items() if self.kind in kinds}
        self.lock = threading.Lock()

    def nodes(self) -> dict[str, dict[str, ParameterValue]]:
        """Return every server's node and its current parameters."""
        out = {node: dict(self.values[kind]) for node, kind in self.planner_nodes.items()}
        out.update({node: dict(values) for node, values in self.selected.items()})
        return out

    def propose(self, node: str, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        """Accept or refuse a set on ``node``; on acceptance, queue the configuration it makes run."""
        with self.lock:
            if node in self.planner_nodes:
                return self._propose_planner(self.planner_nodes[node], changes)
            if node in self.selected:
                return self._propose_selection(node, changes)
            return self._refuse(f"{node}: not a reconfigurable node of this robot")

    def _propose_planner(self, kind: str, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        values = self.values[kind]
        unknown = sorted(k for k in changes if k not in values)
        if unknown:
            return self._refuse(f"not a parameter of the {kind} planner: {', '.join(unknown)}")
        proposed = {**values, **changes}
        config = match_configuration(self.reconfig, kind, proposed, self._current())
        if config is None:
            return self._refuse(f"these parameters match no ctxnav {kind} configuration "
                                "(ctxnav ros1 sim runs only those)")
        self.values[kind] = proposed
        if kind == self._running_kind() and (config != self.running or self.pending is not None):
            self.pending = (config, self._clock())
        return True, config

    def _propose_selection(self, node: str, changes: Mapping[str, ParameterValue]) -> tuple[bool, str]:
        proposed = {**self.selected[node], **changes}
        kinds = [k for k, v in self.selections[node].items() if v == proposed]
        if not kinds:
            return self._refuse(f"{node}: {proposed} selects no planner this robot has")
        kind = kinds[0]
        self.selected[node] = proposed
        if kind != self._running_kind():
            config = match_configuration(self.reconfig, kind, self.values[kind], self._current())
            if config is None:  # cannot happen: a planner's values are always a configuration's
                return self._refuse(f"the {kind} planner's parameters match no configuration")
            self.pending = (config, self._clock())
            return True, config
        return True, self._current()

    def _running_kind(self) -> str:
        return self.reconfig.resolve(self._current()).planner

    def take_switch(self, t: float) -> SwitchRequest | None:
        """Return the swap to make before this control cycle, if a set asked for one."""
        with self.lock:
            return self._take(t, "dynamic_reconfigure set")
