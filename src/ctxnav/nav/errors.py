"""Errors of the navigation subsystem (costmaps, planners, their configuration)."""

from __future__ import annotations

from ctxnav.errors import CtxnavError


class NavError(CtxnavError):
    """Base error of the navigation subsystem; the message names the field or the poses involved."""


class PlannerError(NavError):
    """A planner cannot produce a plan (no path, start or goal off the map or inside an obstacle)."""


class ConfigError(NavError):
    """A navigation component is configured with invalid or inconsistent values."""
