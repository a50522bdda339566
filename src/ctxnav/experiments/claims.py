"""The paper's claims (its experiment, its models and §III-B), checked against our results with the numbers."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and whether our results support it."""

    text: str
    supported: bool | None  # None: not enough data to tell
    evidence: str
    why: str = ""  # for a claim that fails: the measured figures behind it


def _per_mission(summary: pd.DataFrame, metric: str) -> dict[int, dict[str, float]]:
    out: dict[int, dict[str, float]] = {}
    for r in summary.itertuples():
        out.setdefault(int(r.mission), {})[str(r.system)] = float(getattr(r, f"{metric}_mean"))
    return out


def experiment_claims(summary: pd.DataFrame) -> list[Claim]:
    """Check the experiment claims of the paper on a summary table (mean per mission and system)."""
    claims: list[Claim] = []
    safety = _per_mission(summary, "avg_safety")
    below = _per_mission(summary, "time_below_threshold_s")
    ttc = _per_mission(summary, "time_to_completion_s")
    need = {"S0", "S1", "MROS", "MROS_qm"}
    missions = sorted(m for m, v in safety.items() if need <= set(v))
    if not missions:
        return [Claim("experiment claims", None, "the four systems were not all run")]

    def each(values: dict[int, dict[str, float]], pick) -> tuple[bool, str]:
        ok, parts = True, []
        for m in missions:
            best = pick(values[m])
            ok &= best == "MROS_qm" if pick is not _fastest else best == "S1"
            parts.append(f"M{m}: " + ", ".join(f"{s} {values[m][s]:.3f}" for s in sorted(values[m])))
        return ok, "; ".join(parts)

    ok, ev = each(safety, lambda v: max(v, key=v.get))
    claims.append(Claim("MROS_qm has the highest average safety in every mission", ok, ev))
    ok, ev = each(below, lambda v: min(v, key=v.get))
    claims.append(Claim("MROS_qm spends the least time under the safety threshold in every mission", ok, ev))
    ok, ev = each(ttc, _fastest)
    claims.append(Claim("S1 completes every mission fastest", ok, ev))
    ratios = []
    for m in missions:
        qm = below[m]["MROS_qm"]
        ratios.append(below[m]["S1"] / qm if qm > 0 else float("inf"))
    in_range = all(2.5 <= r <= 3.0 for r in ratios)
    claims.append(Claim("S1 spends 2.5-3x more time under the threshold than MROS_qm", in_range,
                        "ratios " + ", ".join(f"M{m}: {r:.2f}" for m, r in zip(missions, ratios, strict=True))
                        + (" (at least 2.5x in every mission)" if all(r >= 2.5 for r in ratios) and not in_range
                           else "")))
    slower = [m for m in missions if ttc[m]["MROS_qm"] > ttc[m]["MROS"]]
    versus = ", ".join(f"M{m}: MROS_qm {ttc[m]['MROS_qm']:.1f} s vs MROS {ttc[m]['MROS']:.1f} s" for m in missions)
    claims.append(Claim("MROS_qm is slower than MROS in some missions", bool(slower),
                        f"slower in missions {slower}; {versus}"))
    faster = all(ttc[m]["MROS_qm"] < ttc[m]["S0"] for m in missions)
    claims.append(Claim("MROS_qm completes every mission faster than S0", faster, ", ".join(
        f"M{m}: MROS_qm {ttc[m]['MROS_qm']:.1f} s vs S0 {ttc[m]['S0']:.1f} s" for m in missions)))
    return claims


PAPER_FOUR = ("S0", "S1", "MROS", "MROS_qm")
RAW = "raw"
POSTPROCESSED = "postprocessed"
# metric of each variant: the raw figures, or the paper's post-processing (execution windows dropped)
_VARIANT_METRICS = {RAW: ("avg_safety", "time_below_threshold_s", "time_to_completion_s"),
                    POSTPROCESSED: ("pp_avg_safety", "pp_time_below_threshold_s", "pp_time_to_completion_s")}


def _table(summary: pd.DataFrame, metric: str) -> dict[int, dict[str, float]]:
    """Return mission -> system -> mean of ``metric``."""
    out: dict[int, dict[str, float]] = {}
    column = f"{metric}_mean"
    if column not in summary:
        return out
    for r in summary.itertuples():
        out.setdefault(int(r.mission), {})[str(r.system)] = float(getattr(r, column))
    return out


def _means(summary: pd.DataFrame) -> dict[int, dict[str, dict[str, float]]]:
    """Return mission -> system -> metric -> mean, every ``*_mean`` column of the summary."""
    columns = [c for c in summary.columns if c.endswith("_mean")]
    out: dict[int, dict[str, dict[str, float]]] = {}
    for r in summary.to_dict("records"):
        out.setdefault(int(r["mission"]), {})[str(r["system"])] = {c[:-5]: float(r[c]) for c in columns}
    return out


def _r(value: float, digits: int = 4) -> float | None:
    """Return a rounded number, or None for a missing or infinite one (JSON has neither)."""
    return round(value, digits) if isinstance(value, float | int) and math.isfinite(value) else None


def protocol_claims(summary: pd.DataFrame, protocol: str) -> list[dict[str, Any]]:
    """Return the paper's experiment claims on one protocol's summary, per mission, as plain records.

    Each record is ``{protocol, variant, mission, claim, holds, values}``; ``holds`` is None when a system
    the claim needs was not run, ``mission`` is ``"all"`` for a claim across missions. The paper protocol's
    claims are judged on the raw figures and, separately, on the paper's post-processed ones. A failed claim
    also carries ``why``: one sentence with the measured figures behind it (``diagnosis.explain``).
    """
    from ctxnav.experiments.diagnosis import explain

    means = _means(summary)
    variants = [RAW] + ([POSTPROCESSED] if protocol == "paper" and "pp_avg_safety_mean" in summary else [])
    out: list[dict[str, Any]] = []
    for variant in variants:
        safety_m, below_m, ttc_m = _VARIANT_METRICS[variant]
        safety, below, ttc = _table(summary, safety_m), _table(summary, below_m), _table(summary, ttc_m)

        def add(mission: int | str, claim: str, holds: bool | None, values: Mapping[str, Any],
                variant: str = variant) -> None:
            record = {"protocol": protocol, "variant": variant, "mission": mission, "claim": claim, "holds": holds,
                      "values": {k: _r(v) if isinstance(v, float) else v for k, v in values.items()}}
            table = means.get(mission, {}) if isinstance(mission, int) else {str(m): t for m, t in means.items()}
            record["why"] = explain(record, table)
            out.append(record)

        missions = sorted(safety)
        for m in missions:
            have = set(safety[m])
            four = {s: safety[m][s] for s in PAPER_FOUR if s in have}
            complete = set(PAPER_FOUR) <= have
            top = max(four, key=four.get) if complete else None
            add(m, "MROS_qm has the highest average safety", top == "MROS_qm" if complete else None, four)
            low = {s: below[m][s] for s in PAPER_FOUR if s in below.get(m, {})}
            least = min(low, key=low.get) if complete else None
            add(m, "MROS_qm spends the least time under the safety threshold",
                least == "MROS_qm" if complete else None, low)
            times = {s: ttc[m][s] for s in PAPER_FOUR if s in ttc.get(m, {})}
            add(m, "S1 completes the mission fastest", min(times, key=times.get) == "S1" if complete else None, times)
            if {"S1", "MROS_qm"} <= have:
                qm, s1 = below[m]["MROS_qm"], below[m]["S1"]
                ratio = s1 / qm if qm > 0 else math.inf
                add(m, "S1 spends 2.5-3x more time under the threshold than MROS_qm", 2.5 <= ratio <= 3.0,
                    {"ratio": ratio, "S1": s1, "MROS_qm": qm, "at_least_2x": ratio >= 2.0})
            if {"S0", "MROS_qm"} <= have:
                add(m, "MROS_qm completes the mission faster than S0", ttc[m]["MROS_qm"] < ttc[m]["S0"],
                    {"MROS_qm": ttc[m]["MROS_qm"], "S0": ttc[m]["S0"]})
            if m == 1 and {"MROS", "MROS_qm"} <= have:
                add(m, "MROS_qm completes mission 1 faster than MROS", ttc[m]["MROS_qm"] < ttc[m]["MROS"],
                    {"MROS_qm": ttc[m]["MROS_qm"], "MROS": ttc[m]["MROS"]})
            if {"S1", "MROS_qm", "oracle"} <= have:
                gain = safety[m]["oracle"] - safety[m]["S1"]
                cut = below[m]["S1"] - below[m]["oracle"]
                values = {"MROS_qm": safety[m]["MROS_qm"], "S1": safety[m]["S1"], "oracle": safety[m]["oracle"],
                          "share_of_safety_gain": (safety[m]["MROS_qm"] - safety[m]["S1"]) / gain if gain else math.nan,
                          "share_of_time_below_cut": (below[m]["S1"] - below[m]["MROS_qm"]) / cut if cut else math.nan}
                if "random" in have:
                    values["random"] = safety[m]["random"]
                # ctxnav's own check, not the paper's: does MROS_qm beat chance at choosing designs?
                add(m, "(baseline) MROS_qm is safer on average than the random baseline",
                    safety[m]["MROS_qm"] > safety[m]["random"] if "random" in have else None, values)
        pairs = [m for m in missions if {"MROS", "MROS_qm"} <= set(ttc.get(m, {}))]
        if len(pairs) == 3:
            slower = [m for m in pairs if ttc[m]["MROS_qm"] > ttc[m]["MROS"]]
            add("all", "MROS_qm is slower than MROS in two of the three missions", len(slower) == 2,
                {"slower_in": slower, **{f"M{m}": {"MROS_qm": _r(ttc[m]["MROS_qm"]), "MROS": _r(ttc[m]["MROS"])}
                                        for m in pairs}})
    return out


def write_claims(path: str | Path, claims: list[dict[str, Any]]) -> None:
    """Write the claims as a JSON list (atomically)."""
    from ctxnav.data.atomic import write_text

    write_text(Path(path), json.dumps(claims, indent=1, sort_keys=True) + "\n")


def claims_by_protocol_markdown(claims: list[dict[str, Any]]) -> list[str]:
    """Return one Markdown table of claims per protocol and variant, with the numbers behind each."""
    mark = {True: "holds", False: "**fails**", None: "undetermined"}
    lines: list[str] = []
    groups = dict.fromkeys((c["protocol"], c["variant"]) for c in claims)
    for protocol, variant in groups:
        title = f"{protocol} protocol" + (", post-processed as the paper did" if variant == POSTPROCESSED else "")
        lines += [f"**{title}**", "", "| mission | claim | ours | numbers | why it fails (measured) |",
                  "|---|---|---|---|---|"]
        for c in claims:
            if (c["protocol"], c["variant"]) == (protocol, variant):
                numbers = ", ".join(f"{k} {_fmt(v)}" for k, v in c["values"].items())
                why = _cell(c.get("why") or "")
                lines.append(f"| {c['mission']} | {c['claim']} | {mark[c['holds']]} | {numbers} | {why} |")
        lines.append("")
    return lines


def _cell(text: str) -> str:
    """Return text safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def _fmt(value: Any) -> str:
    """Return a claim value for a table cell."""
    if isinstance(value, float):
        return f"{value:.3f}"
    if value is None:
        return "–"
    if isinstance(value, dict):
        return "(" + ", ".join(f"{k} {_fmt(v)}" for k, v in value.items()) + ")"
    return str(value)


def _fastest(values: dict[str, float]) -> str:
    return min(values, key=values.get)


def model_claims(scores: pd.DataFrame, slow: Mapping[str, float] | None = None) -> list[Claim]:
    """Check the model-validation claim (store R² avg 0.85, min 0.74; MSE avg 0.0071) on scores.csv.

    ``slow`` (configuration -> share of store time below half its ``max_vel_x``) lets a failed R² claim
    say why with the measured speeds (``diagnosis.explain_validation``).
    """
    from ctxnav.experiments.diagnosis import explain_validation

    val = scores[(scores["split"] == "validation")]
    if "chosen" in val.columns:
        val = val[val["chosen"].astype(bool)]
    if val.empty:
        return [Claim("validation R² in the store averages 0.85 (min 0.74)", None, "no validation scores")]
    r2, mse = val["r2"], val["mse"]
    holds = bool(r2.mean() >= 0.85 and r2.min() >= 0.74)
    why = "" if holds or "config" not in val else explain_validation(
        {str(c): float(v) for c, v in zip(val["config"], r2, strict=True)}, slow or {})
    return [
        Claim("validation R² in the store averages about 0.85 with none below 0.74", holds,
              f"ours: mean {r2.mean():.3f}, min {r2.min():.3f}, max {r2.max():.3f} over {len(val)} configurations",
              why),
        Claim("validation MSE averages about 0.0071 (max 0.0114)", bool(mse.mean() <= 0.0114),
              f"ours: mean {mse.mean():.4f}, min {mse.min():.4f}, max {mse.max():.4f}"),
    ]


def analysis_claims(best_narrowness: str, best_density: str) -> list[Claim]:
    """Check the analysis claim: 1 m narrowness and a 1 × 1 m window correlate best with safety."""
    return [
        Claim("narrowness with a 1 m range correlates best with safety", best_narrowness == "narrowness_1m",
              f"ours: {best_narrowness}"),
        Claim("a 1 × 1 m obstacle-density window correlates best with safety",
              best_density in ("od_1m", "od_front_1m"), f"ours: {best_density}"),
    ]


def claims_markdown(claims: list[Claim]) -> list[str]:
    """Return Markdown table lines for claims."""
    mark = {True: "supported", False: "**not supported**", None: "undetermined"}
    lines = ["| claim | ours | evidence | why it fails (measured) |", "|---|---|---|---|"]
    lines += [f"| {c.text} | {mark[c.supported]} | {c.evidence} | {_cell(c.why)} |" for c in claims]
    return lines
