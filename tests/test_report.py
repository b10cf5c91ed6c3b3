"""`uavtrack report` end to end on one seed (the shipped policies must load)."""

import pytest

from uavtrack.cli import main

#: Whole services as processes, real peers or the report: `make test` runs these,
#: `make test-fast` leaves them out.
pytestmark = pytest.mark.integration


def test_report_on_one_seed(tmp_path, capsys):
    out = tmp_path / "results.md"
    assert main(["report", "--out", str(out), "--seeds", "7", "--jobs", "2"]) == 0
    assert f"report: {out}" in capsys.readouterr().out
    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith(("| scenario1", "| scenario2"))]
    assert len(rows) == 15  # (scenario 1: T1; scenario 2: T1, T2) x 5 policies
    assert "| scenario2 | T2 | passive |" in text and text.count("| nashq |") == 3
    assert "## Against the goal" in text and text.count("| route-oracle |") == 3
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
