"""Data-collection campaigns: every configuration through a matrix of environments, resumable and parallel.

Layout of a campaign directory::

    DATA_DIR/manifest.json                       what was asked, versions, seeds, what is done
    DATA_DIR/scenarios/<env_type>/scenario.yaml  the generated scenarios (+ map)
    DATA_DIR/runs/<run_id>/timeseries.parquet    one time series per run
    DATA_DIR/runs/<run_id>/summary.json          written last: its presence marks a finished run
    DATA_DIR/failures/<run_id>.json              runs that raised, with the error

A run is written in ``runs/.<run_id>.partial`` and renamed when complete, so a killed campaign never
leaves a half-written run where data is read from; the same command resumes it.
"""

from __future__ import annotations

import json
import os
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import pyarrow.parquet as pq
from pydantic import BaseModel, ConfigDict, Field

from ctxnav.data.errors import DatasetError
from ctxnav.data.rundir import SUMMARY, TIMESERIES, resolve_stack, write_json_atomic
from ctxnav.errors import WriteError
from ctxnav.validation import load_yaml_model

MANIFEST = "manifest.json"
RUNS = "runs"
FAILURES = "failures"
SCENARIOS = "scenarios"


class CorridorMatrix(BaseModel):
    """The training corridors: widths × clutters × instances."""

    model_config = ConfigDict(extra="forbid")

    widths: list[float] = Field(default_factory=lambda: [4.0, 3.0], min_length=1)
    clutters: list[float] = Field(default_factory=lambda: [8.0, 4.0], min_length=1)
    instances: int = Field(default=5, ge=0)


class StoreMatrix(BaseModel):
    """The validation runs in the store: missions × seeds."""

    model_config = ConfigDict(extra="forbid")

    missions: list[Literal[1, 2, 3]] = Field(default_factory=lambda: [1, 2, 3])
    seeds: int = Field(default=2, ge=0)


class CampaignSpec(BaseModel):
    """What a campaign runs (the YAML a user may give with ``--spec``)."""

    model_config = ConfigDict(extra="forbid")

    version: Literal[1] = 1
    configs: list[str] | None = None  # None: every known configuration
    corridors: CorridorMatrix = Field(default_factory=CorridorMatrix)
    store: StoreMatrix = Field(default_factory=StoreMatrix)
    seed: int = 0
    config_files: list[str] = Field(default_factory=list)
    robot: str | None = None  # a packaged robot's name or a robot YAML (None: the Boxer)
    nav_settings: list[str] = Field(default_factory=list)  # nav-stack YAMLs merged in order (none: paper.yaml)


def quick_spec() -> CampaignSpec:
    """Return the reduced matrix of ``--quick`` (demo and CI): 2 instances per corridor type, 1 store seed."""
    return CampaignSpec(corridors=CorridorMatrix(instances=2), store=StoreMatrix(seeds=1))


def load_spec(path: str | Path) -> CampaignSpec:
    """Load a campaign spec YAML.

    Raises:
        DatasetError: unreadable file or a bad field (named).
    """
    return load_yaml_model(path, CampaignSpec, DatasetError, what="campaign spec",
                           mapping_hint="of campaign fields (configs, corridors, store, ...)", allow_empty=True)


@dataclass(frozen=True, slots=True)
class Job:
    """One run of a campaign, keyed by (config, env_type, instance, seed)."""

    config: str
    env_type: str
    instance: int
    seed: int
    scenario_path: str
    robot: str | None = None
    nav_settings: tuple[str, ...] = ()
    fingerprint: str = ""  # digest of the run's inputs; a finished run with another digest is run again

    @property
    def run_id(self) -> str:
        """Directory name of the run."""
        return f"{self.env_type}__i{self.instance}__s{self.seed}__{self.config}"

    def keys(self) -> dict[str, Any]:
        """Return the run keys stored in the summary."""
        return {"config": self.config, "env_type": self.env_type, "instance": self.instance, "seed": self.seed}


def _ensure_scenario_dir(directory: Path, write: Callable[[Path], Any]) -> Path:
    """Return ``directory/scenario.yaml``; if missing, ``write`` the scenario and its map into a hidden partial
    sibling first and rename it into place, so an interrupted or failed write never leaves half a scenario.

    Raises:
        WriteError: the files cannot be written (the partial directory is removed).
    """
    import shutil

    path = directory / "scenario.yaml"
    if path.exists():
        return path
    partial = directory.with_name(f".{directory.name}.partial")
    shutil.rmtree(partial, ignore_errors=True)
    try:
        directory.parent.mkdir(parents=True, exist_ok=True)
        write(partial)
        if directory.exists():  # an incomplete scenario directory of an older ctxnav: ours, without scenario.yaml
            shutil.rmtree(directory)
        os.replace(partial, directory)
    except OSError as err:
        shutil.rmtree(partial, ignore_errors=True)
        raise WriteError(f"{directory}: cannot write the scenario ({err.strerror or err}) (free space or choose a "
                         f"writable location; a rerun resumes)") from err
    return path


def ensure_corridor_scenario(data_dir: Path, width_m: float, clutter_m2: float) -> Path:
    """Return ``scenarios/<env_type>/scenario.yaml`` of a training corridor, writing it (and its map) if missing."""
    from ctxnav.world.corridor import corridor_env_type, write_corridor

    directory = data_dir / SCENARIOS / corridor_env_type(width_m, clutter_m2)
    return _ensure_scenario_dir(directory, lambda d: write_corridor(d, width_m, clutter_m2))


def ensure_store_scenario(data_dir: Path, mission: int) -> Path:
    """Return ``scenarios/store_m<mission>/scenario.yaml``, writing it (and the store map) if missing."""
    from ctxnav.world.store import write_store

    return _ensure_scenario_dir(data_dir / SCENARIOS / f"store_m{mission}", lambda d: write_store(d, mission))


def fingerprint_jobs(jobs: Sequence[Job], configurations: Any) -> list[Job]:
    """Return the jobs with the digest of their inputs: configuration, robot, nav settings, scenario, seed."""
    from dataclasses import replace

    from ctxnav.data.rundir import file_digest, inputs_fingerprint

    out = []
    scenario_digests: dict[str, str] = {}
    for job in jobs:
        robot, nav = resolve_stack(job.robot, job.nav_settings)
        cfg = configurations[job.config]
        if job.scenario_path not in scenario_digests:
            scenario = Path(job.scenario_path)
            scenario_digests[job.scenario_path] = file_digest(scenario, *sorted(scenario.parent.glob("map.*")))
        out.append(replace(job, fingerprint=inputs_fingerprint(
            cfg.planner, dict(cfg.params), robot.model_dump(mode="json"), repr(nav),
            scenario_digests[job.scenario_path], job.seed)))
    return out


def plan_jobs(spec: CampaignSpec, data_dir: Path, config_names: Sequence[str]) -> list[Job]:
    """Write the campaign's scenarios and return its jobs in a fixed order."""
    from ctxnav.world.corridor import corridor_env_type

    jobs: list[Job] = []
    stack = (spec.robot, tuple(spec.nav_settings))
    for w in spec.corridors.widths:
        for c in spec.corridors.clutters:
            env = corridor_env_type(w, c)
            path = ensure_corridor_scenario(data_dir, w, c)
            for i in range(spec.corridors.instances):
                # every configuration meets the same obstacle layout of an instance
                seed = spec.seed + 1000 * i + 1
                jobs += [Job(name, env, i, seed, str(path), *stack) for name in config_names]
    for m in spec.store.missions:
        env = f"store_m{m}"
        path = ensure_store_scenario(data_dir, m)
        for i in range(spec.store.seeds):
            seed = spec.seed + 1000 * i + 7
            jobs += [Job(name, env, i, seed, str(path), *stack) for name in config_names]
    return jobs


def run_is_complete(run_dir: Path, fingerprint: str | None = None) -> bool:
    """Return whether a run directory holds a readable summary and a Parquet file with its row count.

    With ``fingerprint``, a summary that records another inputs fingerprint is not reused (runs written
    before fingerprints existed, without one, are).

    Raises:
        DatasetError: the directory exists but a file is corrupt, or it was made with other inputs (the
            caller reports and re-runs it).
    """
    summary_path = run_dir / SUMMARY
    if not summary_path.exists():
        return False
    try:
        summary = json.loads(summary_path.read_text())
        rows = pq.read_metadata(run_dir / TIMESERIES).num_rows
    except (OSError, ValueError) as err:
        raise DatasetError(f"{run_dir}: corrupt run ({type(err).__name__}: {err})") from err
    if summary.get("rows") not in (None, rows):
        raise DatasetError(f"{run_dir}: {TIMESERIES} has {rows} rows, summary says {summary.get('rows')}")
    recorded = summary.get("inputs_fingerprint")
    if fingerprint and recorded not in (None, fingerprint):
        raise DatasetError(f"{run_dir}: made with other inputs (configuration, robot, nav settings, scenario or "
                           f"models changed)")
    return True


def execute_job(job: Job, data_dir: str) -> dict[str, Any]:
    """Run one job into ``runs/<run_id>`` (via a partial directory); never raises, returns a status record."""
    from ctxnav.data.rundir import RunRequest, execute_run_into

    root = Path(data_dir)
    try:
        scenario = cached_scenario(job.scenario_path)
        robot, nav = resolve_stack(job.robot, job.nav_settings)
        summary = execute_run_into(RunRequest(scenario=scenario, config=job.config, seed=job.seed, keys=job.keys(),
                                              robot=robot, nav_settings=nav, fingerprint=job.fingerprint or None),
                                   root / RUNS / job.run_id, configurations=_cached_configurations(root),
                                   figure=False)
        (root / FAILURES / f"{job.run_id}.json").unlink(missing_ok=True)
        return {"run_id": job.run_id, "ok": True, "outcome": summary["outcome"]}
    except WriteError:  # a full or read-only disk fails every later run too: stop the campaign
        raise
    except Exception as err:  # a failing run is recorded and the campaign goes on
        return record_failure(root, job.run_id, err, job.keys())


def record_failure(root: Path, run_id: str, err: Exception, keys: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write ``failures/<run_id>.json`` with the error and traceback; return the status record."""
    record = {**(keys or {}), "run_id": run_id, "error": f"{type(err).__name__}: {err}",
              "traceback": traceback.format_exc()}
    (root / FAILURES).mkdir(parents=True, exist_ok=True)
    write_json_atomic(record, root / FAILURES / f"{run_id}.json")
    return {"run_id": run_id, "ok": False, "error": record["error"]}


@lru_cache(maxsize=32)
def cached_scenario(path: str) -> Any:
    """Load a scenario once per worker process (workers run many jobs on the same few scenarios)."""
    from ctxnav.world.scenario import load_scenario

    return load_scenario(path)


@lru_cache(maxsize=4)
def _cached_configurations(root: Path) -> Any:
    """Load the campaign's configurations (package data + the spec's files) once per worker process."""
    from ctxnav.nav.configs import load_configurations

    manifest = json.loads((root / MANIFEST).read_text())
    return load_configurations(manifest["spec"].get("config_files", []))


@dataclass(frozen=True)
class CampaignReport:
    """What a campaign call did."""

    total: int
    skipped: int
    ran: int
    failed: int
    corrupt: list[str]
    failures: list[dict[str, Any]]
    wall_time_s: float


def pending_jobs(jobs: Iterable[Job], data_dir: Path, warn: Callable[[str], None]) -> tuple[list[Job], list[str]]:
    """Return the jobs without a complete run (corrupt runs are reported and re-run).

    A corrupt run stays until its new run replaces it (``execute_run_into``), so nothing is deleted here.
    """
    todo: list[Job] = []
    corrupt: list[str] = []
    for job in jobs:
        run_dir = data_dir / RUNS / job.run_id
        try:
            done = run_is_complete(run_dir, job.fingerprint or None)
        except DatasetError as err:
            warn(f"{err}; it will be run again")
            corrupt.append(job.run_id)
            done = False
        if not done:
            todo.append(job)
    return todo, corrupt


def versions() -> dict[str, str]:
    """Return the versions of the packages that shape the data."""
    import importlib.metadata as md

    out = {}
    for name in ("ctxnav", "numpy", "numba", "scipy", "pandas", "pyarrow"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "unknown"
    return out


def write_manifest(data_dir: Path, spec: CampaignSpec, jobs: Sequence[Job], status: dict[str, Any]) -> None:
    """Write the campaign manifest atomically."""
    manifest = {
        "format": "ctxnav-campaign/1",
        "spec": spec.model_dump(mode="json"),
        "versions": versions(),
        "jobs": [{**asdict(j), "run_id": j.run_id} for j in jobs],
        "status": status,
    }
    for job in manifest["jobs"]:
        job["scenario_path"] = os.path.relpath(job["scenario_path"], data_dir)
    write_json_atomic(manifest, data_dir / MANIFEST)


def check_resumable(data_dir: Path, spec: CampaignSpec) -> None:
    """Refuse to mix two different campaigns in one directory.

    Raises:
        DatasetError: the directory holds a campaign with another spec.
    """
    path = data_dir / MANIFEST
    if not path.exists():
        return
    try:
        existing = json.loads(path.read_text())["spec"]
    except (OSError, ValueError, KeyError) as err:
        raise DatasetError(f"{path}: corrupt campaign manifest") from err
    if existing != spec.model_dump(mode="json"):
        raise DatasetError(f"{path}: this directory holds a campaign with another spec; use a new --out")
