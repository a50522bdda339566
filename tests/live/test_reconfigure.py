"""The live node's parameter sets (both transports): order, outcomes, refusals, timeouts, the safest-design fallback."""

from __future__ import annotations

import re
from typing import Any

import pytest

from ctxnav.adapt import KnowledgeBase
from ctxnav.live import LiveCore, ReconfigurationRequest, load_reconfiguration_map
from ctxnav.live.reconfigure import APPLIED, REFUSED, TIMEOUT, Reconfigurer, safest_fallback, same_value

START = "dwa_v1_a0_b0"
KB = KnowledgeBase.from_estimates({"dwa_v1_a0_b0": {"safety": 0.3, "performance": 1.0},
                                   "dwa_v2_a1_b0": {"safety": 0.9, "performance": 0.5},
                                   "teb_v2_a1_b1": {"safety": 0.95, "performance": 0.4}})


class Robot:
    """The transport's side: what was sent (handles in order), published, logged and cancelled."""

    def __init__(self, map_name: str, *, same_kind: bool) -> None:
        self.core = LiveCore(start_config=START, reconfiguration_map=load_reconfiguration_map(map_name))
        self.sent: list[ReconfigurationRequest] = []
        self.published: list[dict[str, Any]] = []
        self.logs: list[str] = []
        self.cancelled: list[int] = []
        self.hooked: list[int] = []
        self.sets = Reconfigurer(self.core, KB, start=self.start, publish=self.published.append, log=self.logs.append,
                                 same_kind=same_kind, on_sent=lambda f: self.hooked.append(f.handle),
                                 cancel=self.cancelled.append)

    def start(self, request: ReconfigurationRequest) -> int:
        self.sent.append(request)
        return len(self.sent) - 1  # the handle: the set's index

    def answer(self, result: str, reason: str = "") -> None:
        assert self.sets.inflight is not None
        self.sets.complete(self.sets.inflight.request, result, reason)


def switch(mapping_name: str, to: str, frm: str = START) -> list[ReconfigurationRequest]:
    mapping = load_reconfiguration_map(mapping_name)
    steps = mapping.steps(to, frm)
    return [ReconfigurationRequest(10**9, 1.0, to, frm, s.node, s.parameters, "safety", i, len(steps))
            for i, s in enumerate(steps)]


def test_sets_go_one_at_a_time_and_the_last_step_makes_the_switch() -> None:
    robot = Robot("move_base", same_kind=False)
    teb = switch("move_base", "teb_v2_a1_b1")
    assert [r.node for r in teb] == ["/move_base/TebLocalPlannerROS", "/move_base"]
    robot.sets.send(teb)
    assert robot.sent == [teb[0]] and robot.hooked == [0]  # the second waits for the first's answer
    robot.answer(APPLIED)
    assert robot.sent == teb and robot.core.running == START and robot.sets.confirmed == START
    robot.answer(APPLIED, "on the parameter server")
    assert robot.core.running == robot.sets.confirmed == "teb_v2_a1_b1" and robot.sets.inflight is None
    assert [(o["config"], o["step"], o["result"], o["fallback"], o["running"]) for o in robot.published] == \
        [("teb_v2_a1_b1", 0, APPLIED, False, START), ("teb_v2_a1_b1", 1, APPLIED, False, "teb_v2_a1_b1")]
    assert robot.sets.outcomes == robot.published
    n = len(teb[0].parameters)
    assert re.fullmatch(rf"t=1\.000 s: /move_base/TebLocalPlannerROS: {n} parameters of teb_v2_a1_b1 applied in "
                        r"\d+\.\d ms", robot.logs[0]), robot.logs[0]
    assert re.fullmatch(r"t=1\.000 s: /move_base: 1 parameters of teb_v2_a1_b1 applied in \d+\.\d ms "
                        r"\(on the parameter server\)", robot.logs[1]), robot.logs[1]


def test_a_refusal_drops_the_switch_and_falls_back_to_the_safest_design_of_any_kind() -> None:
    robot = Robot("move_base", same_kind=False)
    robot.core.set_running("dwa_v2_a1_b0")  # what the core assumes once it has emitted the switch
    robot.sets.send(switch("move_base", "dwa_v2_a1_b0"))
    robot.answer(REFUSED, "the server kept max_vel_x=0.8 (asked 5.0)")
    assert robot.sets.refused == {"dwa_v2_a1_b0"}
    assert robot.logs[:2] == [
        "t=1.000 s: /move_base/DWAPlannerROS: set for dwa_v2_a1_b0 refused: the server kept max_vel_x=0.8 "
        "(asked 5.0); the robot runs dwa_v1_a0_b0",
        "t=1.000 s: fallback: teb_v2_a1_b1 (highest static safety of the designs the robot has not refused)"]
    # the core was told what runs; the fallback's steps switch move_base's planner kind
    assert [(r.config, r.node, r.reason) for r in robot.sent[1:]] == [
        ("teb_v2_a1_b1", "/move_base/TebLocalPlannerROS", "fallback after dwa_v2_a1_b0 was refused")]
    robot.answer(APPLIED)
    robot.answer(APPLIED)
    assert robot.core.running == "teb_v2_a1_b1"
    assert [(o["config"], o["result"], o["fallback"]) for o in robot.published] == [
        ("dwa_v2_a1_b0", REFUSED, False), ("teb_v2_a1_b1", APPLIED, True), ("teb_v2_a1_b1", APPLIED, True)]


def test_a_controller_falls_back_within_its_planner_kind_and_a_refused_fallback_ends_there() -> None:
    robot = Robot("nav2", same_kind=True)
    robot.core.set_running("teb_v2_a1_b1")
    robot.sets.send(switch("nav2", "teb_v2_a1_b1"))
    robot.answer(REFUSED, "undeclared parameter")
    assert robot.logs[1] == ("t=1.000 s: fallback: dwa_v2_a1_b0 (highest static safety of the dwa designs the robot "
                             "has not refused)")
    robot.answer(REFUSED, "no")  # a refused fallback is not followed by another
    assert robot.sets.refused == {"teb_v2_a1_b1", "dwa_v2_a1_b0"} and robot.sets.inflight is None
    assert robot.core.running == START and len(robot.sent) == 2
    assert robot.logs[-1] == "t=1.000 s: /controller_server: set for dwa_v2_a1_b0 refused: no; the robot runs " \
        "dwa_v1_a0_b0"


def test_no_design_left_keeps_what_runs() -> None:
    robot = Robot("nav2", same_kind=True)
    robot.core.set_running("dwa_v2_a1_b0")
    robot.sets.send(switch("nav2", "dwa_v2_a1_b0"))
    robot.answer(REFUSED, "no")  # the safest dwa design left is the one running
    assert robot.logs[-1] == "t=1.000 s: fallback: no safer design left to apply; keeping dwa_v1_a0_b0"
    assert len(robot.sent) == 1 and robot.core.running == START


def test_a_set_unanswered_in_time_times_out_and_its_late_answer_is_ignored() -> None:
    robot = Robot("nav2", same_kind=True)
    robot.core.set_running("dwa_v2_a1_b0")
    request = switch("nav2", "dwa_v2_a1_b0")[0]
    robot.sets.send([request])
    robot.sets.time_out(60.0, 2.0)
    assert robot.sets.inflight is not None  # not yet
    robot.sets.time_out(0.0, 2.0)
    assert robot.cancelled == [0]
    assert (robot.published[0]["result"], robot.published[0]["robot_reason"]) == (TIMEOUT, "no answer within 2 s")
    robot.sets.complete(request, APPLIED, "")
    assert len(robot.published) == 1 and robot.core.running == START


def test_fallback_is_the_safest_design_not_refused() -> None:
    kb = KnowledgeBase.from_estimates({"a": {"safety": 0.5, "performance": 1.0}, "b": {"safety": 0.9,
                                       "performance": 0.2}, "c": {"safety": 0.7, "performance": 0.5}})
    assert safest_fallback(kb, ["a", "b", "c"], set()) == "b"
    assert safest_fallback(kb, ["a", "b", "c"], {"b"}) == "c"
    assert safest_fallback(kb, ["a"], {"a"}) is None
    assert safest_fallback(None, ["a"], set()) is None


@pytest.mark.parametrize(("answer", "asked", "same"), [(0.30000000000000004, 0.3, True), (0.31, 0.3, False),
                                                      (5, 5, True), (1, True, False), ("a/B", "a/B", True),
                                                      (None, 0.3, False)])
def test_a_servers_answer_matches_the_request_up_to_rounding(answer, asked, same) -> None:
    assert same_value(answer, asked) is same
