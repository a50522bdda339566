"""The live core: observers and the MAPE-K loop over timestamped robot inputs, with no middleware import.

ROS transports copy messages into the records of ``ctxnav.live.records``, push them into a ``LiveCore``,
and send the ``ReconfigurationRequest``\\ s it returns; ``ctxnav.live.replay`` does the same from a bag.
"""

from ctxnav.live.builder import build_live_core
from ctxnav.live.core import LiveCore, LiveOutput, LiveSettings, ReconfigurationRequest
from ctxnav.live.errors import LiveError
from ctxnav.live.reconfig_map import (
    NodeParameters,
    ReconfigurationMap,
    ResolvedConfiguration,
    load_reconfiguration_map,
    packaged_map_path,
)
from ctxnav.live.records import (
    COSTMAP_2D,
    OCCUPANCY_GRID,
    CostmapInput,
    OdometryInput,
    PlanInput,
    ScanInput,
    stamp_ns,
    yaw_from_quaternion,
)

__all__ = [
    "COSTMAP_2D",
    "OCCUPANCY_GRID",
    "CostmapInput",
    "LiveCore",
    "LiveError",
    "LiveOutput",
    "LiveSettings",
    "NodeParameters",
    "OdometryInput",
    "PlanInput",
    "ReconfigurationMap",
    "ReconfigurationRequest",
    "ResolvedConfiguration",
    "ScanInput",
    "build_live_core",
    "load_reconfiguration_map",
    "packaged_map_path",
    "stamp_ns",
    "yaw_from_quaternion",
]
