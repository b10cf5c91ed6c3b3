"""Nash-Q over the team's choices (planner/learn/joint_choice.py): states, rewards, one update
by hand, the aims of each choice, training and policy files."""

import json
import math

import numpy as np
import pytest

import planner.learn.joint_choice as jc
from planner.config import scenario_from_mapping
from planner.learn.joint_choice import (
    OPTIONS,
    JointChoicePolicy,
    band_of,
    coverage_rewards,
    own_state,
    partner_state,
)
from planner.learn.nashq import QPolicy
from planner.learn.training import train
from planner.sim.policy import PolicyFileError
from planner.sim.simulator import Simulator, build_snapshot
from planner.sim.snapshot import TrackView
from planner.tactics.strategy_policy import StrategyPolicy
from planner.world.geometry import WorldMap


def _track(tid, x, y, vx, vy, t_s=0.0):
    """A track seen straight for 5 s up to ``t_s``, at (x, y) then."""
    times = np.arange(t_s - 5.0, t_s + 0.01, 0.5)
    pos = np.array([[x + vx * (t - t_s), y + vy * (t - t_s)] for t in times])
    vel = np.tile([vx, vy], (len(times), 1)).astype(float)
    return TrackView.from_history(tid, times, pos, vel)


def _alongside(sc, world, k):
    """Step k of one UAV at (60 + 2k, 30) heading east and T1 40 m ahead of it, going east at
    2 m/s."""
    return build_snapshot(sc, world, k, float(k), [(60.0 + 2 * k, 30.0, 0.0)],
                          (_track("T1", 100.0 + 2 * k, 30.0, 2.0, 0.0, float(k)),))  # fmt: skip


def _aim_of(pol, snap, option, nearest):
    """Where UAV 0 flies under ``option``, for the track the policy gives it (as it flies)."""
    return pol._aim(snap, 0, option, pol._target_of(snap, 0, option, nearest))


def _snap(small_mapping, poses, tracks, n_uavs=None, step=0):
    if n_uavs is not None:
        small_mapping["uavs"] = small_mapping["uavs"][:n_uavs]
    sc = scenario_from_mapping(small_mapping, "small")
    return sc, build_snapshot(sc, WorldMap.from_scenario(sc), step, float(step), poses, tracks)


@pytest.mark.parametrize(
    "sensing, want",
    [
        # Nobody senses anything: G = 0, D = 0.
        (np.zeros((2, 2)), [0.0, 0.0]),
        # Both sense the only target: G = 1, neither alone.
        (np.array([[0.3], [0.9]]), [1.0, 1.0]),
        # UAV 0 alone on target 0, UAV 1 alone on target 1, target 2 unseen: G = 2 of 3.
        (np.array([[0.1, 0.0, 0.0], [0.0, 0.4, 0.0]]), [1.0, 1.0]),
        # UAV 1 with UAV 0 on target 0 and alone on target 1: (2 + 0) / 2 and (2 + 1) / 2.
        (np.array([[0.2, 0.0], [0.5, 0.5]]), [1.0, 1.5]),
    ],
)
def test_coverage_rewards_by_hand(sensing, want):
    assert coverage_rewards(sensing).tolist() == pytest.approx(want)


def test_coverage_rewards_without_targets():
    assert coverage_rewards(np.zeros((3, 0))).tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "d, band", [(0.0, 0), (40.0, 0), (40.001, 1), (120.0, 1), (120.5, 2), (320.0, 2), (321.0, 3)]
)
def test_target_bands_are_in_sensing_radii(d, band):
    assert band_of(d, 40.0, jc.TARGET_BANDS_R) == band


def test_state_indices_cover_the_table_once():
    own = {
        own_state(b, n, s, f)
        for b in range(4)
        for n in (False, True)
        for s in (False, True)
        for f in (False, True)
    }
    assert own == set(range(jc.OWN_STATES))
    partner = {partner_state(b, s) for b in range(3) for s in (False, True)}
    assert partner == set(range(jc.PARTNER_STATES))


def test_states_by_hand(small_mapping):
    """Two UAVs (r = 40 m, 1.5 m/s), two tracks. UAV 1 at (60, 30) is 30 m from T1 at (90, 30)
    (band 0, the nearest of the team to T1, no one else senses T1, T1 at 2 m/s is faster).
    UAV 2 at (60, 100) is sqrt(30² + 70²) = 76 m from T1 and sqrt(100² + 20²) = 102 m from T2
    at (160, 120): its nearest is T1 (band 1, not the nearest of the team, UAV 1 senses T1, faster).
    The UAVs are 70 m apart: partner band 1 (40-120 m) for both, same nearest target."""
    tracks = (_track("T1", 90.0, 30.0, 2.0, 0.0), _track("T2", 160.0, 120.0, 0.5, 0.0))
    _, snap = _snap(small_mapping, [(60.0, 30.0, 0.0), (60.0, 100.0, 0.0)], tracks)
    pol = JointChoicePolicy()
    own, partner, p_ij, p_ji, nearest, _ = pol._states(snap)
    assert nearest.tolist() == [0, 0]
    assert partner.tolist() == [1, 0]
    assert own.tolist() == [own_state(0, True, False, True), own_state(1, False, True, True)]
    assert own.tolist() == [5, 11]
    assert p_ij.tolist() == p_ji.tolist() == [partner_state(1, True)] * 2 == [3, 3]


def test_states_with_a_slow_target_and_partners_apart(small_mapping):
    """UAV 1 near slow T2 (0.5 m/s < 1.5 m/s), UAV 2 near T1: different nearest targets."""
    tracks = (_track("T1", 30.0, 100.0, 2.0, 0.0), _track("T2", 250.0, 20.0, 0.5, 0.0))
    _, snap = _snap(small_mapping, [(240.0, 20.0, 0.0), (20.0, 100.0, 0.0)], tracks)
    own, partner, p_ij, p_ji, nearest, _ = JointChoicePolicy()._states(snap)
    assert nearest.tolist() == [1, 0]
    assert own.tolist() == [own_state(0, True, False, False), own_state(0, True, False, True)]
    # 220 m + apart: band 2 (beyond 3 r = 120 m), not the same target.
    assert p_ij.tolist() == p_ji.tolist() == [partner_state(2, False)] * 2


def test_states_the_nearest_of_the_team_is_per_target(small_mapping):
    """UAV 1 at (40, 10) has T2 (50, 10) 10 m away and T1 (40, 60) 50 m away; UAV 2 at (40, 115)
    has T1 55 m away and T2 sqrt(10² + 105²) = 105.5 m away. UAV 2's nearest target is T1, but
    UAV 1 is nearer to T1 (50 < 55): UAV 2 is not the nearest of the team. T2 moves at exactly
    the UAVs' 1.5 m/s: not faster. Nobody senses the other's target (50 m and 105.5 m > r)."""
    tracks = (_track("T1", 40.0, 60.0, 1.0, 0.0), _track("T2", 50.0, 10.0, 1.5, 0.0))
    _, snap = _snap(small_mapping, [(40.0, 10.0, 0.0), (40.0, 115.0, 0.0)], tracks)
    own, partner, p_ij, p_ji, nearest, _ = JointChoicePolicy()._states(snap)
    assert nearest.tolist() == [1, 0]
    assert own.tolist() == [own_state(0, True, False, False), own_state(1, False, False, False)]
    assert own.tolist() == [4, 8]
    # 105 m apart: band 1 (40-120 m) for both, different nearest targets.
    assert p_ij.tolist() == p_ji.tolist() == [partner_state(1, False)] * 2 == [2, 2]


def test_states_a_uav_behind_the_box_does_not_sense(small_mapping):
    """T1 at (150, 80) just above the box (x 140-160, y 50-70). UAV 2 at (150, 45), 35 m away
    (within r = 40 m) but behind the box; UAV 1 at (150, 100), 20 m away in the clear. So for
    UAV 1 nobody else senses T1 (eq. 2 with line of sight), and for UAV 2 someone does."""
    _, snap = _snap(small_mapping, [(150.0, 100.0, 0.0), (150.0, 45.0, 0.0)],
                    (_track("T1", 150.0, 80.0, 1.0, 0.0),))  # fmt: skip
    own, _, _, _, nearest, senses = JointChoicePolicy()._states(snap)
    assert senses.tolist() == [[True], [False]]
    assert own.tolist() == [own_state(0, True, False, False), own_state(0, False, True, False)]


def test_one_q_update_by_hand(small_mapping):
    """One UAV (its own partner), T1 40 m ahead moving with it. Every Q entry is 0 but the joint
    choice (pursue, pursue), worth 20: the stage game's pure equilibrium with the largest sum
    is (pursue, pursue), so the UAV pursues, and NashQ(s') = 20.
    After the step the UAV at (62, 30) senses T1 at (102, 30) (40 m = r, clear line of sight):
    G = 1, D = 1, M = 1, reward 2. With σ = 0.5, γ = 0.8: Q = 20 + 0.5 (2 + 0.8 * 20 - 20) = 19.
    The state: band 0, nearest of the team, no one else senses, T1 faster: own_state 5."""
    pursue = OPTIONS.index("pursue")
    sc, snap0 = _snap(small_mapping, [(60.0, 30.0, 0.0)], (_track("T1", 100.0, 30.0, 2.0, 0.0),), 1)
    pol = JointChoicePolicy(learning=True, sigma=0.5, gamma=0.8)
    pol.reset(sc, np.random.default_rng(0))
    pol.q[:, :, pursue, pursue] = 20.0
    before = pol.q.copy()
    action = pol.decide(snap0)
    assert pol.last_options == ["pursue"]
    assert action[0] == pytest.approx(0.0)  # T1 straight ahead
    # What it reports: pursuing T1, 40 m ahead, on the edge of its disc (sensed: green).
    plan = pol.last_info.plans[0]
    assert (plan.state, plan.case, plan.target_id) == ("green", "pursue", "T1")
    assert plan.virtual_point_m.tolist() == [100.0, 30.0]
    assert np.array_equal(pol.q, before)
    pol.decide(_alongside(sc, WorldMap.from_scenario(sc), 1))
    changed = np.argwhere(pol.q != before)
    assert [tuple(c) for c in changed] == [(5, 0, pursue, pursue)]
    assert pol.q[5, 0, pursue, pursue] == pytest.approx(19.0, abs=1e-12)
    # The value of each choice taken, against the partner's predicted one: 20, then 19.
    assert pol.taken_q == pytest.approx([20.0, 19.0])
    assert pol.visits[5, 0, pursue, pursue] == 1
    pol.decide(_alongside(sc, WorldMap.from_scenario(sc), 2))
    assert pol.visits[5, 0, pursue, pursue] == 2 and pol.visits.sum() == 2
    # The cycle ends on a time limit: no update, nothing left to learn from.
    after = pol.q.copy()
    pol.finish_cycle(0.0, np.array([[64.0, 30.0]]))
    assert np.array_equal(pol.q, after) and pol._last == []


def test_a_held_choice_learns_its_discounted_return(small_mapping):
    """Semi-Markov choice held for 3 steps, σ = 0.5, γ = 0.8. The UAV senses T1 (40 m ahead,
    moving with it) after each step: rewards 2, 2, 2, so the return is 2 + 0.8 * 2 + 0.64 * 2
    = 4.88. The table is changed after the choice to prefer ``hold`` (30 in every state): the
    choice stays during the hold, and NashQ(s') = 30, the game's equilibrium now being (hold,
    hold). So Q = 20 + 0.5 (4.88 + 0.8³ * 30 - 20) = 20.12."""
    pursue, hold = OPTIONS.index("pursue"), OPTIONS.index("hold")
    sc, snap0 = _snap(small_mapping, [(60.0, 30.0, 0.0)], (_track("T1", 100.0, 30.0, 2.0, 0.0),), 1)
    world = WorldMap.from_scenario(sc)
    pol = JointChoicePolicy(learning=True, sigma=0.5, gamma=0.8, commit_steps=3)
    pol.reset(sc, np.random.default_rng(0))
    pol.q[:, :, pursue, pursue] = 20.0
    pol.decide(snap0)
    assert pol.last_options == ["pursue"] and pol.decisions == 1
    pol.q[:, :, hold, :] = 30.0
    before = pol.q.copy()
    for k in (1, 2):
        assert pol.decide(_alongside(sc, world, k))[0] == pytest.approx(0.0)
        assert np.array_equal(pol.q, before) and pol.decisions == 1
    pol.decide(_alongside(sc, world, 3))
    changed = np.argwhere(pol.q != before)
    assert [tuple(c) for c in changed] == [(5, 0, pursue, pursue)]
    assert pol.q[5, 0, pursue, pursue] == pytest.approx(20.12, abs=1e-12)
    assert pol.decisions == 2 and pol.last_options == ["hold"]


@pytest.mark.parametrize("visits, want", [(0, "strategy"), (19, "strategy"), (20, "pursue")])
def test_a_choice_seen_too_rarely_falls_back_to_the_strategy(small_mapping, visits, want):
    """With ``min_visits`` 20, ``pursue`` (worth most in the table) is flown only where its
    entries in the UAV's state have been updated 20 times or more in all (own_state 5, spread
    over two partner choices)."""
    pursue = OPTIONS.index("pursue")
    sc, snap0 = _snap(small_mapping, [(60.0, 30.0, 0.0)], (_track("T1", 100.0, 30.0, 2.0, 0.0),), 1)
    pol = JointChoicePolicy(min_visits=20)
    pol.reset(sc, np.random.default_rng(0))
    pol.q[:, :, pursue, :] = 20.0
    pol.visits[5, 0, pursue, 0] = visits // 2
    pol.visits[5, 0, pursue, 3] = visits - visits // 2
    pol.visits[5, 1, pursue, 0] = 50  # another partner state: does not count
    pol.decide(snap0)
    assert pol.last_options == [want]


@pytest.mark.parametrize(
    ("values", "min_visits", "pursue_visits", "want"),
    [
        ({"strategy": 30.0, "pursue": 20.0}, 0, 0, "strategy"),  # the strategy's own worth
        ({"strategy": 30.0, "pursue": 20.0}, 20, 20, "strategy"),  # never masked, if unvisited
        ({"pursue": 0.5}, 0, 0, "pursue"),  # the tie-break is tiny: 0.5 beats it
        ({"pursue": 5.0}, 1, 0, "strategy"),  # min_visits 1: an unseen choice is not flown
        ({"pursue": 5.0}, 1, 1, "pursue"),
    ],
)
def test_which_choice_the_table_prefers(small_mapping, values, min_visits, pursue_visits, want):
    """Own state 5 (see the one-update test): the choice is the largest A·y of the stage game,
    the strategy's own value counted like any other, options seen fewer than ``min_visits``
    times masked (the strategy's never) and ties going to the strategy by 1e-6."""
    sc, snap0 = _snap(small_mapping, [(60.0, 30.0, 0.0)], (_track("T1", 100.0, 30.0, 2.0, 0.0),), 1)
    pol = JointChoicePolicy(min_visits=min_visits)
    pol.reset(sc, np.random.default_rng(0))
    for name, v in values.items():
        pol.q[:, :, OPTIONS.index(name), :] = v
    pol.visits[5, 0, OPTIONS.index("pursue"), 0] = pursue_visits
    pol.decide(snap0)
    assert pol.last_options == [want]


def test_no_track_flies_the_strategy_and_holds_nothing(small_mapping):
    """No target known: the strategy's action, no choice made or held."""
    sc, snap = _snap(small_mapping, [(60.0, 30.0, 0.0)], (), 1)
    pol = JointChoicePolicy()
    pol.reset(sc, np.random.default_rng(0))
    ref = StrategyPolicy()
    ref.reset(sc, np.random.default_rng(0))
    np.testing.assert_array_equal(pol.decide(snap), ref.decide(snap))
    assert pol.last_options == [] and pol._last == [] and pol.decisions == 0


def test_reset_forgets_the_last_run(small_mapping):
    sc, snap0 = _snap(small_mapping, [(60.0, 30.0, 0.0)], (_track("T1", 100.0, 30.0, 2.0, 0.0),), 1)
    pol = JointChoicePolicy()
    pol.reset(sc, np.random.default_rng(0))
    pol.decide(snap0)
    assert pol.last_options == ["strategy"] and len(pol._last) == 1
    pol.reset(sc, np.random.default_rng(0))
    assert pol.last_options == [] and pol._last == []


def test_visit_counts_follow_the_updates(small_mapping):
    sc = _sensing_start(small_mapping)
    pol = train(sc, "nashq-joint", cycles=2, steps=30, seed=0, sigma=0.6, gamma=0.9,
                epsilon0=0.5).policy  # fmt: skip
    # Every update counts once; an entry with a value has been updated.
    assert pol.visits.sum() > 0
    assert not (np.abs(pol.q) > 1e-12)[pol.visits == 0].any()
    # 2 UAVs, 30 steps, choices held for 1 step: 29 updates each per cycle (the last choice
    # of a cycle gets none), less those of steps with no target known.
    assert pol.visits.sum() <= 2 * 2 * 29


def test_no_update_when_not_learning(small_mapping):
    sc, snap0 = _snap(small_mapping, [(60.0, 30.0, 0.0)], (_track("T1", 100.0, 30.0, 2.0, 0.0),), 1)
    pol = JointChoicePolicy(learning=False)
    pol.reset(sc, np.random.default_rng(0))
    pol.q[:] = 3.0
    pol.decide(snap0)
    pol.decide(snap0)
    assert (pol.q == 3.0).all()


def test_aims_of_each_choice(small_mapping):
    tracks = (_track("T1", 90.0, 30.0, 2.0, 0.0), _track("T2", 160.0, 110.0, 0.0, -1.0))
    sc, snap = _snap(small_mapping, [(60.0, 30.0, math.pi / 2), (60.0, 100.0, 0.0)], tracks)
    pol = JointChoicePolicy()
    pol.reset(sc, np.random.default_rng(0))
    pol.decide(snap)  # the strategy's predictions of this step
    nearest = np.array([0, 0])
    aim = {k: _aim_of(pol, snap, OPTIONS.index(k), nearest) for k in OPTIONS[1:]}
    assert aim["hold"].tolist() == pytest.approx([60.0, 30.0 + jc.HOLD_AHEAD_M])
    assert aim["pursue"].tolist() == pytest.approx([90.0, 30.0])
    assert aim["switch"].tolist() == pytest.approx([160.0, 110.0])
    # Intercept and meet: along T1's straight line, about 2 m/s x 10 s and x 30 s ahead (the
    # predicted path's speed may differ a little from the fused one).
    for kind, lead in (("intercept", jc.INTERCEPT_LEAD_S), ("meet", jc.MEET_LEAD_S)):
        ahead = aim[kind] - np.array([90.0, 30.0])
        assert abs(ahead[1]) < 0.05 * lead * 2.0, kind
        assert ahead[0] == pytest.approx(2.0 * lead, rel=0.2), kind
    # With one target, switch is pursue.
    _, one = _snap(small_mapping, [(60.0, 30.0, 0.0), (60.0, 100.0, 0.0)], tracks[:1])
    assert _aim_of(pol, one, OPTIONS.index("switch"), nearest).tolist() == [90.0, 30.0]


def test_intercept_and_meet_follow_the_most_probable_branch(small_mapping):
    """T1 at (110, 60) heads east at 2 m/s into the box: the prediction goes round it, two
    branches of probability 0.5 each, the first (the tie's pick) above the box. Intercept and
    meet aim at the first branch 10 s and 30 s ahead: 2 m/s x lead along its direction, well
    off the straight line east that the fused velocity alone would give."""
    import dataclasses

    sc, snap = _snap(small_mapping, [(60.0, 30.0, 0.0), (60.0, 100.0, 0.0)],
                     (_track("T1", 110.0, 60.0, 2.0, 0.0),))  # fmt: skip
    pol = JointChoicePolicy()
    pol.reset(sc, np.random.default_rng(0))
    pol.decide(snap)
    pred = pol.strategy.last_predictions["T1"]
    assert [p.probability for p in pred.paths] == [0.5, 0.5]
    first = pred.paths[0].points_m
    unit = (first[1] - first[0]) / np.linalg.norm(first[1] - first[0])
    assert unit[1] > 0.3  # above the box
    nearest = np.array([0, 0])
    start = np.array([110.0, 60.0])
    for kind, lead in (("intercept", jc.INTERCEPT_LEAD_S), ("meet", jc.MEET_LEAD_S)):
        aim = _aim_of(pol, snap, OPTIONS.index(kind), nearest)
        np.testing.assert_allclose(aim, start + 2.0 * lead * unit, atol=0.05)
        assert aim[1] - 60.0 > 5.0, kind
    # Without a prediction (or one with no path): straight on at the fused velocity.
    for preds in ({}, {"T1": dataclasses.replace(pred, paths=())}):
        pol.strategy.last_predictions = preds
        for kind, lead in (("intercept", jc.INTERCEPT_LEAD_S), ("meet", jc.MEET_LEAD_S)):
            aim = _aim_of(pol, snap, OPTIONS.index(kind), nearest)
            assert aim.tolist() == pytest.approx([110.0 + 2.0 * lead, 60.0]), kind


def test_switch_takes_the_second_nearest_of_three(small_mapping):
    """UAV at (200, 30): T1 (210, 30) 10 m, T3 (250, 30) 50 m, T2 (20, 30) 180 m away."""
    tracks = (_track("T1", 210.0, 30.0, 0.0, 1.0), _track("T2", 20.0, 30.0, 0.0, 1.0),
              _track("T3", 250.0, 30.0, 0.0, 1.0))  # fmt: skip
    _, snap = _snap(small_mapping, [(200.0, 30.0, 0.0)], tracks, 1)
    pol = JointChoicePolicy()
    aim = _aim_of(pol, snap, OPTIONS.index("switch"), np.array([0]))
    assert aim.tolist() == [250.0, 30.0]


@pytest.mark.parametrize("commit", [1, 4])
def test_untrained_policy_flies_the_strategy(small_mapping, commit):
    """Every state unvisited (all zero): every tie goes to ``strategy``, so the run is the
    strategy policy's, step for step."""
    sc = scenario_from_mapping(small_mapping, "small")
    pol = JointChoicePolicy(commit_steps=commit)
    rec = Simulator(sc).run(pol, 3, steps=15)
    ref = Simulator(sc).run(StrategyPolicy(), 3, steps=15)
    np.testing.assert_array_equal(rec.heading_change_rad, ref.heading_change_rad)
    assert pol.decisions > 0 and pol.overrides == 0


def test_a_table_that_prefers_hold_flies_straight(small_mapping):
    """A table where ``hold`` is worth most in every game: once a target is known, no UAV turns
    (the strategy's first decision, with no track yet, may turn)."""
    hold = OPTIONS.index("hold")
    sc = scenario_from_mapping(small_mapping, "small")
    pol = JointChoicePolicy()
    pol.ensure_tables()
    pol.q[:, :, hold, :] = 5.0
    rec = Simulator(sc).run(pol, 3, steps=12)
    assert pol.decisions > 0 and pol.overrides == pol.decisions
    known = rec.heading_change_rad[1:]
    assert np.abs(known).max() < 1e-9
    # What it reports: every UAV holds, with no target (yellow).
    assert {(p.state, p.case, p.target_id) for p in pol.last_info.plans} == {
        ("yellow", "hold", None)}  # fmt: skip


def _sensing_start(small_mapping):
    """The small scenario with UAV 1 starting 18 m from T1: the team senses from the start."""
    small_mapping["uavs"][0]["position_m"] = [50, 45]
    return scenario_from_mapping(small_mapping, "small")


def test_training_is_deterministic_and_learns(small_mapping):
    sc = _sensing_start(small_mapping)
    kw = dict(cycles=2, steps=30, sigma=0.6, gamma=0.9, epsilon0=0.5)
    a = train(sc, "nashq-joint", seed=1, **kw)
    b = train(sc, "nashq-joint", seed=1, **kw)
    c = train(sc, "nashq-joint", seed=2, **kw)
    ja = json.dumps(a.policy.to_json({}), sort_keys=True)
    assert ja == json.dumps(b.policy.to_json({}), sort_keys=True)
    assert np.count_nonzero(a.policy.q) > 0
    assert json.dumps(c.policy.to_json({}), sort_keys=True) != ja
    assert not a.policy.learning and a.policy.epsilon == 0.0


def test_policy_file_round_trip_and_refusals(small_mapping):
    sc = _sensing_start(small_mapping)
    trained = train(sc, "nashq-joint", cycles=1, steps=30, seed=0, sigma=0.6, gamma=0.9,
                    epsilon0=0.5).policy  # fmt: skip
    data = json.loads(json.dumps(trained.to_json({"cycles": 1})))
    assert data["q_value"]
    # What the file says it is, and counts written as integers.
    assert (data["kind"], data["scenario"]) == ("nashq-joint", "any")
    assert data["visit_count"] and all(type(c) is int for c in data["visit_count"])
    loaded = JointChoicePolicy.from_json(data, "p.json")
    np.testing.assert_allclose(loaded.q, np.round(trained.q, 6))
    assert loaded.commit_steps == trained.commit_steps == 1
    np.testing.assert_array_equal(loaded.visits, trained.visits)
    assert loaded.visits.dtype == np.int64  # counts, compared with min_visits
    assert loaded.min_visits == 0
    held = JointChoicePolicy.from_json(dict(data, commit_steps=5), "p.json")
    assert held.commit_steps == 5
    bad = {
        "not a uavtrack joint-choice policy": dict(data, format="x"),
        "version 7 is not supported": dict(data, version=7),
        "options or state space are not this version's; retrain it with `uavtrack train --kind"
        " nashq-joint`": dict(data, options=["strategy"]),
        "table shape": dict(data, shape=[1, 2]),
        "damaged policy file": dict(data, q_index="x"),
        "not a number": dict(data, q_value=[None] * len(data["q_value"])),
        "commit_steps 0 is not": dict(data, commit_steps=0),
        "commit_steps True is not": dict(data, commit_steps=True),
        "min_visits -1 is not": dict(data, min_visits=-1),
        "min_visits True is not": dict(data, min_visits=True),
        "min_visits 2.0 is not": dict(data, min_visits=2.0),
        "commit_steps 5.0 is not": dict(data, commit_steps=5.0),
        "options or state space are not this version's.": dict(
            data, state_space=dict(data["state_space"], meet_lead_s=99.0)),
        # Each kind of damage the loader meets: an index past the table (IndexError), a shape
        # that is not a list (TypeError), a count that is not a number (ValueError).
        "damaged policy file .index": dict(data, q_index=[10**9] * len(data["q_index"])),
        "damaged policy file .'NoneType'": dict(data, shape=None),
        "damaged policy file .invalid literal": dict(data, visit_count=["x"] * len(data["visit_count"])),
        "a negative visit count": dict(data, visit_count=[-1] * len(data["visit_count"])),
        "damaged policy file .'visit_index'": {k: v for k, v in data.items() if k != "visit_index"},
    }
    for message, content in bad.items():
        with pytest.raises(PolicyFileError, match=message):
            JointChoicePolicy.from_json(content, "p.json")
    with pytest.raises(PolicyFileError, match="not a uavtrack"):
        JointChoicePolicy.from_json([1, 2], "p.json")


def test_train_cli_then_sweep_with_the_learned_file_and_its_control(
    tmp_path, small_mapping, write_config, capsys
):
    """`uavtrack train --kind nashq-joint` writes a file for any map; the sweep flies it and
    its random control on a scenario it was not trained on; bad flags are refused in one line."""
    from uavtrack.cli import main

    small_mapping["uavs"][0]["position_m"] = [50, 45]
    cfg = write_config(small_mapping)
    out = tmp_path / "joint.json"
    argv = ["train", str(cfg), "--kind", "nashq-joint", "--out", str(out), "--cycles", "2",
            "--steps", "20", "--commit-steps", "3", "--min-visits", "0"]  # fmt: skip
    assert main(argv) == 0
    assert "training nashq-joint: cycle 2/2" in capsys.readouterr().err
    data = json.loads(out.read_text())
    assert data["format"] == jc.POLICY_FORMAT and data["commit_steps"] == 3
    assert data["training"]["commit_steps"] == 3 and data["training"]["min_visits"] == 0
    assert "trust_deg" not in data["training"] and data["min_visits"] == 0
    # This game's own defaults, not the paper's σ 0.6 and ε 1/8 of the config.
    assert (data["training"]["sigma"], data["training"]["initial_exploration"]) == (0.1, 0.5)
    other = dict(small_mapping, name="other")
    other["uavs"] = [dict(u, speed_mps=1.2) for u in small_mapping["uavs"]]
    other["time"] = dict(small_mapping["time"], steps=10)
    cfg2 = write_config(other)
    sweep_out = tmp_path / "sweep"
    assert main(["sweep", str(cfg2), "--policies", "strategy,nashq-joint,nashq-joint-random",
                 "--baseline", "strategy", "--seeds", "0", "--jobs", "1",
                 "--policy-file", str(out), "--out", str(sweep_out)]) == 0  # fmt: skip
    records = [json.loads(line) for line in (sweep_out / "records.jsonl").read_text().splitlines()]
    assert sorted(r["policy"] for r in records) == ["nashq-joint", "nashq-joint-random", "strategy"]
    capsys.readouterr()
    for flags, message in (
        (["--commit-steps", "0"], "--commit-steps must be >= 1"),
        (["--state", "map"], "its states are for any map"),
        (["--fly-trust-deg", "15"], "nashq-joint chooses among points"),
        (["--trust-deg", "30"], "nashq-joint chooses among points"),
    ):
        bad = ["train", str(cfg), "--kind", "nashq-joint", "--out", str(tmp_path / "x.json")]
        assert main(bad + flags) == 2
        assert message in capsys.readouterr().err
    assert main(["train", str(cfg), "--out", str(tmp_path / "x.json"), "--min-visits", "3"]) == 2
    assert "--commit-steps and --min-visits are for --kind nashq-joint" in capsys.readouterr().err
    # A file of the other kind is refused for nashq-joint, and the other way round.
    nashq_file = tmp_path / "n.json"
    assert main(["train", str(cfg), "--out", str(nashq_file), "--cycles", "1", "--steps", "5"]) == 0
    capsys.readouterr()
    ev = ["evaluate", str(cfg), "--seeds", "0", "--quiet", "--policy"]
    assert main([*ev, "nashq-joint", "--policy-file", str(nashq_file)]) == 2
    assert "not a uavtrack joint-choice policy file" in capsys.readouterr().err
    assert main([*ev, "nashq", "--policy-file", str(out)]) == 2
    assert "not a uavtrack policy file" in capsys.readouterr().err


def test_the_factory_builds_the_joint_policy_and_its_control(small_mapping):
    from planner.sim.factory import PolicyOptions, learned_kind, make_policy

    sc = scenario_from_mapping(small_mapping, "small")
    learned = JointChoicePolicy(commit_steps=4, min_visits=7)
    learned.ensure_tables()
    learned.q[:] = -3.0
    learned.visits[:] = 9
    assert learned_kind("nashq-joint") == learned_kind("nashq-joint-random") == "nashq-joint"
    with pytest.raises(PolicyFileError, match="needs its joint-choice table"):
        make_policy("nashq-joint", sc)
    p = make_policy("nashq-joint", sc, PolicyOptions(use_relay=False), learned=learned)
    assert p.name == "nashq-joint" and (p.q == -3.0).all() and p.commit_steps == 4
    assert p.min_visits == 7 and (p.visits == 9).all() and p.strategy.use_relay is False
    c = make_policy("nashq-joint-random", sc, learned=learned)
    np.testing.assert_array_equal(c.q, np.random.default_rng(0).random(learned.q.shape))
    assert c.name == "nashq-joint-random" and (c.visits == 9).all() and c.min_visits == 7
    assert (learned.q == -3.0).all()
    with pytest.raises(ValueError, match="takes no trust_deg"):
        make_policy("nashq-joint", sc, PolicyOptions(trust_deg=15.0), learned=learned)
    # Each kind of policy refuses the other's table.
    with pytest.raises(PolicyFileError, match="'nashq' needs its Q table"):
        make_policy("nashq", sc, learned=learned)
    with pytest.raises(PolicyFileError, match="needs its joint-choice table"):
        make_policy("nashq-joint", sc, learned=QPolicy(kind="nashq"))


def test_the_shipped_joint_policy_flies_a_generated_scenario_it_never_saw(tmp_path):
    """configs/policies/general_nashq-joint.json, found by itself for a scenario without a file
    of its own, flies a freshly drawn scenario (a development seed no training used) with the
    shipped table, its choices held 5 steps and the fallback of 20 visits; no run breaks d_min."""
    from planner.learn.nashq import scenario_hash
    from planner.sim.metrics import run_metrics
    from uavtrack.cli import main
    from uavtrack.config_io import load_scenario
    from uavtrack.policy_io import general_policy_path, open_policy

    assert main(["scenarios", "generate", "--family", "open", "--seed", "12", "--count", "1",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    (path,) = tmp_path.glob("*.yaml")
    scenario = load_scenario(path)
    shipped = json.loads(general_policy_path("nashq-joint").read_text())
    trained_on = {s["hash"] for s in shipped["training"]["scenarios"]}
    assert scenario_hash(scenario) not in trained_on and len(trained_on) == 10
    policy = open_policy("nashq-joint", scenario)
    assert (policy.commit_steps, policy.min_visits) == (5, 20)
    assert np.count_nonzero(policy.q) == len(shipped["q_index"]) > 100
    assert policy.visits.sum() == sum(shipped["visit_count"]) > 10_000
    record = Simulator(scenario).run(policy, 5, steps=40)
    # One choice per UAV every 5 steps once a target is known.
    assert 0 < policy.decisions <= 8 * len(scenario.uavs)
    assert run_metrics(record).min_uav_separation_m >= scenario.algorithm.d_min_m


def test_a_team_that_changes_closes_its_held_choices_unlearnt(small_mapping):
    """A companion's team can change between steps with its size kept: UAV 2 falls silent and
    UAV 3 is heard in the same step. The choices held were made by (1, 2): the step across the
    change updates no Q entry and the choice is a fresh policy's. The next step, with the same
    team, learns again. (Before, only the count was compared, and UAV 2's choice was learnt
    as UAV 3's.)"""
    from dataclasses import replace

    pursue = OPTIONS.index("pursue")
    sc = scenario_from_mapping(small_mapping, "small")
    other = replace(sc, uavs=(sc.uavs[0], replace(sc.uavs[1], uav_id=3)))
    world = WorldMap.from_scenario(sc)

    def snap(team, k):
        return build_snapshot(team, world, k, float(k),
                              [(60.0 + 2 * k, 30.0, 0.0), (60.0 + 2 * k, 90.0, 0.0)],
                              (_track("T1", 100.0 + 2 * k, 30.0, 2.0, 0.0, float(k)),))  # fmt: skip

    def policy():
        pol = JointChoicePolicy(learning=True, sigma=0.5, gamma=0.8)
        pol.reset(sc, np.random.default_rng(0))
        pol.q[:, :, pursue, pursue] = 20.0
        return pol

    pol = policy()
    before = pol.q.copy()
    pol.decide(snap(sc, 0))
    assert len(pol._last) == 2
    action = pol.decide(snap(other, 1))
    assert np.array_equal(pol.q, before)  # nothing learnt across the change
    fresh = policy()
    assert action.tolist() == fresh.decide(snap(other, 1)).tolist()
    pol.decide(snap(other, 2))
    assert not np.array_equal(pol.q, before) and pol.visits.sum() == 2
