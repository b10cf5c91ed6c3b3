"""Eq. (1): UAV kinematics against hand-computed values."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.world.kinematics import (
    advance_uavs,
    clamp_heading_change,
    turn_toward,
    uav_step,
    wrap_angle_rad,
)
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


def test_wrap_angle_of_a_python_float_is_the_arrays_to_the_last_bit():
    # A float takes the scalar path (and gives a float); an array, or a numpy scalar, the
    # array path. Both must give the same bits.
    rng = np.random.default_rng(3)
    values = np.concatenate(
        [rng.normal(0.0, 10.0, 2000), rng.normal(0.0, 1e4, 500), np.arange(-12, 13) * math.pi / 2,
         [0.0, -0.0, 1e-300, -1e-300, math.pi, -math.pi, 2 * math.pi, math.nextafter(math.pi, 0)]]
    )  # fmt: skip
    as_array = wrap_angle_rad(values)
    for v, want in zip(values.tolist(), as_array.tolist(), strict=True):
        got = wrap_angle_rad(v)
        assert type(got) is float
        assert got == want, v
        assert -math.pi <= got < math.pi
    assert wrap_angle_rad(3 * math.pi / 2) == -math.pi / 2  # by hand: 3π/2 is -π/2
    assert wrap_angle_rad(math.pi) == -math.pi  # [-π, π): π wraps to -π
    assert type(wrap_angle_rad(np.float64(4.0))) is np.float64  # a numpy scalar: numpy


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


def test_simulator_step_equals_eq1_with_instant_turns(small_mapping, constant_policy):
    # turn_rate_deg_s is None (instant turn): 10 sub-steps of 0.1 s equal one step of eq. (1).
    sc = scenario_from_mapping(small_mapping, "small")
    policy: Policy = constant_policy([math.radians(45), math.radians(-150)])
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


def test_wrap_angle_hand_values():
    # [-pi, pi): pi itself wraps to -pi; whole turns are removed either way.
    cases = [
        (0.5, 0.5),
        (math.pi, -math.pi),
        (3 * math.pi, -math.pi),
        (-3 * math.pi / 2, math.pi / 2),
        (2 * math.pi + 0.1, 0.1),
        (-2 * math.pi - 0.1, -0.1),
        (5.0, 5.0 - 2 * math.pi),
        (-4.0, -4.0 + 2 * math.pi),
    ]
    got = wrap_angle_rad(np.array([a for a, _ in cases]))
    assert got == pytest.approx([w for _, w in cases], abs=1e-12)
    assert np.all(got >= -math.pi) and np.all(got < math.pi)


def test_clamp_heading_change_per_uav_limits():
    # Each UAV has its own bound [-limit_i, +limit_i] (eq. 1's [dpsi_min, dpsi_max]).
    got = clamp_heading_change(np.array([0.9, -0.9, 0.3, -0.2]), np.array([0.5, 0.5, 1.0, 0.1]))
    assert got.tolist() == pytest.approx([0.5, -0.5, 0.3, -0.1])


def test_eq1_two_uavs_with_their_own_speeds_and_a_wrap():
    # U0: psi = 170 deg, dpsi = +30 deg -> 200 deg = -160 deg; V = 2, dt = 0.5 -> 1 m along it.
    # U1: psi = -90 deg, dpsi = -50 deg, limit 20 deg -> -110 deg; V = 4, dt = 0.5 -> 2 m.
    pos, head = uav_step(
        np.array([[0.0, 0.0], [10.0, 5.0]]),
        np.radians([170.0, -90.0]),
        np.array([2.0, 4.0]),
        np.radians([30.0, -50.0]),
        0.5,
        np.radians([90.0, 20.0]),
    )
    assert np.degrees(head) == pytest.approx([-160.0, -110.0], abs=1e-9)
    c160, s160 = math.cos(math.radians(-160)), math.sin(math.radians(-160))
    c110, s110 = math.cos(math.radians(-110)), math.sin(math.radians(-110))
    assert pos == pytest.approx(
        np.array([[c160, s160], [10.0 + 2 * c110, 5.0 + 2 * s110]]), abs=1e-12
    )


def test_turn_toward_goes_the_shorter_way_and_stops_at_the_command():
    # 170 deg -> -170 deg is +20 deg the short way; 100 deg/s for 0.1 s = 10 deg: 180 = -180 deg.
    # A second UAV 5 deg short of its command, same limit, reaches it exactly.
    # A third with an infinite rate turns at once the short way (-90 -> 135 deg is -135 deg).
    got = turn_toward(
        np.radians([170.0, 30.0, -90.0]),
        np.radians([-170.0, 35.0, 135.0]),
        np.array([math.radians(100.0), math.radians(100.0), math.inf]),
        0.1,
    )
    assert np.degrees(got) == pytest.approx([-180.0, 35.0, 135.0], abs=1e-9)
    # Turning right: 10 deg -> -40 deg at 100 deg/s for 0.2 s stops at -10 deg.
    got = turn_toward(np.radians([10.0]), np.radians([-40.0]), np.radians([100.0]), 0.2)
    assert np.degrees(got) == pytest.approx([-10.0], abs=1e-9)


def test_advance_uavs_turns_then_flies_the_new_heading():
    # U0: 0 deg toward 90 deg at 45 deg/s for 0.2 s -> 9 deg, then 3 m/s x 0.2 s = 0.6 m at 9 deg.
    # U1: speed 0 (a disarmed vehicle) turns but stays put.
    pos, head = advance_uavs(
        np.array([[1.0, 2.0], [50.0, 60.0]]),
        np.radians([0.0, 0.0]),
        np.radians([90.0, -90.0]),
        np.array([3.0, 0.0]),
        np.radians([45.0, 45.0]),
        0.2,
    )
    assert np.degrees(head) == pytest.approx([9.0, -9.0], abs=1e-9)
    nine = math.radians(9.0)
    assert pos == pytest.approx(
        np.array([[1.0 + 0.6 * math.cos(nine), 2.0 + 0.6 * math.sin(nine)], [50.0, 60.0]]),
        abs=1e-12,
    )
