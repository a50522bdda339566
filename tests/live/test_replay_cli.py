"""ctxnav live replay: a mission's bag through the live core with mros_qm and trained models."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from ctxnav.cli import app
from ctxnav.live.core import DECISION_COLUMNS
from ctxnav.live.replay import read_requests
from ctxnav.models import train_models
from ctxnav.models.synthetic import synthetic_campaign
from ctxnav.observe import ObserverSuite, observe_bag

runner = CliRunner()
CONFIGS = ("dwa_v1_a0_b0", "dwa_v2_a1_b0", "dwa_v2_a0_b1", "teb_v2_a1_b1")


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models")
    train_models(synthetic_campaign(configs=CONFIGS, n_instances=2, steps=120, seed=1), out,
                 families=("linear", "polynomial"))
    return out


def test_replay_writes_rows_requests_and_log(mission_bag: Path, models_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "live"
    result = runner.invoke(app, ["live", "replay", str(mission_bag), "--models", str(models_dir),
                                 "--system", "mros_qm", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["log.txt", "metrics.parquet", "requests.jsonl"]
    live = pd.read_parquet(out / "metrics.parquet")
    expected = observe_bag(mission_bag, tmp_path / "observed.parquet")
    assert list(live.columns) == [*expected.columns, *DECISION_COLUMNS]
    for column in ("safety", *(c for c in ObserverSuite().columns if c.startswith("narrowness"))):
        np.testing.assert_array_equal(live[column].to_numpy(), expected[column].to_numpy(), err_msg=column)
    requests = read_requests(out / "requests.jsonl")
    switches = [r for r in requests if r["step"] == 0]
    assert len(switches) == int((live["decision"] == "switch").sum())
    assert all(r["node"].startswith("/move_base") and r["parameters"] for r in requests)
    # a decision is taken at every reasoning slot: once a second from the first row
    assert int(live["decision"].isin(["keep", "switch"]).sum()) == int(live["t"].iloc[-1] - live["t"].iloc[0])
    assert f"{len(live)} rows, {len(requests)} requests ({len(switches)} switches), 0 decisions skipped" \
        in " ".join(result.output.split())
    assert (out / "log.txt").read_text().count(" switch ") == len(switches)


@pytest.mark.parametrize(("args", "message"), [
    (["--system", "mros_qm"], r"--system mros_qm needs --models DIR"),
    (["--system", "mros-qm"], r"unknown system 'mros-qm'"),
    (["--system", "fixed:dwa_v1_a0_b0", "--map-file", "missing.yaml"],
     r"missing\.yaml: cannot read reconfiguration map"),
    (["--system", "fixed:dwa_v1_a0_b0", "--scan-topic", "/front/scan"], r"topic /front/scan not in bag; it has: "),
])
def test_replay_errors_are_one_line(mission_bag: Path, tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "live"
    result = runner.invoke(app, ["live", "replay", str(mission_bag), "--out", str(out), *args])
    assert result.exit_code == 2, result.output
    text = " ".join(result.output.split())
    assert text.startswith("error: ") and re.search(message, text), text
    assert not out.exists()


def test_replay_refuses_a_non_empty_directory(mission_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "taken"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    result = runner.invoke(app, ["live", "replay", str(mission_bag), "--system", "fixed:dwa_v1_a0_b0",
                                 "--out", str(out)])
    assert result.exit_code == 2 and "output directory exists and is not empty" in result.output
    assert [p.name for p in out.iterdir()] == ["mine.txt"]


def test_replay_of_a_missing_bag(tmp_path: Path) -> None:
    result = runner.invoke(app, ["live", "replay", str(tmp_path / "nope.bag"), "--system", "fixed:dwa_v1_a0_b0",
                                 "--out", str(tmp_path / "live")])
    assert result.exit_code == 2
    assert re.search(r"error: .*nope\.bag: no such bag file or directory", " ".join(result.output.split()))
    assert not (tmp_path / "live").exists()


def test_a_map_must_cover_the_knowledge_base(mission_bag: Path, models_dir: Path, tmp_path: Path) -> None:
    narrow = tmp_path / "one.yaml"
    text = (Path(__file__).parents[2] / "src/ctxnav/configs/reconfig/move_base.yaml").read_text()
    narrow.write_text(text.replace("configurations: all", "configurations: [dwa_v1_a0_b0, dwa_v2_a1_b0]"))
    result = runner.invoke(app, ["live", "replay", str(mission_bag), "--models", str(models_dir), "--system", "mros",
                                 "--map-file", str(narrow), "--out", str(tmp_path / "live")])
    assert result.exit_code == 2
    assert re.search(r"one\.yaml: the knowledge base's configurations dwa_v2_a0_b1, teb_v2_a1_b1 are not in this "
                     r"reconfiguration map", " ".join(result.output.split())), result.output
