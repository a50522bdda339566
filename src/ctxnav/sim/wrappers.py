"""Gymnasium-style wrappers around the simulator: each rewrites what the robot senses, never the world.

A wrapper forwards every attribute it does not define to the simulator it wraps, so the mission loop
(``MissionRunner(..., sim_wrapper=...)``) drives a wrapped simulator exactly as the bare one.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np

from ctxnav.sim.robot import Twist
from ctxnav.sim.simulator import Observation, Simulator
from ctxnav.world.footprint import point_polygon_distance, transform_polygon
from ctxnav.world.geometry import Pose

__all__ = ["BEAM_DROPOUT_MODES", "SCAN_FAULT_MODES", "BeamDropout", "CommandAudit", "LidarNoise", "ObservationWrapper",
           "OdometryJump", "ScanFault", "ScanLoss", "ScanResize", "SeenObstacleAudit"]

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


class _SeededWrapper(ObservationWrapper):
    """A wrapper that draws its faults from its own stream of the episode's seed (same seed, same faults)."""

    salt = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Reseed the fault stream, then reset the wrapped simulator."""
        self.rng = np.random.default_rng([self.salt, 0 if seed is None else seed])
        self.start_episode()
        return super().reset(seed=seed, options=options)

    def start_episode(self) -> None:
        """Forget the previous episode's state (subclasses)."""


def _check_after(after_s: float) -> float:
    if not (math.isfinite(after_s) and after_s >= 0.0):
        raise ValueError(f"after_s must be a finite number >= 0 s, got {after_s!r}")
    return float(after_s)


def _check_probability(p: float) -> float:
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"probability must be in [0, 1], got {p!r}")
    return float(p)


class LidarNoise(_SeededWrapper):
    """Add zero-mean Gaussian noise of ``sigma_m`` to every finite range (clipped at 0; no-returns stay)."""

    salt = 101

    def __init__(self, sim: Simulator | ObservationWrapper, *, sigma_m: float = 0.05) -> None:
        if not (math.isfinite(sigma_m) and sigma_m >= 0.0):
            raise ValueError(f"sigma_m must be a finite number >= 0 m, got {sigma_m!r}")
        super().__init__(sim)
        self.sigma_m = float(sigma_m)

    def observation(self, obs: Observation) -> Observation:
        """Return ``obs`` with noisy ranges."""
        ranges = obs.scan.ranges
        noisy = np.where(np.isfinite(ranges), np.maximum(0.0, ranges + self.rng.normal(0.0, self.sigma_m,
                                                                                        ranges.shape)), ranges)
        return dataclasses.replace(obs, scan=dataclasses.replace(obs.scan, ranges=noisy))


BeamDropoutMode = Literal["nan", "inf", "zero"]
BEAM_DROPOUT_MODES: tuple[str, ...] = ("nan", "inf", "zero")


class BeamDropout(_SeededWrapper):
    """Replace each beam, with probability ``p``, by NaN, +inf (no return) or 0 (a driver's invalid reading)."""

    salt = 102

    def __init__(self, sim: Simulator | ObservationWrapper, *, p: float = 0.2, mode: BeamDropoutMode = "nan") -> None:
        if mode not in BEAM_DROPOUT_MODES:
            raise ValueError(f"mode must be one of {', '.join(BEAM_DROPOUT_MODES)}, got {mode!r}")
        super().__init__(sim)
        self.p = _check_probability(p)
        self.mode = mode

    def observation(self, obs: Observation) -> Observation:
        """Return ``obs`` with dropped beams."""
        ranges = obs.scan.ranges.copy()
        value = {"nan": np.nan, "inf": np.inf, "zero": 0.0}[self.mode]
        ranges[self.rng.random(ranges.shape) < self.p] = value
        return dataclasses.replace(obs, scan=dataclasses.replace(obs.scan, ranges=ranges))


class ScanLoss(_SeededWrapper):
    """Lose whole scans with probability ``p``: the robot gets the last scan that arrived again.

    costmap_2d's obstacle layer with ``observation_persistence`` 0 keeps the latest observation of a
    source and marks with it on every update until a new one arrives; repeating that scan (with the pose
    it was taken from) is what the costmap sees when the driver stops publishing.
    """

    salt = 103

    def __init__(self, sim: Simulator | ObservationWrapper, *, p: float = 0.3) -> None:
        super().__init__(sim)
        self.p = _check_probability(p)
        self._last = None

    def start_episode(self) -> None:
        """Forget the previous episode's last scan."""
        self._last = None

    def observation(self, obs: Observation) -> Observation:
        """Return ``obs`` with its scan replaced by the last delivered one when this one is lost."""
        if self._last is not None and self.rng.random() < self.p:
            return dataclasses.replace(obs, scan=self._last)
        scan = obs.scan if obs.scan.origin is not None else dataclasses.replace(obs.scan, origin=obs.state.pose)
        self._last = scan
        return dataclasses.replace(obs, scan=scan)


class OdometryJump(ObservationWrapper):
    """From ``after_s`` on, odometry reports the pose shifted by ``(dx, dy)`` metres: the robot thinks it moved.

    The scan is taken where the robot really is, so its origin moves with the odometry; the world, the
    contacts and the simulator's own state are untouched.
    """

    def __init__(self, sim: Simulator | ObservationWrapper, *, after_s: float = 5.0, dx: float = 1.0,
                 dy: float = 0.0) -> None:
        if not (math.isfinite(dx) and math.isfinite(dy)):
            raise ValueError(f"the jump must be finite, got ({dx!r}, {dy!r})")
        super().__init__(sim)
        self.after_s = _check_after(after_s)
        self.dx, self.dy = float(dx), float(dy)

    def observation(self, obs: Observation) -> Observation:
        """Return ``obs`` with the pose (and the scan's origin) shifted once ``obs.t >= after_s``."""
        if obs.t < self.after_s - 1e-9:
            return obs
        pose = obs.state.pose
        shifted = Pose(pose.x + self.dx, pose.y + self.dy, pose.yaw)
        origin = obs.scan.origin
        scan = dataclasses.replace(obs.scan, origin=None if origin is None else
                                   Pose(origin.x + self.dx, origin.y + self.dy, origin.yaw))
        return dataclasses.replace(obs, state=dataclasses.replace(obs.state, pose=shifted), scan=scan)


class ScanResize(ObservationWrapper):
    """From ``after_s`` on, the scan has ``beams`` beams over the same field of view (a driver reconfigured)."""

    def __init__(self, sim: Simulator | ObservationWrapper, *, beams: int = 181, after_s: float = 0.0) -> None:
        if beams < 2:
            raise ValueError(f"beams must be at least 2, got {beams!r}")
        super().__init__(sim)
        self.beams = int(beams)
        self.after_s = _check_after(after_s)

    def observation(self, obs: Observation) -> Observation:
        """Return ``obs`` with its scan resampled to ``beams`` beams (nearest original beam)."""
        if obs.t < self.after_s - 1e-9:
            return obs
        scan = obs.scan
        n = scan.ranges.size
        fov = scan.angle_increment_rad * (n - 1)
        pick = np.rint(np.linspace(0, n - 1, self.beams)).astype(np.int64)
        resized = dataclasses.replace(scan, ranges=scan.ranges[pick].copy(),
                                      angle_increment_rad=fov / (self.beams - 1))
        return dataclasses.replace(obs, scan=resized)


class CommandAudit(ObservationWrapper):
    """Count the velocity commands that are not finite (the outermost wrapper of a fault run).

    A non-finite command is counted and replaced by zero velocity, as a base driver drops an invalid
    ``cmd_vel``; the simulator's state stays finite, so the run goes on and the count is the finding.
    """

    def __init__(self, sim: Simulator | ObservationWrapper) -> None:
        super().__init__(sim)
        self.commands = 0
        self.non_finite_commands = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Reset the counts and the wrapped simulator."""
        self.commands = self.non_finite_commands = 0
        return super().reset(seed=seed, options=options)

    def step(self, cmd: Twist) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Count ``cmd`` and step the wrapped simulator with it."""
        self.commands += 1
        if not (math.isfinite(cmd.v) and math.isfinite(cmd.w)):
            self.non_finite_commands += 1
            cmd = Twist(0.0, 0.0)
        return super().step(cmd)


class SeenObstacleAudit(ObservationWrapper):
    """Sort every contact into one with an obstacle the robot had seen and one with an obstacle it had not.

    "Seen" is what a costmap's obstacle layer would have marked: the world cells (``cell_m``) of every finite
    return the robot was delivered within ``obstacle_range_m`` (costmap_2d's ``obstacle_range``), placed from
    the scan's true origin (an odometry fault moves the reported pose, not where the beams ended). A contact
    event (the first step of a run of steps in contact) is *with a seen obstacle* when a seen cell lies within
    ``margin_m`` plus the step's sweep of the footprint at the pose the robot stopped at: the planner commanded
    motion into something its sensor had shown it. Put it outside the fault wrappers, inside ``CommandAudit``.
    """

    def __init__(self, sim: Simulator | ObservationWrapper, *, obstacle_range_m: float = 2.5, cell_m: float = 0.02,
                 margin_m: float = 0.05) -> None:
        if not (obstacle_range_m > 0 and cell_m > 0 and margin_m >= 0):
            raise ValueError("obstacle_range_m and cell_m must be > 0 and margin_m >= 0")
        super().__init__(sim)
        self.obstacle_range_m, self.cell_m, self.margin_m = float(obstacle_range_m), float(cell_m), float(margin_m)
        self.contacts_seen = 0
        self.contacts_unseen = 0
        self._seen: set[int] = set()
        self._in_contact = False
        self._cmd = Twist(0.0, 0.0)

    @property
    def seen_cells(self) -> int:
        """Return how many world cells hold a seen return."""
        return len(self._seen)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Forget what was seen and the counts, then reset the wrapped simulator."""
        self._seen.clear()
        self.contacts_seen = self.contacts_unseen = 0
        self._cmd = Twist(0.0, 0.0)
        obs, info = self.sim.reset(seed=seed, options=options)
        self._in_contact = obs.contact
        self._mark(obs)
        return obs, info

    def step(self, cmd: Twist) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Step, classify a new contact against what was seen before this step, then mark this step's scan."""
        self._cmd = cmd
        obs, reward, terminated, truncated, info = self.sim.step(cmd)
        if obs.contact and not self._in_contact:
            if self._touches_seen(obs):
                self.contacts_seen += 1
            else:
                self.contacts_unseen += 1
        self._in_contact = obs.contact
        self._mark(obs)
        return obs, reward, terminated, truncated, info

    @staticmethod
    def _cell_key(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        # one int64 per cell: world cells are never negative-indexed by more than 2**30
        return ((i.astype(np.int64) + (1 << 30)) << 32) | (j.astype(np.int64) + (1 << 30))

    def _key(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self._cell_key(np.floor(x / self.cell_m), np.floor(y / self.cell_m))

    def _mark(self, obs: Observation) -> None:
        scan = obs.scan
        truth = self.unwrapped.state.pose
        origin = scan.origin or obs.state.pose
        # a fault that shifted the reported pose shifted the scan origin with it: undo the shift
        ox, oy = origin.x - (obs.state.pose.x - truth.x), origin.y - (obs.state.pose.y - truth.y)
        r = np.asarray(scan.ranges, dtype=np.float64)
        ok = np.isfinite(r) & (r >= scan.range_min_m) & (r <= min(scan.range_max_m, self.obstacle_range_m))
        if not ok.any():
            return
        a = scan.angles()[ok] + origin.yaw
        self._seen.update(self._key(ox + r[ok] * np.cos(a), oy + r[ok] * np.sin(a)).tolist())

    def _touches_seen(self, obs: Observation) -> bool:
        sim = self.unwrapped
        pose = sim.state.pose
        poly = transform_polygon(sim.robot.polygon.vertices, pose.x, pose.y, pose.yaw)
        dt = sim.config.dt_s
        reach = (self.margin_m + abs(self._cmd.v) * dt
                 + sim.robot.polygon.circumscribed_radius_m * abs(self._cmd.w) * dt)
        lo = poly.min(axis=0) - reach
        hi = poly.max(axis=0) + reach
        xs = np.arange(math.floor(lo[0] / self.cell_m), math.floor(hi[0] / self.cell_m) + 1)
        ys = np.arange(math.floor(lo[1] / self.cell_m), math.floor(hi[1] / self.cell_m) + 1)
        ii, jj = np.meshgrid(xs, ys, indexing="ij")
        for i, j, key in zip(ii.ravel(), jj.ravel(), self._cell_key(ii, jj).ravel().tolist(), strict=True):
            if key in self._seen:
                cx, cy = (i + 0.5) * self.cell_m, (j + 0.5) * self.cell_m
                if point_polygon_distance(poly, cx, cy) <= reach + 0.5 * math.sqrt(2) * self.cell_m:
                    return True
        return False
