"""Sensing regions, maximum reachable regions and coverage holes (Def. 2-4, eq. 17-18), and
Theorem 1's coverage-probability bound (eq. 19-21), on hand-sized inputs."""

import numpy as np
import pytest

from planner.partition.regions import (
    Holes,
    coverage_holes,
    coverage_probability_bound,
    disc_hits,
    reachable_radius_m,
)


def test_reachable_radius_eq18():
    assert reachable_radius_m(50.0, 2.0, 1.5) == pytest.approx(53.0)  # r + Δt_p V
    assert reachable_radius_m(40.0, 0.0, 3.0) == 40.0


def test_coverage_holes_def2_to_def4_by_hand():
    """Cells of 4 m² on a line y = 0; UAV 0 at x = 0 (r = 2, reach 4), UAV 1 at x = 10 (r = 1,
    reach 3); labels from eq. (16), -1 an obstacle cell.

    UAV 0 owns x = 0, 2, 4, 6 (d = 0, 2, 4, 6): sensing d <= 2 -> 2 cells; ECO d > 4 -> 1 cell.
    UAV 1 owns x = 8, 10, 14 (d = 2, 0, 4): sensing d <= 1 -> 1 cell; ECO d > 3 -> 1 cell.
    """
    x = np.array([0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0])
    labels = np.array([0, 0, 0, 0, 1, 1, -1, 1])
    holes = coverage_holes(
        labels, x, np.zeros(8), 4.0, np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([2.0, 1.0]),
        np.array([4.0, 3.0]),
    )  # fmt: skip
    assert isinstance(holes, Holes)
    assert holes.region_area_m2.tolist() == [16.0, 12.0]
    assert holes.sensing_area_m2.tolist() == [8.0, 4.0]
    assert holes.eco_area_m2.tolist() == [4.0, 4.0]
    assert holes.teco_area_m2 == 8.0
    assert holes.eco_mask.tolist() == [False, False, False, True, False, False, False, True]
    assert holes.eco_mask.dtype == bool  # a mask of cells


def test_coverage_holes_use_the_distance_in_both_axes():
    """d = hypot(dx, dy): a cell at (3, 4) is 5 m away (in S at r = 5, an ECO beyond reach 4.9)."""
    holes = coverage_holes(
        np.array([0, 0]), np.array([3.0, 0.0]), np.array([4.0, 0.0]), 1.0, np.array([[0.0, 0.0]]),
        np.array([5.0]), np.array([4.9]),
    )  # fmt: skip
    assert holes.sensing_area_m2.tolist() == [2.0]
    assert holes.eco_mask.tolist() == [True, False] and holes.teco_area_m2 == 1.0
    holes = coverage_holes(
        np.array([0, 0]), np.array([3.0, 0.0]), np.array([4.0, 0.0]), 1.0, np.array([[0.0, 0.0]]),
        np.array([4.9]), np.array([5.0]),
    )  # fmt: skip
    assert holes.sensing_area_m2.tolist() == [1.0] and holes.teco_area_m2 == 0.0
    # The same geometry moved by (10, 20): only the differences count.
    holes = coverage_holes(
        np.array([0, 0]), np.array([13.0, 10.0]), np.array([24.0, 20.0]), 1.0,
        np.array([[10.0, 20.0]]), np.array([5.0]), np.array([4.9]),
    )  # fmt: skip
    assert holes.sensing_area_m2.tolist() == [2.0] and holes.eco_mask.tolist() == [True, False]


def test_disc_hits_eq20_counts_a_trajectory_touching_the_disc():
    pts = np.array([[0.0, 0.0], [10.0, 0.0]])
    pos = np.array([[10.0, 5.0], [0.0, 5.01], [5.0, -3.0]])
    # UAV 0: 5 m from (10, 0) = r -> hit; UAV 1: 5.01 > 5 -> miss; UAV 2: checks the points only
    # (5.83 m from both) -> miss at r = 5, hit at r = 6.
    assert disc_hits(pts, pos, np.array([5.0, 5.0, 5.0])).tolist() == [1, 0, 0]
    assert disc_hits(pts, pos, np.array([5.0, 5.0, 6.0])).tolist() == [1, 0, 1]
    assert disc_hits(pts, pos, np.array([5.0, 5.0, 6.0])).dtype == np.int64


def test_theorem1_bound_by_hand():
    """Eq. (21): the trajectory (0,0) -> (10,0) -> (20,0) -> (30,0), 30 m; segment k belongs to
    the owner of point k: UAV 0 owns the first two (20 m), UAV 1 the third (10 m).

    r = 6, V = 1, v_j = 3: max(t_c) v_j = 2 r / (v_j - V) v_j = 18 m.
    UAV 0 at (0, 5) meets the trajectory: min(18, 20) = 18; UAV 1 at (30, 50) does not: 0.
    Θ = 18 / 30 = 0.6.
    """
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
    owner = np.array([0, 0, 1, 1])
    pos = np.array([[0.0, 5.0], [30.0, 50.0]])
    r = np.array([6.0, 6.0])
    assert coverage_probability_bound(pts, owner, pos, r, 1.0, 3.0) == pytest.approx(0.6)
    # UAV 1 moved next to the trajectory: + min(18, 10) -> 28 / 30.
    pos2 = np.array([[0.0, 5.0], [30.0, 5.0]])
    assert coverage_probability_bound(pts, owner, pos2, r, 1.0, 3.0) == pytest.approx(28 / 30)
    # The owner of the *first* point of a segment counts: owners 0, 1, 1, 1 -> 10 and 20.
    owner2 = np.array([0, 1, 1, 1])
    assert coverage_probability_bound(pts, owner2, pos2, r, 1.0, 3.0) == pytest.approx(28 / 30)
    assert coverage_probability_bound(pts, owner2, pos, r, 1.0, 3.0) == pytest.approx(10 / 30)
    # A faster UAV (v_j - V = 0.5): 2 * 6 / 0.5 * 3 = 72 m > 20 m.
    assert coverage_probability_bound(pts, owner, pos, r, 2.5, 3.0) == pytest.approx(20 / 30)
    # ... but with r = 1 (UAV 0 at (0, 0.5)): 2 * 1 / 0.5 * 3 = 12 m < 20 m.
    pos3 = np.array([[0.0, 0.5], [30.0, 50.0]])
    assert coverage_probability_bound(
        pts, owner, pos3, np.array([1.0, 1.0]), 2.5, 3.0
    ) == pytest.approx(12 / 30)
    # Both UAVs meet it and are as fast as the target: their regions add up, 20 + 10 m.
    assert coverage_probability_bound(pts, owner, pos2, r, 3.0, 3.0) == pytest.approx(1.0)
    # A UAV at least as fast as the target keeps it: all of its region counts.
    assert coverage_probability_bound(pts, owner, pos, r, 3.0, 3.0) == pytest.approx(20 / 30)
    assert coverage_probability_bound(pts, owner, pos, r, 4.0, 3.0) == pytest.approx(20 / 30)
    # Per-UAV radii: UAV 0 with r = 2 sees (0, 0)? 5 m away: no.
    assert coverage_probability_bound(pts, owner, pos, np.array([2.0, 6.0]), 1.0, 3.0) == 0.0
    # UAV 0's own radius in max(t_c): r = 5 -> 2 * 5 / 2 * 3 = 15 m.
    assert coverage_probability_bound(
        pts, owner, pos, np.array([5.0, 60.0]), 1.0, 3.0
    ) == pytest.approx(15 / 30 + 10 / 30)


def test_theorem1_bound_of_a_standing_target_is_zero():
    pts = np.array([[5.0, 5.0], [5.0, 5.0]])
    assert coverage_probability_bound(pts, np.array([0, 0]), np.array([[5.0, 5.0]]),
                                      np.array([10.0]), 1.0, 0.0) == 0.0  # fmt: skip


def test_theorem1_bound_of_a_short_trajectory_and_the_cap_at_one():
    """A 0.5 m trajectory still has a bound; and Θ is a probability: the regions' lengths summed
    in another order (0.86 + 0.74 + 0.09 + 0.22 = 1.9100000000000001 > 1.91) are capped at 1."""
    pts = np.array([[0.0, 0.0], [0.5, 0.0]])
    assert coverage_probability_bound(pts, np.array([0, 0]), np.array([[0.0, 1.0]]),
                                      np.array([2.0]), 3.0, 3.0) == 1.0  # fmt: skip
    x = np.array([0.0, 0.86, 0.95, 1.69, 1.91])
    pts = np.stack([x, np.zeros(5)], axis=1)
    owner = np.array([0, 1, 0, 1, 1])
    pos = np.array([[0.0, 1.0], [1.9, 1.0]])
    theta = coverage_probability_bound(pts, owner, pos, np.array([2.0, 2.0]), 3.0, 3.0)
    assert theta == 1.0


def test_theorem1_bound_of_unsigned_integer_points_going_backwards():
    """Points given as uint8 (e.g. pixel coordinates) from x = 10 back to x = 0: the segment is
    10 m (not a wrapped-around 246). Disc r = 2 at the origin, v_j = 3, V = 1:
    max(t_c) v_j = 2 * 2 / (3 - 1) * 3 = 6 m of the 10 m, Θ = 0.6 (eq. 21)."""
    pts = np.array([[10, 0], [0, 0]], dtype=np.uint8)
    theta = coverage_probability_bound(pts, np.array([0, 0]), np.array([[0.0, 0.0]]),
                                       np.array([2.0]), 1.0, 3.0)  # fmt: skip
    assert theta == pytest.approx(0.6)
