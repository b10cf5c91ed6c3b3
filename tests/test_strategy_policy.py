"""The strategy policy (planner/tactics/strategy_policy.py) by hand: the trunk line's straight
extension, the trend direction, the eq. (6) branch memory, the virtual tracking point P̃ and the
decision step's wiring (partition, states, Fig. 6e, the intent log)."""

import math
from pathlib import Path

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.predict.intent import estimate_intent
from planner.predict.trunk import BranchMemory, lce_line, predict_paths, resample_window
from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.tactics.strategy import Choice
from planner.tactics.strategy_policy import (
    GREEN,
    RED,
    RELAY,
    YELLOW,
    StrategyPolicy,
    TargetPrediction,
    _Pending,
    predict_target,
    straight_extension,
    trend_direction,
)
from planner.world.geometry import WorldMap

UP = np.array([0.0, 1.0])


def _track(tid, times, points, velocities=None):
    t = np.asarray(times, dtype=float)
    p = np.asarray(points, dtype=float)
    if velocities is None:
        velocities = np.zeros_like(p)
    return TrackView.from_history(tid, t, p, np.asarray(velocities, dtype=float))


def _policy(small_mapping, **kw):
    policy = StrategyPolicy(**kw)
    policy.reset(scenario_from_mapping(small_mapping, "small"), np.random.default_rng(0))
    return policy


# --------------------------------------------------------------------------- straight_extension


def test_straight_extension_every_step_up_to_and_including_the_horizon():
    world = WorldMap(300, 120, [])
    pts, t = straight_extension(np.array([10.0, 10.0]), np.array([1.0, 0.0]), 2.0, 5.0, world)
    np.testing.assert_array_equal(t, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_array_equal(pts[:, 0], [10.0, 12.0, 14.0, 16.0, 18.0, 20.0])
    np.testing.assert_array_equal(pts[:, 1], np.full(6, 10.0))


def test_straight_extension_with_its_own_step():
    world = WorldMap(300, 120, [])
    pts, t = straight_extension(
        np.array([10.0, 10.0]), np.array([0.0, 1.0]), 4.0, 2.0, world, step_s=0.5
    )
    np.testing.assert_array_equal(t, [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_array_equal(pts, [[10, 10], [10, 12], [10, 14], [10, 16], [10, 18]])


def test_straight_extension_stops_where_the_line_leaves_the_arena():
    world = WorldMap(300, 120, [])
    # x = 290 + 4t: inside up to t = 2 (x = 298), out at t = 3 (x = 302).
    pts, t = straight_extension(np.array([290.0, 50.0]), np.array([1.0, 0.0]), 4.0, 10.0, world)
    np.testing.assert_array_equal(t, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(pts[:, 0], [290.0, 294.0, 298.0])
    # Exactly on the edge at t = 2.5 still counts as inside.
    pts, t = straight_extension(
        np.array([290.0, 50.0]), np.array([1.0, 0.0]), 4.0, 10.0, world, step_s=0.5
    )
    assert t[-1] == 2.5 and pts[-1, 0] == 300.0


def test_straight_extension_keeps_the_first_point_when_the_next_is_already_out():
    world = WorldMap(300, 120, [])
    pts, t = straight_extension(np.array([299.0, 50.0]), np.array([1.0, 0.0]), 5.0, 10.0, world)
    np.testing.assert_array_equal(t, [0.0])
    np.testing.assert_array_equal(pts, [[299.0, 50.0]])


# --------------------------------------------------------------------------- trend_direction


def test_trend_direction_of_a_straight_track_is_its_line():
    # x = 10 t over 2 s: samples (0, 0), (10, 0), (20, 0); net = flown = 20.
    tr = _track("T", [0.0, 1.0, 2.0], [[0, 0], [10, 0], [20, 0]])
    d = trend_direction(tr, UP, 2.0, 40.0)
    np.testing.assert_allclose(d, [1.0, 0.0], atol=1e-12)


def test_trend_direction_of_a_zigzag_keeps_the_short_direction():
    # (100, 50) -> (110, 60) -> (120, 50): flown 28.28, net 20 < 0.9 * 28.28.
    tr = _track("T", [0.0, 1.0, 2.0], [[100, 50], [110, 60], [120, 50]])
    d = trend_direction(tr, UP, 2.0, 40.0)
    np.testing.assert_array_equal(d, [0.0, 1.0])


def test_trend_direction_at_exactly_the_straightness_share_counts_as_straight():
    # (0, 0) -> (9.5, 0) -> (9, 0): flown 10, net 9 = 0.9 * flown: straight, along +x.
    tr = _track("T", [0.0, 1.0, 2.0], [[0, 0], [9.5, 0], [9, 0]])
    d = trend_direction(tr, UP, 2.0, 40.0)
    np.testing.assert_allclose(d, [1.0, 0.0], atol=1e-12)
    # A little more back-and-forth (net 8.9 of 10.1) is not.
    tr = _track("T", [0.0, 1.0, 2.0], [[0, 0], [9.5, 0], [8.9, 0]])
    np.testing.assert_array_equal(trend_direction(tr, UP, 2.0, 40.0), [0.0, 1.0])


def test_trend_direction_of_a_slow_straight_track_is_still_its_line():
    # 0.3 m/s: 0.6 m flown over the window, well above the 1e-9 "not moving" floor.
    tr = _track("T", [0.0, 1.0, 2.0], [[5, 5], [5, 5.3], [5, 5.6]])
    d = trend_direction(tr, np.array([1.0, 0.0]), 2.0, 40.0)
    np.testing.assert_allclose(d, [0.0, 1.0], atol=1e-12)


def test_trend_direction_of_a_track_that_has_not_moved_is_the_short_direction():
    tr = _track("T", [0.0, 1.0], [[5, 5], [5, 5]])
    np.testing.assert_array_equal(trend_direction(tr, UP, 1.0, 40.0), [0.0, 1.0])
    # Flown exactly 1e-9 m: still "not moving".
    tr = _track("T", [0.0, 1.0], [[0, 0], [1e-9, 0]])
    np.testing.assert_array_equal(trend_direction(tr, UP, 1.0, 40.0), [0.0, 1.0])


def test_trend_direction_samples_one_per_second_of_the_window():
    # A spike at t = 1 (y = 10) on x = 10 t: with round(2) + 1 = 3 samples (t = 0, 1, 2) the
    # window zigzags; two samples (t = 0, 2) would see a straight line.
    tr = _track("T", [0.0, 1.0, 2.0], [[0, 0], [10, 10], [20, 0]])
    np.testing.assert_array_equal(trend_direction(tr, UP, 2.0, 40.0), [0.0, 1.0])
    # A spike at t = 2/3 that 3 samples miss (straight) and 4 samples would catch.
    tr = _track(
        "T", [0.0, 2 / 3, 1.0, 2.0], [[0, 0], [20 / 3, 10], [10, 0], [20, 0]]
    )
    np.testing.assert_allclose(trend_direction(tr, UP, 2.0, 40.0), [1.0, 0.0], atol=1e-12)


def test_trend_direction_of_a_short_window_uses_two_samples():
    # window 0.4 s: round(0.4) + 1 = 1 -> 2 samples (t = 1.6, 2.0), straight; a third sample at
    # t = 1.8 would see the spike.
    tr = _track("T", [0.0, 1.6, 1.8, 2.0], [[0, 0], [16, 0], [18, 5], [20, 0]])
    np.testing.assert_allclose(trend_direction(tr, UP, 0.4, 40.0), [1.0, 0.0], atol=1e-12)


def test_trend_direction_is_float_for_an_integer_short_direction():
    tr = _track("T", [0.0, 1.0, 2.0], [[100, 50], [110, 60], [120, 50]])
    d = trend_direction(tr, np.array([0, 1]), 2.0, 40.0)
    assert d.dtype == np.float64
    np.testing.assert_array_equal(d, [0.0, 1.0])


# --------------------------------------------------------------------------- predict_target


def _arc_track(tid="T1"):
    """A target turning left on a circle of radius 50 about (150, 10) at 5 m/s for 6 s, every
    0.1 s (ends at the circle's top, (150, 60)), so windows of different sample counts fit
    different lines."""
    t = np.arange(0.0, 6.01, 0.1)
    w = 5.0 / 50.0
    ang = math.pi / 2 + w * (t - 6.0)
    pts = np.stack([150 + 50 * np.cos(ang), 10 + 50 * np.sin(ang)], axis=1)
    vel = np.stack([-5 * np.sin(ang), 5 * np.cos(ang)], axis=1)
    return TrackView.from_history(tid, t, pts, vel)


def _snap(sc, world, tracks=(), uavs=(), step=30, time_s=6.0, dt_s=1.0):
    return Snapshot(step, time_s, dt_s, tuple(tracks), tuple(uavs), world, sc.algorithm)


def _by_hand_paths(track, world, a, count, radius, horizon, memory=None):
    samples = resample_window(
        track.history_time_s, track.history_position_m, track.time_s, a.dt_o_s, count
    )
    line = lce_line(samples, radius)
    return predict_paths(
        track.target_id, line, float(np.linalg.norm(track.velocity_mps)), horizon, world, memory
    )


def test_predict_target_windows_h_eta_samples_or_h_bar(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [])
    tr = _arc_track()
    snap = _snap(sc, world, [tr])
    a = sc.algorithm
    intent = estimate_intent(
        "T1", tr.history_time_s, tr.history_position_m, tr.history_velocity_mps, world,
        alpha=a.alpha, beta=a.beta, delta_m=a.delta_m, dt_o_s=a.dt_o_s, h_bar=a.h_bar,
        dt_p_bar_s=a.dt_p_bar_s,
    )  # fmt: skip
    assert intent.samples == 6 and a.h_bar == 12  # constant speed: η = 2, h = h̄ / 2
    with_intent = predict_target(tr, world, snap, 40.0, 20.0, None)  # use_intent by default
    without = predict_target(tr, world, snap, 40.0, 20.0, None, use_intent=False)
    assert with_intent.intent.target_id == "T1"
    for pred, count in ((with_intent, 6), (without, 12)):
        (path,) = pred.paths
        (ref,) = _by_hand_paths(tr, world, a, count, 40.0, 20.0)
        np.testing.assert_allclose(path.points_m, ref.points_m, atol=1e-9)
    # The two windows do fit different lines on the arc.
    assert np.abs(with_intent.paths[0].points_m[-1] - without.paths[0].points_m[-1]).max() > 0.02


def test_predict_target_extends_over_120_s_by_default(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [])
    t = np.arange(0.0, 6.01, 0.5)
    tr = _track("T1", t, np.stack([10 + 0.5 * t, np.full(len(t), 150.0)], axis=1),
                np.tile([0.5, 0.0], (len(t), 1)))  # fmt: skip
    pred = predict_target(tr, world, _snap(sc, world, [tr]), 40.0, 20.0, None)
    np.testing.assert_allclose(pred.long_times_s, np.arange(121.0))
    np.testing.assert_allclose(pred.long_points_m[-1], [13.0 + 60.0, 150.0], atol=1e-6)
    np.testing.assert_allclose(pred.direction, [1.0, 0.0], atol=1e-9)
    short = predict_target(tr, world, _snap(sc, world, [tr]), 40.0, 20.0, None,
                           intercept_horizon_s=30.0)  # fmt: skip
    np.testing.assert_allclose(short.long_times_s, np.arange(31.0))


def test_predict_target_branch_probabilities_follow_the_memory(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 120, [[(140, 50), (160, 50), (160, 70), (140, 70)]])
    t = np.arange(0.0, 6.01, 0.1)
    tr = _track("T1", t, np.stack([60 + 5 * (t - 6.0), np.full(len(t), 58.0)], axis=1),
                np.tile([5.0, 0.0], (len(t), 1)))  # fmt: skip
    snap = _snap(sc, world, [tr])
    prior = predict_target(tr, world, snap, 40.0, 20.0, None)
    assert [p.branch for p in prior.paths] == ["0:left", "0:right"]
    p_left, p_right = (p.probability for p in prior.paths)
    assert p_left + p_right == pytest.approx(1.0)
    memory = BranchMemory()
    for _ in range(3):
        memory.record(("T1", 0), 0)
    pred = predict_target(tr, world, snap, 40.0, 20.0, memory)
    # Eq. (6): (n + prior) / (n.sum() + 1) with n = [3, 0].
    assert [p.probability for p in pred.paths] == pytest.approx(
        [(3 + p_left) / 4, p_right / 4]
    )
    # Another target's counts do not count.
    other = BranchMemory()
    other.record(("T2", 0), 1)
    assert [p.probability for p in predict_target(tr, world, snap, 40.0, 20.0, other).paths] == (
        pytest.approx([p_left / 1, p_right / 1])
    )


# --------------------------------------------------------------------------- eq. (6) memory


def _box(cx, cy, h=5.0):
    return [(cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)]


def _pending_policy(origin, direction, obstacle=0):
    policy = StrategyPolicy()
    policy._memory = BranchMemory()
    policy._pending = {"T1": _Pending(obstacle, np.asarray(origin, float), np.asarray(direction))}
    return policy


def _at(p):
    return _track("T1", [0.0], [p])


def test_branch_memory_records_the_side_once_level_with_the_obstacle_centre():
    world = WorldMap(300, 300, [_box(200, 200), _box(50, 0)])  # obstacle 1 centred at (50, 0)
    policy = _pending_policy([0, 0], [1.0, 0.0], obstacle=1)
    policy._update_branch_memory(_at([49.9, 5.0]), world)  # not level yet
    assert policy._memory.counts == {} and "T1" in policy._pending
    policy._update_branch_memory(_at([50.0, 5.0]), world)  # level: left of the centre line
    assert policy._memory.counts == {("T1", 1): [1, 0]} and policy._pending == {}
    policy._update_branch_memory(_at([80.0, -5.0]), world)  # nothing pending: nothing counted
    assert policy._memory.counts == {("T1", 1): [1, 0]}


def test_branch_memory_on_the_centre_line_counts_right():
    world = WorldMap(300, 300, [_box(50, 0)])
    policy = _pending_policy([0, 0], [1.0, 0.0])
    policy._update_branch_memory(_at([60.0, 0.0]), world)
    assert policy._memory.counts == {("T1", 0): [0, 1]}


def test_branch_memory_other_targets_pending_are_left_alone():
    world = WorldMap(300, 300, [_box(50, 0)])
    policy = _pending_policy([0, 0], [1.0, 0.0])
    policy._update_branch_memory(_track("T2", [0.0], [[60.0, 5.0]]), world)
    assert policy._memory.counts == {} and "T1" in policy._pending


@pytest.mark.parametrize("side, expected", [(2.0, [1, 0]), (-2.0, [0, 1])])
def test_branch_memory_on_a_slanted_line_from_an_offset_origin(side, expected):
    # Origin (10, 20), direction (0.6, 0.8); the obstacle centre (40, 60) is 50 m along it.
    d, n = np.array([0.6, 0.8]), np.array([-0.8, 0.6])  # n: left of d
    world = WorldMap(300, 300, [_box(40, 60)])
    origin = np.array([10.0, 20.0])
    policy = _pending_policy(origin, d)
    policy._update_branch_memory(_at(origin + 40 * d + side * n), world)  # 40 m along: not yet
    assert policy._memory.counts == {}
    policy._update_branch_memory(_at(origin + 60 * d + side * n), world)
    assert policy._memory.counts == {("T1", 0): expected} and policy._pending == {}


# --------------------------------------------------------------------------- P̃


def _prediction(points, times):
    pts = np.asarray(points, dtype=float)
    return TargetPrediction(None, (), pts, np.asarray(times, dtype=float), np.array([1.0, 0.0]))


def _toward(x0, n=16):
    """A target at x = x0 - t on y = 0, t = 0, 1, ..., n - 1."""
    t = np.arange(float(n))
    return _prediction(np.stack([x0 - t, np.zeros(n)], axis=1), t)


def _vp(policy, choice, predictions, pos=(0.0, 0.0), r=10.0, v=1.0, dt=1.0, snap=None):
    uav = snap.uavs[0] if snap is not None else UavPose(1, frozen_array(pos), 0.0, v, r, 1.0)
    return policy._virtual_point(uav, choice, predictions, dt)


def test_not_involved_without_targets_looks_10_m_ahead(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    uav = UavPose(1, frozen_array([20.0, 30.0]), math.atan2(3.0, 4.0), 1.5, 40.0, 1.0)
    snap = _snap(sc, WorldMap(300, 120, []), uavs=[uav])
    policy = _policy(small_mapping)
    np.testing.assert_allclose(_vp(policy, None, {}, (20.0, 30.0), snap=snap), [28.0, 36.0])


def test_not_involved_heads_for_the_first_point_in_range_in_time(small_mapping):
    policy = _policy(small_mapping)
    # slack = (30 - t) - 10 - 1 * t = 20 - 2 t: exactly 0 at t = 10 (x = 20).
    np.testing.assert_array_equal(_vp(policy, None, {"T1": _toward(30.0)}), [20.0, 0.0])
    # At 0.5 m/s: slack = 20 - 1.5 t, first <= 0 at t = 14 (x = 16); at t = 13 it is 0.5.
    np.testing.assert_array_equal(_vp(policy, None, {"T1": _toward(30.0)}, v=0.5), [16.0, 0.0])


def test_not_involved_without_a_point_in_time_takes_the_smallest_slack(small_mapping):
    policy = _policy(small_mapping)
    # slack = |x| - 10 - 0.1 t with x = 40 - t for t <= 15: smallest at the end (x = 25).
    np.testing.assert_array_equal(_vp(policy, None, {"T1": _toward(40.0)}, v=0.1), [25.0, 0.0])
    # A target passing by: x = -15 + 3t at y = 20; slack = |p| - 10 - 0.1 t is smallest at
    # the closest approach, t = 5 (p = (0, 20): slack 10 - 0.5 = 9.5).
    t = np.arange(11.0)
    passing = _prediction(np.stack([-15 + 3 * t, np.full(11, 20.0)], axis=1), t)
    np.testing.assert_array_equal(_vp(policy, None, {"T1": passing}, v=0.1), [0.0, 20.0])


def test_not_involved_prefers_the_target_met_soonest(small_mapping):
    policy = _policy(small_mapping)
    near, far = _toward(30.0), _toward(36.0)  # met at t = 10 and t = 13
    for preds in ({"A": near, "B": far}, {"B": far, "A": near}):
        np.testing.assert_array_equal(_vp(policy, None, preds), [20.0, 0.0])
    # One in time beats one out of reach whose slack is smaller than the meeting time.
    t = np.arange(16.0)
    # Moving straight away at 2 m/s from 10.5 m: slack = 0.5 + t, smallest (0.5) at t = 0.
    hopeless = _prediction(np.stack([np.zeros(16), 10.5 + 2 * t], axis=1), t)
    for preds in ({"A": near, "B": hopeless}, {"B": hopeless, "A": near}):
        np.testing.assert_array_equal(_vp(policy, None, preds), [20.0, 0.0])
    # Both out of reach: the smaller slack.
    worse = _prediction(np.stack([t, np.full(16, 12.0)], axis=1), t)  # slack >= 2 at v = 0
    for preds in ({"A": worse, "B": hopeless}, {"B": hopeless, "A": worse}):
        np.testing.assert_array_equal(_vp(policy, None, preds, v=0.0), [0.0, 10.5])


def test_not_involved_keeps_the_first_of_two_equal_meetings(small_mapping):
    policy = _policy(small_mapping)
    t = np.arange(16.0)
    mirror = _prediction(np.stack([-(30.0 - t), np.zeros(16)], axis=1), t)  # met at t = 10 too
    np.testing.assert_array_equal(_vp(policy, None, {"A": _toward(30.0), "B": mirror}), [20, 0])
    np.testing.assert_array_equal(_vp(policy, None, {"B": mirror, "A": _toward(30.0)}), [-20, 0])


def test_not_involved_point_is_a_float_copy(small_mapping):
    policy = _policy(small_mapping)
    t = np.arange(16)
    pred = TargetPrediction(None, (), np.stack([30 - t, np.zeros(16, int)], axis=1), t, UP)
    vp = _vp(policy, None, {"T1": pred})
    assert vp.dtype == np.float64 and vp.tolist() == [20.0, 0.0]
    vp[0] = 99.0
    assert pred.long_points_m[10, 0] == 20


def _choice(path, tid="T1", branch=""):
    return Choice("b", tid, branch, np.asarray(path, dtype=float))


def test_virtual_point_starts_at_the_curve_then_moves_at_speed(small_mapping):
    policy = _policy(small_mapping)
    c = _choice([[0, 0], [10, 0], [20, 0]])
    np.testing.assert_array_equal(_vp(policy, c, {}, v=1.5, dt=2.0), [0.0, 0.0])
    np.testing.assert_array_equal(_vp(policy, c, {}, v=1.5, dt=2.0), [3.0, 0.0])
    np.testing.assert_array_equal(_vp(policy, c, {}, v=1.5, dt=2.0), [6.0, 0.0])
    # The curve moved with the target: P̃ goes on from its projection (6, 1).
    moved = _choice([[5, 1], [15, 1], [25, 1]])
    np.testing.assert_array_equal(_vp(policy, moved, {}, v=1.5, dt=2.0), [9.0, 1.0])
    # Another UAV's P̃ is its own.
    second = UavPose(2, frozen_array([0.0, 0.0]), 0.0, 1.5, 10.0, 1.0)
    other = policy._virtual_point(second, c, {}, 2.0)
    np.testing.assert_array_equal(other, [0.0, 0.0])
    np.testing.assert_array_equal(_vp(policy, moved, {}, v=1.5, dt=2.0), [12.0, 1.0])


def test_virtual_point_restarts_on_another_curve_or_after_a_break(small_mapping):
    policy = _policy(small_mapping)
    path = [[0, 0], [10, 0], [20, 0]]
    _vp(policy, _choice(path), {}, v=1.5, dt=2.0)
    # Another branch of the same target, another target: start at the curve again.
    np.testing.assert_array_equal(_vp(policy, _choice(path, branch="0:left"), {}, v=1.5, dt=2.0),
                                  [0.0, 0.0])  # fmt: skip
    np.testing.assert_array_equal(_vp(policy, _choice(path, branch="0:left"), {}, v=1.5, dt=2.0),
                                  [3.0, 0.0])  # fmt: skip
    np.testing.assert_array_equal(_vp(policy, _choice(path, tid="T2", branch="0:left"), {},
                                      v=1.5, dt=2.0), [0.0, 0.0])  # fmt: skip
    # Not involved for a step (no targets): the next curve starts afresh.
    _vp(policy, None, {"T1": _toward(30.0)})
    np.testing.assert_array_equal(_vp(policy, _choice(path, tid="T2", branch="0:left"), {},
                                      v=1.5, dt=2.0), [0.0, 0.0])  # fmt: skip


def test_virtual_point_stops_at_the_curve_end(small_mapping):
    policy = _policy(small_mapping)
    c = _choice([[0, 0], [4, 0]])
    _vp(policy, c, {}, v=3.0, dt=1.0)
    np.testing.assert_array_equal(_vp(policy, c, {}, v=3.0, dt=1.0), [3.0, 0.0])
    np.testing.assert_array_equal(_vp(policy, c, {}, v=3.0, dt=1.0), [4.0, 0.0])


# --------------------------------------------------------------------------- decide


def _pose(i, p, heading=0.0):
    return UavPose(i, frozen_array(p), heading, 1.5, 40.0, math.radians(90))


def _east(tid, end, speed=5.0, span_s=6.0):
    """A target flying east at ``speed`` whose latest fix (at t = span_s) is ``end``."""
    t = np.arange(0.0, span_s + 0.01, 0.1)
    vel = np.array([speed, 0.0])
    pts = np.asarray(end, dtype=float) + (t[:, None] - span_s) * vel
    return TrackView.from_history(tid, t, pts, np.repeat([vel], len(t), 0))


def _decide(policy, sc, world, uavs, tracks, dt_s=1.0, time_s=6.0, step=30):
    return policy.decide(_snap(sc, world, tracks, uavs, step=step, time_s=time_s, dt_s=dt_s))


OPEN = WorldMap(300, 300, [])


def test_decide_def6_plans_by_hand(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    policy = _policy(small_mapping, use_relay=False)
    # T1 at (70, 100) flying east at 5 m/s; U1 (80, 80) has it in range now, U2 (150, 80)
    # owns its path further on, U3 (280, 290) is out of reach (Fig. 6a).
    uavs = [_pose(1, [80.0, 80.0]), _pose(2, [150.0, 80.0]), _pose(3, [280.0, 290.0])]
    actions = _decide(policy, sc, OPEN, uavs, [_east("T1", [70, 100])], dt_s=2.0, time_s=6.6004)
    info = policy.last_info
    assert (info.step, info.time_s) == (30, 6.6004)
    assert [it.target_id for it in info.intents] == ["T1"]
    ((path,),) = info.paths.values()
    assert list(info.paths) == ["T1"]
    # The trunk line over the 20 s planning horizon, every 0.5 s.
    np.testing.assert_allclose(path.points_m[[0, -1]], [[70, 100], [170, 100]], atol=1e-9)
    plans = info.plans
    assert [p.uav_id for p in plans] == [1, 2, 3]
    assert [p.state for p in plans] == [GREEN, RED, YELLOW]
    assert [p.case for p in plans] == ["e", "e", "a"]
    assert [p.target_id for p in plans] == ["T1", "T1", None]
    # U1's TSIP is the target itself (22.4 m away); U3 heads for where the target's extended
    # line (east to the arena edge, x = 300 at t = 46 s) comes closest to being in range.
    np.testing.assert_allclose(plans[0].virtual_point_m, [70.0, 100.0], atol=1e-9)
    np.testing.assert_allclose(plans[2].virtual_point_m, [300.0, 100.0], atol=1e-9)
    assert plans[1].virtual_point_m[1] == pytest.approx(100.0)
    for p in plans:  # nothing in the way: the first hop is P̃ itself
        np.testing.assert_array_equal(p.aim_m, p.virtual_point_m)
        assert p.safe is True
    # Each aim lies more than 90° off the heading: the full turn limit.
    np.testing.assert_allclose(np.degrees(actions), [90.0, 90.0, -90.0])
    assert [p.action_rad for p in plans] == list(actions)
    assert policy.intent_log == [
        {"step": 30, "time_s": 6.6, "target": "T1", "f": 0.5, "motion": "maintain",
         "eta": 2.0, "h": 6, "dt_p_s": 3.0}
    ]  # fmt: skip
    # Next step (same picture, dt = 2 s): each P̃ moves V dt = 3 m along its curve.
    first_u2 = plans[1].virtual_point_m.copy()
    _decide(policy, sc, OPEN, uavs, [_east("T1", [70, 100])], dt_s=2.0, time_s=8.6)
    plans = policy.last_info.plans
    np.testing.assert_allclose(plans[0].virtual_point_m, [73.0, 100.0], atol=1e-9)
    np.testing.assert_allclose(plans[1].virtual_point_m, first_u2 + [3.0, 0.0], atol=1e-9)
    assert len(policy.intent_log) == 2 and policy.intent_log[1]["time_s"] == 8.6


def test_intent_log_rounds_to_six_places(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    # Speeding up from 5 to 5.3 m/s half-way: f, η and Δt_p have many decimals.
    t = np.arange(0.0, 6.01, 0.1)
    v = np.where(t < 3.5, 5.0, 5.3)
    x = 20 + np.concatenate([[0.0], np.cumsum(v[1:] * 0.1)])
    pts = np.stack([x, np.full(len(t), 100.0)], axis=1)
    vel = np.stack([v, np.zeros(len(t))], axis=1)
    tr = TrackView.from_history("T1", t, pts, vel)
    a = sc.algorithm
    it = estimate_intent(
        "T1", t, pts, vel, OPEN, alpha=a.alpha, beta=a.beta, delta_m=a.delta_m,
        dt_o_s=a.dt_o_s, h_bar=a.h_bar, dt_p_bar_s=a.dt_p_bar_s,
    )  # fmt: skip
    for value in (it.probability, it.eta, it.prediction_window_s):
        assert round(value, 6) != round(value, 7)
    policy = _policy(small_mapping)
    _decide(policy, sc, OPEN, [_pose(1, [20.0, 20.0])], [tr], time_s=12.34567)
    assert policy.intent_log == [
        {"step": 30, "time_s": 12.346, "target": "T1", "f": round(it.probability, 6),
         "motion": it.motion, "eta": round(it.eta, 6), "h": it.samples,
         "dt_p_s": round(it.prediction_window_s, 6)}
    ]  # fmt: skip
    assert it.motion == "trend"


def test_euclidean_partition_splits_the_path_half_way(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    policy = _policy(small_mapping, use_relay=False, use_mda=False)
    uavs = [_pose(1, [80.0, 80.0]), _pose(2, [150.0, 80.0])]
    _decide(policy, sc, OPEN, uavs, [_east("T1", [70, 100])])
    plans = policy.last_info.plans
    # The path's points (every 2.5 m from x = 70) nearer U2 start at x = 117.5 (x = 115 is
    # equidistant and goes to U1); U2 has that point in range in time (38.2 m away).
    assert [p.case for p in plans] == ["e", "e"]
    np.testing.assert_allclose(plans[0].virtual_point_m, [70.0, 100.0], atol=1e-9)
    np.testing.assert_allclose(plans[1].virtual_point_m, [117.5, 100.0], atol=1e-9)


def test_reachable_region_uses_the_intent_window_or_the_base_one(small_mapping):
    # Def. 6 alone: no relay plans, no acquisition (test_acquisition.py).
    sc = scenario_from_mapping(small_mapping, "small")
    # U1 43 m below T1's path: inside r + Δt_p V = 40 + 3.0 * 1.5 = 44.5 (η = 2), outside
    # 40 + 1.5 * 1.5 = 42.25 (Δt̄_p); not sensing the target (red); alone on it (single).
    uavs = [_pose(1, [150.0, 57.0]), _pose(2, [20.0, 290.0])]
    policy = _policy(small_mapping, use_relay=False, use_acquisition=False)
    _decide(policy, sc, OPEN, uavs, [_east("T1", [70, 100])])
    p1, p2 = policy.last_info.plans
    assert (p1.state, p1.case, p1.target_id) == (RED, "single", "T1")
    assert (p2.state, p2.case, p2.target_id) == (YELLOW, "a", None)
    policy = _policy(small_mapping, use_relay=False, use_acquisition=False, use_intent=False)
    _decide(policy, sc, OPEN, uavs, [_east("T1", [70, 100])])
    assert [p.case for p in policy.last_info.plans] == ["a", "a"]
    assert policy.intent_log[0]["h"] == 6  # the log still reports h(η)


def test_no_targets_every_uav_patrols_ahead(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    policy = _policy(small_mapping)
    uavs = [_pose(1, [150.0, 57.0], 0.5), _pose(2, [20.0, 290.0])]
    actions = _decide(policy, sc, OPEN, uavs, [])
    plans = policy.last_info.plans
    assert [(p.state, p.case, p.target_id) for p in plans] == [(YELLOW, "a", None)] * 2
    np.testing.assert_allclose(plans[0].virtual_point_m,
                               [150 + 10 * math.cos(0.5), 57 + 10 * math.sin(0.5)])  # fmt: skip
    np.testing.assert_allclose(plans[1].virtual_point_m, [30.0, 290.0])
    np.testing.assert_array_equal(actions, [0.0, 0.0])
    assert policy.intent_log == [] and policy.last_info.paths == {}
    assert policy.last_info.intents == ()


def test_an_aim_inside_an_obstacle_is_aimed_at_directly(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [[(60, 40), (80, 40), (80, 60), (60, 60)]])
    policy = _policy(small_mapping)
    # 3 m from the obstacle, heading at it: P̃ = 10 m ahead = (67, 50), inside; no route ends
    # there, so the UAV aims at P̃ itself.
    _decide(policy, sc, world, [_pose(1, [57.0, 50.0])], [])
    (p,) = policy.last_info.plans
    np.testing.assert_allclose(p.virtual_point_m, [67.0, 50.0])
    np.testing.assert_allclose(p.aim_m, [67.0, 50.0])


def test_three_targets_each_with_its_own_uav(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    policy = _policy(small_mapping, use_relay=False)
    uavs = [_pose(1, [60.0, 20.0]), _pose(2, [60.0, 140.0]), _pose(3, [60.0, 260.0])]
    tracks = [_east("T1", [70, 30]), _east("T2", [70, 150]), _east("T3", [70, 270])]
    _decide(policy, sc, OPEN, uavs, tracks)
    plans = policy.last_info.plans
    assert [(p.state, p.case, p.target_id) for p in plans] == [
        (GREEN, "single", "T1"), (GREEN, "single", "T2"), (GREEN, "single", "T3")
    ]  # fmt: skip
    for p, y in zip(plans, (30.0, 150.0, 270.0), strict=True):
        np.testing.assert_allclose(p.virtual_point_m, [70.0, y], atol=1e-9)


def test_an_obstacle_between_hides_the_target_and_bends_the_route(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [[(112, 57), (118, 57), (118, 63), (112, 63)]])
    policy = _policy(small_mapping, use_relay=False, use_acquisition=False)
    # T1 30 m east of U1 (inside r = 40) but behind a box: involved, not sensing (red).
    _decide(policy, sc, world, [_pose(1, [100.0, 60.0])], [_east("T1", [130, 60])])
    (p,) = policy.last_info.plans
    assert (p.state, p.case, p.target_id) == (RED, "single", "T1")
    np.testing.assert_allclose(p.virtual_point_m, [130.0, 60.0], atol=1e-9)
    # The aim is the route's first hop round the box, not P̃ behind it.
    pm = policy.planning_map(world, sc.algorithm.d_min_m, sc.algorithm.grid_resolution_m)
    from planner.partition.mda import mda_each_to_point

    route = mda_each_to_point(pm, np.array([[100.0, 60.0]]), np.zeros(1), np.array([[130, 60.0]]))
    np.testing.assert_allclose(p.aim_m, route.first_hop_m[0])
    assert abs(p.aim_m[1] - 60.0) > 5.0


def test_the_trend_window_sets_the_long_line(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    # 16 s north-east then 4 s east at 5 m/s; last fix (96.57, 76.57). Over the last 3 s the
    # track is straight east; U1 at (280, 20) first has it in range in time at t = 26 s
    # (x = 226.57: 77.8 m - 40 <= 1.5 * 26; at t = 25: 81.3 - 40 > 37.5).
    t = np.arange(0.0, 20.01, 0.1)
    ne = np.array([1.0, 1.0]) / math.sqrt(2.0) * 5.0
    east = 20 + 16 * ne + (t[:, None] - 16) * [5.0, 0.0]
    pts = np.where((t < 16)[:, None], 20 + t[:, None] * ne, east)
    vel = np.where((t < 16)[:, None], ne, [5.0, 0.0])
    tr = TrackView.from_history("T1", t, pts, vel)
    policy = _policy(small_mapping, use_relay=False, use_acquisition=False, trend_window_s=3.0)
    _decide(policy, sc, OPEN, [_pose(1, [280.0, 20.0])], [tr], time_s=20.0)
    (p,) = policy.last_info.plans
    assert p.case == "a"
    end = 20 + 16 * ne + [20.0, 0.0]
    np.testing.assert_allclose(p.virtual_point_m, end + [130.0, 0.0], atol=1e-6)


def test_planning_maps_are_kept_per_world(small_mapping):
    policy = _policy(small_mapping)
    w1, w2 = WorldMap(300, 300, []), WorldMap(300, 300, [])
    m1 = policy.planning_map(w1, 5.0, 2.0)
    assert policy.planning_map(w1, 5.0, 2.0) is m1
    assert policy.planning_map(w2, 5.0, 2.0) is not m1


def test_reset_forgets_the_last_step(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    policy = _policy(small_mapping)
    _decide(policy, sc, OPEN, [_pose(1, [80.0, 80.0])], [_east("T1", [70, 100])])
    assert policy.last_info is not None and policy.intent_log
    policy.reset(sc, np.random.default_rng(1))
    assert policy.last_info is None and policy.intent_log == []


def test_following_a_relay_plan_forgets_the_def6_point(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    policy = _policy(small_mapping, use_relay=False)
    uavs = [_pose(1, [80.0, 80.0]), _pose(2, [150.0, 80.0]), _pose(3, [20.0, 290.0])]
    track = [_east("T1", [70, 100])]
    _decide(policy, sc, OPEN, uavs, track, dt_s=2.0)
    assert policy.last_info.plans[0].virtual_point_m.tolist() == [70.0, 100.0]
    policy.use_relay = True
    _decide(policy, sc, OPEN, uavs, track, dt_s=2.0)
    assert policy.last_info.plans[0].case == RELAY
    policy.use_relay = False
    _decide(policy, sc, OPEN, uavs, track, dt_s=2.0)
    # Back on Def. 6: P̃ starts at the curve again, not 3 m on from where it was.
    np.testing.assert_allclose(policy.last_info.plans[0].virtual_point_m, [70.0, 100.0])


def _relay_by_hand(uav_positions, horizon_s, discount_s, closed_loop=False):
    """The relay plans for T1 of :func:`_east` at (70, 100), by planner/tactics/relay.py from
    its future written out: x = 70 + 5 t up to the arena edge (x = 300 at t = 46 s), then held.
    The error: σ = 5 m + 0.3 m/s · t (``fixed``), or with ``closed_loop`` σ² = 1 + (1.5 t)²
    (σ₀ = 1 m from the track's unit covariance; 0.6 · 5 m/s - 1.5 m/s = 1.5 m/s) and the exact
    disc."""
    from planner.predict.spread import disc_probability, edge_probability
    from planner.tactics.relay import plan_aim_m, plan_relay

    t = np.arange(0.0, horizon_s + 1e-9)
    future = np.stack([np.minimum(70 + 5 * t, 300.0), np.full(len(t), 100.0)], axis=1)
    spread = np.sqrt(1.0 + (1.5 * t) ** 2) if closed_loop else 5.0 + 0.3 * t
    probability = disc_probability if closed_loop else edge_probability
    pos = np.asarray(uav_positions, dtype=float)
    plans = plan_relay(
        pos, np.full(len(pos), 1.5), np.full(len(pos), 40.0), [future], [np.array([1.0, 0.0])],
        horizon_s=horizon_s, discount_s=discount_s, spreads_m=spread,
        cover_probability=probability,
    )  # fmt: skip
    return [plan_aim_m(p, q, 10.0) if p.target >= 0 else None for p, q in zip(plans, pos)]


@pytest.mark.parametrize("horizon_s, discount_s", [(60.0, 90.0), (120.0, 5.0)])
def test_relay_plans_use_the_policy_horizon_and_discount(small_mapping, horizon_s, discount_s):
    sc = scenario_from_mapping(small_mapping, "small")
    positions = [[80.0, 80.0], [150.0, 80.0], [20.0, 290.0]]
    policy = _policy(small_mapping, intercept_horizon_s=horizon_s, relay_discount_s=discount_s)
    _decide(policy, sc, OPEN, [_pose(i + 1, p) for i, p in enumerate(positions)],
            [_east("T1", [70, 100])])  # fmt: skip
    expected = _relay_by_hand(positions, horizon_s, discount_s)
    plans = policy.last_info.plans
    assert [p.case == RELAY for p in plans] == [e is not None for e in expected]
    for p, e in zip(plans, expected, strict=True):
        if e is not None:
            np.testing.assert_allclose(p.virtual_point_m, e, atol=1e-9)
    # The horizon and discount change the plans (else this test would show nothing).
    default = _relay_by_hand(positions, 120.0, 90.0)
    assert any(
        (a is None) != (b is None) or (a is not None and not np.allclose(a, b))
        for a, b in zip(expected, default, strict=True)
    )


def _differ(a_aims, b_aims):
    return any(
        (a is None) != (b is None) or (a is not None and not np.allclose(a, b))
        for a, b in zip(a_aims, b_aims, strict=True)
    )


def test_the_closed_loop_error_model_plans_with_its_own_spread(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    positions = [[80.0, 80.0], [150.0, 80.0], [20.0, 290.0], [200.0, 60.0]]
    uavs = [_pose(i + 1, p) for i, p in enumerate(positions)]
    policy = _policy(small_mapping, relay_error="closed-loop")
    _decide(policy, sc, OPEN, uavs, [_east("T1", [70, 100])])
    expected = _relay_by_hand(positions, 120.0, 90.0, closed_loop=True)
    plans = policy.last_info.plans
    assert [p.case == RELAY for p in plans] == [e is not None for e in expected]
    for p, e in zip(plans, expected, strict=True):
        if e is not None:
            np.testing.assert_allclose(p.virtual_point_m, e, atol=1e-9)
    # Not the fixed model's plans (else this test would show nothing).
    assert _differ(expected, _relay_by_hand(positions, 120.0, 90.0))
    with pytest.raises(ValueError, match="relay_error"):
        _decide(_policy(small_mapping, relay_error="closed"), sc, OPEN, uavs,
                [_east("T1", [70, 100])])  # fmt: skip


def test_the_error_model_reaches_every_strategy_based_policy(small_mapping):
    from planner.sim.factory import PolicyOptions, make_policy

    sc = scenario_from_mapping(small_mapping, "small")
    opt = PolicyOptions(relay_error="closed-loop")
    assert make_policy("strategy", sc, opt).relay_error == "closed-loop"
    assert make_policy("route-oracle", sc, opt).relay_error == "closed-loop"
    assert make_policy("lookahead", sc, opt).strategy.relay_error == "closed-loop"
    bases = make_policy("clairvoyant", sc, opt).bases
    assert [getattr(b, "strategy", b).relay_error for b in bases if b.name != "passive"] == [
        "closed-loop"
    ] * 3
    assert make_policy("strategy", sc).relay_error == "fixed"
    # The learned policies fly a strategy of their own, built at reset.
    from planner.learn.nashq import QPolicy

    q = QPolicy(kind="nashq", relay_error="closed-loop")
    q.reset(sc, np.random.default_rng(0))
    assert q._strategy.relay_error == "closed-loop"
    # A wrong name is refused when the policy is made, not at its first decision.
    with pytest.raises(ValueError, match="relay_error must be one of"):
        StrategyPolicy(relay_error="closed")
    with pytest.raises(ValueError, match="relay_error must be one of"):
        make_policy("strategy", sc, PolicyOptions(relay_error="closed"))


def test_keep_held_reaches_every_strategy_based_policy_and_the_command_line(small_mapping):
    from planner.learn.nashq import QPolicy
    from planner.sim.factory import PolicyOptions, make_policy
    from uavtrack.cli import _build_parser

    sc = scenario_from_mapping(small_mapping, "small")
    opt = PolicyOptions(keep_held=True)
    assert make_policy("strategy", sc, opt).keep_held
    assert make_policy("route-oracle", sc, opt).keep_held
    assert make_policy("lookahead", sc, opt).strategy.keep_held
    bases = make_policy("clairvoyant", sc, opt).bases
    assert [getattr(b, "strategy", b).keep_held for b in bases if b.name != "passive"] == [True] * 3
    assert not make_policy("strategy", sc).keep_held
    q = QPolicy(kind="nashq", keep_held=True)
    q.reset(sc, np.random.default_rng(0))
    assert q._strategy.keep_held
    q.keep_held = False  # a switch moved: a new strategy at the next reset
    q.reset(sc, np.random.default_rng(0))
    assert not q._strategy.keep_held
    assert _build_parser().parse_args(["evaluate", "x.yaml", "--keep-held"]).keep_held
    assert not _build_parser().parse_args(["evaluate", "x.yaml"]).keep_held


def test_keep_held_reaches_relay_planning_from_every_policy_and_the_command_line(
    small_mapping, monkeypatch
):
    """What reaches plan_relay: keep_held=True from the strategy, the look-ahead, nashq (its own
    strategy, built at reset) and nashq-joint made with PolicyOptions(keep_held=True), False
    by default; and ``uavtrack evaluate --keep-held`` hands the option to the evaluation."""
    from planner.learn.joint_choice import JointChoicePolicy
    from planner.sim.factory import PolicyOptions, make_policy

    sc = scenario_from_mapping(small_mapping, "small")
    on = PolicyOptions(keep_held=True)
    joint = JointChoicePolicy(q=np.zeros((1, 1)), visits=np.zeros((1, 1), dtype=np.int64))
    for options in (on, PolicyOptions()):
        seen = _relay_keyword_seen(monkeypatch, sc, "keep_held", options)
        assert seen and set(seen) == {options.keep_held}
        assert make_policy("nashq-joint", sc, options, learned=joint).strategy.keep_held is (
            options.keep_held
        )
    for flags, held in ((["--keep-held"], True), ([], False)):
        assert _evaluate_options(monkeypatch, flags).keep_held is held


def _relay_keyword_seen(monkeypatch, sc, keyword, options):
    """The values of plan_relay's ``keyword`` over one decision each of the strategy, the
    look-ahead and nashq (its own strategy, built at reset) made with ``options``."""
    import planner.tactics.strategy_policy as strategy_policy
    from planner.learn.nashq import QPolicy
    from planner.sim.factory import make_policy

    seen = []
    real = strategy_policy.plan_relay

    def spy(*args, **kwargs):
        seen.append(kwargs.get(keyword))
        return real(*args, **kwargs)

    monkeypatch.setattr(strategy_policy, "plan_relay", spy)
    uavs = [_pose(1, [80.0, 80.0]), _pose(2, [150.0, 80.0])]
    tracks = [_east("T1", [70, 100])]
    policies = [
        make_policy("strategy", sc, options),
        make_policy("lookahead", sc, options),
        make_policy("nashq", sc, options, learned=QPolicy(kind="nashq", general=True)),
    ]
    for policy in policies:
        policy.reset(sc, np.random.default_rng(0))
        _decide(policy, sc, OPEN, uavs, tracks)
    return seen


def _evaluate_options(monkeypatch, flags):
    """The PolicyOptions that ``uavtrack evaluate`` hands to the evaluation for ``flags``
    (scenario 1, seed 0; the evaluation itself is stopped before it runs)."""
    from uavtrack import cli

    passed = {}

    class Stop(Exception):
        pass

    def evaluate(*args, **kwargs):
        passed.update(kwargs)
        raise Stop

    monkeypatch.setattr("uavtrack.evaluate.evaluate", evaluate)
    config = str(Path(__file__).resolve().parents[1] / "configs" / "scenario1.yaml")
    with pytest.raises(Stop):
        cli.main(["evaluate", config, *flags, "--seeds", "0", "--quiet"])
    return passed["options"]


def test_the_command_line_offers_the_error_models_the_planner_has():
    from planner.tactics.strategy_policy import RELAY_ERRORS
    from uavtrack.cli import _build_parser

    args = _build_parser().parse_args(["evaluate", "x.yaml", "--relay-error", "closed-loop"])
    assert args.relay_error == "closed-loop"
    evaluate = next(
        a for a in _build_parser()._subparsers._group_actions[0].choices["evaluate"]._actions
        if a.dest == "relay_error"
    )  # fmt: skip
    assert tuple(evaluate.choices) == RELAY_ERRORS and evaluate.default == RELAY_ERRORS[0]


def test_decide_remembers_which_side_of_an_obstacle_the_target_took(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 120, [[(140, 50), (160, 50), (160, 70), (140, 70)]])
    policy = _policy(small_mapping, use_relay=False)
    uavs = [_pose(1, [60.0, 20.0])]
    approach = [_east("T1", [60, 58])]
    _decide(policy, sc, world, uavs, approach)
    left, right = policy.last_info.paths["T1"]
    assert (left.branch, right.branch) == ("0:left", "0:right")
    # U1 owns both branches, never more than 2r apart: it tracks their middle (Fig. 6c).
    assert policy.last_info.plans[0].case == "c"
    prior = np.array([left.probability, right.probability])
    # The first branch is watched: from its start, along its start-to-end direction.
    pend = policy._pending["T1"]
    chord = left.points_m[-1] - left.points_m[0]
    assert pend.obstacle == 0
    np.testing.assert_array_equal(pend.origin_m, left.points_m[0])
    np.testing.assert_allclose(pend.direction, chord / np.linalg.norm(chord))
    # A later step with the track already past the box on its left (y = 75): one count on
    # the left; nothing is watched any more (no obstacle ahead).
    _decide(policy, sc, world, uavs, [_east("T1", [155, 75])])
    assert policy._memory.counts == {("T1", 0): [1, 0]}
    assert policy._pending == {}
    # The next approach weighs the branches by eq. (6): (n + prior) / (n.sum() + 1).
    _decide(policy, sc, world, uavs, approach)
    probs = [p.probability for p in policy.last_info.paths["T1"]]
    np.testing.assert_allclose(probs, (np.array([1.0, 0.0]) + prior) / 2.0)


@pytest.mark.parametrize("use_intent, count", [(True, 6), (False, 12)])
def test_decide_predicts_over_h_eta_samples_or_h_bar(small_mapping, use_intent, count):
    sc = scenario_from_mapping(small_mapping, "small")
    tr = _arc_track()
    policy = _policy(small_mapping, use_relay=False, use_intent=use_intent)
    _decide(policy, sc, OPEN, [_pose(1, [20.0, 20.0])], [tr])
    ((path,),) = policy.last_info.paths.values()
    (ref,) = _by_hand_paths(tr, OPEN, sc.algorithm, count, 40.0, 20.0)
    np.testing.assert_allclose(path.points_m, ref.points_m, atol=1e-9)


def test_planning_maps_are_kept_over_resets_by_world_d_min_and_resolution(small_mapping):
    """A planning map depends on the world, d_min and the resolution alone: kept when the policy
    is reset for another run (every training cycle, also of another scenario), a new one for
    another d_min or resolution; the run's own state (virtual points, branch memory) is
    cleared at every reset."""
    from planner.tactics.strategy_policy import MAPS_KEPT

    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap.from_scenario(sc)
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    first = policy.planning_map(world, sc.algorithm.d_min_m, 1.0)
    policy._virtual[1] = ("T1", "trunk", np.zeros(2))
    memory = policy._memory
    policy.reset(sc, np.random.default_rng(1))
    assert policy.planning_map(world, sc.algorithm.d_min_m, 1.0) is first
    assert policy._virtual == {} and policy._memory is not memory
    # Another scenario object: the same world's map is still the same map.
    other = scenario_from_mapping(small_mapping, "small")
    policy.reset(other, np.random.default_rng(0))
    assert policy.planning_map(world, sc.algorithm.d_min_m, 1.0) is first
    # Another d_min or another resolution: another map.
    wider = policy.planning_map(world, sc.algorithm.d_min_m + 2.0, 1.0)
    finer = policy.planning_map(world, sc.algorithm.d_min_m, 0.5)
    assert wider is not first and finer is not first and wider.d_min_m == sc.algorithm.d_min_m + 2
    assert finer.resolution_m == 0.5
    # The kept maps are bounded: beyond MAPS_KEPT a reset drops the oldest first.
    worlds = [WorldMap.from_scenario(other) for _ in range(MAPS_KEPT)]
    made = [policy.planning_map(w, other.algorithm.d_min_m, 1.0) for w in worlds]
    assert len(policy._maps) == MAPS_KEPT + 3
    policy.reset(other, np.random.default_rng(0))
    assert list(policy._maps.values()) == made
    assert policy.planning_map(world, sc.algorithm.d_min_m, 1.0) is not first


def test_up_to_maps_kept_worlds_survive_a_reset(small_mapping):
    """The bound is on more than MAPS_KEPT worlds: exactly MAPS_KEPT are still kept."""
    from planner.tactics.strategy_policy import MAPS_KEPT

    sc = scenario_from_mapping(small_mapping, "small")
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    worlds = [WorldMap.from_scenario(sc) for _ in range(MAPS_KEPT)]
    maps = [policy.planning_map(w, sc.algorithm.d_min_m, 1.0) for w in worlds]
    policy.reset(sc, np.random.default_rng(0))
    assert len(policy._maps) == MAPS_KEPT
    assert all(policy.planning_map(w, sc.algorithm.d_min_m, 1.0) is m for w, m in zip(worlds, maps))


def test_the_kept_maps_drop_the_least_recently_used_first(small_mapping):
    from planner.tactics.strategy_policy import MAPS_KEPT

    sc = scenario_from_mapping(small_mapping, "small")
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    worlds = [WorldMap.from_scenario(sc) for _ in range(MAPS_KEPT + 1)]
    maps = [policy.planning_map(w, sc.algorithm.d_min_m, 1.0) for w in worlds]
    assert policy.planning_map(worlds[0], sc.algorithm.d_min_m, 1.0) is maps[0]  # used again
    policy.reset(sc, np.random.default_rng(0))
    kept = list(policy._maps.values())
    assert len(kept) == MAPS_KEPT and maps[1] not in kept and kept[-1] is maps[0]


def test_relay_needs_spare_reaches_relay_planning_from_every_policy(small_mapping, monkeypatch):
    """What reaches plan_relay as ``needs_spare``: True from the strategy, the look-ahead and
    nashq (its own strategy) made with PolicyOptions(relay_needs_spare=True) or the sweep's
    ``strategy:relay_needs_spare=true``; False by default."""
    from planner.sim.factory import PolicyOptions
    from planner.sim.policy_spec import parse_policy_spec

    sc = scenario_from_mapping(small_mapping, "small")
    spec = parse_policy_spec("strategy:relay_needs_spare=true")
    for options in (PolicyOptions(relay_needs_spare=True), spec.options(PolicyOptions()),
                    PolicyOptions()):  # fmt: skip
        seen = _relay_keyword_seen(monkeypatch, sc, "needs_spare", options)
        assert len(seen) >= 3 and set(seen) == {options.relay_needs_spare}
    assert spec.options(PolicyOptions()).relay_needs_spare


def test_uavtrack_evaluate_hands_relay_needs_spare_to_the_evaluation(monkeypatch):
    for flags, spare in ((["--relay-needs-spare"], True), ([], False)):
        options = _evaluate_options(monkeypatch, flags)
        assert options.relay_needs_spare is spare
        assert options.keep_held is False


def test_the_strategy_switches_are_fields_of_everything_that_hands_them_on():
    """STRATEGY_SWITCHES names fields of the strategy, of PolicyOptions and of QPolicy, each
    with the same default, so make_policy and QPolicy can hand every one on by name."""
    from dataclasses import fields

    from planner.learn.nashq import QPolicy
    from planner.sim.factory import PolicyOptions
    from planner.tactics.strategy_policy import STRATEGY_SWITCHES

    defaults = [{f.name: f.default for f in fields(c)} for c in (StrategyPolicy, PolicyOptions,
                                                                  QPolicy)]  # fmt: skip
    for k in STRATEGY_SWITCHES:
        assert defaults[0][k] == defaults[1][k] == defaults[2][k], k
    assert set(STRATEGY_SWITCHES) >= {"use_relay", "keep_held", "relay_needs_spare"}
