"""The robot description: footprint, lidar pose and geometry, velocity and acceleration limits.

One versioned YAML file describes a robot; the simulator, costmaps, planners, recovery behaviours and
observers all read their geometry and limits from it. The packaged robots live in
``ctxnav/configs/robots/``; the default is the Clearpath Boxer as the paper's Gazebo runs used it.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from ctxnav.validation import load_yaml_model
from ctxnav.world.errors import RobotError
from ctxnav.world.footprint import Footprint, FootprintError

__all__ = ["DEFAULT_ROBOT", "LidarDescription", "RobotDescription", "RobotLimits", "default_robot", "load_robot",
           "packaged_robots", "resolve_robot"]

DEFAULT_ROBOT = "boxer"
# a sensor farther than this from the body is almost certainly a unit or frame mistake
_MAX_SENSOR_OUTSIDE_M = 1.0


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class LidarDescription(_Strict):
    """A planar lidar: its pose about ``base_link`` (x, y m; yaw rad) and its beams (sensor_msgs/LaserScan)."""

    frame: str = "front_laser"
    topic: str = "front/scan"
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    beams: int = Field(720, ge=2, le=100_000)
    fov_rad: float = Field(1.5 * math.pi, gt=0.0, le=2.0 * math.pi)
    range_min_m: float = Field(0.05, ge=0.0)
    range_max_m: float = Field(25.0, gt=0.0, le=1000.0)

    @model_validator(mode="after")
    def _ranges_ordered(self) -> LidarDescription:
        if self.range_min_m >= self.range_max_m:
            raise ValueError(f"range_min_m ({self.range_min_m}) must be below range_max_m ({self.range_max_m})")
        return self


class RobotLimits(_Strict):
    """Differential-drive limits of the base: m/s, rad/s, m/s², rad/s²."""

    max_vel_x: float = Field(1.0, gt=0.0, le=100.0)
    min_vel_x: float = Field(-1.0, le=0.0, ge=-100.0)
    max_vel_theta: float = Field(1.0, gt=0.0, le=100.0)
    acc_lim_x: float = Field(1.0, gt=0.0, le=1000.0)
    acc_lim_theta: float = Field(1.0, gt=0.0, le=1000.0)


class RobotDescription(_Strict):
    """A robot: name, footprint polygon about ``base_link`` (costmap_2d's ``footprint``), lidar and limits."""

    version: Literal[1] = 1
    name: str = Field(min_length=1)
    description: str = ""
    footprint: tuple[tuple[float, float], ...] = Field(min_length=1)
    lidar: LidarDescription = Field(default_factory=LidarDescription)
    limits: RobotLimits = Field(default_factory=RobotLimits)
    _polygon: Footprint = PrivateAttr()

    @field_validator("footprint")
    @classmethod
    def _footprint_is_a_polygon(cls, value: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
        try:
            Footprint.from_points(value)
        except FootprintError as err:
            raise ValueError(str(err)) from None
        return value

    @model_validator(mode="after")
    def _sensor_on_the_body(self) -> RobotDescription:
        polygon = Footprint.from_points(self.footprint)
        x, y, _ = self.lidar.pose
        outside = polygon.distance_to(x, y)
        if outside > _MAX_SENSOR_OUTSIDE_M:
            raise ValueError(f"lidar pose ({x}, {y}) lies {outside:.2f} m outside the footprint "
                             f"(more than {_MAX_SENSOR_OUTSIDE_M} m: check units and frame)")
        self._polygon = polygon
        return self

    @property
    def polygon(self) -> Footprint:
        """The footprint as a :class:`Footprint` (counter-clockwise, validated)."""
        return self._polygon


def packaged_robots() -> dict[str, Path]:
    """Return the packaged robot files by name."""
    root = resources.files("ctxnav") / "configs" / "robots"
    return {Path(str(p)).stem: Path(str(p)) for p in sorted(root.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".yaml")}


def load_robot(path: str | Path) -> RobotDescription:
    """Load and validate a robot description YAML.

    Raises:
        RobotError: unreadable, malformed, unknown keys, bad footprint, sensor off the body, bad limits.
    """
    return load_yaml_model(path, RobotDescription, RobotError, what="robot description",
                           mapping_hint="of robot fields (version, name, footprint, lidar, limits)")


def resolve_robot(name_or_path: str | Path | None) -> RobotDescription:
    """Return a packaged robot by name, a robot file by path, or the default robot for None."""
    if name_or_path is None:
        name_or_path = DEFAULT_ROBOT
    packaged = packaged_robots()
    if isinstance(name_or_path, str) and name_or_path in packaged:
        return load_robot(packaged[name_or_path])
    path = Path(name_or_path)
    if not path.exists():
        raise RobotError(f"{path}: no such robot file (packaged robots: {', '.join(packaged)})")
    return load_robot(path)


def default_robot() -> RobotDescription:
    """Return the default robot (the Boxer)."""
    return resolve_robot(None)
