"""Monte Carlo evaluation: run a scenario once per seed with one policy; summarise the metrics."""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from planner.config import Scenario
from planner.sim.metrics import RunMetrics, run_metrics
from planner.sim.factory import PolicyOptions
from uavtrack.policy_io import open_policy
from planner.sim.policy import Policy
from planner.sim.simulator import RunRecord, Simulator
from uavtrack.usage import UsageError


def parse_seeds(text: str) -> list[int]:
    """'0-19' -> 0..19; '3' -> [3]; '1,5,7-9' -> [1, 5, 7, 8, 9]. Order kept, duplicates refused.

    >>> parse_seeds("1,5,7-9")
    [1, 5, 7, 8, 9]
    """
    seeds: list[int] = []
    for part in text.split(","):
        match = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if match is None:
            raise UsageError(
                f"--seeds: {part.strip()!r} is not a seed; use e.g. 0-19, 7 or 1,4,9-12"
            )
        lo = int(match.group(1))
        hi = int(match.group(2)) if match.group(2) is not None else lo
        if hi < lo:
            raise UsageError(f"--seeds: range {part.strip()!r} ends before it starts")
        if hi - lo >= 100_000:
            raise UsageError("--seeds: more than 100000 seeds")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        raise UsageError("--seeds: a seed is listed twice")
    if len(seeds) > 100_000:
        raise UsageError("--seeds: more than 100000 seeds")
    return seeds


@dataclass(frozen=True)
class Evaluation:
    scenario: Scenario
    policy: str
    metrics: tuple[RunMetrics, ...]
    first_record: RunRecord
    intent_log: tuple[dict[str, object], ...] = ()
    extras: tuple[dict[str, object], ...] = ()

    def summary(self) -> dict[str, object]:
        return summarise(self.metrics, [t.target_id for t in self.scenario.targets])

    def to_json(self) -> dict[str, object]:
        return {
            "config": self.scenario.source,
            "scenario": self.scenario.name,
            "policy": self.policy,
            "seeds": [m.seed for m in self.metrics],
            "results": [
                {**m.to_json(), **(self.extras[k] if k < len(self.extras) else {})}
                for k, m in enumerate(self.metrics)
            ],
            "summary": self.summary(),
        }


def _ci95(values: np.ndarray) -> float:
    """Half-width of the 95 % confidence interval of the mean (Student t); 0 for one value."""
    if len(values) < 2:
        return 0.0
    from scipy import stats  # here, not at import: the services import this module's neighbours

    return float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values)))


def summarise(metrics: Sequence[RunMetrics], target_ids: Sequence[str]) -> dict[str, object]:
    """Per target: mean, std, min, max and 95 % interval of tracking loss; escape probability;
    over all runs: the smallest separations, the mean track RMSE."""

    def r(x: float) -> float:
        return round(float(x), 6)

    out: dict[str, dict[str, float]] = {
        "tracking_loss_mean": {},
        "tracking_loss_std": {},
        "tracking_loss_min": {},
        "tracking_loss_max": {},
        "tracking_loss_ci95": {},
        "escape_probability_mean": {},
        "escape_probability_std": {},
        "unreachable_mean": {},
    }
    for tid in target_ids:
        loss = np.array([m.tracking_loss[tid] for m in metrics], dtype=float)
        esc = np.array([m.escape_probability[tid] for m in metrics], dtype=float)
        out["tracking_loss_mean"][tid] = r(loss.mean())
        out["tracking_loss_std"][tid] = r(loss.std(ddof=1) if len(loss) > 1 else 0.0)
        out["tracking_loss_min"][tid] = r(loss.min())
        out["tracking_loss_max"][tid] = r(loss.max())
        out["tracking_loss_ci95"][tid] = r(_ci95(loss))
        out["escape_probability_mean"][tid] = r(esc.mean())
        out["escape_probability_std"][tid] = r(esc.std(ddof=1) if len(esc) > 1 else 0.0)
        if all(tid in m.unreachable_steps for m in metrics):
            out["unreachable_mean"][tid] = r(np.mean([m.unreachable_steps[tid] for m in metrics]))
    seps = [m.min_uav_separation_m for m in metrics]
    clears = [m.min_obstacle_clearance_m for m in metrics]
    summary: dict[str, object] = dict(out)
    summary["runs"] = len(metrics)
    summary["min_uav_separation_m"] = r(min(seps)) if all(map(math.isfinite, seps)) else None
    summary["min_obstacle_clearance_m"] = (
        r(min(clears)) if all(map(math.isfinite, clears)) else None
    )
    summary["track_rmse_m_mean"] = r(np.mean([m.track_rmse_m for m in metrics]))
    summary["safety_replacements"] = int(sum(m.safety_replacements for m in metrics))
    return summary


def evaluate(
    scenario: Scenario,
    policy_name: str,
    seeds: Iterable[int],
    progress: TextIO | None = sys.stderr,
    options: PolicyOptions | None = None,
) -> Evaluation:
    """Run ``scenario`` once per seed with a fresh policy; report progress one line per seed."""
    seed_list = list(seeds)
    if not seed_list:
        raise UsageError("--seeds: no seeds given")
    sim = Simulator(scenario)
    results: list[RunMetrics] = []
    first: RunRecord | None = None
    intent_rows: list[dict[str, object]] = []
    extras: list[dict[str, object]] = []
    for i, seed in enumerate(seed_list):
        policy = open_policy(policy_name, scenario, options)
        record = sim.run(policy, seed)
        if first is None:
            first = record
        metrics = run_metrics(record)
        results.append(metrics)
        target_index = {t: j for j, t in enumerate(record.target_ids)}
        for row in getattr(policy, "intent_log", ()):
            # The target's true behaviour mode at that step, to judge the estimate against.
            step, j = int(row["step"]), target_index[str(row["target"])]  # type: ignore[call-overload]
            truth = record.target_mode[step][j] if step < len(record.target_mode) else ""
            intent_rows.append({"seed": seed, **row, "true_mode": truth})
        decisions = getattr(policy, "decisions", 0)
        extra: dict[str, object] = {}
        if decisions:
            # How often the learned values changed the strategy policy's action.
            extra["learned_override_share"] = round(policy.overrides / decisions, 6)  # type: ignore[attr-defined]
        extras.append(extra)
        if progress is not None:
            loss = ", ".join(f"{k}={v}" for k, v in metrics.tracking_loss.items())
            print(
                f"[{i + 1}/{len(seed_list)}] {scenario.name} {policy_name} seed {seed}:"
                f" tracking loss {loss}",
                file=progress,
                flush=True,
            )
    assert first is not None
    return Evaluation(
        scenario, policy_name, tuple(results), first, tuple(intent_rows), tuple(extras)
    )


def format_table(ev: Evaluation) -> str:
    """A plain-text table: per target tracking loss statistics, then the separations."""
    s = ev.summary()
    steps = ev.metrics[0].steps
    lines = [
        f"{ev.scenario.name} | policy {ev.policy} | {len(ev.metrics)} seeds | {steps} steps each",
        f"{'target':<8}{'loss mean':>10}{'std':>8}{'min':>6}{'max':>6}{'±95%':>8}{'escape p':>10}",
    ]
    for t in ev.scenario.targets:
        tid = t.target_id
        row = {key: s[key].get(tid) for key in s if isinstance(s[key], dict)}  # type: ignore[union-attr]
        lines.append(
            f"{tid:<8}{row['tracking_loss_mean']:>10.1f}{row['tracking_loss_std']:>8.1f}"
            f"{row['tracking_loss_min']:>6.0f}{row['tracking_loss_max']:>6.0f}"
            f"{row['tracking_loss_ci95']:>8.1f}{row['escape_probability_mean']:>10.3f}"
        )
    unreachable = s["unreachable_mean"]
    if unreachable:
        lines.append(
            "lost whatever the team does (no UAV could be where it sees the target in time),"
            " mean per run: "
            + ", ".join(f"{tid} {v:.1f}" for tid, v in unreachable.items())  # type: ignore[union-attr]
        )
    d_min = ev.scenario.algorithm.d_min_m

    def flag(x: object) -> str:
        if x is None:
            return "n/a"
        return f"{x:.2f} m" + ("  (below d_min!)" if float(x) < d_min else "")  # type: ignore[arg-type]

    lines.append(f"min UAV-UAV separation over all runs:     {flag(s['min_uav_separation_m'])}")
    lines.append(f"min UAV-obstacle clearance over all runs: {flag(s['min_obstacle_clearance_m'])}")
    lines.append(f"mean fused-track position RMSE:           {s['track_rmse_m_mean']:.2f} m")
    replaced = int(s["safety_replacements"])  # type: ignore[call-overload]
    decisions = sum(m.steps for m in ev.metrics) * len(ev.scenario.uavs)
    lines.append(
        f"actions replaced by the safety layer:     {replaced} of {decisions}"
        f" ({100.0 * replaced / max(1, decisions):.1f} %)"
    )
    return "\n".join(lines)
