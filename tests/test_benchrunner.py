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
