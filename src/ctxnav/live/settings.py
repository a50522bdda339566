"""Topics, waits and pacing of the live node and of the simulator run as a robot, for either middleware."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

TOPIC_OPTIONS = {"scan": "--scan-topic", "odom": "--odom-topic", "costmap": "--costmap-topic",
                 "plan": "--plan-topic"}


class NodeSettings(BaseModel):
    """Topics, waits and timeouts of the live node (defaults: Nav2's topics)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    scan_topic: str = Field("/scan", min_length=1)
    odom_topic: str = Field("/odom", min_length=1)
    costmap_topic: str = Field("/local_costmap/costmap", min_length=1)
    plan_topic: str = Field("/plan", min_length=1)
    wait_s: float = Field(10.0, gt=0.0)  # for the first message of every topic and the parameter services
    set_timeout_s: float = Field(2.0, gt=0.0)  # for one reconfiguration
    use_sim_time: bool = False
    metrics_topic: str = Field("/ctxnav/metrics", min_length=1)
    adaptation_topic: str = Field("/ctxnav/adaptation", min_length=1)
    node_name: str = Field("ctxnav", min_length=1)
    # which command-line option sets each input topic, for the messages that name a silent topic
    topic_options: dict[str, str] = Field(default_factory=lambda: dict(TOPIC_OPTIONS))


class SimRobotSettings(BaseModel):
    """Topics and pacing of ctxnav's simulator run as a robot (defaults: Nav2's topics)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    rate: float = Field(1.0, gt=0.0)  # simulated seconds per wall-clock second
    scan_topic: str = Field("/scan", min_length=1)
    odom_topic: str = Field("/odom", min_length=1)
    costmap_topic: str = Field("/local_costmap/costmap", min_length=1)
    plan_topic: str = Field("/plan", min_length=1)
    record: Path | None = None  # where to write the mission's bag
