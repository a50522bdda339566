"""The mission runner: start to goal with the 20 Hz control loop, recovery, outcomes and hot swaps."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from ctxnav.nav.costmap import Costmap2D
from ctxnav.nav.planner import GlobalPlan
from ctxnav.sim.lidar import Scan
from ctxnav.sim.robot import RobotState


class StepObserver(Protocol):
    """Computes metrics (safety, narrowness, ...) every control cycle; implemented by ``ctxnav.observe``."""

    def observe(self, t: float, state: RobotState, scan: Scan, plan: GlobalPlan | None,
                local_costmap: Costmap2D) -> Mapping[str, float]:
        """Return the metric values of this cycle (column name -> value)."""
        ...


@dataclass(frozen=True, slots=True)
class SwitchRequest:
    """A supervisor's request to hot-swap the local planner configuration before the next cycle."""

    to_config: str
    reason: str
    details: Mapping[str, Any] = field(default_factory=dict)
    delay_s: float = 0.0  # robot held still this long after the swap (ROS 1 move_base relaunch); 0 = hot swap


class Supervisor(Protocol):
    """Decides configuration switches during a mission; implemented by ``ctxnav.adapt`` (MAPE-K)."""

    def on_cycle(self, t: float, metrics: Mapping[str, float], current_config: str) -> SwitchRequest | None:
        """Return a switch request, or None to keep the running configuration."""
        ...
