"""Acquisition (planner/tactics/acquisition.py): a pursuer for each target nobody senses, and how
the strategy policy flies it."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.factory import PolicyOptions, make_policy
from planner.tactics.acquisition import acquisition_pairs
from planner.tactics.strategy_policy import ACQUIRE, GREEN, RED, StrategyPolicy
from planner.world.geometry import WorldMap


def _pairs(sensing, uavs, tracks):
    return acquisition_pairs(
        np.array(sensing, dtype=bool), np.array(uavs, float), np.array(tracks, float)
    )


def test_nearest_pair_first_over_all_targets_not_in_target_order():
    # Two lost targets, two free UAVs. U0 is 12 m from T0 and 10 m from T1; U1 is 32.3 m from
    # T0 and 40 m from T1. In target order T0 would take U0 (12 m) and leave T1 to U1 (40 m);
    # nearest pair first gives U0 -> T1 (10 m), then U1 -> T0 (32.3 m).
    uavs = [(0.0, 0.0), (-30.0, 0.0)]
    tracks = [(0.0, 12.0), (10.0, 0.0)]
    assert np.hypot(*np.subtract(uavs[1], tracks[0])) == pytest.approx(32.31, abs=0.01)
    assert _pairs([[False, False], [False, False]], uavs, tracks) == [(0, 1), (1, 0)]


def test_a_sensed_target_gets_no_pursuer_and_a_sensing_uav_is_never_taken():
    # U0 senses T0; T1 is lost. U0 is the nearest to T1 (5 m) but it is busy: U2 (20 m) goes,
    # not U1 (40 m).
    uavs = [(0.0, 0.0), (-35.0, 0.0), (20.0, 5.0)]
    tracks = [(1.0, 1.0), (5.0, 0.0)]
    sensing = [[True, False], [False, False], [False, False]]
    assert _pairs(sensing, uavs, tracks) == [(2, 1)]
    # A UAV sensing one target while the other is lost is still busy.
    sensing = [[False, True], [False, False], [False, False]]
    assert _pairs(sensing, uavs, tracks) == [(2, 0)]


def test_at_most_one_pursuer_per_target_and_one_target_per_uav():
    # Three free UAVs, one lost target: only the nearest goes.
    uavs = [(0.0, 0.0), (3.0, 0.0), (100.0, 0.0)]
    assert _pairs([[False]] * 3, uavs, [(4.0, 0.0)]) == [(1, 0)]
    # One free UAV, three lost targets: it takes the nearest.
    tracks = [(50.0, 0.0), (0.0, 7.0), (-9.0, 0.0)]
    assert _pairs([[False] * 3], [(0.0, 0.0)], tracks) == [(0, 1)]


def test_equal_distances_go_to_the_lower_indices():
    uavs = [(-5.0, 0.0), (5.0, 0.0)]
    assert _pairs([[False], [False]], uavs, [(0.0, 0.0)]) == [(0, 0)]
    assert _pairs([[False, False]], [(0.0, 0.0)], [(0.0, 3.0), (3.0, 0.0)]) == [(0, 0)]


def test_ties_go_to_the_lower_indices_in_a_large_case():
    # Seven free UAVs at one point, three lost targets 10, 20 and 30 m away: every UAV is as near
    # to each target as the others. 21 distances with ties: more than the 16 below which numpy's
    # default sort happens to keep ties in order, so only a stable sort passes. The nearest
    # target takes U0, the next U1, the farthest U2.
    uavs = [(0.0, 0.0)] * 7
    tracks = [(0.0, 30.0), (10.0, 0.0), (0.0, -20.0)]
    sensing = np.zeros((7, 3), bool)
    assert _pairs(sensing, uavs, tracks) == [(0, 1), (1, 2), (2, 0)]
    # Seven UAVs exactly 25 m round one target (3-4-5 triangles): the lowest index goes.
    ring = [(15.0, 20.0), (-25.0, 0.0), (0.0, 25.0), (20.0, -15.0), (-15.0, -20.0),
            (0.0, -25.0), (25.0, 0.0)]  # fmt: skip
    far = [(300.0, 0.0)] * 3
    assert _pairs(np.zeros((7, 4), bool), ring, [(0.0, 0.0)] + far)[0] == (0, 0)


@pytest.mark.parametrize(
    ("sensing", "uavs", "tracks"),
    [
        (np.zeros((0, 2), bool), np.zeros((0, 2)), [(0.0, 0.0), (1.0, 1.0)]),  # no UAVs
        (np.zeros((2, 0), bool), [(0.0, 0.0), (1.0, 1.0)], np.zeros((0, 2))),  # no targets
        ([[True, False], [False, True]], [(0.0, 0.0), (9.0, 9.0)], [(0.0, 1.0), (9.0, 8.0)]),
        ([[True, True], [False, False]], [(0.0, 0.0), (9.0, 9.0)], [(0.0, 1.0), (1.0, 0.0)]),
    ],
)
def test_nothing_to_do(sensing, uavs, tracks):
    assert _pairs(sensing, uavs, tracks) == []


def test_pairs_against_brute_force_greedy():
    """On random cases, the pairs are those of the plain greedy: repeatedly take the closest
    remaining (free UAV, lost target) pair."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        n, m = int(rng.integers(1, 7)), int(rng.integers(1, 5))
        uavs = rng.uniform(0, 100, (n, 2))
        tracks = rng.uniform(0, 100, (m, 2))
        sensing = rng.random((n, m)) < 0.2
        free = [i for i in range(n) if not sensing[i].any()]
        lost = [k for k in range(m) if not sensing[:, k].any()]
        want = []
        while free and lost:
            i, k = min(((i, k) for i in free for k in lost),
                       key=lambda p: np.hypot(*(uavs[p[0]] - tracks[p[1]])))  # fmt: skip
            want.append((i, k))
            free.remove(i)
            lost.remove(k)
        assert acquisition_pairs(sensing, uavs, tracks) == want


# ------------------------------------------------------------------ in the strategy policy


def _two_targets(sc, planner_snapshot):
    """T1 at (250, 250) going west at 2 m/s, far from everyone; U1 senses T2; U2 (at (200, 100))
    is the nearest free UAV to T1, U3 at (20, 20) the farthest."""
    uavs = [(1, [100.0, 100.0]), (2, [200.0, 100.0]), (3, [20.0, 20.0])]
    tracks = [("T1", [250.0, 250.0], [-2.0, 0.0]), ("T2", [110.0, 100.0], [1.0, 0.0])]
    return planner_snapshot(uavs, tracks, WorldMap(300, 300, []), sc.algorithm)


def test_the_pursuer_flies_at_the_estimate_and_is_marked(small_mapping, planner_snapshot):
    sc = scenario_from_mapping(small_mapping, "small")
    snap = _two_targets(sc, planner_snapshot)  # U2, heading east, is T1's pursuer
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    actions = policy.decide(snap)
    plans = policy.last_info.plans
    assert plans[1].case == ACQUIRE and plans[1].target_id == "T1" and plans[1].state == RED
    assert plans[1].virtual_point_m.tolist() == [250.0, 250.0]
    assert plans[0].state == GREEN and plans[0].case != ACQUIRE
    assert plans[2].case != ACQUIRE
    # The bearing to T1 is atan2(150, 50) = 71.6°: the best of the 13 actions within 90° is 75°.
    assert math.degrees(actions[1]) == pytest.approx(75.0)
    # The ablation leaves U2 to the paper's strategies.
    off = make_policy("strategy", sc, PolicyOptions(use_acquisition=False))
    off.reset(sc, np.random.default_rng(0))
    off.decide(snap)
    assert all(p.case != ACQUIRE for p in off.last_info.plans)


def test_the_switch_reaches_every_policy_built_on_the_strategy(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    opt = PolicyOptions(use_acquisition=False)
    assert make_policy("strategy", sc, opt).use_acquisition is False
    assert make_policy("route-oracle", sc, opt).use_acquisition is False
    assert make_policy("lookahead", sc, opt).strategy.use_acquisition is False
    look, strategy, _passive, told = make_policy("clairvoyant", sc, opt).bases
    assert look.strategy.use_acquisition is False and strategy.use_acquisition is False
    assert told.strategy.use_acquisition is False
    assert make_policy("strategy", sc).use_acquisition is True


def test_a_pursuer_forgets_its_def6_point(small_mapping, planner_snapshot):
    # A UAV taken for acquisition drops its Def. 6 virtual point: when it is handed back to
    # Def. 6 it starts again at the head of its chosen curve, not where an old plan had got to.
    sc = scenario_from_mapping(small_mapping, "small")
    snap = _two_targets(sc, planner_snapshot)
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    pursuer = snap.uavs[1].uav_id  # the records are kept by UAV id
    policy._virtual[pursuer] = ("T1", "trunk", np.array([5.0, 5.0]))
    policy.decide(snap)
    assert policy.last_info.plans[1].case == ACQUIRE
    assert pursuer not in policy._virtual
