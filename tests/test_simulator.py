"""The in-process simulator (planner/sim/simulator.py) over a few steps of the small scenario,
its snapshots, and the policy catalogue (planner/sim/factory.py)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import shapely

from planner.config import scenario_from_mapping
from planner.learn.nashq import PolicyFileError
from planner.sim.baselines import PassivePolicy
from planner.sim.factory import (
    LEARNED,
    POLICIES,
    PolicyOptions,
    UnknownPolicyError,
    make_policy,
)
from planner.sim.route_oracle import RouteOraclePolicy
from planner.sim.simulator import Simulator, build_snapshot
from planner.tactics.strategy_policy import StrategyPolicy


def _run(small_mapping, policy, steps=2, seed=0):
    sc = scenario_from_mapping(small_mapping, "small")
    return sc, Simulator(sc).run(policy, seed=seed, steps=steps)


def test_record_shapes_times_and_labels(small_mapping, constant_policy):
    small_mapping["ground_stations"].append(
        {"id": "GS3", "position_m": [0, 120], "position_noise_m": 3.0, "velocity_noise_mps": 0.5}
    )
    sc, rec = _run(small_mapping, constant_policy(0.0), steps=2, seed=3)
    t = 2 * 10 + 1  # 2 decision steps of 10 physics sub-steps, plus the start
    assert rec.physics_time_s.shape == (t,)
    assert rec.physics_time_s.tolist() == pytest.approx([0.1 * k for k in range(t)])
    assert rec.uav_position_m.shape == (t, 2, 2) and rec.uav_heading_rad.shape == (t, 2)
    assert rec.target_position_m.shape == (t, 1, 2) and rec.fused_state.shape == (t, 1, 4)
    assert rec.station_position_m.shape == (t, 3, 1, 2) and rec.physics_sensed.shape == (t, 2, 1)
    assert rec.decision_time_s.tolist() == [0.0, 1.0]
    assert rec.sensing.shape == (2, 2, 1) and rec.heading_change_rad.shape == (2, 2)
    assert rec.safety_replaced.shape == (2, 2) and not rec.safety_replaced.any()
    assert rec.target_mode == (("destination",), ("destination",))  # heading for (280, 60)
    assert (rec.scenario, rec.seed, rec.policy) == (sc, 3, "constant")
    assert rec.uav_ids == (1, 2) and rec.target_ids == ("T1",)
    # The start is recorded as it is: UAVs where the scenario puts them, the target at its start.
    assert rec.uav_position_m[0].tolist() == [[20.0, 20.0], [20.0, 100.0]]
    assert rec.uav_heading_rad[0].tolist() == [0.0, 0.0]
    assert rec.target_position_m[0, 0].tolist() == [60.0, 60.0]
    # Flying straight east at 1.5 m/s for 2 s.
    assert rec.uav_position_m[-1, :, 0] == pytest.approx([23.0, 23.0], abs=1e-5)
    assert rec.uav_position_m[-1, :, 1] == pytest.approx([20.0, 100.0], abs=1e-5)
    assert rec.heading_change_rad.tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_steps_default_to_the_scenario_and_heading_changes_are_bounded(small_mapping,
                                                                       constant_policy):
    small_mapping["time"]["steps"] = 2
    small_mapping["uavs"][1]["turn_limit_deg"] = 30
    sc = scenario_from_mapping(small_mapping, "small")
    # U1 asks for 0.3 rad left (17.2 deg, within its 90 deg limit); U2 for 1.0 rad right,
    # clamped to its 30 deg limit (eq. 1).
    rec = Simulator(sc).run(constant_policy([0.3, -1.0]), seed=0)
    assert rec.decision_time_s.tolist() == [0.0, 1.0]
    assert rec.heading_change_rad[:, 0] == pytest.approx([0.3, 0.3])
    assert rec.heading_change_rad[:, 1] == pytest.approx([-math.radians(30)] * 2)
    # The turn is taken at once (turn_rate_deg_s null): after step 1 U1 heads 0.3 rad.
    assert rec.uav_heading_rad[10, 0] == pytest.approx(0.3, abs=1e-6)
    assert rec.uav_heading_rad[20, 1] == pytest.approx(-math.radians(60), abs=1e-6)


def test_sensing_and_separations_match_the_recorded_positions(small_mapping, constant_policy):
    m = small_mapping
    m["uavs"][0]["position_m"] = [30, 45]  # 33.5 m from the target at (60, 60): within r = 40
    m["uavs"][1]["position_m"] = [30, 52]  # 7 m from U1
    sc, rec = _run(m, constant_policy(0.0), steps=1)
    d = np.linalg.norm(rec.uav_position_m - rec.target_position_m[:, None, 0, :], axis=2)
    assert rec.physics_sensed[0, :, 0].tolist() == [True, True]
    assert (rec.physics_sensed[:, :, 0] == (d <= 40.0)).all()
    assert (rec.sensing[0] > 0).tolist() == rec.physics_sensed[-1].tolist()
    assert rec.sensing[0, 0, 0] > 0
    sep = np.linalg.norm(rec.uav_position_m[:, 0] - rec.uav_position_m[:, 1], axis=1)
    assert rec.min_uav_separation_m == pytest.approx(sep.min(), abs=1e-9)
    box = shapely.box(140, 50, 160, 70)
    clear = [box.distance(shapely.Point(p)) for p in rec.uav_position_m.reshape(-1, 2)]
    assert rec.min_obstacle_clearance_m == pytest.approx(min(clear), abs=1e-6)
    del m["obstacles"]
    _, rec = _run(m, constant_policy(0.0), steps=1)
    assert rec.min_obstacle_clearance_m == math.inf


def test_fused_state_is_recorded_and_seen_by_the_policy(small_mapping):
    seen = []

    class Spy(PassivePolicy):
        name = "spy"

        def decide(self, snapshot):
            seen.append(snapshot)
            return super().decide(snapshot)

    sc, rec = _run(small_mapping, Spy(), steps=2)
    assert [s.step for s in seen] == [0, 1] and [s.time_s for s in seen] == [0.0, 1.0]
    assert all(s.dt_s == 1.0 and s.algorithm == sc.algorithm for s in seen)
    (track,) = seen[1].tracks
    assert track.time_s == pytest.approx(1.0)
    assert track.position_m.tolist() == rec.fused_state[10, 0, :2].tolist()
    assert track.velocity_mps.tolist() == rec.fused_state[10, 0, 2:].tolist()
    assert len(track.history_time_s) == 11  # samples 0 ... 10
    assert track.covariance.shape == (4, 4) and np.all(np.diag(track.covariance) > 0)
    assert np.allclose(track.covariance, track.covariance.T)
    # The stations' estimates average to the fused one (fusion method "average").
    assert rec.station_position_m[10, :, 0].mean(axis=0) == pytest.approx(
        rec.fused_state[10, 0, :2], abs=1e-9
    )
    assert seen[0].uavs[1].position_m.tolist() == [20.0, 100.0]


def test_policy_random_draws_do_not_change_the_world(small_mapping, constant_policy):
    class Dice:
        name = "dice"

        def reset(self, scenario, rng):
            self.rng = rng

        def decide(self, snapshot):
            self.rng.random(1000)
            return np.zeros(len(snapshot.uavs))

    small_mapping["targets"][0]["process_noise_mps2"] = 0.3
    _, a = _run(small_mapping, constant_policy(0.0), steps=1, seed=5)
    _, b = _run(small_mapping, Dice(), steps=1, seed=5)
    _, c = _run(small_mapping, constant_policy(0.0), steps=1, seed=6)
    assert np.array_equal(a.target_position_m, b.target_position_m)
    assert np.array_equal(a.fused_state, b.fused_state)
    assert not np.array_equal(a.fused_state, c.fused_state)


@pytest.mark.parametrize(
    ("answer", "shown"),
    [([0.0], "array([0.])"), ([0.0, math.nan], "array([ 0., nan])"),
     ([0.0, math.inf], "array([ 0., inf])")],
)  # fmt: skip
def test_a_bad_policy_answer_is_refused(small_mapping, constant_policy, answer, shown):
    class Bad:
        name = "bad"

        def reset(self, scenario, rng):
            pass

        def decide(self, snapshot):
            return np.array(answer)

    with pytest.raises(ValueError) as exc:
        _run(small_mapping, Bad(), steps=1)
    assert str(exc.value) == f"policy 'bad' returned {shown}; expected 2 finite heading changes"


def test_build_snapshot_takes_fixed_parameters_from_the_scenario(small_mapping):
    small_mapping["uavs"][1]["turn_rate_deg_s"] = 45
    small_mapping["uavs"][1]["turn_limit_deg"] = 60
    sc = scenario_from_mapping(small_mapping, "s")
    sim = Simulator(sc)
    snap = build_snapshot(sc, sim.world, 7, 7.5, [(1.0, 2.0, 0.25), (3.0, 4.0, -0.5)], ())
    assert (snap.step, snap.time_s, snap.dt_s, snap.tracks) == (7, 7.5, 1.0, ())
    assert snap.world is sim.world and snap.algorithm is sc.algorithm
    u1, u2 = snap.uavs
    assert (u1.uav_id, u1.position_m.tolist(), u1.heading_rad) == (1, [1.0, 2.0], 0.25)
    assert (u2.uav_id, u2.position_m.tolist(), u2.heading_rad) == (2, [3.0, 4.0], -0.5)
    assert (u1.speed_mps, u1.sensing_radius_m) == (1.5, 40.0)
    assert u1.turn_limit_rad == math.radians(90) and u2.turn_limit_rad == math.radians(60)
    assert u1.turn_rate_rad_s == math.inf and u2.turn_rate_rad_s == math.radians(45)
    assert not u1.position_m.flags.writeable


# --------------------------------------------------------------------------- factory


def test_catalogue_names():
    assert POLICIES == (
        "passive", "strategy", "lookahead", "nashq", "iql", "route-oracle", "clairvoyant",
        "nashq-random", "iql-random", "nashq-free", "nashq-joint", "nashq-joint-random",
    )  # fmt: skip
    assert LEARNED == ("nashq", "iql")


def test_the_clairvoyant_reference_rolls_out_lookahead_strategy_with_the_ablations_and_passive(small_mapping):
    from planner.sim.clairvoyant import ClairvoyantPolicy, ToldLookahead
    from planner.tactics.lookahead import LookaheadPolicy

    sc = scenario_from_mapping(small_mapping, "s")
    p = make_policy("clairvoyant", sc, PolicyOptions(use_mda=False, use_relay=False))
    assert type(p) is ClairvoyantPolicy and p.name == "clairvoyant"
    assert p.replan_steps == 20
    look, strategy, passive, told = p.bases
    assert type(strategy) is StrategyPolicy and type(passive) is PassivePolicy
    assert type(look) is LookaheadPolicy and look.strategy is not strategy
    assert type(told) is ToldLookahead
    assert told.strategy is not strategy and told.strategy is not look.strategy
    assert told.told_m is None  # told nothing before the reference has a plan
    for s in (strategy, look.strategy, told.strategy):
        assert (s.use_mda, s.use_intent, s.use_relay) == (False, True, False)
    assert PolicyOptions() == PolicyOptions(True, True, True, True, None, None)


def test_the_lookahead_builds_on_a_strategy_with_the_ablations(small_mapping):
    from planner.tactics.lookahead import LookaheadPolicy

    sc = scenario_from_mapping(small_mapping, "s")
    p = make_policy("lookahead", sc, PolicyOptions(use_intent=False, use_relay=False))
    assert type(p) is LookaheadPolicy and p.name == "lookahead"
    assert type(p.strategy) is StrategyPolicy
    assert (p.strategy.use_mda, p.strategy.use_intent, p.strategy.use_relay) == (True, False, False)
    assert make_policy("lookahead", sc).strategy is not p.strategy


@pytest.mark.parametrize("name", ["strategy", "route-oracle"])
def test_make_strategy_policies_with_ablations(small_mapping, name):
    sc = scenario_from_mapping(small_mapping, "s")
    cls = StrategyPolicy if name == "strategy" else RouteOraclePolicy
    p = make_policy(name, sc)
    assert type(p) is cls and (p.use_mda, p.use_intent, p.use_relay) == (True, True, True)
    p = make_policy(name, sc, PolicyOptions(use_mda=False, use_intent=True, use_relay=False))
    assert type(p) is cls and (p.use_mda, p.use_intent, p.use_relay) == (False, True, False)
    p = make_policy(name, sc, PolicyOptions(use_mda=True, use_intent=False, use_relay=True))
    assert (p.use_mda, p.use_intent, p.use_relay) == (True, False, True)
    assert p.name == name


def test_make_passive_and_unknown(small_mapping):
    sc = scenario_from_mapping(small_mapping, "s")
    assert type(make_policy("passive", sc)) is PassivePolicy
    with pytest.raises(UnknownPolicyError) as exc:
        make_policy("magic", sc)
    assert str(exc.value) == (
        "unknown policy 'magic'; available: passive, strategy, lookahead, nashq, iql, route-oracle,"
        " clairvoyant, nashq-random, iql-random, nashq-free, nashq-joint, nashq-joint-random"
    )


@pytest.mark.parametrize("name", ["nashq", "iql"])
def test_learned_policies_need_their_table_and_take_the_switches(small_mapping, name):
    sc = scenario_from_mapping(small_mapping, "s")
    with pytest.raises(PolicyFileError) as exc:
        make_policy(name, sc)
    assert str(exc.value) == f"policy {name!r} needs its Q table (a policy file)"
    q = SimpleNamespace(use_mda=True, use_intent=True, use_relay=True, trust_deg=180.0)
    out = make_policy(name, sc, PolicyOptions(False, False, False), learned=q)
    assert out is q
    assert (q.use_mda, q.use_intent, q.use_relay, q.trust_deg) == (False, False, False, 180.0)
    out = make_policy(name, sc, PolicyOptions(True, False, True, trust_deg=30.0), learned=q)
    assert (q.use_mda, q.use_intent, q.use_relay, q.trust_deg) == (True, False, True, 30.0)
    q2 = SimpleNamespace(use_mda=False, use_intent=False, use_relay=False, trust_deg=45.0)
    make_policy(name, sc, None, learned=q2)  # no options: the defaults
    assert (q2.use_mda, q2.use_intent, q2.use_relay, q2.trust_deg) == (True, True, True, 45.0)


def test_safety_replacements_are_recorded(small_mapping, constant_policy):
    """A UAV 2 m from the arena's west edge, heading west, asked to fly straight on: the safety
    layer (planner/tactics/safety.py, the geofence) replaces the action, and the record says so."""
    small_mapping["uavs"][0]["position_m"] = [2, 20]
    small_mapping["uavs"][0]["heading_deg"] = 180
    _, rec = _run(small_mapping, constant_policy(0.0), steps=1)
    assert rec.safety_replaced.tolist() == [[True, False]]
    assert rec.heading_change_rad[0, 0] != 0.0 and rec.heading_change_rad[0, 1] == 0.0
    assert rec.uav_position_m[:, 0, 0].min() > 0.0  # it stays in the arena


def test_out_of_range_uavs_sense_nothing(small_mapping, constant_policy):
    # Both UAVs start 56.6 m from the target (r = 40) and fly east for one step: still > 40 m.
    _, rec = _run(small_mapping, constant_policy(0.0), steps=1)
    d = np.linalg.norm(rec.uav_position_m - rec.target_position_m[:, None, 0, :], axis=2)
    assert d.min() > 40.0
    assert not rec.physics_sensed.any() and rec.sensing.tolist() == [[[0.0], [0.0]]]


def test_the_world_draws_from_the_first_child_stream(small_mapping, constant_policy):
    """The world's noise comes from child 0 of SeedSequence(seed) (the policy has child 1): the
    stations' first estimates are the first observations of a World seeded so."""
    from planner.world.geometry import WorldMap
    from planner.world.world import World

    sc, rec = _run(small_mapping, constant_policy(0.0), steps=1, seed=5)
    child = np.random.SeedSequence(5).spawn(2)[0]
    world = World(sc, WorldMap.from_scenario(sc), np.random.default_rng(child))
    first = world.observe()[0]  # (stations, 4) for target T1
    np.testing.assert_allclose(rec.station_position_m[0, :, 0], first[:, :2], rtol=0, atol=1e-12)


def test_the_policy_is_reset_with_the_scenario_and_the_second_child_stream(small_mapping):
    got = {}

    class Probe:
        name = "probe"

        def reset(self, scenario, rng):
            got["scenario"], got["draw"] = scenario, rng.random()

        def decide(self, snapshot):
            return np.zeros(len(snapshot.uavs))

    sc, _ = _run(small_mapping, Probe(), steps=1, seed=9)
    assert got["scenario"] == sc
    expected = np.random.default_rng(np.random.SeedSequence(9).spawn(2)[1]).random()
    assert got["draw"] == expected


def test_decision_times_are_k_dt_for_a_half_second_step(small_mapping):
    seen = []

    class Spy(PassivePolicy):
        def decide(self, snapshot):
            seen.append(snapshot.time_s)
            return super().decide(snapshot)

    small_mapping["time"]["dt_s"] = 0.5  # 5 physics sub-steps of 0.1 s
    _, rec = _run(small_mapping, Spy(), steps=3)
    assert rec.decision_time_s.tolist() == [0.0, 0.5, 1.0] and seen == [0.0, 0.5, 1.0]
    assert rec.physics_time_s.shape == (16,)
    assert rec.physics_sensed.dtype == bool and rec.safety_replaced.dtype == bool


def test_inverse_covariance_fusion_weighs_the_better_station(small_mapping):
    """fusion.method inverse_covariance reaches the fusion: with one station 10x more precise,
    the fused estimate lies much nearer its estimate than the plain average does."""
    small_mapping["fusion"]["method"] = "inverse_covariance"
    small_mapping["ground_stations"][1]["position_noise_m"] = 0.3
    small_mapping["ground_stations"][1]["velocity_noise_mps"] = 0.05
    _, rec = _run(small_mapping, PassivePolicy(), steps=1, seed=2)
    fused = rec.fused_state[10, 0, :2]
    good, poor = rec.station_position_m[10, 1, 0], rec.station_position_m[10, 0, 0]
    assert np.linalg.norm(fused - good) < 0.2 * np.linalg.norm(fused - poor)


def test_column_answers_are_flattened_and_the_px4_command_is_flown(small_mapping):
    from planner.wire import commanded_heading_rad, telemetry_pose

    class Column:
        name = "column"

        def reset(self, scenario, rng):
            pass

        def decide(self, snapshot):
            return np.array([[0.3], [0.0]])  # (N, 1)

    _, rec = _run(small_mapping, Column(), steps=1)
    assert rec.heading_change_rad.tolist() == [[0.3, 0.0]]
    h0 = telemetry_pose(20.0, 20.0, 0.0)[2]
    px4 = commanded_heading_rad(h0 + 0.3, "px4")
    assert px4 != commanded_heading_rad(h0 + 0.3, "ardupilot")  # float32 radians vs degrees
    assert rec.uav_heading_rad[10, 0] == px4


def test_build_snapshot_needs_one_pose_per_uav(small_mapping):
    sc = scenario_from_mapping(small_mapping, "s")
    with pytest.raises(ValueError):
        build_snapshot(sc, Simulator(sc).world, 0, 0.0, [(1.0, 2.0, 0.0)], ())


def test_a_cloned_run_flies_on_exactly_and_alone(small_mapping):
    """LiveRun.clone: the copy, given the same heading changes, goes through the same world
    (targets, noise, filters) as the run itself; flying the copy elsewhere leaves the run as it
    was; and the run flown step by step is the simulator's own."""
    from planner.sim.simulator import LiveRun

    sc = scenario_from_mapping(small_mapping, "small.yaml")
    sim = Simulator(sc)
    world_seq, _ = np.random.SeedSequence(4).spawn(2)
    live = LiveRun(sc, sim.world, np.random.default_rng(world_seq))
    live.sample()
    turn = np.full(len(sc.uavs), 0.3)
    for _ in range(3):
        live.apply(live.snapshot(), turn)
    twin, other = live.clone(), live.clone()
    assert twin.map is live.map and twin.world.rng is not live.world.rng
    for _ in range(4):
        live.apply(live.snapshot(), -turn)
        twin.apply(twin.snapshot(), -turn)
        other.apply(other.snapshot(), turn)  # elsewhere: must not move the run
    np.testing.assert_array_equal(twin.world.position_m, live.world.position_m)
    np.testing.assert_array_equal(twin.world.target_states(), live.world.target_states())
    np.testing.assert_array_equal(twin.fused, live.fused)
    assert twin.step == live.step == 7 and twin.index == live.index
    assert not np.array_equal(other.world.position_m, live.world.position_m)

    class Fixed:
        name = "fixed"

        def reset(self, scenario, rng):
            self.k = 0

        def decide(self, snap):
            self.k += 1
            return turn if self.k <= 3 else -turn

    record = Simulator(sc).run(Fixed(), 4, steps=7)
    np.testing.assert_array_equal(record.uav_position_m[-1], live.world.position_m)
    np.testing.assert_array_equal(record.fused_state[-1], live.fused)
