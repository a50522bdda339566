"""Make a ROS 1 installation's Python importable in this process, after everything pip installed.

Debian 12 packages rospy and the ROS 1 messages for its own Python 3.11 under
``/usr/lib/python3/dist-packages``. ``activate`` appends that directory (or those of
``CTXNAV_ROS1_PYTHONPATH``, ``os.pathsep``-separated; empty: none) at the *end* of ``sys.path``, so the
virtual environment's numpy, numba and yaml are still the ones imported; it adds no ``.pth`` processing.

The ROS 2 wheels of the ``ros2`` extra install packages with the same names as ROS 1's message packages
(``std_msgs``, ``sensor_msgs``, ``rosgraph_msgs``...), which would come first on ``sys.path``; so a
finder makes every ROS 1 message package (a directory with a ``msg`` or ``srv`` subpackage) of those
directories win over them. A process cannot hold both: ``activate`` refuses when ROS 2 message
modules are already imported. Nothing else in ctxnav calls ``activate``, so no other part sees these
directories.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Sequence
from types import ModuleType

ENV_VAR = "CTXNAV_ROS1_PYTHONPATH"
DEBIAN_DIR = "/usr/lib/python3/dist-packages"
REQUIRED = ("rospy", "rosgraph", "genpy", "dynamic_reconfigure", "std_msgs", "sensor_msgs", "nav_msgs",
            "geometry_msgs", "diagnostic_msgs")


def ros1_dirs() -> list[str]:
    """Return the directories holding ROS 1's Python (``CTXNAV_ROS1_PYTHONPATH``, else Debian's)."""
    value = os.environ.get(ENV_VAR)
    if value is None:
        return [DEBIAN_DIR] if os.path.isdir(os.path.join(DEBIAN_DIR, "rospy")) else []
    return [d for d in value.split(os.pathsep) if d]


def _is_message_package(directory: str, name: str) -> bool:
    """Return whether ``directory/name`` is a ROS 1 (genpy) message or service package."""
    base = os.path.join(directory, name)
    return any(os.path.isfile(os.path.join(base, sub, "__init__.py")) for sub in ("msg", "srv"))


class _Ros1MessageFinder(importlib.abc.MetaPathFinder):
    """Find top-level ROS 1 message packages in the ROS 1 directories before anywhere else."""

    def __init__(self, dirs: Sequence[str]) -> None:
        self.dirs = list(dirs)

    def find_spec(self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if "." in fullname:
            return None
        for directory in self.dirs:
            if _is_message_package(directory, fullname):
                return importlib.machinery.PathFinder.find_spec(fullname, [directory])
        return None


def _foreign_messages(dirs: Sequence[str]) -> list[str]:
    """Return imported top-level modules that ROS 1 message packages of ``dirs`` would have to replace."""
    out = []
    for name, module in list(sys.modules.items()):
        if "." in name or module is None:
            continue
        origin = getattr(module, "__file__", None) or ""
        if any(_is_message_package(d, name) for d in dirs) and not any(origin.startswith(d) for d in dirs):
            out.append(name)
    return sorted(out)


def activate() -> None:
    """Make ROS 1's Python importable (idempotent).

    Raises:
        ImportError: ROS 2 message packages of the same names are already imported in this process.
    """
    if any(isinstance(f, _Ros1MessageFinder) for f in sys.meta_path):
        return
    dirs = [d for d in ros1_dirs() if os.path.isdir(d)]
    if not dirs:
        return
    clash = _foreign_messages(dirs)
    if clash:
        raise ImportError(f"ROS 1 messages cannot load: {', '.join(clash)} already imported from elsewhere "
                          "(ROS 2 and ROS 1 in one process)")
    for directory in dirs:
        if directory not in sys.path:
            sys.path.append(directory)
    sys.meta_path.insert(0, _Ros1MessageFinder(dirs))
    importlib.invalidate_caches()


def missing_packages() -> list[str]:
    """Return the required ROS 1 modules that cannot be found (after ``activate``), without importing them."""
    try:
        activate()
    except ImportError as err:
        return [str(err)]
    return [name for name in REQUIRED if importlib.util.find_spec(name) is None]


def probe() -> list[str]:
    """Return the required ROS 1 modules that ``activate`` would not make importable, changing nothing."""
    search = [*sys.path, *(d for d in ros1_dirs() if os.path.isdir(d))]
    return [name for name in REQUIRED if importlib.machinery.PathFinder.find_spec(name, search) is None]
