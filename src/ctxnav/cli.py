"""The ``ctxnav`` command line: every pipeline stage is one command."""

from __future__ import annotations

import errno
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Column, Table
from rich.text import Text
from typer.core import TyperGroup, TyperOption

from ctxnav.errors import CtxnavError, OptionError, with_advice

try:  # typer 0.2x parses with its own copy of click
    from typer._click import exceptions as click_errors
except ImportError:  # pragma: no cover - older typer on the real click
    import click.exceptions as click_errors  # type: ignore[no-redef]

console = Console(soft_wrap=True)
err_console = Console(stderr=True, soft_wrap=True)


def finite_at_least(low: float, *, strict: bool = False, unit: str = "") -> Callable[[float | None], float | None]:
    """Return an option callback that accepts finite numbers ``>= low`` (``> low`` when ``strict``)."""

    def check(value: float | None) -> float | None:
        if value is None:
            return value
        bound = f"> {low:g}" if strict else f">= {low:g}"
        if not math.isfinite(value) or value < low or (strict and value == low):
            raise typer.BadParameter(f"{value!r} is not a finite number {bound}{unit}")
        return value

    return check


def one_of(*choices: str) -> Callable[[str | None], str | None]:
    """Return an option callback that accepts only one of ``choices``."""

    def check(value: str | None) -> str | None:
        if value is not None and value not in choices:
            raise typer.BadParameter(f"{value!r} is not one of {', '.join(choices)}")
        return value

    return check


ObserverModeOption = Annotated[str, typer.Option(
    "--observer-mode", callback=one_of("paper", "exact"),
    help="what the safety, narrowness and density columns hold: paper (the paper's observers) or exact (REP 117, "
         "exact footprint); the exact values are always in the *_exact columns")]
WorkersOption = Annotated[int | None, typer.Option(
    "--workers", min=1, help="parallel workers (default: all cores; lowered to the cores and memory available)")]
PartialModelsOption = Annotated[bool, typer.Option(
    "--allow-partial-models", help="mros_qm: a model file that does not load is a warning, its design runs on its "
                                   "static estimate (the summary names it); default: an error")]
RobotOption = Annotated[str | None, typer.Option(
    "--robot", help="a packaged robot's name or a robot YAML (default: the Boxer; see ctxnav robots)")]
NavSettingsOption = Annotated[list[str] | None, typer.Option(
    "--nav-settings", help="nav-stack YAML in ROS namespaces, FILE or FILE@NAMESPACE; repeatable, merged in order "
                           "over ROS's defaults (default: the packaged 'paper'; name it first to change only a few "
                           "values)")]


def _option_name(param: Any, hint: str | None) -> str:
    """Return how the user spells a parameter: its long option, or the argument's name."""
    if param is not None:
        opts = [o for o in getattr(param, "opts", ()) if o.startswith("--")] or list(getattr(param, "opts", ()))
        if opts and isinstance(param, TyperOption):
            return max(opts, key=len)
        return str(getattr(param, "name", None) or hint or "argument").upper()
    return (hint or "option").strip("'\"")


def usage_error_line(err: click_errors.UsageError) -> str:
    """Return the one-line message of a command-line usage error (bad value, missing or unknown option)."""
    command = err.ctx.command_path if err.ctx is not None else "ctxnav"
    todo = f"see '{command} --help'"
    if isinstance(err, click_errors.MissingParameter):
        name = _option_name(err.param, err.param_hint if isinstance(err.param_hint, str) else None)
        return f"{name}: is required ({todo})"
    if isinstance(err, click_errors.BadParameter):
        name = _option_name(err.param, err.param_hint if isinstance(err.param_hint, str) else None)
        what = err.message.rstrip(".")
        return f"{name}: {what[:1].lower() + what[1:]} ({todo})"
    if isinstance(err, click_errors.NoSuchOption):
        near = f"; did you mean {', '.join(err.possibilities)}?" if err.possibilities else ""
        return f"{err.option_name}: no such option for '{command}'{near} ({todo})"
    return f"{command}: {err.message.rstrip('.')} ({todo})"


def print_error(message: str) -> None:
    """Print ``error: <message>`` as one line on stderr; the message is text, never rich markup."""
    err_console.print(Text.assemble(("error:", "bold red"), " ", with_advice(message)), soft_wrap=True,
                      highlight=False)


def warn(message: str) -> None:
    """Print ``warning: <message>`` on stderr (text, never markup)."""
    err_console.print(Text.assemble(("warning:", "yellow"), " ", message), soft_wrap=True, highlight=False)


def user_oserror_line(err: OSError) -> str | None:
    """Return the one-line message of an OS error the environment caused (disk full, read-only, no access)."""
    if err.errno not in _ENVIRONMENT_ERRNOS:
        return None
    where = err.filename if err.filename is not None else "output"
    return f"{where}: {err.strerror or err} (free space or choose a writable location, then rerun: it resumes)"


_ENVIRONMENT_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO,
                                 errno.EMFILE, errno.ENFILE, errno.EFBIG})


class CtxnavGroup(TyperGroup):
    """The command group: every user-caused failure ends here as one line on stderr and exit code 2."""

    def main(self, args: Any = None, prog_name: str | None = None, complete_var: str | None = None,
             standalone_mode: bool = True, **extra: Any) -> Any:
        """Run a command; print a ``CtxnavError``, a usage error or an environment OSError as one line, exit 2."""
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click_errors.NoArgsIsHelpError:
            rv = 2  # the help was printed when the error was made
        except click_errors.UsageError as err:
            print_error(usage_error_line(err))
            rv = 2
        except CtxnavError as err:
            print_error(str(err))
            rv = 2
        except typer.Abort:
            rv = 130
        except OSError as err:
            line = user_oserror_line(err)
            if line is None:
                raise
            print_error(line)
            rv = 2
        code = rv if isinstance(rv, int) else 0
        if code == 130:  # typer turns Ctrl-C into exit code 130
            print_error("interrupted (rerun the same command to resume where it stopped)")
        if standalone_mode:
            sys.exit(code)
        return code


app = typer.Typer(cls=CtxnavGroup, help="Context-based, self-adaptive navigation of ground mobile robots.",
                  no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)
scenario_app = typer.Typer(help="Generate and draw scenarios.", no_args_is_help=True)
app.add_typer(scenario_app, name="scenario")
live_app = typer.Typer(help="The live core: observers and MAPE-K loop on timestamped robot inputs.",
                       no_args_is_help=True)
app.add_typer(live_app, name="live")
ros2_app = typer.Typer(help="ROS 2 transport (needs the ros2 extra): the live node next to Nav2, the simulator "
                            "as a ROS 2 robot.", no_args_is_help=True)
app.add_typer(ros2_app, name="ros2")
ros1_app = typer.Typer(help="ROS 1 transport (needs Debian's ROS 1 packages or a ROS 1 distribution): the live node "
                            "next to move_base, the simulator as a ROS 1 robot.", no_args_is_help=True)
app.add_typer(ros1_app, name="ros1")


@scenario_app.command("corridor")
def scenario_corridor(
    width: Annotated[float, typer.Option("--width", help="corridor width w in metres (paper: 4, 3, 2)")],
    clutter: Annotated[float, typer.Option("--clutter", help="C: square metres per obstacle (paper: 8, 4)")],
    out: Annotated[Path, typer.Option("--out", help="output directory")],
    seed: Annotated[int, typer.Option("--seed", help="instance seed (obstacles are drawn from it at run time)")] = 0,
) -> None:
    """Write the paper's training corridor: 21 m of shelves, int(w·21/C) obstacles."""
    from ctxnav.world.corridor import check_corridor, write_corridor

    check_corridor(width, clutter)
    path = write_corridor(out, width, clutter, instance=seed)
    console.print(f"wrote [bold]{escape(str(path))}[/] (+ map.yaml, map.pgm)")


@scenario_app.command("store")
def scenario_store(
    mission: Annotated[int, typer.Option("--mission", min=1, max=3, help="1: Area1, 2: Area2, 3: both")],
    out: Annotated[Path, typer.Option("--out", help="output directory")],
    seed: Annotated[int, typer.Option("--seed", help="kept for symmetry; obstacles are drawn at run time")] = 0,
) -> None:
    """Write a store mission of the synthetic supermarket."""
    from ctxnav.world.store import write_store

    path = write_store(out, mission)
    console.print(f"wrote [bold]{escape(str(path))}[/] (+ map.yaml, map.pgm)")


@scenario_app.command("import-sdf")
def scenario_import_sdf(
    world: Annotated[Path, typer.Argument(help="Gazebo .world / SDF world file")],
    out: Annotated[Path, typer.Option("--out", help="output directory (scenario.yaml, map.yaml, map.pgm)")],
    start: Annotated[str | None, typer.Option("--start", help="x,y,yaw in metres and radians (default: left of "
                                                              "the obstacles)")] = None,
    goal: Annotated[str | None, typer.Option("--goal", help="x,y,yaw (default: right of the obstacles)")] = None,
    resolution: Annotated[float, typer.Option("--resolution", help="map cell size in metres")] = 0.05,
    slice_z: Annotated[float, typer.Option("--slice-z", help="height of the lidar's scan plane in metres: "
                                                             "geometry that does not cross it is skipped")] = 0.3,
    static: Annotated[bool, typer.Option("--static", help="draw the obstacles into the map (known to the "
                                                          "planner) instead of sensing them")] = False,
    timeout: Annotated[float, typer.Option("--timeout", help="mission timeout in seconds")] = 180.0,
) -> None:
    """Turn a Gazebo world's static cylinders, boxes and spheres into a map and a version 2 scenario."""
    from ctxnav.world.sdf import import_sdf

    path, imported = import_sdf(world, out, start=start, goal=goal, resolution_m=resolution, slice_z_m=slice_z,
                                static=static, timeout_s=timeout)
    console.print(f"wrote [bold]{escape(str(path))}[/] (+ map.yaml, map.pgm): {imported.report()}", highlight=False)


@scenario_app.command("field")
def scenario_field(
    out: Annotated[Path, typer.Option("--out", help="output directory: one field_NNN/ folder per world")],
    count: Annotated[int, typer.Option("--count", help="number of worlds")] = 20,
    seed: Annotated[int, typer.Option("--seed", help="seed of the cylinder layouts")] = 0,
    obstacles: Annotated[int, typer.Option("--obstacles", help="cylinders per world")] = 25,
    length: Annotated[float, typer.Option("--length", help="field length in metres")] = 10.0,
    width: Annotated[float, typer.Option("--width", help="field width between the walls in metres")] = 5.0,
    radius: Annotated[str, typer.Option("--radius", help="MIN,MAX cylinder radius in metres")] = "0.1,0.25",
) -> None:
    """Write fields of fixed cylinders between two walls (a batch of worlds for ctxnav evaluate)."""
    from ctxnav.world.errors import ScenarioError
    from ctxnav.world.field import write_fields

    try:
        lo, hi = (float(v) for v in radius.split(","))
    except ValueError:
        raise ScenarioError(f"--radius: {radius!r} is not MIN,MAX (two numbers in metres)") from None
    paths = write_fields(out, count, seed=seed, length_m=length, width_m=width, obstacles=obstacles,
                         radius_m=(lo, hi))
    shown = escape(str(out))
    console.print(f"wrote {len(paths)} worlds into [bold]{shown}[/] (evaluate them with --scenarios {shown})")


@scenario_app.command("show")
def scenario_show(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML")],
    out: Annotated[Path, typer.Option("--out", help="PNG to write")],
    seed: Annotated[int, typer.Option("--seed", help="seed of the obstacle draw to show")] = 0,
) -> None:
    """Draw map, spawn areas, obstacles (drawn from --seed), start and goal."""
    import numpy as np

    from ctxnav.world.plot import save_scenario_figure
    from ctxnav.world.scenario import load_scenario

    sc = load_scenario(scenario)
    layout_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    obstacles = sc.spawn_obstacles(layout_rng)
    save_scenario_figure(sc, out, obstacles, title=f"{sc.name} (seed {seed})")
    console.print(f"wrote [bold]{escape(str(out))}[/] ({len(obstacles)} obstacles)")


@app.command("configs")
def configs(
    extra: Annotated[list[Path] | None, typer.Option("--file", help="extra configuration YAML (repeatable)")] = None,
) -> None:
    """List the local-planner configurations (package data plus --file)."""
    from ctxnav.nav.configs import load_configurations

    table = Table("name", "planner", "parameters")
    for name, cfg in sorted(load_configurations(extra or ()).items()):
        params = ", ".join(f"{k}={v}" for k, v in sorted(cfg.params.items()))
        table.add_row(name, cfg.planner, params)
    console.print(table)


@app.command("robots")
def robots(
    robot: Annotated[str | None, typer.Argument(help="a packaged robot's name or a robot YAML to show")] = None,
) -> None:
    """List the packaged robot descriptions, or show one (footprint, lidar, limits)."""
    from ctxnav.world.robot import DEFAULT_ROBOT, packaged_robots, resolve_robot

    if robot is not None:
        console.print_json(resolve_robot(robot).model_dump_json())
        return
    table = Table("name", "footprint (m)", "lidar", "max_vel_x", "description")
    for name in packaged_robots():
        r = resolve_robot(name)
        fp = r.polygon
        lidar = f"{r.lidar.beams} beams at ({r.lidar.pose[0]:g}, {r.lidar.pose[1]:g})"
        table.add_row(name + (" (default)" if name == DEFAULT_ROBOT else ""),
                      f"{fp.length_m:.3f} × {fp.width_m:.3f}, x {fp.min_x:g}…{fp.max_x:g}", lidar,
                      f"{r.limits.max_vel_x:g}", r.description)
    console.print(table)


ExecutorOption = Annotated[str, typer.Option(
    "--executor", callback=one_of("hot", "relaunch"),
    help="how a switch is executed: hot (the planner swapped in the running move_base) or relaunch (move_base "
         "restarted as the paper's MROS did: robot held, fresh planner and costmaps)")]
RelaunchOption = Annotated[float | None, typer.Option(
    "--relaunch-time", callback=finite_at_least(0.0, unit=" s"),
    help="seconds the robot is held per relaunch (default 2: the relaunch script's fixed sleep)")]
ProtocolOption = Annotated[str, typer.Option(
    "--protocol", callback=one_of("paper", "seeded"),
    help="paper: one layout per mission for every system and run, 5 runs (1-4 averaged), relaunch executor, "
         "0.6 s reasoning, paper-family models; seeded: run k on seed 100+k, every run averaged, hot swap, 1 s "
         "reasoning (docs/protocol.md)")]


@app.command("run")
def run(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML")],
    out: Annotated[Path, typer.Option("--out", help="run directory to write")],
    config: Annotated[str | None, typer.Option("--config", help="local-planner configuration name")] = None,
    system: Annotated[str | None, typer.Option("--system", help="fixed:<config> | mros | mros_qm | random | "
                                                                "oracle")] = None,
    models: Annotated[Path | None, typer.Option("--models", help="models directory (estimates, models)")] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, help="seed of obstacles and sensor noise")] = 0,
    config_file: Annotated[list[Path] | None, typer.Option("--config-file", help="extra configurations")] = None,
    delay: Annotated[float, typer.Option("--reconfiguration-delay", callback=finite_at_least(0.0, unit=" s"),
                                         help="seconds stopped per hot switch")] = 0.0,
    executor: ExecutorOption = "hot",
    relaunch_time: RelaunchOption = None,
    reasoning_period: Annotated[float, typer.Option(
        "--reasoning-period", callback=finite_at_least(0.0, strict=True, unit=" s"),
        help="seconds between two Analyze+Plan steps (the paper's protocol: 0.6)")] = 1.0,
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
    stop_on_contact: Annotated[bool, typer.Option("--stop-on-contact",
                                                  help="end the mission at the first contact (outcome contact)")]
        = False,
    allow_partial_models: PartialModelsOption = False,
) -> None:
    """Run one mission; write summary.json, timeseries.parquet and trajectory.png."""
    from ctxnav.data.outdir import check_output_dir
    from ctxnav.data.rundir import RunRequest, execute_run_into, resolve_stack
    from ctxnav.nav.configs import get_configuration, load_configurations
    from ctxnav.world.scenario import load_scenario

    if (config is None) == (system is None):
        raise OptionError("--config/--system: give exactly one of --config NAME or --system SYSTEM "
                          "(see 'ctxnav run --help')")
    check_output_dir(out, "run")  # refuse a directory we may not replace before the mission, not after it
    sc = load_scenario(scenario)
    description, settings = resolve_stack(robot, tuple(nav_settings or ()), stop_on_contact)
    configurations = load_configurations(config_file or ())
    factory = None
    if system is not None:
        from ctxnav.adapt.mapek import DEFAULT_RELAUNCH_S
        from ctxnav.adapt.systems import parse_system, start_config
        from ctxnav.experiments.experiment import (
            ExperimentJob,
            check_knowledge,
            load_knowledge_models,
            run_oracle,
            supervisor_factory,
        )

        parse_system(system)
        config = start_config(system)
        if system != f"fixed:{config}" and models is None:
            raise OptionError(f"--system {system}: needs --models DIR (give the directory ctxnav train wrote)")
        if models is not None and system != f"fixed:{config}":
            check_knowledge(models, [system])
        if system == "oracle" and models is not None:
            summary = run_oracle(sc, out, seed=seed, models_dir=models, robot=description, nav_settings=settings,
                                 configurations=configurations)
            console.print(f"oracle chose [bold]{escape(summary['oracle']['chosen'])}[/]: {summary['outcome']} in "
                          f"{summary['time_to_completion_s']:.1f} s · avg safety {summary['avg_safety']:.3f} → "
                          f"{escape(str(out))}")
            return
        job = ExperimentJob(0, system, seed, str(scenario), str(models) if models else None, str(out), delay,
                            allow_partial_models=allow_partial_models, executor=executor,
                            reasoning_period_s=reasoning_period,
                            relaunch_s=DEFAULT_RELAUNCH_S if relaunch_time is None else relaunch_time)
        if system == "mros_qm" and models is not None:
            from ctxnav.models import load_estimates

            load_knowledge_models(models, list(load_estimates(models)), allow_partial=allow_partial_models, warn=warn)
        factory = supervisor_factory(job)
    get_configuration(config, configurations)
    summary = execute_run_into(RunRequest(scenario=sc, config=config, seed=seed, system=system, robot=description,
                                          nav_settings=settings), out,
                               configurations=configurations, supervisor_factory=factory)
    console.print(f"[bold]{summary['outcome']}[/] in {summary['time_to_completion_s']:.1f} s · avg safety "
                  f"{summary['avg_safety']:.3f} · min {summary['min_safety']:.3f} · below 0.6 for "
                  f"{summary['time_below_threshold_s']:.1f} s · {len(summary['adaptations'])} adaptations → "
                  f"{escape(str(out))}")


@app.command("observe-bag")
def observe_bag(
    bag: Annotated[Path, typer.Argument(help="ROS 1 .bag file or ROS 2 bag directory")],
    out: Annotated[Path, typer.Option("--out", help="Parquet file to write")],
    scan_topic: Annotated[str, typer.Option(help="sensor_msgs/LaserScan topic")] = "/scan",
    odom_topic: Annotated[str, typer.Option(help="nav_msgs/Odometry topic")] = "/odom",
    costmap_topic: Annotated[str, typer.Option(help="nav_msgs/OccupancyGrid local costmap topic")] =
        "/move_base/local_costmap/costmap",
    plan_topic: Annotated[str, typer.Option(help="nav_msgs/Path global plan topic")] = "/move_base/NavfnROS/plan",
    robot: Annotated[str | None, typer.Option(help="packaged robot name or robot YAML (footprint, lidar mount; "
                                                   "its width is r_width)")] = None,
    a_max: Annotated[float, typer.Option(callback=finite_at_least(0.0, strict=True, unit=" m/s²"),
                                         help="braking deceleration for safety, m/s²")] = 0.5,
    v_max: Annotated[float, typer.Option(callback=finite_at_least(0.0, strict=True, unit=" m/s"),
                                         help="maximum speed for performance, m/s")] = 1.0,
    observer_mode: ObserverModeOption = "paper",
) -> None:
    """Compute the observer columns from a recorded ROS bag (no ROS installation needed)."""
    from ctxnav.observe import ObserverSettings
    from ctxnav.observe.bag import observe_bag as run_bag
    from ctxnav.world.robot import resolve_robot

    settings = ObserverSettings(robot=resolve_robot(robot), a_max=a_max, v_max=v_max, mode=observer_mode)
    frame = run_bag(bag, out, scan_topic=scan_topic, odom_topic=odom_topic, costmap_topic=costmap_topic,
                    plan_topic=plan_topic, settings=settings)
    console.print(f"wrote [bold]{escape(str(out))}[/] ({len(frame)} rows)")


@live_app.command("replay")
def live_replay(
    bag: Annotated[Path, typer.Argument(help="ROS 1 .bag file or ROS 2 bag directory")],
    out: Annotated[Path, typer.Option("--out", help="new or empty directory: metrics.parquet, requests.jsonl, "
                                                    "log.txt")],
    system: Annotated[str, typer.Option("--system", help="fixed:<config> | mros | mros_qm")],
    models: Annotated[Path | None, typer.Option("--models", help="models directory (estimates, models)")] = None,
    map_file: Annotated[str | None, typer.Option("--map-file", help="reconfiguration map: move_base | nav2 | a "
                                                                    "YAML file (default move_base)")] = None,
    scan_topic: Annotated[str, typer.Option(help="sensor_msgs/LaserScan topic")] = "/scan",
    odom_topic: Annotated[str, typer.Option(help="nav_msgs/Odometry topic")] = "/odom",
    costmap_topic: Annotated[str, typer.Option(help="nav_msgs/OccupancyGrid local costmap topic")] =
        "/move_base/local_costmap/costmap",
    plan_topic: Annotated[str, typer.Option(help="nav_msgs/Path global plan topic")] = "/move_base/NavfnROS/plan",
    robot: RobotOption = None,
    observer_mode: ObserverModeOption = "paper",
) -> None:
    """Feed a recorded bag through the live core; write its rows and the requests it would have sent."""
    from ctxnav.live import build_live_core
    from ctxnav.live.replay import bag_records, check_out_dir, replay, write_replay
    from ctxnav.observe import ObserverSettings
    from ctxnav.world.robot import resolve_robot

    check_out_dir(out)  # before the bag is read, not after
    start, records = bag_records(bag, {"scan": scan_topic, "odom": odom_topic, "costmap": costmap_topic,
                                       "plan": plan_topic})
    core = build_live_core(system, models_dir=models, reconfiguration_map=map_file, time_origin_ns=start,
                           observer_settings=ObserverSettings(robot=resolve_robot(robot), mode=observer_mode))
    output = replay(core, records)
    frame = write_replay(out, core, output)
    switches = sum(1 for r in output.requests if r.step == 0)
    skipped = int((frame["decision"] == "skipped").sum())
    console.print(f"wrote [bold]{escape(str(out))}[/]: {len(frame)} rows, {len(output.requests)} requests "
                  f"({switches} switches), {skipped} decisions skipped")


LiveOutOption = Annotated[Path | None, typer.Option("--out", help="new or empty directory: the rows "
                                                                  "(metrics.parquet), requests and log, written "
                                                                  "when the node stops")]
RecordOption = Annotated[Path | None, typer.Option("--record", help="record the mission's messages as a bag "
                                                                    "(new path), kept when the mission ends")]


def check_out_dir(out: Path) -> None:
    """Refuse a live node's --out directory before the node starts."""
    from ctxnav.live.replay import check_out_dir as check

    check(out)


def write_outputs(out: Path, live: Any) -> None:
    """Write a live node's rows, requests, outcomes and log."""
    from ctxnav.live.record import write_node_outputs

    write_node_outputs(out, live)


@dataclass(frozen=True)
class Middleware:
    """What the ros1 and ros2 commands differ in, besides their options (one body runs both)."""

    name: str  # ros1 | ros2: the package under ctxnav and the commands' prefix
    require: Callable[[], None]  # raises the one-line error saying what is missing
    # ROS 2 says what is missing first; ROS 1 checks every option before its Python is made importable
    require_first: bool
    node_counts: Callable[[Any], str]  # what the node's stop line counts before "N applied"
    bag_in_summary: bool  # the sim's line names the bag it recorded


def _require_rclpy() -> None:
    from ctxnav.ros2 import require_rclpy

    require_rclpy()


def _require_rospy() -> None:
    from ctxnav.ros1 import require_rospy

    require_rospy()


ROS2 = Middleware("ros2", _require_rclpy, True, lambda live: f"{len(live.outcomes)} parameter sets", False)
ROS1 = Middleware("ros1", _require_rospy, False,
                  lambda live: f"{len(live.rows)} rows, {len(live.outcomes)} reconfigurations", True)


def run_live_node(mw: Middleware, *, system: str, models: Path | None, kb: Path | None, map_file: str,
                  robot: str | None, out: Path | None, settings: dict[str, Any]) -> None:
    """Run the live node of ``mw`` (``ctxnav ros1 node``, ``ctxnav ros2 node``) with these node settings."""
    import importlib

    from ctxnav.live import build_live_core
    from ctxnav.observe import ObserverSettings
    from ctxnav.world.robot import resolve_robot

    if out is not None:
        check_out_dir(out)
    if mw.require_first:
        mw.require()
    knowledge = None
    if kb is not None:
        from ctxnav.adapt.knowledge import load_knowledge

        knowledge = load_knowledge(kb)
    core = build_live_core(system, models_dir=models, reconfiguration_map=map_file, knowledge=knowledge,
                           observer_settings=ObserverSettings(robot=resolve_robot(robot)))
    if knowledge is None and core.supervisor is not None:
        knowledge = getattr(core.supervisor, "knowledge", None)
    if not mw.require_first:
        mw.require()
    node = importlib.import_module(f"ctxnav.{mw.name}.node")
    live = node.run_node(core, node.NodeSettings(**settings), knowledge=knowledge,
                         log=lambda m: console.print(m, highlight=False))
    if out is not None:
        write_outputs(out, live)
    applied = sum(1 for o in live.outcomes if o["result"] == "applied")
    console.print(f"ctxnav {mw.name} node: stopped; {mw.node_counts(live)}, {applied} applied, "
                  f"running {live.core.running}" + (f" → {out}" if out is not None else ""))


def run_sim_robot(mw: Middleware, *, scenario: Path, config: str, out: Path | None, seed: int, map_file: str,
                  robot: str | None, nav_settings: list[str] | None, record: Path | None, settings: dict[str, Any],
                  extra: dict[str, Any]) -> None:
    """Run a mission as the robot of ``mw`` (``ctxnav ros1 sim``, ``ctxnav ros2 sim``); ``extra`` goes to run_sim."""
    import importlib

    from ctxnav.data.outdir import check_output_dir
    from ctxnav.data.rundir import resolve_stack
    from ctxnav.live import load_reconfiguration_map
    from ctxnav.live.record import check_record_path
    from ctxnav.nav.configs import get_configuration, load_configurations
    from ctxnav.world.scenario import load_scenario

    try:
        sim = importlib.import_module(f"ctxnav.{mw.name}.sim")  # imports no ROS
        if out is not None:
            check_output_dir(out, "run")
        if record is not None:
            check_record_path(record)
        if mw.require_first:
            mw.require()
        sc = load_scenario(scenario)
        description, stack = resolve_stack(robot, tuple(nav_settings or ()))
        get_configuration(config, load_configurations())
        mapping = load_reconfiguration_map(map_file)
        mapping.resolve(config)
        if not mw.require_first:
            mw.require()
        summary = sim.run_sim(sc, config, seed=seed, out=out, reconfiguration_map=mapping, robot=description,
                              nav_settings=stack, log=lambda m: console.print(m, highlight=False),
                              settings=sim.SimRobotSettings(**settings, record=record), **extra)
    except KeyboardInterrupt:
        err_console.print(f"ctxnav {mw.name} sim: stopped before the mission ended (nothing written)")
        raise typer.Exit(130) from None
    applied = ", ".join(f"{a['config']} at t={a['t']:g} s" for a in summary["applied"]) or "none"
    console.print(f"[bold]{summary['outcome']}[/] in {summary['time_to_completion_s']:.1f} s · "
                  f"{len(summary['adaptations'])} adaptations (applied: {applied})"
                  + (f" → {out}" if out is not None else "")
                  + (f" · bag {escape(str(record))}" if mw.bag_in_summary and record is not None else ""))


# topic options of the ros2 commands (defaults as Nav2)
Ros2ScanTopic = Annotated[str, typer.Option("--scan-topic", help="sensor_msgs/LaserScan topic")]
Ros2OdomTopic = Annotated[str, typer.Option("--odom-topic", help="nav_msgs/Odometry topic")]
Ros2CostmapTopic = Annotated[str, typer.Option("--costmap-topic", help="nav_msgs/OccupancyGrid local costmap topic")]
Ros2PlanTopic = Annotated[str, typer.Option("--plan-topic", help="nav_msgs/Path global plan topic")]


@ros2_app.command("node")
def ros2_node(
    system: Annotated[str, typer.Option("--system", help="fixed:<config> | mros | mros_qm")],
    models: Annotated[Path | None, typer.Option("--models", help="models directory (estimates, models)")] = None,
    kb: Annotated[Path | None, typer.Option("--kb", help="knowledge-base YAML (default: one design per "
                                                        "configuration of the models' estimates)")] = None,
    map_file: Annotated[str, typer.Option("--map-file", help="reconfiguration map: nav2 | move_base | a YAML "
                                                             "file")] = "nav2",
    scan_topic: Ros2ScanTopic = "/scan",
    odom_topic: Ros2OdomTopic = "/odom",
    costmap_topic: Ros2CostmapTopic = "/local_costmap/costmap",
    plan_topic: Ros2PlanTopic = "/plan",
    wait: Annotated[float, typer.Option("--wait", min=0.1, help="seconds to wait for every topic and parameter "
                                                                 "service before giving up (exit 2)")] = 10.0,
    set_timeout: Annotated[float, typer.Option("--set-timeout", min=0.01, help="seconds to wait for one "
                                                                               "parameter set")] = 2.0,
    use_sim_time: Annotated[bool, typer.Option("--use-sim-time", help="the node's clock follows /clock")] = False,
    robot: RobotOption = None,
    out: LiveOutOption = None,
) -> None:
    """Run the observers and the metacontroller as a ROS 2 node; set the robot's parameters on a switch."""
    run_live_node(ROS2, system=system, models=models, kb=kb, map_file=map_file, robot=robot, out=out,
                  settings={"scan_topic": scan_topic, "odom_topic": odom_topic, "costmap_topic": costmap_topic,
                            "plan_topic": plan_topic, "wait_s": wait, "set_timeout_s": set_timeout,
                            "use_sim_time": use_sim_time})


@ros2_app.command("sim")
def ros2_sim(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML")],
    config: Annotated[str, typer.Option("--config", help="the configuration the robot starts with")],
    out: Annotated[Path | None, typer.Option("--out", help="run directory to write when the mission ends")] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of obstacles and sensor noise")] = 0,
    rate: Annotated[float, typer.Option("--rate", min=0.01, help="sim seconds per wall second")] = 1.0,
    map_file: Annotated[str, typer.Option("--map-file", help="reconfiguration map naming the controller's "
                                                             "parameters: nav2 | move_base | a YAML file")] = "nav2",
    scan_topic: Ros2ScanTopic = "/scan",
    odom_topic: Ros2OdomTopic = "/odom",
    costmap_topic: Ros2CostmapTopic = "/local_costmap/costmap",
    plan_topic: Ros2PlanTopic = "/plan",
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
    record: RecordOption = None,
) -> None:
    """Run a mission as a ROS 2 robot at wall-clock pace; its controller_server takes parameter sets."""
    run_sim_robot(ROS2, scenario=scenario, config=config, out=out, seed=seed, map_file=map_file, robot=robot,
                  nav_settings=nav_settings, record=record, extra={},
                  settings={"rate": rate, "scan_topic": scan_topic, "odom_topic": odom_topic,
                            "costmap_topic": costmap_topic, "plan_topic": plan_topic})


# topic options of the ros1 commands (defaults as move_base)
Ros1CostmapTopic = Annotated[str, typer.Option("--costmap-topic", help="nav_msgs/OccupancyGrid local costmap topic")]
Ros1PlanTopic = Annotated[str, typer.Option("--plan-topic", help="nav_msgs/Path global plan topic")]
Ros1Wait = Annotated[float, typer.Option("--wait", min=0.1, help="seconds to wait for the master, every topic and "
                                                                 "dynamic_reconfigure server (exit 2)")]


@ros1_app.command("node")
def ros1_node(
    system: Annotated[str, typer.Option("--system", help="fixed:<config> | mros | mros_qm")],
    models: Annotated[Path | None, typer.Option("--models", help="models directory (estimates, models)")] = None,
    kb: Annotated[Path | None, typer.Option("--kb", help="knowledge-base YAML (default: one design per "
                                                        "configuration of the models' estimates)")] = None,
    map_file: Annotated[str, typer.Option("--map-file", help="reconfiguration map: move_base | a YAML "
                                                             "file")] = "move_base",
    scan_topic: Ros2ScanTopic = "/scan",
    odom_topic: Ros2OdomTopic = "/odom",
    costmap_topic: Ros1CostmapTopic = "/move_base/local_costmap/costmap",
    plan_topic: Ros1PlanTopic = "/move_base/NavfnROS/plan",
    wait: Ros1Wait = 10.0,
    set_timeout: Annotated[float, typer.Option("--set-timeout", min=0.01, help="seconds to wait for one "
                                                                               "reconfiguration")] = 2.0,
    use_sim_time: Annotated[bool, typer.Option("--use-sim-time", help="set /use_sim_time: the node's clock "
                                                                      "follows /clock")] = False,
    reorder_window: Annotated[float, typer.Option("--reorder-window", min=0.0, help="seconds each message is held "
                                                  "to reach the core in stamp order (0: as it arrives)")] = 0.03,
    node_name: Annotated[str, typer.Option("--node-name", help="ROS node name (one per master)")] = "ctxnav",
    robot: RobotOption = None,
    out: LiveOutOption = None,
) -> None:
    """Run the observers and the metacontroller as a ROS 1 node; reconfigure move_base on a switch."""
    run_live_node(ROS1, system=system, models=models, kb=kb, map_file=map_file, robot=robot, out=out,
                  settings={"scan_topic": scan_topic, "odom_topic": odom_topic, "costmap_topic": costmap_topic,
                            "plan_topic": plan_topic, "wait_s": wait, "set_timeout_s": set_timeout,
                            "use_sim_time": use_sim_time, "reorder_window_s": reorder_window,
                            "node_name": node_name})


@ros1_app.command("sim")
def ros1_sim(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML")],
    config: Annotated[str, typer.Option("--config", help="the configuration the robot starts with")],
    out: Annotated[Path | None, typer.Option("--out", help="run directory to write when the mission ends")] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of obstacles and sensor noise")] = 0,
    rate: Annotated[float, typer.Option("--rate", min=0.01, help="sim seconds per wall second")] = 1.0,
    map_file: Annotated[str, typer.Option("--map-file", help="reconfiguration map naming the servers' "
                                                             "parameters: move_base | a YAML file")] = "move_base",
    scan_topic: Ros2ScanTopic = "/scan",
    odom_topic: Ros2OdomTopic = "/odom",
    costmap_topic: Ros1CostmapTopic = "/move_base/local_costmap/costmap",
    plan_topic: Ros1PlanTopic = "/move_base/NavfnROS/plan",
    wait: Ros1Wait = 10.0,
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
    record: RecordOption = None,
) -> None:
    """Run a mission as a ROS 1 robot at wall-clock pace; its move_base stand-in takes dynamic_reconfigure sets."""
    run_sim_robot(ROS1, scenario=scenario, config=config, out=out, seed=seed, map_file=map_file, robot=robot,
                  nav_settings=nav_settings, record=record, extra={"wait_s": wait},
                  settings={"rate": rate, "scan_topic": scan_topic, "odom_topic": odom_topic,
                            "costmap_topic": costmap_topic, "plan_topic": plan_topic})


@app.command("collect")
def collect(
    out: Annotated[Path, typer.Option("--out", help="campaign directory (resumes if it exists)")],
    quick: Annotated[bool, typer.Option("--quick", help="reduced matrix for the demo and CI")] = False,
    spec: Annotated[Path | None, typer.Option("--spec", help="campaign spec YAML")] = None,
    backend: Annotated[str, typer.Option("--backend", help="local | ray | serial")] = "local",
    workers: WorkersOption = None,
    address: Annotated[str | None, typer.Option("--address", help="Ray cluster address")] = None,
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
) -> None:
    """Run every configuration through the training corridors and the store (resumable)."""
    from ctxnav.data.backends import make_backend
    from ctxnav.data.campaign import CampaignSpec, load_spec, quick_spec
    from ctxnav.data.collect import collect as run_collect
    from ctxnav.data.rundir import resolve_stack

    campaign = load_spec(spec) if spec else (quick_spec() if quick else CampaignSpec())
    if robot is not None or nav_settings:
        campaign = campaign.model_copy(update={"robot": robot if robot is not None else campaign.robot,
                                               "nav_settings": list(nav_settings or campaign.nav_settings)})
    resolve_stack(campaign.robot, tuple(campaign.nav_settings))  # fail here, not in every worker
    report = run_collect(out, campaign, backend=make_backend(backend, workers=workers, address=address, warn=warn),
                         warn=warn)
    console.print(f"{report.total} runs: {report.skipped} already done, {report.ran} ran, {report.failed} failed "
                  f"in {report.wall_time_s:.0f} s")
    if report.failed:
        raise typer.Exit(1)


@app.command("analyze")
def analyze(
    data: Annotated[Path, typer.Argument(help="campaign directory")],
    out: Annotated[Path, typer.Option("--out", help="report directory")],
) -> None:
    """Correlate narrowness and obstacle-density variants with safety and performance."""
    from ctxnav.data import load
    from ctxnav.data.analysis import analyze as run_analysis
    from ctxnav.data.analysis import write_report
    from ctxnav.data.outdir import check_output_dir

    check_output_dir(out, "analysis")  # before the campaign is read
    result = run_analysis(load(data, env_prefix="corridor"))
    write_report(result, out)
    console.print(f"best for safety: [bold]{result.best_narrowness}[/] and [bold]{result.best_density}[/] → "
                  f"{escape(str(out))}")


@app.command("train")
def train(
    data: Annotated[Path, typer.Argument(help="campaign directory")],
    out: Annotated[Path, typer.Option("--out", help="models directory")],
    features: Annotated[str | None, typer.Option("--features", help="NARROWNESS,OD columns")] = None,
    analysis: Annotated[Path | None, typer.Option("--analysis", help="use the picks of an analyze report")] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, help="seed of the splits and learners")] = 0,
    family: Annotated[str, typer.Option(
        "--family", callback=one_of("cv", "paper", "linear", "polynomial", "random_forest"),
        help="cv: the best of linear, polynomial and random_forest by grouped CV on every logged step; paper: "
             "the paper's PolynomialFeatures(5) + LinearRegression on 100 ms bins of successful runs, GroupKFold "
             "over run groups; or one of the CV families alone")] = "cv",
    workers: WorkersOption = None,
) -> None:
    """Train one safety model per configuration; score on held-out corridors and the store."""
    from ctxnav.data import load
    from ctxnav.data.analysis import read_picks
    from ctxnav.data.backends import worker_count
    from ctxnav.data.outdir import check_output_dir
    from ctxnav.models import train_models

    check_output_dir(out, "models")  # before the campaign is read
    chosen: tuple[str, str] = ("narrowness_1m", "od_front_1m")
    if analysis is not None:
        chosen = read_picks(analysis)
    if features is not None:
        parts = tuple(p.strip() for p in features.split(","))
        if len(parts) != 2:
            raise OptionError(f"--features: {features!r} is not two columns (give NARROWNESS_COLUMN,OD_COLUMN)")
        chosen = parts  # type: ignore[assignment]
    from ctxnav.models.estimators import FAMILIES

    families = FAMILIES if family == "cv" else (family,)
    train_models(load(data), out, features=chosen, seed=seed, families=families,
                 workers=worker_count(workers, warn=warn))
    console.print(f"models on {chosen[0]} and {chosen[1]} → {out} (scores.csv, report.md)", markup=False)


@app.command("experiment")
def experiment(
    models: Annotated[Path, typer.Option("--models", help="models directory")],
    out: Annotated[Path, typer.Option("--out", help="experiment directory (resumes if it exists)")],
    runs: Annotated[int | None, typer.Option("--runs", min=1, help="runs per mission and system (default: 5 with "
                                                                   "--protocol paper, 4 with seeded)")] = None,
    quick: Annotated[bool, typer.Option("--quick", help="2 runs per mission and system")] = False,
    protocol: ProtocolOption = "seeded",
    systems: Annotated[str, typer.Option(
        "--systems", help="comma-separated systems (fixed:<config>, mros, mros_qm, random, oracle); default the "
                          "paper's four and both baselines")] = "fixed:dwa_v2_a1_b0,fixed:dwa_v1_a0_b0,mros,mros_qm,"
                                                                "random,oracle",
    relaunch_time: RelaunchOption = None,
    workers: WorkersOption = None,
    backend: Annotated[str, typer.Option("--backend", help="local | ray | serial")] = "local",
    delay: Annotated[float, typer.Option("--reconfiguration-delay", callback=finite_at_least(0.0, unit=" s"),
                                         help="seconds stopped per hot switch (seeded protocol)")] = 0.0,
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
    allow_partial_models: PartialModelsOption = False,
) -> None:
    """Compare S0, S1, MROS, MROS_qm and the random and oracle baselines on store missions 1-3."""
    from ctxnav.data.backends import make_backend
    from ctxnav.data.rundir import resolve_stack
    from ctxnav.experiments.experiment import run_experiment

    resolve_stack(robot, tuple(nav_settings or ()))
    chosen = tuple(s.strip() for s in systems.split(",") if s.strip())
    if not chosen:
        raise OptionError("--systems: no system given (give e.g. mros,mros_qm)")
    result = run_experiment(out, models_dir=models, runs=2 if quick else runs, systems=chosen,
                            backend=make_backend(backend, workers=workers, warn=warn), reconfiguration_delay_s=delay,
                            warn=warn, robot=robot, nav_settings=tuple(nav_settings or ()),
                            allow_partial_models=allow_partial_models, protocol=protocol, relaunch_s=relaunch_time)
    console.print((out / "results.md").read_text(), markup=False)
    console.print(f"{len(result.results)} runs in {result.wall_time_s:.0f} s → {out}", markup=False)
    if result.failures:
        warn(f"{len(result.failures)} runs failed (errors in {out / 'failures'}); rerun the same command to retry them")
        raise typer.Exit(1)


@app.command("reproduce")
def reproduce(
    out: Annotated[Path, typer.Option("--out", help="output directory")],
    quick: Annotated[bool, typer.Option("--quick", help="reduced sizes (the demo: about 10 min on 2 cores)")] = False,
    workers: WorkersOption = None,
    backend: Annotated[str, typer.Option("--backend", help="local | ray | serial")] = "local",
    relaunch_time: RelaunchOption = None,
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
) -> None:
    """The whole paper: collect → analyze → train → experiment (both protocols) → report.md."""
    from ctxnav.data.backends import make_backend
    from ctxnav.data.rundir import resolve_stack
    from ctxnav.experiments.reproduce import ReproduceSettings
    from ctxnav.experiments.reproduce import reproduce as run_reproduce

    resolve_stack(robot, tuple(nav_settings or ()))
    settings = ReproduceSettings.make(quick, robot=robot, nav_settings=tuple(nav_settings or ()),
                                      relaunch_s=relaunch_time)
    path = run_reproduce(out, settings, backend=make_backend(backend, workers=workers, warn=warn),
                         say=lambda m: console.print(m, highlight=False, markup=False))
    console.print(path.read_text(), markup=False)


@app.command("evaluate")
def evaluate(
    out: Annotated[Path, typer.Option("--out", help="evaluation directory (resumes if it exists)")],
    configs: Annotated[str, typer.Option("--configs", help="all | dwa | teb | NAME,NAME,...")] = "all",
    scenarios: Annotated[list[str] | None, typer.Option(
        "--scenarios", help="store | store:N | corridor | corridor:wW_CC | scenario YAML | a folder or 'glob' of "
                            "scenario YAMLs (repeatable; default store)",
    )] = None,
    seeds: Annotated[str, typer.Option("--seeds", help="seeds as 0-4 or 0,3,7")] = "0-4",
    workers: Annotated[int | None, typer.Option("--workers", help="parallel workers (default: all cores)")] = None,
    backend: Annotated[str, typer.Option("--backend", help="local | serial | ray")] = "local",
    config_file: Annotated[list[Path] | None, typer.Option("--config-file", help="extra configurations")] = None,
    figures: Annotated[bool, typer.Option("--figures", help="also draw every run's trajectory.png")] = False,
    robot: RobotOption = None,
    nav_settings: NavSettingsOption = None,
    clock: Annotated[str, typer.Option("--clock", help="start | first_motion: time runs from the mission's start, "
                                                       "or from the robot's first 0.1 m (as the BARN challenge)")]
        = "start",
    score_path: Annotated[str, typer.Option("--score-path", help="reference path of the score's T_opt: planned "
                                                                 "(shortest grid path past the map and fixed "
                                                                 "obstacles) | straight")] = "planned",
    score_speed: Annotated[float | None, typer.Option("--score-speed", help="reference speed of T_opt in m/s "
                                                                            "(default: the robot's max_vel_x)")]
        = None,
) -> None:
    """Run configurations × scenarios × seeds; write table.csv, table.md and evaluate.png (resumable)."""
    from ctxnav.data.backends import make_backend
    from ctxnav.data.errors import DatasetError
    from ctxnav.data.rundir import resolve_stack
    from ctxnav.evaluate import EvaluateError, EvaluateRequest, parse_configs, parse_scenarios, parse_seeds
    from ctxnav.evaluate.batch import run_evaluation
    from ctxnav.evaluate.spec import parse_scoring, parse_workers
    from ctxnav.nav.configs import load_configurations

    files = tuple(str(p) for p in config_file or ())
    scenario_specs = list(scenarios or ["store"])
    stack = tuple(nav_settings or ())
    resolve_stack(robot, stack)  # a bad robot or settings file fails here, before any run
    request = EvaluateRequest(configs=parse_configs(configs, load_configurations(files)),
                              scenarios=parse_scenarios(scenario_specs), seeds=parse_seeds(seeds),
                              config_files=files, figures=figures, robot=robot, nav_settings=stack,
                              scoring=parse_scoring(clock, score_path, score_speed))
    try:
        runner = make_backend(backend, workers=parse_workers(workers))
    except DatasetError as err:
        raise EvaluateError(f"--backend: {err}") from None
    asked = {"configs": configs, "scenarios": scenario_specs, "seeds": seeds, "config_files": list(files),
             "figures": figures, "backend": backend, "workers": workers, "robot": robot, "nav_settings": list(stack),
             "clock": clock, "score_path": score_path, "score_speed": score_speed}
    report = run_evaluation(out, request, backend=runner, asked=asked,
                            warn=warn)
    table = Table("config", "scenario", "runs", "reached", "contacts", "time (s)", "speed share", "< ½ speed",
                  "safety < 0.6 (s)", "avg safety", "success", "contact", "timeout", "score", "outcomes")
    for r in report.table.itertuples(index=False):
        def num(value: float, fmt: str) -> str:
            return "—" if value != value else format(value, fmt)  # NaN: no run to average

        table.add_row(r.config, r.scenario_type, str(r.runs), f"{r.reached} ({r.reach_rate:.0%})", str(r.contacts),
                      num(r.time_to_completion_s, ".1f"), num(r.mean_speed_share, ".3f"),
                      num(r.below_half_share, ".3f"), num(r.time_safety_below_0_6_s, ".2f"),
                      num(r.avg_safety, ".3f"), num(r.success_rate, ".0%"), num(r.contact_rate, ".0%"),
                      num(r.timeout_rate, ".0%"), num(r.score, ".3f"), r.outcomes)
    # never squeeze the table into a narrow or unknown (piped) terminal: long names would wrap cell by cell
    natural = console.measure(table, options=console.options.update_width(1000)).maximum
    (Console(width=natural, soft_wrap=True) if natural > console.width else console).print(table)
    runs = f"{report.total} run{'' if report.total == 1 else 's'}"
    console.print(f"{runs}: {report.reused} reused, {report.ran} ran, {report.failed} failed in "
                  f"{report.wall_time_s:.0f} s → {report.out_dir} (table.csv, table.md, evaluate.png)")
    if report.failed:
        raise typer.Exit(1)


@app.command("faults")
def faults(
    out: Annotated[Path, typer.Option("--out", help="faults directory (runs.csv, faults.csv, faults.md)")],
    names: Annotated[str, typer.Option("--faults", help="all | NAME,NAME,... (see the table in docs/faults.md)")]
        = "all",
    configs: Annotated[str, typer.Option("--configs", help="configurations, NAME,NAME,...")]
        = "dwa_v1_a0_b0,teb_v1_a0_b0",
    missions: Annotated[str, typer.Option("--missions", help="store missions, e.g. 1,2,3")] = "1,2,3",
    seeds: Annotated[int, typer.Option("--seeds", min=1, help="seeds per mission (0, 1, ...)")] = 1,
    workers: WorkersOption = None,
    backend: Annotated[str, typer.Option("--backend", help="local | serial | ray")] = "local",
) -> None:
    """Run the store missions under lidar and odometry faults; one row per fault: reach rate, contacts, NaNs."""
    from ctxnav.data.backends import make_backend
    from ctxnav.experiments.faults import FAULTS, run_faults

    chosen = list(FAULTS) if names == "all" else [n.strip() for n in names.split(",") if n.strip()]
    try:
        mission_list = [int(m) for m in missions.split(",")]
    except ValueError:
        raise OptionError(f"--missions: {missions!r} is not a list of missions (give e.g. 1,2,3)") from None
    if not mission_list or any(m not in (1, 2, 3) for m in mission_list):
        raise OptionError(f"--missions: {missions!r} names a mission other than 1, 2, 3 (give e.g. 1,3)")
    report = run_faults(out, faults=chosen, configs=[c.strip() for c in configs.split(",") if c.strip()],
                        missions=mission_list, seeds=list(range(seeds)),
                        backend=make_backend(backend, workers=workers, warn=warn))
    console.print((report.out_dir / "faults.md").read_text(), markup=False)
    bad = report.table[["non_finite_commands", "non_finite_observer", "crashes"]].to_numpy().sum()
    console.print(f"{len(report.runs)} runs in {report.wall_time_s:.0f} s → {report.out_dir}", markup=False)
    if bad:
        warn(f"{int(bad)} non-finite values or crashes under faults (see {report.out_dir / 'runs.csv'})")
        raise typer.Exit(1)


@app.command("bench")
def bench(
    names: Annotated[list[str] | None, typer.Argument(help="sim dwa teb costmap observe models reason loop")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per line per figure")] = False,
    quick: Annotated[bool, typer.Option("--quick", help="fewer repetitions")] = False,
    repeat: Annotated[int, typer.Option("--repeat", help="rounds of the chosen benchmarks; figures give the "
                                        "median round and the range (a VM's speed drifts between minutes)")] = 1,
) -> None:
    """Run speed benchmarks (medians, with ratios against a baseline measured in the same run)."""
    from ctxnav.benchrunner import available_benchmarks, combine_repeats, run_benchmark

    known = available_benchmarks()
    chosen = names or list(known)
    for name in chosen:
        if name not in known:
            raise OptionError(f"NAMES: unknown benchmark {name!r} (give one of {', '.join(known)})")
    if repeat < 1:
        raise OptionError(f"--repeat: must be at least 1, got {repeat}")
    # a benchmark's name is folded, never cut short: names that differ only at their ends stay apart
    table = Table(Column("benchmark", overflow="fold"), "value", "unit", "baseline", "ratio",
                  *(("range", "runs") if repeat > 1 else ()))

    def emit(fig: dict[str, Any]) -> None:
        if as_json:
            sys.stdout.write(json.dumps(fig) + "\n")
            sys.stdout.flush()
            return
        extra = ()
        if repeat > 1:
            extra = (f"{fig['range'][0]:.4g}–{fig['range'][1]:.4g}", " ".join(f"{v:.4g}" for v in fig["runs"]))
        table.add_row(fig["benchmark"], f"{fig['value']:.4g}", fig["unit"], str(fig.get("baseline", "")),
                      str(fig.get("ratio", "")), *extra)

    if repeat == 1:
        for name in chosen:
            for fig in run_benchmark(known[name], quick=quick):
                emit(fig)
    else:
        # rounds over every chosen benchmark in turn, so that a slow minute of the machine touches each alike
        rounds = [[fig for name in chosen for fig in run_benchmark(known[name], quick=quick)] for _ in range(repeat)]
        for fig in combine_repeats(rounds):
            emit(fig)
    if not as_json:
        console.print(table)


def main() -> None:
    """Run the command line."""
    app()


if __name__ == "__main__":
    main()
