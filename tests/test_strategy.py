"""Def. 6 / Fig. 6 strategies, regions and holes (Def. 2-4), Theorem 1, and the strategy policy."""

import math

import numpy as np
import pytest

from planner.tactics.actions import ACTIONS_RAD, action_margins_m, safe_action_toward
from planner.config import scenario_from_mapping
from planner.world.geometry import WorldMap
from planner.sim.metrics import run_metrics
from planner.partition.regions import (
    coverage_holes,
    coverage_probability_bound,
    disc_hits,
    reachable_radius_m,
)
from planner.sim.simulator import Simulator
from planner.tactics.strategy import (
    FAR_APART,
    LONGEST,
    MIDDLE,
    SINGLE,
    Curve,
    advance_along,
    choose_curve,
    curves_in_reach,
    tsip_index,
)
from planner.tactics.strategy_policy import GREEN, YELLOW, StrategyPolicy

R = 50.0


def _curve(points, speed=2.5, tid="T1", branch=""):
    pts = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    times = np.concatenate([[0.0], np.cumsum(seg)]) / speed
    return Curve(tid, branch, pts, times, 1.0)


def _line(x0, x1, y, n=21):
    return np.stack([np.linspace(x0, x1, n), np.full(n, float(y))], axis=1)


def test_eq18_reachable_radius():
    assert reachable_radius_m(65.0, 1.5, 1.5) == pytest.approx(67.25)


def test_fig6a_not_involved_when_the_trajectory_misses_the_reachable_disc():
    pts = _line(0, 100, 200)
    owner = np.zeros(len(pts), dtype=np.int64)
    assert (
        curves_in_reach(
            "T1", "", pts, np.arange(len(pts)), 1.0, owner, 0, np.array([50.0, 0.0]), 67.25
        )
        == []
    )
    assert choose_curve([], np.array([50.0, 0.0]), R, 1.5) is None


def test_curves_are_runs_owned_by_the_uav_inside_its_disc():
    pts = _line(0, 200, 0, n=41)  # 5 m spacing
    owner = np.where(pts[:, 0] < 100, 0, 1)
    curves = curves_in_reach(
        "T1", "", pts, np.arange(41) * 2.0, 1.0, owner, 0, np.array([60.0, 0.0]), 50.0
    )
    assert len(curves) == 1
    assert curves[0].entry_m.tolist() == [10.0, 0.0]  # inside the disc from x = 10
    assert curves[0].exit_m.tolist() == [95.0, 0.0]  # owned up to x = 95


def test_tsip_is_the_first_point_the_uav_can_cover_in_time():
    c = _curve(_line(0, 100, 0, n=101), speed=2.0)  # target at x = 2t
    uav = np.array([60.0, 70.0])
    k = tsip_index(c, uav, R, 1.5)
    slack = np.hypot(c.points_m[:, 0] - 60, 70) - R - 1.5 * c.times_s
    assert k == int(np.nonzero(slack <= 0)[0][0])
    assert slack[k - 1] > 0


def test_fig6_single_middle_longest_and_far_apart():
    uav = np.array([0.0, 0.0])
    one = _curve(_line(-40, 40, 10))
    assert choose_curve([one], uav, R, 1.5).case == SINGLE
    # (c) two curves whose maximum distance (30 m) is within 2r: the middle curve.
    a, b = _curve(_line(-40, 40, 10)), _curve(_line(-40, 30, 40), tid="T2")
    ch = choose_curve([a, b], uav, R, 1.5)
    assert ch.case == MIDDLE
    assert ch.path_m[:, 1] == pytest.approx(np.full(len(ch.path_m), 25.0))
    # (b) curves that meet (minimum distance 0) but spread beyond 2r: the longest MTSIC.
    c1 = _curve(_line(-60, 100, 0))
    c2 = _curve(np.array([[0.0, 0.0], [10.0, 40.0], [20.0, 80.0], [30.0, 120.0]]), tid="T2")
    ch = choose_curve([c1, c2], uav, R, 1.5)
    assert ch.case == LONGEST and ch.target_id == "T1"
    # (d) curves more than 2r apart everywhere: the longest.
    d1 = _curve(_line(-30, 30, 0))
    d2 = _curve(_line(-100, 100, 105), tid="T2")
    ch = choose_curve([d1, d2], uav, R, 1.5)
    assert ch.case == FAR_APART and ch.target_id == "T2"


def test_virtual_point_moves_along_the_curve():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    assert advance_along(path, np.array([5.0, 1.0]), 7.0).tolist() == pytest.approx([10.0, 2.0])
    assert advance_along(path, np.array([5.0, 0.0]), 100.0).tolist() == pytest.approx([10.0, 10.0])


def test_holes_and_theorem1_by_hand():
    # A 4 x 1 strip of 1 m cells, all owned by UAV 0 at the left end; reach 2.5 m.
    xs = np.array([0.5, 1.5, 2.5, 3.5])
    ys = np.full(4, 0.5)
    holes = coverage_holes(
        np.zeros(4, dtype=np.int64),
        xs,
        ys,
        1.0,
        np.array([[0.0, 0.5]]),
        np.array([1.0]),
        np.array([2.5]),
    )
    assert holes.region_area_m2.tolist() == [4.0]
    assert holes.sensing_area_m2.tolist() == [1.0]  # only the cell at 0.5 m
    assert holes.teco_area_m2 == 1.0 and holes.eco_mask.tolist() == [False, False, False, True]
    # Theorem 1: a 100 m straight trajectory in one UAV's region and disc, r = 10, V = 1,
    # v_j = 2: max t_c v_j = 2 r / (v_j - V) * v_j = 40 m of 100 -> 0.4.
    pts = _line(0, 100, 0, n=101)
    owner = np.zeros(101, dtype=np.int64)
    assert disc_hits(
        pts, np.array([[50.0, 5.0], [50.0, 500.0]]), np.array([10.0, 10.0])
    ).tolist() == [1, 0]
    assert coverage_probability_bound(
        pts, owner, np.array([[50.0, 5.0]]), np.array([10.0]), 1.0, 2.0
    ) == pytest.approx(0.4)


def test_safe_action_keeps_d_min_from_an_obstacle_in_the_way():
    world = WorldMap(200, 200, [[(100, 0), (110, 0), (110, 200), (100, 200)]])
    pos = np.array([93.0, 100.0])  # 7 m from the wall, flying at it
    action, safe = safe_action_toward(
        pos,
        0.0,
        1.5,
        math.radians(90),
        1.0,
        np.array([150.0, 100.0]),
        world,
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(0),
        5.0,
    )
    assert safe and action in ACTIONS_RAD
    end = pos + 1.5 * np.array([math.cos(action), math.sin(action)])
    assert world.obstacle_distance_m(end[None])[0] >= 5.0 + 1.0
    assert abs(action) > 0  # it may not fly straight on


def test_policy_states_and_fig6e(small_mapping, planner_snapshot):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [])
    # One fast target running east along y = 100; U1 and U2 below its path share it (Fig. 6e);
    # U3 far away is not involved (yellow).
    uavs = [(1, [80.0, 80.0]), (2, [150.0, 80.0]), (3, [280.0, 290.0])]
    snap = planner_snapshot(uavs, [("T1", [70.0, 100.0], [5.0, 0.0])], world, sc.algorithm)
    policy = StrategyPolicy(use_relay=False)  # Def. 6 alone (relay planning: test_relay.py)
    policy.reset(sc, np.random.default_rng(0))
    actions = policy.decide(snap)
    assert actions.shape == (3,) and set(actions) <= set(ACTIONS_RAD)
    plans = policy.last_info.plans
    assert [p.case for p in plans] == ["e", "e", "a"]
    assert plans[0].state == GREEN and plans[2].state == YELLOW
    assert policy.intent_log[-1]["target"] == "T1"


def test_the_steering_keeps_each_actions_margin_as_action_margins_m_gives_it(
    small_mapping, planner_snapshot
):
    """The strategy's last steering carries, per UAV, the 13 actions' margins of
    action_margins_m (the learned policies read them from there), and each action flown is
    safe_action_toward's for that UAV's aim. U1 flies 7 m south of the box (x 140..160, y
    50..70) heading east, so its margins differ by action; U2 is 8 m behind it."""
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap.from_scenario(sc)
    uavs = [(1, [135.0, 38.0]), (2, [127.0, 38.0]), (3, [40.0, 100.0])]
    snap = planner_snapshot(uavs, [("T1", [250.0, 30.0], [1.0, 0.0])], world, sc.algorithm)
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    assert policy.last_steering is None
    actions = policy.decide(snap)
    steer = policy.last_steering
    assert steer is not None and steer.margins_m.shape == (3, len(ACTIONS_RAD))
    pos = snap.uav_positions_m()
    head = snap.uav_headings_rad()
    speeds = np.array([u.speed_mps for u in snap.uavs])
    for i in range(3):
        o = [j for j in range(3) if j != i]
        direct = action_margins_m(pos[i], float(head[i]), 1.5, 1.0, world, pos[o], head[o],
                                  speeds[o], sc.algorithm.d_min_m)  # fmt: skip
        assert steer.margins_m[i].tolist() == direct.tolist()
        a, ok = safe_action_toward(pos[i], float(head[i]), 1.5, math.radians(90), 1.0,
                                   steer.aim_m[i], world, pos[o], head[o], speeds[o],
                                   sc.algorithm.d_min_m)  # fmt: skip
        assert actions[i] == a and bool(steer.safe[i]) == ok
    # The box 12 m to U1's left: turning left toward it (+90°) keeps less than going straight.
    left, straight = steer.margins_m[0][11], steer.margins_m[0][0]
    assert left < straight
    policy.reset(sc, np.random.default_rng(0))
    assert policy.last_steering is None


def test_strategy_run_is_deterministic_and_safe(small_mapping):
    small_mapping["time"]["steps"] = 40
    sc = scenario_from_mapping(small_mapping, "small")
    a = run_metrics(Simulator(sc).run(StrategyPolicy(), 7))
    b = run_metrics(Simulator(sc).run(StrategyPolicy(), 7))
    assert a == b
    assert a.min_uav_separation_m >= sc.algorithm.d_min_m
    assert a.min_obstacle_clearance_m >= sc.algorithm.d_min_m


# --------------------------------------------------------------------------- Def. 6 by hand


def test_polyline_length_and_curve_ends():
    from planner.tactics.strategy import polyline_length_m

    pts = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])
    assert polyline_length_m(pts) == 11.0  # 5 + 6
    assert polyline_length_m(pts[:1]) == 0.0
    c = Curve("T1", "b", pts, np.array([0.0, 1.0, 2.0]), 0.5)
    assert c.entry_m.tolist() == [0.0, 0.0] and c.exit_m.tolist() == [3.0, 10.0]


def test_curves_split_at_other_owners_and_keep_the_disc_edge():
    """Runs of consecutive points owned by the UAV and within its reach (<= S̃ radius)."""
    pts = _line(0, 10, 0, n=11)  # x = 0 ... 10, 1 m apart
    times = np.arange(11) * 0.5
    owner = np.zeros(11, dtype=np.int64)
    owner[[3, 4]] = 1
    curves = curves_in_reach("T7", "left", pts, times, 0.25, owner, 0, np.array([5.0, 0.0]), 5.0)
    assert [c.points_m[:, 0].tolist() for c in curves] == [[0, 1, 2], [5, 6, 7, 8, 9, 10]]
    assert [c.times_s.tolist() for c in curves] == [[0.0, 0.5, 1.0], [2.5, 3.0, 3.5, 4.0, 4.5, 5.0]]
    assert all((c.target_id, c.branch, c.probability) == ("T7", "left", 0.25) for c in curves)
    # Just inside reach 4.99 the ends at distance 5 drop out.
    curves = curves_in_reach("T7", "", pts, times, 1.0, owner, 0, np.array([5.0, 0.0]), 4.99)
    assert [c.points_m[:, 0].tolist() for c in curves] == [[1, 2], [5, 6, 7, 8, 9]]
    # The other owner's run only.
    curves = curves_in_reach("T7", "", pts, times, 1.0, owner, 1, np.array([5.0, 0.0]), 5.0)
    assert [c.points_m[:, 0].tolist() for c in curves] == [[3, 4]]
    # A single owned point at the very end is a curve of one point.
    owner = np.ones(11, dtype=np.int64)
    owner[10] = 0
    curves = curves_in_reach("T7", "", pts, times, 1.0, owner, 0, np.array([5.0, 0.0]), 5.0)
    assert [c.points_m.tolist() for c in curves] == [[[10.0, 0.0]]]


def test_tsip_counts_exactly_in_time_and_falls_back_to_the_closest_miss():
    from planner.tactics.strategy import mtsic

    uav = np.array([0.0, 0.0])
    # r = 5, V = 1. Point (10, 0) at t = 0: slack 10 - 5 - 0 = 5; (20, 0) at t = 15: 15 - 15 = 0,
    # exactly in time: the TSIP; (30, 0) at t = 30: -5.
    c = Curve("T1", "", np.array([[10.0, 0.0], [20.0, 0.0], [30.0, 0.0]]),
              np.array([0.0, 15.0, 30.0]), 1.0)  # fmt: skip
    assert tsip_index(c, uav, 5.0, 1.0) == 1
    assert mtsic(c, uav, 5.0, 1.0).tolist() == [[20.0, 0.0], [30.0, 0.0]]
    # At V = 0.99 the second point is missed by 0.15 m: the third (slack -4.7) is the TSIP.
    assert tsip_index(c, uav, 5.0, 0.99) == 2
    # No point in time: slack 25, 14, 33 -> the closest miss, index 1.
    c = Curve("T1", "", np.array([[30.0, 0.0], [20.0, 0.0], [40.0, 0.0]]),
              np.array([0.0, 1.0, 2.0]), 1.0)  # fmt: skip
    assert tsip_index(c, uav, 5.0, 1.0) == 1
    assert mtsic(c, uav, 5.0, 1.0).tolist() == [[20.0, 0.0], [40.0, 0.0]]


def test_curve_distances_are_closest_pair_and_largest_distance_either_way():
    from planner.tactics.strategy import curve_distances_m

    a = np.array([[0.0, 0.0], [10.0, 0.0]])
    b = np.array([[0.0, 3.0], [10.0, 3.0], [20.0, 3.0]])
    # From b's (20, 3) to a: its nearest point of a is (10, 0), sqrt(109); from a to b: 3.
    assert curve_distances_m(a, b) == pytest.approx((3.0, math.sqrt(109.0)))
    assert curve_distances_m(b, a) == pytest.approx((3.0, math.sqrt(109.0)))


def test_resample_by_length_and_middle_curve():
    from planner.tactics.strategy import middle_curve, resample_by_length

    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    out = resample_by_length(path, 5)  # s = 0, 5, 10, 15, 20
    assert out.tolist() == [[0, 0], [5, 0], [10, 0], [10, 5], [10, 10]]
    assert resample_by_length(np.array([[2.0, 3.0]]), 3).tolist() == [[2, 3]] * 3
    # Midway between y = 0 (x 0 ... 10) and y = 10 (x 0 ... 20), matched by relative length.
    mid = middle_curve(_line(0, 10, 0, n=3), _line(0, 20, 10, n=2))
    assert mid.shape == (20, 2)
    np.testing.assert_allclose(mid[:, 1], 5.0)
    np.testing.assert_allclose(mid[:, 0], 1.5 * np.linspace(0, 10, 20))
    np.testing.assert_allclose(
        middle_curve(_line(0, 10, 0), _line(0, 10, 2), count=4),
        [[0, 1], [10 / 3, 1], [20 / 3, 1], [10, 1]],
    )


def test_fig6_boundaries_at_exactly_2r():
    """Maximum distance exactly 2r is (c); minimum distance exactly 2r is (b), not (d)."""
    big = 1000.0  # r; the UAV midway between the two lines
    uav = np.array([0.0, big])
    a = _curve(_line(-40, 40, 0))
    b = _curve(_line(-40, 40, 2 * big), tid="T2")
    assert choose_curve([a, b], uav, big, 1.5).case == MIDDLE
    b = _curve(_line(-40, 40, 2 * big + 0.01), tid="T2")
    assert choose_curve([a, b], uav, big, 1.5).case == FAR_APART
    b = _curve(_line(-40, 60, 2 * big), tid="T2", branch="south")  # dmin 2r, dmax above: (b)
    ch = choose_curve([a, b], uav, big, 1.5)
    assert ch.case == LONGEST and ch.target_id == "T2"  # 95 m of MTSIC against 75 m
    assert ch.branch == "south"
    assert ch.path_m.tolist() == b.points_m[1:].tolist()  # (-35, 2r) is the first in time


def test_fig6c_middle_of_the_two_farthest_apart_and_the_longer_names_it():
    uav = np.array([0.0, 0.0])
    lines = [_curve(_line(-40, 40, 0), branch="l"), _curve(_line(-40, 40, 20), tid="T2"),
             _curve(_line(-40, 40, 50), tid="T3", branch="r")]  # fmt: skip
    ch = choose_curve(lines, uav, 1000.0, 1.5)  # pairs' dmax 20, 50, 30: the first and third
    assert ch.case == MIDDLE and ch.path_m.shape == (20, 2) and ch.branch == "l"
    np.testing.assert_allclose(ch.path_m[:, 1], 25.0)
    assert ch.target_id == "T1"  # equal lengths: the first of the pair
    lines[2] = _curve(_line(-40, 60, 50), tid="T3", branch="r")
    ch = choose_curve(lines, uav, 1000.0, 1.5)
    assert ch.case == MIDDLE and ch.target_id == "T3" and ch.branch == "r"  # the longer
    lines = [_curve(_line(-40, 60, 0), tid="T1"), _curve(_line(-40, 40, 50), tid="T3")]
    assert choose_curve(lines, uav, 1000.0, 1.5).target_id == "T1"
    one = _curve(_line(-40, 40, 10), branch="up")
    ch = choose_curve([one], uav, 1000.0, 1.5)
    assert (ch.case, ch.target_id, ch.branch) == (SINGLE, "T1", "up")
    assert ch.path_m.tolist() == one.points_m.tolist()


def test_advance_along_from_the_projection():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    assert advance_along(path, np.array([3.0, -2.0]), 0.0).tolist() == [3.0, 0.0]
    assert advance_along(path, np.array([12.0, 4.0]), 1.0).tolist() == [10.0, 5.0]
    assert advance_along(path, np.array([-5.0, 0.0]), 2.0).tolist() == [2.0, 0.0]  # clamped
    single = np.array([[4.0, 5.0]])
    out = advance_along(single, np.array([0.0, 0.0]), 3.0)
    assert out.tolist() == [4.0, 5.0]
    out[0] = 99.0
    assert single.tolist() == [[4.0, 5.0]]  # a copy


def test_advance_along_a_shifted_slanted_path():
    """The projection onto each segment is of start - segment start (a path away from the
    origin, so that a wrong reference point shows)."""
    path = np.array([[5.0, 7.0], [11.0, 15.0], [11.0, 25.0]])  # 10 m north-east, then 10 m north
    # (8, 11) lies on the first leg, 5 m from its start: 3 m further is 8 m along: (9.8, 13.4).
    np.testing.assert_allclose(advance_along(path, np.array([8.0, 11.0]), 3.0), [9.8, 13.4])
    # (13, 20) projects to (11, 20), 15 m along; 2 m on: (11, 22).
    np.testing.assert_allclose(advance_along(path, np.array([13.0, 20.0]), 2.0), [11.0, 22.0])
    # (13.8, 15.4) = start + 12 m along the first leg + 2 m to its right: beyond that leg's
    # end, so its projection there is clamped to the corner (11, 15), 2.83 m away; the second
    # leg's projection (11, 15.4) is 2.8 m away and wins: 10.4 m along.
    np.testing.assert_allclose(advance_along(path, np.array([13.8, 15.4]), 0.0), [11.0, 15.4])
    # Before the first leg's start: clamped to it.
    np.testing.assert_allclose(advance_along(path, np.array([2.0, 3.0]), 1.0), [5.6, 7.8])


def test_advance_along_short_segments():
    """Segments shorter than 1 m project exactly too (the guard only avoids 0 / 0)."""
    path = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.4]])
    np.testing.assert_allclose(advance_along(path, np.array([0.25, -0.1]), 0.0), [0.25, 0.0])
    np.testing.assert_allclose(advance_along(path, np.array([0.9, 0.2]), 0.1), [0.5, 0.3])
    # A repeated point (a zero-length segment) does not break it.
    path = np.array([[0.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    np.testing.assert_allclose(advance_along(path, np.array([1.0, 1.0]), 0.5), [1.5, 0.0])


def test_integer_paths_give_float_points():
    from planner.tactics.strategy import resample_by_length

    assert resample_by_length(np.array([[2, 3]]), 3).dtype == np.float64
    assert advance_along(np.array([[4, 5]]), np.array([0, 0]), 1.0).dtype == np.float64
    out = advance_along(np.array([[0, 0], [10, 0]]), np.array([2, 0]), 0.5)
    assert out.tolist() == [2.5, 0.0]


@pytest.mark.slow
def test_a_team_heard_in_another_order_flies_the_same(flown_to):
    """A companion lists its team in the order it hears it, which can change from one step to
    the next. Def. 6's virtual tracking points move on from the UAV's own point of the step
    before, so they are kept by UAV id: the same team in reverse order gets the same actions
    and points, each to its UAV. Scenario 1, world seed 0, strategy seed 1: at step 44 UAVs 1
    and 4 had followed the same curve (target, branch) the step before, so a record kept by
    place in the list moves the wrong UAV's point (found so: the old code differed there)."""
    import copy
    from dataclasses import replace

    policy = StrategyPolicy()
    snap = flown_to("configs/scenario1.yaml", policy, 44)
    heard = copy.deepcopy(policy)
    want = policy.decide(snap)
    got = heard.decide(replace(snap, uavs=snap.uavs[::-1]))
    np.testing.assert_allclose(got[::-1], want, atol=1e-12)
    points = [p.virtual_point_m for p in policy.last_info.plans]
    np.testing.assert_allclose([p.virtual_point_m for p in heard.last_info.plans][::-1], points,
                               atol=1e-12)  # fmt: skip


def test_advance_along_several_distances_at_once():
    """Each of several distances gives the point it gives alone, clamped at the end."""
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    got = advance_along(path, np.array([3.0, -2.0]), np.array([0.0, 1.0, 9.0, 30.0]))
    np.testing.assert_allclose(got, [[3.0, 0.0], [4.0, 0.0], [10.0, 2.0], [10.0, 10.0]])
    for d, row in zip([0.0, 1.0, 9.0, 30.0], got, strict=True):
        assert advance_along(path, np.array([3.0, -2.0]), d).tolist() == row.tolist()
    single = np.array([[5.0, 6.0]])
    assert advance_along(single, np.zeros(2), np.array([1.0, 2.0])).tolist() == [[5.0, 6.0]] * 2
    assert advance_along(single, np.zeros(2), 1.0).shape == (2,)
