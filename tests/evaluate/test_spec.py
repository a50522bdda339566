"""Parsing what to evaluate: configuration groups, seeds, scenario specs, and the errors for bad input."""

from __future__ import annotations

import pytest

from ctxnav.evaluate import EvaluateError, parse_configs, parse_scenarios, parse_seeds
from ctxnav.evaluate.spec import MAX_SEEDS, parse_workers
from ctxnav.nav.configs import load_configurations
from ctxnav.world.errors import ScenarioError
from tests.helpers import ROOM_SCENARIO, write_room_scenario


@pytest.fixture(scope="module")
def configurations():
    return load_configurations()


def test_config_groups(configurations):
    assert len(parse_configs("all", configurations)) == 16
    dwa = parse_configs("dwa", configurations)
    assert len(dwa) == 8 and all(name.startswith("dwa_") for name in dwa)
    assert parse_configs("teb_v1_a0_b0,dwa_v1_a0_b0", configurations) == ("dwa_v1_a0_b0", "teb_v1_a0_b0")
    assert len(parse_configs("teb, dwa_v1_a0_b0,dwa_v1_a0_b0", configurations)) == 9


@pytest.mark.parametrize(("text", "message"), [
    ("dwa_v9", "--configs: unknown configuration 'dwa_v9' (use all, dwa, teb"),
    ("dwa,", "--configs: empty name"),
])
def test_bad_configs(configurations, text, message):
    with pytest.raises(EvaluateError) as info:
        parse_configs(text, configurations)
    assert str(info.value).startswith(message)


@pytest.mark.parametrize(("text", "seeds"), [("0-4", (0, 1, 2, 3, 4)), ("0,3,7", (0, 3, 7)), ("7,0,3,3", (0, 3, 7)),
                                             ("5", (5,)), ("0-2, 9", (0, 1, 2, 9)), ("4-4", (4,))])
def test_seeds(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize(("text", "message"), [
    ("3-1", "range '3-1' runs backwards (write the smaller seed first, e.g. 1-3)"),
    ("x", "'x' is not a seed"), ("", "'' is not a seed"), ("1.5", "'1.5' is not a seed"),
    ("-1", "negative seed"), ("0,-2", "negative seed in '-2'"), ("-3-1", "negative seed"),
    (f"0-{MAX_SEEDS}", "seeds (at most"),
])
def test_bad_seeds(text, message):
    with pytest.raises(EvaluateError, match=r"^--seeds: ") as info:
        parse_seeds(text)
    assert message in str(info.value)


def test_workers():
    assert parse_workers(None) is None and parse_workers(2) == 2
    with pytest.raises(EvaluateError, match=r"^--workers: must be at least 1, got 0"):
        parse_workers(0)


def test_generated_scenarios():
    store = parse_scenarios(["store"])
    assert [s.scenario_type for s in store] == ["store_m1", "store_m2", "store_m3"]
    assert all(s.family == "store" and s.mission == i + 1 for i, s in enumerate(store))
    corridors = parse_scenarios(["corridor"])
    assert [s.scenario_type for s in corridors] == ["corridor_w4_C8", "corridor_w4_C4", "corridor_w3_C8",
                                                    "corridor_w3_C4"]
    (one,) = parse_scenarios(["corridor:w3_C4"])
    assert (one.scenario_type, one.width_m, one.clutter_m2, one.family) == ("corridor_w3_C4", 3.0, 4.0, "corridor")
    assert parse_scenarios(["corridor:w2.5_C4"])[0].scenario_type == "corridor_w2.5_C4"
    # asked twice, kept once, in the order first asked
    assert [s.scenario_type for s in parse_scenarios(["store:2", "store", "store:1"])] == ["store_m2", "store_m1",
                                                                                         "store_m3"]


def test_scenario_file_type_is_env_type_or_name(tmp_path):
    named = write_room_scenario(tmp_path / "a", ROOM_SCENARIO)
    (spec,) = parse_scenarios([str(named)])
    assert (spec.scenario_type, spec.kind, spec.family) == ("room", "file", None)
    typed = write_room_scenario(tmp_path / "b", ROOM_SCENARIO + "env_type: my_room\n")
    assert parse_scenarios([str(typed)])[0].scenario_type == "my_room"
    assert len(parse_scenarios([str(named), str(named)])) == 1


@pytest.mark.parametrize(("spec", "message"), [
    ("store:4", "--scenarios: no store mission '4' in 'store:4' (use store:1, store:2 or store:3)"),
    ("store:x", "no store mission 'x'"),
    ("corridor:w3", "'corridor:w3' is not a corridor type"),
    ("corridor:w0.5_C4", "the width must be > 0.6 m"),
    ("shop", "--scenarios: unknown scenario 'shop' (use store, store:N, corridor, corridor:wW_CC, a scenario YAML, "
             "a folder or a glob of them)"),
    ("nowhere/scenario.yaml", "--scenarios: nowhere/scenario.yaml: no such scenario file"),
])
def test_bad_scenario_specs(spec, message):
    with pytest.raises(EvaluateError) as info:
        parse_scenarios([spec])
    assert message in str(info.value)


def test_scenario_type_conflicts_and_reserved_names(tmp_path):
    clash = write_room_scenario(tmp_path / "a", ROOM_SCENARIO + "env_type: store_m1\n")
    with pytest.raises(EvaluateError, match="are both of scenario type 'store_m1'"):
        parse_scenarios(["store:1", str(clash)])
    reserved = write_room_scenario(tmp_path / "b", ROOM_SCENARIO + "env_type: store\n")
    with pytest.raises(EvaluateError, match="is the name of an aggregated row"):
        parse_scenarios([str(reserved)])
    slashed = write_room_scenario(tmp_path / "c", ROOM_SCENARIO + "env_type: a/b\n")
    with pytest.raises(EvaluateError, match="cannot name a directory"):
        parse_scenarios([str(slashed)])
    broken = tmp_path / "broken.yaml"
    broken.write_text("version: 1\nname: x\n")
    with pytest.raises(ScenarioError):
        parse_scenarios([str(broken)])
