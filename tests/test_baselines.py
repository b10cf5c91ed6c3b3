"""The passive baseline (Sect. 5, docs/paper-notes.md "The passive baseline"): each UAV turns
toward the nearest target's current fused estimate, within its turn limit."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.baselines import PassivePolicy, heading_change_toward
from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.world.geometry import WorldMap


def _track(tid, xy):
    return TrackView.from_history(tid, np.array([0.0]), np.array([xy]), np.zeros((1, 2)))


def _snap(small_mapping, uavs, tracks):
    sc = scenario_from_mapping(small_mapping, "small")
    return Snapshot(0, 0.0, 1.0, tuple(tracks), tuple(uavs), WorldMap(300, 300, []), sc.algorithm)


def _pose(i, xy, heading_deg, limit_deg=90.0):
    return UavPose(i, frozen_array(xy), math.radians(heading_deg), 1.5, 40.0, math.radians(limit_deg))


def test_no_tracks_means_fly_straight(small_mapping):
    snap = _snap(small_mapping, [_pose(1, [0, 0], 30), _pose(2, [5, 5], -60)], [])
    out = PassivePolicy().decide(snap)
    assert out.tolist() == [0.0, 0.0]


def test_each_uav_turns_to_its_nearest_target_within_its_own_limit(small_mapping):
    # U1 at (0, 0) heading east: A (10, 10) is nearer than B (100, 0): +45 deg.
    # U2 at (100, 20) heading north: B (100, 0) is behind (-180 deg), clamped to its 60 deg
    # limit; wrap(-90 - 90) = -180 -> -60 (the clamp keeps the sign of the wrapped angle).
    # U3 at (0, 20) heading south-east (-45 deg): A at bearing atan2(-10, 10) = -45: 0.
    uavs = [_pose(1, [0, 0], 0), _pose(2, [100, 20], 90, 60), _pose(3, [0, 20], -45)]
    snap = _snap(small_mapping, uavs, [_track("A", [10, 10]), _track("B", [100, 0])])
    policy = PassivePolicy()
    policy.reset(None, np.random.default_rng(0))
    out = np.degrees(policy.decide(snap))
    assert out[0] == pytest.approx(45.0, abs=1e-12)
    assert abs(out[1]) == pytest.approx(60.0, abs=1e-12)
    assert out[2] == pytest.approx(0.0, abs=1e-12)
    # With A moved beyond B for U1 (A at (0, 150)), U1 turns toward B instead: 0 deg.
    snap = _snap(small_mapping, uavs, [_track("A", [0, 150]), _track("B", [100, 0])])
    assert np.degrees(PassivePolicy().decide(snap))[0] == pytest.approx(0.0, abs=1e-12)
    assert PassivePolicy.name == "passive"


def test_heading_change_wraps_across_pi():
    # Heading 170 deg, aim at bearing -170 deg: the short way is +20 deg, not -340.
    pos = np.zeros((2, 2))
    aims = np.array([[math.cos(math.radians(-170)), math.sin(math.radians(-170))], [0.0, -5.0]])
    out = heading_change_toward(pos, np.radians([170.0, 0.0]), aims, np.radians([90.0, 45.0]))
    assert np.degrees(out).tolist() == pytest.approx([20.0, -45.0], abs=1e-9)
