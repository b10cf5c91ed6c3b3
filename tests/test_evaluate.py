"""The simulator's determinism, the passive baseline, and `uavtrack evaluate` end to end."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from planner.sim.baselines import PassivePolicy, heading_change_toward
from planner.config import scenario_from_mapping
from planner.sim.simulator import Simulator
from uavtrack.cli import main
from planner.sim.factory import make_policy
from uavtrack.evaluate import evaluate, parse_seeds

ROOT = Path(__file__).resolve().parents[1]


def test_parse_seeds():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("7") == [7]
    assert parse_seeds("1, 4,9-10") == [1, 4, 9, 10]


def test_passive_heading_change_hand_values():
    pos = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    head = np.array([0.0, 0.0, math.pi / 2])
    aims = np.array([[10.0, 10.0], [0.0, 10.0], [-10.0, 0.0]])
    limit = np.radians([90, 30, 90])
    out = heading_change_toward(pos, head, aims, limit)
    assert np.degrees(out).tolist() == pytest.approx([45.0, 30.0, 90.0])


def test_passive_turns_toward_nearest_target(small_mapping):
    m = small_mapping
    m["targets"].append(dict(m["targets"][0], id="T2", start_m=[20, 112]))
    sc = scenario_from_mapping(m, "two")
    rec = Simulator(sc).run(PassivePolicy(), seed=0, steps=1)
    # At step 0 the policy sees the fused estimate of the first physics sample (index 0).
    # U1 at [20, 20] heading east: T1 near [60, 60] is nearer, so the change is the bearing of
    # T1's estimate minus the heading the telemetry reports, about +45 deg. The telemetry carries
    # yaw = pi/2 - heading as a float32 (planner/wire.py), so heading 0 comes back as
    # pi/2 - f32(pi/2) = -4.4e-8 rad; the position [20, 20] is exact in float32.
    est = rec.fused_state[0, 0, :2]
    assert not np.array_equal(est, rec.target_position_m[0, 0])  # an estimate, not the truth
    heading = math.pi / 2 - float(np.float32(math.pi / 2))
    expected = math.atan2(est[1] - 20.0, est[0] - 20.0) - heading
    assert rec.heading_change_rad[0, 0] == pytest.approx(expected, abs=1e-12)
    assert abs(math.degrees(expected) - 45.0) < 8.0
    # U2 at [20, 100] heading east: T2 at [20, 112] is nearer -> +90 deg (the limit).
    assert math.degrees(rec.heading_change_rad[0, 1]) == pytest.approx(90.0, abs=1e-12)
    assert not rec.safety_replaced.any()


def _json(scenario, seeds):
    return json.dumps(evaluate(scenario, "passive", seeds, progress=None).to_json(), sort_keys=True)


def test_same_seed_same_json_other_seed_differs(small_mapping):
    small_mapping["targets"][0]["process_noise_mps2"] = 0.2
    small_mapping["targets"][0]["behaviour"] = {
        "kind": "evasive",
        "points_m": [[280, 60]],
        "decoy_rate_hz": 0.3,
    }
    sc = scenario_from_mapping(small_mapping, "det")
    a, b, c = _json(sc, [4]), _json(sc, [4]), _json(sc, [5])
    assert a == b
    assert a.replace('"seed": 4', "") != c.replace('"seed": 5', "")
    ra = Simulator(sc).run(PassivePolicy(), 4)
    rb = Simulator(sc).run(PassivePolicy(), 4)
    assert np.array_equal(ra.target_position_m, rb.target_position_m)
    assert np.array_equal(ra.fused_state, rb.fused_state)


@pytest.mark.slow
def test_evaluate_cli_writes_json_and_plots(tmp_path, capsys):
    out_json = tmp_path / "res" / "s1.json"
    plots = tmp_path / "plots"
    code = main(
        [
            "evaluate",
            str(ROOT / "configs" / "scenario1.yaml"),
            "--policy",
            "passive",
            "--seeds",
            "0-1",
            "--json",
            str(out_json),
            "--plots",
            str(plots),
        ]
    )
    captured = capsys.readouterr()
    assert code == 0
    assert "[1/2] scenario1 passive seed 0" in captured.err
    assert "[2/2] scenario1 passive seed 1" in captured.err
    assert "T1" in captured.out and "min UAV-UAV separation" in captured.out
    data = json.loads(out_json.read_text())
    assert data["config"].endswith("scenario1.yaml") and data["policy"] == "passive"
    assert [r["seed"] for r in data["results"]] == [0, 1]
    for r in data["results"]:
        assert r["steps"] == 160
        assert set(r) >= {
            "tracking_loss",
            "escape_probability",
            "min_uav_separation_m",
            "min_obstacle_clearance_m",
            "track_rmse_m",
        }
        assert 0 <= r["tracking_loss"]["T1"] <= 160
        assert 0.0 <= r["escape_probability"]["T1"] <= 1.0
        assert r["track_rmse_m"] < 3.0  # below the stations' 3 m position noise
    losses = [r["tracking_loss"]["T1"] for r in data["results"]]
    assert data["summary"]["tracking_loss_mean"]["T1"] == pytest.approx(np.mean(losses))
    assert data["summary"]["tracking_loss_max"]["T1"] == max(losses)
    # The reach bound beside the loss: per run at most its loss, its mean in the table.
    bound = [r["unreachable_steps"]["T1"] for r in data["results"]]
    assert all(0 <= b <= x for b, x in zip(bound, losses, strict=True))
    assert data["summary"]["unreachable_mean"]["T1"] == pytest.approx(np.mean(bound))
    assert f"mean per run: T1 {np.mean(bound):.1f}" in captured.out
    pngs = sorted(p.name for p in plots.glob("*.png"))
    assert pngs == [
        f"scenario1_passive_seed0_{k}.png"
        for k in ("sensing", "targets", "tracking_loss", "trajectories")
    ]
    for p in plots.glob("*.png"):
        head = p.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_unwritable_json_path_fails_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(
        [
            "evaluate",
            str(ROOT / "configs" / "scenario1.yaml"),
            "--seeds",
            "0",
            "--json",
            str(blocker / "out.json"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--json" in err and err.count("\n") == 1


@pytest.mark.parametrize("policy", ["passive", "strategy"])
def test_policies_run_with_no_obstacles_and_an_evasive_target(small_mapping, policy):
    # A scenario in the open (the obstacles key left out) used to crash both policies in the
    # target's cover search (argmin of no obstacles).
    m = small_mapping
    del m["obstacles"]
    m["targets"][0]["behaviour"] = {"kind": "evasive", "points_m": [[150, 60]]}
    sc = scenario_from_mapping(m, "open")
    rec = Simulator(sc).run(make_policy(policy, sc), seed=0, steps=12)
    assert rec.target_position_m.shape[0] >= 12
    assert np.isfinite(rec.target_position_m).all()
