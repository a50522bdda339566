"""Load YAML files into pydantic models; one ``field 'x.y': why`` line per error; ROS's parameter ranges."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)


def first_error(err: ValidationError) -> tuple[str, str]:
    """Return (dotted field location or ``<root>``, message) of the first error of a validation failure."""
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "<root>"
    return loc, str(first["msg"]).removeprefix("Value error, ")


def yaml_error_where(err: yaml.YAMLError) -> str:
    """Describe where a YAML parse error happened (``line L, column C: problem``)."""
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or "parse error"
    if mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return str(problem)


def load_yaml_model(path: str | Path, model: type[M], error: type[Exception], *, what: str,
                    mapping_hint: str, allow_empty: bool = False) -> M:
    """Read a YAML file and validate it as ``model``.

    Args:
        path: the file.
        model: the pydantic model of its contents.
        error: the subsystem's error type to raise.
        what: what the file is, for "cannot read <what>".
        mapping_hint: what the top-level mapping should hold, for "expected a mapping <hint>".
        allow_empty: an empty file validates as an empty mapping.

    Raises:
        error: unreadable file, malformed YAML, not a mapping, or a bad field; one line naming the file.
    """
    path = Path(path)
    try:
        raw: Any = yaml.safe_load(path.read_text())
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror or err})") from err
    except yaml.YAMLError as err:
        raise error(f"{path}: malformed YAML ({yaml_error_where(err)})") from err
    if raw is None and allow_empty:
        raw = {}
    if not isinstance(raw, dict):
        raise error(f"{path}: expected a mapping {mapping_hint}")
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        loc, msg = first_error(err)
        raise error(f"{path}: field '{loc}': {msg}") from err


# dynamic_reconfigure ranges (min, max) of the planner parameters ctxnav reads, from
# teb_local_planner's cfg/TebLocalPlannerReconfigure.cfg and dwa_local_planner's cfg/DWAPlanner.cfg
# (with base_local_planner's local_planner_limits); a parameter ROS leaves unbounded is not listed.
ROS_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "teb": {
        "dt_ref": (0.01, 1.0), "dt_hysteresis": (0.002, 0.5), "max_global_plan_lookahead_dist": (0.0, 50.0),
        "force_reinit_new_goal_dist": (0.0, 10.0), "feasibility_check_no_poses": (0, 50),
        "global_plan_viapoint_sep": (-0.1, 5.0), "max_vel_x": (0.01, 100.0), "max_vel_x_backwards": (0.01, 100.0),
        "max_vel_theta": (0.01, 100.0), "acc_lim_x": (0.01, 100.0), "acc_lim_theta": (0.01, 100.0),
        "xy_goal_tolerance": (0.001, 10.0), "yaw_goal_tolerance": (0.001, 3.2), "min_obstacle_dist": (0.0, 10.0),
        "inflation_dist": (0.0, 15.0), "no_inner_iterations": (1, 100), "no_outer_iterations": (1, 100),
        "penalty_epsilon": (0.0, 1.0), "weight_max_vel_x": (0.0, 1000.0), "weight_max_vel_theta": (0.0, 1000.0),
        "weight_acc_lim_x": (0.0, 1000.0), "weight_acc_lim_theta": (0.0, 1000.0),
        "weight_kinematics_nh": (0.0, 10000.0), "weight_kinematics_forward_drive": (0.0, 1000.0),
        "weight_optimaltime": (0.0, 1000.0), "weight_obstacle": (0.0, 1000.0), "weight_inflation": (0.0, 10.0),
        "weight_viapoint": (0.0, 1000.0), "weight_adapt_factor": (1.0, 100.0),
    },
    "dwa": {
        "max_vel_trans": (0.0, math.inf), "min_vel_trans": (0.0, math.inf), "max_vel_theta": (0.0, math.inf),
        "min_vel_theta": (0.0, math.inf), "acc_lim_x": (0.0, 20.0), "acc_lim_theta": (0.0, 20.0),
        "acc_lim_trans": (0.0, math.inf), "sim_time": (0.0, math.inf), "sim_granularity": (0.0, math.inf),
        "angular_sim_granularity": (0.0, math.inf), "path_distance_bias": (0.0, math.inf),
        "goal_distance_bias": (0.0, math.inf), "occdist_scale": (0.0, math.inf), "vx_samples": (1, math.inf),
        "vth_samples": (1, math.inf),
    },
}
# ctxnav's bounds where ROS has none: a DWA cycle simulates at most this many trajectory points
# (vx_samples · vth_samples · points per trajectory), so no parameter set hangs a control cycle;
# the paper's configurations simulate a few thousand.
DWA_MAX_POINTS_PER_CYCLE = 10_000_000
DWA_MAX_POINTS_PER_TRAJECTORY = 10_000
# a TEB band has at most this many poses (teb_local_planner's max_samples, default 500, has no range)
TEB_MAX_SAMPLES = 10_000


def planner_parameter_problem(kind: str, params: Mapping[str, Any]) -> tuple[str, str] | None:
    """Return (parameter, why) for the first planner parameter ROS's ranges or ctxnav's work bounds reject, or None.

    Non-numbers are left to the planner's typed config, which names them.
    """
    for name, (low, high) in ROS_RANGES.get(kind, {}).items():
        value = _number(params.get(name))
        if value is None:
            continue
        if not math.isfinite(value):
            return name, f"{value!r} is not a finite number"
        if value < low:
            return name, f"{value:g} is outside ROS's range: it should be greater than or equal to {low:g}"
        if value > high:
            return name, f"{value:g} is outside ROS's range: it should be less than or equal to {high:g}"
    if kind == "dwa":
        return _dwa_work_problem(params)
    samples = _number(params.get("max_samples"))
    if kind == "teb" and samples is not None and samples > TEB_MAX_SAMPLES:
        return "max_samples", (f"{samples:g} poses per band is more than ctxnav's bound of {TEB_MAX_SAMPLES} "
                               f"(teb_local_planner's default is 500)")
    return None


def _number(value: Any) -> float | None:
    """Return a parameter as the number pydantic would read (YAML 1.1 reads ``1.0e6`` as a string), or None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def _dwa_work_problem(params: Mapping[str, Any]) -> tuple[str, str] | None:
    """Return why a DWA parameter set cannot move the robot or would hang a cycle, or None."""
    def num(name: str, default: float) -> float:
        value = _number(params.get(name, default))
        return default if value is None else value

    for name in ("max_vel_x", "max_vel_trans"):
        if _number(params.get(name)) is not None and num(name, 1.0) <= 0.0:
            return name, (f"{params[name]!r} leaves the robot no forward speed (ROS accepts it and only turns in "
                          f"place until move_base aborts; give a speed > 0)")
    sim_time, gran, agran = num("sim_time", 1.7), num("sim_granularity", 0.025), num("angular_sim_granularity", 0.1)
    if sim_time <= 0 or gran <= 0 or agran <= 0:
        return None  # the typed config names the bad value
    points = max(sim_time * max(num("max_vel_trans", 0.55), abs(num("max_vel_x", 0.55))) / gran,
                 sim_time * num("max_vel_theta", 1.0) / agran)
    if points > DWA_MAX_POINTS_PER_TRAJECTORY:
        return "sim_time", (f"sim_time {sim_time:g} s at sim_granularity {gran:g} m simulates {points:.3g} points per "
                            f"trajectory (at most {DWA_MAX_POINTS_PER_TRAJECTORY}: shorten sim_time or coarsen the "
                            f"granularities)")
    total = points * num("vx_samples", 3) * num("vth_samples", 20)
    if total > DWA_MAX_POINTS_PER_CYCLE:
        return "vx_samples", (f"vx_samples × vth_samples × {points:.0f} points is {total:.3g} per cycle (at most "
                              f"{DWA_MAX_POINTS_PER_CYCLE:.0e}: fewer samples)")
    return None
