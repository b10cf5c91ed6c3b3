"""Relay planning (planner/relay.py): plans by hand, Theorem 1 / Fig. 1b, the greedy union."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.geometry import WorldMap
from planner.relay import plan_aim_m, plan_positions, plan_relay, predicted_positions
from planner.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.strategy_policy import GREEN, RED, RELAY, YELLOW, StrategyPolicy

EAST = np.array([1.0, 0.0])


def _eastbound(start_x: float = 0.0, speed: float = 2.0, horizon: float = 120.0) -> np.ndarray:
    """A target on y = 0 running east at ``speed`` from ``start_x``, on the 1 s plan grid."""
    pts = np.array([[start_x, 0.0], [start_x + speed * horizon, 0.0]])
    return predicted_positions(pts, np.array([0.0, horizon]), horizon, 1.0)


def _window(a: float, b: float, tw: float = 60.0) -> float:
    """∫_a^b exp(-t / T_w) dt: the discounted length of a covered interval."""
    return tw * (math.exp(-a / tw) - math.exp(-b / tw))


def test_predicted_positions_interpolate_then_hold():
    out = predicted_positions(np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([0.0, 5.0]), 8.0, 1.0)
    assert out[:, 0].tolist() == [0, 2, 4, 6, 8, 10, 10, 10, 10]
    assert np.all(out[:, 1] == 0)


def test_plan_positions_by_hand():
    # From (0, 0) at 1 m/s to (3, 4): 5 s; then east.
    pos, tau = plan_positions(
        np.zeros(2), 1.0, np.array([[3.0, 4.0]]), EAST[None], np.array([0.0, 2.5, 5.0, 7.0])
    )
    assert tau.tolist() == pytest.approx([5.0])
    np.testing.assert_allclose(pos[0], [[0, 0], [1.5, 2.0], [3, 4], [5, 4]])


def test_ahead_of_a_faster_target_the_uav_meets_it_then_flies_along():
    """Fig. 1b / Theorem 1: a UAV 100 m ahead of a target twice as fast.

    r = 50 m, 0.85 r = 42.5 m, V = 1, v = 2, T_w = 60 s. By hand:
    * head-on (fly at the target): covered from (100 - 42.5) / 3 = 19.2 s until the target is
      42.5 m behind, 33.3 + 42.5 / 3 = 47.5 s: 16.4 discounted seconds;
    * fly along now: the gap 100 - t is within 42.5 m for t in [57.5, 120]: 14.9;
    * meet at t_m = 40 s (the point (80, 0), reached at 20 s) then fly east: covered from 19.2 s
      until the target leads by 42.5 m, t = 102.5 s: 32.7, the best meeting time on the 4 s grid.
    """
    head_on, along = _window(19.17, 47.5), _window(57.5, 120.0)
    assert head_on == pytest.approx(16.4, abs=0.1) and along == pytest.approx(14.9, abs=0.1)
    (plan,) = plan_relay(
        np.array([[100.0, 0.0]]), np.array([1.0]), np.array([50.0]), [_eastbound()], [EAST]
    )
    assert plan.target == 0
    assert plan.meeting_time_s == pytest.approx(40.0)
    assert plan.meeting_point_m.tolist() == pytest.approx([80.0, 0.0])
    assert plan.arrival_s == pytest.approx(20.0)
    assert plan.gain_s == pytest.approx(_window(19.17, 102.5), abs=1.0)  # 1 s grid
    assert plan.gain_s > 1.9 * head_on
    # It steers for the meeting point first, then ahead along the target's direction.
    assert plan_aim_m(plan, np.array([100.0, 0.0]), 10.0).tolist() == [80.0, 0.0]
    assert plan_aim_m(plan, np.array([81.0, 0.0]), 10.0).tolist() == [91.0, 0.0]


def test_the_team_covers_the_union_and_a_hopeless_uav_adds_nothing():
    # A starts beside the target (it meets the target's line 40 m on, then flies along); B
    # waits 150 m ahead for later; C is 200 m behind a faster target and can never have it in
    # range.
    pos = np.array([[0.0, -10.0], [150.0, 0.0], [-200.0, 0.0]])
    plans = plan_relay(pos, np.ones(3), np.full(3, 50.0), [_eastbound()], [EAST])
    a, b, c = plans
    assert a.target == 0 and b.target == 0 and c.target == -1
    assert a.gain_s > 0 and b.gain_s > 0 and c.gain_s == 0.0
    # B is planned round A: it meets the target later than A does, and adds less than it would
    # alone (24.6 discounted s), since A already covers the first part.
    assert (a.meeting_time_s, b.meeting_time_s) == (20.0, 56.0)
    assert a.meeting_point_m.tolist() == [40.0, 0.0] and b.meeting_point_m.tolist() == [112.0, 0.0]
    alone_b = plan_relay(pos[1:2], np.ones(1), np.full(1, 50.0), [_eastbound()], [EAST])[0]
    assert alone_b.gain_s == pytest.approx(24.6, abs=0.05)
    assert b.gain_s == pytest.approx(21.4, abs=0.05)
    # Every plan's gain together is the discounted union, at most the whole horizon's weight.
    assert a.gain_s + b.gain_s <= _window(0.0, 121.0) + 1e-6


def test_no_targets_gives_no_plans_with_value():
    plans = plan_relay(np.array([[1.0, 2.0]]), np.ones(1), np.full(1, 50.0), [], [])
    assert plans[0].target == -1 and plans[0].meeting_point_m.tolist() == [1.0, 2.0]


def test_strategy_policy_uses_relay_plans(small_mapping):
    sc = scenario_from_mapping(small_mapping, "small")
    world = WorldMap(300, 300, [])
    pose = lambda i, p: UavPose(i, frozen_array(p), 0.0, 1.5, 40.0, math.radians(90))  # noqa: E731
    uavs = [pose(1, [80.0, 80.0]), pose(2, [150.0, 80.0]), pose(3, [280.0, 290.0])]
    t = np.arange(0.0, 6.01, 0.1)
    vel = np.array([5.0, 0.0])
    track = TrackView.from_history(
        "T1", t, np.array([70.0, 100.0]) + (t[:, None] - 6.0) * vel, np.repeat([vel], len(t), 0)
    )
    snap = Snapshot(30, 6.0, 1.0, (track,), tuple(uavs), world, sc.algorithm)
    policy = StrategyPolicy()
    policy.reset(sc, np.random.default_rng(0))
    actions = policy.decide(snap)
    plans = policy.last_info.plans
    # U1 and U2 can have the target in range within the horizon; U3, 200 m off the line where
    # the target reaches the arena's edge in 46 s, cannot: it stays with Def. 6 (not involved).
    assert [p.case for p in plans] == [RELAY, RELAY, "a"]
    assert [p.target_id for p in plans] == ["T1", "T1", None]
    assert [p.state for p in plans] == [GREEN, RED, YELLOW]
    # They steer by their plans: U1 for 10 m ahead on the target's line, U2 for its meeting
    # point 80 m farther east (Def. 6 alone would turn both 90° toward the line).
    np.testing.assert_allclose(plans[0].virtual_point_m, [110.0, 100.0])
    np.testing.assert_allclose(plans[1].virtual_point_m, [230.0, 100.0])
    np.testing.assert_allclose(np.degrees(actions), [30.0, 15.0, -90.0], atol=1e-9)


def test_remaining_route_starts_at_the_nearest_point():
    from planner.route_oracle import remaining_route_m

    route = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    rest = remaining_route_m(route, np.array([4.0, 1.0]))
    np.testing.assert_allclose(rest, [[4, 1], [4, 0], [10, 0], [10, 10]])
    # Past the corner, nearest to the second leg.
    rest = remaining_route_m(route, np.array([11.0, 6.0]))
    np.testing.assert_allclose(rest, [[11, 6], [10, 6], [10, 10]])
