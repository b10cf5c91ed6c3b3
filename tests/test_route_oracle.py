"""The route oracle (planner/sim/route_oracle.py): the rest of a scripted route from a track's
nearest point on it, and the strategy policy's long-range prediction walked along that rest,
all by hand on small routes."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.route_oracle import RouteOraclePolicy, remaining_route_m
from planner.sim.snapshot import TrackView

#: The trunk direction the prediction stage would give; long_future falls back on it.
TRUNK = np.array([0.6, 0.8])


# --------------------------------------------------------------------------- remaining_route_m


def _rest(route, position):
    return remaining_route_m(np.array(route, dtype=float), np.array(position, dtype=float))


def test_a_single_point_route_is_that_point():
    np.testing.assert_array_equal(_rest([[5, 5]], [1, 2]), [[1, 2], [5, 5]])


def test_projection_on_a_leg_that_does_not_start_at_the_origin():
    np.testing.assert_array_equal(
        _rest([[20, 10], [30, 10]], [25, 13]), [[25, 13], [25, 10], [30, 10]]
    )
    # Before the first vertex and past the last one, the projection stops at the route's ends.
    np.testing.assert_array_equal(_rest([[0, 0], [10, 0]], [-3, 4]), [[-3, 4], [0, 0], [10, 0]])
    np.testing.assert_array_equal(_rest([[0, 0], [10, 0]], [12, 1]), [[12, 1], [10, 0], [10, 0]])


def test_a_short_leg_is_projected_on():
    np.testing.assert_array_equal(
        _rest([[0, 0], [0.5, 0]], [0.25, 1]), [[0.25, 1], [0.25, 0], [0.5, 0]]
    )
    # Just over 1e-6 m long: still a leg.
    np.testing.assert_array_equal(
        _rest([[0, 0], [2e-6, 0]], [1e-6, 1]), [[1e-6, 1], [1e-6, 0], [2e-6, 0]]
    )


@pytest.mark.parametrize("length", [1e-6, 5e-7])  # 1e-6 ** 2 == 1e-12 exactly in binary64
def test_a_leg_at_most_1e_6_m_long_counts_as_its_first_vertex(length):
    assert length * length <= 1e-12
    np.testing.assert_array_equal(
        _rest([[0, 0], [length, 0]], [length / 2, 1]), [[length / 2, 1], [0, 0], [length, 0]]
    )


def test_a_repeated_vertex_is_skipped_without_dividing_by_zero():
    np.testing.assert_array_equal(
        _rest([[0, 0], [0, 0], [10, 0]], [3, 4]), [[3, 4], [3, 0], [10, 0]]
    )


def test_a_tie_between_two_legs_goes_to_the_earlier_one():
    # (12, -2) is sqrt(8) from the corner (10, 0) on both legs.
    np.testing.assert_array_equal(
        _rest([[0, 0], [10, 0], [10, 10]], [12, -2]), [[12, -2], [10, 0], [10, 0], [10, 10]]
    )


def test_a_float32_route_is_worked_in_double_precision():
    route32 = np.array([[0.0, 0.0], [3.0, 0.1]], dtype=np.float32)
    p = np.array([1.0, 1.0])
    got = remaining_route_m(route32, p)
    assert got.dtype == np.float64
    # The projection of (1, 1) on the float32 route's values, worked in float64 by hand.
    a, b = route32.astype(np.float64)
    seg = b - a
    u = float((p - a) @ seg) / float(seg @ seg)
    np.testing.assert_array_equal(got, np.vstack([p, a + u * seg, b]))


# --------------------------------------------------------------------------- long_future


def _policy(small_mapping, routes):
    """The route oracle reset on the small scenario with one target per (id, start, points)."""
    base = small_mapping["targets"][0]
    small_mapping["targets"] = [
        {
            **base,
            "id": tid,
            "start_m": list(start),
            "behaviour": {"kind": "waypoints", "points_m": pts},
        }
        for tid, start, pts in routes
    ]
    policy = RouteOraclePolicy()
    policy.reset(scenario_from_mapping(small_mapping, "s"), np.random.default_rng(0))
    return policy


def _track(tid, position, velocity):
    return TrackView.from_history(tid, np.array([0.0]), np.array([position]), np.array([velocity]))


def _future(policy, tid, position, velocity, horizon_s):
    return policy.long_future(
        _track(tid, position, velocity), SimpleNamespace(direction=TRUNK), horizon_s
    )


#: An L-shaped route: east 40 m from (60, 60), then north 40 m; and a second target elsewhere.
L_ROUTE = [("T1", (60, 60), [[100, 60], [100, 100]]), ("T2", (200, 20), [[250, 20]])]


def test_long_future_walks_the_rest_of_the_route_at_the_track_speed(small_mapping):
    policy = _policy(small_mapping, L_ROUTE)
    # 2 m north of the first leg at 5 m/s: (70, 60) at 0.4 s, (100, 60) at 6.4 s, (100, 100)
    # at 14.4 s, then held there.
    future, direction = _future(policy, "T1", (70, 62), (3, 4), 20.0)
    expected = (
        [[70, 62]]
        + [[70 + 5 * (t - 0.4), 60] for t in range(1, 7)]
        + [[100, 60 + 5 * (t - 6.4)] for t in range(7, 15)]
        + [[100, 100]] * 6
    )
    assert future.shape == (21, 2)
    np.testing.assert_allclose(future, expected, rtol=0, atol=1e-12)
    # The direction: from now to 5 s ahead, (93, 60) - (70, 62).
    np.testing.assert_allclose(direction, np.array([23, -2]) / math.sqrt(533), rtol=1e-12)
    # The other target's own route: 10 m along it, east.
    future, direction = _future(policy, "T2", (210, 20), (-4, 0), 3.0)
    np.testing.assert_allclose(future, [[210, 20], [214, 20], [218, 20], [222, 20]], atol=1e-12)
    np.testing.assert_allclose(direction, [1, 0], atol=1e-15)


@pytest.mark.parametrize(
    ("horizon", "expected", "ahead"),
    [
        (0.0, [[70, 62]], None),  # one point: no direction from the route
        (1.0, [[70, 62], [73, 60]], [3, -2]),
        (3.0, [[70, 62], [73, 60], [78, 60], [83, 60]], [13, -2]),
    ],
)
def test_long_future_over_short_horizons_takes_the_last_point(
    small_mapping, horizon, expected, ahead
):
    policy = _policy(small_mapping, L_ROUTE)
    future, direction = _future(policy, "T1", (70, 62), (3, 4), horizon)
    np.testing.assert_allclose(future, expected, rtol=0, atol=1e-12)
    if ahead is None:
        np.testing.assert_array_equal(direction, TRUNK)
    else:
        np.testing.assert_allclose(direction, np.array(ahead) / np.linalg.norm(ahead), rtol=1e-12)


@pytest.mark.parametrize("velocity", [(0.0, 0.0), (0.03, 0.04)])
def test_a_slow_track_walks_the_route_at_0_1_mps(small_mapping, velocity):
    policy = _policy(small_mapping, L_ROUTE)
    # Half a metre north of the first leg: 5 s to reach it at 0.1 m/s, then east along it.
    future, direction = _future(policy, "T1", (70, 60.5), velocity, 20.0)
    expected = [[70, 60.5 - 0.1 * t] for t in range(6)] + [
        [70 + 0.1 * (t - 5), 60] for t in range(6, 21)
    ]
    np.testing.assert_allclose(future, expected, rtol=0, atol=1e-12)
    # 0.5 m in 5 s, south: a unit vector even though the target moved less than a metre.
    np.testing.assert_allclose(direction, [0, -1], atol=1e-12)


def test_a_track_on_the_route_starts_from_its_own_position(small_mapping):
    policy = _policy(small_mapping, L_ROUTE)
    future, direction = _future(policy, "T1", (70, 60), (2, 0), 4.0)
    np.testing.assert_allclose(
        future, [[70, 60], [72, 60], [74, 60], [76, 60], [78, 60]], atol=1e-12
    )
    np.testing.assert_allclose(direction, [1, 0], atol=1e-15)


def test_at_the_end_of_its_route_the_target_is_held_and_keeps_the_trunk_direction(small_mapping):
    policy = _policy(small_mapping, L_ROUTE)
    future, direction = _future(policy, "T1", (100, 100), (0, 2), 20.0)
    np.testing.assert_array_equal(future, [[100, 100]] * 21)
    np.testing.assert_array_equal(direction, TRUNK)


def test_a_gap_of_1e_9_m_to_the_route_counts_as_none(small_mapping):
    # Route on the arena's edge y = 0, so that 1e-9 m off it is exact.
    policy = _policy(small_mapping, [("T1", (60, 0), [[100, 0]])])
    future, _ = _future(policy, "T1", (70, 1e-9), (5, 0), 8.0)
    # Straight from the track to (100, 0), 30 + 1e-9 m at 5 m/s: no stop at (70, 0) first.
    arrive = (30 + 1e-9) / 5
    t = np.arange(9.0)
    frac = np.minimum(t / arrive, 1.0)
    np.testing.assert_allclose(future[:, 0], 70 + 30 * frac, rtol=1e-12)
    np.testing.assert_allclose(future[:, 1], 1e-9 * (1 - frac), rtol=1e-6, atol=1e-20)
    assert future[1, 1] > 0


@pytest.mark.parametrize(("back_to", "direction"), [(1e-9, TRUNK), (2e-9, np.array([1.0, 0.0]))])
def test_a_route_back_to_within_1e_9_m_gives_no_direction(small_mapping, back_to, direction):
    # Out 10 m along the arena's edge x = 0 and back to back_to m from the start within 5 s.
    policy = _policy(small_mapping, [("T1", (0, 60), [[10, 60], [back_to, 60]])])
    future, got = _future(policy, "T1", (0, 60), (5, 0), 6.0)
    np.testing.assert_allclose(future[:4], [[0, 60], [5, 60], [10, 60], [5, 60]], atol=1e-8)
    np.testing.assert_array_equal(future[5], [back_to, 60])
    np.testing.assert_array_equal(got, direction)
