"""ROS 2 transport of the live core: ``ctxnav ros2 node`` (observers + MAPE-K next to Nav2) and ``ctxnav ros2 sim``.

Needs the ``ros2`` extra (rclpy and the message packages as PyPI wheels). Importing this package does not
import rclpy: ``convert``, ``node`` and ``sim`` do, and ``require_rclpy`` says in one line what is missing.
"""

from __future__ import annotations

import importlib.util

from ctxnav.live.errors import LiveError


class Ros2Error(LiveError):
    """A ROS 2 transport error: rclpy missing, a topic or node not found in time, a bad option."""


def rclpy_available() -> bool:
    """Return whether rclpy can be imported (without importing it)."""
    return importlib.util.find_spec("rclpy") is not None


def require_rclpy() -> None:
    """Raise a one-line ``Ros2Error`` when rclpy is not installed."""
    if not rclpy_available():
        raise Ros2Error("ctxnav ros2: rclpy is not installed (pip install 'ctxnav[ros2]' -c constraints.txt)")
