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
