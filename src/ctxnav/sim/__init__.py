"""The fast 2D simulator: diff-drive robot, lidar ray-casting from the lidar's pose, and contacts."""

from ctxnav.sim.lidar import Lidar, LidarSpec, Scan
from ctxnav.sim.robot import RobotState, Twist
from ctxnav.sim.simulator import DT_S, Observation, SimSettings, Simulator

__all__ = ["DT_S", "Lidar", "LidarSpec", "Observation", "RobotState", "Scan", "SimSettings", "Simulator", "Twist"]
