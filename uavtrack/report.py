"""`uavtrack report`: the paper's comparison, re-run as seeded Monte Carlo, written as Markdown.

Runs passive, strategy, lookahead, iql and nashq (each learned policy beside its random-table
control, and nashq also flown with the paper's free choice, nashq-free), nashq-joint (Nash-Q
over the team's choices, the shipped general file, beside its control) and the route-oracle and
clairvoyant references on both paper scenarios over the given
seeds (default 1000-1049, disjoint from every training seed), and writes a table per target
(mean ± 95 % interval of the tracking loss, escape probability, smallest separation and
clearance) beside the paper's single-run figures, plus Fig. 7 / Fig. 8 style pictures of the
first seed next to it.

The runs go through the sweep engine (uavtrack/sweep.py): their records are kept in
``OUT-stem_runs/records.jsonl``, so a stopped report run again does only the runs it lacks, and
``ray`` sends them to a Ray cluster.
"""

from __future__ import annotations

import json
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, TextIO

from planner.sim.metrics import RunMetrics
from planner.sim.simulator import Simulator
from uavtrack import sweep
from uavtrack.config_io import load_scenario
from uavtrack.evaluate import summarise
from uavtrack.policy_io import open_policy
from uavtrack.policy_io import POLICY_DIR

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("scenario1", "scenario2")
REPORT_POLICIES = (
    "passive", "strategy", "lookahead", "iql", "iql-random", "nashq", "nashq-random",
    "nashq-free", "nashq-joint", "nashq-joint-random", "route-oracle", "clairvoyant",
)  # fmt: skip
#: The clairvoyant reference costs about 25 runs of the others: it runs on the first
#: ``reference_seeds`` seeds only, and is compared with the others on those seeds.
REFERENCE = "clairvoyant"
DEFAULT_REFERENCE_SEEDS = 5
#: The evaluation seeds of the report (disjoint from every training seed).
DEFAULT_SEEDS = "1000-1049"
#: The figures of the first seed are drawn for these (the clairvoyant reference's run would cost
#: as much again as all the others).
FIGURE_POLICIES = ("passive", "strategy", "lookahead", "iql", "nashq", "route-oracle")
#: The paper's single-run tracking losses (Sect. 5): proposed method vs passive.
PAPER = {
    ("scenario1", "T1"): {"nashq": 0, "passive": 29},
    ("scenario2", "T1"): {"nashq": 0, "passive": 112},
    ("scenario2", "T2"): {"nashq": 3, "passive": 106},
}


def _plot_one(job: tuple[str, str, int, str, int | None]) -> None:
    """The figures of one run (the first seed's)."""
    from uavtrack.plots import write_run_plots

    scenario_name, policy_name, seed, plot_dir, steps = job
    scenario = load_scenario(ROOT / "configs" / f"{scenario_name}.yaml")
    write_run_plots(Simulator(scenario).run(open_policy(policy_name, scenario), seed, steps),
                    Path(plot_dir))  # fmt: skip


def _seed_range(seeds: list[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else f"{seeds[0]}"


def _m(x: object) -> str:
    return "n/a" if x is None else f"{float(x):.2f}"  # type: ignore[arg-type]


def _fmt(mean: float, ci: float) -> str:
    return f"{mean:.1f} ± {ci:.1f}"


def _learned_lines() -> list[str]:
    """One line on the shipped policy files the iql / nashq rows used."""
    parts = []
    for s in SCENARIOS:
        for kind in ("iql", "nashq"):
            path = POLICY_DIR / f"{s}_{kind}.json"
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
                t = data.get("training", {})
                trust = float(data.get("trust_deg", 180.0))
                trained = float(t.get("trust_deg", trust))
            except (OSError, ValueError, AttributeError):
                continue
            parts.append(
                f"`{path.name}` ({t.get('cycles')} x {t.get('steps')}, seed {t.get('seed')},"
                f" trained with actions within {trained:g}° of the strategy's, flown within"
                f" {trust:g}°)"
            )
    if not parts:
        return []
    return ["iql / nashq use the shipped policies: " + "; ".join(parts) + "."]


def _against_control(
    kind: str, learned: dict[str, Any], control: dict[str, Any], t: str
) -> str:
    """The learned policy against its random-table control on target ``t``: better or worse
    only where the two 95 % intervals do not overlap."""
    got, ctl = learned["tracking_loss_mean"][t], control["tracking_loss_mean"][t]
    lo_got, hi_got = got - learned["tracking_loss_ci95"][t], got + learned["tracking_loss_ci95"][t]
    lo_ctl, hi_ctl = ctl - control["tracking_loss_ci95"][t], ctl + control["tracking_loss_ci95"][t]
    if hi_got < lo_ctl:
        word = "better, beyond the intervals"
    elif hi_ctl < lo_got:
        word = "worse, beyond the intervals"
    else:
        word = "within the intervals"
    return f"{kind} {got:.1f} vs its random-table control {ctl:.1f} ({word})."


def family_section(records: list[dict[str, Any]]) -> list[str]:
    """The scenario families' section: the sweep summary of ``records`` (ratios to passive),
    its headings one level down, with which scenarios and seeds the records hold."""
    from uavtrack.sweep_summary import format_summary, summarise

    seeds = sorted({int(r["seed"]) for r in records})
    scenarios = sorted({str(r["scenario"]) for r in records})
    body = format_summary(summarise(records, baseline="passive")).splitlines()[1:]
    return [
        "## Scenario families (`uavtrack sweep` records)",
        "",
        f"{len(records)} runs on {len(scenarios)} generated scenarios, seeds"
        f" {_seed_range(seeds) if seeds == list(range(seeds[0], seeds[-1] + 1)) else seeds};"
        " how they were drawn and run: docs/results-families.md.",
        *[("#" + line if line.startswith("## ") else line) for line in body],
    ]


def report_cells(
    files: list[sweep.ScenarioFile], seeds: list[int], steps: int | None, reference_seeds: int
) -> list[sweep.Cell]:
    """The report's runs: every policy but the reference on every seed, the reference on the
    first ``reference_seeds`` seeds (at least one)."""
    main = [p for p in REPORT_POLICIES if p != REFERENCE]
    cells = sweep.plan_cells(files, main, seeds, steps)
    return cells + sweep.plan_cells(files, (REFERENCE,), seeds[: max(1, reference_seeds)], steps)


def build_report(
    out: Path,
    seeds: list[int],
    jobs: int,
    progress: TextIO | None = None,
    steps: int | None = None,
    ray_address: str | None = None,
    reference_seeds: int = DEFAULT_REFERENCE_SEEDS,
    families: list[dict[str, Any]] | None = None,
    command: str | None = None,
) -> str:
    """Run every (scenario, policy, seed) through the sweep engine (records kept beside
    ``out``, so a stopped report resumes; the clairvoyant reference on the first
    ``reference_seeds`` seeds only), write the Markdown report to ``out`` and its figures
    beside it; return the text. ``steps`` shortens every run (None: each scenario's own).
    ``families``: records of sweeps over scenario families, summarised in a section of their
    own (ratios to passive, the limit where it ran). ``command`` is the one the report says
    regenerates it (None: ``uavtrack report --out OUT``)."""
    figures = out.parent / (out.stem + "_figures")
    figures.mkdir(parents=True, exist_ok=True)
    files = [sweep.ScenarioFile.read(ROOT / "configs" / f"{s}.yaml") for s in SCENARIOS]
    ref_seeds = list(seeds[: max(1, reference_seeds)])
    cells = report_cells(files, seeds, steps, reference_seeds)
    records = sweep.run_sweep(cells, out.parent / (out.stem + "_runs"), jobs=jobs,
                              ray_address=ray_address, log=progress or sys.stderr)  # fmt: skip
    results: dict[tuple[str, str], list[RunMetrics]] = {}
    for r in records:
        results.setdefault((str(r["scenario"]), str(r["policy"])), []).append(
            RunMetrics.from_json(r)
        )
    plots = [(s, p, seeds[0], str(figures), steps) for s in SCENARIOS for p in FIGURE_POLICIES]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        list(pool.map(_plot_one, plots))
    for s in SCENARIOS:
        q_png = POLICY_DIR / f"{s}_nashq_q.png"
        if q_png.exists():
            shutil.copy(q_png, figures / q_png.name)

    lines = [
        "# Results: the paper's comparison as seeded Monte Carlo",
        "",
        f"Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} runs per cell; training used seeds"
        f" >= 1,000,000). Regenerate with `{command or f'uavtrack report --out {out}'}`.",
        "Tracking loss: decision steps"
        f" ({'of 160 in scenario 1, 200 in scenario 2' if steps is None else f'of {steps}'})"
        " at whose end"
        " no UAV senses the target; mean ± half-width of the 95 % confidence interval (Student t).",
        "The paper's figures are single runs of its own (unpublished) target paths; ours are"
        " means over seeds on the target paths of `configs/`.",
        "Every policy's actions pass the safety layer (`planner/tactics/safety.py`) before they are"
        ' flown, as in the companion; passive is therefore "fly at the target, kept safe".',
        "route-oracle is a reference, not a controller: the strategy policy told the targets'"
        " scripted routes (`planner/sim/route_oracle.py`), what perfect long-range prediction could"
        " give.",
        "lookahead is the team planner that looks ahead (`planner/tactics/lookahead.py`,"
        " docs/lookahead.md): the strategy's plan as one of many candidate manoeuvres per UAV,"
        " the team's choice made jointly over 30 s by expected coverage of the predicted targets.",
        "clairvoyant is the limit beside the others (`planner/sim/clairvoyant.py`): lookahead,"
        " strategy, passive and the look-ahead told the plan's future (the same planner told"
        " where the targets will be) flown to the run's end on exact copies of it, the targets'"
        " reactions included; the best copy's actions are flown, and every 20th step another"
        " base is taken if its copy from there loses less (fortified rollout). It loses no more"
        " than lookahead, strategy or passive on any run, and the best team could lose no more"
        f" than it. It costs about 25 runs of the others, so it ran on seeds"
        f" {_seed_range(ref_seeds)} only ({len(ref_seeds)} runs per cell), and each policy is"
        " compared with it on those seeds.",
        *_learned_lines(),
        "iql-random / nashq-random are the learned policies' controls: the same file's state"
        " space and trust region round the strategy's action, with a uniform-random table (seed"
        " 0) in place of the learned one (`planner.learn.nashq.random_table_control`). Learning"
        " has earned its place only where the learned policy beats its control.",
        "nashq-free is the paper's own setting of Sect. 4, as an ablation: the same nashq table"
        " flown with the free choice among the 13 actions of eq. (26), without the trust region"
        " round the strategy's action (`planner.sim.factory.FREE_CHOICE`).",
        "nashq-joint is Nash-Q over the team's choices (`planner/learn/joint_choice.py`,"
        " docs/paper-notes.md, \"Joint choices as stage-game actions\"): the stage game's actions"
        " are which point each UAV flies at (the strategy's, hold, pursue, intercept, meet, switch),"
        " from the shipped general file `general_nashq-joint.json`, trained on other maps;"
        " nashq-joint-random is its control, a random table with the same visit counts.",
        "",
        "| scenario | target | policy | tracking loss | escape probability | min UAV-UAV (m) |"
        " min UAV-obstacle (m) | paper (single run) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    verdict = []
    for s in SCENARIOS:
        targets = list(results[(s, "passive")][0].tracking_loss)
        summaries = {p: summarise(results[(s, p)], targets) for p in REPORT_POLICIES}
        for t in targets:
            for p in REPORT_POLICIES:
                sm = summaries[p]
                paper = PAPER.get((s, t), {}).get(p)
                lines.append(
                    f"| {s} | {t} | {p} | "
                    f"{_fmt(sm['tracking_loss_mean'][t], sm['tracking_loss_ci95'][t])} | "  # type: ignore[index]
                    f"{sm['escape_probability_mean'][t]:.3f} | "  # type: ignore[index]
                    f"{_m(sm['min_uav_separation_m'])} | {_m(sm['min_obstacle_clearance_m'])} | "
                    f"{'' if paper is None else paper} |"
                )
            nq = summaries["nashq"]["tracking_loss_mean"][t]  # type: ignore[index]
            pa = summaries["passive"]["tracking_loss_mean"][t]  # type: ignore[index]
            st = summaries["strategy"]["tracking_loss_mean"][t]  # type: ignore[index]
            la = summaries["lookahead"]["tracking_loss_mean"][t]  # type: ignore[index]
            for name, value in (("strategy", st), ("lookahead", la), ("nashq", nq)):
                verdict.append(
                    f"- {s} {t}: {name} {value:.1f} vs passive {pa:.1f} (ratio"
                    f" {value / pa if pa else 0:.2f}; goal <= 0.25:"
                    f" {'met' if value <= 0.25 * pa else 'not met'})"
                    + ("." if name == "strategy" else
                       f", vs strategy {st:.1f} ({'no worse' if value <= st else 'worse'}).")
                )  # fmt: skip
            for kind in ("iql", "nashq", "nashq-joint"):
                verdict.append(f"- {s} {t}: " + _against_control(
                    kind, summaries[kind], summaries[f"{kind}-random"], t))  # fmt: skip
            free = summaries["nashq-free"]["tracking_loss_mean"][t]  # type: ignore[index]
            verdict.append(
                f"- {s} {t}: nashq-free (the paper's free choice) {free:.1f} vs nashq in its"
                f" trust region {nq:.1f} and strategy {st:.1f}."
            )
            on_ref = {
                p: summarise([r for r in results[(s, p)] if r.seed in ref_seeds], targets)
                for p in ("strategy", "lookahead")
            }
            limit = summaries[REFERENCE]["tracking_loss_mean"][t]  # type: ignore[index]
            gaps = "; ".join(
                f"{p} {on_ref[p]['tracking_loss_mean'][t]:.1f}"  # type: ignore[index]
                f" (gap {on_ref[p]['tracking_loss_mean'][t] - limit:+.1f})"  # type: ignore[index]
                for p in ("strategy", "lookahead")
            )
            verdict.append(
                f"- {s} {t}: route-oracle"
                f" {summaries['route-oracle']['tracking_loss_mean'][t]:.1f}; the clairvoyant limit"
                f" {limit:.1f} on seeds {_seed_range(ref_seeds)}, where {gaps}."
            )
        seps = [summaries[p]["min_uav_separation_m"] for p in ("nashq",)]
        verdict.append(f"- {s}: smallest nashq separation {_m(seps[0])} m (d_min = 5 m).")
    lines += ["", "## Against the goal", "", *verdict]
    if families:
        lines += ["", *family_section(families)]
    lines += ["", "## Figures (first seed)", ""]
    for png in sorted(figures.glob("*.png")):
        lines.append(f"![{png.stem}]({figures.name}/{png.name})")
    text = "\n".join(lines) + "\n"
    out.write_text(text, encoding="utf-8")
    return text
