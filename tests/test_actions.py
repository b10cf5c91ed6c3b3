"""The action set of eq. (26) and the safe steering choice (planner/tactics/actions.py), by hand.

Geometry of small_mapping: a 300 m x 120 m arena, one box spanning x 140..160, y 50..70;
d_min = 5 m (Sect. 2.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.tactics.actions import (
    ACTIONS_RAD,
    SAFETY_MARGIN_M,
    action_end_points,
    action_margins_m,
    safe_action_toward,
)
from planner.world.geometry import WorldMap

NO_OTHERS = (np.zeros((0, 2)), np.zeros(0), np.zeros(0))


@pytest.fixture
def world(small_mapping):
    return WorldMap.from_scenario(scenario_from_mapping(small_mapping, "small"))


def test_eq26_action_set():
    assert np.degrees(ACTIONS_RAD).round(9).tolist() == [
        0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90
    ]
    assert SAFETY_MARGIN_M == 1.0


def test_end_points_along_one_and_two_steps():
    # Speed 2 m/s, Δt = 1 s: 5 points per step, at 0.4, 0.8, ... m.
    pts = action_end_points(np.array([10.0, 20.0]), 0.0, 2.0, 1.0, np.radians([0.0, 90.0]))
    assert pts.shape == (2, 5, 2)
    assert pts[0] == pytest.approx(np.array([[10.4, 20], [10.8, 20], [11.2, 20], [11.6, 20],
                                             [12.0, 20]]), abs=1e-12)  # fmt: skip
    assert pts[1] == pytest.approx(np.array([[10, 20.4], [10, 20.8], [10, 21.2], [10, 21.6],
                                             [10, 22.0]]), abs=1e-12)  # fmt: skip
    two = action_end_points(np.array([0.0, 0.0]), math.pi, 1.0, 2.0, steps=2)
    assert two.shape == (13, 10, 2)
    assert two[0, :, 0] == pytest.approx(-0.4 * np.arange(1, 11))
    assert two[0, :, 1] == pytest.approx(np.zeros(10), abs=1e-12)


def test_margins_against_the_box_and_each_wall(world):
    # Heading east from (100, 60): after 2 steps at 1.5 m/s, x = 103, 37 m from the box: 32.
    m = action_margins_m(np.array([100.0, 60.0]), 0.0, 1.5, 1.0, world, *NO_OTHERS, 5.0)
    assert m.shape == (13,)
    assert m[0] == pytest.approx(32.0)
    # Straight north (+90°) from there: 40 m from the box's west face: 35 (north wall 57 m).
    assert m[11] == pytest.approx(35.0)
    # The geofence: straight on toward each wall from 4 m, ending 1 m inside it.
    for pos, head in [((4.0, 30.0), math.pi), ((296.0, 30.0), 0.0), ((30.0, 4.0), -math.pi / 2),
                      ((30.0, 116.0), math.pi / 2)]:  # fmt: skip
        m = action_margins_m(np.array(pos), head, 1.5, 1.0, world, *NO_OTHERS, 5.0)
        assert m[0] == pytest.approx(1.0, abs=1e-9)
    # One step only: 2.5 m inside.
    m = action_margins_m(np.array([4.0, 30.0]), math.pi, 1.5, 1.0, world, *NO_OTHERS, 5.0, steps=1)
    assert m[0] == pytest.approx(2.5, abs=1e-9)
    # d_min counts against obstacles, not against the geofence.
    m = action_margins_m(np.array([4.0, 30.0]), math.pi, 1.5, 1.0, world, *NO_OTHERS, 8.0)
    assert m[0] == pytest.approx(1.0, abs=1e-9)


def _margins_by_definition(pos, head, speed, dt, world, others, oh, ov, d_min, steps=2):
    """The margins of eq. (26)'s actions, one action at a time: what action_margins_m gives,
    written again from its definition."""
    pts = action_end_points(pos, head, speed, dt, steps=steps)
    k = pts.shape[1]
    out = []
    for row in pts:
        clear = world.obstacle_distance_m(row) - d_min
        inside = np.minimum.reduce([row[:, 0], world.width_m - row[:, 0], row[:, 1],
                                    world.height_m - row[:, 1]])  # fmt: skip
        margin = np.minimum(clear, inside)
        frac = np.linspace(1.0 / (k / steps), float(steps), k)
        for o, h, v in zip(others, oh, ov, strict=True):
            path = o + v * dt * frac[:, None] * np.array([math.cos(h), math.sin(h)])
            margin = np.minimum(margin, np.linalg.norm(row - path, axis=1) - d_min)
        out.append(margin.min())
    return np.array(out)


def test_margins_are_their_definition_point_by_point(world):
    # The margins against their definition written again one action at a time, to the last
    # bit: near the box, by the walls, among other UAVs and in the open.
    rng = np.random.default_rng(11)
    near = 0
    for _ in range(300):
        pos = rng.uniform([2.0, 2.0], [world.width_m - 2.0, world.height_m - 2.0])
        head = rng.uniform(-math.pi, math.pi)
        n = int(rng.integers(0, 4))
        others = pos + rng.uniform(-40.0, 40.0, (n, 2))
        oh, ov = rng.uniform(-math.pi, math.pi, n), rng.uniform(0.5, 2.5, n)
        d_min = float(rng.uniform(2.0, 10.0))
        got = action_margins_m(pos, head, 1.5, 1.0, world, others, oh, ov, d_min)
        want = _margins_by_definition(pos, head, 1.5, 1.0, world, others, oh, ov, d_min)
        assert np.array_equal(got, want)
        near += bool((world.obstacle_distance_m(pos[None]) < 20.0)[0])
    assert near > 20  # the obstacles were in play, not only the walls


def test_margins_against_other_uavs_predicted_straight(world):
    # Head-on, 12 m apart, both at 1.5 m/s: after the 2 steps 6 m apart: margin 1 m.
    others = (np.array([[112.0, 30.0]]), np.array([math.pi]), np.array([1.5]))
    m = action_margins_m(np.array([100.0, 30.0]), 0.0, 1.5, 1.0, world, *others, 5.0)
    assert m[0] == pytest.approx(1.0, abs=1e-9)
    # A follower 6 m behind, same heading and speed: always 6 m: margin 1 m (time-aligned).
    others = (np.array([[94.0, 30.0]]), np.array([0.0]), np.array([1.5]))
    m = action_margins_m(np.array([100.0, 30.0]), 0.0, 1.5, 1.0, world, *others, 5.0)
    assert m[0] == pytest.approx(1.0, abs=1e-9)
    # The nearest of two others counts; a stationary one (speed 0) 8 m ahead: end point 5 m off.
    others = (np.array([[108.0, 30.0], [100.0, 90.0]]), np.array([0.0, 0.0]),
              np.array([0.0, 1.5]))  # fmt: skip
    m = action_margins_m(np.array([100.0, 30.0]), 0.0, 1.5, 1.0, world, *others, 5.0)
    assert m[0] == pytest.approx(0.0, abs=1e-9)


def test_safe_action_toward_the_aim(world):
    pos = np.array([100.0, 30.0])
    # Aim 45° to the left: the +45° action ends exactly on the way there.
    a, ok = safe_action_toward(pos, 0.0, 1.5, math.pi / 2, 1.0, np.array([110.0, 40.0]), world,
                               *NO_OTHERS, 5.0)  # fmt: skip
    assert ok and a == pytest.approx(math.radians(45))
    # Aim behind to the right: the hardest right turn, -90°.
    a, ok = safe_action_toward(pos, 0.0, 1.5, math.pi / 2, 1.0, np.array([90.0, 20.0]), world,
                               *NO_OTHERS, 5.0)  # fmt: skip
    assert ok and a == pytest.approx(math.radians(-90))
    # ... with a turn limit of 30° (inclusive): -30°.
    a, ok = safe_action_toward(pos, 0.0, 1.5, math.radians(30), 1.0, np.array([90.0, 20.0]),
                               world, *NO_OTHERS, 5.0)  # fmt: skip
    assert ok and a == pytest.approx(math.radians(-30))


def test_safe_action_skips_unsafe_ones_and_takes_a_margin_of_exactly_1_m(world):
    # 4 m from the west wall heading west, aim far west: straight on ends 1 m inside the arena,
    # margin exactly 1 m = SAFETY_MARGIN_M: still safe, so it is taken.
    a, ok = safe_action_toward(np.array([4.0, 30.0]), math.pi, 1.5, math.pi / 2, 1.0,
                               np.array([-100.0, 30.0]), world, *NO_OTHERS, 5.0)  # fmt: skip
    assert ok and a == 0.0
    # 3.5 m from it: straight on (0.5 m) and ±15° (0.5 + 3 (1 - cos 15°) = 0.60 m) are unsafe;
    # ±30° ends 3.5 - 3 cos 30° = 0.90 m inside: unsafe; ±45°: 1.38 m: the nearest safe to the
    # aim, +45° first in the action order.
    a, ok = safe_action_toward(np.array([3.5, 30.0]), math.pi, 1.5, math.pi / 2, 1.0,
                               np.array([-100.0, 30.0]), world, *NO_OTHERS, 5.0)  # fmt: skip
    assert ok and abs(a) == pytest.approx(math.radians(45))
    # Nothing safe (1 m from the wall, turn limit 15°): the largest margin, reported as unsafe.
    a, ok = safe_action_toward(np.array([1.0, 30.0]), math.pi, 1.5, math.radians(15), 1.0,
                               np.array([-100.0, 30.0]), world, *NO_OTHERS, 5.0)  # fmt: skip
    assert not ok and abs(a) == pytest.approx(math.radians(15))


def test_steps_of_two_seconds_and_a_northward_heading(world):
    # Δt = 2 s: head-on, 24 m apart at 1.5 m/s each: after 2 steps (4 s) 12 m apart: margin 7.
    others = (np.array([[124.0, 30.0]]), np.array([math.pi]), np.array([1.5]))
    m = action_margins_m(np.array([100.0, 30.0]), 0.0, 1.5, 2.0, world, *others, 5.0)
    assert m[0] == pytest.approx(7.0, abs=1e-9)
    # Heading north, aim to the north-west: +45° (a left turn), not -45°.
    a, ok = safe_action_toward(np.array([100.0, 30.0]), math.pi / 2, 1.5, math.pi / 2, 2.0,
                               np.array([90.0, 40.0]), world, *NO_OTHERS, 5.0)  # fmt: skip
    assert ok and a == pytest.approx(math.radians(45))
