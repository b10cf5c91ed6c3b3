"""Eq. (25) sections and the reward of eq. (27)-(30), against the paper's table."""

import math

import numpy as np
import pytest

from planner.learn.reward import (
    cycle_rewards,
    distance_section,
    mu,
    sign_case_reward,
    step_reward,
    tracking_contribution,
)


@pytest.mark.parametrize(
    ("d1", "d2", "d3", "d4", "value"),
    [
        (-1, 1, 0.5, -1, -200),
        (-1, 1, 0.5, 1, -175),
        (-1, 1, 2, -1, -150),
        (-1, 1, 2, 1, -125),
        (1, 1, 0.5, -1, -100),
        (1, 1, 0.5, 1, -75),
        (1, 1, 2, -1, -50),
        (1, 1, 2, 1, -25),
        (-1, -1, 0.5, -1, 25),
        (-1, -1, 0.5, 1, 50),
        (-1, -1, 2, -1, 75),
        (-1, -1, 2, 1, 100),
        (1, -1, 0.5, -1, 125),
        (1, -1, 0.5, 1, 150),
        (1, -1, 2, -1, 175),
        (1, -1, 2, 1, 200),
    ],
)
def test_eq29_sixteen_sign_cases(d1, d2, d3, d4, value):
    assert sign_case_reward(d1, d2, d3, d4) == value


def test_eq27_mu_and_step_reward_by_hand():
    assert mu(-0.5, 2.0) == 0.25 and mu(1.0, 0.0) == math.inf
    # Obstacle 20 -> 19 (Δ1 = -1), tracking point 30 -> 28.5 (Δ2 = -1.5), μ = 2/3 < 1,
    # spread 100 -> 101 (Δ4 > 0): the +50 case.
    assert step_reward(20, 19, 30, 28.5, 100, 101) == 50
    # The same but ending 4 m from an obstacle and 3 m from the tracking point: 50 - 500 + 500.
    assert step_reward(5, 4, 4.5, 3, 100, 101) == 50
    # Δ1 = -1.1, Δ2 = +1, μ = 1.1 > 1, Δ4 < 0: -150, and 4.9 m from an obstacle: -500.
    assert step_reward(6, 4.9, 40, 41, 100, 99) == -150 - 500


def test_eq30_contribution_and_cycle_share():
    sensing = np.array([[0.5, 0.0], [0.5, 0.0], [1.0, 0.2]])
    flight = np.full((3, 2), 1.5)
    c = tracking_contribution(sensing, flight)
    assert c.tolist() == pytest.approx([2.0 / 4.5, 0.2 / 4.5])
    shares = cycle_rewards(phi=205.0, d_bar=200.0, xi=10.0, contribution=c)
    assert shares.tolist() == pytest.approx([100 * 2.0 / 2.2, 100 * 0.2 / 2.2])
    assert cycle_rewards(250.0, 200.0, 10.0, c).sum() == pytest.approx(-100.0)
    assert cycle_rewards(0.0, 200.0, 10.0, np.zeros(4)).tolist() == [-25.0] * 4


def test_eq25_sections():
    assert [distance_section(d, 100.0, 5) for d in (0, 1, 100, 100.1, 250, 480, 9999)] == [
        0,
        0,
        0,
        1,
        2,
        4,
        4,
    ]
