"""The DWA local planner: ROS dwa_local_planner 1.16.7 on numba kernels, split as Nav2's DWB.

``generator`` (dynamic window, samples, rollouts), ``critics`` (the critics and their BFS maps), ``scorer``
(one cycle: every sample through the critics, the cheapest kept), ``planner`` (``DWAParams``, ``DWAPlanner``).
"""

from ctxnav.nav.dwa.planner import DEFAULT_FOOTPRINT_PADDING, DWAParams, DWAPlanner, footprint_vertices

__all__ = ["DEFAULT_FOOTPRINT_PADDING", "DWAParams", "DWAPlanner", "footprint_vertices"]
