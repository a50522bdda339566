"""Put records that arrive out of stamp order back in order before the live core sees them.

A ROS transport delivers each topic on its own connection (ROS 1: one TCP connection per topic and
publisher; ROS 2: one DDS reader per topic), so a cycle's odometry or costmap can arrive after the next
cycle's scan; the core would then observe a scan without the inputs stamped with it, which a bag of the
same messages (read in stamp order) has. The buffer holds each record for ``window_s`` of wall time and
releases records in stamp order (equal stamps in arrival order): a record arriving later but stamped at
or before one being released is released with it, in its place. Decisions come ``window_s`` later;
``window_s`` 0 passes records through as they arrive.
"""

from __future__ import annotations

from typing import Any


class ReorderBuffer:
    """Records with their wall arrival times, released in stamp order after ``window_s``."""

    def __init__(self, window_s: float) -> None:
        """Start empty."""
        if not window_s >= 0.0:
            raise ValueError(f"window_s must be >= 0, got {window_s}")
        self.window_s = float(window_s)
        self._items: list[tuple[float, int, int, Any]] = []  # (arrival s, stamp ns, arrival index, item)
        self._count = 0

    def add(self, arrival_s: float, stamp_ns: int, item: Any) -> None:
        """Hold one item stamped ``stamp_ns`` that arrived at wall time ``arrival_s``."""
        self._items.append((arrival_s, int(stamp_ns), self._count, item))
        self._count += 1

    def release(self, now_s: float) -> list[Any]:
        """Return the items due at ``now_s`` in stamp order: those held ``window_s``, and any stamped before them."""
        ready = [it for it in self._items if it[0] <= now_s - self.window_s]
        if not ready:
            return []
        newest = max(it[1] for it in ready)
        out = sorted((it for it in self._items if it[1] <= newest), key=lambda it: (it[1], it[2]))
        self._items = [it for it in self._items if it[1] > newest]
        return [it[3] for it in out]

    def drain(self) -> list[Any]:
        """Return every held item in stamp order (the end of a run)."""
        out = sorted(self._items, key=lambda it: (it[1], it[2]))
        self._items = []
        return [it[3] for it in out]

    def __len__(self) -> int:
        return len(self._items)
