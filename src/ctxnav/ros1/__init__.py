"""ROS 1 transport of the live core: ``ctxnav ros1 node`` (observers + MAPE-K beside move_base), ``ctxnav ros1 sim``.

Needs rospy, the message packages and dynamic_reconfigure: Debian 12's packages (``apt-get
install python3-rospy python3-dynamic-reconfigure ...``, docs/live.md) or a ROS 1 distribution. Importing
this package imports no ROS and changes no import path: ``ctxnav.ros1.env.activate`` (called by
``convert``, ``node`` and ``sim`` when they are imported) makes Debian's ROS 1 Python visible to this
process, and ``require_rospy`` says in one line what is missing.
"""

from __future__ import annotations

from ctxnav.live.errors import LiveError


class Ros1Error(LiveError):
    """A ROS 1 transport error: rospy missing, no master, a topic or server not found in time, a bad option."""


def require_rospy() -> None:
    """Raise a one-line ``Ros1Error`` when rospy and dynamic_reconfigure cannot be imported."""
    from ctxnav.ros1.env import missing_packages

    missing = missing_packages()
    if missing:
        raise Ros1Error(f"ctxnav ros1: {', '.join(missing)} not importable (apt-get install --no-install-recommends "
                        "python3-rosmaster python3-rospy python3-dynamic-reconfigure python3-sensor-msgs "
                        "python3-nav-msgs python3-geometry-msgs python3-diagnostic-msgs python3-tf2-msgs, or source "
                        "a ROS 1 distribution; see docs/live.md)")
