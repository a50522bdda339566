"""The whole paper end to end: collect → analyze → train → experiment → report.md."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ctxnav.data.backends import Backend
from ctxnav.data.campaign import CampaignSpec, quick_spec
from ctxnav.experiments.claims import analysis_claims, claims_markdown, experiment_claims, model_claims


@dataclass(frozen=True)
class ReproduceSettings:
    """Sizes of the reproduction (quick: the demo / CI size)."""

    campaign: CampaignSpec
    experiment_runs: int
    quick: bool
    missions: tuple[int, ...] = (1, 2, 3)
    robot: str | None = None  # a packaged robot's name or a robot YAML (None: the Boxer)
    nav_settings: tuple[str, ...] = ()  # nav-stack YAMLs merged in order (none: paper.yaml)

    @classmethod
    def make(cls, quick: bool, *, robot: str | None = None, nav_settings: tuple[str, ...] = ()) -> ReproduceSettings:
        """Return the full paper-size settings or the quick ones."""
        campaign = (quick_spec() if quick else CampaignSpec()).model_copy(
            update={"robot": robot, "nav_settings": list(nav_settings)})
        return cls(campaign=campaign, experiment_runs=2 if quick else 4, quick=quick, robot=robot,
                   nav_settings=tuple(nav_settings))


def reproduce(out_dir: str | Path, settings: ReproduceSettings, *, backend: Backend | None = None,
              progress: bool = True, say: Callable[[str], None] = print) -> Path:
    """Run every stage into ``out_dir/{data,analysis,models,experiment}`` and write ``out_dir/report.md``.

    Raises:
        OutputDirError: ``out_dir`` or a stage's directory is something ctxnav did not write (checked first).
    """
    from ctxnav.data import load
    from ctxnav.data.analysis import analyze, write_report
    from ctxnav.data.collect import collect
    from ctxnav.data.outdir import check_output_dir, prepare_output_dir
    from ctxnav.experiments.experiment import run_experiment
    from ctxnav.models import train_models

    root = prepare_output_dir(out_dir, "reproduce")
    for sub, kind in (("data", "campaign"), ("analysis", "analysis"), ("models", "models"),
                      ("experiment", "experiment")):
        check_output_dir(root / sub, kind)  # refuse a stage's directory now, not after the stages before it
    timings: dict[str, float] = {}
    t = time.perf_counter()
    say("1/4 collect: every configuration through the corridors and the store")
    report = collect(root / "data", settings.campaign, backend=backend, progress=progress, warn=say)
    timings["collect"] = time.perf_counter() - t
    t = time.perf_counter()
    say("2/4 analyze: correlations of the environment metrics with safety and performance")
    corridor = load(root / "data", env_prefix="corridor")
    analysis = analyze(corridor)
    write_report(analysis, root / "analysis")
    timings["analyze"] = time.perf_counter() - t
    t = time.perf_counter()
    say(f"3/4 train: safety models on {analysis.best_narrowness} and {analysis.best_density}")
    frame = load(root / "data")
    training = train_models(frame, root / "models", features=(analysis.best_narrowness, analysis.best_density),
                            progress=progress)
    timings["train"] = time.perf_counter() - t
    t = time.perf_counter()
    say("4/4 experiment: store missions × S0, S1, MROS, MROS_qm")
    exp = run_experiment(root / "experiment", models_dir=root / "models", runs=settings.experiment_runs,
                         missions=settings.missions, backend=backend, progress=progress, warn=say,
                         robot=settings.robot, nav_settings=settings.nav_settings)
    timings["experiment"] = time.perf_counter() - t
    scores = pd.read_csv(root / "models" / "scores.csv")
    path = write_reproduce_report(root, settings, analysis.best_narrowness, analysis.best_density, scores,
                                  exp.summary, timings, report.failed + len(exp.failures),
                                  getattr(training, "chosen", None))
    say(f"wrote {path}")
    return path


def validation_markdown(scores: pd.DataFrame) -> list[str]:
    """Return the two store validations of the chosen models, per configuration and summarised.

    Ours (``validation``): every store run (3 missions × seeds, each seed its own layout). The paper's
    (``validation_paper``): one store run per configuration, all on one shared layout, predictions and
    targets clipped at 1. Older ``scores.csv`` files without the paper's split give ours alone.
    """
    if "chosen" in scores.columns:
        scores = scores[scores["chosen"].astype(bool)]
    ours = scores[scores["split"] == "validation"].set_index("config")
    if ours.empty:
        return []
    paper = scores[scores["split"] == "validation_paper"].set_index("config")
    lines = ["| config | family | sampling | store R² (ours: all runs) | store MSE | store R² (paper's: one run, "
             "shared layout, clipped at 1) | store MSE |", "|---|---|---|---|---|---|---|"]
    for config, r in ours.iterrows():
        p = paper.loc[config] if config in paper.index else None
        sampling = r["sampling"] if "sampling" in ours.columns else "rows"
        lines.append(f"| {config} | {r['family']} | {sampling} | {_fmt(r['r2'], 3)} | {_fmt(r['mse'], 4)} | "
                     f"{_fmt(None if p is None else p['r2'], 3)} | {_fmt(None if p is None else p['mse'], 4)} |")
    lines.append("")
    for name, frame in (("ours", ours), ("the paper's", paper)):
        r2 = pd.to_numeric(frame["r2"], errors="coerce").dropna() if not frame.empty else pd.Series(dtype=float)
        if len(r2):
            lines.append(f"- Validation, {name}: R² average {r2.mean():.3f}, minimum {r2.min():.3f} over {len(r2)} "
                         "configurations (paper: average 0.85, minimum 0.74).")
        else:
            lines.append(f"- Validation, {name}: no scores.")
    lines.append("")
    return lines


def _fmt(value: object, digits: int) -> str:
    """Return a number with ``digits`` decimals, or a dash for a missing one."""
    if value is None or pd.isna(value):
        return "–"
    return f"{float(value):.{digits}f}"


def write_reproduce_report(root: Path, settings: ReproduceSettings, best_n: str, best_od: str, scores: pd.DataFrame,
                           summary: pd.DataFrame, timings: dict[str, float], failures: int, chosen=None) -> Path:
    """Write report.md: each of the paper's claims and whether our results support it, with numbers."""
    spec = settings.campaign
    n_env = len(spec.corridors.widths) * len(spec.corridors.clutters) * spec.corridors.instances
    lines = [
        "# ctxnav reproduction of *Context-based navigation for ground mobile robot in semi-structured indoor "
        "environment*", "",
        f"Mode: **{'quick' if settings.quick else 'full'}** — {n_env} corridor environment datasets, "
        f"{spec.store.seeds} store seed(s) per mission for validation, {settings.experiment_runs} experiment runs "
        f"per mission and system. Failed runs: {failures}.", "",
        "Wall time per stage: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
        + f" (total {sum(timings.values()):.0f} s).", "",
        "## Environment metrics (paper §III-B)", "", *claims_markdown(analysis_claims(best_n, best_od)), "",
        "Details: `analysis/correlations.md`, heat maps `analysis/heatmap_safety.png`.", "",
        "## Quality models (paper §IV-B)", "", *claims_markdown(model_claims(scores)), "",
    ]
    lines += validation_markdown(scores)
    lines += ["Details: `models/report.md`.", "", "## Experiment (paper §V)", "",
              *claims_markdown(experiment_claims(summary)), "",
              "Table: `experiment/results.md`; figure: `experiment/figure.png`.", ""]
    results_md = root / "experiment" / "results.md"
    if results_md.exists():
        lines += results_md.read_text().splitlines()[2:]
    from ctxnav.data.atomic import write_text

    path = root / "report.md"
    write_text(path, "\n".join(lines) + "\n")
    return path
