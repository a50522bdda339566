"""The fast 2D simulator: diff-drive robot, lidar ray-casting and collisions."""

from ctxnav.sim.lidar import Lidar, LidarSpec, Scan
from ctxnav.sim.robot import RobotSpec, RobotState, Twist
from ctxnav.sim.simulator import DT_S, Observation, SimConfig, Simulator

__all__ = ["DT_S", "Lidar", "LidarSpec", "Observation", "RobotSpec", "RobotState", "Scan", "SimConfig",
           "Simulator", "Twist"]
