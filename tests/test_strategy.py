"""Def. 6 / Fig. 6 strategies, regions and holes (Def. 2-4), Theorem 1, and the strategy policy."""

import math

import numpy as np
import pytest

from planner.tactics.actions import ACTIONS_RAD, safe_action_toward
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
from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array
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


def _snapshot(uavs, tracks, world, algorithm):
    return Snapshot(30, 6.0, 1.0, tuple(tracks), tuple(uavs), world, algorithm)


def _track(tid, start, vel):
    t = np.arange(0.0, 6.01, 0.1)
    pts = np.asarray(start) + t[:, None] * np.asarray(vel) - 6.0 * np.asarray(vel)
    return TrackView.from_history(tid, t, pts, np.repeat([vel], len(t), 0))


def test_policy_states_and_fig6e(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [])
    pose = lambda i, p: UavPose(i, frozen_array(p), 0.0, 1.5, 40.0, math.radians(90))  # noqa: E731
    # One fast target running east along y = 100; U1 and U2 below its path share it (Fig. 6e);
    # U3 far away is not involved (yellow).
    uavs = [pose(1, [80.0, 80.0]), pose(2, [150.0, 80.0]), pose(3, [280.0, 290.0])]
    snap = _snapshot(uavs, [_track("T1", [70.0, 100.0], [5.0, 0.0])], world, sc.algorithm)
    policy = StrategyPolicy(use_relay=False)  # Def. 6 alone (relay planning: test_relay.py)
    policy.reset(sc, np.random.default_rng(0))
    actions = policy.decide(snap)
    assert actions.shape == (3,) and set(actions) <= set(ACTIONS_RAD)
    plans = policy.last_info.plans
    assert [p.case for p in plans] == ["e", "e", "a"]
    assert plans[0].state == GREEN and plans[2].state == YELLOW
    assert policy.intent_log[-1]["target"] == "T1"


def test_strategy_run_is_deterministic_and_safe(small_mapping):
    small_mapping["time"]["steps"] = 40
    sc = scenario_from_mapping(small_mapping, "small")
    a = run_metrics(Simulator(sc).run(StrategyPolicy(), 7))
    b = run_metrics(Simulator(sc).run(StrategyPolicy(), 7))
    assert a == b
    assert a.min_uav_separation_m >= sc.algorithm.d_min_m
    assert a.min_obstacle_clearance_m >= sc.algorithm.d_min_m
