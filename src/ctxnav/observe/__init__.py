"""The observers: safety, performance, narrowness and obstacle density, live and from ROS bags."""

from ctxnav.observe.bag import observe_bag
from ctxnav.observe.density import DensitySampler, DensityWindow, obstacle_density
from ctxnav.observe.errors import BagError, ObserverError
from ctxnav.observe.narrowness import beam_distance, narrowness, perpendicular_beams, perpendicular_distances
from ctxnav.observe.performance import PerformanceObserver, project_onto_plan
from ctxnav.observe.safety import braking_distance, footprint_clearance, safety
from ctxnav.observe.suite import ObserverSettings, ObserverSuite

__all__ = [
    "BagError",
    "DensitySampler",
    "DensityWindow",
    "ObserverError",
    "ObserverSettings",
    "ObserverSuite",
    "PerformanceObserver",
    "beam_distance",
    "braking_distance",
    "footprint_clearance",
    "narrowness",
    "observe_bag",
    "obstacle_density",
    "perpendicular_beams",
    "perpendicular_distances",
    "project_onto_plan",
    "safety",
]
