"""A robot file with another footprint and limits drives with its own DWA parameters from a ROS YAML.

The packaged ``compact`` robot (0.42 × 0.33 m about ``base_link``, 2 m/s) gets a ROS-style
``dwa_local_planner_params.yaml`` loaded over the paper's settings, as a move_base launch file stacks
``rosparam`` files. The Boxer's configurations cap the speed at 0.8 m/s; the file allows 1.5 m/s.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import ndimage
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.nav.configs import load_configurations
from ctxnav.nav.costmap import INSCRIBED, LETHAL
from ctxnav.nav.mission import MissionRunner
from ctxnav.nav.settings import load_nav_settings
from ctxnav.world.robot import resolve_robot
from ctxnav.world.scenario import load_scenario

cli = CliRunner()
BOXER_MAX_VEL_X = 0.8  # dwa_v1_a0_b0's max_vel_x
DWA_PARAMS = """# dwa_local_planner parameters of the compact robot (loaded into move_base's namespace)
DWAPlannerROS:
  max_vel_x: 1.5
  max_vel_trans: 1.5
  min_vel_x: -0.3
  acc_lim_x: 2.5
  acc_lim_theta: 3.2
  max_vel_theta: 2.0
  min_vel_trans: 0.0
  sim_time: 1.5
  vx_samples: 8
  vth_samples: 16
  path_distance_bias: 32
  goal_distance_bias: 24
"""
# the compact footprint's half width plus the paper's footprint_padding 0.01 m (the Boxer's would be 0.285 m)
COMPACT_INSCRIBED_M = 0.165 + 0.01


@pytest.fixture(scope="module")
def corridor(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Write the 4 m training corridor with clutter 8 and the compact robot's DWA file."""
    out = tmp_path_factory.mktemp("compact")
    result = cli.invoke(app, ["scenario", "corridor", "--width", "4", "--clutter", "8", "--out", str(out / "c")])
    assert result.exit_code == 0, result.output
    params = out / "dwa_local_planner_params.yaml"
    params.write_text(DWA_PARAMS)
    return out / "c" / "scenario.yaml", params


@pytest.mark.slow
def test_compact_robot_drives_with_the_yaml_dwa_parameters(tmp_path: Path, corridor: tuple[Path, Path]) -> None:
    scenario, params = corridor
    run_dir = tmp_path / "run"
    result = cli.invoke(app, ["run", str(scenario), "--config", "dwa_v1_a0_b0", "--robot", "compact",
                              "--nav-settings", "paper", "--nav-settings", str(params), "--out", str(run_dir)])
    assert result.exit_code == 0, result.output
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["outcome"] == "reached"
    assert summary["contacts"] == 0
    speeds = pd.read_parquet(run_dir / "timeseries.parquet")["v"].to_numpy()
    # faster than the configuration allows on its own: the file's max_vel_x replaced it ...
    assert speeds.max() > BOXER_MAX_VEL_X + 0.1
    # ... and the file's, not the robot's 2 m/s, is the cap
    assert speeds.max() <= 1.5 + 1e-9
    assert speeds.min() >= -0.3 - 1e-9


class InscribedBand:
    """Record the widest distance from a lethal cell at which the local costmap still holds an inscribed cost."""

    def __init__(self) -> None:
        self.widths: list[float] = []
        self.cycle = 0

    def observe(self, t: float, state: object, scan: object, plan: object, local_costmap: object, *,
                contact: bool = False) -> dict[str, float]:
        """Measure every 20th cycle (a distance transform of the 5 × 5 m window is not free)."""
        self.cycle += 1
        costs = local_costmap.costs  # type: ignore[attr-defined]
        if self.cycle % 20 == 0 and (costs == LETHAL).any():
            res = local_costmap.resolution  # type: ignore[attr-defined]
            distance = ndimage.distance_transform_edt(costs != LETHAL) * res
            # the static map is inflated beyond the window, so walls just outside it inflate its edge: skip 0.25 m
            m = int(round(0.25 / res))
            inner = costs[m:-m, m:-m] == INSCRIBED
            if inner.any():
                self.widths.append(float(distance[m:-m, m:-m][inner].max()))
        return {}


@pytest.mark.slow
def test_costmap_inflates_by_the_compact_footprint(corridor: tuple[Path, Path]) -> None:
    scenario, params = corridor
    robot = resolve_robot("compact")
    runner = MissionRunner(load_scenario(scenario), load_configurations(), robot=robot,
                           settings=load_nav_settings(["paper", params]))
    band = InscribedBand()
    result = runner.run("dwa_v1_a0_b0", seed=0, observer=band)
    assert result.outcome == "reached"
    assert len(band.widths) > 5
    # costmap_2d: cost 253 within the inscribed radius of a lethal cell, below it beyond; 1 cm cells
    resolution = runner.settings.local_costmap.resolution
    assert max(band.widths) <= COMPACT_INSCRIBED_M + 1e-9
    assert max(band.widths) >= COMPACT_INSCRIBED_M - resolution
    assert max(row["v"] for row in result.rows) > BOXER_MAX_VEL_X + 0.1
    # the planner got the same robot: its footprint, not the Boxer's, is what the simulator moves
    assert runner.sim.robot.name == "compact" and runner.robot.polygon.width_m == pytest.approx(0.33)


@pytest.mark.parametrize(("text", "key"), [
    ("DWAPlannerROS:\n  max_vel_xx: 1.5\n", "DWAPlannerROS.max_vel_xx"),
    ("controller_frequency: -5.0\n", "move_base.controller_frequency"),
    ("move_base:\n  controller_frequency: -5.0\n", "move_base.controller_frequency"),
])
def test_bad_settings_file_is_one_line_naming_file_and_key(tmp_path: Path, corridor: tuple[Path, Path],
                                                           text: str, key: str) -> None:
    scenario, _ = corridor
    bad = tmp_path / "bad_params.yaml"
    bad.write_text(text)
    result = cli.invoke(app, ["run", str(scenario), "--config", "dwa_v1_a0_b0", "--robot", "compact",
                              "--nav-settings", "paper", "--nav-settings", str(bad), "--out", str(tmp_path / "r")])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("error:") and str(bad) in lines[0] and f"'{key}'" in lines[0], lines[0]
    assert not (tmp_path / "r").exists()


def test_inscribed_radius_of_the_compact_footprint() -> None:
    # the hand-computed figure the closed-loop test checks against
    polygon = resolve_robot("compact").polygon
    assert polygon.inscribed_radius_m == pytest.approx(0.165)
    assert np.isclose(polygon.width_m, 0.33) and np.isclose(polygon.length_m, 0.42)
