"""Pictures of scenarios and missions: the map's aspect ratio, the title, few labels, fixed obstacles drawn."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Circle, Polygon
from PIL import Image

from ctxnav.nav.plot import save_mission_figure
from ctxnav.world.plot import MAX_AREA_LABELS, draw_scenario, figure_size, save_scenario_figure
from ctxnav.world.scenario import Scenario, ScenarioFile, SpawnArea
from tests.helpers import box_room


def _scenario(width: float, height: float, areas: int = 0, fixed: list | None = None) -> Scenario:
    spawn = [SpawnArea(area=(1.0 + 0.3 * i, 0.5, 1.2 + 0.3 * i, 1.0), count=0) for i in range(areas)]
    spec = ScenarioFile(version=2, name="pic", map="m.yaml", start=(1.0, height / 2, 0.0),
                        goal=(width - 1.0, height / 2, 0.0), obstacles=spawn, fixed_obstacles=fixed or [])
    return Scenario(spec=spec, grid_map=box_room(width, height))


def test_figure_size_keeps_the_aspect_ratio_of_the_world():
    # the axes get (9 - 1) in of height for 12 m: 2/3 in per metre, so 4 m are 2.67 in wide (+ 1.2 in margins)
    w, h = figure_size(4.0, 12.0)
    assert (w, h) == (pytest.approx(4.0 * 8.0 / 12.0 + 1.2), 9.0)
    w, h = figure_size(30.0, 10.0)
    assert (w, h) == (12.0, pytest.approx(10.0 * 10.8 / 30.0 + 1.0))


def test_tall_and_wide_maps_give_tall_and_wide_pictures(tmp_path):
    tall = Image.open(save_scenario_figure(_scenario(4.0, 12.0), tmp_path / "tall.png"))
    wide = Image.open(save_scenario_figure(_scenario(12.0, 4.0), tmp_path / "wide.png"))
    assert tall.height > 1.8 * tall.width
    assert wide.width > 1.8 * wide.height
    xy = np.column_stack([np.full(50, 2.0), np.linspace(1.0, 11.0, 50)])
    mission = Image.open(save_mission_figure(_scenario(4.0, 12.0), xy, tmp_path / "m.png", safety=np.ones(50),
                                             title="a long title that must stay whole · reached in 12.3 s"))
    assert mission.height > 1.5 * mission.width


def test_spawn_areas_are_named_only_when_there_are_few():
    fig, ax = plt.subplots()
    draw_scenario(ax, _scenario(12.0, 4.0, areas=MAX_AREA_LABELS))
    assert len(ax.texts) == MAX_AREA_LABELS
    ax.clear()
    draw_scenario(ax, _scenario(12.0, 4.0, areas=MAX_AREA_LABELS + 1))
    assert len(ax.texts) == 0
    plt.close(fig)


def test_fixed_obstacles_are_drawn_once_filled():
    fixed = [{"shape": "cylinder", "x": 5.0, "y": 3.0, "radius": 0.3},
             {"shape": "box", "x": 7.0, "y": 1.0, "size": [0.4, 0.8]},
             {"shape": "polygon", "x": 9.0, "y": 3.0, "points": [[0, 0], [0.5, 0], [0, 0.5]], "static": True}]
    sc = _scenario(12.0, 4.0, fixed=fixed)
    fig, ax = plt.subplots()
    # the simulator's list: the fixed pieces, then one spawned cylinder
    from ctxnav.world.scenario import Obstacle

    spawned = Obstacle("cylinder", 3.0, 1.0, 0.4)
    draw_scenario(ax, sc, [*sc.spec.sensed_fixed(), spawned])
    discs = [p for p in ax.patches if isinstance(p, Circle) and p.get_radius() in (0.3, 0.2)]
    assert sorted(p.get_radius() for p in discs) == [0.2, 0.3]  # the fixed cylinder and the spawned one
    polygons = [p for p in ax.patches if isinstance(p, Polygon) and len(p.get_xy()) in (4, 5)]
    assert any(np.allclose(np.asarray(p.get_xy())[:4].min(axis=0), (6.8, 0.6)) for p in polygons)
    assert not ax.lines  # the box's edges are not drawn again as segments
    labels = ax.get_legend_handles_labels()[1]
    assert "fixed obstacle" in labels and "fixed, in the map" in labels
    plt.close(fig)
