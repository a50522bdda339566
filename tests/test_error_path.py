"""One error path: every user-caused failure of every command is one line, exit code 2, nothing damaged.

Each case runs the command in-process in a sandbox that holds a user's files, an earlier ctxnav run and
a set of broken inputs; the case asserts the exit code, that the output is exactly one line
``error: <file or option>: ...`` naming the file or option, that no traceback was printed, and that the
sandbox is byte for byte what it was (nothing deleted, nothing half-written).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.models.estimates import QualityEstimate, write_estimates
from tests.helpers import ROOM_SCENARIO, write_room_scenario

runner = CliRunner()
DWA = "dwa_v1_a0_b0"


def build_sandbox(root: Path) -> None:
    """Write the user's files, an earlier run and the broken inputs the cases refer to."""
    (root / "scen").mkdir()
    write_room_scenario(root / "scen", ROOM_SCENARIO)
    (root / "keep").mkdir()
    (root / "keep" / "thesis.txt").write_text("four years\n")
    (root / "afile").write_text("a plain file\n")
    (root / "bad.yaml").write_text("a: [1, 2\n")
    (root / "scalar.yaml").write_text("just a string\n")
    (root / "empty.yaml").write_text("")
    (root / "[red]x[").mkdir()  # a path with markup in it: "[red]x[/y].yaml"
    (root / "[red]x[/y].yaml").write_text("a: [1, 2\n")
    (root / "nav_vel0.yaml").write_text("DWAPlannerROS: {max_vel_x: 0}\n")
    (root / "nav_wobst.yaml").write_text("TebLocalPlannerROS: {weight_obstacle: 1.0e+308}\n")
    (root / "nav_nan.yaml").write_text("DWAPlannerROS: {sim_time: .nan}\n")
    (root / "nav_simtime.yaml").write_text("DWAPlannerROS: {sim_time: 1.0e+6}\n")
    (root / "nav_gran.yaml").write_text("DWAPlannerROS: {sim_granularity: 1.0e-9}\n")
    (root / "nav_samples.yaml").write_text("TebLocalPlannerROS: {max_samples: 1000000}\n")
    (root / "nav_unknown.yaml").write_text("DWAPlannerROS: {warp_drive: 1}\n")
    (root / "nav_ns.yaml").write_text("bogus_namespace: {a: 1}\n")
    (root / "robot_bad.yaml").write_text("version: 1\nname: r\nfootprint: [[0, 0], [1, 0]]\n")
    (root / "spec_bad.yaml").write_text("corridors: {instances: -1}\n")
    (root / "spec_unknown.yaml").write_text("warp: 1\n")
    (root / "configs_bad.yaml").write_text(
        "version: 1\nconfigurations:\n  c1: {planner: dwa, params: {vx_samples: 0}}\n")
    (root / "configs_teb.yaml").write_text(
        "version: 1\nconfigurations:\n  c2: {planner: teb, params: {weight_obstacle: 5000}}\n")
    (root / "bad.bag").write_bytes(b"not a bag at all")
    (root / "map_nope.yaml").write_text(  # a reconfiguration map naming a configuration that does not exist
        "version: 1\nname: m\nconfigurations: [dwa_v1_a0_b0, nope]\nplanners:\n  dwa:\n"
        "    node: /move_base/DWAPlannerROS\n    parameters: {max_vel_x: max_vel_x}\n")
    (root / "scen_missing_map.yaml").write_text(
        "version: 1\nname: x\nmap: nothere.yaml\nstart: [0, 0, 0]\ngoal: [1, 0, 0]\n")
    models = root / "models_nomodel"  # estimates but no model files: mros_qm cannot run
    models.mkdir()
    write_estimates(models / "estimates.json",
                    {DWA: QualityEstimate(DWA, 0.7, 0.9, 30.0, 4, 4),
                     "dwa_v2_a1_b0": QualityEstimate("dwa_v2_a1_b0", 0.8, 0.7, 40.0, 4, 4)}, source="test")
    broken = root / "models_broken"  # a model file that is not JSON
    broken.mkdir()
    (broken / "estimates.json").write_bytes((models / "estimates.json").read_bytes())
    (broken / f"{DWA}.json").write_text("{not json")
    (root / "models_empty").mkdir()
    nostart = root / "models_nostart"  # a knowledge base without the design the adaptive systems start with
    nostart.mkdir()
    write_estimates(nostart / "estimates.json",
                    {"dwa_v2_a1_b0": QualityEstimate("dwa_v2_a1_b0", 0.8, 0.7, 40.0, 4, 4)}, source="test")
    (root / "data_empty").mkdir()
    run = root / "earlier_run"  # an earlier ctxnav run that a failed command must leave whole
    run.mkdir()
    (run / ".ctxnav").write_text('{"kind": "run", "version": 1}\n')
    (run / "summary.json").write_text(json.dumps({"outcome": "reached", "rows": 0}) + "\n")


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Return every path under ``root`` with its bytes (None for a directory)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


S = "scen/scenario.yaml"
CASES: list[tuple[str, list[str], str]] = [
    # run: files
    ("run-missing-scenario", ["run", "nothere.yaml", "--config", DWA, "--out", "r"], "nothere.yaml: "),
    ("run-malformed-scenario", ["run", "bad.yaml", "--config", DWA, "--out", "r"], "bad.yaml: "),
    ("run-scalar-scenario", ["run", "scalar.yaml", "--config", DWA, "--out", "r"], "scalar.yaml: "),
    ("run-empty-scenario", ["run", "empty.yaml", "--config", DWA, "--out", "r"], "empty.yaml: "),
    ("run-markup-path", ["run", "[red]x[/y].yaml", "--config", DWA, "--out", "r"], "[red]x[/y].yaml: "),
    ("run-markup-out", ["run", "nothere.yaml", "--config", DWA, "--out", "[bold]o[/]"], "nothere.yaml"),
    ("run-scenario-map-missing", ["run", "scen_missing_map.yaml", "--config", DWA, "--out", "r"],
     "scen_missing_map.yaml: "),
    ("run-scenario-is-dir", ["run", "keep", "--config", DWA, "--out", "r"], "keep"),
    # run: options
    ("run-config-and-system", ["run", S, "--config", DWA, "--system", "mros", "--out", "r"], "--config/--system"),
    ("run-neither", ["run", S, "--out", "r"], "--config/--system"),
    ("run-seed-negative", ["run", S, "--config", DWA, "--seed", "-1", "--out", "r"], "--seed: "),
    ("run-seed-text", ["run", S, "--config", DWA, "--seed", "abc", "--out", "r"], "--seed: "),
    ("run-unknown-config", ["run", S, "--config", "dwa_v9", "--out", "r"], "unknown configuration 'dwa_v9'"),
    ("run-bad-system", ["run", S, "--system", "warp", "--out", "r"], "unknown system 'warp'"),
    ("run-fixed-no-config", ["run", S, "--system", "fixed:", "--out", "r"], "system 'fixed:'"),
    ("run-mros-no-models", ["run", S, "--system", "mros", "--out", "r"], "--system mros: "),
    ("run-mros-qm-no-model-files", ["run", S, "--system", "mros_qm", "--models", "models_nomodel", "--out", "r"],
     f"models_nomodel/{DWA}.json: model file does not exist"),
    ("run-mros-qm-broken-model", ["run", S, "--system", "mros_qm", "--models", "models_broken", "--out", "r"],
     f"models_broken/{DWA}.json: "),
    ("run-models-no-estimates", ["run", S, "--system", "mros", "--models", "models_empty", "--out", "r"],
     "models_empty/estimates.json"),
    ("run-delay-nan", ["run", S, "--config", DWA, "--reconfiguration-delay", "nan", "--out", "r"],
     "--reconfiguration-delay: "),
    ("run-delay-negative", ["run", S, "--config", DWA, "--reconfiguration-delay", "-1", "--out", "r"],
     "--reconfiguration-delay: "),
    ("run-executor-unknown", ["run", S, "--system", "mros", "--models", "models_nomodel", "--executor", "warp",
                              "--out", "r"], "--executor: 'warp' is not one of hot, relaunch"),
    ("run-relaunch-negative", ["run", S, "--system", "mros", "--models", "models_nomodel", "--executor", "relaunch",
                               "--relaunch-time", "-2", "--out", "r"], "--relaunch-time: "),
    ("run-reasoning-period-0", ["run", S, "--system", "mros", "--models", "models_nomodel", "--reasoning-period", "0",
                                "--out", "r"], "--reasoning-period: "),
    ("run-kb-without-start-design", ["run", S, "--system", "random", "--models", "models_nostart", "--out", "r"],
     "models_nostart/estimates.json: the knowledge base has no design 'dwa_v1_a0_b0'"),
    ("run-unknown-option", ["run", S, "--config", DWA, "--out", "r", "--frob"], "--frob: "),
    ("run-missing-out", ["run", S, "--config", DWA], "--out: is required"),
    ("run-missing-scenario-arg", ["run"], "SCENARIO: is required"),
    ("run-config-file-missing", ["run", S, "--config", DWA, "--config-file", "nope.yaml", "--out", "r"], "nope.yaml"),
    ("run-config-file-bad", ["run", S, "--config", DWA, "--config-file", "configs_bad.yaml", "--out", "r"],
     "configs_bad.yaml: "),
    ("run-config-file-teb-range", ["run", S, "--config", DWA, "--config-file", "configs_teb.yaml", "--out", "r"],
     "field 'weight_obstacle'"),
    # run: output directory
    ("run-out-user-dir", ["run", S, "--config", DWA, "--out", "keep"], "keep: holds files ctxnav did not write"),
    ("run-out-file", ["run", S, "--config", DWA, "--out", "afile"], "afile: is a file"),
    ("run-out-under-file", ["run", S, "--config", DWA, "--out", "afile/sub"], "afile/sub: "),
    ("run-out-dot", ["run", S, "--config", DWA, "--out", "."], ".: is the current directory"),
    ("run-out-root", ["run", S, "--config", DWA, "--out", "/"], "/: is the root directory"),
    ("run-out-proc", ["run", S, "--config", DWA, "--out", "/proc"], "/proc: "),
    # run: robot and nav settings
    ("run-robot-missing", ["run", S, "--config", DWA, "--robot", "nobot.yaml", "--out", "r"], "nobot.yaml"),
    ("run-robot-bad", ["run", S, "--config", DWA, "--robot", "robot_bad.yaml", "--out", "r"], "robot_bad.yaml: "),
    ("run-nav-missing", ["run", S, "--config", DWA, "--nav-settings", "nonav.yaml", "--out", "r"], "nonav.yaml: "),
    ("run-nav-malformed", ["run", S, "--config", DWA, "--nav-settings", "bad.yaml", "--out", "r"], "bad.yaml: "),
    ("run-nav-vel0", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings", "nav_vel0.yaml",
                      "--out", "r"], "nav_vel0.yaml: field 'DWAPlannerROS.max_vel_x'"),
    ("run-nav-weight-1e308", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                              "nav_wobst.yaml", "--out", "r"],
     "nav_wobst.yaml: field 'TebLocalPlannerROS.weight_obstacle'"),
    ("run-nav-nan", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                              "nav_nan.yaml", "--out", "r"],
     "nav_nan.yaml: field 'DWAPlannerROS.sim_time'"),
    ("run-nav-sim-time-1e6", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                              "nav_simtime.yaml", "--out", "r"],
     "nav_simtime.yaml: field 'DWAPlannerROS.sim_time'"),
    ("run-nav-granularity-1e-9", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                              "nav_gran.yaml", "--out", "r"],
     "nav_gran.yaml: field 'DWAPlannerROS.sim_time'"),
    ("run-nav-teb-samples", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                             "nav_samples.yaml", "--out", "r"],
     "nav_samples.yaml: field 'TebLocalPlannerROS.max_samples'"),
    ("run-nav-unknown-key", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                              "nav_unknown.yaml", "--out", "r"],
     "nav_unknown.yaml: field 'DWAPlannerROS.warp_drive'"),
    ("run-nav-unknown-namespace", ["run", S, "--config", DWA, "--nav-settings", "paper", "--nav-settings",
                              "nav_ns.yaml", "--out", "r"],
     "nav_ns.yaml: field 'bogus_namespace'"),
    # collect
    ("collect-workers-0", ["collect", "--quick", "--out", "d", "--workers", "0"], "--workers: "),
    ("collect-workers-negative", ["collect", "--quick", "--out", "d", "--workers", "-1"], "--workers: "),
    ("collect-workers-text", ["collect", "--quick", "--out", "d", "--workers", "many"], "--workers: "),
    ("collect-spec-missing", ["collect", "--spec", "nospec.yaml", "--out", "d"], "nospec.yaml: "),
    ("collect-spec-malformed", ["collect", "--spec", "bad.yaml", "--out", "d"], "bad.yaml: "),
    ("collect-spec-bad-field", ["collect", "--spec", "spec_bad.yaml", "--out", "d"],
     "spec_bad.yaml: field 'corridors.instances'"),
    ("collect-spec-unknown-field", ["collect", "--spec", "spec_unknown.yaml", "--out", "d"],
     "spec_unknown.yaml: field 'warp'"),
    ("collect-backend", ["collect", "--quick", "--out", "d", "--backend", "warp"], "unknown backend 'warp'"),
    ("collect-ray-address", ["collect", "--quick", "--out", "d", "--backend", "ray", "--address", "127.0.0.1:1"],
     "--address 127.0.0.1:1: no Ray cluster answers there"),
    ("collect-out-user-dir", ["collect", "--quick", "--out", "keep"], "keep: holds files ctxnav did not write"),
    ("collect-out-file", ["collect", "--quick", "--out", "afile"], "afile: is a file"),
    ("collect-out-run-dir", ["collect", "--quick", "--out", "earlier_run"], "earlier_run: is a ctxnav run"),
    ("collect-robot-bad", ["collect", "--quick", "--out", "d", "--robot", "robot_bad.yaml"], "robot_bad.yaml: "),
    ("collect-nav-bad", ["collect", "--quick", "--out", "d", "--nav-settings", "nav_vel0.yaml"], "nav_vel0.yaml: "),
    # analyze, train
    ("analyze-missing-data", ["analyze", "nodata", "--out", "a"], "nodata"),
    ("analyze-out-user-dir", ["analyze", "data_empty", "--out", "keep"], "keep: holds files"),
    ("train-missing-data", ["train", "nodata", "--out", "m"], "nodata"),
    ("train-empty-data", ["train", "data_empty", "--out", "m"], "data_empty"),
    ("train-features-one", ["train", "data_empty", "--out", "m", "--features", "narrowness_1m"], "--features: "),
    ("train-seed-negative", ["train", "data_empty", "--out", "m", "--seed", "-1"], "--seed: "),
    ("train-out-user-dir", ["train", "data_empty", "--out", "keep"], "keep: holds files"),
    ("train-family-unknown", ["train", "data_empty", "--out", "m", "--family", "warp"], "--family: 'warp' is not one"),
    ("train-analysis-missing", ["train", "data_empty", "--out", "m", "--analysis", "noanalysis"], "noanalysis"),
    # experiment, reproduce
    ("experiment-models-missing", ["experiment", "--models", "nomodels", "--out", "e"], "nomodels: "),
    ("experiment-models-no-model-files", ["experiment", "--models", "models_nomodel", "--out", "e"],
     f"models_nomodel/{DWA}.json"),
    ("experiment-runs-0", ["experiment", "--models", "models_nomodel", "--out", "e", "--runs", "0"], "--runs: "),
    ("experiment-workers-0", ["experiment", "--models", "models_nomodel", "--out", "e", "--workers", "0"],
     "--workers: "),
    ("experiment-delay-inf", ["experiment", "--models", "models_nomodel", "--out", "e",
                              "--reconfiguration-delay", "inf"], "--reconfiguration-delay: "),
    ("experiment-out-user-dir", ["experiment", "--models", "models_nomodel", "--out", "keep",
                                 "--allow-partial-models"], "keep: holds files"),
    ("experiment-backend", ["experiment", "--models", "models_nomodel", "--out", "e", "--backend", "warp"],
     "unknown backend 'warp'"),
    ("experiment-nav-bad", ["experiment", "--models", "models_nomodel", "--out", "e", "--nav-settings",
                            "nav_wobst.yaml"], "nav_wobst.yaml: "),
    ("experiment-protocol-unknown", ["experiment", "--models", "models_nomodel", "--out", "e", "--protocol", "warp"],
     "--protocol: 'warp' is not one of paper, seeded"),
    ("experiment-relaunch-negative", ["experiment", "--models", "models_nomodel", "--out", "e", "--protocol",
                                      "paper", "--relaunch-time", "-1"], "--relaunch-time: "),
    ("experiment-paper-one-run", ["experiment", "--models", "models_nomodel", "--out", "e", "--protocol", "paper",
                                  "--runs", "1"], "--runs: the paper protocol averages runs 1-0"),
    ("experiment-kb-without-start-design", ["experiment", "--models", "models_nostart", "--out", "e"],
     "models_nostart/estimates.json: the knowledge base has no design 'dwa_v1_a0_b0'"),
    ("experiment-system-unknown", ["experiment", "--models", "models_nomodel", "--out", "e", "--systems",
                                   "mros,warp"], "unknown system 'warp'"),
    ("reproduce-relaunch-negative", ["reproduce", "--quick", "--out", "p", "--relaunch-time", "-0.5"],
     "--relaunch-time: "),
    ("reproduce-workers-0", ["reproduce", "--quick", "--out", "p", "--workers", "0"], "--workers: "),
    ("reproduce-out-dot", ["reproduce", "--quick", "--out", "."], ".: is the current directory"),
    ("reproduce-out-user-dir", ["reproduce", "--quick", "--out", "keep"], "keep: holds files"),
    ("reproduce-robot-bad", ["reproduce", "--quick", "--out", "p", "--robot", "robot_bad.yaml"], "robot_bad.yaml: "),
    # evaluate
    ("evaluate-configs", ["evaluate", "--out", "v", "--configs", "warp"], "--configs"),
    ("evaluate-seeds", ["evaluate", "--out", "v", "--seeds", "x-y"], "--seeds"),
    ("evaluate-scenarios", ["evaluate", "--out", "v", "--scenarios", "nowhere.yaml"], "nowhere.yaml"),
    ("evaluate-out-user-dir", ["evaluate", "--out", "keep", "--configs", DWA, "--seeds", "0"], "keep: "),
    ("evaluate-backend", ["evaluate", "--out", "v", "--configs", DWA, "--seeds", "0", "--backend", "warp"],
     "--backend"),
    ("evaluate-robot-bad", ["evaluate", "--out", "v", "--robot", "robot_bad.yaml"], "robot_bad.yaml: "),
    # observe-bag
    ("bag-missing", ["observe-bag", "nothere.bag", "--out", "o.parquet"], "nothere.bag"),
    ("bag-corrupt", ["observe-bag", "bad.bag", "--out", "o.parquet"], "bad.bag"),
    ("bag-a-max-negative", ["observe-bag", "bad.bag", "--out", "o.parquet", "--a-max", "-1"], "--a-max: "),
    ("bag-a-max-inf", ["observe-bag", "bad.bag", "--out", "o.parquet", "--a-max", "inf"], "--a-max: "),
    ("bag-v-max-zero", ["observe-bag", "bad.bag", "--out", "o.parquet", "--v-max", "0"], "--v-max: "),
    ("bag-robot-bad", ["observe-bag", "bad.bag", "--out", "o.parquet", "--robot", "robot_bad.yaml"],
     "robot_bad.yaml: "),
    # ros1 / ros2 transports: every option is refused before any ROS import
    ("ros1-node-map-unknown-config", ["ros1", "node", "--system", f"fixed:{DWA}", "--map-file", "map_nope.yaml"],
     "map_nope.yaml: "),
    ("ros1-node-map-missing", ["ros1", "node", "--system", f"fixed:{DWA}", "--map-file", "nomap.yaml"],
     "nomap.yaml"),
    ("ros1-node-mros-no-models", ["ros1", "node", "--system", "mros"], "--system mros"),
    ("ros1-node-out-user-dir", ["ros1", "node", "--system", f"fixed:{DWA}", "--out", "keep"],
     "keep: output directory exists and is not empty"),
    ("ros1-sim-unknown-config", ["ros1", "sim", S, "--config", "dwa_v9"], "unknown configuration 'dwa_v9'"),
    ("ros1-sim-record-exists", ["ros1", "sim", S, "--config", DWA, "--record", "afile"],
     "afile: --record: exists already"),
    ("ros1-sim-out-user-dir", ["ros1", "sim", S, "--config", DWA, "--out", "keep"], "keep: holds files"),
    ("ros2-sim-record-exists", ["ros2", "sim", S, "--config", DWA, "--record", "afile"],
     "afile: --record: exists already"),
    ("ros2-node-out-user-dir", ["ros2", "node", "--system", f"fixed:{DWA}", "--out", "keep"],
     "keep: output directory exists and is not empty"),
    # scenario, robots, configs, bench, top level
    ("scenario-store-mission", ["scenario", "store", "--mission", "4", "--out", "s"], "--mission: "),
    ("scenario-corridor-width", ["scenario", "corridor", "--width", "0", "--clutter", "4", "--out", "c"], "--width"),
    ("scenario-show-missing", ["scenario", "show", "nothere.yaml", "--out", "x.png"], "nothere.yaml: "),
    ("scenario-show-map-missing", ["scenario", "show", "scen_missing_map.yaml", "--out", "x.png"],
     "scen_missing_map.yaml: field 'map'"),
    ("robots-missing", ["robots", "nobot.yaml"], "nobot.yaml"),
    ("robots-bad", ["robots", "robot_bad.yaml"], "robot_bad.yaml: "),
    ("configs-file-missing", ["configs", "--file", "nope.yaml"], "nope.yaml: "),
    ("configs-file-bad", ["configs", "--file", "configs_bad.yaml"], "configs_bad.yaml: configuration 'c1'"),
    ("bench-unknown", ["bench", "warp"], "unknown benchmark 'warp'"),
    ("bench-unknown-option", ["bench", "--frob"], "--frob: "),
    ("unknown-command", ["warp"], "No such command 'warp'"),
]


@pytest.fixture(scope="module")
def sandbox_template(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("template")
    build_sandbox(root)
    return root


def test_there_are_at_least_sixty_cases():
    assert len(CASES) >= 60
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize(("args", "where"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_user_error_is_one_line_exit_2_and_damages_nothing(tmp_path, monkeypatch, sandbox_template, args, where):
    import shutil

    from ctxnav.data import backends

    class NoJobs:
        def run(self, fn, jobs, on_done):
            raise AssertionError("a command that should have failed ran jobs")

    real = backends.make_backend

    def no_jobs_backend(*a, **k):
        real(*a, **k)  # a bad --backend still fails here
        return NoJobs()

    monkeypatch.setattr(backends, "make_backend", no_jobs_backend)
    root = tmp_path / "s"
    shutil.copytree(sandbox_template, root)
    monkeypatch.chdir(root)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    before = snapshot(root)
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: "), result.output
    assert where in lines[0], result.output
    assert lines[0].endswith(")"), result.output  # ... (what to do)
    assert snapshot(root) == before  # nothing deleted, nothing half-written


def test_an_internal_bug_keeps_its_traceback(tmp_path, monkeypatch):
    from ctxnav.nav import configs

    def broken(*a, **k):
        raise RuntimeError("an internal bug")

    monkeypatch.setattr(configs, "load_configurations", broken)
    result = runner.invoke(app, ["configs"])
    assert result.exit_code == 1
    assert isinstance(result.exception, RuntimeError)


def test_a_full_disk_is_one_line_exit_2(tmp_path, monkeypatch):
    import errno

    from ctxnav.nav import configs

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "out.json"))

    monkeypatch.setattr(configs, "load_configurations", full)
    result = runner.invoke(app, ["configs"])
    assert result.exit_code == 2
    assert result.output.strip() == (f"error: {tmp_path / 'out.json'}: No space left on device (free space or "
                                     f"choose a writable location, then rerun: it resumes)")


def test_markup_in_a_path_prints_literally_from_a_real_process(tmp_path):
    (tmp_path / "[red]x[").mkdir()
    (tmp_path / "[red]x[/y].yaml").write_text("a: [1, 2\n")
    done = subprocess.run([sys.executable, "-m", "ctxnav.cli", "scenario", "show", "[red]x[/y].yaml", "--out",
                           "x.png"], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src"), "PATH": "/usr/bin:/bin",
                               "HOME": str(tmp_path)})
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    assert done.stderr.startswith("error: [red]x[/y].yaml: malformed YAML"), done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
