"""The whole paper end to end: collect → analyze → train → experiment → report.md."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from ctxnav.data.backends import Backend, SerialBackend
from ctxnav.data.campaign import CampaignSpec, quick_spec
from ctxnav.experiments.claims import analysis_claims, claims_by_protocol_markdown, claims_markdown, model_claims
from ctxnav.experiments.experiment import ALL_SYSTEMS, PAPER_SYSTEMS
from ctxnav.experiments.paper_results import paper_comparison_markdown


class ReproduceSettings(BaseModel):
    """Sizes of the reproduction (quick: the demo / CI size)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    campaign: CampaignSpec
    experiment_runs: int = Field(ge=1)
    quick: bool
    missions: tuple[int, ...] = (1, 2, 3)
    robot: str | None = None  # a packaged robot's name or a robot YAML (None: the Boxer)
    nav_settings: tuple[str, ...] = ()  # nav-stack YAMLs merged in order (none: paper.yaml)
    paper_runs: int = Field(5, ge=2)  # the paper protocol's runs (run 0 dropped)
    paper_systems: tuple[str, ...] = ALL_SYSTEMS
    # the oracle needs every design's run on every layout: 16 runs per seeded layout, left out of --quick
    seeded_systems: tuple[str, ...] = ALL_SYSTEMS
    relaunch_s: float | None = None  # None: the paper protocol's default (checked by protocol_settings)

    @classmethod
    def make(cls, quick: bool, *, robot: str | None = None, nav_settings: tuple[str, ...] = (),
             relaunch_s: float | None = None) -> ReproduceSettings:
        """Return the full paper-size settings or the quick ones."""
        campaign = (quick_spec() if quick else CampaignSpec()).model_copy(
            update={"robot": robot, "nav_settings": list(nav_settings)})
        return cls(campaign=campaign, experiment_runs=2 if quick else 4, quick=quick, robot=robot,
                   nav_settings=tuple(nav_settings),
                   seeded_systems=(*PAPER_SYSTEMS, "random") if quick else ALL_SYSTEMS, relaunch_s=relaunch_s)


def reproduce(out_dir: str | Path, settings: ReproduceSettings, *, backend: Backend | None = None,
              progress: bool = True, say: Callable[[str], None] = print) -> Path:
    """Run every stage into ``out_dir/{data,analysis,models,models_paper,experiment}`` and write ``report.md``.

    The experiment runs both protocols: the paper's on the paper-family models (``models_paper``), the
    seeded one on the CV-chosen models (``models``).

    Raises:
        OutputDirError: ``out_dir`` or a stage's directory is something ctxnav did not write (checked first).
        ExperimentError: a bad relaunch time (checked first).
    """
    from ctxnav.data import load
    from ctxnav.data.analysis import analyze, write_report
    from ctxnav.data.collect import collect
    from ctxnav.data.outdir import check_output_dir, prepare_output_dir
    from ctxnav.experiments.experiment import PAPER, SEEDED, ExperimentPlan, protocol_settings, run_plans
    from ctxnav.models import train_models
    from ctxnav.models.estimators import PAPER_FAMILY
    from ctxnav.models.training import DEFAULT_FEATURES

    paper = protocol_settings(PAPER, runs=settings.paper_runs, relaunch_s=settings.relaunch_s)
    seeded = protocol_settings(SEEDED, runs=settings.experiment_runs)
    root = prepare_output_dir(out_dir, "reproduce")
    for sub, kind in (("data", "campaign"), ("analysis", "analysis"), ("models", "models"),
                      ("models_paper", "models"), ("experiment", "experiment")):
        check_output_dir(root / sub, kind)  # refuse a stage's directory now, not after the stages before it
    timings: dict[str, float] = {}
    cpu: dict[str, float] = {}
    t, c = time.perf_counter(), _cpu_s()
    say("1/4 collect: every configuration through the corridors and the store")
    report = collect(root / "data", settings.campaign, backend=backend, progress=progress, warn=say)
    timings["collect"], cpu["collect"] = time.perf_counter() - t, _cpu_s() - c
    t, c = time.perf_counter(), _cpu_s()
    say("2/4 analyze: correlations of the environment metrics with safety and performance")
    corridor = load(root / "data", env_prefix="corridor")
    analysis = analyze(corridor)
    write_report(analysis, root / "analysis")
    timings["analyze"], cpu["analyze"] = time.perf_counter() - t, _cpu_s() - c
    t, c = time.perf_counter(), _cpu_s()
    say(f"3/4 train: safety models on {analysis.best_narrowness} and {analysis.best_density} (CV-chosen family), "
        f"and the paper's family on {DEFAULT_FEATURES[0]} and {DEFAULT_FEATURES[1]}")
    frame = load(root / "data")
    workers = _train_workers(backend)
    training = train_models(frame, root / "models", features=(analysis.best_narrowness, analysis.best_density),
                            progress=progress, workers=workers)
    train_models(frame, root / "models_paper", features=DEFAULT_FEATURES, families=(PAPER_FAMILY,),
                 progress=progress, workers=workers)
    timings["train"], cpu["train"] = time.perf_counter() - t, _cpu_s() - c
    t, c = time.perf_counter(), _cpu_s()
    say("4/4 experiment: store missions, paper protocol and seeded protocol")
    plans = [ExperimentPlan(paper, str(root / "models_paper"), settings.paper_systems),
             ExperimentPlan(seeded, str(root / "models"), settings.seeded_systems)]
    exp = run_plans(root / "experiment", plans, missions=settings.missions, backend=backend, progress=progress,
                    warn=say, robot=settings.robot, nav_settings=settings.nav_settings)
    timings["experiment"], cpu["experiment"] = time.perf_counter() - t, _cpu_s() - c
    scores = pd.read_csv(root / "models" / "scores.csv")
    paper_scores = pd.read_csv(root / "models_paper" / "scores.csv")
    from ctxnav.experiments.diagnosis import store_slow_shares

    path = write_reproduce_report(root, settings, analysis.best_narrowness, analysis.best_density, scores,
                                  exp.claims, timings, report.failed + len(exp.failures),
                                  getattr(training, "chosen", None), paper_scores=paper_scores, cpu=cpu,
                                  slow=store_slow_shares(frame))
    say(f"wrote {path}")
    return path


def _train_workers(backend: Backend | None) -> int | None:
    """Return the training stage's worker count: the backend's (serial: 1; none given: every core)."""
    if isinstance(backend, SerialBackend):
        return 1
    # training runs on this machine's processes: a Ray backend's count (if any) caps it as a local one does
    return getattr(backend, "workers", None)


def _cpu_s() -> float:
    """Return the CPU time of this process and its finished children (the pool's workers), s."""
    import os

    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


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
                           claims: list, timings: dict[str, float], failures: int, chosen=None, *,
                           paper_scores: pd.DataFrame | None = None, cpu: dict[str, float] | None = None,
                           slow: dict[str, float] | None = None) -> Path:
    """Write report.md: each of the paper's claims per protocol, and whether our results support it, with numbers.

    ``slow`` (configuration -> share of its store time below half its ``max_vel_x``) lets a failed model
    claim say why.
    """
    spec = settings.campaign
    n_env = len(spec.corridors.widths) * len(spec.corridors.clutters) * spec.corridors.instances
    cpu_line = ("CPU time (this process and its workers): " + ", ".join(f"{k} {v:.0f} s" for k, v in cpu.items())
                + f" (total {sum(cpu.values()):.0f} s).") if cpu else ""
    lines = [
        "# ctxnav reproduction of *Context-based navigation for ground mobile robot in semi-structured indoor "
        "environment*", "",
        f"Mode: **{'quick' if settings.quick else 'full'}** — {n_env} corridor environment datasets, "
        f"{spec.store.seeds} store seed(s) per mission for validation; experiment: paper protocol "
        f"{settings.paper_runs} runs per mission and system (runs 1-{settings.paper_runs - 1} averaged), seeded "
        f"protocol {settings.experiment_runs} runs per mission and system. Failed runs: {failures}.", "",
        "Wall time per stage: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
        + f" (total {sum(timings.values()):.0f} s).", "", *([cpu_line, ""] if cpu_line else []),
        "## Environment metrics (paper §III-B)", "", *claims_markdown(analysis_claims(best_n, best_od)), "",
        "Details: `analysis/correlations.md`, heat maps `analysis/heatmap_safety.png`.", "",
        "## Quality models (paper §IV-B)", "",
        "CV-chosen families (the seeded protocol's models, `models/`):", "",
        *claims_markdown(model_claims(scores, slow)), "",
    ]
    lines += validation_markdown(scores)
    if paper_scores is not None:
        lines += ["The paper's family (the paper protocol's models, `models_paper/`):", "",
                  *claims_markdown(model_claims(paper_scores, slow)), "", *validation_markdown(paper_scores)]
    lines += ["Details: `models/report.md`, `models_paper/report.md`.", "", "## Experiment (paper §V)", "",
              "Each claim per protocol (`docs/protocol.md`); the same as data in `experiment/claims.json`. The "
              "post-processed variant is the paper's own: relaunch windows dropped, the held time subtracted.", "",
              *claims_by_protocol_markdown(claims),
              "Table: `experiment/results.md`; figures: `experiment/figure_paper.png`, `experiment/figure_seeded.png`; "
              "the oracle's hindsight runs: `experiment/hindsight.csv`.", ""]
    summary_csv = root / "experiment" / "summary.csv"
    if summary_csv.exists():
        summary = pd.read_csv(summary_csv)
        protocols = list(dict.fromkeys(summary["protocol"])) if "protocol" in summary else ["seeded"]
        lines += ["## The paper's experiment beside ours", "",
                  "The paper's figures are the means of its Gazebo runs 1-4; ours the means of each protocol's "
                  "averaged runs (`experiment/summary.csv`).", ""]
        for protocol in protocols:
            lines += [f"**{protocol} protocol**", "", *paper_comparison_markdown(summary, protocol), ""]
            if protocol == "paper":
                lines += ["**paper protocol, post-processed as the paper did**", "",
                          *paper_comparison_markdown(summary, protocol, prefix="pp_"), ""]
    results_md = root / "experiment" / "results.md"
    if results_md.exists():
        lines += results_md.read_text().splitlines()[2:]
    from ctxnav.data.atomic import write_text

    path = root / "report.md"
    write_text(path, "\n".join(lines) + "\n")
    return path
