"""The paper's claims (its experiment, its models and §III-B), checked against our results with the numbers."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and whether our results support it."""

    text: str
    supported: bool | None  # None: not enough data to tell
    evidence: str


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


def _fastest(values: dict[str, float]) -> str:
    return min(values, key=values.get)


def model_claims(scores: pd.DataFrame) -> list[Claim]:
    """Check the model-validation claim (store R² avg 0.85, min 0.74; MSE avg 0.0071) on scores.csv."""
    val = scores[(scores["split"] == "validation")]
    if "chosen" in val.columns:
        val = val[val["chosen"].astype(bool)]
    if val.empty:
        return [Claim("validation R² in the store averages 0.85 (min 0.74)", None, "no validation scores")]
    r2, mse = val["r2"], val["mse"]
    return [
        Claim("validation R² in the store averages about 0.85 with none below 0.74",
              bool(r2.mean() >= 0.85 and r2.min() >= 0.74),
              f"ours: mean {r2.mean():.3f}, min {r2.min():.3f}, max {r2.max():.3f} over {len(val)} configurations"),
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
    lines = ["| claim | ours | evidence |", "|---|---|---|"]
    lines += [f"| {c.text} | {mark[c.supported]} | {c.evidence} |" for c in claims]
    return lines
