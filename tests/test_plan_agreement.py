"""tools/plan_agreement.py: the share of steps where companions planned differently for the
team, from their log lines, counted by hand on three small logs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
from plan_agreement import agreement  # noqa: E402

STAMP = "2026-12-16T15:04:05.123+00:00"


def _log(path: Path, sysid: int, plans: dict[int, str]) -> Path:
    lines = [f"{STAMP} companion[{sysid}] INFO vehicle {sysid}: engaged"]
    for step, plan in plans.items():
        lines.append(f"{STAMP} companion[{sysid}] INFO step {step}: state red, action +0 deg,"
                     f" target T1, course 90.0 deg, team plan {plan}")  # fmt: skip
    path.write_text("\n".join(lines) + "\n")
    return path


def test_steps_where_any_two_plans_differ(tmp_path):
    a = _log(tmp_path / "c1.log", 1, {0: "1:T1,2:T2", 1: "1:T1,2:T2", 2: "1:T1,2:-", 3: "?"})
    b = _log(tmp_path / "c2.log", 2, {0: "1:T1,2:T2", 1: "1:T2,2:T2", 2: "1:T1,2:-", 5: "1:-"})
    c = _log(tmp_path / "c3.log", 3, {2: "1:T1,2:T1"})
    out = agreement([a, b, c])
    # Shared steps (two or more plans): 0, 1, 2; step 3 is "?" (no plan), 5 only companion 2's.
    # They differ at 1 (1 and 2) and at 2 (3 against the others).
    assert out["companions"] == [1, 2, 3]
    assert (out["steps_shared"], out["steps_differ"]) == (3, 2)
    assert out["share_differ"] == 2 / 3
    assert out["pairs"] == {"1-2": {"steps": 3, "differ": 1}, "1-3": {"steps": 1, "differ": 1},
                            "2-3": {"steps": 1, "differ": 1}}  # fmt: skip
    assert agreement([a])["share_differ"] is None  # one companion: nothing to compare


def test_the_command_refuses_a_missing_log(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "plan_agreement.py"),
                          str(tmp_path / "none.log")], capture_output=True, text=True,
                         timeout=60)  # fmt: skip
    assert out.returncode == 2 and "no such file" in out.stderr
