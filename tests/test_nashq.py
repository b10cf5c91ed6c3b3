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


def _one_uav(small_mapping):
    from planner.sim.simulator import build_snapshot
    from planner.world.geometry import WorldMap

    small_mapping["uavs"] = small_mapping["uavs"][:1]
    sc = scenario_from_mapping(small_mapping, "one")
    world = WorldMap.from_scenario(sc)
    return sc, lambda step, pose: build_snapshot(sc, world, step, float(step), [pose], ())


@pytest.mark.parametrize("kind", ["iql", "nashq"])
def test_one_q_update_by_hand(small_mapping, kind):
    """Eq. (22) (iql) / eq. (23)-(24) (nashq) for one UAV and one transition, σ = 0.5, γ = 0.8.

    Every Q entry is 0 but action 3 (+30°; for nashq the joint action (3, 3)), worth 10 in
    every state: the greedy action is 3, and max_a Q(s') = NashQ(s') = 10 whatever s' is (the
    stage game's pure equilibrium with the largest payoff sum is (3, 3), paying 10).
    The UAV at (60, 30) aims at (70, 30) (10 m ahead: no tracks yet); it is then put at (62, 30):
    d_ut 10 -> 8 (Δ2 = -2), d_uo to the box (x 140-160, y 50-70) sqrt(80² + 20²) ->
    sqrt(78² + 20²) (Δ1 = -1.94), μ = 0.97 < 1, no other UAV (Δ4 = 0): the +50 case of
    eq. (29).
    New Q = 10 + 0.5 (50 + 0.8 * 10 - 10) = 34.
    """
    sc, snap = _one_uav(small_mapping)
    q = QPolicy(kind=kind, learning=True, epsilon=0.0, sigma=0.5, gamma=0.8)
    q.reset(sc, np.random.default_rng(0))
    if kind == "iql":
        q.q[:, 3] = 10.0
    else:
        q.q[:, :, 3, 3] = 10.0
    before = q.q.copy()
    assert q.decide(snap(0, (60.0, 30.0, 0.0))).tolist() == pytest.approx([math.radians(30)])
    assert np.array_equal(q.q, before)  # nothing to learn from yet
    assert q._last[0].aim_m.tolist() == [70.0, 30.0]
    q.decide(snap(1, (62.0, 30.0, 0.0)))
    changed = np.argwhere(q.q != before)
    assert len(changed) == 1
    idx = tuple(changed[0])
    assert idx[1:] == ((3,) if kind == "iql" else (0, 3, 3))
    assert q.q[idx] == pytest.approx(34.0, abs=1e-12)
    assert math.hypot(80, 20) - math.hypot(78, 20) == pytest.approx(1.94, abs=0.005)
    # End of cycle (eq. 29-30): the last step gets the Φ-band term, +100 for Φ in [190, 210]
    # (threshold 200, ξ 10), all of it to the one UAV, with no bootstrap: Q += 0.5 (100 - Q).
    for phi, value in ((190.0, 100.0), (0.0, -100.0)):
        before = q.q.copy()
        last = q._last[0]
        q.finish_cycle(phi)
        changed = np.argwhere(q.q != before)
        assert len(changed) == 1
        idx = tuple(changed[0])
        full = (last.state, last.partner_state, last.action, last.partner_action)
        assert idx == ((last.state, last.action) if kind == "iql" else full)
        assert q.q[idx] == pytest.approx(before[idx] + 0.5 * (value - before[idx]), abs=1e-12)
        assert q._last == []
        after = q.q.copy()
        q.finish_cycle(phi)  # nothing left to close
        assert np.array_equal(q.q, after)
        q.decide(snap(2, (64.0, 30.0, 0.0)))  # a new cycle: no update from the closed one
        assert np.array_equal(q.q, after)


def test_no_update_when_not_learning(small_mapping):
    sc, snap = _one_uav(small_mapping)
    q = QPolicy(kind="iql", learning=False, sigma=0.5, gamma=0.8)
    q.reset(sc, np.random.default_rng(0))
    q.q[:, 3] = 10.0
    before = q.q.copy()
    q.decide(snap(0, (60.0, 30.0, 0.0)))
    q.decide(snap(1, (62.0, 30.0, 0.0)))
    q.finish_cycle(200.0)
    assert np.array_equal(q.q, before)


def test_training_loop_schedule_seeds_and_curves(small_mapping, monkeypatch):
    """train(): cycle c flies world seed 1,000,000 + 100,000 S + c with ε = ε0 (1 - c / cycles)
    (ε0 = 0.3, 2 cycles: 0.3, 0.15), closes it with its Φ, and records the mean Q taken and Φ;
    afterwards the policy stops learning and exploring."""
    import planner.learn.training as training

    small_mapping["uavs"] = small_mapping["uavs"][:1]
    sc = scenario_from_mapping(small_mapping, "one")
    seen = []

    class Recording(QPolicy):
        def finish_cycle(self, sensing_total):
            seen.append((self.kind, self.learning, self.epsilon, self.sigma, self.gamma,
                         self.trust_deg, list(self.taken_q), sensing_total))  # fmt: skip
            super().finish_cycle(sensing_total)

    monkeypatch.setattr(training, "QPolicy", Recording)
    calls = []
    result = train(sc, "iql", cycles=2, steps=2, seed=2, sigma=0.5, gamma=0.8, epsilon0=0.3,
                   progress=lambda *a: calls.append(a), trust_deg=45.0)  # fmt: skip
    assert result.seeds == (1_200_000, 1_200_001)
    assert [s[2] for s in seen] == pytest.approx([0.3, 0.15], abs=1e-12)
    assert all(s[:2] == ("iql", True) and s[3:6] == (0.5, 0.8, 45.0) for s in seen)
    assert [len(s[6]) for s in seen] == [2, 2]  # taken_q restarts each cycle: 2 steps x 1 UAV
    assert result.average_q == pytest.approx([float(np.mean(s[6])) for s in seen], abs=1e-12)
    assert result.mean_reward_phi == tuple(s[7] for s in seen)
    assert calls == [(c + 1, 2, result.average_q[c]) for c in range(2)]
    assert result.policy.learning is False and result.policy.epsilon == 0.0
    assert isinstance(result.policy, Recording) and np.count_nonzero(result.policy.q) > 0


def test_policy_file_refusal_messages_without_training(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small.yaml")
    q = QPolicy(kind="iql")
    q.ensure_tables(sc)
    q.q[3, 4] = 1.23456
    data = json.loads(json.dumps(q.to_json(sc, {"cycles": 0})))
    assert data["q_index"] == [3 * 13 + 4] and data["q_value"] == [1.2346]
    loaded = QPolicy.from_json(data, sc, "p.json")
    assert loaded.kind == "iql" and loaded.q[3, 4] == 1.2346 and np.count_nonzero(loaded.q) == 1
    with pytest.raises(PolicyFileError, match=r"^p\.json: policy file version 2 is not supported$"):
        QPolicy.from_json(dict(data, version=2), sc, "p.json")
    with pytest.raises(PolicyFileError, match=r"^p\.json: not a uavtrack policy file$"):
        QPolicy.from_json([], sc, "p.json")
    with pytest.raises(PolicyFileError) as err:
        QPolicy.from_json(dict(data, scenario_hash="abc"), sc, "p.json")
    assert str(err.value) == (
        f"p.json: trained for scenario 'small' (hash abc), not for small.yaml (hash"
        f" {scenario_hash(sc)}); retrain it with `uavtrack train`"
    )
    with pytest.raises(PolicyFileError, match=r"^p\.json: table shape \[2, 13\] does not fit"):
        QPolicy.from_json(dict(data, shape=[2, 13], q_index=[], q_value=[]), sc, "p.json")


def test_training_is_repeatable_with_the_default_free_choice(small_mapping):
    """Same arguments, same table (the world seeds are fixed); trust_deg defaults to 180°."""
    small_mapping["uavs"] = small_mapping["uavs"][:1]
    sc = scenario_from_mapping(small_mapping, "one")
    runs = [train(sc, "iql", cycles=1, steps=3, seed=3, sigma=0.5, gamma=0.8, epsilon0=0.3)
            for _ in range(2)]  # fmt: skip
    assert np.array_equal(runs[0].policy.q, runs[1].policy.q)
    assert np.count_nonzero(runs[0].policy.q) > 0
    assert runs[0].policy.trust_deg == 180.0
