"""Gymnasium-style wrappers around the simulator: each rewrites what the robot senses, never the world.

A wrapper forwards every attribute it does not define to the simulator it wraps, so the mission loop
(``MissionRunner(..., sim_wrapper=...)``) drives a wrapped simulator exactly as the bare one.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import numpy as np

from ctxnav.sim.robot import Twist
from ctxnav.sim.simulator import Observation, Simulator

__all__ = ["SCAN_FAULT_MODES", "ObservationWrapper", "ScanFault"]

ScanFaultMode = Literal["inf", "range_max_zero", "nan"]
SCAN_FAULT_MODES: tuple[str, ...] = ("inf", "range_max_zero", "nan")


class ObservationWrapper:
    """Pass every observation of ``reset`` and ``step`` through :meth:`observation` (gymnasium's ObservationWrapper)."""

    def __init__(self, sim: Simulator | ObservationWrapper) -> None:
        self.sim = sim

    def __getattr__(self, name: str) -> Any:
        # only reached for attributes this wrapper lacks: config, scenario, state, t, obstacles, scan_at, ...
        return getattr(self.sim, name)

    @property
    def unwrapped(self) -> Simulator:
        """Return the innermost simulator."""
        sim = self.sim
        return sim.unwrapped if isinstance(sim, ObservationWrapper) else sim

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Reset the wrapped simulator and return the rewritten first observation."""
        obs, info = self.sim.reset(seed=seed, options=options)
        return self.observation(obs), info

    def step(self, cmd: Twist) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Step the wrapped simulator and return its result with the rewritten observation."""
        obs, reward, terminated, truncated, info = self.sim.step(cmd)
        return self.observation(obs), reward, terminated, truncated, info

    def observation(self, obs: Observation) -> Observation:
        """Return the observation the robot gets (identity here; subclasses rewrite it)."""
        return obs


class ScanFault(ObservationWrapper):
    """From ``after_s`` on, every scan carries no return: a lidar that went blind, not an empty world.

    Modes: ``"inf"`` all ranges +inf (REP 117 "no return"), ``"nan"`` all ranges NaN, ``"range_max_zero"``
    the ranges unchanged but ``range_max`` 0 (a driver reporting a broken range interval). Odometry,
    contacts and the world are untouched.
    """

    def __init__(self, sim: Simulator | ObservationWrapper, *, after_s: float = 0.0,
                 mode: ScanFaultMode = "inf") -> None:
        if mode not in SCAN_FAULT_MODES:
            raise ValueError(f"mode must be one of {', '.join(SCAN_FAULT_MODES)}, got {mode!r}")
        if not after_s >= 0.0:
            raise ValueError(f"after_s must be >= 0 s, got {after_s!r}")
        super().__init__(sim)
        self.after_s = float(after_s)
        self.mode = mode

    def observation(self, obs: Observation) -> Observation:
        """Return ``obs`` with its scan rewritten once ``obs.t >= after_s``."""
        if obs.t < self.after_s - 1e-9:
            return obs
        scan = obs.scan
        if self.mode == "range_max_zero":
            faulty = dataclasses.replace(scan, range_max_m=0.0)
        else:
            value = np.inf if self.mode == "inf" else np.nan
            faulty = dataclasses.replace(scan, ranges=np.full_like(scan.ranges, value))
        return dataclasses.replace(obs, scan=faulty)
