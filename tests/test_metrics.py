"""Metrics against hand-computed values, and the collision measurements of Sect. 2.4."""

import numpy as np
import pytest

from planner.world.geometry import WorldMap
from planner.sim.metrics import escape_probability, flight_distance_m, track_rmse_m, tracking_loss
from planner.world.separation import min_pairwise_separation_m, obstacle_clearance_m


def test_tracking_loss_counts_steps_no_uav_senses():
    # 4 steps, 2 UAVs, 2 targets.
    s = np.zeros((4, 2, 2))
    s[0, 0, 0] = 0.9  # T0 sensed at step 0 by U0
    s[1, 1, 0] = 0.4  # ... at step 1 by U1
    s[3, :, 1] = 0.5  # T1 only at step 3
    assert tracking_loss(s).tolist() == [2, 3]


def test_escape_probability_is_unsensed_length_over_total():
    # Target moves 1, 1, 2, 4 m (total 8); unsensed at the ends of the 2 m and 4 m segments.
    pos = np.array([[[0.0, 0]], [[1.0, 0]], [[2.0, 0]], [[4.0, 0]], [[8.0, 0]]])
    seen = np.array([True, True, True, False, False]).reshape(5, 1, 1)
    assert escape_probability(pos, seen)[0] == pytest.approx(6 / 8)


def test_flight_distance_and_rmse():
    p = np.array([[[0.0, 0]], [[3.0, 4]], [[3.0, 10]]])
    assert flight_distance_m(p).tolist() == pytest.approx([11.0])
    fused = np.array([[[1.0, 0, 0, 0]], [[0.0, 1, 0, 0]]])
    truth = np.zeros((2, 1, 2))
    assert track_rmse_m(fused, truth) == pytest.approx(1.0)


def test_separation_and_clearance():
    world = WorldMap(100, 100, [[(40, 40), (60, 40), (60, 60), (40, 60)]])
    pts = np.array([[30.0, 50.0], [50.0, 50.0], [63.0, 64.0]])
    assert obstacle_clearance_m(pts, world).tolist() == pytest.approx([10.0, 0.0, 5.0])
    assert min_pairwise_separation_m(pts) == pytest.approx(np.hypot(13, 14))
