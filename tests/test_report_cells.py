"""Which runs `uavtrack report` plans: the clairvoyant reference on the first seeds only."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("reference_seeds, ref", [(2, [4, 5]), (1, [4]), (0, [4]), (9, [4, 5, 6])])
def test_report_runs_the_reference_on_the_first_seeds_only(reference_seeds, ref):
    from uavtrack import report, sweep

    files = [sweep.ScenarioFile.read(ROOT / "configs" / "scenario1.yaml")]
    cells = report.report_cells(files, [4, 5, 6], 12, reference_seeds)
    by_policy: dict[str, list[int]] = {}
    for c in cells:
        by_policy.setdefault(c.policy, []).append(c.seed)
    assert by_policy.pop("clairvoyant") == ref
    assert set(by_policy) == set(report.REPORT_POLICIES) - {"clairvoyant"}
    assert all(s == [4, 5, 6] for s in by_policy.values())
    assert {c.steps for c in cells} == {12}


def test_the_families_section_is_the_sweep_summary_one_level_down():
    from uavtrack import report

    def rec(scenario, policy, seed, loss):
        return {"scenario": scenario, "scenario_sha256": scenario, "policy": policy,
                "seed": seed, "steps": 10, "total_loss": loss, "family": "open",
                "min_uav_separation_m": 9.0, "min_obstacle_clearance_m": None, "d_min_m": 5.0}  # fmt: skip

    records = [rec("open-1", "passive", 1000, 10), rec("open-1", "strategy", 1000, 4),
               rec("open-1", "passive", 1001, 10), rec("open-1", "strategy", 1001, 6)]  # fmt: skip
    lines = report.family_section(records)
    assert lines[0] == "## Scenario families (`uavtrack sweep` records)"
    assert lines[2].startswith("4 runs on 1 generated scenarios, seeds 1000-1001;")
    assert "### Family open" in lines and "### All families" in lines
    assert not any(line.startswith("# ") for line in lines)
    row = next(line for line in lines if line.startswith("| strategy |"))
    assert "| 5.0 | 0.50" in row  # mean loss per run; 10 / 20 of passive's


def test_report_refuses_families_that_are_not_sweeps(tmp_path, capsys):
    from uavtrack.cli import main

    code = main(["report", "--out", str(tmp_path / "r.md"), "--families", str(tmp_path)])
    assert code == 2
    assert "--families" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("got", "ci_got", "ctl", "ci_ctl", "word"),
    [
        (5.0, 1.0, 9.0, 2.0, "better, beyond the intervals"),  # 6 < 7
        (5.0, 1.0, 8.0, 2.0, "within the intervals"),  # 6 == 6: they touch
        (9.0, 2.0, 5.0, 1.0, "worse, beyond the intervals"),
        (5.0, 0.0, 5.0, 0.0, "within the intervals"),
    ],
)
def test_a_learned_policy_beats_its_control_only_beyond_the_intervals(got, ci_got, ctl, ci_ctl,
                                                                       word):  # fmt: skip
    from uavtrack.report import _against_control

    line = _against_control(
        "nashq",
        {"tracking_loss_mean": {"T1": got}, "tracking_loss_ci95": {"T1": ci_got}},
        {"tracking_loss_mean": {"T1": ctl}, "tracking_loss_ci95": {"T1": ci_ctl}},
        "T1",
    )
    assert line == f"nashq {got:.1f} vs its random-table control {ctl:.1f} ({word})."
