"""The fault suite: the store missions under sensor and odometry faults, one table row per fault.

Each fault is a gymnasium-style wrapper of ``ctxnav.sim.wrappers`` around the simulator (the world is
never changed, only what the robot senses). Every run records whether the mission was reached, its
contacts (and how many were with an obstacle the robot had seen, ``SeenObstacleAudit``), and whether any
step produced a non-finite velocity command or observer value; a run that raises is recorded with its error
(a planner or observer that crashes on a fault is a failure of the suite, not of the run's configuration).
``ctxnav faults`` writes ``runs.csv``, ``faults.csv`` and ``faults.md``.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import pandas as pd

from ctxnav.data.backends import Backend, SerialBackend
from ctxnav.sim import wrappers as w

Wrap = Callable[[Any], Any]
# fault name -> (what it does, wrapper factory); "none" is the control
FAULTS: Mapping[str, tuple[str, Wrap]] = {
    "none": ("no fault (control)", lambda sim: sim),
    "noise_5cm": ("Gaussian range noise, σ 5 cm", lambda sim: w.LidarNoise(sim, sigma_m=0.05)),
    "dropout_nan": ("20 % of beams NaN", lambda sim: w.BeamDropout(sim, p=0.2, mode="nan")),
    "dropout_inf": ("20 % of beams +inf (no return)", lambda sim: w.BeamDropout(sim, p=0.2, mode="inf")),
    "dropout_zero": ("20 % of beams 0 m", lambda sim: w.BeamDropout(sim, p=0.2, mode="zero")),
    "scan_loss": ("30 % of scans lost (the last one repeats)", lambda sim: w.ScanLoss(sim, p=0.3)),
    "blind_5s": ("every beam +inf from 5 s on", lambda sim: w.ScanFault(sim, after_s=5.0, mode="inf")),
    "scan_181": ("181 instead of 720 beams", lambda sim: w.ScanResize(sim, beams=181)),
    "odom_jump_1m": ("odometry jumps 1 m sideways at 5 s", lambda sim: w.OdometryJump(sim, after_s=5.0, dy=1.0)),
    "odom_jump_1e6": ("odometry jumps 10⁶ m at 5 s", lambda sim: w.OdometryJump(sim, after_s=5.0, dx=1e6)),
}
DEFAULT_CONFIGS = ("dwa_v1_a0_b0", "teb_v1_a0_b0")
# observer columns that are NaN by design on a scan without a return (scan_valid 0)
_NAN_WHEN_INVALID = frozenset({"d_obs", "safety", "d_obs_exact", "safety_exact"})


@dataclass(frozen=True, slots=True)
class FaultJob:
    """One run of the suite: a fault, a configuration, a store mission and a seed."""

    fault: str
    config: str
    mission: int
    seed: int
    scenario_path: str

    @property
    def key(self) -> str:
        """Return a readable id of the run."""
        return f"{self.fault}__{self.config}__m{self.mission}__s{self.seed}"


def non_finite_observer_values(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> int:
    """Return how many observer values of the rows are not finite (NaN safety on an invalid scan excepted)."""
    bad = 0
    for row in rows:
        invalid_scan = row.get("scan_valid", 1.0) == 0.0
        for column in columns:
            value = row.get(column)
            if value is None or isinstance(value, str):
                continue
            if not math.isfinite(float(value)) and not (invalid_scan and column in _NAN_WHEN_INVALID
                                                        and math.isnan(float(value))):
                bad += 1
    return bad


def run_fault_job(job: FaultJob) -> dict[str, Any]:
    """Run one mission under one fault; never raises, returns the run's record."""
    from ctxnav.data.campaign import cached_scenario
    from ctxnav.data.rundir import resolve_stack
    from ctxnav.nav.configs import load_configurations
    from ctxnav.nav.mission import MissionRunner
    from ctxnav.observe import ObserverSettings, ObserverSuite

    record: dict[str, Any] = {"fault": job.fault, "config": job.config, "mission": job.mission, "seed": job.seed}
    audit: list[w.CommandAudit] = []
    seen: list[w.SeenObstacleAudit] = []

    def wrap(sim: Any) -> Any:
        seen.append(w.SeenObstacleAudit(FAULTS[job.fault][1](sim), obstacle_range_m=obstacle_range))
        audit.append(w.CommandAudit(seen[-1]))
        return audit[-1]

    t0 = time.perf_counter()
    try:
        robot, nav = resolve_stack(None, ())
        obstacle_range = nav.local_costmap.obstacle_range_m
        runner = MissionRunner(cached_scenario(job.scenario_path), load_configurations(), robot=robot,
                               settings=nav, sim_wrapper=wrap)
        settings = ObserverSettings(robot=runner.robot)
        result = runner.run(job.config, seed=job.seed, observer=ObserverSuite(settings))
        record.update(outcome=result.outcome, reached=result.outcome == "reached", contacts=len(result.contacts),
                      time_s=round(result.time_s, 2), steps=len(result.rows),
                      contacts_seen=seen[0].contacts_seen, contacts_unseen=seen[0].contacts_unseen,
                      non_finite_commands=audit[0].non_finite_commands,
                      non_finite_observer=non_finite_observer_values(result.rows, settings.columns()),
                      invalid_scan_rows=sum(1 for r in result.rows if r.get("scan_valid", 1.0) == 0.0), error="")
    except Exception as err:  # a crash under a fault is what the suite looks for: record it
        record.update(outcome="crash", reached=False, contacts=0, contacts_seen=0, contacts_unseen=0,
                      time_s=math.nan, steps=0,
                      non_finite_commands=audit[0].non_finite_commands if audit else 0, non_finite_observer=0,
                      invalid_scan_rows=0, error=f"{type(err).__name__}: {err}",
                      traceback=traceback.format_exc(limit=4))
    record["wall_s"] = round(time.perf_counter() - t0, 1)
    return record


def plan_fault_jobs(root: Path, faults: Sequence[str], configs: Sequence[str], missions: Sequence[int],
                    seeds: Sequence[int]) -> list[FaultJob]:
    """Write the store scenarios under ``root/scenarios`` and return the suite's jobs in a fixed order."""
    from ctxnav.data.campaign import ensure_store_scenario

    paths = {m: str(ensure_store_scenario(root, m)) for m in missions}
    return [FaultJob(f, c, m, s, paths[m]) for f in faults for c in configs for m in missions for s in seeds]


def summarize_faults(runs: pd.DataFrame) -> pd.DataFrame:
    """Return one row per fault and configuration: runs, reach rate, contacts, non-finite values, crashes."""
    grouped = runs.groupby(["fault", "config"], sort=False)
    table = pd.DataFrame({
        "runs": grouped.size(),
        "reached": grouped["reached"].sum().astype(int),
        "reach_rate": grouped["reached"].mean(),
        "runs_with_contact": grouped["contacts"].apply(lambda c: int((c > 0).sum())),
        "contacts": grouped["contacts"].sum().astype(int),
        "contacts_seen": grouped["contacts_seen"].sum().astype(int),
        "contacts_unseen": grouped["contacts_unseen"].sum().astype(int),
        "non_finite_commands": grouped["non_finite_commands"].sum().astype(int),
        "non_finite_observer": grouped["non_finite_observer"].sum().astype(int),
        "crashes": grouped["outcome"].apply(lambda o: int((o == "crash").sum())),
    }).reset_index()
    table.insert(1, "what", [FAULTS[f][0] for f in table["fault"]])
    return table


def faults_markdown(table: pd.DataFrame) -> str:
    """Return the per-fault table as Markdown."""
    lines = ["| fault | what | config | runs | reached | runs with contact | contacts | with a seen obstacle | "
             "non-finite commands | non-finite observer values | crashes |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples(index=False):
        lines.append(f"| {r.fault} | {r.what} | {r.config} | {r.runs} | {r.reached} ({r.reach_rate:.0%}) | "
                     f"{r.runs_with_contact} | {r.contacts} | {r.contacts_seen} | {r.non_finite_commands} | "
                     f"{r.non_finite_observer} | "
                     f"{r.crashes} |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class FaultReport:
    """What the suite produced."""

    runs: pd.DataFrame
    table: pd.DataFrame
    out_dir: Path
    wall_time_s: float


def run_faults(out_dir: str | Path, *, faults: Sequence[str] = tuple(FAULTS), configs: Sequence[str] = DEFAULT_CONFIGS,
               missions: Sequence[int] = (1, 2, 3), seeds: Sequence[int] = (0,), backend: Backend | None = None,
               on_run: Callable[[dict[str, Any]], None] | None = None) -> FaultReport:
    """Run the store missions under each fault and write ``runs.csv``, ``faults.csv`` and ``faults.md``.

    Raises:
        OutputDirError: ``out_dir`` is not a new, empty or ctxnav faults directory, or another process writes it.
        ExperimentError: an unknown fault name.
        ConfigError: an unknown configuration.
    """
    from ctxnav.data.atomic import write_text
    from ctxnav.data.lock import output_lock
    from ctxnav.data.outdir import check_output_dir, prepare_output_dir
    from ctxnav.experiments.errors import ExperimentError
    from ctxnav.nav.configs import get_configuration, load_configurations

    t0 = time.perf_counter()
    unknown = [f for f in faults if f not in FAULTS]
    if unknown:
        raise ExperimentError(f"--faults: unknown fault {unknown[0]!r} (give some of {', '.join(FAULTS)})")
    known = load_configurations()
    for config in configs:
        get_configuration(config, known)
    check_output_dir(out_dir, "faults")
    root = prepare_output_dir(out_dir, "faults")
    with output_lock(root):
        jobs = plan_fault_jobs(root, faults, configs, missions, seeds)
        records: list[dict[str, Any]] = []

        def done(record: dict[str, Any]) -> None:
            records.append(record)
            if on_run is not None:
                on_run(record)

        (backend or SerialBackend()).run(partial(run_fault_job), jobs, done)
        order = {j.key: k for k, j in enumerate(jobs)}
        runs = pd.DataFrame(records)
        runs["_order"] = [order[FaultJob(r.fault, r.config, r.mission, r.seed, "").key] for r in runs.itertuples()]
        runs = runs.sort_values("_order").drop(columns="_order").reset_index(drop=True)
        table = summarize_faults(runs)
        write_text(root / "runs.csv", runs.drop(columns=["traceback"], errors="ignore").to_csv(
            index=False, lineterminator="\n"))
        write_text(root / "faults.csv", table.to_csv(index=False, float_format="%.4f", lineterminator="\n"))
        write_text(root / "faults.md", faults_markdown(table))
    return FaultReport(runs, table, root, time.perf_counter() - t0)
