"""`uavtrack report` end to end on one seed (the shipped policies must load)."""

from pathlib import Path

import pytest

from planner.sim.factory import PolicyOptions
from planner.sim.metrics import run_metrics
from planner.sim.simulator import Simulator
from uavtrack.cli import main
from uavtrack.config_io import load_scenario
from uavtrack.policy_io import open_policy

#: Whole services as processes, real peers or the report: `make test` runs these,
#: `make test-fast` leaves them out.
pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]


def test_report_on_one_seed(tmp_path, capsys):
    out = tmp_path / "results.md"
    assert main(["report", "--out", str(out), "--seeds", "7", "--steps", "12", "--jobs", "2"]) == 0
    assert f"report: {out}" in capsys.readouterr().out
    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith(("| scenario1", "| scenario2"))]
    assert len(rows) == 36  # (scenario 1: T1; scenario 2: T1, T2) x 12 policies
    assert "decision steps (of 12)" in text
    assert f"Regenerate with `uavtrack report --out {out} --seeds 7 --steps 12`." in text
    # Each row's numbers are the run's own: the same seed and steps in-process give them.
    # nashq-free is the nashq table flown with the free choice: nashq at trust_deg 180.
    free = PolicyOptions(trust_deg=180.0)
    for name, policy, options in (
        ("scenario1", "passive", None),
        ("scenario2", "strategy", None),
        ("scenario2", "nashq-free", free),
    ):
        scenario = load_scenario(ROOT / "configs" / f"{name}.yaml")
        flown = open_policy("nashq" if options else policy, scenario, options)
        metrics = run_metrics(Simulator(scenario).run(flown, 7, 12))
        for t, loss in metrics.tracking_loss.items():
            escape = metrics.escape_probability[t]
            sep = metrics.min_uav_separation_m
            # One seed: the mean is the run's loss and the 95 % interval has no width (n/a -> 0).
            row = next(r for r in rows if r.startswith(f"| {name} | {t} | {policy} |"))
            cells = [c.strip() for c in row.strip("|").split("|")]
            assert cells[3].startswith(f"{float(loss):.1f} ± "), row
            assert cells[4] == f"{escape:.3f}", row
            assert cells[5] == f"{sep:.2f}", row
    assert "| scenario2 | T2 | passive |" in text and text.count("| nashq |") == 3
    assert "## Against the goal" in text and text.count("| route-oracle |") == 3
    assert text.count("| clairvoyant |") == 3 and "the clairvoyant limit" in text
    assert text.count("| lookahead |") == 3 and "on seeds 7 only (1 runs per cell)" in text
    assert text.count("| nashq-random |") == 3 and text.count("| iql-random |") == 3
    assert text.count("| nashq-free |") == 3 and "nashq-free (the paper's free choice)" in text
    assert text.count("| nashq-joint |") == 3 and text.count("| nashq-joint-random |") == 3
    joint = [x for x in text.splitlines() if x.startswith("- scenario2 T2: nashq-joint ")]
    assert len(joint) == 1 and "vs its random-table control" in joint[0]
    # The runs went through the sweep engine: their records are kept, and a second report
    # does none of them again.
    runs = tmp_path / "results_runs" / "records.jsonl"
    assert len(runs.read_text().splitlines()) == 24  # 2 scenarios x 12 policies x 1 seed
    assert main(["report", "--out", str(out), "--seeds", "7", "--steps", "12", "--jobs", "2"]) == 0
    assert "24 of 24 runs already recorded" in capsys.readouterr().err
    assert out.read_text() == text
    figures = tmp_path / "results_figures"
    pngs = {p.name for p in figures.glob("*.png")}
    assert "scenario2_nashq_seed7_trajectories.png" in pngs
    assert "scenario1_passive_seed7_tracking_loss.png" in pngs
    for name in pngs:
        assert f"results_figures/{name}" in text


def test_report_refuses_a_non_markdown_output(tmp_path, capsys):
    assert main(["report", "--out", str(tmp_path / "r.txt")]) == 2
    assert "the report is Markdown (.md)" in capsys.readouterr().err


def test_report_names_each_policy_file_with_its_training_and_flying_regions(
    tmp_path, monkeypatch
):
    import json

    from uavtrack import report

    training = {"cycles": 500, "steps": 80, "seed": 0, "trust_deg": 180.0}
    (tmp_path / "scenario1_nashq.json").write_text(
        json.dumps({"training": training, "trust_deg": 45.0})
    )
    (tmp_path / "scenario2_iql.json").write_text("{damaged")
    monkeypatch.setattr(report, "POLICY_DIR", tmp_path)
    (line,) = report._learned_lines()
    assert line == (
        "iql / nashq use the shipped policies: `scenario1_nashq.json` (500 x 80, seed 0, trained"
        " with actions within 180° of the strategy's, flown within 45°)."
    )

