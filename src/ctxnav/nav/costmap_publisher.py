"""The local costmap as published: costmap_2d's publisher at ``publish_frequency``, seen by its subscribers.

``Costmap2DROS``'s map update loop updates the costmap at ``update_frequency`` and, after an update, publishes
it when ``1 / publish_frequency`` has passed since the last publication (its first update publishes). A node
subscribed to the topic (the paper's obstacle-density observer) sees the costmap of the latest publication
until the next one. ``CostmapPublisher`` does the same for the mission loop: ``PublishedCostmap`` is a
read-only snapshot, so later in-place updates of the live costmap do not leak into what was published.

Deviations, both chosen to be the least surprising on a simulated clock: a publication is due when
``t - last >= period - 1e-9`` (costmap_2d compares ``last + period < now`` on a wall clock that jitters; on
exact 50 ms steps a strict comparison would publish a 0.1 s period every third update, 6.7 Hz, not 10 Hz);
and ``publish_frequency: 0``, which in costmap_2d means "never publish", publishes every update here (the
costmap the planner sees is then the one the observers see).
"""

from __future__ import annotations

import math

import numpy as np

from ctxnav.nav.costmap import Costmap2D

_PERIOD_TOL_S = 1e-9


class PublishedCostmap(Costmap2D):
    """A costmap as published on its topic: read-only costs and the publication stamp (seconds)."""

    def __init__(self, costs: np.ndarray, resolution: float, origin_x: float, origin_y: float,
                 stamp_s: float) -> None:
        """Wrap ``costs`` as published (not copied: the caller hands over an array nobody writes any more)."""
        costs = costs.view()  # a read-only view: the caller's own array keeps its flags
        costs.flags.writeable = False
        super().__init__(costs, resolution, origin_x, origin_y)
        self.stamp_s = float(stamp_s)

    @classmethod
    def snapshot(cls, costmap: Costmap2D, stamp_s: float) -> PublishedCostmap:
        """Return a published copy of ``costmap`` (its later updates do not change the copy)."""
        return cls(costmap.costs.copy(), costmap.resolution, costmap.origin_x, costmap.origin_y, stamp_s)


class CostmapPublisher:
    """Publish a costmap after an update once ``period_s`` has passed since the last publication (0: every update)."""

    def __init__(self, period_s: float) -> None:
        """Prepare a publisher with period ``period_s`` (seconds, >= 0; 0 publishes every update).

        Raises:
            ValueError: on a negative or non-finite period.
        """
        if not (math.isfinite(period_s) and period_s >= 0.0):
            raise ValueError(f"publish period must be a finite number >= 0 s, got {period_s!r}")
        self.period_s = float(period_s)
        self.latest: PublishedCostmap | None = None  # what a subscriber holds: the last publication
        self._last_s = -math.inf

    def restart(self) -> None:
        """Start a new publisher process (a relaunched move_base): its first update publishes.

        ``latest`` stays: a subscriber keeps the last message it received until a new one arrives.
        """
        self._last_s = -math.inf

    def updated(self, t: float, costmap: Costmap2D) -> bool:
        """Take the costmap of an update at time ``t``; publish a snapshot if due. Return whether it published."""
        if t - self._last_s < self.period_s - _PERIOD_TOL_S:
            return False
        self.latest = PublishedCostmap.snapshot(costmap, t)
        self._last_s = t
        return True
