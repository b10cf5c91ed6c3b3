"""The stage-game solver on games with known equilibria, and against linear programming."""

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog

from planner.learn.nash import (
    equilibrium_values,
    is_bimatrix_equilibrium,
    is_pure_equilibrium,
    lemke_howson,
    pure_bimatrix_equilibria,
    pure_equilibria,
    solve_bimatrix,
)


def test_matching_pennies_is_half_half():
    a = np.array([[1.0, -1.0], [-1.0, 1.0]])
    x, y = solve_bimatrix(a, -a)
    assert x == pytest.approx([0.5, 0.5]) and y == pytest.approx([0.5, 0.5])
    v1, v2, _, _ = equilibrium_values(a, -a)
    assert v1 == pytest.approx(0.0) and v2 == pytest.approx(0.0)


def test_coordination_game_selects_the_payoff_dominant_pure_equilibrium():
    a = np.array([[2.0, 0.0], [0.0, 1.0]])
    assert pure_bimatrix_equilibria(a, a) == [(0, 0), (1, 1)]
    x, y = solve_bimatrix(a, a)
    assert x.tolist() == [1.0, 0.0] and y.tolist() == [1.0, 0.0]
    # The mixed equilibrium (1/3, 2/3) exists too; Lemke-Howson finds an equilibrium from any label.
    for label in range(4):
        lx, ly = lemke_howson(a, a, label)
        assert is_bimatrix_equilibrium(a, a, lx, ly)


def test_prisoners_dilemma_is_mutual_defection():
    # Actions: 0 cooperate, 1 defect. Years in prison as negative payoffs.
    a = np.array([[-1.0, -3.0], [0.0, -2.0]])
    assert pure_bimatrix_equilibria(a, a.T) == [(1, 1)]
    x, y = solve_bimatrix(a, a.T)
    assert x.tolist() == [0.0, 1.0] and y.tolist() == [0.0, 1.0]


def test_rock_paper_scissors_is_uniform():
    a = np.array([[0.0, -1, 1], [1, 0, -1], [-1, 1, 0]])
    x, y = solve_bimatrix(a, -a)
    assert x == pytest.approx([1 / 3] * 3) and y == pytest.approx([1 / 3] * 3)


def _zero_sum_value(a):
    """The value of the zero-sum game A by linear programming (maximin of the row player)."""
    m, n = a.shape
    # Variables (x_1..x_m, v): maximise v s.t. A^T x >= v, sum x = 1, x >= 0.
    c = np.zeros(m + 1)
    c[-1] = -1
    res = linprog(
        c,
        A_ub=np.hstack([-a.T, np.ones((n, 1))]),
        b_ub=np.zeros(n),
        A_eq=np.hstack([np.ones((1, m)), np.zeros((1, 1))]),
        b_eq=[1.0],
        bounds=[(0, None)] * m + [(None, None)],
    )
    return -res.fun


@pytest.mark.parametrize("seed", range(20))
def test_random_13x13_games_give_equilibria_and_zero_sum_values_match_lp(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(13, 13))
    b = rng.normal(size=(13, 13))
    x, y = solve_bimatrix(a, b)
    assert is_bimatrix_equilibrium(a, b, x, y)
    # Zero-sum games rarely have pure equilibria: this exercises the Lemke-Howson path.
    x, y = solve_bimatrix(a, -a)
    assert is_bimatrix_equilibrium(a, -a, x, y)
    assert float(x @ a @ y) == pytest.approx(_zero_sum_value(a), abs=1e-7)


def test_selection_is_deterministic():
    rng = np.random.default_rng(9)
    a = rng.normal(size=(13, 13))
    first = solve_bimatrix(a, -a)
    for _ in range(3):
        again = solve_bimatrix(a.copy(), -a.copy())
        assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])


def test_three_player_game_solved_by_hand():
    # Three players each choose 0 (cooperate) or 1 (defect). A player gets 2 for every other
    # player who cooperates, plus 1 if it defects itself: defecting is dominant, so the only
    # equilibrium is (1, 1, 1), with payoff 1 each, though (0, 0, 0) would pay 4 each.
    payoffs = np.zeros((3, 2, 2, 2))
    for profile in itertools.product((0, 1), repeat=3):
        for i in range(3):
            others = [profile[k] for k in range(3) if k != i]
            payoffs[i][profile] = 2 * others.count(0) + profile[i]
    assert pure_equilibria(payoffs) == [(1, 1, 1)]
    assert payoffs[0][(1, 1, 1)] == 1 and payoffs[0][(0, 0, 0)] == 4
    assert is_pure_equilibrium(payoffs, (1, 1, 1))
    assert not is_pure_equilibrium(payoffs, (0, 0, 0))


def test_three_player_coordination_has_exactly_the_two_unanimous_equilibria():
    # Each player gets 1 when all three choose the same action, else 0.
    payoffs = np.zeros((3, 2, 2, 2))
    payoffs[:, 0, 0, 0] = 1
    payoffs[:, 1, 1, 1] = 1
    # In any other profile two players agree and the odd one out gains by joining them.
    assert pure_equilibria(payoffs) == [(0, 0, 0), (1, 1, 1)]
    assert not is_pure_equilibrium(payoffs, (0, 0, 1))
