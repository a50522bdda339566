"""The live node's middleware-free half, for either ROS: its log, the core's outputs published, its parameter sets.

A transport's node subclasses ``LiveNodeBase``: it subscribes (counting each message in ``received``),
sets ``pub_metrics`` and ``pub_adaptation``, and hands the ``Reconfigurer`` its way of sending one set.
Every row is published as a DiagnosticArray and every set's outcome as a JSON String, with the
transport's ``convert`` module (``ctxnav.live.messages`` functions).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ctxnav.adapt.knowledge import KnowledgeBase
from ctxnav.live.core import LiveCore, LiveOutput, ReconfigurationRequest
from ctxnav.live.reconfigure import InFlight, Reconfigurer
from ctxnav.live.settings import NodeSettings
from ctxnav.live.simrobot import Publisher


def warm_up(core: LiveCore) -> None:
    """Run the core's observers once on made-up records, so numba's compiled code is loaded before messages queue.

    A separate suite with the core's settings: the core's own observers (whose performance window keeps
    history) never see these records. The costmaps are publications, as the core makes of every message:
    numba compiles read-only arrays separately, so a writable one would warm up the wrong code.
    """
    import numpy as np

    from ctxnav.live.records import OCCUPANCY_GRID, CostmapInput, OdometryInput, PlanInput, ScanInput
    from ctxnav.nav.costmap_publisher import PublishedCostmap
    from ctxnav.observe.suite import ObserverSuite

    ranges = np.full(360, 2.0, dtype=np.float32)
    scan = ScanInput(0, ranges, -np.pi, 2 * np.pi / 360, 0.1, 10.0).to_scan()
    for cells, resolution in ((500, 0.01), (100, 0.05)):
        grid = CostmapInput(0, np.zeros(cells * cells, np.int8), cells, cells, resolution, -2.5, -2.5,
                            encoding=OCCUPANCY_GRID).to_costmap()
        published = PublishedCostmap(grid.costs, grid.resolution, grid.origin_x, grid.origin_y, 0.0)
        plan = PlanInput(0, np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])).to_plan()
        ObserverSuite(core.suite.settings).observe(0.0, OdometryInput(0, 0.0, 0.0, 0.0).to_state(), scan, plan,
                                                   published)


class LiveNodeBase:
    """A ROS node around a ``LiveCore``: records in, parameter sets and metrics out."""

    pub_metrics: Publisher
    pub_adaptation: Publisher

    def __init__(self, core: LiveCore, settings: NodeSettings, convert: Any, *, knowledge: KnowledgeBase | None,
                 log: Callable[[str], None], start: Callable[[ReconfigurationRequest], Any], same_kind: bool,
                 on_sent: Callable[[InFlight], None] | None = None,
                 cancel: Callable[[Any], None] | None = None) -> None:
        """Hold the core and the settings; ``start`` and the rest go to the node's ``Reconfigurer``."""
        self.core, self.settings, self.knowledge, self._print, self.convert = core, settings, knowledge, log, convert
        self.received: dict[str, int] = {"scan": 0, "odom": 0, "costmap": 0, "plan": 0}
        self.rows: list[dict[str, Any]] = []  # every row published, for --out
        self.log_lines: list[str] = []
        self.dropped = 0  # malformed messages
        self.sets = Reconfigurer(core, knowledge, start=start, on_sent=on_sent, cancel=cancel, same_kind=same_kind,
                                 publish=lambda o: self.pub_adaptation.publish(self.convert.json_msg(o)), log=self.log)
        self.outcomes = self.sets.outcomes

    def log(self, line: str) -> None:
        """Print a line and keep it for the log file."""
        self.log_lines.append(line)
        self._print(line)

    def _drop(self, key: str, err: Exception) -> None:
        """Count and say a malformed message (the node goes on)."""
        self.dropped += 1
        self.log(f"{getattr(self.settings, key + '_topic')}: message dropped: {err}")

    def _handle(self, out: LiveOutput) -> None:
        """Log the core's lines, publish its rows, send its requests."""
        for line in out.log:
            self.log(line)
        for row in out.rows:
            self.rows.append(row)
            self.pub_metrics.publish(self.convert.diagnostics_msg(row, int(row["stamp_ns"])))
        self.sets.send(out.requests)

    def send(self, requests: tuple[ReconfigurationRequest, ...] | list[ReconfigurationRequest]) -> None:
        """Queue the core's requests for the robot, in order; send the first if none is in flight."""
        self.sets.send(requests)

    @property
    def refused(self) -> set[str]:
        """The configurations the robot refused in this run."""
        return self.sets.refused

    @property
    def confirmed(self) -> str:
        """The last configuration the robot applied (or started with)."""
        return self.sets.confirmed


def silent_topic_line(settings: NodeSettings, key: str, reason: str, where: str, tool: str) -> str:
    """Return the error line of an input topic that delivered nothing within the wait."""
    return (f"{settings.topic_options[key]} {getattr(settings, f'{key}_topic')}: {reason} within "
            f"{settings.wait_s:g} s {where} (is the robot running? see {tool})")
