"""Eq. (1): UAV kinematics against hand-computed values."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.world.kinematics import advance_uavs, clamp_heading_change, uav_step, wrap_angle_rad
from planner.sim.policy import Policy
from planner.sim.simulator import Simulator


def test_eq1_one_step_hand_values():
    # V = 1.5, dt = 1, psi(k-1) = 0, dpsi = 30 deg: x += 1.5 cos 30 = 1.299038, y += 0.75.
    pos, head = uav_step(
        np.array([[10.0, 20.0]]),
        np.array([0.0]),
        np.array([1.5]),
        np.array([math.radians(30)]),
        1.0,
        np.array([math.radians(90)]),
    )
    assert pos[0] == pytest.approx([10.0 + 1.299038, 20.75], abs=1e-6)
    assert head[0] == pytest.approx(math.radians(30))


def test_eq1_heading_change_bounded_to_action_range():
    # Ask for 120 deg with a 90 deg limit: psi becomes 90 deg, the UAV moves straight up.
    pos, head = uav_step(
        np.array([[0.0, 0.0]]),
        np.array([0.0]),
        np.array([2.0]),
        np.array([math.radians(120)]),
        0.5,
        np.array([math.radians(90)]),
    )
    assert head[0] == pytest.approx(math.pi / 2)
    assert pos[0] == pytest.approx([0.0, 1.0], abs=1e-12)
    assert clamp_heading_change(np.array([-3.0, 0.2]), np.array([1.0, 1.0])).tolist() == [-1.0, 0.2]


def test_wrap_angle():
    assert wrap_angle_rad(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle_rad(-math.pi) == pytest.approx(-math.pi)


def test_turn_rate_limit_inside_a_step():
    # 90 deg/s for 0.1 s turns 9 deg toward a commanded heading of 90 deg.
    _, head = advance_uavs(
        np.zeros((1, 2)),
        np.array([0.0]),
        np.array([math.pi / 2]),
        np.array([1.0]),
        np.array([math.radians(90)]),
        0.1,
    )
    assert math.degrees(head[0]) == pytest.approx(9.0)


class _Constant:
    name = "constant"

    def __init__(self, dpsi):
        self.dpsi = np.asarray(dpsi, dtype=float)

    def reset(self, scenario, rng):
        pass

    def decide(self, snapshot):
        return self.dpsi


def test_simulator_step_equals_eq1_with_instant_turns(small_mapping):
    # turn_rate_deg_s is None (instant turn): 10 sub-steps of 0.1 s equal one step of eq. (1).
    sc = scenario_from_mapping(small_mapping, "small")
    policy: Policy = _Constant([math.radians(45), math.radians(-150)])
    rec = Simulator(sc).run(policy, seed=0, steps=1)
    expected, _ = uav_step(
        np.array([[20.0, 20.0], [20.0, 100.0]]),
        np.zeros(2),
        np.array([1.5, 1.5]),
        np.array([math.radians(45), math.radians(-150)]),
        1.0,
        np.radians([90, 90]),
    )
    # The commanded heading passes through a float32 MAVLink field (planner/wire.py): ~1e-7 rad.
    assert rec.uav_position_m[-1] == pytest.approx(expected, abs=1e-6)
    assert rec.heading_change_rad[0].tolist() == pytest.approx([math.radians(45), -math.pi / 2])
    assert rec.uav_position_m.shape == (11, 2, 2)  # physics rate finer than the decision rate
