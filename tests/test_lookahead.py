"""The look-ahead team planner (planner/tactics/lookahead.py): each part checked against values
worked by hand, and the policy against the strategy it builds on."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.simulator import Simulator
from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.tactics.lookahead import (
    PURSUE_LEADS_S,
    Candidate,
    LookaheadPolicy,
    balanced_offsets,
    best_responses,
    blocked_from,
    coverage,
    fly_toward,
    follow_routes,
    future_samples,
    in_sight,
    mode_positions,
    padded_routes,
    sample_branches,
    strategy_aims_m,
)
from planner.tactics.strategy_policy import Steering, StrategyPolicy, flown_info
from planner.world.geometry import WorldMap

OPEN = WorldMap(100.0, 100.0, [])
BOX = WorldMap(100.0, 100.0, [[(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)]])


# ---------------------------------------------------------------- target futures


def test_mode_positions_interpolates_then_goes_straight_on_then_stops_at_the_edge():
    pts = np.array([[10.0, 10.0], [10.0, 20.0], [20.0, 20.0]])
    times = np.array([0.0, 5.0, 10.0])  # 2 m/s
    grid = np.array([0.0, 2.5, 7.5, 10.0, 12.0, 100.0])
    got = mode_positions(pts, times, 2.0, grid, OPEN)
    # 2.5 s: half way up the first leg; 7.5 s: half way along the second; 12 s: 4 m beyond the
    # end along +x; 100 s: 180 m beyond it, held at the arena's edge x = 100.
    want = [[10, 10], [10, 15], [15, 20], [20, 20], [24, 20], [100, 20]]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_mode_positions_of_a_single_point_is_that_point():
    got = mode_positions(np.array([[3.0, 4.0]]), np.array([0.0]), 2.0, np.array([1.0, 9.0]), OPEN)
    np.testing.assert_array_equal(got, [[3.0, 4.0], [3.0, 4.0]])


def test_sample_branches_is_stratified_by_probability():
    assert sample_branches(np.array([0.5, 0.5]), 4).tolist() == [0, 0, 1, 1]
    assert sample_branches(np.array([0.2, 0.8]), 5).tolist() == [0, 1, 1, 1, 1]
    # Unnormalised weights are normalised; a zero-weight branch gets no sample.
    assert sample_branches(np.array([0.0, 3.0, 1.0]), 4).tolist() == [1, 1, 1, 2]
    assert sample_branches(np.array([1.0]), 3).tolist() == [0, 0, 0]


def test_future_samples_follow_their_branch_offset_by_sigma_times_their_offset():
    modes = np.array(
        [[[10.0, 10.0], [12.0, 10.0]], [[10.0, 10.0], [10.0, 12.0]]]  # (B=2, G=2, 2)
    )
    sigma = np.array([1.0, 2.0])
    offsets = np.array([[1.0, 0.0], [0.0, -1.0], [-200.0, 0.0]])
    got = future_samples(modes, np.array([0.6, 0.4]), sigma, offsets, OPEN)
    # Branches by stratification of 3 samples at 0.6 / 0.4: [0, 0, 1].
    np.testing.assert_allclose(got[0], [[11.0, 10.0], [14.0, 10.0]])
    np.testing.assert_allclose(got[1], [[10.0, 9.0], [12.0, 8.0]])
    # A sample pushed out of the arena is held at its edge.
    np.testing.assert_allclose(got[2], [[0.0, 10.0], [0.0, 12.0]])


# ---------------------------------------------------------------- rollouts


def test_fly_toward_turns_under_its_limit_flies_and_holds_on_arrival():
    aims = np.repeat(np.array([[[0.0, 3.0]]]), 6, axis=1)  # (C=1, H=6, 2)
    got = fly_toward(
        np.array([[0.0, 0.0]]), np.array([-math.pi / 2]), np.array([1.0]),
        np.array([math.pi / 2]), aims, 1.0,
    )  # fmt: skip
    # Heading -90° with the aim straight behind: the error wraps to -180°, the turn is the
    # limit, -90°, to west. From (-1, 0) the aim bears 71.6°, 108.4° off west: -90° again,
    # north.
    # From (-1, 1) it bears 63.4°: within the limit, straight at it, and once more; then it is
    # within one step and the UAV holds there.
    p1 = np.array([-1.0, 0.0])
    p2 = np.array([-1.0, 1.0])
    u = np.array([1.0, 2.0]) / math.sqrt(5.0)
    p3 = p2 + u
    p4 = p3 + u
    np.testing.assert_allclose(got[0, :4], [p1, p2, p3, p4], atol=1e-12)
    assert np.linalg.norm(p4 - [0.0, 3.0]) <= 1.0 < np.linalg.norm(p3 - [0.0, 3.0])
    np.testing.assert_allclose(got[0, 4:], [[0.0, 3.0], [0.0, 3.0]], atol=1e-12)


def test_fly_toward_rolls_out_every_candidate_with_its_own_state():
    aims = np.array([[[10.0, 0.0]] * 3, [[0.0, -10.0]] * 3])
    got = fly_toward(
        np.array([[0.0, 0.0], [5.0, 5.0]]), np.array([0.0, -math.pi / 2]), np.array([2.0, 1.0]),
        np.array([0.1, 0.1]), aims, 1.0,
    )  # fmt: skip
    np.testing.assert_allclose(got[0], [[2, 0], [4, 0], [6, 0]], atol=1e-12)
    # The second flies south (its aim is south-west of it, 45° off, more than its 0.1 rad limit).
    h1 = -math.pi / 2 - 0.1
    np.testing.assert_allclose(got[1, 0], [5 + math.cos(h1), 5 + math.sin(h1)], atol=1e-12)


def test_follow_routes_goes_waypoint_to_waypoint_and_holds_on_the_last():
    wps = np.array([[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]])
    got = follow_routes(
        np.array([[0.0, 0.0]]), np.array([0.0]), np.array([2.0]), np.array([math.pi / 2]),
        wps, np.array([2]), 1.0, 11,
    )  # fmt: skip
    # East in steps of 2 m; at (8, 0) the corner is one step away: put on it. Then north (a 90°
    # turn, within the limit), and on the last waypoint it holds.
    want = [[2, 0], [4, 0], [6, 0], [8, 0], [10, 0], [10, 2], [10, 4], [10, 6], [10, 8],
            [10, 10], [10, 10]]  # fmt: skip
    np.testing.assert_allclose(got[0], want, atol=1e-12)


def test_follow_routes_arrival_is_within_one_step_at_any_step_length():
    """Half-second steps at 2 m/s: 1 m per step. 0.5 m short of the corner it is put on it (one
    step away), then the last waypoint is 1 m north: one step, and there it holds."""
    wps = np.array([[[0.0, 0.0], [2.5, 0.0], [2.5, 1.0]]])
    got = follow_routes(
        np.array([[0.0, 0.0]]), np.array([0.0]), np.array([2.0]), np.array([math.pi / 2]),
        wps, np.array([2]), 0.5, 5,
    )  # fmt: skip
    np.testing.assert_allclose(got[0], [[1, 0], [2, 0], [2.5, 0], [2.5, 1], [2.5, 1]], atol=1e-12)


def test_padded_routes_repeat_each_routes_own_last_point():
    a = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 5.0]])
    b = np.arange(10.0).reshape(5, 2)
    wps, last = padded_routes([a, b])
    assert wps.shape == (2, 5, 2) and last.tolist() == [2, 4]
    np.testing.assert_array_equal(wps[0], [[0, 0], [1, 0], [2, 5], [2, 5], [2, 5]])
    np.testing.assert_array_equal(wps[1], b)


def test_follow_routes_on_a_direct_route_is_fly_toward_a_fixed_aim():
    rng = np.random.default_rng(4)
    pos = rng.uniform(0, 50, (6, 2))
    head = rng.uniform(-math.pi, math.pi, 6)
    speed = rng.uniform(1.0, 3.0, 6)
    limit = rng.uniform(0.2, 1.6, 6)
    aim = rng.uniform(0, 50, (6, 2))
    routes = [np.stack([p, a]) for p, a in zip(pos, aim, strict=True)]
    wps, last = padded_routes(routes)
    got = follow_routes(pos, head, speed, limit, wps, last, 1.0, 25)
    want = fly_toward(pos, head, speed, limit, np.repeat(aim[:, None], 25, axis=1), 1.0)
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_follow_routes_rolls_each_candidate_along_its_own_route():
    """Routes of 2 and 3 waypoints in one batch: the shorter repeats its last point, which it
    holds on; the padding never becomes an aim."""
    routes = [np.array([[0.0, 0.0], [3.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 2.0], [2.0, 2.0]])]
    wps, last = padded_routes(routes)
    got = follow_routes(
        np.zeros((2, 2)), np.array([0.0, math.pi / 2]), np.array([2.0, 1.0]),
        np.array([math.pi, math.pi]), wps, last, 1.0, 5,
    )  # fmt: skip
    np.testing.assert_allclose(got[0], [[2, 0], [3, 0], [3, 0], [3, 0], [3, 0]], atol=1e-12)
    np.testing.assert_allclose(got[1], [[0, 1], [0, 2], [1, 2], [2, 2], [2, 2]], atol=1e-12)


def test_a_fixed_aim_candidate_goes_round_the_obstacle_in_the_rollout():
    """A UAV west of the box with its strategy aim east of it: the straight rollout comes within
    d_min of the box and counts nothing from there on; the routed one (``route_rollouts``, off
    by default) keeps d_min all along and gets to the aim."""
    snap = _snapshot(
        BOX, [_uav(1, 20.0, 50.0, 0.0)], [_track("T1", (75.0, 50.0), (0.0, 0.0))]
    )
    policy = LookaheadPolicy(horizon_steps=60, route_rollouts=True)
    policy.reset(None, np.random.default_rng(0))
    aim = np.array([80.0, 50.0])
    flat = [Candidate("strategy", None, 0, 0.0, np.repeat(aim[None], 60, 0)),
            Candidate("pursue", 0, 0, 0.0, np.repeat(aim[None], 60, 0))]  # fmt: skip
    args = (snap, flat, np.array([0, 0]), snap.uav_positions_m(), snap.uav_headings_rad(),
            np.array([1.5]), np.array([math.radians(90)]))  # fmt: skip
    paths = policy._rollouts(*args)
    blocked = blocked_from(paths, BOX, 5.0)
    assert not blocked[0].any() and blocked[1].any()  # routed round; straight into the box
    assert np.linalg.norm(paths[0, -1] - aim) == 0.0
    assert BOX.obstacle_distance_m(paths[0]).min() >= 5.0
    policy.route_rollouts = False
    straight = policy._rollouts(*args)
    np.testing.assert_array_equal(straight[0], straight[1])  # both fly at the aim


def test_routed_rollouts_of_a_team_each_follow_their_own_uavs_route():
    """Two UAVs, west and east of the box, each with a strategy candidate across it and a
    pursuit: each routed rollout starts from its own UAV and ends on its own aim."""
    snap = _snapshot(
        BOX, [_uav(1, 20.0, 50.0, 0.0), _uav(2, 80.0, 45.0, math.pi)],
        [_track("T1", (50.0, 90.0), (0.0, 0.0))],
    )  # fmt: skip
    policy = LookaheadPolicy(horizon_steps=70, route_rollouts=True)
    policy.reset(None, np.random.default_rng(0))
    west, east = np.array([80.0, 50.0]), np.array([20.0, 45.0])
    north = np.array([20.0, 80.0])
    flat = [Candidate("strategy", None, 0, 0.0, np.repeat(west[None], 70, 0)),
            Candidate("hold", None, 0, 0.0, np.repeat(west[None], 70, 0)),
            Candidate("meet", 0, 0, 5.0, np.repeat(east[None], 70, 0)),
            Candidate("meet", 0, 0, 10.0, np.repeat(north[None], 70, 0))]  # fmt: skip
    # The candidates' owners in any order: UAV 1's meet comes between two of UAV 0's.
    paths = policy._rollouts(
        snap, flat, np.array([0, 0, 1, 0]), snap.uav_positions_m(), snap.uav_headings_rad(),
        np.array([1.5, 1.5]), np.array([math.radians(90)] * 2),
    )  # fmt: skip
    for c, start in ((0, [20.0, 50.0]), (2, [80.0, 45.0]), (3, [20.0, 50.0])):
        assert np.linalg.norm(paths[c, 0] - start) == pytest.approx(1.5)
    np.testing.assert_array_equal(paths[0, -1], west)
    np.testing.assert_array_equal(paths[2, -1], east)
    np.testing.assert_array_equal(paths[3, -1], north)
    assert BOX.obstacle_distance_m(paths[[0, 2, 3]].reshape(-1, 2)).min() >= 5.0
    assert blocked_from(paths[1:2], BOX, 5.0).any()  # the hold candidate flies straight


def test_blocked_from_the_first_step_near_an_obstacle_on():
    path = np.array([[[30.0, 50.0], [36.0, 50.0], [20.0, 20.0], [30.0, 20.0]]])
    got = blocked_from(path, BOX, 5.0)
    # 36 m is 4 m from the box's side x = 40: blocked there and after, though step 3 is clear.
    assert got.tolist() == [[False, True, True, True]]
    assert blocked_from(path, BOX, 3.9).tolist() == [[False, False, False, False]]
    assert not blocked_from(path, OPEN, 50.0).any()


def test_coverage_counts_the_disc_boundary_and_not_blocked_steps():
    path = np.array([[[0.0, 0.0], [0.0, 0.0]]])  # (C=1, H=2)
    samples = np.array([[[[3.0, 4.0], [3.0, 4.0]], [[3.0, 4.001], [0.0, 0.0]]]])  # (M=1, S=2, H=2)
    got = coverage(path, np.array([[False, False]]), 5.0, samples)
    assert got.shape == (1, 1, 2, 2)
    assert got[0, 0].tolist() == [[True, True], [False, True]]
    got = coverage(path, np.array([[False, True]]), 5.0, samples)
    assert got[0, 0].tolist() == [[True, False], [False, False]]


def test_coverage_of_far_targets_is_skipped_but_the_same_as_point_by_point():
    # Target 0 near the paths, target 1 far, target 2 far but with one sample exactly at the
    # radius from a path point (its bounding box only just in reach): each compared with the
    # distance itself, d² <= r².
    rng = np.random.default_rng(2)
    path = rng.uniform(0, 20, (4, 6, 2))  # (C, H)
    blocked = rng.random((4, 6)) < 0.2
    samples = np.concatenate([
        rng.uniform(0, 30, (1, 5, 6, 2)),
        rng.uniform(500, 600, (1, 5, 6, 2)),
        rng.uniform(300, 400, (1, 5, 6, 2)),
    ])  # fmt: skip
    # 8 m (the radius) beyond the paths' northernmost point: covered, and at the very edge of
    # the paths' bounding box grown by the radius.
    c_top, t_top = np.unravel_index(np.argmax(path[:, :, 1]), path.shape[:2])
    samples[2, 3, t_top] = path[c_top, t_top] + np.array([0.0, 8.0])
    blocked[c_top, t_top] = False
    got = coverage(path, blocked, 8.0, samples)
    d2 = ((path[:, None, None] - samples[None]) ** 2).sum(axis=-1)
    want = (d2 <= 64.0) & ~blocked[:, None, None, :]
    assert np.array_equal(got, want)
    assert got[:, 0].any() and not got[:, 1].any() and got[c_top, 2, 3, t_top]
    assert coverage(path[:0], blocked[:0], 8.0, samples).shape == (0, 3, 5, 6)
    # Nothing to compare: no steps, no samples or no targets.
    assert coverage(path[:, :0], blocked[:, :0], 8.0, samples[:, :, :0]).shape == (4, 3, 5, 0)
    assert coverage(path, blocked, 8.0, samples[:, :0]).shape == (4, 3, 0, 6)
    assert coverage(path, blocked, 8.0, samples[:0]).shape == (4, 0, 5, 6)


def test_in_sight_drops_samples_behind_an_obstacle_branch_by_branch():
    path = np.array([[[30.0, 50.0], [50.0, 20.0]]])  # (C=1, H=2): west of the box, then south
    # One target, two branches: east of the box (both steps), and north-west (both steps).
    means = np.array([[[[70.0, 50.0], [70.0, 50.0]], [[30.0, 80.0], [30.0, 80.0]]]])
    branch_of = np.array([[0, 1, 0]])  # samples 0 and 2 on branch 0, sample 1 on branch 1
    covered = np.ones((1, 1, 3, 2), dtype=bool)
    covered[0, 0, 2, 1] = False  # not covered stays not covered
    got = in_sight(covered, path, means, branch_of, BOX)
    # Sample 0's segment at step 0 is checked for its own branch, whatever sample 1 (the other
    # branch) does there.
    only = covered.copy()
    only[0, 0, 1, 0] = False
    assert in_sight(only, path, means, branch_of, BOX)[0, 0, 0].tolist() == [False, True]
    # From (30, 50) the east branch is behind the box; from (50, 20) the segment to (70, 50)
    # passes below its corner (60, 40), at y = 35 there. The north-west branch is in sight from
    # (30, 50) (along x = 30), but not from (50, 20): that segment enters the box at (43.3, 40).
    assert got[0, 0].tolist() == [[False, True], [True, False], [False, False]]
    assert in_sight(covered, path, means, branch_of, OPEN) is covered


def test_balanced_offsets_have_exactly_the_moments_of_a_standard_normal():
    z = balanced_offsets(np.random.default_rng(3), 24)
    assert z.shape == (24, 2)
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(z.T @ z / 24, np.eye(2), atol=1e-12)
    # Antithetic neighbours, after the whitening too (it is linear).
    np.testing.assert_allclose(z[1::2], -z[0::2], atol=1e-12)
    # Seeded: the same generator state gives the same set, another one another set.
    np.testing.assert_array_equal(z, balanced_offsets(np.random.default_rng(3), 24))
    assert not np.allclose(z, balanced_offsets(np.random.default_rng(4), 24))


def test_balanced_offsets_odd_and_tiny_counts():
    z = balanced_offsets(np.random.default_rng(0), 5)
    np.testing.assert_array_equal(z[-1], [0.0, 0.0])  # the odd one out sits on the branch
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(z.T @ z / 5, np.eye(2), atol=1e-12)
    np.testing.assert_array_equal(balanced_offsets(np.random.default_rng(0), 1), [[0.0, 0.0]])
    # Two samples span one direction only: they stay an antithetic pair, not whitened.
    two = balanced_offsets(np.random.default_rng(0), 2)
    half = np.random.default_rng(0).standard_normal((1, 2))
    np.testing.assert_array_equal(two, np.concatenate([half, -half]))
    # Three: one pair and the zero, one direction only, so left as drawn too.
    three = balanced_offsets(np.random.default_rng(0), 3)
    np.testing.assert_array_equal(three, np.concatenate([half, -half, [[0.0, 0.0]]]))
    # Four spanning two directions are whitened exactly.
    four = balanced_offsets(np.random.default_rng(0), 4)
    np.testing.assert_allclose(four.T @ four / 4, np.eye(2), atol=1e-12)
    assert balanced_offsets(np.random.default_rng(0), 0).shape == (0, 2)


class _Drawn:
    """A stand-in generator whose normal draws are the given pairs."""

    def __init__(self, pairs):
        self.pairs = np.asarray(pairs, dtype=float)

    def standard_normal(self, shape):
        assert shape == self.pairs.shape
        return self.pairs.copy()


def test_balanced_offsets_whiten_by_shape_not_by_scale_and_leave_degenerate_draws():
    # Well spread but tiny (covariance ~1e-12): whitened all the same.
    tiny = balanced_offsets(_Drawn([[1e-6, 0.0], [0.0, 2e-6]]), 4)
    np.testing.assert_allclose(tiny.T @ tiny / 4, np.eye(2), atol=1e-9)
    # Pairs on one line (covariance of rank 1), nearly on one line, or all zero: as drawn.
    # (Nearly: a spread 1e6 times smaller across than along, a covariance ratio of 1e-12.)
    for pairs in ([[1.0, 2.0], [2.0, 4.0]], [[1.0, 0.0], [0.0, 1e-6]], [[0.0, 0.0]] * 2):
        z = balanced_offsets(_Drawn(pairs), 4)
        np.testing.assert_array_equal(z, np.array(pairs)[[0, 0, 1, 1]] * [[1], [-1], [1], [-1]])


def test_a_draw_is_another_stream_of_offsets_and_draw_zero_the_runs_own(small_mapping):
    scenario = scenario_from_mapping(small_mapping, "small")
    offsets = {}
    for kw in ({}, {"draw": 0}, {"draw": 1}, {"draw": 2}, {"balanced_samples": True}):
        policy = LookaheadPolicy(**kw)
        policy.reset(scenario, np.random.default_rng(11))
        offsets[tuple(kw.items())] = policy._offsets
    own = offsets[()]
    # The run's own draw: the second stream spawned from the generator the run gives.
    _, mine = np.random.default_rng(11).spawn(2)
    np.testing.assert_array_equal(own, mine.standard_normal((24, 2)))
    np.testing.assert_array_equal(offsets[(("draw", 0),)], own)
    assert not np.allclose(offsets[(("draw", 1),)], own)
    assert not np.allclose(offsets[(("draw", 1),)], offsets[(("draw", 2),)])
    # The k-th draw is the k-th stream spawned from the run's own (by hand; spawning does not
    # depend on what ``mine`` has drawn).
    np.testing.assert_array_equal(
        offsets[(("draw", 2),)], mine.spawn(2)[-1].standard_normal((24, 2))
    )
    # Any draw is one seed away, not draw spawns away (a huge one is no slower).
    far = LookaheadPolicy(draw=10**12)
    far.reset(scenario, np.random.default_rng(11))
    assert not np.allclose(far._offsets, own)
    balanced = offsets[(("balanced_samples", True),)]
    np.testing.assert_allclose(balanced.T @ balanced / 24, np.eye(2), atol=1e-12)


# ---------------------------------------------------------------- the joint choice


def _cov(rows):
    """(C, M=1, S, H=1) from per-candidate lists of covered samples."""
    return np.array(rows, dtype=bool)[:, None, :, None]


def test_best_responses_spread_the_team_over_what_is_not_yet_covered():
    # Four samples. Both UAVs' start candidate (0) covers samples 0-1; candidate 1 covers 2-3.
    covers = [_cov([[1, 1, 0, 0], [0, 0, 1, 1]]), _cov([[1, 1, 0, 0], [0, 0, 1, 1]])]
    choice, lost = best_responses(covers, [0, 0], switch_margin=0.0)
    # UAV 0 keeps its start (moving gains nothing while UAV 1 covers 0-1 too? no: UAV 0 moves
    # first; given UAV 1 on 0-1, candidate 1 gains 2/4 against 0/4) -> [1, 0], nothing lost.
    assert choice == [1, 0]
    assert lost == 0.0


def test_best_responses_leave_the_start_only_for_more_than_the_margin():
    covers = [_cov([[1, 0, 0, 0], [1, 1, 1, 0]])]
    # Candidate 1 covers two samples more: 2/4 = 0.5 target-steps.
    assert best_responses(covers, [0], switch_margin=0.5)[0] == [0]
    assert best_responses(covers, [0], switch_margin=0.49)[0] == [1]
    choice, lost = best_responses(covers, [0], switch_margin=0.49)
    assert lost == pytest.approx(0.25)


def test_best_responses_ties_keep_the_current_choice_and_empty_teams_lose_nothing():
    covers = [_cov([[1, 0], [1, 0], [0, 1]])]
    assert best_responses(covers, [1], switch_margin=0.0)[0] == [1]
    assert best_responses([], [], 0.0) == ([], 0.0)


def test_best_responses_loss_is_the_share_of_samples_nobody_covers():
    # Two targets (M=2), two samples, two steps; one UAV with one candidate covering 3 of 8.
    cov = np.zeros((1, 2, 2, 2), dtype=bool)
    cov[0, 0, 0, :] = True
    cov[0, 1, 1, 0] = True
    _, lost = best_responses([cov], [0], 0.0)
    assert lost == pytest.approx(5 / 2)  # 5 uncovered sample-steps over 2 samples


# ---------------------------------------------------------------- the policy


def _snapshot(world, uavs, tracks):
    from planner.config import AlgorithmParams

    params = AlgorithmParams(
        sensing_threshold=0.55, xi=0.05, d_bar_m=20, d_min_m=5, alpha=0.5, beta=0.5,
        alpha_tilde=1.0, beta_tilde=1.0, h_bar=4, delta_m=5, sigma=0.4, gamma=0.85,
        initial_exploration=0.55, dt_o_s=4, dt_p_bar_s=2, learning_cycles=1,
        learning_steps=1, grid_resolution_m=2,
    )  # fmt: skip
    return Snapshot(20, 20.0, 1.0, tuple(tracks), tuple(uavs), world, params)


def _uav(i, x, y, heading):
    return UavPose(i, frozen_array([x, y]), heading, 1.5, 20.0, math.radians(90))


def _track(tid, start, velocity):
    t = np.arange(0.0, 8.01, 0.1)
    v = np.asarray(velocity, dtype=float)
    pts = np.asarray(start, dtype=float) + t[:, None] * v
    vel = np.repeat(v[None], len(t), 0)
    return TrackView.from_history(tid, t + 12.0, pts, vel, np.eye(4) * 0.1)


def test_it_leaves_a_target_it_cannot_keep_for_one_it_can():
    """One UAV (1.5 m/s, r = 20 m) heading north; T1 40 m ahead running north at 3 m/s (it can
    never be caught), T2 60 m behind coming north at 1 m/s (caught in about 16 s after a turn).
    The nearest target is T1; the look-ahead turns round, at the turn limit, for T2."""
    world = WorldMap(300.0, 400.0, [])
    snap = _snapshot(
        world,
        [_uav(1, 150.0, 150.0, math.pi / 2)],
        [_track("T1", (150.0, 166.0), (0.0, 3.0)), _track("T2", (150.0, 82.0), (0.0, 1.0))],
    )
    # With the pursuit candidates (off by default) first: the targets' futures spread by
    # σ₀ = 0.32 m only.
    chaser = LookaheadPolicy(growth=0.0, pursue_leads_s=PURSUE_LEADS_S)
    chaser.reset(None, np.random.default_rng(0))
    chaser.decide(snap)
    scores = chaser.last_candidates[0]
    for_t1 = [v for kind, target, v in scores if target == 0]
    for_t2 = [v for kind, target, v in scores if target == 1 and kind == "pursue"]
    assert len(for_t1) == 7 and max(for_t1) == 0.0  # 2 pursuits and 5 meeting points, all useless
    # Pursuing T2: closing at 2.5 m/s after the half-turn (two steps of 90°) from 60 m to 20 m
    # takes about 16 steps of the 30: about 14 covered, less the spread of the samples.
    assert 10.0 < max(for_t2) <= 15.0
    assert (chaser.last_choice[0].kind, chaser.last_choice[0].target) == ("pursue", 1)
    # By default there is no pursuit: flying to where T2 will be 5 s from now (and waiting
    # there) closes on it as fast, and covers as much.
    policy = LookaheadPolicy(growth=0.0)
    policy.reset(None, np.random.default_rng(0))
    action = policy.decide(snap)
    scores = policy.last_candidates[0]
    for_t1 = [v for kind, target, v in scores if target == 0]
    for_t2 = [v for kind, target, v in scores if target == 1]
    assert [kind for kind, _, _ in scores].count("pursue") == 0
    assert len(for_t1) == 5 and max(for_t1) == 0.0  # 5 meeting points, all useless
    assert 10.0 < max(for_t2) <= 15.0
    # The strategy alone sends its only UAV after the nearer lost target, T1 (acquisition), which
    # it can never catch; the look-ahead turns round for T2 at the turn limit instead.
    plan = policy.strategy.last_info.plans[0]
    assert (plan.case, plan.target_id) == ("acquire", "T1")
    assert abs(float(action[0])) == pytest.approx(math.radians(90))
    assert abs(float(plan.action_rad)) < math.radians(90)
    # Expected loss over the horizon: T1 all 30 steps, T2 until it is in range.
    assert 30.0 + 15.0 <= policy.last_expected_loss < 30.0 + 20.0
    # What it reports (the companion's plan line): the candidate it flies, not the strategy's
    # plan; T2 is 60 m away, out of the 20 m disc: red.
    flown = policy.last_info.plans[0]
    choice = policy.last_choice[0]
    assert (flown.state, flown.case, flown.target_id) == ("red", "meet", "T2") == (
        "red", choice.kind, "T2")  # fmt: skip
    assert choice.lead_s == 5.0
    assert flown.virtual_point_m.tolist() == choice.aims_m[0].tolist()
    assert flown.action_rad == float(action[0])


def test_without_tracks_it_flies_the_strategy():
    world = WorldMap(300.0, 300.0, [])
    snap = _snapshot(world, [_uav(1, 150.0, 100.0, 0.0), _uav(2, 100.0, 100.0, 1.0)], [])
    policy, strategy = LookaheadPolicy(), StrategyPolicy()
    policy.reset(None, np.random.default_rng(0))
    strategy.reset(None, np.random.default_rng(0))
    np.testing.assert_array_equal(policy.decide(snap), strategy.decide(snap))
    assert policy.last_choice == [] and policy.last_candidates == []


def test_with_an_infinite_margin_it_flies_the_strategy_bit_for_bit(small_mapping):
    small_mapping["time"]["steps"] = 25
    sc = scenario_from_mapping(small_mapping, "small")
    sim = Simulator(sc)
    a = sim.run(StrategyPolicy(), seed=3, steps=25)
    b = sim.run(LookaheadPolicy(switch_margin=math.inf), seed=3, steps=25)
    np.testing.assert_array_equal(a.heading_change_rad, b.heading_change_rad)
    np.testing.assert_array_equal(a.uav_position_m, b.uav_position_m)


def test_its_runs_are_reproducible_and_pass_the_safety_layer(small_mapping):
    small_mapping["time"]["steps"] = 30
    sc = scenario_from_mapping(small_mapping, "small")
    sim = Simulator(sc)
    a = sim.run(LookaheadPolicy(), seed=5, steps=30)
    b = sim.run(LookaheadPolicy(), seed=5, steps=30)
    np.testing.assert_array_equal(a.heading_change_rad, b.heading_change_rad)
    assert a.min_uav_separation_m >= sc.algorithm.d_min_m
    assert a.min_obstacle_clearance_m >= sc.algorithm.d_min_m


# ---------------------------------------------------------------- candidates and futures


def _two_targets_snapshot():
    world = WorldMap(400.0, 400.0, [])
    uavs = [_uav(1, 100.0, 100.0, 0.0), _uav(2, 300.0, 300.0, math.pi)]
    tracks = [_track("T1", (96.0, 140.0), (0.5, 0.0)), _track("T2", (300.0, 264.0), (0.0, -0.5))]
    return _snapshot(world, uavs, tracks)


def test_the_candidates_of_each_uav_and_where_they_aim():
    snap = _two_targets_snapshot()
    policy = LookaheadPolicy(growth=0.0, pursue_leads_s=PURSUE_LEADS_S)
    policy.reset(None, np.random.default_rng(1))
    policy.decide(snap)
    info = policy.strategy.last_info
    preds = policy.strategy.last_predictions
    h = policy.horizon_steps
    grid = np.arange(1.0, h + 1.0)
    lead_grid = np.unique(np.concatenate([grid, grid + 10.0, [5.0, 10.0, 20.0, 30.0, 45.0]]))
    _, modes, _, _ = policy._futures(snap, preds, grid, lead_grid)
    cands = policy._candidates(
        snap, info, modes, lead_grid, grid, snap.uav_positions_m(), snap.uav_headings_rad()
    )
    assert len(cands) == 2
    for j, cs in enumerate(cands):
        # strategy, hold, then per target (nearest first; one branch each in the open):
        # pursue 0 s and 10 s ahead, meet 5, 10, 20, 30, 45 s ahead.
        kinds = [(c.kind, c.target, c.lead_s) for c in cs]
        near = [0, 1] if j == 0 else [1, 0]
        want = [("strategy", None, 0.0), ("hold", None, 0.0)]
        for i in near:
            want += [("pursue", i, 0.0), ("pursue", i, 10.0)]
            want += [("meet", i, t) for t in (5.0, 10.0, 20.0, 30.0, 45.0)]
        assert kinds == want
        assert all(c.aims_m.shape == (h, 2) for c in cs)
        # The strategy's plan, rolled out as the strategy flies it (strategy_aims_m, by hand
        # below), from the virtual point it flies at now.
        u = snap.uavs[j]
        vp = info.plans[j].virtual_point_m
        want_aims = strategy_aims_m(u.position_m, u.speed_mps, snap.dt_s, vp,
                                    *policy.strategy.last_aim_sources[j], h)  # fmt: skip
        np.testing.assert_array_equal(cs[0].aims_m, want_aims)
        np.testing.assert_array_equal(cs[0].aims_m[0], vp)
        ahead = u.position_m + 1e3 * np.array([math.cos(u.heading_rad), math.sin(u.heading_rad)])
        np.testing.assert_allclose(cs[1].aims_m, np.repeat(ahead[None], h, 0))
    # T1's only path starts where the track is ((100, 140) at t = 20 s) and runs east at
    # 0.5 m/s.
    t1 = {(c.kind, c.lead_s): c.aims_m for c in cands[0] if c.target == 0}
    start = np.asarray(preds["T1"].paths[0].points_m[0])
    np.testing.assert_allclose(start, [100.0, 140.0], atol=1e-6)
    east = np.array([0.5, 0.0])
    np.testing.assert_allclose(t1[("pursue", 0.0)], start + grid[:, None] * east, atol=1e-6)
    np.testing.assert_allclose(t1[("pursue", 10.0)], start + (grid[:, None] + 10) * east, atol=1e-6)
    for lead in (5.0, 10.0, 20.0, 30.0, 45.0):
        np.testing.assert_allclose(t1[("meet", lead)], np.repeat([start + lead * east], h, 0),
                                   atol=1e-6)  # fmt: skip


def test_only_the_nearest_targets_get_candidates():
    snap = _two_targets_snapshot()
    policy = LookaheadPolicy(targets_per_uav=1)
    policy.reset(None, np.random.default_rng(1))
    policy.decide(snap)
    targets = [{t for _, t, _ in cs if t is not None} for cs in policy.last_candidates]
    assert targets == [{0}, {1}]


def test_the_sample_futures_spread_by_the_fused_covariance():
    """With no growth, every sample is its branch's path plus σ₀ z_s, σ₀² the mean of the
    fused position variances (here (4 + 9) / 2)."""
    snap = _two_targets_snapshot()
    tracks = tuple(
        TrackView(t.target_id, t.time_s, t.position_m, t.velocity_mps,
                  frozen_array(np.diag([4.0, 9.0, 1.0, 1.0])), t.history_time_s,
                  t.history_position_m, t.history_velocity_mps)
        for t in snap.tracks
    )  # fmt: skip
    snap = _snapshot(snap.world, list(snap.uavs), list(tracks))
    policy = LookaheadPolicy(growth=0.0, samples=6)
    policy.reset(None, np.random.default_rng(3))
    policy.decide(snap)
    grid = np.arange(1.0, 31.0)
    futures, modes, means, branch_of = policy._futures(snap, policy.strategy.last_predictions, grid, grid)
    assert futures.shape == (2, 6, 30, 2)
    sigma0 = math.sqrt((4.0 + 9.0) / 2.0)
    for i, tid in enumerate(("T1", "T2")):
        path = policy.strategy.last_predictions[tid].paths[0]
        mean = mode_positions(path.points_m, path.times_s, 0.5, grid, snap.world)
        want = mean[None] + sigma0 * policy._offsets[:, None, :]
        np.testing.assert_allclose(futures[i], want, atol=1e-6)
        np.testing.assert_allclose(modes[i][0][0], mean, atol=1e-6)
        assert modes[i][1].tolist() == [1.0]


class Misled(StrategyPolicy):
    """A strategy whose plan is useless: every UAV aims at the arena's corner (0, 0)."""

    def decide(self, snapshot):
        from dataclasses import replace

        super().decide(snapshot)
        corner = np.zeros(2)
        self.last_info = replace(
            self.last_info,
            plans=tuple(replace(p, virtual_point_m=corner) for p in self.last_info.plans),
        )
        return np.full(len(snapshot.uavs), 0.7)


def test_a_uav_that_leaves_the_strategy_flies_its_candidates_first_aim_safely():
    from planner.tactics.strategy_policy import steer_toward

    snap = _two_targets_snapshot()
    policy = LookaheadPolicy(strategy=Misled(), switch_margin=0.0)
    policy.reset(None, np.random.default_rng(1))
    action = policy.decide(snap)
    chosen = policy.last_choice
    assert [c.kind for c in chosen] != ["strategy", "strategy"]
    assert {c.target for c in chosen if c.kind != "strategy"} == {0, 1}  # one target each
    aims = np.array([c.aims_m[0] for c in chosen])
    a = snap.algorithm
    pm = policy.strategy.planning_map(snap.world, a.d_min_m, a.grid_resolution_m)
    steer = steer_toward(snap, pm, aims)
    for j, c in enumerate(chosen):
        assert action[j] == (0.7 if c.kind == "strategy" else steer.action_rad[j])
    # Each UAV can reach one target only, so the joint choice is each UAV's best candidate on
    # its own, and what the two leave uncovered of the 2 x 30 target-steps is the expected loss.
    alone = [[v for _, _, v in cs] for cs in policy.last_candidates]
    for j in range(2):
        best = policy.last_candidates[j][int(np.argmax(alone[j]))]
        assert (chosen[j].kind, chosen[j].target) == best[:2] and best[2] > 5.0
    assert policy.last_expected_loss == pytest.approx(60.0 - sum(max(a) for a in alone))
    # The record it reports has each UAV's flown choice, the strategy's plan where it kept it.
    for j, c in enumerate(chosen):
        plan = policy.last_info.plans[j]
        if c.kind == "strategy":
            assert plan == policy.strategy.last_info.plans[j]
        else:
            assert (plan.case, plan.target_id) == (c.kind, snap.tracks[c.target].target_id)
            assert plan.aim_m.tolist() == steer.aim_m[j].tolist()


def test_flown_info_replaces_the_plans_of_the_uavs_that_moved_by_hand():
    """Four UAVs (r = 20 m): UAV 1 at (150, 150) is 10 m from T1 (150, 160), UAV 2 at (50, 50)
    50 m from T2 (60, 99), UAV 4 at (250, 200) 15 m from T3 (250, 215) but behind a wall
    (y 205-210). UAV 2 meets T2 (red: out of its disc), UAV 1 pursues T1 (green), UAV 3 holds
    (yellow, no target), UAV 4 pursues T3 (red: no line of sight, eq. 2); given in the order
    2, 1, 3, 4."""
    world = WorldMap(300.0, 400.0, [[(240.0, 205.0), (260.0, 205.0), (260.0, 210.0),
                                      (240.0, 210.0)]])  # fmt: skip
    snap = _snapshot(world, [_uav(1, 150.0, 150.0, 0.0), _uav(2, 50.0, 50.0, 0.0),
                             _uav(3, 250.0, 300.0, 0.0), _uav(4, 250.0, 200.0, 0.0)],
                     [_track("T1", (150.0, 160.0), (0.0, 0.0)),
                      _track("T2", (60.0, 99.0), (0.0, 0.0)),
                      _track("T3", (250.0, 215.0), (0.0, 0.0))])  # fmt: skip
    strategy = StrategyPolicy()
    strategy.reset(None, np.random.default_rng(0))
    strategy.decide(snap)
    info = strategy.last_info
    points = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]])
    steer = Steering(points + 0.5, np.array([0.1, -0.2, 0.3, 0.4]),
                     np.array([True, False, True, True]), np.zeros((4, 13)))  # fmt: skip
    out = flown_info(info, snap, [1, 0, 2, 3], ["meet", "pursue", "hold", "pursue"],
                     [1, 0, None, 2], points, steer)  # fmt: skip
    got = [(p.uav_id, p.state, p.case, p.target_id, p.virtual_point_m.tolist(), p.aim_m.tolist(),
            p.action_rad, p.safe) for p in out.plans]  # fmt: skip
    assert got == [
        (1, "green", "pursue", "T1", [3.0, 4.0], [3.5, 4.5], -0.2, False),
        (2, "red", "meet", "T2", [1.0, 2.0], [1.5, 2.5], 0.1, True),
        (3, "yellow", "hold", None, [5.0, 6.0], [5.5, 6.5], 0.3, True),
        (4, "red", "pursue", "T3", [7.0, 8.0], [7.5, 8.5], 0.4, True),
    ]
    assert (out.step, out.time_s, out.intents, out.paths) == (
        info.step, info.time_s, info.intents, info.paths)  # fmt: skip
    assert flown_info(info, snap, [], [], [], np.zeros((0, 2)), steer) is info
    # Moving one UAV leaves the others' plans as the strategy made them.
    one = flown_info(info, snap, [2], ["hold"], [None], points[:1], steer)
    assert one.plans[:2] == info.plans[:2] and one.plans[3] == info.plans[3]
    assert one.plans[2].case == "hold"


def test_a_decision_without_tracks_clears_the_last_ones_record():
    """After a decision with tracks (an expected loss, candidates, choices), one without any
    leaves no stale record behind: nothing was planned."""
    snap = _two_targets_snapshot()
    policy = LookaheadPolicy()
    policy.reset(None, np.random.default_rng(1))
    policy.decide(snap)
    assert policy.last_expected_loss > 0 and policy.last_choice and policy.last_candidates
    policy.decide(replace(snap, tracks=()))
    assert policy.last_expected_loss == 0.0
    assert policy.last_choice == [] and policy.last_candidates == []


def test_reset_forgets_the_last_decision():
    snap = _two_targets_snapshot()
    policy = LookaheadPolicy()
    policy.reset(None, np.random.default_rng(1))
    policy.decide(snap)
    assert policy.last_choice and policy.last_candidates and policy.last_expected_loss > 0
    policy.reset(None, np.random.default_rng(1))
    assert policy.last_choice == [] and policy.last_candidates == []
    assert policy.last_expected_loss == 0.0


# ---------------------------------------------------------------- boundaries


def test_mode_positions_follow_the_paths_own_times_and_clip_every_edge():
    # The path's times say 1 m/s; asked at 3 m/s, the part inside the path still follows its
    # times, and only the part beyond it goes at the speed asked, along the last segment.
    pts = np.array([[50.0, 50.0], [50.0, 60.0], [60.0, 60.0]])
    times = np.array([0.0, 10.0, 20.0])
    got = mode_positions(pts, times, 3.0, np.array([5.0, 15.0, 20.0, 21.0]), OPEN)
    np.testing.assert_allclose(got, [[50, 55], [55, 60], [60, 60], [63, 60]], atol=1e-12)
    # A last segment shorter than a metre still sets the direction beyond the end.
    short = np.array([[50.0, 50.0], [50.0, 50.5]])
    got = mode_positions(short, np.array([0.0, 1.0]), 1.0, np.array([3.0]), OPEN)
    np.testing.assert_allclose(got, [[50.0, 52.5]], atol=1e-12)
    # A path that ends where it stopped (its last two points equal) holds there.
    held = np.array([[50.0, 50.0], [70.0, 50.0], [70.0, 50.0]])
    got = mode_positions(held, np.array([0.0, 10.0, 20.0]), 2.0, np.array([25.0, 90.0]), OPEN)
    np.testing.assert_array_equal(got, [[70.0, 50.0], [70.0, 50.0]])
    # Every edge of the arena: south-west beyond (0, 0), north beyond y = 100.
    sw = np.array([[10.0, 5.0], [5.0, 2.5]])
    got = mode_positions(sw, np.array([0.0, 1.0]), 5.0 * math.sqrt(1.25), np.array([3.0]), OPEN)
    np.testing.assert_allclose(got, [[0.0, 0.0]], atol=1e-12)
    north = np.array([[10.0, 90.0], [10.0, 95.0]])
    got = mode_positions(north, np.array([0.0, 1.0]), 5.0, np.array([4.0]), OPEN)
    np.testing.assert_allclose(got, [[10.0, 100.0]], atol=1e-12)


def test_future_samples_are_clipped_at_every_edge():
    modes = np.array([[[50.0, 50.0]]])
    offsets = np.array([[80.0, 0.0], [0.0, 80.0], [-80.0, -80.0], [-0.5, 0.25]])
    got = future_samples(modes, np.array([1.0]), np.array([1.0]), offsets, OPEN)
    np.testing.assert_allclose(
        got[:, 0], [[100.0, 50.0], [50.0, 100.0], [0.0, 0.0], [49.5, 50.25]], atol=1e-12
    )


def test_fly_toward_arrival_is_within_one_step_of_the_aim_at_any_step_length():
    # An aim exactly one step (V dt = 2 x 0.5 m) away, 90° off the heading, with a 45° limit:
    # it counts as reached, so the UAV is put on it rather than turned 45° and flown on.
    got = fly_toward(
        np.array([[0.0, 0.0], [10.0, 10.0]]), np.array([0.0, 0.0]), np.array([2.0, 2.0]),
        np.array([math.pi / 4, math.pi / 4]), np.array([[[0.0, 1.0]], [[10.0, 12.0]]]), 0.5,
    )  # fmt: skip
    np.testing.assert_allclose(got[0, 0], [0.0, 1.0], atol=1e-12)
    # The second UAV's aim is 2 m away: not reached; it turns 45° and flies 1 m.
    h = math.sqrt(0.5)
    np.testing.assert_allclose(got[1, 0], [10.0 + h, 10.0 + h], atol=1e-12)


def test_fly_toward_keeps_the_heading_of_a_uav_holding_on_its_aim():
    # Step 1: the aim (0, 0.5) is within the step, the UAV holds there, heading still east.
    # Step 2: the aim bears -0.5 rad; with the 0.3 rad limit it turns to -0.3 rad. (Had the
    # hold turned it toward the first aim, 0.3 rad north of east, it would turn back to 0.)
    aims = np.array([[[0.0, 0.5], [100.0 * math.cos(-0.5), 0.5 + 100.0 * math.sin(-0.5)]]])
    got = fly_toward(np.zeros((1, 2)), np.zeros(1), np.ones(1), np.array([0.3]), aims, 1.0)
    np.testing.assert_allclose(got[0, 0], [0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(got[0, 1], [math.cos(-0.3), 0.5 + math.sin(-0.3)], atol=1e-12)


def test_best_responses_go_on_until_no_uav_changes():
    # Six samples. Round 1: UAV 0 leaves {0, 1} (which UAV 1 covers) for {2, 3}; UAV 1 then
    # takes {1..5} (3 new against 2). Round 2: UAV 0's best is back on {0, 1} (sample 0), and
    # then nothing changes. Stopping after round 1 would leave sample 0 uncovered.
    covers = [
        _cov([[1, 1, 0, 0, 0, 0], [0, 0, 1, 1, 0, 0], [0, 0, 0, 0, 1, 0]]),
        _cov([[1, 1, 0, 0, 0, 0], [0, 1, 1, 1, 1, 1]]),
    ]
    choice, lost = best_responses(covers, [0, 0], switch_margin=0.0)
    assert choice == [0, 1] and lost == 0.0
    choice, lost = best_responses(covers, [0, 0], switch_margin=0.0, rounds=1)
    assert choice == [1, 1] and lost == pytest.approx(1 / 6)


class MisledLast(StrategyPolicy):
    """The strategy, except that the last UAV's plan is useless: it aims at (0, 0) and its
    action is a fixed 0.7 rad."""

    def decide(self, snapshot):
        from dataclasses import replace

        actions = np.array(super().decide(snapshot), dtype=float)
        plans = list(self.last_info.plans)
        plans[-1] = replace(plans[-1], virtual_point_m=np.zeros(2))
        self.last_info = replace(self.last_info, plans=tuple(plans))
        actions[-1] = 0.7
        self.base_actions = actions.copy()
        return actions


def test_a_team_where_one_uav_keeps_the_strategy_and_one_leaves_it():
    from planner.tactics.strategy_policy import steer_toward

    world = WorldMap(400.0, 400.0, [])
    uavs = [_uav(1, 100.0, 128.0, 0.0), _uav(2, 300.0, 300.0, math.pi)]
    tracks = [_track("T1", (96.0, 140.0), (0.5, 0.0)), _track("T2", (300.0, 264.0), (0.0, -0.5))]
    snap = _snapshot(world, uavs, tracks)
    # UAV 1's plan (already on T1) is within 3 target-steps of its best candidate; UAV 2's
    # useless plan is 7.5 short of its own.
    policy = LookaheadPolicy(strategy=MisledLast(), switch_margin=3.0)
    policy.reset(None, np.random.default_rng(1))
    action = policy.decide(snap)
    first, last = policy.last_choice
    assert first.kind == "strategy" and last.kind != "strategy" and last.target == 1
    a = snap.algorithm
    pm = policy.strategy.planning_map(snap.world, a.d_min_m, a.grid_resolution_m)
    aims = np.array([policy.strategy.last_info.plans[0].virtual_point_m, last.aims_m[0]])
    steer = steer_toward(snap, pm, aims)
    assert action[0] == policy.strategy.base_actions[0]  # the strategy's own action, unchanged
    assert action[1] == steer.action_rad[1] != 0.7


def test_branches_below_a_quarter_get_no_candidates_unless_most_likely():
    """Three UAVs and a target running at the box: its prediction branches round it. Each
    branch has candidates of its own if it has probability >= 0.25 or is the most likely."""
    world = WorldMap(300.0, 200.0, [[(140.0, 80.0), (160.0, 80.0), (160.0, 120.0), (140.0, 120.0)]])
    uavs = [_uav(1, 100.0, 60.0, 0.0), _uav(2, 100.0, 140.0, 0.0), _uav(3, 60.0, 100.0, 0.0)]
    snap = _snapshot(world, uavs, [_track("T1", (104.0, 103.0), (2.0, 0.0))])
    policy = LookaheadPolicy()
    policy.reset(None, np.random.default_rng(1))
    policy.decide(snap)
    probs = [p.probability for p in policy.strategy.last_predictions["T1"].paths]
    assert len(probs) == 2
    want = {b for b, p in enumerate(probs) if p >= 0.25 or b == int(np.argmax(probs))}
    grid = np.arange(1.0, 31.0)
    lead_grid = np.unique(np.concatenate([grid, grid + 10.0, [5.0, 10.0, 20.0, 30.0, 45.0]]))
    _, modes, _, _ = policy._futures(snap, policy.strategy.last_predictions, grid, lead_grid)
    cands = policy._candidates(snap, policy.strategy.last_info, modes, lead_grid, grid,
                               snap.uav_positions_m(), snap.uav_headings_rad())  # fmt: skip
    for cs in cands:
        got = {c.branch for c in cs if c.target == 0}
        assert got == want
        assert len([c for c in cs if c.target == 0]) == 5 * len(want)  # 5 meeting points
        for c in cs:
            if c.target == 0 and c.kind == "meet" and c.lead_s == 20.0:
                k = int(np.searchsorted(lead_grid, 20.0))
                np.testing.assert_array_equal(c.aims_m[0], modes[0][0][c.branch][k])
    # Each UAV's scores come from its own rolled-out candidates (three blocks, in order).
    assert [len(s) for s in policy.last_candidates] == [len(cs) for cs in cands]


def test_with_line_of_sight_a_target_behind_an_obstacle_counts_less():
    """A thin wall between the UAV and a target 16 m away: without line of sight the samples
    behind the wall count as covered; with it, not, for some candidates, and never more."""
    world = WorldMap(300.0, 200.0, [[(140.0, 40.0), (142.0, 40.0), (142.0, 160.0), (140.0, 160.0)]])
    uavs = [_uav(1, 130.0, 100.0, math.pi / 2)]
    snap = _snapshot(world, uavs, [_track("T1", (146.0, 96.0), (0.0, 0.5))])
    values = {}
    for los in (False, True):
        policy = LookaheadPolicy(line_of_sight=los, growth=0.0)
        policy.reset(None, np.random.default_rng(1))
        policy.decide(snap)
        values[los] = np.array([v for _, _, v in policy.last_candidates[0]])
    assert (values[True] <= values[False]).all() and (values[True] < values[False]).any()


def test_the_strategys_plan_is_rolled_out_as_the_strategy_flies_it():
    """strategy_aims_m by hand, V = 2 m/s, Δt = 1 s, 4 steps.
    - A relay plan from (0, 0) to meet at (4, 0), then along +y: arrival τ = 2 s, so (2, 0),
      (4, 0), then (4, 2), (4, 4).
    - A Def. 6 choice on the curve (0, 0) → (10, 0) → (10, 10) with P̃ at (6, 0): P̃ now, then
      2 m further each step round the corner: (6, 0), (8, 0), (10, 0), (10, 2); from (9, 0), the
      curve's end holds it: (9, 0), (10, 1), (10, 3), (10, 5); from (10, 9): (10, 9), (10, 10)...
    - Neither (a pursuer, a UAV not involved): P̃ held."""
    from planner.tactics.relay import RelayPlan
    from planner.tactics.strategy import Choice

    plan = RelayPlan(0, 2.0, np.array([4.0, 0.0]), 2.0, np.array([0.0, 1.0]), 1.0)
    got = strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([4.0, 0.0]), plan, None, 4)
    np.testing.assert_allclose(got, [[2.0, 0.0], [4.0, 0.0], [4.0, 2.0], [4.0, 4.0]])
    curve = Choice("b", "T1", "trunk", np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    got = strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([6.0, 0.0]), None, curve, 4)
    np.testing.assert_allclose(got, [[6.0, 0.0], [8.0, 0.0], [10.0, 0.0], [10.0, 2.0]])
    got = strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([9.0, 0.0]), None, curve, 4)
    np.testing.assert_allclose(got, [[9.0, 0.0], [10.0, 1.0], [10.0, 3.0], [10.0, 5.0]])
    got = strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([10.0, 9.0]), None, curve, 3)
    np.testing.assert_allclose(got, [[10.0, 9.0], [10.0, 10.0], [10.0, 10.0]])
    # Steps of Δt = 0.5 s: V·Δt = 1 m along the curve, and the plan's positions every 0.5 s.
    got = strategy_aims_m(np.zeros(2), 2.0, 0.5, np.array([6.0, 0.0]), None, curve, 3)
    np.testing.assert_allclose(got, [[6.0, 0.0], [7.0, 0.0], [8.0, 0.0]])
    got = strategy_aims_m(np.zeros(2), 2.0, 0.5, np.array([4.0, 0.0]), plan, None, 3)
    np.testing.assert_allclose(got, [[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    # A relay plan overrides the curve (the strategy flies the plan), and with neither P̃ holds.
    got = strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([4.0, 0.0]), plan, curve, 2)
    np.testing.assert_allclose(got, [[2.0, 0.0], [4.0, 0.0]])
    got = strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([3.0, 7.0]), None, None, 3)
    np.testing.assert_array_equal(got, [[3.0, 7.0]] * 3)


@pytest.mark.slow
def test_the_strategy_candidate_follows_each_uavs_own_plan(flown_to):
    """On the paper's scenario 2 (world seed 0), by step 20 some UAVs fly relay plans and some
    Def. 6 choices: each UAV's strategy candidate is its own plan rolled out, and a relay plan's
    rollout moves (where holding its aim point would not)."""
    policy = LookaheadPolicy()
    snap = flown_to("configs/scenario2.yaml", policy, 20)
    policy.decide(snap)
    sources = policy.strategy.last_aim_sources
    assert len(sources) == len(snap.uavs)
    kinds = {("relay" if p is not None else "def6" if c is not None else "none") for p, c in sources}
    assert "relay" in kinds
    info = policy.strategy.last_info
    h = policy.horizon_steps
    grid = snap.dt_s * np.arange(1, h + 1)
    lead_grid = np.unique(np.concatenate([grid, [5.0, 10.0, 20.0, 30.0, 45.0]]))
    _, modes, _, _ = policy._futures(snap, policy.strategy.last_predictions, grid, lead_grid)
    cands = policy._candidates(snap, info, modes, lead_grid, grid, snap.uav_positions_m(),
                               snap.uav_headings_rad())  # fmt: skip
    for j, (plan, choice) in enumerate(sources):
        u = snap.uavs[j]
        want = strategy_aims_m(u.position_m, u.speed_mps, snap.dt_s,
                               info.plans[j].virtual_point_m, plan, choice, h)  # fmt: skip
        np.testing.assert_array_equal(cands[j][0].aims_m, want)
        if plan is not None:
            # It flies on after its meeting point (V·(H - 1) along its two legs).
            assert np.linalg.norm(want[-1] - want[0]) > 0.5 * u.speed_mps * (h - 1)
