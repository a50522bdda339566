"""Errors of the world subsystem (maps and scenarios)."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class WorldError(CtxnavError):
    """Base error of the world subsystem; the message names the file and field."""


class MapError(WorldError):
    """A ROS map file (YAML or image) is missing, malformed or inconsistent."""


class ScenarioError(WorldError):
    """A scenario file is missing, malformed, or describes an impossible mission."""


class RobotError(WorldError):
    """A robot description file is missing, malformed or physically impossible."""
