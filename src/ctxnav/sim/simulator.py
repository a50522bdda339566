"""The 2D simulator: a gymnasium-like reset/step loop of a diff-drive robot with a lidar."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ctxnav.sim.collision import collides, footprint_contact
from ctxnav.sim.lidar import Lidar, LidarSpec, Scan, StaticRayGrid, pack_obstacles
from ctxnav.sim.robot import RobotState, Twist, integrate_unicycle, step_diff_drive
from ctxnav.world.geometry import Pose, wrap_angle
from ctxnav.world.robot import RobotDescription, default_robot
from ctxnav.world.scenario import Obstacle, Scenario

DT_S = 0.05
# default spacing of the poses checked along one step's motion: a few cm, so that the robot stops within
# that distance of what it touches (halved further for finer maps and thinner obstacles)
SWEEP_STEP_M = 0.025


@dataclass(frozen=True, slots=True, eq=False)
class Observation:
    """What the robot senses after a step: time, odometry (ground truth), scan, contact flag.

    ``contact``: this step's motion was blocked by an obstacle, or the footprint touches one.
    """

    t: float
    state: RobotState
    scan: Scan
    contact: bool

    @property
    def pose(self) -> Pose:
        """Robot pose."""
        return self.state.pose


class SimSettings(BaseModel):
    """Simulator settings: the robot (footprint, lidar, limits), the step, and the lidar's noise."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    robot: RobotDescription = Field(default_factory=default_robot)
    dt_s: float = Field(DT_S, gt=0.0)
    lidar_noise_std_m: float = Field(0.0, ge=0.0)
    lidar_dropout_prob: float = Field(0.0, ge=0.0, le=1.0)
    sweep_step_m: float = Field(SWEEP_STEP_M, gt=0.0)

    @property
    def lidar(self) -> LidarSpec:
        """The simulated lidar: the robot's beams and ranges with this configuration's noise."""
        return LidarSpec.from_description(self.robot.lidar, noise_std_m=self.lidar_noise_std_m,
                                          dropout_prob=self.lidar_dropout_prob)


@nb.njit(cache=True)
def _first_contact(occ, clearance, res, map_ox, map_oy, map_yaw, x, y, yaw, v, w, dt, n, vertices,
                   circumscribed, obstacles):
    """Return the index 1..n of the first of ``n`` evenly spaced poses along the arc that touches, or 0."""
    for k in range(1, n + 1):
        t = dt * k / n
        if abs(w) < 1e-9:
            px = x + v * t * math.cos(yaw)
            py = y + v * t * math.sin(yaw)
            pyaw = yaw
        else:
            pyaw = yaw + w * t
            r = v / w
            px = x + r * (math.sin(pyaw) - math.sin(yaw))
            py = y - r * (math.cos(pyaw) - math.cos(yaw))
        if footprint_contact(occ, clearance, res, map_ox, map_oy, map_yaw, px, py, pyaw, vertices,
                             circumscribed, obstacles):
            return k
    return 0


class Simulator:
    """Simulate one scenario; obstacles are spawned from the seed at every ``reset``.

    Spawned obstacles, and the scenario's fixed obstacles that are not static, appear in the lidar and in
    contact checks, never in the static map that the navigation stack loads. A step whose motion would put
    the footprint into an obstacle is blocked: the robot stays at the last free pose along the motion with
    its velocity zeroed, and the episode goes on.
    """

    def __init__(self, scenario: Scenario, config: SimSettings | None = None) -> None:
        self.scenario = scenario
        self.config = config or SimSettings()
        robot = self.config.robot
        self.robot = robot
        self.grid = StaticRayGrid.from_map(scenario.grid_map)
        self.lidar = Lidar(self.grid, self.config.lidar)
        self._vertices = np.ascontiguousarray(robot.polygon.vertices)
        self._circumscribed = robot.polygon.circumscribed_radius_m
        self._lidar_pose = robot.lidar.pose
        self._rng = np.random.default_rng()
        self._state = RobotState(scenario.start)
        self._obstacles: list[Obstacle] = []
        self._packed = pack_obstacles([])
        self._sweep_m = self.config.sweep_step_m
        self._t = 0.0
        self._goal = scenario.goal  # read once per episode: the property builds a new Pose every call
        self._contact = False

    @property
    def obstacles(self) -> list[Obstacle]:
        """Obstacles spawned at the last reset."""
        return list(self._obstacles)

    @property
    def state(self) -> RobotState:
        """Current robot state."""
        return self._state

    @property
    def t(self) -> float:
        """Simulated time in seconds since reset."""
        return self._t

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Spawn the obstacles from ``seed``, place the robot at the start and return the first observation.

        ``options`` may give ``obstacles`` (a list of ``Obstacle``) to skip spawning, or ``start`` (a Pose).
        """
        options = options or {}
        start = options.get("start", self.scenario.start)
        if not all(math.isfinite(v) for v in (start.x, start.y, start.yaw)):
            from ctxnav.world.errors import ScenarioError

            raise ScenarioError(f"start pose ({start.x}, {start.y}, {start.yaw}) is not finite "
                                f"(give a finite x, y and yaw)")
        self._rng = np.random.default_rng(seed)
        # obstacle layout and sensor noise draw from independent streams of the same seed
        layout_rng, self._noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        if "obstacles" in options:
            self._obstacles = list(options["obstacles"])
        else:
            # the ray grid's distance field is the static map's: spawning need not compute its own
            self._obstacles = self.scenario.spawn_obstacles(layout_rng, self.robot.polygon,
                                                            static_clearance_m=self.grid.clearance_m)
        self._packed = pack_obstacles(self._obstacles)
        # thin obstacles need closer checks along a step so the footprint cannot pass over one
        thinnest = min((ob.size for ob in self._obstacles), default=math.inf)
        self._sweep_m = min(self.config.sweep_step_m, 0.5 * self.grid.resolution, 0.5 * thinnest)
        self._state = RobotState(start)
        self._goal = self.scenario.goal
        self._t = 0.0
        self._contact = self._collides(self._state.pose)
        obs = self._observe()
        return obs, {"obstacles": self.obstacles}

    def step(self, cmd: Twist) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply a velocity command for one time step.

        Returns:
            observation, reward (metres of progress towards the goal), terminated (always False: a contact
            blocks the motion, it does not end the episode), truncated (scenario timeout reached), info.
        """
        dt = self.config.dt_s
        goal = self._goal
        start = self._state.pose
        before = start.distance_to(goal)
        new_state = step_diff_drive(self._state, cmd, self.robot.limits, dt)
        self._t += dt
        blocked = self._blocked_motion(start, new_state, dt)
        if blocked is not None:
            new_state = RobotState(blocked, 0.0, 0.0)
            self._contact = True
        else:
            self._contact = False
        self._state = new_state
        obs = self._observe()
        reward = before - new_state.pose.distance_to(goal)
        truncated = self._t >= self.scenario.spec.timeout_s - 1e-9
        return obs, reward, False, truncated, {}

    def _blocked_motion(self, start: Pose, new_state: RobotState, dt: float) -> Pose | None:
        """Return the last free pose if the step's motion touches an obstacle, else None."""
        v, w = new_state.v, new_state.w
        if v == 0.0 and w == 0.0:
            return start if self._contact and self._collides(start) else None
        sweep = max(abs(v) * dt, self._circumscribed * abs(w) * dt)
        n = max(1, math.ceil(sweep / self._sweep_m))
        g = self.grid
        k = _first_contact(g.occupied, g.clearance_m, g.resolution, g.origin[0], g.origin[1], g.origin[2],
                           start.x, start.y, start.yaw, v, w, dt, n, self._vertices, self._circumscribed,
                           self._packed)
        if k == 0:
            return None
        if k == 1 and self._collides(start):
            # already touching (placed there at reset): a motion that ends free may leave the contact
            return None if not self._collides(new_state.pose) else start
        return start if k == 1 else integrate_unicycle(start, v, w, dt * (k - 1) / n)

    def lidar_pose(self, pose: Pose) -> Pose:
        """Return the lidar frame's world pose for the robot's base at ``pose``."""
        lx, ly, lyaw = self._lidar_pose
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        return Pose(pose.x + c * lx - s * ly, pose.y + s * lx + c * ly, wrap_angle(pose.yaw + lyaw))

    def scan_at(self, pose: Pose) -> Scan:
        """Cast a noise-free scan for the robot's base at ``pose`` against the current obstacles."""
        lp = self.lidar_pose(pose)
        return self.lidar.scan(lp.x, lp.y, lp.yaw, self._packed, stamp_s=self._t)

    def collides_at(self, pose: Pose) -> bool:
        """Return whether the footprint at ``pose`` touches the map or current obstacles."""
        return self._collides(pose)

    def _collides(self, pose: Pose) -> bool:
        return collides(self.grid, pose.x, pose.y, pose.yaw, self._vertices, self._circumscribed, self._packed)

    def _observe(self) -> Observation:
        lp = self.lidar_pose(self._state.pose)
        scan = self.lidar.scan(lp.x, lp.y, lp.yaw, self._packed, stamp_s=self._t, rng=self._noise_rng)
        return Observation(self._t, self._state, scan, self._contact)
