"""Intent estimation (eq. 8-13) on synthetic tracks, and the trunk trajectory (eq. 6-7)."""

import math

import numpy as np
import pytest

from planner.world.geometry import WorldMap
from planner.predict.intent import (
    MAINTAIN,
    REVERSE,
    TREND,
    estimate_intent,
    eta,
    obstacle_density,
    prediction_window_s,
    sample_count,
    sigmoid,
)
from planner.predict.trunk import BranchMemory, lce_line, predict_paths, resample_window

WALL = [[(100, 0), (110, 0), (110, 200), (100, 200)]]  # a wall along x = 100..110
PARAMS = dict(alpha=1.0, beta=3.0, delta_m=20.0, dt_o_s=2.5, h_bar=12, dt_p_bar_s=1.5)


def test_eq8_to_eq13_hand_values():
    assert sigmoid(0.0) == 0.5
    assert sigmoid(1.0) == pytest.approx(1 / (1 + math.exp(-1)))
    assert eta(0.8) == pytest.approx(2.5 - 0.8 - 0.3)  # 1.4
    assert eta(0.2) == pytest.approx(2.5 - 0.2 - 0.3)  # 2.0
    assert sample_count(12, 1.4) == 9 and sample_count(12, 2.0) == 6 and sample_count(12, 1.0) == 12
    assert prediction_window_s(1.5, 1.4) == pytest.approx(2.1)
    world = WorldMap(200, 200, WALL)
    # Distances 10 and 40 to the wall: 1/10 and 0 (outside delta) -> mean 0.05.
    assert obstacle_density(np.array([[90.0, 50], [60.0, 50]]), world, 20.0) == pytest.approx(0.05)


def _track(x0, speeds, dt=0.1, y=50.0):
    """A track moving along +x with a piecewise speed profile (one value per sample)."""
    v = np.asarray(speeds, dtype=float)
    x = x0 + np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
    t = np.arange(len(v)) * dt
    pos = np.stack([x, np.full_like(x, y)], axis=1)
    vel = np.stack([v, np.zeros_like(v)], axis=1)
    return t, pos, vel


def test_intent_classes_on_synthetic_tracks():
    world = WorldMap(200, 200, WALL)
    # Straight line at constant speed, far from the wall: maintaining.
    t, p, v = _track(10.0, [2.0] * 51)
    est = estimate_intent("T", t, p, v, world, **PARAMS)
    assert est.motion == MAINTAIN and est.probability == pytest.approx(0.5)
    assert est.eta == pytest.approx(2.0) and est.samples == 6 and est.prediction_window_s == 3.0
    # Approaching the wall and speeding up: trend.
    t, p, v = _track(70.0, [1.5] * 25 + [3.0] * 26)
    est = estimate_intent("T", t, p, v, world, **PARAMS)
    assert est.motion == TREND and est.probability > 0.6
    assert est.f_current > est.f_previous and est.v_current_mps > est.v_previous_mps
    assert est.eta < 1.6 and est.samples > 6  # eq. (11)-(12): more samples, shorter window
    # Leaving the wall (moving -x from x = 98) and slowing down: reverse.
    t, p, v = _track(0.0, [3.0] * 25 + [1.5] * 26)
    p[:, 0] = 98.0 - p[:, 0]
    v[:, 0] = -v[:, 0]
    est = estimate_intent("T", t, p, v, world, **PARAMS)
    assert est.motion == REVERSE and est.probability < 0.4


def test_lce_line_is_the_principal_axis_in_the_direction_of_motion():
    rng = np.random.default_rng(0)
    s = np.linspace(0, 20, 12)
    d = np.array([math.cos(0.3), math.sin(0.3)])
    pts = 50 + s[:, None] * d + rng.normal(0, 0.3, (12, 2))
    line = lce_line(pts, 50.0)
    assert abs(float(line.direction @ d)) == pytest.approx(1.0, abs=2e-3)
    assert float(line.direction @ d) > 0
    assert line.covered == 12
    assert np.linalg.norm(line.end_m - pts[-1]) < 1.0


def test_resample_window_takes_h_evenly_spaced_samples():
    t = np.arange(0, 6.01, 0.1)
    pos = np.stack([t * 2.0, np.zeros_like(t)], axis=1)
    s = resample_window(t, pos, 6.0, 2.5, 6)
    assert s[:, 0].tolist() == pytest.approx([7.0, 8.0, 9.0, 10.0, 11.0, 12.0])


def test_prediction_branches_round_an_obstacle_with_angle_then_count_probabilities():
    world = WorldMap(300, 300, [[(140, 90), (160, 90), (160, 130), (140, 130)]])
    # Moving east along y = 100, toward a block spanning y 90..130: the lower edge is closer.
    pts = np.stack([np.linspace(80, 100, 12), np.full(12, 100.0)], axis=1)
    line = lce_line(pts, 50.0)
    paths = predict_paths("T", line, 2.5, 40.0, world)
    assert len(paths) == 2
    left, right = paths  # left goes round the top (y 130), right round the bottom (y 90)
    assert left.points_m[:, 1].max() > 130 and right.points_m[:, 1].min() < 90
    assert right.probability > left.probability
    assert left.probability + right.probability == pytest.approx(1.0)
    for p in paths:
        assert not world.inside_obstacle(p.points_m).any()
    # Eq. (6): after the target went round the top three times, the top branch dominates.
    mem = BranchMemory()
    for _ in range(3):
        mem.record(("T", 0), 0)
    left2, right2 = predict_paths("T", line, 2.5, 40.0, world, mem)
    assert left2.probability == pytest.approx((3 + left.probability) / 4)
    assert left2.probability > right2.probability


def test_straight_prediction_without_obstacles_runs_at_the_target_speed():
    pts = np.stack([np.linspace(0, 10, 12), np.full(12, 5.0)], axis=1)
    (path,) = predict_paths("T", lce_line(pts, 50.0), 2.0, 10.0, WorldMap(100, 100, []))
    assert path.probability == 1.0
    assert path.points_m[-1] == pytest.approx([30.0, 5.0], abs=0.2)
    assert path.times_s[-1] == pytest.approx(10.0)
