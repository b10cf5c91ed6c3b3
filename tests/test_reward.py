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


@pytest.mark.parametrize(
    ("d1", "d2", "d3", "d4", "value"),
    [
        # Eq. (29) with a zero difference: it counts with the "> 0" case (module docstring).
        (0.0, -1, 0.5, -1, 125),  # Δ1 = 0: not approaching the obstacle (else 25)
        (-1, 0.0, 0.5, -1, -200),  # Δ2 = 0: not closing on the tracking point (else 25)
        (-1, -1, 0.5, 0.0, 50),  # Δ4 = 0: counts as dispersing (else 25)
        (-1, -1, 1.0, -1, 75),  # Δ3 = μ = 1: counts with "> 1" (else 25)
        (0.0, 0.0, 1.0, 0.0, -25),  # all at the boundary: the (> 0, > 0, > 1, > 0) case
        (-1e-12, -1e-12, 1.0 - 1e-12, -1e-12, 25),  # just below every boundary: all "< 0"
    ],
)
def test_eq29_zero_differences_count_with_the_positive_cases(d1, d2, d3, d4, value):
    assert sign_case_reward(d1, d2, d3, d4) == value


def test_step_reward_with_zero_differences_and_the_5_m_edges():
    # Nothing moves: Δ1 = Δ2 = Δ4 = 0 and μ = inf (Δ2 = 0): the -25 case; 5 m exactly is not
    # "< 5" for either the collision (-500) or the reach (+500) term.
    assert step_reward(5.0, 5.0, 5.0, 5.0, 50.0, 50.0) == -25
    # Both 5 -> 4.999: Δ1 = Δ2 = -0.001, μ = 1 ("> 1"), Δ4 = 0: 100, then -500 + 500.
    assert step_reward(5.0, 4.999, 5.0, 4.999, 50.0, 50.0) == 100 - 500 + 500
    # Obstacle 5 -> 4.999, tracking point still: Δ1 < 0, Δ2 = 0 (μ = inf), Δ4 = 0: -125 - 500.
    assert step_reward(5.0, 4.999, 9.0, 9.0, 50.0, 50.0) == -125 - 500
    # Tracking point 5 -> 4.999, obstacle still: Δ1 = 0, Δ2 < 0, μ = 0, Δ4 = 0: 150 + 500.
    assert step_reward(9.0, 9.0, 5.0, 4.999, 50.0, 50.0) == 150 + 500
    # Spread shrinking by a little: Δ4 < 0 turns the first case's -25 into -50.
    assert step_reward(5.0, 5.0, 5.0, 5.0, 50.0, 49.999) == -50


@pytest.mark.parametrize(
    ("phi", "inside"),
    [(190.0, True), (210.0, True), (200.0, True), (189.999, False), (210.001, False)],
)
def test_phi_band_includes_both_edges(phi, inside):
    """Eq. (29): +100 if Φ ∈ [D̄ - ξ, D̄ + ξ] (closed), else -100; two equal shares here."""
    shares = cycle_rewards(phi, d_bar=200.0, xi=10.0, contribution=np.array([1.0, 1.0]))
    assert shares.tolist() == ([50.0, 50.0] if inside else [-50.0, -50.0])


def test_eq30_a_uav_that_never_flew_contributes_zero():
    # UAV 0 sensed 0.9 over 3 m of flight (ς = 0.3); UAV 1 flew 0 m (ς = 0 by definition, not
    # 0.4 / 1e-12); UAV 2 flew but sensed nothing (ς = 0).
    sensing = np.array([[0.4, 0.4, 0.0], [0.5, 0.0, 0.0]])
    flight = np.array([[1.0, 0.0, 2.0], [2.0, 0.0, 2.0]])
    assert tracking_contribution(sensing, flight).tolist() == pytest.approx([0.3, 0.0, 0.0])
    # Shares of the cycle term: all to UAV 0.
    assert cycle_rewards(200.0, 200.0, 10.0, np.array([0.3, 0.0, 0.0])).tolist() == [100, 0, 0]


def test_eq30_short_flights_divide_by_the_true_distance():
    # 0.5 m of flight in all (below 1 m), 0.2 of sensing: ς = 0.4.
    assert tracking_contribution(np.array([[0.1], [0.1]]), np.array([[0.25], [0.25]])).tolist() == (
        pytest.approx([0.4])
    )


def test_eq25_sections_narrower_than_a_metre():
    # d̄ = 0.5 m: 0.8 m is in (0.5, 1.0], the second section.
    assert distance_section(0.8, 0.5, 5) == 1
    assert distance_section(-1.0, 0.5, 5) == 0


def test_eq30_inputs_may_be_any_float_convertible_array():
    """ς and the cycle shares convert their inputs with dtype float: numeric strings (as read
    from a CSV log) give the same values as the numbers."""
    sensing = [["0.5", "0"], ["1.0", "0.2"]]
    flight = [["1.5", "1.5"], ["1.5", "1.5"]]
    assert tracking_contribution(sensing, flight).tolist() == pytest.approx([0.5, 0.2 / 3])
    assert tracking_contribution([[1.0], [1.0]], [["2"], ["2"]]).tolist() == [0.5]
    assert tracking_contribution([["1"], ["1"]], [[2.0], [2.0]]).tolist() == [0.5]
    assert cycle_rewards(200.0, 200.0, 10.0, ["3", "1"]).tolist() == [75.0, 25.0]


def test_a_missed_band_falls_on_the_small_contributors():
    """Below the band the -100 is shared by (1 - ς_i / Σ ς) / (N - 1): contributions
    (3, 1, 0, 0) give shares (0.75, 0.25, 0, 0), so the blame is (0.25, 0.75, 1, 1) / 3."""
    c = np.array([3.0, 1.0, 0.0, 0.0])
    for phi in (0.0, 189.9):  # below, just below
        got = cycle_rewards(phi, 200.0, 10.0, c)
        assert got.tolist() == pytest.approx([-25 / 3, -25.0, -100 / 3, -100 / 3], abs=1e-12)
    # In the band the best tracker gets most; below it, least.
    assert cycle_rewards(200.0, 200.0, 10.0, c).tolist() == pytest.approx([75, 25, 0, 0])
    # A lone UAV takes the whole term either way.
    assert cycle_rewards(0.0, 200.0, 10.0, np.array([2.0])).tolist() == [-100.0]
    assert cycle_rewards(200.0, 200.0, 10.0, np.array([2.0])).tolist() == [100.0]
    assert cycle_rewards(300.0, 200.0, 10.0, np.array([2.0])).tolist() == [-100.0]


def test_too_much_sensing_falls_on_the_small_contributors_that_took_part():
    """Above the band the UAVs that sensed nothing (they gave up participation) get none of the
    -100; the others share it by the complement among themselves: (3, 1) -> (0.25, 0.75)."""
    c = np.array([3.0, 1.0, 0.0, 0.0])
    for phi in (210.1, 1e6):  # just above, far above
        got = cycle_rewards(phi, 200.0, 10.0, c)
        assert got.tolist() == pytest.approx([-25.0, -75.0, 0.0, 0.0], abs=1e-12)
    # One UAV did all the sensing: it takes the whole penalty, the others none.
    assert cycle_rewards(300.0, 200.0, 10.0, np.array([5.0, 0.0, 0.0])).tolist() == [-100, 0, 0]
    # Three taking part: (2, 1, 1) -> shares (0.5, 0.25, 0.25) -> blame (0.25, 0.375, 0.375).
    got = cycle_rewards(300.0, 200.0, 10.0, np.array([2.0, 1.0, 1.0, 0.0]))
    assert got.tolist() == pytest.approx([-25.0, -37.5, -37.5, 0.0], abs=1e-12)


def test_the_split_depends_on_the_shares_only_and_a_team_that_sensed_nothing_shares_equally():
    """Real contributions are small (sensed steps per metre flown, ~0.01): (0.03, 0.01, 0, 0)
    splits as (3, 1, 0, 0) does, in every branch. With no contribution at all the -100 falls
    equally, 25 each: shares 1/4, complement (1 - 1/4) / 3 = 1/4, above the band as below."""
    small = np.array([0.03, 0.01, 0.0, 0.0])
    assert cycle_rewards(300.0, 200.0, 10.0, small).tolist() == pytest.approx(
        [-25.0, -75.0, 0.0, 0.0], abs=1e-12
    )
    assert cycle_rewards(0.0, 200.0, 10.0, small).tolist() == pytest.approx(
        [-25 / 3, -25.0, -100 / 3, -100 / 3], abs=1e-12
    )
    assert cycle_rewards(200.0, 200.0, 10.0, small).tolist() == pytest.approx([75, 25, 0, 0])
    none = np.zeros(4)
    for phi in (0.0, 300.0):
        assert cycle_rewards(phi, 200.0, 10.0, none).tolist() == pytest.approx([-25.0] * 4)
    assert cycle_rewards(200.0, 200.0, 10.0, none).tolist() == pytest.approx([25.0] * 4)
