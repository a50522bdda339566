"""World model: ROS maps, scenarios with spawned obstacles, and scenario generators."""

from ctxnav.world.errors import MapError, ScenarioError, WorldError
from ctxnav.world.footprint import Footprint
from ctxnav.world.geometry import Pose, wrap_angle
from ctxnav.world.occupancy import OccupancyMap, load_map, save_map
from ctxnav.world.scenario import Obstacle, Scenario, ScenarioFile, SpawnArea, load_scenario, save_scenario

__all__ = [
    "Footprint",
    "MapError",
    "Obstacle",
    "OccupancyMap",
    "Pose",
    "Scenario",
    "ScenarioError",
    "ScenarioFile",
    "SpawnArea",
    "WorldError",
    "load_map",
    "load_scenario",
    "save_map",
    "save_scenario",
    "wrap_angle",
]
