"""Nash-Q / independent Q policies: state encoding, training, policy files, evaluation."""

import json
import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.metrics import run_metrics
from planner.learn.nashq import PolicyFileError, QPolicy, StateSpace, scenario_hash
from planner.sim.simulator import Simulator
from planner.learn.training import TRAINING_SEED_BASE, train, training_seeds
from uavtrack.cli import main


def test_state_encoding():
    space = StateSpace(sections=5, d_bar_m=100.0)
    assert space.size == 5 * 8 * 2 and space.partner_size == 12
    here = np.array([0.0, 0.0])
    # P̃ 150 m straight ahead: section 1, sector 0, not near -> (1 * 8 + 0) * 2 + 0.
    assert space.own(here, 0.0, np.array([150.0, 0.0]), False) == 16
    # 50 m to the left (+90 deg): section 0, sector 2, near -> (0 + 2) * 2 + 1.
    assert space.own(here, 0.0, np.array([0.0, 50.0]), True) == 5
    # Partner 30 m behind: band 1 (20-60 m), quadrant 2 (behind) -> 1 * 4 + 2.
    assert space.partner(here, 0.0, np.array([-30.0, 0.0])) == 6


def test_training_seeds_are_disjoint_from_evaluation_seeds():
    seeds = training_seeds(3, 500)
    assert min(seeds) >= TRAINING_SEED_BASE
    assert not set(seeds) & set(range(0, 100_000))


@pytest.mark.parametrize("kind", ["nashq", "iql"])
def test_training_is_deterministic_and_learns_something(small_mapping, kind):
    sc = scenario_from_mapping(small_mapping, "small")
    a = train(sc, kind, cycles=3, steps=12, seed=1, sigma=0.6, gamma=0.9, epsilon0=0.125)
    b = train(sc, kind, cycles=3, steps=12, seed=1, sigma=0.6, gamma=0.9, epsilon0=0.125)
    ja = json.dumps(a.policy.to_json(sc, {}), sort_keys=True)
    assert ja == json.dumps(b.policy.to_json(sc, {}), sort_keys=True)
    assert len(a.average_q) == 3 and np.count_nonzero(a.policy.q) > 0
    c = train(sc, kind, cycles=3, steps=12, seed=2, sigma=0.6, gamma=0.9, epsilon0=0.125)
    assert json.dumps(c.policy.to_json(sc, {}), sort_keys=True) != ja


def test_policy_file_round_trip_and_refusals(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    trained = train(sc, "nashq", cycles=2, steps=10, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1)
    data = trained.policy.to_json(sc, {"cycles": 2})
    loaded = QPolicy.from_json(json.loads(json.dumps(data)), sc, "p.json", "nashq")
    assert np.allclose(loaded.q, np.round(trained.policy.q, 4))
    with pytest.raises(PolicyFileError, match="holds a nashq policy, not iql"):
        QPolicy.from_json(data, sc, "p.json", "iql")
    other = dict(small_mapping, name="other")
    other_sc = scenario_from_mapping(other, "other.yaml")
    assert scenario_hash(other_sc) != scenario_hash(sc)
    with pytest.raises(PolicyFileError, match="trained for scenario 'small'"):
        QPolicy.from_json(data, other_sc, "p.json", "nashq")
    with pytest.raises(PolicyFileError, match="not a uavtrack policy file"):
        QPolicy.from_json({"format": "x"}, sc, "p.json", "nashq")
    with pytest.raises(PolicyFileError, match="damaged"):
        QPolicy.from_json(dict(data, q_index=["x"]), sc, "p.json", "nashq")


def test_untrained_policy_flies_like_the_strategy_and_stays_safe(small_mapping):
    small_mapping["time"]["steps"] = 30
    sc = scenario_from_mapping(small_mapping, "small")
    from planner.tactics.strategy_policy import StrategyPolicy

    q = QPolicy(kind="nashq")
    rec_q = Simulator(sc).run(q, 5)
    rec_s = Simulator(sc).run(StrategyPolicy(), 5)
    assert q.overrides == 0 and q.decisions == 30 * len(sc.uavs)
    assert np.allclose(rec_q.uav_position_m, rec_s.uav_position_m)
    m = run_metrics(rec_q)
    assert m.min_uav_separation_m >= 5 and m.min_obstacle_clearance_m >= 5
    assert set(np.round(np.degrees(rec_q.heading_change_rad.ravel())).astype(int)) <= set(
        range(-90, 91, 15)
    )
    assert math.isfinite(m.track_rmse_m)


def test_train_cli_writes_policy_curve_and_refuses_bad_flags(
    tmp_path, small_mapping, write_config, capsys
):
    cfg = write_config(small_mapping)
    out = tmp_path / "pol" / "small_nashq.json"
    assert main(["train", str(cfg), "--out", str(out), "--cycles", "2", "--steps", "8"]) == 0
    captured = capsys.readouterr()
    assert "training nashq: cycle 2/2" in captured.err
    data = json.loads(out.read_text())
    assert data["format"] == "uavtrack-q-policy" and data["version"] == 1
    assert data["training"]["cycles"] == 2 and data["training"]["sigma"] == 0.6
    assert (tmp_path / "pol" / "small_nashq_q.csv").read_text().startswith("cycle,average_q,phi")
    assert (tmp_path / "pol" / "small_nashq_q.png").read_bytes()[:4] == b"\x89PNG"

    def evaluate_with(policy_file):
        argv = ["evaluate", str(cfg), "--policy", "nashq", "--policy-file", str(policy_file)]
        return main([*argv, "--seeds", "0", "--quiet"])

    assert evaluate_with(out) == 0
    capsys.readouterr()
    assert main(["train", str(cfg), "--out", str(tmp_path / "x.json"), "--sigma", "2"]) == 2
    assert "--sigma 2: must be in [0, 1]" in capsys.readouterr().err
    assert main(["train", str(cfg), "--out", str(tmp_path / "x.json"), "--trust-deg", "200"]) == 2
    assert "--trust-deg 200: must be in [0, 180]" in capsys.readouterr().err
    assert evaluate_with(tmp_path / "missing.json") == 2
    assert "missing.json: no such policy file" in capsys.readouterr().err


@pytest.mark.slow
def test_train_free_fly_in_a_region_and_evaluate_overrides_it(
    tmp_path, small_mapping, write_config, capsys
):
    """`train --fly-trust-deg` writes the flying region beside the training one without changing
    what is learned; `evaluate --trust-deg` overrides the file's region (0°: the strategy)."""
    cfg = write_config(small_mapping)
    free, limited = tmp_path / "free.json", tmp_path / "limited.json"
    base = ["train", str(cfg), "--cycles", "2", "--steps", "8"]
    assert main([*base, "--out", str(free)]) == 0
    assert main([*base, "--out", str(limited), "--fly-trust-deg", "30"]) == 0
    a, b = json.loads(free.read_text()), json.loads(limited.read_text())
    assert a["trust_deg"] == 180 and a["training"]["trust_deg"] == 180
    assert b["trust_deg"] == 30 and b["training"]["trust_deg"] == 180
    assert (a["q_index"], a["q_value"]) == (b["q_index"], b["q_value"])
    capsys.readouterr()

    def run(*extra):
        out = tmp_path / f"r{len(list(tmp_path.glob('r*.json')))}.json"
        argv = ["evaluate", str(cfg), "--seeds", "0,1", "--quiet", "--json", str(out), *extra]
        assert main(argv) == 0
        keys = ("tracking_loss", "flight_distance_m", "min_uav_separation_m")
        return [{k: r[k] for k in keys} for r in json.loads(out.read_text())["results"]]

    strategy = run("--policy", "strategy")
    assert run("--policy", "nashq", "--policy-file", str(free), "--trust-deg", "0") == strategy
    assert run("--policy", "nashq", "--policy-file", str(free)) != strategy  # 180: the table's
    capsys.readouterr()
    assert main(["evaluate", str(cfg), "--policy", "passive", "--trust-deg", "30"]) == 2
    assert "--trust-deg: only for --policy nashq or iql" in capsys.readouterr().err
    argv = ["evaluate", str(cfg), "--policy", "iql", "--policy-file", str(free)]
    assert main([*argv, "--trust-deg", "-5"]) == 2
    assert "--trust-deg -5: must be in [0, 180]" in capsys.readouterr().err
    assert main([*base, "--out", str(tmp_path / "x.json"), "--fly-trust-deg", "181"]) == 2
    assert "--fly-trust-deg 181: must be in [0, 180]" in capsys.readouterr().err


@pytest.mark.parametrize(("trust_deg", "allowed"), [(0.0, 0), (15.0, 1), (180.0, 12)])
def test_trust_region_keeps_the_learned_choice_near_the_strategy(small_mapping, trust_deg, allowed):
    """A table that prefers left turns, the harder the better, everywhere: with a trust region
    of θ the learned action stays within θ of the strategy policy's own action (0°: exactly
    it; 180°: the table wins). Unsafe actions stay excluded either way (the safety test above)."""
    small_mapping["time"]["steps"] = 6
    sc = scenario_from_mapping(small_mapping, "small")
    from planner.tactics.actions import ACTIONS_RAD
    from planner.tactics.strategy_policy import StrategyPolicy

    q = QPolicy(kind="iql", trust_deg=trust_deg)
    q.ensure_tables(sc)
    q.q[:] = 100.0 * ACTIONS_RAD[None, :]  # the more to the left, the better
    rec = Simulator(sc).run(q, 3, steps=1)
    s_rec = Simulator(sc).run(StrategyPolicy(), 3, steps=1)
    diff = np.round(np.degrees(rec.heading_change_rad[0] - s_rec.heading_change_rad[0]) / 15.0)
    assert np.all(np.abs(diff) <= allowed)
    if trust_deg == 180.0:
        assert np.all(np.degrees(rec.heading_change_rad[0]) == pytest.approx(90.0))
    else:
        # Each UAV turns as far left as the region lets it.
        want = np.minimum(np.degrees(s_rec.heading_change_rad[0]) + trust_deg, 90.0)
        np.testing.assert_allclose(np.degrees(rec.heading_change_rad[0]), want)
    data = q.to_json(sc, {})
    assert QPolicy.from_json(json.loads(json.dumps(data)), sc, "p.json").trust_deg == trust_deg
    with pytest.raises(PolicyFileError, match="trust_deg 200 is not in"):
        QPolicy.from_json(dict(data, trust_deg=200), sc, "p.json")
