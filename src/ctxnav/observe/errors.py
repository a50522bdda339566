"""Errors of the observers and of the offline bag reader."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class ObserverError(CtxnavError):
    """An observer received input it cannot measure (bad scan geometry, bad costmap, bad settings)."""


class BagError(ObserverError):
    """A recorded ROS bag cannot be observed (unreadable, empty, missing topic, wrong message type)."""
