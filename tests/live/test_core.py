"""LiveCore: row timing, staleness boundaries, requests on a switch, determinism, arrival order."""

from __future__ import annotations

import math
import random
import subprocess
import sys

import numpy as np
import pytest

from ctxnav.live import (
    CostmapInput,
    LiveCore,
    LiveError,
    LiveSettings,
    OdometryInput,
    PlanInput,
    ScanInput,
    load_reconfiguration_map,
    yaw_from_quaternion,
)
from ctxnav.nav.mission import SwitchRequest
from tests.live.conftest import START, cycle_records, strict_supervisor

S = 1_000_000_000  # ns per second
T0 = 1_700_000_000 * S
MS = 1_000_000


class Scripted:
    """A supervisor that records its calls and switches at the times given."""

    def __init__(self, switches: dict[float, str] | None = None) -> None:
        self.calls: list[tuple[float, str]] = []
        self.switches = switches or {}

    def on_cycle(self, t, metrics, current):
        self.calls.append((round(t, 9), current))
        to = self.switches.get(round(t, 9))
        return SwitchRequest(to, f"scripted at {t:g}", {"t": t}) if to else None


def scan(stamp: int, r: float = 2.0) -> ScanInput:
    """Return a 360-beam scan with every return at ``r`` metres."""
    return ScanInput(stamp, np.full(360, r), -math.pi, 2 * math.pi / 360, 0.1, 10.0)


def odom(stamp: int, x: float = 0.0) -> OdometryInput:
    return OdometryInput(stamp, x, 0.0, 0.0, 0.5, 0.0)


def costmap(stamp: int) -> CostmapInput:
    return CostmapInput(stamp, np.zeros(100, np.int8), 10, 10, 0.1, -0.5, -0.5)


def plan(stamp: int) -> PlanInput:
    xs = np.linspace(0.0, 10.0, 101)
    return PlanInput(stamp, np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)]))


def core(supervisor=None, **settings) -> LiveCore:
    return LiveCore(start_config=START, supervisor=supervisor, reasoning_period_s=1.0 if supervisor else None,
                    reconfiguration_map=load_reconfiguration_map("move_base") if supervisor else None,
                    settings=LiveSettings(**settings), time_origin_ns=T0)


def start(c: LiveCore) -> None:
    """Give the core every input at t = 0 and observe the scan of t = 0 at once (watermark 1 ms)."""
    for r in (costmap(T0), plan(T0), odom(T0), scan(T0), odom(T0 + MS)):
        c.push(r)


def scan_at(c: LiveCore, stamp: int) -> None:
    """Push a scan and a costmap of the same instant."""
    c.push(costmap(stamp))
    c.push(scan(stamp))


def test_a_scan_is_observed_when_a_later_stamp_arrives() -> None:
    c = core()
    assert c.push(costmap(T0)).rows == () and c.push(plan(T0)).rows == ()
    assert c.push(scan(T0)).rows == ()  # odometry of the same instant may still come
    assert c.push(odom(T0)).rows == ()
    [row] = c.push(odom(T0 + 20 * MS)).rows
    assert row["t"] == 0.0 and row["stamp_ns"] == T0 and row["config"] == START
    assert row["scan_age_s"] == pytest.approx(0.02) and row["costmap_age_s"] == pytest.approx(0.02)
    # 2 m returns all round, footprint of the Boxer: narrowness_1m = (1 + 1) / 0.55
    assert row["narrowness_1m"] == pytest.approx(2.0 / 0.55)
    assert row["scan_valid"] == 1.0 and row["od_1m"] == 0.0


def test_tick_completes_a_scan_and_flush_observes_the_rest() -> None:
    c = core()
    start(c)
    c.push(scan(T0 + 50 * MS))
    assert c.tick(T0 + 50 * MS).rows == ()  # not past the scan's stamp yet
    [row] = c.tick(T0 + 60 * MS).rows
    assert row["stamp_ns"] == T0 + 50 * MS and row["scan_age_s"] == pytest.approx(0.01)
    c.push(scan(T0 + 100 * MS))
    [last] = c.flush().rows
    assert last["stamp_ns"] == T0 + 100 * MS and last["scan_age_s"] == 0.0


def test_observe_period_thins_the_rows() -> None:
    c = core(observe_period_s=0.1)
    out = c.push_all([costmap(T0), plan(T0), *(r for k in range(6) for r in (odom(T0 + k * 50 * MS),
                                                                             scan(T0 + k * 50 * MS)))])
    assert [round(r["t"], 3) for r in out.rows] == [0.0, 0.1, 0.2]


def test_no_row_before_every_input_has_arrived() -> None:
    c = core()
    out = c.push_all([odom(T0), scan(T0), costmap(T0 + MS), scan(T0 + 2 * MS), plan(T0 + 3 * MS),
                      scan(T0 + 4 * MS)])
    assert [r["stamp_ns"] for r in out.rows] == [T0 + 4 * MS]


def test_late_scan_is_dropped_and_logged() -> None:
    c = core()
    start(c)
    c.push(scan(T0 + 100 * MS))
    c.push(odom(T0 + 120 * MS))
    out = c.push(scan(T0 + 50 * MS))
    assert out.rows == () and out.log == ("t=0.050 s: scan dropped: older than the last observed scan (0.050 s)",)


@pytest.mark.parametrize(("extra_ns", "decision"), [(0, "keep"), (1, "skipped")])
def test_scan_age_boundary(extra_ns: int, decision: str) -> None:
    sup = Scripted()
    c = core(sup)
    start(c)  # first cycle at t = 0: the first reasoning slot is t = 1 s
    scan_at(c, T0 + S)
    out = c.push(odom(T0 + S + 500 * MS + extra_ns))  # the scan of t = 1 s is 0.5 s (+ 1 ns) old
    [row] = out.rows
    assert row["decision"] == decision and row["scan_age_s"] == pytest.approx(0.5)
    if decision == "keep":
        assert sup.calls == [(0.0, START), (1.0, START)] and row["skip_reason"] == "" and out.log == ()
    else:
        # the loop never sees the stale row: neither monitored nor reasoned on
        assert sup.calls == [(0.0, START)]
        assert row["skip_reason"] == "scan 0.500000001 s old (> 0.5 s)"
        assert out.log == ("t=1.000 s: decision skipped: scan 0.500000001 s old (> 0.5 s)",)


@pytest.mark.parametrize(("extra_ns", "decision"), [(0, "keep"), (1, "skipped")])
def test_costmap_age_boundary(extra_ns: int, decision: str) -> None:
    sup = Scripted()
    c = core(sup)
    for r in (costmap(T0 + 1), plan(T0), odom(T0), scan(T0 + 1), odom(T0 + MS)):
        c.push(r)
    c.push(scan(T0 + S))
    [row] = c.push(odom(T0 + S + 1 + extra_ns)).rows  # the costmap of 1 ns is 1 s (+ 1 ns) old
    assert row["decision"] == decision
    if decision == "skipped":
        assert row["skip_reason"] == "costmap 1.000000001 s old (> 1 s)"
    else:
        assert row["costmap_age_s"] == 1.0


def test_staleness_limits_are_settings() -> None:
    c = core(Scripted(), scan_max_age_s=0.1)
    start(c)
    scan_at(c, T0 + S)
    [row] = c.push(odom(T0 + S + 200 * MS)).rows
    assert row["skip_reason"] == "scan 0.2 s old (> 0.1 s)"


def test_a_slot_passing_without_scans_is_skipped_and_said_so() -> None:
    sup = Scripted()
    c = core(sup)
    start(c)
    outs = [c.push(odom(T0 + k * 100 * MS)) for k in range(1, 26)]  # odometry alone until t = 2.5 s
    rows = [r for o in outs for r in o.rows]
    logs = [line for o in outs for line in o.log]
    # the slots of t = 1 s and 2 s are known unserved 0.5 s later, when the last scan (t = 0) is too old
    assert [(r["t"], r["decision"], r["skip_reason"]) for r in rows] == [
        (1.5, "skipped", "scan 1.5 s old (> 0.5 s)"), (2.5, "skipped", "scan 2.5 s old (> 0.5 s)")]
    assert math.isnan(rows[0]["safety"]) and rows[0]["x"] == 0.0 and rows[0]["scan_age_s"] == 1.5
    assert logs == ["t=1.500 s: decision skipped: scan 1.5 s old (> 0.5 s)",
                    "t=2.500 s: decision skipped: scan 2.5 s old (> 0.5 s)"]
    assert sup.calls == [(0.0, START)]


def test_a_switch_emits_the_maps_requests_in_order() -> None:
    sup = Scripted({1.0: "teb_v1_a0_b0"})
    c = core(sup)
    start(c)
    scan_at(c, T0 + S)
    out = c.push(odom(T0 + S + MS))
    [row] = out.rows
    assert row["decision"] == "switch" and row["config"] == START
    first, second = out.requests
    assert (first.node, first.config, first.from_config, first.step, first.steps) == (
        "/move_base/TebLocalPlannerROS", "teb_v1_a0_b0", START, 0, 2)
    assert dict(first.parameters) == {"max_vel_x": 0.8, "weight_obstacle": 50.0, "inflation_dist": 0.3,
                                      "min_obstacle_dist": 0.3, "max_vel_theta": 1.0, "acc_lim_x": 1.0,
                                      "acc_lim_theta": 1.0}
    assert (second.node, dict(second.parameters)) == ("/move_base",
                                                      {"base_local_planner": "teb_local_planner/TebLocalPlannerROS"})
    assert first.reason == "scripted at 1" and first.t == 1.0 and first.stamp_ns == T0 + S
    assert first.to_dict()["details"] == {"t": 1.0}
    assert out.log == ("t=1.000 s: switch dwa_v1_a0_b0 -> teb_v1_a0_b0 (scripted at 1): "
                       "/move_base/TebLocalPlannerROS (7 parameters), /move_base (1 parameters)",)
    assert c.running == "teb_v1_a0_b0"
    # the next cycle tells the loop the new configuration runs
    scan_at(c, T0 + S + 50 * MS)
    c.push(odom(T0 + S + 60 * MS))
    assert sup.calls[-1] == (1.05, "teb_v1_a0_b0")


def test_a_switch_within_one_planner_kind_sets_only_the_planner() -> None:
    c = core(Scripted({1.0: "dwa_v2_a1_b0"}))
    start(c)
    scan_at(c, T0 + S)
    [request] = c.push(odom(T0 + S + MS)).requests
    assert request.node == "/move_base/DWAPlannerROS" and request.parameters["max_vel_x"] == 0.6
    assert request.parameters["sim_time"] == 1.7 and request.steps == 1


def test_without_apply_on_request_the_transport_sets_the_running_configuration() -> None:
    c = core(Scripted({1.0: "dwa_v2_a1_b0"}), apply_on_request=False)
    start(c)
    scan_at(c, T0 + S)
    c.push(odom(T0 + S + MS))
    assert c.running == START
    c.set_running("dwa_v2_a1_b0")
    assert c.running == "dwa_v2_a1_b0"
    with pytest.raises(LiveError, match=r"move_base\.yaml: configuration 'nope' is not in this reconfiguration map"):
        c.set_running("nope")


def test_a_fallback_to_static_estimates_is_logged() -> None:
    from ctxnav.adapt import KnowledgeBase, make_supervisor

    kb = KnowledgeBase.from_estimates({START: {"safety": 0.9, "performance": 1.0}})
    with pytest.warns(RuntimeWarning, match="no quality models given"):
        sup = make_supervisor("mros_qm", knowledge=kb, models=None, start_config=START)
    c = LiveCore(start_config=START, supervisor=sup, reconfiguration_map=load_reconfiguration_map("move_base"))
    out = c.push_all([costmap(T0), plan(T0), odom(T0), scan(T0), scan(T0 + 50 * MS)])
    assert out.log == ("t=0.000 s: metacontroller: no quality models given; running on static estimates",)


def test_a_supervisor_needs_a_map() -> None:
    with pytest.raises(LiveError, match="needs a reconfiguration map"):
        LiveCore(start_config=START, supervisor=Scripted())


def test_same_inputs_give_the_same_outputs(mission) -> None:
    records = cycle_records(mission.cycles, costmap_every=2)

    def run():
        c = LiveCore(start_config=START, supervisor=strict_supervisor(),
                     reconfiguration_map=load_reconfiguration_map("move_base"))
        return c.push_all(records)

    a, b = run(), run()
    assert a.requests == b.requests and a.log == b.log and len(a.requests) >= 2
    assert len(a.rows) == len(b.rows)
    for ra, rb in zip(a.rows, b.rows, strict=True):
        np.testing.assert_equal(ra, rb)


def test_arrival_order_within_an_instant_does_not_matter(mission) -> None:
    records = cycle_records(mission.cycles[:40], costmap_every=2)
    shuffled = []
    rng = random.Random(0)
    k = 0
    while k < len(records):  # shuffle each instant's records (scan, odometry, costmap, plan of one stamp)
        j = k
        while j < len(records) and records[j].stamp_ns == records[k].stamp_ns:
            j += 1
        group = records[k:j]
        rng.shuffle(group)
        shuffled.extend(group)
        k = j
    a = LiveCore(start_config=START).push_all(records)
    b = LiveCore(start_config=START).push_all(shuffled)
    assert len(a.rows) == len(b.rows) == 39
    for ra, rb in zip(a.rows, b.rows, strict=True):
        np.testing.assert_equal(ra, rb)


def test_records_check_their_fields() -> None:
    with pytest.raises(LiveError, match=r"costmap at 5 ns: field 'encoding': unknown encoding 'png'"):
        CostmapInput(5, np.zeros(4), 2, 2, 0.1, 0.0, 0.0, encoding="png").to_costmap()
    with pytest.raises(LiveError, match=r"costmap at 5 ns: field 'data': 3 cells for width 2 x height 2"):
        CostmapInput(5, np.zeros(3, np.int8), 2, 2, 0.1, 0.0, 0.0).to_costmap()
    with pytest.raises(LiveError, match=r"field 'origin_yaw_rad': origin yaw 0\.300000 rad is not supported"):
        CostmapInput(5, np.zeros(4, np.int8), 2, 2, 0.1, 0.0, 0.0, origin_yaw_rad=0.3).to_costmap()
    with pytest.raises(LiveError, match=r"field 'resolution_m': must be > 0 m, got 0\.0"):
        CostmapInput(5, np.zeros(4, np.int8), 2, 2, 0.0, 0.0, 0.0).to_costmap()
    with pytest.raises(LiveError, match=r"scan at 5 ns: field 'ranges'"):
        ScanInput(5, np.zeros(0), 0.0, 0.1, 0.1, 10.0).to_scan()
    with pytest.raises(LiveError, match=r"plan at 5 ns: field 'poses' must have shape \(N, 3\)"):
        PlanInput(5, np.zeros((4, 2))).to_plan()
    assert PlanInput(5, np.zeros((0, 3))).to_plan() is None
    assert yaw_from_quaternion(0.0, 0.0, math.sin(0.35), math.cos(0.35)) == pytest.approx(0.7)


def test_costmap_2d_and_occupancy_grid_encodings_give_the_same_row() -> None:
    from ctxnav.nav.costmap import to_occupancy_grid_values

    costs = np.zeros((10, 10), np.uint8)
    costs[6:, :] = 254
    costs[5, :] = 128
    costs[0, :] = 255  # unknown: occupied for the paper's observer, free for the exact one
    rows = []
    for data, encoding in ((costs, "costmap_2d"), (to_occupancy_grid_values(costs), "occupancy_grid")):
        c = core()
        out = c.push_all([CostmapInput(T0, data.ravel(), 10, 10, 0.1, -0.5, -0.5, encoding=encoding), plan(T0),
                          odom(T0), scan(T0)])
        rows.append(out.rows[0])
    assert rows[0]["od_1m_exact"] == rows[1]["od_1m_exact"] == pytest.approx(0.5)  # rows 5..9 of the 1 m window
    assert rows[0]["od_1m"] == rows[1]["od_1m"] == pytest.approx(0.6)  # and row 0, unknown
    np.testing.assert_equal(rows[0], rows[1])


def test_importing_ctxnav_and_the_live_core_imports_no_ros() -> None:
    code = ("import sys, ctxnav, ctxnav.live, ctxnav.live.replay, ctxnav.cli; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rospy', 'rosgraph', 'roslib')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
