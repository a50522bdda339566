"""Locate and run the speed benchmarks kept in the repository's ``benchmarks/`` folder."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Any


def benchmarks_dir() -> Path:
    """Return the benchmarks folder: ``$CTXNAV_BENCHMARKS`` or ``benchmarks/`` beside ``src/`` of a clone."""
    env = os.environ.get("CTXNAV_BENCHMARKS")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "benchmarks"


def available_benchmarks() -> dict[str, Path]:
    """Return benchmark name → module path for every ``bench_<name>.py``."""
    folder = benchmarks_dir()
    return {p.stem.removeprefix("bench_"): p for p in sorted(folder.glob("bench_*.py"))}


def run_benchmark(path: Path, *, quick: bool = False) -> list[dict[str, Any]]:
    """Import one benchmark module and return its figures."""
    import sys

    folder = str(path.parent)
    if folder not in sys.path:
        sys.path.insert(0, folder)  # lets benchmark modules import the shared harness
    spec = importlib.util.spec_from_file_location(f"ctxnav_bench_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load benchmark {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses defined in the module look themselves up here
    spec.loader.exec_module(module)
    return list(module.run(quick=quick))
