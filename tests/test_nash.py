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


# ---------------------------------------------------------------- independent cross-checks


def _best_response_ok(a, b, x, y, tol=1e-7):
    """Independent of the module: a profile is an equilibrium iff it is a probability pair and
    every pure strategy each player uses is a best response to the other's mix."""
    if min(x.min(), y.min()) < -1e-12 or abs(x.sum() - 1) > 1e-9 or abs(y.sum() - 1) > 1e-9:
        return False
    row_payoffs = [sum(a[i, j] * y[j] for j in range(a.shape[1])) for i in range(a.shape[0])]
    col_payoffs = [sum(x[i] * b[i, j] for i in range(a.shape[0])) for j in range(a.shape[1])]
    return all(
        row_payoffs[i] >= max(row_payoffs) - tol for i in range(len(x)) if x[i] > 1e-9
    ) and all(col_payoffs[j] >= max(col_payoffs) - tol for j in range(len(y)) if y[j] > 1e-9)


def _brute_force_pure(a, b):
    """Pure equilibria by looping over every cell (row-major)."""
    m, n = a.shape
    return [
        (i, j)
        for i in range(m)
        for j in range(n)
        if all(a[i, j] >= a[k, j] for k in range(m)) and all(b[i, j] >= b[i, k] for k in range(n))
    ]


@pytest.mark.parametrize("seed", range(12))
def test_solver_against_nashpy_on_random_square_games(seed):
    """Every equilibrium solve_bimatrix returns passes an independent best-response check, is one
    of the equilibria nashpy's vertex enumeration finds, and eq. (24)'s values are x^T A y and
    x^T B y computed apart."""
    nashpy = pytest.importorskip("nashpy")
    rng = np.random.default_rng(100 + seed)
    n = 3 + (seed // 2) % 2  # 3x3 or 4x4 (vertex enumeration is slow beyond)
    a = rng.normal(size=(n, n))
    b = rng.normal(size=(n, n)) if seed % 2 else -a  # zero-sum half of the time
    x, y = solve_bimatrix(a, b)
    assert _best_response_ok(a, b, x, y)
    found = list(nashpy.Game(a, b).vertex_enumeration())
    assert any(np.allclose(x, fx, atol=1e-8) and np.allclose(y, fy, atol=1e-8) for fx, fy in found)
    v1, v2, ex, ey = equilibrium_values(a, b)
    assert np.array_equal(ex, x) and np.array_equal(ey, y)
    assert v1 == pytest.approx(float(np.einsum("i,ij,j", x, a, y)), abs=1e-12)
    assert v2 == pytest.approx(float(np.einsum("i,ij,j", x, b, y)), abs=1e-12)
    if seed % 2 == 0:
        assert v2 == pytest.approx(-v1, abs=1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_lemke_howson_end_points_match_nashpy_on_square_games(seed):
    """The Lemke-Howson path from each dropped label ends where nashpy's does (square,
    non-degenerate games, where the path is unique; nashpy 0.0.43 mis-orders y when m != n)."""
    nashpy = pytest.importorskip("nashpy")
    rng = np.random.default_rng(200 + seed)
    n = 2 + seed % 4
    a, b = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    game = nashpy.Game(a, b)
    for label in range(2 * n):
        x, y = lemke_howson(a, b, label)
        nx, ny = game.lemke_howson(initial_dropped_label=label)
        assert x == pytest.approx(nx, abs=1e-9) and y == pytest.approx(ny, abs=1e-9)


@pytest.mark.parametrize(("m", "n"), [(2, 5), (5, 2), (3, 4), (6, 3)])
def test_lemke_howson_on_rectangular_games_ends_at_equilibria(m, n):
    rng = np.random.default_rng(m * 10 + n)
    for _ in range(5):
        a, b = rng.normal(size=(m, n)), rng.normal(size=(m, n))
        for label in range(m + n):
            x, y = lemke_howson(a, b, label)
            assert x.shape == (m,) and y.shape == (n,)
            assert _best_response_ok(a, b, x, y)
        x, y = solve_bimatrix(a, b)
        assert _best_response_ok(a, b, x, y)
        pure = _brute_force_pure(a, b)
        assert pure_bimatrix_equilibria(a, b) == pure
        if pure:  # rule 1: the pure one with the largest payoff sum
            best = max(pure, key=lambda ij: a[ij] + b[ij])
            assert x[best[0]] == 1.0 and y[best[1]] == 1.0


def test_zero_sum_rectangular_games_value_matches_lp():
    rng = np.random.default_rng(77)
    for m, n in [(3, 5), (5, 3), (4, 7)]:
        a = rng.normal(size=(m, n))
        x, y = solve_bimatrix(a, -a)
        assert _best_response_ok(a, -a, x, y)
        v1, v2, _, _ = equilibrium_values(a, -a)
        assert v1 == pytest.approx(_zero_sum_value(a), abs=1e-7)
        assert v2 == pytest.approx(-_zero_sum_value(a), abs=1e-7)


def test_equilibrium_values_give_each_player_its_own_payoff():
    # Battle of the sexes: (0, 0) pays (3, 1), (1, 1) pays (1, 3); the payoff sums tie at 4,
    # so the lowest row wins: (0, 0), and the players' values differ.
    a = np.array([[3.0, 0.0], [0.0, 1.0]])
    b = np.array([[1.0, 0.0], [0.0, 3.0]])
    v1, v2, x, y = equilibrium_values(a, b)
    assert (v1, v2) == (3.0, 1.0)
    assert x.tolist() == [1.0, 0.0] and y.tolist() == [1.0, 0.0]


def test_pure_selection_prefers_the_largest_sum_not_the_difference_or_first():
    # Pure equilibria (0, 0) paying (1, 1) and (1, 1) paying (3, 0): sums 2 and 3 -> (1, 1);
    # the difference A - B would prefer (1, 1) too, so add (2, 2) paying (0, 4): sum 4 wins,
    # while A - B = -4 is the smallest.
    a = np.array([[1.0, -9, -9], [-9, 3, -9], [-9, -9, 0]])
    b = np.array([[1.0, -9, -9], [-9, 0, -9], [-9, -9, 4]])
    assert pure_bimatrix_equilibria(a, b) == [(0, 0), (1, 1), (2, 2)]
    x, y = solve_bimatrix(a, b)
    assert x.tolist() == [0.0, 0.0, 1.0] and y.tolist() == [0.0, 0.0, 1.0]
    # Largest sum at the first cell: a max-sum rule, not "the last one found".
    a2 = np.array([[5.0, -9], [-9, 1]])
    x, y = solve_bimatrix(a2, a2)
    assert x.tolist() == [1.0, 0.0] and y.tolist() == [1.0, 0.0]


def test_pure_ties_go_to_the_lowest_row_then_the_lowest_column():
    # Every cell of row 1 is a pure equilibrium with sum 2 (the column player is indifferent
    # there): lowest column wins -> (1, 0). Row 0 is strictly worse for the row player.
    a = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    b = np.array([[5.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    assert pure_bimatrix_equilibria(a, b) == [(1, 0), (1, 1), (1, 2)]
    x, y = solve_bimatrix(a, b)
    assert x.tolist() == [0.0, 1.0] and y.tolist() == [1.0, 0.0, 0.0]
    # Row ties: (0, 1) and (1, 0) both pay (1, 1): lowest row -> (0, 1), not (1, 0).
    anti = np.array([[0.0, 1.0], [1.0, 0.0]])
    assert pure_bimatrix_equilibria(anti, anti) == [(0, 1), (1, 0)]
    x, y = solve_bimatrix(anti, anti)
    assert x.tolist() == [1.0, 0.0] and y.tolist() == [0.0, 1.0]


def test_equilibrium_check_rejects_a_deviation_by_either_player():
    # Prisoner's dilemma (0 cooperate, 1 defect).
    a = np.array([[-1.0, -3.0], [0.0, -2.0]])
    b = a.T
    e0, e1 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    assert is_bimatrix_equilibrium(a, b, e1, e1)
    # (defect, cooperate): only the column player gains by defecting (-3 -> -2).
    assert not is_bimatrix_equilibrium(a, b, e1, e0)
    assert _best_response_ok(a, b, e1, e0) is False
    # (cooperate, defect): only the row player gains.
    assert not is_bimatrix_equilibrium(a, b, e0, e1)
    # A game where only the column player can gain: the row player is indifferent everywhere.
    flat = np.zeros((2, 2))
    assert not is_bimatrix_equilibrium(flat, np.array([[0.0, 1.0], [0.0, 1.0]]), e0, e0)
    assert is_bimatrix_equilibrium(flat, np.array([[0.0, 1.0], [0.0, 1.0]]), e0, e1)
    # ... and only the row player.
    assert not is_bimatrix_equilibrium(np.array([[0.0, 0.0], [1.0, 1.0]]), flat, e0, e0)


def test_equilibrium_check_tolerance_and_probability_conditions():
    flat = np.zeros((2, 2))
    e0 = np.array([1.0, 0.0])
    half = np.array([0.5, 0.5])
    # A gain of 5e-8 is within tol = 1e-7, 2e-7 is not (either player).
    assert is_bimatrix_equilibrium(np.array([[0.0, 0.0], [5e-8, 5e-8]]), flat, e0, e0)
    assert not is_bimatrix_equilibrium(np.array([[0.0, 0.0], [2e-7, 2e-7]]), flat, e0, e0)
    assert is_bimatrix_equilibrium(flat, np.array([[0.0, 5e-8], [0.0, 5e-8]]), e0, e0)
    assert not is_bimatrix_equilibrium(flat, np.array([[0.0, 2e-7], [0.0, 2e-7]]), e0, e0)
    assert not is_bimatrix_equilibrium(np.array([[0.0, 0.0], [2e-7, 2e-7]]), flat, e0, e0, 1e-7)
    assert is_bimatrix_equilibrium(np.array([[0.0, 0.0], [2e-7, 2e-7]]), flat, e0, e0, 1e-6)
    # Profiles must be probability vectors (sums within 1e-6 of 1, entries >= -1e-9).
    assert is_bimatrix_equilibrium(flat, flat, half, half)
    assert is_bimatrix_equilibrium(flat, flat, np.array([0.5, 0.5 + 5e-7]), half)
    assert is_bimatrix_equilibrium(flat, flat, half, np.array([0.5, 0.5 + 5e-7]))
    assert not is_bimatrix_equilibrium(flat, flat, np.array([0.5, 0.5 + 2e-6]), half)
    assert not is_bimatrix_equilibrium(flat, flat, half, np.array([0.5, 0.5 + 2e-6]))
    assert not is_bimatrix_equilibrium(flat, flat, np.array([0.5, 0.5 - 2e-6]), half)
    assert not is_bimatrix_equilibrium(flat, flat, half, np.array([0.5, 0.5 - 2e-6]))
    assert not is_bimatrix_equilibrium(flat, flat, np.array([1.5, -0.5]), half)
    assert not is_bimatrix_equilibrium(flat, flat, half, np.array([1.5, -0.5]))
    assert is_bimatrix_equilibrium(flat, flat, np.array([1.0 + 1e-9, -1e-9]), half)
    assert is_bimatrix_equilibrium(flat, flat, half, np.array([1.0 + 1e-9, -1e-9]))
    assert not is_bimatrix_equilibrium(flat, flat, np.array([1.0 + 1e-8, -1e-8]), half)
    assert not is_bimatrix_equilibrium(flat, flat, half, np.array([1.0 + 1e-8, -1e-8]))
    assert isinstance(is_bimatrix_equilibrium(flat, flat, half, half), bool)


def test_pure_equilibria_tolerance():
    # Differences within 1e-9 count as ties (both cells best), 1e-6 do not.
    near = np.array([[1.0, 0.0], [1.0 - 1e-10, 0.0]])
    cols = np.array([[1.0, 0.0], [1.0, 0.0]])
    assert pure_bimatrix_equilibria(near, cols) == [(0, 0), (1, 0)]
    apart = np.array([[1.0, 0.0], [1.0 - 1e-6, 0.0]])
    assert pure_bimatrix_equilibria(apart, cols) == [(0, 0)]
    assert pure_bimatrix_equilibria(cols.T, apart.T) == [(0, 0)]
    assert pure_bimatrix_equilibria(cols.T, near.T) == [(0, 0), (0, 1)]


def test_n_player_pure_equilibria_on_uneven_action_counts():
    """Three players with 2, 3 and 4 actions: each player's payoff depends on its own action
    only, so the unique equilibrium is every player's own best action; brute force agrees."""
    best = (1, 2, 0)
    shape = (2, 3, 4)
    payoffs = np.zeros((3, *shape))
    for profile in itertools.product(*(range(k) for k in shape)):
        for i in range(3):
            payoffs[i][profile] = 1.0 if profile[i] == best[i] else -float(profile[i])
    assert pure_equilibria(payoffs) == [best]
    for profile in itertools.product(*(range(k) for k in shape)):
        assert is_pure_equilibrium(payoffs, profile) == (profile == best)
    # A gain of 1e-10 is a tie (within the tolerance); the all-equal game: every profile.
    assert len(pure_equilibria(np.zeros((3, *shape)))) == 24
    assert all(is_pure_equilibrium(np.zeros((3, *shape)), p) for p in [(0, 0, 0), (1, 2, 3)])
    tiny = np.zeros((3, *shape))
    tiny[2][:, :, 3] = 1e-10
    assert is_pure_equilibrium(tiny, (0, 0, 0)) and (0, 0, 0) in pure_equilibria(tiny)
    tiny[2][:, :, 3] = 1e-6
    assert not is_pure_equilibrium(tiny, (0, 0, 0)) and (0, 0, 0) not in pure_equilibria(tiny)


def test_lemke_howson_starts_from_label_0_by_default():
    # Coordination game: the path from label 0 ends at (0, 0), from label 1 at (1, 1).
    a = np.array([[2.0, 0.0], [0.0, 1.0]])
    x, y = lemke_howson(a, a)
    assert x.tolist() == [1.0, 0.0] and y.tolist() == [1.0, 0.0]
    x, y = lemke_howson(a, a, 1)
    assert x.tolist() == [0.0, 1.0] and y.tolist() == [0.0, 1.0]


def test_exact_equilibrium_passes_with_zero_tolerance():
    # Integer payoffs, pure profile: no deviation gains anything, exactly (<=, not <).
    a = np.array([[-1.0, -3.0], [0.0, -2.0]])
    e1 = np.array([0.0, 1.0])
    assert is_bimatrix_equilibrium(a, a.T, e1, e1, tol=0.0)


def test_pivot_without_a_positive_entry_is_unbounded():
    from planner.learn.nash import _pivot

    with pytest.raises(ArithmeticError, match="^unbounded pivot$"):
        _pivot(np.array([[-1.0, 1.0, 1.0], [0.0, 1.0, 2.0]]), [1, 2], 0)


def test_lemke_howson_gives_up_after_10_m_plus_n_squared_pivots(monkeypatch):
    """A path that never returns the dropped label stops after 10 (m + n)² pivots (2x3: 250)
    with an ArithmeticError, which solve_bimatrix treats as "try the next label"."""
    import planner.learn.nash as nash

    calls = []

    def never_back(tableau, basis, entering):
        calls.append(entering)
        return 4 if entering != 4 else 3  # labels 3 and 4 in turn, never the dropped 0

    monkeypatch.setattr(nash, "_pivot", never_back)
    with pytest.raises(ArithmeticError, match="^Lemke-Howson did not terminate$"):
        lemke_howson(np.eye(2, 3), np.eye(2, 3), 0)
    assert len(calls) == 10 * (2 + 3) ** 2


def test_payoffs_may_be_any_float_convertible_array():
    """The solvers convert their payoff arguments with dtype float: numeric strings (as read
    from a CSV file) are payoffs too, and give the same answers as the numbers."""
    pd = [["-1", "-3"], ["0", "-2"]]  # prisoner's dilemma, row player's payoffs
    pd_t = [["-1", "0"], ["-3", "-2"]]
    e1 = np.array([0.0, 1.0])
    assert is_bimatrix_equilibrium(pd, pd_t, e1, e1)
    assert not is_bimatrix_equilibrium(pd, pd_t, np.array([1.0, 0.0]), e1)
    assert is_bimatrix_equilibrium(np.zeros((2, 2)), pd_t, e1, e1)
    x, y = lemke_howson(pd, pd_t, 0)
    assert x.tolist() == [0.0, 1.0] and y.tolist() == [0.0, 1.0]
    three = np.zeros((3, 2, 2, 2)).astype(str)
    three[:] = "0"
    three[0][1, 0, 0] = "1"
    assert (1, 0, 0) in pure_equilibria(three) and (0, 0, 0) not in pure_equilibria(three)
    assert not is_pure_equilibrium(three, (0, 0, 0)) and is_pure_equilibrium(three, (1, 0, 0))


def test_n_player_gain_of_exactly_the_tolerance_is_a_tie():
    """A deviation gaining exactly _TOL = 1e-9 is not a gain (>= max - tol, > here + tol)."""
    payoffs = np.zeros((2, 2, 2))
    payoffs[0][1, 0] = 1e-9  # player 0 gains 1e-9 by switching to 1 from (0, 0)
    assert is_pure_equilibrium(payoffs, (0, 0))
    assert (0, 0) in pure_equilibria(payoffs) and (1, 0) in pure_equilibria(payoffs)
    payoffs[0][1, 0] = 2e-9
    assert not is_pure_equilibrium(payoffs, (0, 0)) and (0, 0) not in pure_equilibria(payoffs)


def test_bimatrix_gain_of_exactly_the_tolerance_is_a_tie_and_strings_are_payoffs():
    """Pure bimatrix equilibria: a cell exactly _TOL = 1e-9 below the best is still a best
    response (>=), for either player; payoffs convert with dtype float (numeric strings)."""
    zero = np.zeros((2, 2))
    a = np.array([[0.0, 0.0], [1e-9, 0.0]])
    assert pure_bimatrix_equilibria(a, zero) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert pure_bimatrix_equilibria(zero, a.T) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    pd = [["-1", "-3"], ["0", "-2"]]
    pd_t = [["-1", "0"], ["-3", "-2"]]
    assert pure_bimatrix_equilibria(pd, pd_t) == [(1, 1)]
    x, y = solve_bimatrix(pd, pd_t)
    assert x.tolist() == [0.0, 1.0] and y.tolist() == [0.0, 1.0]
    pennies = [["1", "-1"], ["-1", "1"]]
    anti = [["-1", "1"], ["1", "-1"]]
    x, y = solve_bimatrix(pennies, anti)
    assert x == pytest.approx([0.5, 0.5]) and y == pytest.approx([0.5, 0.5])
