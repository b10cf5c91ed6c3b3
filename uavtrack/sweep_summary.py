"""A sweep's summary: per family and overall, each policy's tracking loss, its ratio to a
baseline (passive) with a paired 95 % interval, the scenarios where it does worst, and the
safety minima.

- **Tracking loss** of a run is the sum over its targets of the decision steps at whose end no
  UAV senses the target (planner/sim/metrics.py).
- **Ratio** of a policy to the baseline over a set of runs: Σ policy's loss / Σ baseline's loss,
  over the (scenario, seed) pairs that both ran (paired by seed: the same world draws). Its 95 %
  interval is the percentile bootstrap (2000 resamples). Over several scenarios it resamples
  the scenarios, then the seeds within each (the seeds of one scenario are alike, so resampling
  them as if independent would make the interval too narrow); over one scenario, its seeds.
  Each comparison draws from its own generator, seeded by its family, policy and reference, so
  the summary of the same records is always the same whatever else the sweep holds.
- **Worst scenarios**: per scenario, the same ratio over its seeds; a scenario whose whole
  interval lies above 1 is one where the policy is worse than the baseline beyond chance. Where
  the baseline lost nothing there is no ratio; the policy's mean excess loss per run, with its
  95 % bootstrap interval over the seeds, takes its place, and the policy is worse beyond
  chance when that interval lies above 0 (where the baseline lost something, the two tests
  agree: a resample's ratio is above 1 exactly when its excess is above 0).
- **Limit**: where the clairvoyant reference ran (planner/sim/clairvoyant.py), each policy's
  gap to it (mean over the paired runs of policy's loss − the reference's) and its ratio to it
  (Σ policy / Σ reference, with the same interval).
- **Reach bound**: the steps of a run at whose end no UAV could have been within its sensing
  radius of the target, flying from its start at full speed (planner/sim/metrics.py,
  ``unreachable_steps``): loss that no policy could avoid on the path the target took. The
  "above the bound" ratio is Σ (policy's loss − its bound) / Σ (the baseline's loss − its
  bound), with the same interval: the share of the avoidable loss that is left, over the runs
  of both that carry the bound. Records written before the field existed carry none: a policy
  with such a run shows "n/a", and a family where no run carries it has no bound columns.
- **Safety**: the smallest UAV-UAV separation and UAV-obstacle clearance over the runs, and how
  many runs came closer than the scenario's d_min.
"""

from __future__ import annotations

import math
import zlib
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

RESAMPLES = 2000
WORST = 5
#: The reference every other policy is measured against, when the sweep ran it.
LIMIT = "clairvoyant"


def ratio_interval(
    policy_loss: Sequence[float],
    baseline_loss: Sequence[float],
    rng: np.random.Generator,
    clusters: Sequence[str] | None = None,
) -> tuple[float | None, float | None, float | None]:
    """Σ policy / Σ baseline over paired runs, and its 95 % percentile-bootstrap interval; None
    where the baseline's sum is 0 (no loss to compare with). With ``clusters`` (each run's
    scenario) naming more than one, the bootstrap is two-stage: clusters, then runs within."""
    p = np.asarray(policy_loss, dtype=float)
    b = np.asarray(baseline_loss, dtype=float)
    if len(p) == 0 or b.sum() <= 0:
        return None, None, None
    ratio = float(p.sum() / b.sum())
    groups = [np.arange(len(p))]
    if clusters is not None:
        labels = np.asarray(clusters)
        groups = [np.nonzero(labels == c)[0] for c in dict.fromkeys(clusters)]
    if len(groups) == 1:
        idx = rng.integers(0, len(p), size=(RESAMPLES, len(p)))
        bs, ps = b[idx].sum(axis=1), p[idx].sum(axis=1)
    else:
        bs, ps = np.zeros(RESAMPLES), np.zeros(RESAMPLES)
        picks = rng.integers(0, len(groups), size=(RESAMPLES, len(groups)))
        for k in range(RESAMPLES):
            for g in picks[k]:
                members = groups[g]
                within = members[rng.integers(0, len(members), len(members))]
                bs[k] += b[within].sum()
                ps[k] += p[within].sum()
    keep = bs > 0
    if not keep.any():
        return ratio, None, None
    draws = ps[keep] / bs[keep]
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return ratio, float(lo), float(hi)


def difference_interval(
    policy_loss: Sequence[float], baseline_loss: Sequence[float], rng: np.random.Generator
) -> tuple[float | None, float | None, float | None]:
    """The mean over paired runs of policy − baseline, and its 95 % percentile-bootstrap
    interval (the runs resampled); None for no runs."""
    d = np.asarray(policy_loss, dtype=float) - np.asarray(baseline_loss, dtype=float)
    if len(d) == 0:
        return None, None, None
    draws = d[rng.integers(0, len(d), size=(RESAMPLES, len(d)))].mean(axis=1)
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return float(d.mean()), float(lo), float(hi)


def summarise(records: Iterable[dict[str, Any]], baseline: str = "passive") -> dict[str, Any]:
    """The summary of a sweep's records (see the module's docstring)."""
    rows = list(records)
    policies = sorted({str(r["policy"]) for r in rows}, key=lambda p: (p != baseline, p))
    families = sorted({str(r["family"]) for r in rows})
    out: dict[str, Any] = {"baseline": baseline, "policies": policies, "families": {}}
    for family in [*families, "all"]:
        chosen = [r for r in rows if family == "all" or r["family"] == family]
        out["families"][family] = _family_summary(chosen, policies, baseline, family)
    return out


def _rng(*names: str) -> np.random.Generator:
    """The generator of one comparison, seeded by what it compares."""
    return np.random.default_rng(zlib.crc32("|".join(names).encode("utf-8")))


def _family_summary(
    rows: list[dict[str, Any]], policies: list[str], baseline: str, family: str
) -> dict[str, Any]:
    loss: dict[tuple[str, int], dict[str, float]] = defaultdict(dict)
    above: dict[tuple[str, int], dict[str, float]] = defaultdict(dict)
    bounded = any("total_unreachable" in r for r in rows)
    for r in rows:
        key = (str(r["scenario"]), int(r["seed"]))
        loss[key][str(r["policy"])] = float(r["total_loss"])
        if "total_unreachable" in r:
            above[key][str(r["policy"])] = float(r["total_loss"] - r["total_unreachable"])
    table: dict[str, Any] = {}
    worst: dict[str, list[dict[str, Any]]] = {}
    for policy in policies:
        mine = [r for r in rows if r["policy"] == policy]
        if not mine:
            continue
        entry: dict[str, Any] = {
            "runs": len(mine),
            "scenarios": len({r["scenario"] for r in mine}),
            "total_loss": float(sum(r["total_loss"] for r in mine)),
            "mean_loss": float(np.mean([r["total_loss"] for r in mine])),
            "min_uav_separation_m": _min(r["min_uav_separation_m"] for r in mine),
            "min_obstacle_clearance_m": _min(r["min_obstacle_clearance_m"] for r in mine),
            "runs_below_d_min": sum(_below(r) for r in mine),
        }
        if bounded:
            known = [r["total_unreachable"] for r in mine if "total_unreachable" in r]
            entry["mean_unreachable"] = float(np.mean(known)) if len(known) == len(mine) else None
        if policy != baseline:
            pairs = _pairs(loss, policy, baseline)
            ratio, lo, hi = _paired_ratio(pairs, _rng(family, policy, baseline))
            entry.update(paired_runs=len(pairs), ratio=ratio, ratio_lo=lo, ratio_hi=hi)
            worst[policy] = _worst(loss, policy, baseline, _rng(family, policy, baseline, "worst"))
            if bounded:  # over the runs of both that carry the bound
                ratio, lo, hi = _paired_ratio(_pairs(above, policy, baseline),
                                              _rng(family, policy, baseline, "above"))  # fmt: skip
                entry.update(above_ratio=ratio, above_ratio_lo=lo, above_ratio_hi=hi)
        if LIMIT in policies and policy != LIMIT:
            pairs = _pairs(loss, policy, LIMIT)
            ratio, lo, hi = _paired_ratio(pairs, _rng(family, policy, LIMIT))
            gap = float(np.mean([p - b for _, p, b in pairs])) if pairs else None
            entry.update(limit_gap=gap, limit_ratio=ratio, limit_ratio_lo=lo, limit_ratio_hi=hi)
        table[policy] = entry
    return {"policies": table, "worst": worst, "bounded": bounded}


def _pairs(
    loss: dict[tuple[str, int], dict[str, float]], policy: str, other: str
) -> list[tuple[str, float, float]]:
    """(scenario, policy's loss, other's loss) of every run both made."""
    return [(s, v[policy], v[other]) for (s, _), v in sorted(loss.items())
            if policy in v and other in v]  # fmt: skip


def _paired_ratio(
    pairs: list[tuple[str, float, float]], rng: np.random.Generator
) -> tuple[float | None, float | None, float | None]:
    """:func:`ratio_interval` over :func:`_pairs`' runs, clustered by their scenarios."""
    return ratio_interval([p for _, p, _ in pairs], [b for _, _, b in pairs], rng,
                          [s for s, _, _ in pairs])  # fmt: skip


def _worst(
    loss: dict[tuple[str, int], dict[str, float]], policy: str, baseline: str, rng: np.random.Generator
) -> list[dict[str, Any]]:
    by_scenario: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for (scenario, _), v in sorted(loss.items()):
        if policy in v and baseline in v:
            by_scenario[scenario].append((v[policy], v[baseline]))
    rows = []
    for scenario, pairs in by_scenario.items():
        p, b = [x for x, _ in pairs], [y for _, y in pairs]
        ratio, lo, hi = ratio_interval(p, b, rng)
        row = {
            "scenario": scenario, "seeds": len(pairs), "loss": float(np.mean(p)),
            "baseline_loss": float(np.mean(b)), "ratio": ratio, "ratio_lo": lo, "ratio_hi": hi,
            "worse_beyond_interval": lo is not None and lo > 1.0,
        }  # fmt: skip
        if ratio is None and sum(p) > 0:
            # The baseline lost nothing here: the excess loss per run instead of the ratio,
            # from a generator of its own (the ratios' draws stay what they were).
            excess, excess_lo, excess_hi = difference_interval(
                p, b, _rng(policy, baseline, scenario, "excess")
            )
            row.update(excess=excess, excess_lo=excess_lo, excess_hi=excess_hi)
            row["worse_beyond_interval"] = excess_lo is not None and excess_lo > 0.0
        rows.append(row)
    rows.sort(key=lambda r: (-_badness(r), r["scenario"]))
    return rows[:WORST]


def _badness(row: dict[str, Any]) -> float:
    """Worst first: the highest ratio; where the baseline lost nothing, any loss of the
    policy's is worst of all, and none is no worse than the baseline."""
    if row["ratio"] is not None:
        return float(row["ratio"])
    return math.inf if row["loss"] > 0 else 0.0


def _min(values: Iterable[Any]) -> float | None:
    finite = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return min(finite) if finite else None


def _below(r: dict[str, Any]) -> bool:
    d_min = float(r.get("d_min_m", 0.0))
    return any(
        r[k] is not None and float(r[k]) < d_min - 1e-9
        for k in ("min_uav_separation_m", "min_obstacle_clearance_m")
    )


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as Markdown: one table per family (and overall), then the worst scenarios."""
    base = summary["baseline"]
    lines = ["# Sweep summary", "",
             f"Tracking loss: the sum over a run's targets of the decision steps with no UAV"
             f" sensing the target. Ratio: Σ policy / Σ {base} over the runs both made (paired by"
             " seed), with the 95 % bootstrap interval.", ""]  # fmt: skip
    limited = LIMIT in summary["policies"]
    if any(fs.get("bounded") for fs in summary["families"].values()):
        lines += ["Unreachable: the steps per run at whose end no UAV could have been within its"
                  " sensing radius of the target with line of sight to it (from its start at full"
                  " speed), loss no policy avoids. Above the bound: Σ (policy − its unreachable)"
                  f" / Σ ({base} − its unreachable), the share of the avoidable loss left.", ""]  # fmt: skip
    if limited:
        lines += [f"The limit is the {LIMIT} reference (planner/sim/clairvoyant.py): gap = mean of"
                  f" policy − {LIMIT} over the paired runs; ratio = Σ policy / Σ {LIMIT}.", ""]  # fmt: skip
    for family, fs in summary["families"].items():
        bounded = bool(fs.get("bounded"))
        extra = f" gap to {LIMIT} | ratio to {LIMIT} [95 %] |" if limited else ""
        bound_head = f" unreachable per run | above the bound, ratio to {base} [95 %] |"
        lines += [f"## {'All families' if family == 'all' else 'Family ' + family}", "",
                  f"| policy | runs | scenarios | mean loss per run | ratio to {base} [95 %] |"
                  f"{bound_head if bounded else ''}"
                  f"{extra} min UAV-UAV (m) | min UAV-obstacle (m) | runs below d_min |",
                  "|---|---|---|---|---|---|---|---|" + ("---|---|" if limited else "")
                  + ("---|---|" if bounded else "")]  # fmt: skip
        for policy, e in fs["policies"].items():
            ratio = "—" if policy == base else _ratio(e["ratio"], e["ratio_lo"], e["ratio_hi"])
            if bounded:
                over = ("—" if policy == base
                        else _ratio(e["above_ratio"], e["above_ratio_lo"], e["above_ratio_hi"]))  # fmt: skip
                mean = e["mean_unreachable"]
                ratio += f" | {'n/a' if mean is None else f'{mean:.1f}'} | {over}"
            cells = ""
            if limited:
                if policy == LIMIT:
                    cells = " — | — |"
                else:
                    gap = "n/a" if e["limit_gap"] is None else f"{e['limit_gap']:+.1f}"
                    cells = (f" {gap} |"
                             f" {_ratio(e['limit_ratio'], e['limit_ratio_lo'], e['limit_ratio_hi'])} |")  # fmt: skip
            lines.append(
                f"| {policy} | {e['runs']} | {e['scenarios']} | {e['mean_loss']:.1f} | {ratio} |"
                f"{cells} {_num(e['min_uav_separation_m'])} |"
                f" {_num(e['min_obstacle_clearance_m'])} | {e['runs_below_d_min']} |"
            )
        for policy, rows in fs["worst"].items():
            if not rows:
                continue
            lines += ["", f"Worst scenarios for {policy} (ratio to {base}):", ""]
            for r in rows:
                flag = " **worse than " + base + " beyond the interval**" if r["worse_beyond_interval"] else ""
                compared = _ratio(r["ratio"], r["ratio_lo"], r["ratio_hi"])
                if "excess" in r:
                    compared = (f"{base} lost nothing; {r['excess']:+.1f} per run"
                                f" [{r['excess_lo']:+.1f}, {r['excess_hi']:+.1f}]")  # fmt: skip
                lines.append(
                    f"- {r['scenario']}: {r['loss']:.1f} against {r['baseline_loss']:.1f} over"
                    f" {r['seeds']} seeds, {compared}{flag}"
                )
        lines.append("")
    return "\n".join(lines)


def _ratio(r: float | None, lo: float | None, hi: float | None) -> str:
    if r is None:
        return "n/a (no loss to compare with)"
    if lo is None or hi is None:
        return f"{r:.2f}"
    return f"{r:.2f} [{lo:.2f}, {hi:.2f}]"


def _num(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"
