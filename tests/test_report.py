"""`uavtrack report` end to end on one seed (the shipped policies must load)."""

from uavtrack.cli import main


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
