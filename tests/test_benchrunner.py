"""``ctxnav bench`` finds the benchmarks in a clone and in an installed package's data directory."""

from __future__ import annotations

import sys
from pathlib import Path

from ctxnav import benchrunner


def test_a_clone_uses_its_benchmarks_folder(monkeypatch):
    monkeypatch.delenv("CTXNAV_BENCHMARKS", raising=False)
    assert benchrunner.benchmarks_dir() == Path(__file__).resolve().parents[1] / "benchmarks"
    assert {"sim", "teb", "loop", "reason"} <= set(benchrunner.available_benchmarks())


def test_an_installed_package_uses_the_prefix_share_folder(monkeypatch, tmp_path):
    installed = tmp_path / "share" / "ctxnav" / "benchmarks"
    installed.mkdir(parents=True)
    (installed / "harness.py").write_text("")
    (installed / "bench_x.py").write_text("def run(quick=False):\n    return [{'benchmark': 'x', 'value': 1.0}]\n")
    monkeypatch.delenv("CTXNAV_BENCHMARKS", raising=False)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(benchrunner, "__file__", str(tmp_path / "lib" / "python3" / "site-packages" / "ctxnav"
                                                     / "benchrunner.py"))
    assert benchrunner.benchmarks_dir() == installed
    assert benchrunner.run_benchmark(benchrunner.available_benchmarks()["x"]) == [{"benchmark": "x", "value": 1.0}]


def test_repeated_rounds_give_the_median_round_and_the_range():
    rounds = [[{"benchmark": "a", "value": v, "ratio": r, "baseline_value": b}, {"benchmark": "b", "value": 10.0}]
              for v, r, b in ((3.0, 0.7, 30), (1.0, 0.9, 10), (2.0, 0.8, 20))]
    a, b = benchrunner.combine_repeats(rounds)
    # the median round is kept whole: its value with its own baseline
    assert (a["value"], a["baseline_value"], a["ratio"]) == (2.0, 20, 0.8)
    assert a["runs"] == [3.0, 1.0, 2.0] and a["range"] == [1.0, 3.0] and a["ratio_range"] == [0.7, 0.9]
    assert b["runs"] == [10.0, 10.0, 10.0] and "ratio_range" not in b


def test_an_even_count_keeps_the_lower_middle_round():
    rounds = [[{"benchmark": "a", "value": v}] for v in (4.0, 1.0, 3.0, 2.0)]
    assert benchrunner.combine_repeats(rounds)[0]["value"] == 2.0


def test_bench_repeat_runs_rounds_and_prints_the_median(monkeypatch, tmp_path):
    import json

    from typer.testing import CliRunner

    from ctxnav.cli import app

    folder = tmp_path / "benchmarks"
    folder.mkdir()
    (folder / "harness.py").write_text("")
    # each round imports the module afresh: the count of rounds so far lives in a file
    (folder / "bench_x.py").write_text(
        f"from pathlib import Path\n_f = Path({str(tmp_path / 'n')!r})\n"
        "def run(quick=False):\n    n = int(_f.read_text()) + 1 if _f.exists() else 1\n    _f.write_text(str(n))\n"
        "    return [{'benchmark': 'x', 'value': float(n), 'unit': 'u'}]\n")
    monkeypatch.setenv("CTXNAV_BENCHMARKS", str(folder))
    out = CliRunner().invoke(app, ["bench", "x", "--repeat", "3", "--json"])
    assert out.exit_code == 0, out.output
    fig = json.loads(out.output.strip())
    assert fig["value"] == 2.0 and fig["runs"] == [1.0, 2.0, 3.0]
    bad = CliRunner().invoke(app, ["bench", "x", "--repeat", "0"])
    assert bad.exit_code == 2 and "--repeat" in bad.output


def test_the_table_folds_long_benchmark_names_instead_of_cutting_them(monkeypatch, tmp_path):
    from typer.testing import CliRunner

    from ctxnav.cli import app

    folder = tmp_path / "benchmarks"
    folder.mkdir()
    (folder / "harness.py").write_text("")
    names = ["loop_budget_dwa_local_costmap", "loop_budget_dwa_local_planner"]
    (folder / "bench_x.py").write_text(
        "def run(quick=False):\n"
        f"    return [{{'benchmark': n, 'value': 1.0, 'unit': 'us per step', 'baseline': 'whole step (CPU)',"
        f" 'ratio': 0.5}} for n in {names!r}]\n")
    monkeypatch.setenv("CTXNAV_BENCHMARKS", str(folder))
    monkeypatch.setenv("COLUMNS", "60")
    out = CliRunner().invoke(app, ["bench", "x"])
    assert out.exit_code == 0, out.output
    # the first column's pieces, joined line by line, spell each whole name
    firsts = [line.split("│")[1].strip() for line in out.output.splitlines() if line.startswith("│")]
    joined = "".join(firsts)
    assert all(name in joined for name in names) and "…" not in out.output
