"""Nash-Q / independent Q policies: state encoding, training, policy files, evaluation."""

import json
import math

import numpy as np
import pytest

import planner.learn.nashq as nashq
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
    assert "--trust-deg: only for --policy nashq, iql or their -random controls" in capsys.readouterr().err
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
    # End of cycle (eq. 29-30): the last step gets its own reward and the Φ-band term, with
    # no bootstrap. The UAV last decided at (x, 30) aiming at (x + 10, 30) and ends at
    # (x + 2, 30): d_ut 10 -> 8, d_uo falls by about 1.93 (μ < 1), alone: +50 of eq. (29).
    # The band: +100 for Φ in [190, 210] (threshold 200, ξ 10), -100 outside, all of it to
    # the one UAV. So Q += 0.5 (50 ± 100 - Q).
    for x, phi, value in ((62.0, 190.0, 150.0), (64.0, 0.0, -50.0)):
        before = q.q.copy()
        last = q._last[0]
        assert last.aim_m.tolist() == [x + 10.0, 30.0] and last.d_ut == pytest.approx(10.0)
        q.finish_cycle(phi, np.array([[x + 2.0, 30.0]]))
        changed = np.argwhere(q.q != before)
        assert len(changed) == 1
        idx = tuple(changed[0])
        full = (last.state, last.partner_state, last.action, last.partner_action)
        assert idx == ((last.state, last.action) if kind == "iql" else full)
        assert q.q[idx] == pytest.approx(before[idx] + 0.5 * (value - before[idx]), abs=1e-12)
        assert q._last == []
        after = q.q.copy()
        q.finish_cycle(phi, np.array([[x + 2.0, 30.0]]))  # nothing left to close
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
    q.finish_cycle(200.0, np.array([[64.0, 30.0]]))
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
        def finish_cycle(self, sensing_total, final_position_m):
            seen.append((self.kind, self.learning, self.epsilon, self.sigma, self.gamma,
                         self.trust_deg, list(self.taken_q), sensing_total,
                         np.array(final_position_m), self._prev_pos.copy()))  # fmt: skip
            super().finish_cycle(sensing_total, final_position_m)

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
    # The cycle closes from where the UAV ended: one step (at most 1.5 m) past its last decision.
    for s in seen:
        assert s[8].shape == (1, 2)
        # (the policy sees positions as telemetry gives them, to the millimetre)
        assert 1.0 < float(np.linalg.norm(s[8][0] - s[9][0])) <= 1.5 + 1e-3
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


# ---------------------------------------------------------------- state space and tables


def test_scenario_hash_is_the_repr_without_source_and_link(small_mapping):
    """The hash is sha256 of the Scenario repr with source="" and the trailing link field cut
    off (so files written before ``link`` existed keep their hash), first 16 hex digits."""
    import dataclasses
    import hashlib

    sc = scenario_from_mapping(small_mapping, "small.yaml")
    r = repr(dataclasses.replace(sc, source=""))
    cut = r.index(", link=")  # link is the last field
    text = r[:cut] + ")"
    assert scenario_hash(sc) == hashlib.sha256(text.encode()).hexdigest()[:16]
    assert len(scenario_hash(sc)) == 16
    # Neither the file name nor the MAVLink layout matter; the name does.
    assert scenario_hash(dataclasses.replace(sc, source="elsewhere.yaml")) == scenario_hash(sc)
    moved = dataclasses.replace(sc.link, gcs_port=sc.link.gcs_port + 1)
    assert scenario_hash(dataclasses.replace(sc, link=moved)) == scenario_hash(sc)
    assert scenario_hash(dataclasses.replace(sc, name="other")) != scenario_hash(sc)


def test_sections_span_the_arena_diagonal(small_mapping):
    """H of eq. (25) = ceil(diagonal / d̄): 300 x 120 m, d̄ 100 -> ceil(3.231) = 4;
    300 x 400 m (diagonal 500 exactly) -> 5; d̄ 1000 -> 1."""
    from planner.learn.nashq import sections_for

    assert sections_for(scenario_from_mapping(small_mapping, "s")) == 4
    small_mapping["arena"]["height_m"] = 400
    small_mapping["uavs"][1]["position_m"] = [20, 300]
    assert sections_for(scenario_from_mapping(small_mapping, "s")) == 5
    small_mapping["algorithm"]["d_bar_m"] = 1000
    assert sections_for(scenario_from_mapping(small_mapping, "s")) == 1


@pytest.mark.parametrize(
    ("deg", "sectors", "want"),
    [
        (0.0, 8, 0),
        (22.4, 8, 0),
        (22.6, 8, 1),
        (-22.4, 8, 0),
        (-22.6, 8, 7),
        (180.0, 8, 4),
        (-180.0, 8, 4),
        (337.6, 8, 0),
        (400.0, 8, 1),  # 40 deg after wrapping
        (-400.0, 8, 7),  # -40 deg
        (44.9, 4, 0),
        (45.1, 4, 1),
        (-45.1, 4, 3),
        (135.1, 4, 2),
        (-134.9, 4, 3),
    ],
)
def test_sector_centres_sector_0_on_the_heading(deg, sectors, want):
    """Sector k covers [k w - w/2, k w + w/2) with w = 360°/sectors, counter-clockwise."""
    from planner.learn.nashq import _sector

    assert _sector(math.radians(deg), sectors) == want


def test_own_state_near_flag_and_zero_distance():
    space = StateSpace(sections=4, d_bar_m=50.0)
    here = np.array([10.0, 10.0])
    # P̃ on the UAV: section 0, bearing 0 whatever the heading -> 0 (+1 when near).
    assert space.own(here, 2.0, here.copy(), False) == 0
    assert space.own(here, 2.0, here.copy(), True) == 1
    # P̃ 120 m away at bearing 90° while heading 90°: dead ahead, section 2 (100, 150].
    assert space.own(here, math.pi / 2, np.array([10.0, 130.0]), False) == (2 * 8 + 0) * 2
    # ... and heading 0: to the left, sector 2.
    assert space.own(here, 0.0, np.array([10.0, 130.0]), True) == (2 * 8 + 2) * 2 + 1
    # Beyond the last section: clamped to section 3; behind to the right (-135°): sector 5.
    far = here + 400 * np.array([math.cos(-3 * math.pi / 4), math.sin(-3 * math.pi / 4)])
    assert space.own(here, 0.0, far, False) == (3 * 8 + 5) * 2
    # Heading is subtracted, not added: heading 45°, P̃ at bearing 90° -> relative 45°: sector 1.
    assert space.own(here, math.pi / 4, np.array([10.0, 40.0]), False) == (0 * 8 + 1) * 2


@pytest.mark.parametrize(
    ("dist", "band"), [(0.5, 0), (19.9, 0), (20.0, 0), (20.1, 1), (60.0, 1), (60.1, 2), (500, 2)]
)
def test_partner_distance_bands(dist, band):
    """Partner place = band (< 20 m incl. 20, <= 60 m, beyond) x quadrant of the bearing."""
    space = StateSpace(sections=2, d_bar_m=100.0)
    here = np.array([5.0, 5.0])
    assert space.partner(here, 0.0, here + [dist, 0.0]) == band * 4 + 0
    # To the right of a UAV heading north: relative bearing -90° -> quadrant 3.
    assert space.partner(here, math.pi / 2, here + [dist, 0.0]) == band * 4 + 3
    # Ahead-left of a UAV heading east at 100°: quadrant 1.
    d = dist * np.array([math.cos(math.radians(100)), math.sin(math.radians(100))])
    assert space.partner(here, 0.0, here + d) == band * 4 + 1


def test_q_tables_have_the_documented_shapes_and_are_kept(small_mapping):
    sc = scenario_from_mapping(small_mapping, "s")  # H = 4
    q = QPolicy(kind="nashq")
    q.ensure_tables(sc)
    assert q.space == StateSpace(4, 100.0)
    assert q.q.shape == (4 * 8 * 2, 12, 13, 13) and not q.q.any()
    iql = QPolicy(kind="iql")
    iql.ensure_tables(sc)
    assert iql.q.shape == (64, 13)
    # Existing tables and state space are not replaced.
    table = np.ones((64, 13))
    kept = QPolicy(kind="iql", q=table, space=StateSpace(9, 1.0))
    kept.ensure_tables(sc)
    assert kept.q is table and kept.space == StateSpace(9, 1.0)


def test_policy_kind_and_name():
    assert QPolicy().kind == "nashq" and QPolicy().name == "nashq"
    assert QPolicy(kind="iql").name == "iql"
    assert QPolicy(kind="iql", name="mine").name == "mine"
    p = QPolicy()
    assert (p.learning, p.epsilon, p.sigma, p.gamma, p.trust_deg) == (False, 0.0, 0.6, 0.9, 180.0)
    assert (p.use_mda, p.use_intent, p.use_relay) == (True, True, True)
    assert (p.decisions, p.overrides, p.taken_q, p.q, p.space) == (0, 0, [], None, None)
    with pytest.raises(ValueError, match=r"^unknown Q policy kind 'sarsa'$"):
        QPolicy(kind="sarsa")


def test_stage_game_values_eq24_and_max_for_iql():
    """NashQ^i(s') = x^T A y with A = Q[s_i, p_ij], B = Q[s_j, p_ji]^T (eq. 24); iql: max_a Q."""
    space = StateSpace(1, 100.0)
    q = QPolicy(kind="nashq", space=space, q=np.zeros((16, 12, 13, 13)))
    # Matching pennies on actions {0, 1} between state (2, 5) (row) and (7, 9) (column), every
    # other action strictly dominated (-10 against 0): x = y = (1/2, 1/2), values 1.5 and -1.5
    # around the offsets: A = 1.5 + [[1, -1], [-1, 1]], B = -1.5 + [[-1, 1], [1, -1]].
    a = np.zeros((13, 13))
    a[2:] = -10.0
    a[:2, :2] = 1.5 + np.array([[1.0, -1.0], [-1.0, 1.0]])
    b = np.zeros((13, 13))
    b[:, 2:] = -10.0
    b[:2, :2] = -1.5 + np.array([[-1.0, 1.0], [1.0, -1.0]])
    q.q[2, 5] = a
    q.q[7, 9] = b.T
    a, b = q._stage(2, 5, 7, 9)
    assert np.array_equal(a, q.q[2, 5]) and np.array_equal(b, q.q[7, 9].T)
    assert q._value(2, 5, 7, 9) == pytest.approx(1.5, abs=1e-9)
    assert q._value(7, 9, 2, 5) == pytest.approx(-1.5, abs=1e-9)
    iql = QPolicy(kind="iql", space=space, q=np.zeros((16, 13)))
    iql.q[4] = np.arange(13.0) - 20.0
    assert iql._value(4, 11, 0, 3) == -8.0


def test_q_update_moves_by_sigma_toward_the_target():
    """Eq. (22)/(23): Q <- Q + σ (target - Q), at (s, a) for iql, (s, p, a_i, a_j) for nashq."""
    from planner.learn.nashq import _Step

    step = _Step(3, 4, 1, 5, 6, 0.0, 0.0, 0.0, np.zeros(2))
    iql = QPolicy(kind="iql", sigma=0.25, q=np.full((8, 13), 2.0))
    iql._update(step, 10.0)  # 2 + 0.25 (10 - 2) = 4
    assert iql.q[3, 5] == 4.0 and np.count_nonzero(iql.q != 2.0) == 1
    nq = QPolicy(kind="nashq", sigma=0.25, q=np.full((8, 12, 13, 13), 2.0))
    nq._update(step, -6.0)  # 2 + 0.25 (-6 - 2) = 0
    assert nq.q[3, 4, 5, 6] == 0.0 and np.count_nonzero(nq.q != 2.0) == 1


# ---------------------------------------------------------------- decisions with several UAVs


def _three_uavs(small_mapping):
    """Three UAVs like UAV 1 of the small scenario (1.5 m/s, turns up to 90°), and a function
    building the snapshot of a step from their poses (no tracks)."""
    from planner.sim.simulator import build_snapshot
    from planner.world.geometry import WorldMap

    u = small_mapping["uavs"][0]
    small_mapping["uavs"] = [dict(u, id=k + 1, position_m=[20 + 30 * k, 20]) for k in range(3)]
    sc = scenario_from_mapping(small_mapping, "three")
    world = WorldMap.from_scenario(sc)
    return sc, lambda step, poses: build_snapshot(sc, world, step, float(step), poses, ())


def _box_distance(x, y):
    """Distance from (x, y) to the small scenario's box, x 140-160, y 50-70."""
    return math.hypot(max(140 - x, 0, x - 160), max(50 - y, 0, y - 70))


# Poses at step 0: UAV 0 and UAV 2 are 55 m apart (partners), UAV 1 is 12 m from the box.
_POSES0 = [(60.0, 30.0, 0.0), (128.0, 60.0, 0.0), (60.0, 85.0, math.pi / 2)]
_POSES1 = [(61.0, 31.0, 0.3), (129.0, 61.0, 0.4), (59.0, 84.0, 1.4)]


def _distances(poses):
    """(d_uo, d_s, partner) per UAV, by hand: nearest of box surface and other UAVs; the sum
    of distances to the other UAVs; the nearest other UAV."""
    out = []
    for i, (x, y, _) in enumerate(poses):
        sep = {j: math.hypot(x - p[0], y - p[1]) for j, p in enumerate(poses) if j != i}
        near = min(sep, key=sep.get)
        out.append((min(_box_distance(x, y), sep[near]), sum(sep.values()), near))
    return out


def test_several_uavs_partner_spread_and_near_flag(small_mapping):
    """The partner is the nearest other UAV; d_uo the nearest obstacle surface or UAV; d_s the
    sum of distances to the others (eq. 28); near when d_uo - d_min < 10 m."""
    sc, snap = _three_uavs(small_mapping)
    q = QPolicy(kind="nashq")
    q.reset(sc, np.random.default_rng(0))
    q.decide(snap(0, _POSES0))
    want = _distances(_POSES0)
    assert [w[2] for w in want] == [2, 2, 0]
    aims = [p.virtual_point_m for p in q._strategy.last_info.plans]
    for i, (last, (d_uo, d_s, partner)) in enumerate(zip(q._last, want, strict=True)):
        assert last.partner == partner
        assert last.d_uo == pytest.approx(d_uo, abs=1e-9)
        assert last.d_s == pytest.approx(d_s, abs=1e-9)
        x, y, h = _POSES0[i]
        here = np.array([x, y])
        assert last.d_ut == pytest.approx(float(np.hypot(*(aims[i] - here))), abs=1e-12)
        assert np.array_equal(last.aim_m, aims[i])
        near = d_uo - 5.0 < 10.0
        assert last.state == q.space.own(here, h, aims[i], near)
        px, py, _ = _POSES0[partner]
        assert last.partner_state == q.space.partner(here, h, np.array([px, py]))
    assert [w[0] for w in want] == pytest.approx([55.0, 12.0, 55.0])
    assert [last.state % 2 for last in q._last] == [0, 1, 0]  # only UAV 1 is near
    # Untrained: every UAV flies the strategy's action, and nothing is overridden.
    assert q.decisions == 3 and q.overrides == 0
    assert [last.action for last in q._last] == [0, 0, 0]


def test_near_flag_edge_at_10_m_above_d_min(small_mapping):
    """near = d_uo - d_min < 10: 14.9 m from the box is near, 15.1 m is not (d_min 5)."""
    sc, snap = _three_uavs(small_mapping)
    q = QPolicy(kind="iql")
    q.reset(sc, np.random.default_rng(0))
    for x, near in ((125.1, 1), (124.9, 0)):
        q.decide(snap(0, [(x, 60.0, 0.0), (20.0, 20.0, 0.0), (20.0, 100.0, 0.0)]))
        assert q._last[0].state % 2 == near


def test_nashq_update_for_several_uavs_by_hand(small_mapping):
    """Eq. (23)-(24) with three UAVs, σ = 0.5, γ = 0.8: Q[s, p, 3, 3] = 10 + s + p / 100 in every
    state, all else 0, so the stage game of (s_i, p_ij) against (s_j, p_ji) has (3, 3) as its
    max-sum pure equilibrium, NashQ^i = 10 + s_i + p_ij / 100, and every UAV plays 3 (+30°).
    Each UAV's entry (s_i, p_ij, 3, 3) then moves halfway to r_i + 0.8 NashQ^i(s'), r_i from
    eq. (29) with its own distances."""
    from planner.learn.reward import step_reward

    sc, snap = _three_uavs(small_mapping)
    q = QPolicy(kind="nashq", learning=True, epsilon=0.0, sigma=0.5, gamma=0.8)
    q.reset(sc, np.random.default_rng(0))
    s_idx = np.arange(q.q.shape[0])[:, None]
    p_idx = np.arange(q.q.shape[1])[None, :]
    q.q[:, :, 3, 3] = 10.0 + s_idx + p_idx / 100.0
    before = q.q.copy()
    out = q.decide(snap(0, _POSES0))
    assert out.tolist() == pytest.approx([math.radians(30)] * 3)
    assert q.overrides == 3 and q.decisions == 3
    first = list(q._last)
    assert [(s.action, s.partner_action) for s in first] == [(3, 3)] * 3
    # Q of the entries taken: (s_i, p_ij, 3, the partner's predicted action 3).
    assert q.taken_q == pytest.approx([10.0 + s.state + s.partner_state / 100 for s in first])
    assert len({(s.state, s.partner_state) for s in first}) == 3  # three distinct entries
    assert np.array_equal(q.q, before)
    q.decide(snap(1, _POSES1))
    second = q._last
    d0, d1 = _distances(_POSES0), _distances(_POSES1)
    changed = {tuple(ix) for ix in np.argwhere(q.q != before)}
    assert changed == {(s.state, s.partner_state, 3, 3) for s in first}
    for i, s in enumerate(first):
        x, y, _ = _POSES1[i]
        d_ut = math.hypot(s.aim_m[0] - x, s.aim_m[1] - y)
        r = step_reward(d0[i][0], d1[i][0], s.d_ut, d_ut, d0[i][1], d1[i][1])
        nash = 10.0 + second[i].state + second[i].partner_state / 100
        old = 10.0 + s.state + s.partner_state / 100
        want = old + 0.5 * (r + 0.8 * nash - old)
        assert q.q[s.state, s.partner_state, 3, 3] == pytest.approx(want, abs=1e-9)


def test_training_cycle_without_decisions_records_zero_average_q(small_mapping):
    """A cycle of 0 steps takes no (state, action) entry: its average Q is 0, not nan."""
    small_mapping["uavs"] = small_mapping["uavs"][:1]
    sc = scenario_from_mapping(small_mapping, "one")
    result = train(sc, "iql", cycles=1, steps=0, seed=0, sigma=0.5, gamma=0.8, epsilon0=0.1)
    assert result.average_q == (0.0,) and result.seeds == (TRAINING_SEED_BASE,)
    assert not result.policy.q.any()


def test_turn_limit_caps_the_learned_action(small_mapping):
    """Actions beyond the UAV's turn limit are never chosen: a table that prefers +90° gets
    +45° with a 45° limit (the limit itself is allowed) and +30° with a 40° limit."""
    from planner.tactics.actions import ACTIONS_RAD

    for limit, want in ((45, 45.0), (40, 30.0)):
        mapping = json.loads(json.dumps(small_mapping))
        mapping["uavs"][0]["turn_limit_deg"] = limit
        sc, snap = _one_uav(mapping)
        q = QPolicy(kind="iql")
        q.reset(sc, np.random.default_rng(0))
        q.q[:] = 100.0 * ACTIONS_RAD[None, :]
        assert np.degrees(q.decide(snap(0, (60.0, 30.0, 0.0)))).tolist() == pytest.approx([want])
        assert q.overrides == 1 and q.taken_q == [pytest.approx(100 * math.radians(want))]


def test_exploration_only_while_learning(small_mapping):
    """ε-greedy: with ε = 1 while learning the action is drawn from the safe ones (varied);
    with learning off the greedy (here the strategy's) action every time."""
    sc, snap = _one_uav(small_mapping)
    seen = {}
    for learning, eps in ((True, 1.0), (False, 1.0)):
        q = QPolicy(kind="iql", learning=learning, epsilon=eps)
        q.reset(sc, np.random.default_rng(4))
        seen[(learning, eps)] = {
            round(math.degrees(q.decide(snap(k, (60.0, 30.0, 0.0)))[0])) for k in range(6)
        }
    assert len(seen[(True, 1.0)]) >= 3 and seen[(True, 1.0)] <= set(range(-90, 91, 15))
    assert seen[(False, 1.0)] == {0}


def test_policy_json_fields_threshold_and_rounding(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small.yaml")
    q = QPolicy(kind="nashq", trust_deg=30.0)
    q.ensure_tables(sc)
    flat = q.q.reshape(-1)
    flat[7] = 1e-9  # not above 1e-9: left out
    flat[8] = 2e-9  # kept, rounds to 0.0
    flat[9] = -3.14159
    data = q.to_json(sc, {"cycles": 3})
    assert data == {
        "format": "uavtrack-q-policy",
        "version": 1,
        "kind": "nashq",
        "scenario": "small",
        "scenario_hash": scenario_hash(sc),
        "training": {"cycles": 3},
        "trust_deg": 30.0,
        "state_space": {
            "sections": 4,
            "d_bar_m": 100.0,
            "bearing_sectors": 8,
            "near_margin_m": 10.0,
            "partner_bands_m": [20.0, 60.0],
            "partner_quadrants": 4,
        },
        "shape": [64, 12, 13, 13],
        "q_index": [8, 9],
        "q_value": [0.0, -3.1416],
    }
    loaded = QPolicy.from_json(json.loads(json.dumps(data)), sc, "p.json", "nashq")
    assert loaded.space == StateSpace(4, 100.0) and loaded.trust_deg == 30.0
    assert loaded.kind == "nashq" and loaded.learning is False
    assert loaded.q.reshape(-1)[9] == -3.1416 and np.count_nonzero(loaded.q) == 1


@pytest.mark.parametrize(
    ("trust", "ok"), [(None, True), (0.0, True), (180.0, True), (-0.5, False), (180.5, False)]
)
def test_policy_file_trust_region_bounds(small_mapping, trust, ok):
    """trust_deg must lie in [0, 180] (both ends allowed); files without it get 180."""
    sc = scenario_from_mapping(small_mapping, "small.yaml")
    q = QPolicy(kind="iql")
    q.ensure_tables(sc)
    data = q.to_json(sc, {})
    if trust is None:
        del data["trust_deg"]
    else:
        data["trust_deg"] = trust
    if ok:
        want = 180.0 if trust is None else trust
        assert QPolicy.from_json(data, sc, "p.json", "iql").trust_deg == want
    else:
        with pytest.raises(PolicyFileError, match=rf"^p\.json: trust_deg {trust:g} is not in"):
            QPolicy.from_json(data, sc, "p.json", "iql")


@pytest.mark.parametrize("key", ["shape", "q_index", "q_value", "state_space"])
def test_policy_file_missing_parts_are_damaged(small_mapping, key):
    sc = scenario_from_mapping(small_mapping, "small.yaml")
    q = QPolicy(kind="iql")
    q.ensure_tables(sc)
    data = q.to_json(sc, {})
    del data[key]
    with pytest.raises(PolicyFileError, match=r"^p\.json: damaged policy file \("):
        QPolicy.from_json(data, sc, "p.json")
    # Any kind is accepted when none is asked for; a wrong one is named.
    with pytest.raises(PolicyFileError, match=r"^p\.json: holds a iql policy, not nashq$"):
        QPolicy.from_json(q.to_json(sc, {}), sc, "p.json", "nashq")


@pytest.mark.parametrize("bad", [None, float("nan"), float("inf")])
def test_a_q_value_that_is_not_a_number_is_damage(small_mapping, bad):
    sc = scenario_from_mapping(small_mapping, "small.yaml")
    q = QPolicy(kind="iql")
    q.ensure_tables(sc)
    q.q[(0,) * q.q.ndim] = 1.5  # one stored entry at least
    data = q.to_json(sc, {})
    assert data["q_value"]
    QPolicy.from_json(dict(data), sc, "p.json")  # the file as written loads
    data["q_value"] = [bad, *data["q_value"][1:]]
    with pytest.raises(PolicyFileError, match=r"^p\.json: damaged policy file \(a Q value is not"):
        QPolicy.from_json(data, sc, "p.json")


@pytest.mark.parametrize(
    ("phi", "sensing", "want"),
    [
        # In the band (Φ = 200, ξ = 10): +100 shared by ς_i / Σ ς.
        (200.0, None, [100 / 3] * 3),  # nothing sensed or flown yet: equal shares
        (200.0, [3.0, 1.0, 0.0], [75.0, 25.0, 0.0]),  # ς = (3, 1, 0) over 1 m each
        (210.0, [3.0, 1.0, 0.0], [75.0, 25.0, 0.0]),  # the band's edge is in it
        # Below (Φ = 0): -100 shared by (1 - ς_i / Σ ς) / (N - 1), so the UAV that sensed
        # nothing takes half and the best tracker an eighth.
        (0.0, [3.0, 1.0, 0.0], [-12.5, -37.5, -50.0]),
        (0.0, None, [-100 / 3] * 3),
        # Above (Φ = 210.5): the UAV that sensed nothing gave up participation and gets none;
        # the two others share by the complement among themselves.
        (210.5, [3.0, 1.0, 0.0], [-25.0, -75.0, 0.0]),
    ],
)
def test_finish_cycle_assigns_the_band_term_by_contribution(small_mapping, monkeypatch, phi,
                                                             sensing, want):  # fmt: skip
    """Eq. (29)-(30) at the end of a cycle, three UAVs, σ = 0.5, from Q = 0. The last step's
    own reward of eq. (29) (tested in test_one_q_update_by_hand) is held at 0 here, so the
    entries show the band term alone."""
    monkeypatch.setattr(nashq, "step_reward", lambda *a: 0.0)
    sc, snap = _three_uavs(small_mapping)
    q = QPolicy(kind="nashq", learning=True, sigma=0.5)
    q.reset(sc, np.random.default_rng(0))
    q.decide(snap(0, _POSES0))
    assert q._sensing == [] and q._flight == []
    if sensing is not None:
        q._sensing = [np.array(sensing)]
        q._flight = [np.ones(3)]
    entries = [(s.state, s.partner_state, s.action, s.partner_action) for s in q._last]
    assert len(set(entries)) == 3
    q.finish_cycle(phi, np.array([p[:2] for p in _POSES0]))
    assert [q.q[e] for e in entries] == pytest.approx([0.5 * w for w in want], abs=1e-12)
    assert np.count_nonzero(q.q) == sum(w != 0 for w in want)


def test_the_partner_game_uses_each_uav_place_as_the_partner_sees_it(small_mapping):
    """Eq. (23)-(24) with the factored game: UAV i's matrices are A = Q[s_i, p_ij] and
    B = Q[s_j, p_ji]^T, p_ji being i's place as seen from its partner j. Three UAVs on a line,
    all heading east: U0 at x 20, U1 at x 30, U2 at x 45. U2's nearest is U1 (15 m), but U1's
    nearest is U0 (10 m): "nearest" is not mutual. U2 sits 15 m dead ahead of U1 (band < 20 m,
    quadrant 0: index 0), while U1's place relative to its own partner U0 is 10 m behind
    (quadrant 2: index 2), the index an earlier version used. U1 as seen from U2 is 15 m
    behind: index 2."""
    sc, snap = _three_uavs(small_mapping)
    calls = []

    class Spy(QPolicy):
        def _stage(self, s_i, p_ij, s_j, p_ji):
            calls.append((p_ij, p_ji))
            return super()._stage(s_i, p_ij, s_j, p_ji)

    q = Spy(kind="nashq")
    q.reset(sc, np.random.default_rng(0))
    poses = [(20.0, 100.0, 0.0), (30.0, 100.0, 0.0), (45.0, 100.0, 0.0)]
    q.decide(snap(0, poses))
    assert [last.partner for last in q._last] == [1, 0, 1]
    # U0: U1 10 m ahead (0), U0 seen from U1 10 m behind (2); U1: U0 behind (2), U1 seen from
    # U0 ahead (0); U2: U1 behind (2), U2 seen from U1 ahead (0).
    assert calls == [(0, 2), (2, 0), (2, 0)]
    # The learning step bootstraps from the same game in the new state.
    calls.clear()
    q.learning = True
    q.decide(snap(1, poses))
    assert calls[:3] == [(0, 2), (2, 0), (2, 0)]  # NashQ(s') of each UAV


def test_a_reset_keeps_the_strategy_and_its_maps_unless_a_switch_moved(small_mapping):
    """Training resets the Q policy every cycle: the strategy under it is kept, and with it the
    planning maps of the world, so a map is built once per training, not once per cycle; a
    switch that moved gives a new strategy policy with the new switch."""
    small_mapping["time"]["steps"] = 3
    sc = scenario_from_mapping(small_mapping, "small")
    q = QPolicy(kind="nashq")
    q.ensure_tables(sc)
    sim = Simulator(sc)
    sim.run(q, 0)
    strategy, maps = q._strategy, dict(q._strategy._maps)
    assert len(maps) == 1
    sim.run(q, 1)
    assert q._strategy is strategy and q._strategy._maps == maps
    q.use_relay = False
    sim.run(q, 1)
    assert q._strategy is not strategy and q._strategy.use_relay is False


def test_a_reset_for_another_scenario_keeps_each_world_map(small_mapping):
    """Training on several scenarios in turn resets the Q policy with each: the strategy under
    it keeps every world's planning map (a map is keyed by its world, d_min and resolution)."""
    from planner.world.geometry import WorldMap

    sc = scenario_from_mapping(small_mapping, "small")
    other = scenario_from_mapping(small_mapping, "small")
    q = QPolicy(kind="nashq")
    q.reset(sc, np.random.default_rng(0))
    world = WorldMap.from_scenario(sc)
    first = q._strategy.planning_map(world, sc.algorithm.d_min_m, 1.0)
    q.reset(other, np.random.default_rng(0))
    second_world = WorldMap.from_scenario(other)
    second = q._strategy.planning_map(second_world, other.algorithm.d_min_m, 1.0)
    q.reset(sc, np.random.default_rng(1))
    assert list(q._strategy._maps.values()) == [first, second]
    assert q._strategy.planning_map(world, sc.algorithm.d_min_m, 1.0) is first


@pytest.mark.parametrize("kind", ["nashq", "iql"])
def test_the_acquisition_switch_reaches_the_learned_policies(small_mapping, kind):
    from planner.sim.factory import PolicyOptions, make_policy

    sc = scenario_from_mapping(small_mapping, "small")
    off = make_policy(kind, sc, PolicyOptions(use_acquisition=False), learned=QPolicy(kind=kind))
    off.reset(sc, np.random.default_rng(0))
    assert off.use_acquisition is False and off._strategy.use_acquisition is False
    on = make_policy(kind, sc, learned=QPolicy(kind=kind))
    on.reset(sc, np.random.default_rng(0))
    assert on.use_acquisition is True and on._strategy.use_acquisition is True


def test_a_team_that_changes_starts_its_per_uav_records_again(small_mapping):
    """A companion hears its teammates one by one, so its snapshot's team can grow, and shrink
    when one falls silent. The records of the step before (eq. 23's, eq. 30's) belong to the
    other team: they start again, the step across the change updates no Q entry, and the
    decision is the one a fresh policy makes. (Before, the flight record subtracted a (2, 2)
    array from a (3, 2) one and the companion died.)"""
    from dataclasses import replace

    from planner.sim.simulator import build_snapshot
    from planner.world.geometry import WorldMap

    from planner.sim.snapshot import TrackView

    sc, _ = _three_uavs(small_mapping)
    world = WorldMap.from_scenario(sc)
    two = replace(sc, uavs=sc.uavs[:2])
    # One target among the UAVs, so that eq. (30)'s sensing record is kept every step too.
    times = np.array([0.0, 1.0])
    track = TrackView.from_history("T1", times, np.array([[80.0, 40.0], [81.0, 40.0]]),
                                   np.array([[1.0, 0.0], [1.0, 0.0]]))  # fmt: skip

    def snap(step, poses, team=sc):
        return build_snapshot(team, world, step, float(step), poses, (track,))

    def policy():
        q = QPolicy(kind="nashq", learning=True, epsilon=0.0, sigma=0.5, gamma=0.8)
        q.reset(sc, np.random.default_rng(0))
        q.q[:, :, 3, 3] = 10.0 + np.arange(q.q.shape[0])[:, None]
        return q

    q = policy()
    before = q.q.copy()
    q.decide(snap(0, _POSES0[:2], two))
    assert len(q._last) == 2 and len(q._sensing) == 1
    grown = q.decide(snap(1, _POSES1))  # three UAVs now
    assert np.array_equal(q.q, before)  # nothing learnt across the change
    assert len(q._last) == 3 and q._flight == []
    assert len(q._sensing) == 1 and q._sensing[0].shape == (3,)
    fresh = policy()
    assert grown.tolist() == fresh.decide(snap(1, _POSES1)).tolist()
    q.decide(snap(2, _POSES0))  # the same team again: learning and the flight record go on
    assert not np.array_equal(q.q, before)
    assert len(q._flight) == 1 and q._flight[0].shape == (3,)
    changed = q.q.copy()
    q.decide(snap(3, _POSES1[:2], two))  # one falls silent
    assert np.array_equal(q.q, changed) and len(q._last) == 2 and q._flight == []
    assert len(q._sensing) == 1 and q._sensing[0].shape == (2,)
