"""Sect. 2.4's collision constraint, measured: UAV-UAV separation and UAV-obstacle clearance."""

import math

import numpy as np
import pytest

from planner.world.geometry import WorldMap
from planner.world.separation import (
    min_pairwise_separation_m,
    obstacle_clearance_m,
    pairwise_separation_m,
)


def test_pairwise_separation_matrix_by_hand():
    # A 3-4-5 triangle: |AB| = 5, |AC| = 8, |BC| = hypot(5, 4).
    p = np.array([[0.0, 0.0], [3.0, 4.0], [8.0, 0.0]])
    d = pairwise_separation_m(p)
    inf = math.inf
    expected = np.array(
        [[inf, 5.0, 8.0], [5.0, inf, math.hypot(5, 4)], [8.0, math.hypot(5, 4), inf]]
    )
    assert d == pytest.approx(expected, abs=1e-12)


def test_min_separation_two_uavs_and_fewer():
    assert min_pairwise_separation_m(np.array([[1.0, 1.0], [4.0, 5.0]])) == pytest.approx(5.0)
    assert min_pairwise_separation_m(np.array([[1.0, 1.0]])) == math.inf
    assert min_pairwise_separation_m(np.zeros((0, 2))) == math.inf
    # Two UAVs at the same point: 0, not the diagonal's inf.
    assert min_pairwise_separation_m(np.array([[2.0, 2.0], [2.0, 2.0], [9.0, 9.0]])) == 0.0
    assert isinstance(min_pairwise_separation_m(np.array([[0.0, 0.0], [0.0, 1.0]])), float)


def test_obstacle_clearance_by_hand():
    world = WorldMap(100, 100, [[(40, 40), (60, 40), (60, 60), (40, 60)]])
    pts = np.array([[30.0, 50.0], [50.0, 50.0], [63.0, 64.0], [50.0, 95.0]])
    assert obstacle_clearance_m(pts, world).tolist() == pytest.approx([10.0, 0.0, 5.0, 35.0])
    assert obstacle_clearance_m(pts, WorldMap(100, 100, [])).tolist() == [math.inf] * 4
