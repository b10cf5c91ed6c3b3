"""QPolicy decisions by hand: the state of eq. (25) at its edges, the partner of the factored
stage games (eq. 23-24) with two UAVs or one, the per-UAV obstacle/UAV distance of eq. (29),
the safety filter and trust region, ε-greedy exploration, and the sensing and flight bookkeeping
of eq. (30) that shares the cycle reward."""

import dataclasses
import json
import math

import numpy as np
import pytest

import planner.learn.nashq as nashq
import planner.tactics.strategy_policy as strategy_policy
from planner.config import scenario_from_mapping
from planner.learn.nashq import QPolicy, StateSpace
from planner.sim.simulator import build_snapshot
from planner.sim.snapshot import TrackView
from planner.tactics.actions import ACTIONS_RAD, SAFETY_MARGIN_M
from planner.world.geometry import WorldMap


def _scene(small_mapping, n_uavs, turn_limit_deg=90, targets=1):
    """The small scenario (box x 140-160, y 50-70; d_min 5 m; sensing radius 40 m) with
    ``n_uavs`` copies of its first UAV, and a function building a step's snapshot from poses
    and track positions."""
    mapping = json.loads(json.dumps(small_mapping))
    u = mapping["uavs"][0]
    mapping["uavs"] = [
        dict(u, id=k + 1, position_m=[20 + 30 * k, 20], turn_limit_deg=turn_limit_deg)
        for k in range(n_uavs)
    ]
    t = mapping["targets"][0]
    mapping["targets"] = [dict(t, id=f"T{k + 1}") for k in range(targets)]
    sc = scenario_from_mapping(mapping, "scene")
    world = WorldMap.from_scenario(sc)

    def snap(step, poses, tracks_m=()):
        tracks = tuple(
            TrackView.from_history(
                f"T{k + 1}", np.array([step - 1.0, float(step)]), np.array([p, p]), np.zeros((2, 2))
            )
            for k, p in enumerate(tracks_m)
        )
        return build_snapshot(sc, world, step, float(step), poses, tracks)

    return sc, snap


def _policy(sc, **kw):
    q = QPolicy(**kw)
    q.reset(sc, np.random.default_rng(0))
    return q


# ---------------------------------------------------------------- state encoding (eq. 25)


def test_own_state_bearing_counts_from_just_beyond_1e_9_m():
    """P̃ 0.5 m to the left is in bearing sector 2 ((0 * 8 + 2) * 2 = 4); at exactly 1e-9 m it
    counts as dead ahead (sector 0, state 0), whatever the direction."""
    space = StateSpace(sections=5, d_bar_m=100.0)
    here = np.zeros(2)
    assert space.own(here, 0.0, np.array([0.0, 0.5]), False) == 4
    assert float(np.hypot(0.0, 1e-9)) == 1e-9
    assert space.own(here, 0.0, np.array([0.0, 1e-9]), False) == 0
    assert space.own(here, 0.0, np.array([0.0, 2e-9]), False) == 4


# ---------------------------------------------------------------- partner and distances


def test_two_uavs_are_each_others_partners(small_mapping):
    """UAV 0 at (60, 30) and UAV 1 at (60, 60), both heading east: 30 m apart (band 1); UAV 1
    is at +90° from UAV 0 (quadrant 1: p = 1 * 4 + 1 = 5), UAV 0 at -90° from UAV 1
    (quadrant 3: p = 4 + 3 = 7)."""
    sc, snap = _scene(small_mapping, 2)
    q = _policy(sc, kind="nashq")
    q.decide(snap(0, [(60.0, 30.0, 0.0), (60.0, 60.0, 0.0)]))
    assert [s.partner for s in q._last] == [1, 0]
    assert [s.partner_state for s in q._last] == [5, 7]
    assert [s.d_s for s in q._last] == [30.0, 30.0]


def test_a_lone_uav_has_partner_state_0_whatever_its_heading(small_mapping):
    """No other UAV: partner 0 (itself) and partner state 0, also heading north (measuring the
    bearing to itself would give quadrant 3)."""
    sc, snap = _scene(small_mapping, 1)
    q = _policy(sc, kind="nashq")
    q.decide(snap(0, [(60.0, 30.0, math.pi / 2)]))
    assert q._last[0].partner == 0 and q._last[0].partner_state == 0
    assert q._last[0].d_s == 0.0


def test_d_uo_is_each_uavs_own_nearest_uav_or_obstacle(small_mapping):
    """Eq. (29)'s d_uo per UAV: UAVs 0 and 1 are 10 m apart (d_uo 10); UAV 2 at (100, 110) is
    114 m from UAV 1 and sqrt(40² + 40²) = 56.6 m from the box corner (140, 70): d_uo 56.6,
    not the 10 m of the closest pair."""
    sc, snap = _scene(small_mapping, 3)
    q = _policy(sc, kind="iql")
    q.decide(snap(0, [(20.0, 20.0, 0.0), (30.0, 20.0, 0.0), (100.0, 110.0, 0.0)]))
    assert [s.d_uo for s in q._last] == pytest.approx([10.0, 10.0, math.hypot(40, 40)], abs=1e-9)
    assert q._last[2].d_s == pytest.approx(math.hypot(80, 90) + math.hypot(70, 90), abs=1e-9)


def test_near_flag_is_off_at_exactly_10_m_above_d_min(small_mapping):
    """near = d_uo - d_min < 10 (strict): a UAV at (125, 60) is exactly 15 m from the box
    (d_min 5): not near; at (125.5, 60) (14.5 m) near."""
    sc, snap = _scene(small_mapping, 3)
    q = _policy(sc, kind="iql")
    for x, near in ((125.0, 0), (125.5, 1)):
        q.decide(snap(0, [(x, 60.0, 0.0), (20.0, 20.0, 0.0), (20.0, 100.0, 0.0)]))
        assert q._last[0].d_uo == 140.0 - x
        assert q._last[0].state % 2 == near


# ---------------------------------------------------------------- greedy choice and ties


def test_strategy_action_wins_only_ties_within_1e_6(small_mapping):
    """The strategy flies straight (0°) at (60, 30) toward P̃ (70, 30). A learned +15° worth
    2e-6 more beats it (an override); worth 5e-7 more it does not (the 1e-6 tie bonus)."""
    sc, snap = _scene(small_mapping, 1)
    for gain, want_deg in ((2e-6, 15.0), (5e-7, 0.0)):
        q = _policy(sc, kind="iql")
        q.q[:, 1] = gain  # action 1 is +15°
        out = q.decide(snap(0, [(60.0, 30.0, 0.0)]))
        assert np.degrees(out).tolist() == pytest.approx([want_deg])
        assert q.overrides == int(want_deg != 0.0)


def _fixed_margins(monkeypatch, margins):
    """Make every action's predicted safety margin, as the learned policy reads it from the
    strategy's steering (action_margins_m), the given 13 values; the strategy's own action is
    still chosen on the true margins."""
    values = np.asarray(margins, dtype=float)
    real = strategy_policy.steer_toward

    def steer(*args, **kwargs):
        out = real(*args, **kwargs)
        return dataclasses.replace(out, margins_m=np.tile(values, (len(out.action_rad), 1)))

    monkeypatch.setattr(strategy_policy, "steer_toward", steer)


def _iql_preferring(sc, k_best, **kw):
    """An iql policy whose table ranks action k_best first, then the others by index."""
    q = _policy(sc, kind="iql", **kw)
    q.q[:] = -np.arange(13, dtype=float)[None, :]
    q.q[:, k_best] = 100.0
    return q


def test_a_margin_of_exactly_the_safety_margin_is_safe(small_mapping, monkeypatch):
    """safe = margin >= 1 m: the preferred +30° (action 3) with margin exactly 1 m is flown."""
    margins = np.full(13, 5.0)
    margins[3] = SAFETY_MARGIN_M
    _fixed_margins(monkeypatch, margins)
    sc, snap = _scene(small_mapping, 1)
    q = _iql_preferring(sc, 3)
    assert np.degrees(q.decide(snap(0, [(60.0, 30.0, 0.0)]))).tolist() == pytest.approx([30.0])


def test_trust_region_is_dropped_when_none_of_it_is_safe(small_mapping, monkeypatch):
    """trust_deg 0: only the strategy's own 0° is trusted, but it is unsafe (margin 0.5 m), so
    the learned choice among all safe actions (+30°, action 3) is flown, not the action of
    largest margin (+45°, 9 m)."""
    margins = np.full(13, 5.0)
    margins[0], margins[5] = 0.5, 9.0
    _fixed_margins(monkeypatch, margins)
    sc, snap = _scene(small_mapping, 1)
    q = _iql_preferring(sc, 3, trust_deg=0.0)
    assert np.degrees(q.decide(snap(0, [(60.0, 30.0, 0.0)]))).tolist() == pytest.approx([30.0])


def test_no_safe_action_flies_the_largest_margin(small_mapping, monkeypatch):
    """Every margin below 1 m: the action of largest margin (-60°, action 8, 0.9 m) is flown,
    whatever the table prefers (+30°)."""
    margins = np.linspace(0.1, 0.5, 13)
    margins[8] = 0.9
    _fixed_margins(monkeypatch, margins)
    sc, snap = _scene(small_mapping, 1)
    q = _iql_preferring(sc, 3)
    assert np.degrees(q.decide(snap(0, [(60.0, 30.0, 0.0)]))).tolist() == pytest.approx([-60.0])
    assert q.overrides == 1


# ---------------------------------------------------------------- ε-greedy exploration


def test_exploration_draws_only_safe_actions_while_there_are_any(small_mapping, monkeypatch):
    """ε = 1: with only ±15° safe (margin 3 m; the rest 0.5 m) every draw is ±15°."""
    margins = np.full(13, 0.5)
    margins[1] = margins[2] = 3.0
    _fixed_margins(monkeypatch, margins)
    sc, snap = _scene(small_mapping, 1)
    q = _policy(sc, kind="iql", learning=True, epsilon=1.0)
    seen = {round(math.degrees(q.decide(snap(k, [(60.0, 30.0, 0.0)]))[0])) for k in range(30)}
    assert seen == {15, -15}


def test_exploration_without_a_safe_action_draws_within_the_turn_limit(small_mapping, monkeypatch):
    """ε = 1, every margin 0.5 m, turn limit 45°: the draws are among the 7 actions within
    ±45° (the others have margin -inf), and vary."""
    _fixed_margins(monkeypatch, np.full(13, 0.5))
    sc, snap = _scene(small_mapping, 1, turn_limit_deg=45)
    q = _policy(sc, kind="iql", learning=True, epsilon=1.0)
    seen = {round(math.degrees(q.decide(snap(k, [(60.0, 30.0, 0.0)]))[0])) for k in range(30)}
    assert seen <= {0, 15, -15, 30, -30, 45, -45} and len(seen) >= 4


class _ZeroDraw:
    """An rng whose uniform draw is exactly 0.0 and which must not be asked to choose."""

    def random(self):
        return 0.0

    def choice(self, pool):
        raise AssertionError("explored with epsilon = 0")


def test_epsilon_0_never_explores_even_on_a_draw_of_exactly_0(small_mapping):
    """Explore when u < ε, u uniform on [0, 1): probability ε exactly, none at ε = 0."""
    sc, snap = _scene(small_mapping, 1)
    q = _policy(sc, kind="iql", learning=True, epsilon=0.0)
    q._rng = _ZeroDraw()
    assert q.decide(snap(0, [(60.0, 30.0, 0.0)])).tolist() == [0.0]


# ---------------------------------------------------------------- eq. (30) bookkeeping


# UAV 0 at (60, 30) sees T1 (70, 30) at 10 m; UAV 1 at (130, 60) sees T3 (130, 90) at 30 m, and
# T2 (165, 60) 35 m away is hidden behind the box (x 140-160, y 50-70). Radius 40 m: D = e^(-d/40).
_TRACKS = [(70.0, 30.0), (165.0, 60.0), (130.0, 90.0)]
_POSES0 = [(60.0, 30.0, 0.0), (130.0, 60.0, 0.0)]
# Moved by (3, 4) and (6, 8): 5 m and 10 m; UAV 1 at (136, 68) still has T2 behind the box.
_POSES1 = [(63.0, 34.0, 0.0), (136.0, 68.0, 0.0)]
_SENS0 = [math.exp(-10 / 40), math.exp(-30 / 40)]
_SENS1 = [math.exp(-math.hypot(7, 4) / 40), math.exp(-math.hypot(6, 22) / 40)]


def _last_entries(q):
    return [(s.state, s.partner_state, s.action, s.partner_action) for s in q._last]


def test_sensing_and_flight_are_recorded_per_uav_and_step(small_mapping):
    sc, snap = _scene(small_mapping, 2, targets=3)
    q = _policy(sc, kind="nashq")
    q.decide(snap(0, _POSES0, _TRACKS))
    assert len(q._sensing) == 1 and q._flight == []
    np.testing.assert_allclose(q._sensing[0], _SENS0, rtol=1e-12)
    q.decide(snap(1, _POSES1, _TRACKS))
    np.testing.assert_allclose(q._sensing[1], _SENS1, rtol=1e-12)
    assert len(q._flight) == 1
    np.testing.assert_allclose(q._flight[0], [5.0, 10.0], rtol=1e-12)
    q.decide(snap(2, _POSES1))  # no tracks: nothing sensed is recorded, the 0 m flown is
    assert len(q._sensing) == 2
    np.testing.assert_allclose(q._flight[1], [0.0, 0.0], atol=0)


def test_cycle_shares_from_sensing_alone_when_nothing_was_flown(small_mapping, monkeypatch):
    """One step: no flight recorded, so ς_i = Σ_k D_i(k) (a flight of 1 m each) and the
    +100 of Φ = 200 is shared e^(-1/4) : e^(-3/4); σ = 0.5 from Q = 0. The last step's own
    reward (test_nashq.py) is held at 0 to show the band term alone."""
    monkeypatch.setattr(nashq, "step_reward", lambda *a: 0.0)
    sc, snap = _scene(small_mapping, 2, targets=3)
    q = _policy(sc, kind="nashq", learning=True, sigma=0.5)
    q.decide(snap(0, _POSES0, _TRACKS))
    entries = _last_entries(q)
    q.finish_cycle(200.0, np.array([p[:2] for p in _POSES0]))
    share = 100 * np.array(_SENS0) / sum(_SENS0)
    assert [q.q[e] for e in entries] == pytest.approx(0.5 * share, abs=1e-12)


def test_cycle_shares_divide_sensing_by_distance_flown(small_mapping, monkeypatch):
    """Two steps: ς = (Σ D) / (Σ dis) = ((D00 + D01) / 5, (D10 + D11) / 10) (eq. 30); the last
    step's entries move halfway from their value to their share of -100 (Φ = 0, out of band).
    The last step's own reward is held at 0."""
    monkeypatch.setattr(nashq, "step_reward", lambda *a: 0.0)
    sc, snap = _scene(small_mapping, 2, targets=3)
    q = _policy(sc, kind="nashq", learning=True, sigma=0.5)
    q.decide(snap(0, _POSES0, _TRACKS))
    q.decide(snap(1, _POSES1, _TRACKS))
    entries = _last_entries(q)
    assert len(set(entries)) == 2
    before = [q.q[e] for e in entries]
    contrib = np.array([(_SENS0[0] + _SENS1[0]) / 5.0, (_SENS0[1] + _SENS1[1]) / 10.0])
    # Out of the band the -100 falls by the complement: with two UAVs, each takes the other's
    # share of the contribution.
    share = -100 * contrib[::-1] / contrib.sum()
    q.finish_cycle(0.0, np.array([p[:2] for p in _POSES1]))
    want = [b + 0.5 * (s - b) for b, s in zip(before, share, strict=True)]
    assert [q.q[e] for e in entries] == pytest.approx(want, abs=1e-12)


# ---------------------------------------------------------------- set-up


@pytest.mark.parametrize(
    "switches", [(False, True, True), (True, False, True), (True, True, False), (False,) * 3]
)
def test_reset_hands_the_ablation_switches_to_the_strategy(small_mapping, switches):
    sc, _ = _scene(small_mapping, 1)
    mda, intent, relay = switches
    q = _policy(sc, kind="nashq", use_mda=mda, use_intent=intent, use_relay=relay)
    s = q._strategy
    assert (s.use_mda, s.use_intent, s.use_relay) == switches


def test_decide_and_to_json_need_the_state_space(small_mapping):
    """Both assert that the table and the state space are there (a table alone is not enough)."""
    sc, snap = _scene(small_mapping, 1)
    q = _policy(sc, kind="iql")
    q.space = None
    with pytest.raises(AssertionError):
        q.decide(snap(0, [(60.0, 30.0, 0.0)]))
    with pytest.raises(AssertionError):
        q.to_json(sc, {})


# ---------------------------------------------------------------- 1e-9 rad slack of the limits

# Degrees whose radians fall exactly 1e-9 rad short of the 15° and 45° actions (the premise is
# checked in the tests), and 3e-9 rad short.
_JUST_SHORT_15_DEG, _FAR_SHORT_15_DEG = 14.999999942704218, 14.999999828112658
_JUST_SHORT_45_DEG, _FAR_SHORT_45_DEG = 44.99999994270422, 44.99999982811266


def test_turn_limit_allows_an_action_up_to_1e_9_rad_beyond_it(small_mapping):
    """|action| <= limit + 1e-9 (inclusive): a table preferring +90° gets +45° with a limit
    1e-9 rad short of 45°, and +30° with a limit 3e-9 rad short."""
    assert math.radians(_JUST_SHORT_45_DEG) + 1e-9 == ACTIONS_RAD[5]
    assert math.radians(_FAR_SHORT_45_DEG) + 1e-9 < ACTIONS_RAD[5]
    for limit_deg, want_deg in ((_JUST_SHORT_45_DEG, 45.0), (_FAR_SHORT_45_DEG, 30.0)):
        sc, snap = _scene(small_mapping, 1, turn_limit_deg=limit_deg)
        q = _policy(sc, kind="iql")
        q.q[:] = 100.0 * ACTIONS_RAD[None, :]
        out = q.decide(snap(0, [(60.0, 30.0, 0.0)]))
        assert np.degrees(out).tolist() == pytest.approx([want_deg])


def test_trust_region_includes_an_action_up_to_1e_9_rad_beyond_it(small_mapping):
    """off <= trust + 1e-9 (inclusive), the strategy flying 0°: a table preferring +15° gets
    it with trust 1e-9 rad short of 15°, and the strategy's 0° with trust 3e-9 rad short."""
    assert math.radians(_JUST_SHORT_15_DEG) + 1e-9 == ACTIONS_RAD[1]
    assert math.radians(_FAR_SHORT_15_DEG) + 1e-9 < ACTIONS_RAD[1]
    sc, snap = _scene(small_mapping, 1)
    for trust_deg, want_deg in ((_JUST_SHORT_15_DEG, 15.0), (_FAR_SHORT_15_DEG, 0.0)):
        q = _iql_preferring(sc, 1, trust_deg=trust_deg)
        out = q.decide(snap(0, [(60.0, 30.0, 0.0)]))
        assert np.degrees(out).tolist() == pytest.approx([want_deg])


def test_the_record_it_reports_is_its_strategys(small_mapping):
    """The companion reads ``last_info``: a Q policy's is its strategy's (it turns toward the
    strategy's aim), None before the first decision."""
    from planner.sim.simulator import Simulator

    sc = scenario_from_mapping(small_mapping, "small")
    pol = QPolicy(kind="nashq")
    assert pol.last_info is None
    Simulator(sc).run(pol, 0, steps=3)
    assert pol.last_info is pol._strategy.last_info and pol.last_info.step == 2
