"""Stage-game solver internals for eq. (24): the Lemke-Howson tableaux and ratio test, the
end-point guard, and solve_bimatrix's fallback rule (labels 0, 1, ... in order, the first end
point passing the equilibrium check with tolerance 1e-6 max(1, max |A|))."""

import numpy as np
import pytest

import planner.learn.nash as nash

# Matching pennies: no pure equilibrium, so solve_bimatrix goes to the Lemke-Howson fallback.
PENNIES_A = np.array([[1.0, -1.0], [-1.0, 1.0]])
HALF = np.array([0.5, 0.5])


def test_tableaux_are_identity_payoffs_and_a_column_of_ones():
    """Row tableau [M | I | 1], column tableau [I | M | 1], by hand for a 2 x 3 M."""
    m = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    after = nash._tableau(m, identity_first=False)
    assert after.tolist() == [[1, 2, 3, 1, 0, 1], [4, 5, 6, 0, 1, 1]]
    before = nash._tableau(m, identity_first=True)
    assert before.tolist() == [[1, 0, 1, 2, 3, 1], [0, 1, 4, 5, 6, 1]]


def test_ratio_test_ignores_entries_not_above_the_tolerance():
    """An entry of exactly 1e-9 in the entering column is no pivot candidate: the pivot row is
    the one with entry 1 (ratio 10), not the one with entry 1e-9 (which a ratio 5 / 1 would
    wrongly make the minimum). Worked by hand: row 1 is divided by 1, row 0 loses 1e-9 x row 1."""
    t = np.array([[1e-9, 1.0, 0.0, 5.0], [1.0, 0.0, 1.0, 10.0]])
    basis = [1, 2]
    assert nash._pivot(t, basis, 0) == 2
    assert basis == [1, 0]
    np.testing.assert_allclose(t[1], [1.0, 0.0, 1.0, 10.0], rtol=0, atol=0)
    np.testing.assert_allclose(t[0], [0.0, 1.0, -1e-9, 5.0 - 1e-8], rtol=0, atol=1e-15)
    # With 1e-9 the only positive entry the column is unbounded.
    with pytest.raises(ArithmeticError, match="unbounded pivot"):
        nash._pivot(np.array([[1e-9, 1.0, 5.0], [-1.0, 0.0, 3.0]]), [1, 2], 0)


@pytest.mark.parametrize(("dropped", "empty"), [(0, "y"), (2, "x")])
def test_an_end_point_with_one_empty_side_is_refused(monkeypatch, dropped, empty):
    """A path cut after its first pivot (the dropped label reported as leaving at once) ends
    with only one tableau pivoted: dropping row label 0 fills x and leaves y = 0, dropping
    column label 2 (m = 2) fills y and leaves x = 0. Neither is a mixed profile: refused."""
    real = nash._pivot

    def cut_short(tableau, basis, entering):
        real(tableau, basis, entering)
        return dropped

    monkeypatch.setattr(nash, "_pivot", cut_short)
    with pytest.raises(ArithmeticError, match="^degenerate end point$"):
        nash.lemke_howson(PENNIES_A, -PENNIES_A, dropped)


def _scripted(monkeypatch, ends):
    """Replace lemke_howson by a script: ``ends[label]`` is the end point returned for that
    dropped label (or None: the path fails). Returns the list of labels asked for."""
    asked = []

    def fake(a, b, dropped_label=0):
        asked.append(dropped_label)
        end = ends.get(dropped_label)
        if end is None:
            raise ArithmeticError("scripted failure")
        return end

    monkeypatch.setattr(nash, "lemke_howson", fake)
    return asked


def _off(delta):
    """x = (1/2 + δ, 1/2 - δ) against y = (1/2, 1/2) in s x matching pennies (B = -A): the row
    player cannot gain (A y = 0), the column player gains 2 s δ by a pure deviation."""
    return np.array([0.5 + delta, 0.5 - delta]), HALF.copy()


def test_a_failed_path_goes_on_to_the_next_dropped_label(monkeypatch):
    asked = _scripted(monkeypatch, {1: (HALF.copy(), HALF.copy())})
    x, y = nash.solve_bimatrix(PENNIES_A, -PENNIES_A)
    assert asked == [0, 1]
    assert x.tolist() == [0.5, 0.5] and y.tolist() == [0.5, 0.5]


def test_no_end_point_at_all_is_an_error(monkeypatch):
    asked = _scripted(monkeypatch, {})
    with pytest.raises(ArithmeticError, match=r"^no equilibrium found \(degenerate game\)$"):
        nash.solve_bimatrix(PENNIES_A, -PENNIES_A)
    assert asked == [0, 1, 2, 3]  # every label m + n = 4 tried


def test_equilibrium_check_tolerance_scales_with_the_largest_payoff(monkeypatch):
    """Payoffs x 100: tolerance 1e-6 x 100 = 1e-4. Label 0 ends 2e-4 short of an equilibrium
    (δ = 1e-6: rejected), label 1 5e-5 short (δ = 2.5e-7: accepted, and returned), label 2 at
    the exact one."""
    ends = {0: _off(1e-6), 1: _off(2.5e-7), 2: (HALF.copy(), HALF.copy())}
    asked = _scripted(monkeypatch, ends)
    x, y = nash.solve_bimatrix(100 * PENNIES_A, -100 * PENNIES_A)
    assert asked == [0, 1]
    assert x.tolist() == [0.5 + 2.5e-7, 0.5 - 2.5e-7] and y.tolist() == [0.5, 0.5]


def test_equilibrium_check_tolerance_is_at_least_1e_6(monkeypatch):
    """Payoffs within ±1: tolerance 1e-6 (the floor of max(1, max |A|)). A gain of 1.5e-6
    (δ = 7.5e-7) is rejected, a gain of 5e-7 (δ = 2.5e-7) accepted."""
    ends = {0: _off(7.5e-7), 1: _off(2.5e-7)}
    asked = _scripted(monkeypatch, ends)
    x, _ = nash.solve_bimatrix(PENNIES_A, -PENNIES_A)
    assert asked == [0, 1]
    assert x.tolist() == [0.5 + 2.5e-7, 0.5 - 2.5e-7]
    # Half of 1e-4: payoffs up to 0.5 still get 1e-6, not 5e-7.
    asked.clear()
    x, _ = nash.solve_bimatrix(0.5 * PENNIES_A, -0.5 * PENNIES_A)
    assert asked == [0] and x.tolist() == [0.5 + 7.5e-7, 0.5 - 7.5e-7]
