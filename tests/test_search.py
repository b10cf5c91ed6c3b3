"""Search when the tracks go stale (planner/tactics/search.py): dead reckoning by the
constant-velocity model of eq. (3) (X(t + a) = X(t) + a V), held in the arena, and the search
aim (the centre while far, a quarter turn ahead on the circle once inside)."""

import math

import numpy as np
import pytest

from planner.sim.snapshot import TrackView
from planner.tactics import search
from planner.world.geometry import WorldMap

WORLD = WorldMap(100, 50, [])


def _track(t, xy, v):
    return TrackView.from_history("T1", np.array([t]), np.array([xy]), np.array([v]))


def test_stale_after_three_seconds():
    assert search.STALE_AFTER_S == 3.0


def test_track_age_is_time_since_the_estimate():
    assert search.track_age_s(_track(4.0, [0, 0], [0, 0]), 6.5) == 2.5
    assert search.track_age_s(_track(4.0, [0, 0], [0, 0]), 4.0) == 0.0


def test_dead_reckoning_by_constant_velocity():
    # From (10, 20) at (2, -1) m/s, estimated at t = 1: at t = 4, (10 + 3*2, 20 - 3*1) = (16, 17).
    p = search.predicted_position_m(_track(1.0, [10, 20], [2, -1]), 4.0, WORLD)
    assert p.tolist() == [16.0, 17.0]


@pytest.mark.parametrize(
    ("xy", "v", "expected"),
    [([90, 40], [5, 5], [100.0, 50.0]),  # (115, 65) held at the far corner
     ([10, 10], [-5, -5], [0.0, 0.0]),  # (-5, -5) held at the origin
     ([90, 10], [5, -5], [100.0, 0.0]),  # x beyond the width, y below 0
     ([10, 40], [-5, 5], [0.0, 50.0])],
)  # fmt: skip
def test_dead_reckoning_is_held_inside_the_arena(xy, v, expected):
    assert search.predicted_position_m(_track(0.0, xy, v), 3.0, WORLD).tolist() == expected


def test_search_aim_is_the_centre_while_outside_the_circle():
    centre = np.array([50.0, 20.0])
    assert search.search_aim_m(np.array([50.0, 40.0]), centre, 19.99).tolist() == [50.0, 20.0]
    # Exactly on the circle counts as inside: the aim is already on the circle.
    aim = search.search_aim_m(np.array([50.0, 40.0]), centre, 20.0)
    assert aim.tolist() == pytest.approx([30.0, 20.0])  # angle 90 deg + 90 deg = 180 deg


def test_search_aim_is_a_quarter_turn_ahead_counter_clockwise():
    centre = np.array([50.0, 20.0])
    # East of the centre (angle 0), 5 m out, radius 10: aim at angle 90 deg, (50, 30).
    aim = search.search_aim_m(np.array([55.0, 20.0]), centre, 10.0)
    assert aim.tolist() == pytest.approx([50.0, 30.0])
    # South-west (angle -135 deg): aim at -45 deg on the circle of radius 8.
    aim = search.search_aim_m(np.array([47.0, 17.0]), centre, 8.0)
    r = 8.0 / math.sqrt(2)
    assert aim.tolist() == pytest.approx([50.0 + r, 20.0 - r])
    # At the centre itself the angle is taken as 0: aim at (50, 20 + radius).
    aim = search.search_aim_m(np.array([50.0, 20.0]), centre, 10.0)
    assert aim.tolist() == pytest.approx([50.0, 30.0])
    # Just off the centre (1e-6 m west: angle 180 deg), the aim is at 270 deg: (50, 10).
    aim = search.search_aim_m(np.array([50.0 - 1e-6, 20.0]), centre, 10.0)
    assert aim.tolist() == pytest.approx([50.0, 10.0])


def test_search_aim_is_float_for_integer_inputs():
    far = search.search_aim_m(np.array([0, 0]), np.array([50, 20]), 10.0)
    assert far.dtype == np.float64 and far.tolist() == [50.0, 20.0]
    near = search.search_aim_m(np.array([55, 20]), np.array([50, 20]), 10)
    assert near.dtype == np.float64 and near.tolist() == pytest.approx([50.0, 30.0])


def test_search_aim_within_a_nanometre_of_the_centre_takes_angle_zero():
    """An offset of at most 1e-9 m counts as "at the centre": the angle is taken as 0 and the
    aim is a quarter turn on, due north of the centre; just beyond 1e-9 m the true angle
    counts (west of the centre: a quarter turn counter-clockwise from west is south)."""
    for dx in (-1e-10, -1e-9):  # dist = hypot(dx, 0) = |dx| exactly
        aim = search.search_aim_m(np.array([dx, 0.0]), np.zeros(2), 10.0)
        assert aim.tolist() == pytest.approx([0.0, 10.0], abs=1e-9)
    aim = search.search_aim_m(np.array([-2e-9, 0.0]), np.zeros(2), 10.0)
    assert aim.tolist() == pytest.approx([0.0, -10.0], abs=1e-9)
