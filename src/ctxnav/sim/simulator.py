"""The 2D simulator: a gymnasium-like reset/step loop of a diff-drive robot with a lidar."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ctxnav.sim.collision import collides
from ctxnav.sim.lidar import Lidar, LidarSpec, Scan, StaticRayGrid, pack_obstacles
from ctxnav.sim.robot import RobotSpec, RobotState, Twist, step_diff_drive
from ctxnav.world.geometry import Pose
from ctxnav.world.scenario import Obstacle, Scenario

DT_S = 0.05


@dataclass(frozen=True, slots=True, eq=False)
class Observation:
    """What the robot senses after a step: time, odometry (ground truth), scan, collision flag."""

    t: float
    state: RobotState
    scan: Scan
    collision: bool

    @property
    def pose(self) -> Pose:
        """Robot pose."""
        return self.state.pose


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings."""

    dt_s: float = DT_S
    robot: RobotSpec = field(default_factory=RobotSpec)
    lidar: LidarSpec = field(default_factory=LidarSpec)
    stop_on_collision: bool = True


class Simulator:
    """Simulate one scenario; obstacles are spawned from the seed at every ``reset``.

    Spawned obstacles appear in the lidar and in collision checks, never in the static map that the
    navigation stack loads.
    """

    def __init__(self, scenario: Scenario, config: SimConfig | None = None) -> None:
        self.scenario = scenario
        self.config = config or SimConfig()
        self.grid = StaticRayGrid.from_map(scenario.grid_map)
        self.lidar = Lidar(self.grid, self.config.lidar)
        self._rng = np.random.default_rng()
        self._state = RobotState(scenario.start)
        self._obstacles: list[Obstacle] = []
        self._packed = pack_obstacles([])
        self._t = 0.0
        self._goal = scenario.goal  # read once per episode: the property builds a new Pose every call
        self._collided = False
        self._half_l = 0.5 * self.config.robot.footprint.length_m
        self._half_w = 0.5 * self.config.robot.footprint.width_m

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
        self._rng = np.random.default_rng(seed)
        # obstacle layout and sensor noise draw from independent streams of the same seed
        layout_rng, self._noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        if "obstacles" in options:
            self._obstacles = list(options["obstacles"])
        else:
            # the ray grid's distance field is the static map's: spawning need not compute its own
            self._obstacles = self.scenario.spawn_obstacles(layout_rng, self.config.robot.footprint,
                                                            static_clearance_m=self.grid.clearance_m)
        self._packed = pack_obstacles(self._obstacles)
        self._state = RobotState(options.get("start", self.scenario.start))
        self._goal = self.scenario.goal
        self._t = 0.0
        self._collided = self._collides(self._state.pose)
        obs = self._observe()
        return obs, {"obstacles": self.obstacles}

    def step(self, cmd: Twist) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Apply a velocity command for one time step.

        Returns:
            observation, reward (metres of progress towards the goal), terminated (collision),
            truncated (scenario timeout reached), info.
        """
        dt = self.config.dt_s
        goal = self._goal
        before = self._state.pose.distance_to(goal)
        new_state = step_diff_drive(self._state, cmd, self.config.robot, dt)
        self._t += dt
        self._collided = self._collides(new_state.pose)
        if self._collided and self.config.stop_on_collision:
            # the robot stops at contact instead of passing through the obstacle
            new_state = RobotState(self._state.pose, 0.0, 0.0)
        self._state = new_state
        obs = self._observe()
        reward = before - new_state.pose.distance_to(goal)
        truncated = self._t >= self.scenario.spec.timeout_s - 1e-9
        return obs, reward, self._collided, truncated, {}

    def scan_at(self, pose: Pose) -> Scan:
        """Cast a noise-free scan from any pose against the current obstacles."""
        return self.lidar.scan(pose.x, pose.y, pose.yaw, self._packed, stamp_s=self._t)

    def collides_at(self, pose: Pose) -> bool:
        """Return whether the footprint at ``pose`` collides with the map or current obstacles."""
        return self._collides(pose)

    def _collides(self, pose: Pose) -> bool:
        return collides(self.grid, pose.x, pose.y, pose.yaw, self._half_l, self._half_w, self._packed)

    def _observe(self) -> Observation:
        p = self._state.pose
        scan = self.lidar.scan(p.x, p.y, p.yaw, self._packed, stamp_s=self._t, rng=self._noise_rng)
        return Observation(self._t, self._state, scan, self._collided)


