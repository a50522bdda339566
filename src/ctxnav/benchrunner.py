"""Locate and run the speed benchmarks kept in the repository's ``benchmarks/`` folder.

A clone (or an editable install) runs them from ``benchmarks/`` beside ``src/``; a wheel installs the same
files as data under ``<prefix>/share/ctxnav/benchmarks`` (``pyproject.toml``'s ``data-files``).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Any

INSTALLED = Path("share") / "ctxnav" / "benchmarks"


def benchmark_dirs() -> list[Path]:
    """Return where the benchmarks may be, in order: a clone's ``benchmarks/``, then the install prefixes."""
    import site
    import sys
    import sysconfig

    here = Path(__file__).resolve()
    places = [here.parents[2] / "benchmarks"]  # src/ctxnav/benchrunner.py in a clone
    # <prefix>/lib/pythonX.Y/site-packages/ctxnav (POSIX) or <prefix>/Lib/site-packages/ctxnav (Windows)
    places += [here.parents[k] / INSTALLED for k in (4, 3) if len(here.parents) > k]
    prefixes = [sysconfig.get_path("data"), sys.prefix, getattr(site, "USER_BASE", None)]
    places += [Path(p) / INSTALLED for p in prefixes if p]
    return list(dict.fromkeys(places))


def benchmarks_dir() -> Path:
    """Return the benchmarks folder: ``$CTXNAV_BENCHMARKS``, else the first of ``benchmark_dirs`` that exists."""
    env = os.environ.get("CTXNAV_BENCHMARKS")
    if env:
        return Path(env)
    places = benchmark_dirs()
    return next((p for p in places if (p / "harness.py").is_file()), places[0])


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


def combine_repeats(rounds: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Merge the figures of repeated rounds into one figure per benchmark name: the median and the range.

    Each merged figure is the round whose value is the median (the lower middle one of an even count), so its
    baseline and details belong to one real run, with ``runs`` (every round's value, in round order), ``range``
    ([min, max]) and ``ratio_range`` when the figures have a ratio. Names keep their first round's order.
    """
    by_name: dict[str, list[dict[str, Any]]] = {}
    for figures in rounds:
        for fig in figures:
            by_name.setdefault(fig["benchmark"], []).append(fig)
    merged = []
    for figs in by_name.values():
        ordered = sorted(figs, key=lambda f: f["value"])
        out = dict(ordered[(len(ordered) - 1) // 2])
        values = [f["value"] for f in figs]
        out["runs"] = values
        out["range"] = [min(values), max(values)]
        ratios = [f["ratio"] for f in figs if isinstance(f.get("ratio"), (int, float))]
        if ratios:
            out["ratio_range"] = [min(ratios), max(ratios)]
        merged.append(out)
    return merged
