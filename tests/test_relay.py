"""Relay planning (planner/tactics/relay.py): plans by hand, Theorem 1 / Fig. 1b, the greedy union."""

import math

import numpy as np
import pytest
from conftest import rice_disc_probability

from planner.config import scenario_from_mapping
from planner.predict.spread import disc_probability
from planner.world.geometry import WorldMap
from planner.tactics.relay import plan_aim_m, plan_positions, plan_relay, predicted_positions
from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.tactics.strategy_policy import GREEN, RED, RELAY, YELLOW, StrategyPolicy

EAST = np.array([1.0, 0.0])


def _eastbound(start_x: float = 0.0, speed: float = 2.0, horizon: float = 120.0) -> np.ndarray:
    """A target on y = 0 running east at ``speed`` from ``start_x``, on the 1 s plan grid."""
    pts = np.array([[start_x, 0.0], [start_x + speed * horizon, 0.0]])
    return predicted_positions(pts, np.array([0.0, horizon]), horizon, 1.0)


#: A hard disc: no prediction error (σ ≈ 0), so a plan covers t exactly when within the radius.
HARD = {"discount_s": 60.0}
#: The discount time and the prediction error σ(t) = 5 m + 0.3 m/s · t of the hand computations
#: below (any σ(t) will do for them: the policies' own is planner/predict/spread.py's).
T60 = {"discount_s": 60.0, "spreads_m": 5.0 + 0.3 * np.arange(121.0)}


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


def test_plan_positions_are_the_formula_to_the_last_bit():
    # p + (V·min(t, τ))·u_meet + (V·max(t − τ, 0))·along, evaluated left to right as written,
    # element by element in plain Python floats: the batched arrays must give the same bits
    # (one UAV at a time, and U UAVs with K plans each), and τ = |meeting − p| / V.
    rng = np.random.default_rng(11)
    grid = np.arange(0.0, 120.0 + 1e-9, 1.0)
    p = rng.uniform(0.0, 300.0, (3, 2))
    speed = rng.uniform(0.5, 2.5, 3)
    meet = p[:, None, :] + rng.uniform(-60.0, 60.0, (3, 4, 2))  # met within the grid
    meet[0, 1] = p[0]  # a meeting point where the UAV already is
    along = rng.normal(size=(4, 2))
    pos, tau = plan_positions(p, speed, meet, along, grid)
    for i in range(3):
        alone, tau_i = plan_positions(p[i], float(speed[i]), meet[i], along, grid)
        assert np.array_equal(alone, pos[i]) and np.array_equal(tau_i, tau[i])
        for k in range(4):
            dx, dy = float(meet[i, k, 0] - p[i, 0]), float(meet[i, k, 1] - p[i, 1])
            dist = math.sqrt(dx * dx + dy * dy)
            assert tau[i, k] == dist / speed[i]
            ux, uy = (dx / dist, dy / dist) if dist > 1e-9 else (0.0, 0.0)
            for j, t in enumerate(grid.tolist()):
                fly = float(speed[i]) * min(t, float(tau[i, k]))
                drift = float(speed[i]) * max(t - float(tau[i, k]), 0.0)
                x = float(p[i, 0]) + fly * ux + drift * float(along[k, 0])
                y = float(p[i, 1]) + fly * uy + drift * float(along[k, 1])
                assert (pos[i, k, j, 0], pos[i, k, j, 1]) == (x, y), (i, k, j)


def test_ahead_of_a_faster_target_the_uav_meets_it_then_flies_along():
    """Fig. 1b / Theorem 1: a UAV 100 m ahead of a target twice as fast.

    A hard disc of 42.5 m (no prediction error), V = 1, v = 2, T_w = 60 s. By hand:
    * head-on (fly at the target): covered from (100 - 42.5) / 3 = 19.2 s until the target is
      42.5 m behind, 33.3 + 42.5 / 3 = 47.5 s: 16.4 discounted seconds;
    * fly along now: the gap 100 - t is within 42.5 m for t in [57.5, 120]: 14.9;
    * meet at t_m = 40 s (the point (80, 0), reached at 20 s) then fly east: covered from 19.2 s
      until the target leads by 42.5 m, t = 102.5 s: 32.7, the best meeting time on the 4 s grid.
    """
    head_on, along = _window(19.17, 47.5), _window(57.5, 120.0)
    assert head_on == pytest.approx(16.4, abs=0.1) and along == pytest.approx(14.9, abs=0.1)
    (plan,) = plan_relay(
        np.array([[100.0, 0.0]]), np.array([1.0]), np.array([42.5]), [_eastbound()], [EAST], **HARD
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
    plans = plan_relay(pos, np.ones(3), np.full(3, 42.5), [_eastbound()], [EAST], **HARD)
    a, b, c = plans
    assert a.target == 0 and b.target == 0 and c.target == -1
    assert a.gain_s > 0 and b.gain_s > 0 and c.gain_s == 0.0
    # B is planned round A: it meets the target later than A does, and adds less than it would
    # alone (24.6 discounted s), since A already covers the first part.
    assert (a.meeting_time_s, b.meeting_time_s) == (20.0, 56.0)
    assert a.meeting_point_m.tolist() == [40.0, 0.0] and b.meeting_point_m.tolist() == [112.0, 0.0]
    alone_b = plan_relay(pos[1:2], np.ones(1), np.full(1, 42.5), [_eastbound()], [EAST], **HARD)[0]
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
    uavs = [pose(1, [80.0, 80.0]), pose(2, [150.0, 80.0]), pose(3, [20.0, 290.0])]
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
    # U1 and U2 can have the target in range within the horizon; U3, 190 m off the target's
    # line and behind it, cannot: it stays with Def. 6 (not involved).
    assert [p.case for p in plans] == [RELAY, RELAY, "a"]
    assert [p.target_id for p in plans] == ["T1", "T1", None]
    assert [p.state for p in plans] == [GREEN, RED, YELLOW]
    # They steer by their plans: U1 for its meeting point 80 m on along the target's line
    # (t_m = 16 s), U2 for one 140 m on (t_m = 28 s, where U1's cover fades); Def. 6 alone
    # would turn both 90° toward the line. U3 heads for where it comes closest to having the
    # target in range.
    np.testing.assert_allclose(plans[0].virtual_point_m, [150.0, 100.0])
    np.testing.assert_allclose(plans[1].virtual_point_m, [210.0, 100.0])
    np.testing.assert_allclose(np.degrees(actions), [15.0, 15.0, -75.0], atol=1e-9)


def _east_at(t: float) -> tuple[float, float]:
    """The target of :func:`_eastbound` at time t: 2 m/s east from the origin."""
    return (2.0 * t, 0.0)


def _cover_at(t, uav_m, meet_m, speed=1.0, radius=50.0, sig0=5.0, sig1=0.3, exact=False):
    """One plan's cover probability at one instant, by hand: the UAV flies straight to
    ``meet_m`` at ``speed``, then east; with σ = σ₀ + σ̇ t, p = Φ((r - gap) / σ) (the default
    model), or with ``exact`` the chance that the target, its place P(t) plus a Gaussian error
    of σ per axis, is within r."""
    ux, uy = uav_m
    dist = math.hypot(meet_m[0] - ux, meet_m[1] - uy)
    tau = dist / speed
    dx, dy = ((meet_m[0] - ux) / dist, (meet_m[1] - uy) / dist) if dist > 0 else (0.0, 0.0)
    before, after = min(t, tau), max(t - tau, 0.0)
    px = ux + speed * (before * dx + after)
    py = uy + speed * before * dy
    tx, ty = _east_at(t)
    gap = math.hypot(px - tx, py - ty)
    if exact:
        return rice_disc_probability(radius, gap, sig0 + sig1 * t)
    return 0.5 * (1.0 + math.erf((radius - gap) / ((sig0 + sig1 * t) * math.sqrt(2.0))))


def _expected_cover(uav_m, meet_m, miss_at=lambda t: 1.0, **kw):
    """Σ_t exp(-t / 60) p(t) miss(t) over t = 0, 1, ..., 120, one scalar at a time."""
    return sum(
        math.exp(-t / 60.0) * _cover_at(t, uav_m, meet_m, **kw) * miss_at(t) for t in range(121)
    )


def _meeting_point(plan, uav_m):
    return _east_at(plan.meeting_time_s) if plan.meeting_time_s > 0 else uav_m


def test_expected_cover_matches_a_scalar_reference_and_is_the_best_meeting():
    """With prediction error, a plan's gain is Σ w Φ((r - gap) / σ(t)) (a scalar loop here), and
    the planner picks the meeting time whose gain is largest."""
    uav = (100.0, 0.0)
    (plan,) = plan_relay(
        np.array([uav]), np.ones(1), np.full(1, 50.0), [_eastbound()], [EAST], **T60
    )
    options = {float(tm): _expected_cover(uav, _east_at(tm)) for tm in range(4, 121, 4)}
    options[0.0] = max(_expected_cover(uav, uav), _expected_cover(uav, _east_at(0)))
    best = max(options, key=options.__getitem__)
    assert plan.meeting_time_s == best
    assert plan.gain_s == pytest.approx(options[best], rel=1e-9)
    assert best == 40.0  # as on the hard disc of the test above
    # The error model discounts the far future: the same plan is worth less on a hard disc.
    assert plan.gain_s < _expected_cover(uav, _east_at(best), sig0=1e-9, sig1=0.0)


def test_a_second_uav_on_the_same_stretch_adds_the_doubtful_part():
    """Two UAVs at one place: the second's gain is Σ w p₂ (1 - p₁) for its own best plan given
    the first's; with the error model the same meeting as the first's adds 4.4 s.

    On a hard 50 m disc, by hand: the first meets at (80, 0) (t_m = 40 s, there at 20 s) and
    covers 100 - 3t <= 50 and |t - 60| <= 50, t = 17 ... 110 (at 110 the gap is exactly r: the
    limit σ -> 0 gives p = 1/2). The second's best is t_m = 44 s, (88, 0), then |t - 76| <= 50:
    it adds t = 111 ... 120 and the other half of t = 110, Σ e^(-t/60) = 1.460 + 0.080."""
    uav = (100.0, 0.0)
    pos = np.array([uav, uav])
    first, second = plan_relay(pos, np.ones(2), np.full(2, 50.0), [_eastbound()], [EAST], **T60)
    assert second.target == 0 and 0.5 < second.gain_s < first.gain_s
    m1, m2 = _meeting_point(first, uav), _meeting_point(second, uav)

    def miss(t):
        return 1.0 - _cover_at(t, uav, m1)

    assert second.gain_s == pytest.approx(_expected_cover(uav, m2, miss_at=miss), rel=1e-9)
    assert (first.meeting_time_s, second.meeting_time_s) == (40.0, 40.0)
    assert second.gain_s == pytest.approx(4.38, abs=0.01)
    hard = plan_relay(pos, np.ones(2), np.full(2, 50.0), [_eastbound()], [EAST], **HARD)
    by_hand = sum(math.exp(-t / 60.0) for t in range(111, 121)) + 0.5 * math.exp(-110 / 60.0)
    assert hard[1].meeting_time_s == 44.0 and hard[1].gain_s == pytest.approx(by_hand, rel=1e-9)


def test_remaining_route_starts_at_the_nearest_point():
    from planner.sim.route_oracle import remaining_route_m

    route = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    rest = remaining_route_m(route, np.array([4.0, 1.0]))
    np.testing.assert_allclose(rest, [[4, 1], [4, 0], [10, 0], [10, 10]])
    # Past the corner, nearest to the second leg.
    rest = remaining_route_m(route, np.array([11.0, 6.0]))
    np.testing.assert_allclose(rest, [[11, 6], [10, 6], [10, 10]])


def test_predicted_positions_grid_includes_the_horizon_and_holds_a_single_point():
    out = predicted_positions(np.array([[3.0, 4.0]]), np.array([0.0]), 3.0, 1.0)
    assert out.tolist() == [[3.0, 4.0]] * 4  # t = 0, 1, 2, 3
    out = predicted_positions(np.array([[0.0, 0.0], [0.0, 8.0]]), np.array([0.0, 4.0]), 2.0, 0.5)
    assert out[:, 1].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0] and np.all(out[:, 0] == 0)


def test_plan_positions_at_the_meeting_point_flies_along_at_once():
    pos, tau = plan_positions(
        np.array([2.0, 3.0]), 2.0, np.array([[2.0, 3.0], [2.0, 7.0]]),
        np.array([EAST, [0.0, 1.0]]), np.array([0.0, 1.0, 3.0]),
    )  # fmt: skip
    assert tau.tolist() == [0.0, 2.0]
    np.testing.assert_allclose(pos[0], [[2, 3], [4, 3], [8, 3]])  # along east from t = 0
    np.testing.assert_allclose(pos[1], [[2, 3], [2, 5], [2, 9]])  # north 4 m by t = 2, on north


def test_plan_aim_at_the_lead_distance_and_without_a_direction():
    from planner.tactics.relay import RelayPlan

    north = np.array([0.0, 1.0])
    plan = RelayPlan(0, 8.0, np.array([10.0, 0.0]), 5.0, north, 3.0)
    # 10 m from the meeting point with lead 10: there (not beyond lead_m): steer 10 m north.
    assert plan_aim_m(plan, np.array([0.0, 0.0]), 10.0).tolist() == [0.0, 10.0]
    # With lead 9.99 it is still 0.01 m too far: the meeting point.
    assert plan_aim_m(plan, np.array([0.0, 0.0]), 9.99).tolist() == [10.0, 0.0]
    assert plan_aim_m(plan, np.array([1.0, 0.0]), 10.0).tolist() == [1.0, 10.0]
    # Integer meeting points still give float aims.
    ints = RelayPlan(0, 8.0, np.array([10, 0]), 5.0, north, 3.0)
    aim = plan_aim_m(ints, np.array([50, 0]), 10.0)
    assert aim.dtype == np.float64 and aim.tolist() == [10.0, 0.0]
    aim = plan_aim_m(RelayPlan(0, 0.0, np.array([10, 0]), 0.0, np.zeros(2), 3.0), np.zeros(2), 50)
    assert aim.dtype == np.float64 and aim.tolist() == [10.0, 0.0]
    still = RelayPlan(0, 0.0, np.array([10.0, 0.0]), 0.0, np.zeros(2), 3.0)
    assert plan_aim_m(still, np.array([5.0, 0.0]), 10.0).tolist() == [10.0, 0.0]


def test_min_gain_threshold_and_no_uavs():
    # One UAV beside the target's start, hard disc: its best gain G; min_gain_s just above
    # G leaves it without a plan, exactly G keeps the plan.
    (plan,) = plan_relay(
        np.array([[0.0, -10.0]]), np.ones(1), np.full(1, 42.5), [_eastbound()], [EAST], **HARD
    )
    assert plan.target == 0 and plan.gain_s > 0.5
    kw = dict(HARD)
    (same,) = plan_relay(np.array([[0.0, -10.0]]), np.ones(1), np.full(1, 42.5), [_eastbound()],
                         [EAST], min_gain_s=plan.gain_s, **kw)  # fmt: skip
    assert same.target == 0 and same.gain_s == plan.gain_s
    (none,) = plan_relay(np.array([[0.0, -10.0]]), np.ones(1), np.full(1, 42.5), [_eastbound()],
                         [EAST], min_gain_s=plan.gain_s + 1e-6, **kw)  # fmt: skip
    assert none.target == -1 and none.gain_s == 0.0 and none.arrival_s == 0.0
    assert none.meeting_time_s == 0.0 and none.along.tolist() == [0.0, 0.0]
    assert none.meeting_point_m.tolist() == [0.0, -10.0]
    assert plan_relay(np.zeros((0, 2)), np.ones(0), np.ones(0), [_eastbound()], [EAST]) == []


def test_a_uav_beside_a_target_as_fast_as_itself_covers_the_whole_horizon():
    """Theorem 1 with v = V: a UAV 5 m beside the target keeps it in a hard 42.5 m disc over
    the whole horizon, whether it flies along now or first meets the target's current point
    (0, 0) (5 s away: the gap never exceeds 5 m); the tie goes to the first option, t_m = 0."""
    fut = _eastbound(speed=1.0)
    (plan,) = plan_relay(np.array([[0.0, 5.0]]), np.ones(1), np.full(1, 42.5), [fut], [EAST],
                         **HARD)  # fmt: skip
    assert plan.meeting_time_s == 0.0 and plan.arrival_s == pytest.approx(5.0)
    assert plan.meeting_point_m.tolist() == [0.0, 0.0]
    assert plan.along.tolist() == [1.0, 0.0]
    # Covered the whole horizon: Σ_{t=0}^{120} exp(-t / 60) (weight x step 1 s).
    assert plan.gain_s == pytest.approx(sum(math.exp(-t / 60.0) for t in range(121)), rel=1e-12)


def test_step_and_meeting_grid_scale_the_gain():
    """w(t) = exp(-t / T_w) x step: on a 2 s grid each covered sample counts 2 s."""
    fut = predicted_positions(np.array([[0.0, 0.0], [120.0, 0.0]]), np.array([0.0, 120.0]),
                              120.0, 2.0)  # fmt: skip
    (plan,) = plan_relay(np.array([[0.0, 5.0]]), np.ones(1), np.full(1, 42.5), [fut], [EAST],
                         step_s=2.0, **HARD)  # fmt: skip
    assert plan.gain_s == pytest.approx(
        sum(2.0 * math.exp(-t / 60.0) for t in range(0, 121, 2)), rel=1e-12
    )
    # Meeting times on an 8 s grid only: the ahead-of-target case of Fig. 1b meets at 40 s.
    (plan,) = plan_relay(np.array([[100.0, 0.0]]), np.ones(1), np.full(1, 42.5), [_eastbound()],
                         [EAST], meeting_step_s=8.0, **HARD)  # fmt: skip
    assert plan.meeting_time_s == 40.0
    (plan,) = plan_relay(np.array([[100.0, 0.0]]), np.ones(1), np.full(1, 42.5), [_eastbound()],
                         [EAST], meeting_step_s=12.0, **HARD)  # fmt: skip
    assert plan.meeting_time_s in (36.0, 48.0)


def test_meeting_times_follow_the_plan_grid():
    """Meeting times are grid times: t_m / step_s rounded; one past the grid's end is dropped.

    Fig. 1b on a 2 s grid: the best meeting is still t_m = 40 s (grid index 20)."""
    fut = predicted_positions(np.array([[0.0, 0.0], [240.0, 0.0]]), np.array([0.0, 120.0]),
                              120.0, 2.0)  # fmt: skip
    (plan,) = plan_relay(np.array([[100.0, 0.0]]), np.ones(1), np.full(1, 42.5), [fut], [EAST],
                         step_s=2.0, **HARD)  # fmt: skip
    assert plan.meeting_time_s == 40.0 and plan.meeting_point_m.tolist() == [80.0, 0.0]
    # Horizon 11 s on a 4 s grid (0, 4, 8): a meeting step of 11 s asks for t = 11 s, rounded
    # to index 3, past the grid: only t_m = 0 remains.
    fut = predicted_positions(np.array([[0.0, 0.0], [22.0, 0.0]]), np.array([0.0, 11.0]),
                              11.0, 4.0)  # fmt: skip
    assert len(fut) == 3
    (plan,) = plan_relay(np.array([[0.0, 5.0]]), np.ones(1), np.full(1, 42.5), [fut], [EAST],
                         horizon_s=11.0, step_s=4.0, meeting_step_s=11.0, **HARD)  # fmt: skip
    assert plan.target == 0 and plan.meeting_time_s == 0.0


def test_with_the_exact_disc_a_doubtful_stretch_is_worth_more_to_a_second_uav():
    """The same two UAVs with p(t) the exact chance of the disc (non-central χ²), checked
    against the Rice density integrated by quad. The first plan is the same meeting (t_m =
    40 s); its cover is lower far ahead than Φ's (σ = 41 m at 120 s against r = 50 m), so the
    second UAV, on the same meeting again, adds 5.7 s instead of 4.4."""
    uav = (100.0, 0.0)
    pos = np.array([uav, uav])
    exact = {**T60, "cover_probability": disc_probability}
    first, second = plan_relay(pos, np.ones(2), np.full(2, 50.0), [_eastbound()], [EAST], **exact)
    m1, m2 = _meeting_point(first, uav), _meeting_point(second, uav)
    assert (first.meeting_time_s, second.meeting_time_s) == (40.0, 40.0)
    assert first.gain_s == pytest.approx(_expected_cover(uav, m1, exact=True), rel=1e-7)

    def miss(t):
        return 1.0 - _cover_at(t, uav, m1, exact=True)

    assert second.gain_s == pytest.approx(_expected_cover(uav, m2, miss, exact=True), rel=1e-7)
    assert second.gain_s == pytest.approx(5.67, abs=0.01)
    # Less than the Φ model's first plan: the exact disc takes the far, wide error as a miss.
    (phi_first, _) = plan_relay(pos, np.ones(2), np.full(2, 50.0), [_eastbound()], [EAST], **T60)
    assert first.gain_s < phi_first.gain_s


def test_integer_positions_give_float_plans():
    (plan,) = plan_relay(np.array([[1, 2]]), np.ones(1), np.full(1, 50.0), [], [])
    assert plan.meeting_point_m.dtype == np.float64 and plan.meeting_point_m.tolist() == [1.0, 2.0]


def test_each_future_needs_its_direction():
    with pytest.raises(ValueError):
        plan_relay(np.array([[0.0, 5.0]]), np.ones(1), np.full(1, 42.5), [_eastbound()], [])


def test_a_third_uav_adds_what_both_others_miss():
    """miss_j(t) is the product over every plan chosen so far: the third UAV's gain is
    Σ w p₃ (1 - p₁)(1 - p₂), checked against the scalar reference."""
    uav = (100.0, 0.0)
    pos = np.array([uav, uav, uav])
    p1, p2, p3 = plan_relay(pos, np.ones(3), np.full(3, 50.0), [_eastbound()], [EAST], **T60)
    m1, m2, m3 = (tuple(p.meeting_point_m) for p in (p1, p2, p3))

    def miss(t):
        return (1.0 - _cover_at(t, uav, m1)) * (1.0 - _cover_at(t, uav, m2))

    assert p3.target == 0
    assert p3.gain_s == pytest.approx(_expected_cover(uav, m3, miss_at=miss), rel=1e-9)


def test_plan_positions_for_a_meeting_point_under_a_metre_away():
    # 0.6 m north-east-ish at 0.2 m/s: (0.36, 0.48) in 3 s, then east.
    pos, tau = plan_positions(np.zeros(2), 0.2, np.array([[0.36, 0.48]]), EAST[None],
                              np.array([0.0, 1.5, 3.0, 4.0]))  # fmt: skip
    assert tau.tolist() == pytest.approx([3.0])
    np.testing.assert_allclose(pos[0], [[0, 0], [0.18, 0.24], [0.36, 0.48], [0.56, 0.48]])


def test_a_single_integer_point_is_held_as_floats():
    out = predicted_positions(np.array([[3, 4]]), np.array([0]), 2.0, 1.0)
    assert out.dtype == np.float64 and out.tolist() == [[3.0, 4.0]] * 3


def test_flying_along_now_wins_when_the_target_turns_across_the_uav_path():
    """The "fly along it now" option (t_m = 0 at the UAV's own position, o = k) is not the same
    as any meeting: the target runs east at 2 m/s to (20, 0) (t = 10 s), then turns north. A UAV
    at (-40, 40) as fast as it, flying east now, is at (-40 + 2t, 40): the gap is 56.6 m at t = 0
    and t = 10, 28.3 m at t = 20, and 0 at t = 30 (both at (20, 40)). Its gain is the scalar
    Σ_t e^(-t/60) Φ((50 - gap(t)) / (5 + 0.3 t)), more than meeting the target's current point."""
    pts = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 220.0]])
    fut = predicted_positions(pts, np.array([0.0, 10.0, 120.0]), 120.0, 1.0)

    def target(t):
        return (2.0 * t, 0.0) if t <= 10 else (20.0, 2.0 * (t - 10))

    def phi(x):
        return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))

    def gain(path):
        return sum(
            math.exp(-t / 60.0)
            * phi((50.0 - math.dist(path(t), target(t))) / (5.0 + 0.3 * t))
            for t in range(121)
        )

    def along_now(t):
        return (-40.0 + 2.0 * t, 40.0)

    def meet_start(t):  # to (0, 0), 56.6 m away at 2 m/s, then east
        tau = math.hypot(40.0, 40.0) / 2.0
        if t <= tau:
            return (-40.0 + 2.0 * t / math.sqrt(2.0), 40.0 - 2.0 * t / math.sqrt(2.0))
        return (2.0 * (t - tau), 0.0)

    (plan,) = plan_relay(np.array([[-40.0, 40.0]]), np.array([2.0]), np.array([50.0]), [fut],
                         [EAST], **T60)  # fmt: skip
    assert plan.target == 0
    assert plan.meeting_time_s == 0.0
    assert plan.meeting_point_m.tolist() == [-40.0, 40.0]
    assert plan.arrival_s == 0.0
    assert plan.along.tolist() == [1.0, 0.0]
    assert plan.gain_s == pytest.approx(gain(along_now), rel=1e-9)
    assert gain(along_now) > gain(meet_start)
    # It steers lead_m ahead along east at once (it is already at its "meeting point").
    assert plan_aim_m(plan, np.array([-40.0, 40.0]), 10.0).tolist() == [-30.0, 40.0]


def test_the_horizon_itself_is_a_meeting_time():
    """Meeting times run 0, 4, ..., 120 s including the horizon. A UAV at (240, 160), 160 m
    north of the target's point at t = 120 (the eastbound target of 2 m/s), flying south at
    1 m/s is 40 m from it at t = 120, inside a hard 40.3 m disc, and nowhere else in range: the
    only plan of value meets at t_m = 120 and adds w(120) = e^(-120/60) (one 1 s sample).
    Meeting at t_m = 116, (232, 0), it would be 40.6 m away at t = 120, out of range."""
    (plan,) = plan_relay(np.array([[240.0, 160.0]]), np.ones(1), np.array([40.3]),
                         [_eastbound()], [EAST], min_gain_s=0.1, **HARD)  # fmt: skip
    assert plan.target == 0
    assert plan.meeting_time_s == 120.0
    assert plan.meeting_point_m.tolist() == [240.0, 0.0]
    assert plan.arrival_s == pytest.approx(160.0)
    assert plan.gain_s == pytest.approx(math.exp(-2.0), rel=1e-12)
    assert math.hypot(234.0 - 240.0, 160.0 - 120.0 * 160.0 / math.hypot(8.0, 160.0)) > 40.3


def test_predicted_positions_takes_scalar_or_column_times():
    """A single point with a scalar time is held; times as a (K, 1) column are flattened."""
    held = predicted_positions(np.array([5.0, 6.0]), 0.0, 2.0, 1.0)
    assert held.tolist() == [[5.0, 6.0]] * 3
    out = predicted_positions(np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[0.0], [5.0]]),
                              6.0, 1.0)  # fmt: skip
    assert out[:, 0].tolist() == [0, 2, 4, 6, 8, 10, 10]


def test_an_integer_direction_gives_a_float_along():
    """RelayPlan.along is a float copy of the target's direction, whatever dtype it came in."""
    direction = np.array([1, 0])
    (plan,) = plan_relay(np.array([[100.0, 0.0]]), np.ones(1), np.array([42.5]), [_eastbound()],
                         [direction], **HARD)  # fmt: skip
    assert plan.along.dtype == np.float64 and plan.along.tolist() == [1.0, 0.0]
    assert plan.along is not direction
    assert plan.meeting_time_s == 40.0


def test_plan_aim_direction_threshold_and_integer_inputs():
    """A direction of norm exactly 1e-9 still counts (only < 1e-9 is "no direction"): the aim
    is lead_m along it from the UAV, not the meeting point. Integer position, lead and direction
    still give a float aim."""
    from planner.tactics.relay import RelayPlan

    tiny = RelayPlan(0, 8.0, np.array([10.0, 0.0]), 5.0, np.array([1e-9, 0.0]), 3.0)
    aim = plan_aim_m(tiny, np.array([5.0, 0.0]), 10.0)  # 5 m from the meeting point
    assert aim.tolist() == pytest.approx([5.0 + 1e-8, 0.0], abs=1e-12)
    ints = RelayPlan(0, 8.0, np.array([10, 0]), 5.0, np.array([0, 1]), 3.0)
    aim = plan_aim_m(ints, np.array([8, 0]), 3)
    assert aim.dtype == np.float64 and aim.tolist() == [8.0, 3.0]


def test_plan_positions_for_a_team_are_each_uavs_own_to_the_last_bit():
    rng = np.random.default_rng(5)
    pos = rng.uniform(0, 200, (6, 2))
    speeds = rng.uniform(0.5, 3.0, 6)
    meet = rng.uniform(0, 200, (6, 4, 2))
    meet[2, 1] = pos[2]  # a meeting point where the UAV already is: it flies along at once
    along = rng.normal(size=(4, 2))
    grid = np.arange(0.0, 30.0, 1.0)
    team, tau = plan_positions(pos, speeds, meet, along, grid)
    assert team.shape == (6, 4, 30, 2) and tau.shape == (6, 4)
    for i in range(6):
        one, tau_i = plan_positions(pos[i], float(speeds[i]), meet[i], along, grid)
        assert np.array_equal(team[i], one) and np.array_equal(tau[i], tau_i)
    assert tau[2, 1] == 0.0 and np.array_equal(team[2, 1, 3], pos[2] + 3.0 * speeds[2] * along[1])


def _greedy_by_definition(pos, speeds, radii, futures, directions, **kw):
    """The greedy union computed the plain way: every round, every free UAV's every plan's
    gain from scratch, Σ_t w(t) p(t) Π(1 - p) over the plans chosen so far (module docstring)."""
    horizon, step = kw.get("horizon_s", 120.0), 1.0
    grid = np.arange(0.0, horizon + 1e-9, step)
    weight = np.exp(-grid / kw.get("discount_s", 90.0)) * step
    meet_idx = np.arange(0, len(grid), 4)
    sigmas = kw["spreads_m"]  # (M, T): each target's own
    from scipy.special import ndtr
    from scipy.stats import ncx2

    def probability(r, gap, sigma):
        if kw.get("cover_probability") is disc_probability:
            return ncx2.cdf((r / sigma) ** 2, 2, (gap / sigma) ** 2)
        return ndtr((r - gap) / sigma)

    options = {}
    for i in range(len(pos)):
        for j, (fut, u) in enumerate(zip(futures, directions)):
            for o, point in enumerate([*fut[meet_idx], pos[i]]):
                p, _ = plan_positions(pos[i], float(speeds[i]), point[None], u[None], grid)
                gap = np.linalg.norm(p[0] - fut, axis=1)
                options[i, j, o] = probability(radii[i], gap, sigmas[j])
    miss = [np.ones(len(grid)) for _ in futures]
    free, chosen = list(range(len(pos))), {}
    while free:
        gains = {key: float(np.sum(weight * c * miss[key[1]]))
                 for key, c in options.items() if key[0] in free}  # fmt: skip
        key = max(gains, key=lambda q: (gains[q], -q[0], -q[1], -q[2]))
        if gains[key] < 0.5:
            break
        chosen[key[0]] = (key[1], gains[key])
        miss[key[1]] = miss[key[1]] * (1.0 - options[key])
        free.remove(key[0])
    return chosen


@pytest.mark.parametrize("model", [{}, {"cover_probability": disc_probability}])
def test_the_greedy_union_is_the_plain_greedy_computed_from_scratch_every_round(model):
    rng = np.random.default_rng(11)
    for _ in range(3):
        n, m = int(rng.integers(2, 7)), int(rng.integers(1, 4))
        pos = rng.uniform(0, 300, (n, 2))
        speeds, radii = rng.uniform(1.0, 2.0, n), rng.uniform(30.0, 60.0, n)
        futures, directions = [], []
        for _ in range(m):
            start = rng.uniform(0, 300, 2)
            v = rng.normal(size=2)
            v /= np.linalg.norm(v)
            futures.append(start + np.arange(121)[:, None] * 2.0 * v)
            directions.append(v)
        # Each target its own error: 5 m + (0.2, 0.4, 0.6 m/s) · t.
        spreads = 5.0 + (0.2 + 0.2 * np.arange(m))[:, None] * np.arange(121.0)[None, :]
        kw = {"spreads_m": spreads, **model}
        plans = plan_relay(pos, speeds, radii, futures, directions, **kw)
        want = _greedy_by_definition(pos, speeds, radii, futures, directions, **kw)
        got = {i: (p.target, p.gain_s) for i, p in enumerate(plans) if p.target >= 0}
        assert got.keys() == want.keys() and len(got) >= 1
        for i in got:
            assert got[i][0] == want[i][0] and got[i][1] == pytest.approx(want[i][1], rel=1e-9)


def test_each_uav_can_have_its_own_error():
    """``spreads_m`` (M, N, T): UAV i's plans are scored with its own σ_i(t) (the exact disc, as
    the closed-loop model flies it). Two UAVs at one
    place: the one with the narrow σ is worth more and goes first, with the plan it would make
    alone; swapping the two σ swaps which UAV that is."""
    uav = (100.0, 0.0)
    pos = np.array([uav, uav])
    grid = np.arange(121.0)
    narrow, wide = 5.0 + 0.3 * grid, 5.0 + 2.0 * grid
    exact = {"discount_s": 60.0, "cover_probability": disc_probability}
    (alone,) = plan_relay(np.array([uav]), np.ones(1), np.full(1, 50.0), [_eastbound()], [EAST],
                          spreads_m=narrow, **exact)  # fmt: skip
    for order, first in (((wide, narrow), 1), ((narrow, wide), 0)):
        spreads = np.stack(order)[None]  # (M = 1, N = 2, T)
        plans = plan_relay(pos, np.ones(2), np.full(2, 50.0), [_eastbound()], [EAST],
                           spreads_m=spreads, **exact)  # fmt: skip
        assert plans[first].meeting_time_s == alone.meeting_time_s
        assert plans[first].gain_s == pytest.approx(alone.gain_s, rel=1e-12)
        assert plans[1 - first].gain_s < alone.gain_s


def test_sole_holders_by_hand():
    """UAV 0 alone has target 0 (30 m, r = 40 m); target 1 is within r of UAVs 0 and 1 (no one
    alone holds it); target 2 of none; target 3 of UAV 2 exactly on its edge (it counts)."""
    from planner.tactics.relay import sole_holders

    gap = np.array(
        [[30.0, 10.0, 90.0, 70.0], [55.0, 35.0, 80.0, 60.0], [70.0, 60.0, 45.0, 25.0]]
    )
    radii = np.array([40.0, 40.0, 25.0])
    held = sole_holders(gap, radii)
    assert held.tolist() == [
        [True, False, False, False],
        [False, False, False, False],
        [False, False, False, True],
    ]
    assert not sole_holders(gap, radii - 31.0).any()  # nobody within 9 m, 9 m, -6 m


def _held_or_not():
    """One UAV at the origin (V = 1 m/s, r = 42.5 m) with target 0 20 m east of it running east
    at 2 m/s, and target 1 standing 60 m north. By hand (hard disc, T_w = 60 s): flying along
    target 0 keeps it while 20 + t <= 42.5, t in [0, 22.5] (about 19 discounted s); flying
    north has target 1 from t = 17.5 s to the horizon (about 37). The greedy value takes
    target 1 (it stands: no direction to fly along); a sole holder keeps target 0."""
    north = predicted_positions(np.array([[0.0, 60.0]]), np.array([0.0]), 120.0, 1.0)
    futures = [_eastbound(20.0, 2.0), north]
    return futures, [EAST, np.zeros(2)]


def test_a_sole_holder_keeps_its_target():
    futures, directions = _held_or_not()
    free = plan_relay(np.zeros((1, 2)), [1.0], [42.5], futures, directions, **HARD)
    kept = plan_relay(np.zeros((1, 2)), [1.0], [42.5], futures, directions, **HARD,
                      keep_held=True)  # fmt: skip
    assert free[0].target == 1 and kept[0].target == 0
    grid = np.arange(121.0)
    w = np.exp(-grid / 60.0)
    assert kept[0].gain_s == pytest.approx(w[grid <= 22.5].sum())
    assert free[0].gain_s == pytest.approx(w[grid >= 17.5].sum())
    # Every plan for target 0 ties (it cannot be met ahead: each is "follow it"), the first wins.
    assert kept[0].meeting_time_s == 0.0 and kept[0].meeting_point_m.tolist() == [20.0, 0.0]


def test_a_target_two_uavs_have_has_no_holder():
    """A second UAV 10 m east of the first also has target 0 within r: no one holds it alone,
    so keep_held changes no plan, and without it the first UAV still leaves for target 1."""
    futures, directions = _held_or_not()
    pos = np.array([[0.0, 0.0], [10.0, 0.0]])
    free = plan_relay(pos, [1.0, 1.0], [42.5, 42.5], futures, directions, **HARD)
    kept = plan_relay(pos, [1.0, 1.0], [42.5, 42.5], futures, directions, **HARD,
                      keep_held=True)  # fmt: skip
    assert [p.target for p in free] == [p.target for p in kept]
    assert [p.gain_s for p in free] == [p.gain_s for p in kept]
    assert [p.target for p in free] == [1, 0]


def test_a_holder_is_judged_by_where_the_target_is_now():
    """Target 0 only 42 m from the UAV (r = 42.5 m) and pulling away at 1 m/s: held now (it is
    out of the disc a second later), so with keep_held the UAV plans for it alone, the one
    covered second (weight 1) above the 0.5 s threshold; without it, target 1 as before."""
    futures, directions = _held_or_not()
    futures[0] = _eastbound(42.0, 2.0)
    free = plan_relay(np.zeros((1, 2)), [1.0], [42.5], futures, directions, **HARD)
    kept = plan_relay(np.zeros((1, 2)), [1.0], [42.5], futures, directions, **HARD,
                      keep_held=True)  # fmt: skip
    assert free[0].target == 1
    assert kept[0].target == 0 and kept[0].gain_s == pytest.approx(1.0)


def test_no_relay_plan_without_a_spare_uav():
    """needs_spare: with as many targets as UAVs (two and two, and one and one) or more (one UAV,
    two targets) nobody gets a plan; with one UAV more than targets the plans are the default's,
    to the last digit."""
    futures, directions = _held_or_not()  # two targets
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 200.0]])
    speeds, radii = np.ones(3), np.full(3, 42.5)
    for n, fut, dirs in ((2, futures, directions), (1, futures, directions),
                         (1, futures[:1], directions[:1])):  # fmt: skip
        default = plan_relay(pos[:n], speeds[:n], radii[:n], fut, dirs, **HARD)
        spare = plan_relay(pos[:n], speeds[:n], radii[:n], fut, dirs, **HARD, needs_spare=True)
        assert any(p.target >= 0 for p in default)  # the option is what takes the plans away
        assert [p.target for p in spare] == [-1] * n
        assert [p.gain_s for p in spare] == [0.0] * n
        assert all(np.array_equal(p.meeting_point_m, pos[i]) for i, p in enumerate(spare))
    default = plan_relay(pos, speeds, radii, futures, directions, **HARD)
    spare = plan_relay(pos, speeds, radii, futures, directions, **HARD, needs_spare=True)
    assert [(p.target, p.gain_s, p.meeting_time_s) for p in spare] == [
        (p.target, p.gain_s, p.meeting_time_s) for p in default
    ]
    assert sum(p.target >= 0 for p in spare) >= 2
