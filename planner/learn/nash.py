"""Stage-game equilibria for Nash Q-learning, eq. (23)-(24) (Hu and Wellman, 2003).

Eq. (24) needs, in every state, a Nash equilibrium (π^1, ..., π^N) of the stage game whose
payoffs are the agents' Q values, and every agent, computing alone, must select the *same*
equilibrium. For two-player (bimatrix) games — the pairwise stage games the factored Nash-Q uses —
:func:`solve_bimatrix` returns one equilibrium by a fixed rule:

1. if pure equilibria exist, the one with the largest payoff sum A + B (ties: the lowest row,
   then the lowest column);
2. otherwise the Lemke-Howson path from dropped label 0, 1, ... (in that order), taking the
   first end point that passes the equilibrium check (:func:`is_bimatrix_equilibrium`).

Both rules are deterministic functions of the payoff matrices, so agents holding the same tables
agree. For N-player games :func:`pure_equilibria` enumerates the pure equilibria and
:func:`is_pure_equilibrium` checks one.

>>> import numpy as np
>>> x, y = solve_bimatrix(np.array([[1.0, -1], [-1, 1]]), np.array([[-1.0, 1], [1, -1]]))
>>> x.round(6).tolist(), y.round(6).tolist()
([0.5, 0.5], [0.5, 0.5])
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_TOL = 1e-9


def is_bimatrix_equilibrium(
    a: FloatArray, b: FloatArray, x: FloatArray, y: FloatArray, tol: float = 1e-7
) -> bool:
    """True when no player gains more than ``tol`` by deviating from the mixed profile (x, y)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    row_value = float(x @ a @ y)
    col_value = float(x @ b @ y)
    return bool(
        (a @ y).max() <= row_value + tol
        and (x @ b).max() <= col_value + tol
        and abs(x.sum() - 1) < 1e-6
        and abs(y.sum() - 1) < 1e-6
        and x.min() >= -1e-9
        and y.min() >= -1e-9
    )


def pure_bimatrix_equilibria(a: FloatArray, b: FloatArray) -> list[tuple[int, int]]:
    """All pure equilibria (row, column), in row-major order."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    row_best = a >= a.max(axis=0, keepdims=True) - _TOL
    col_best = b >= b.max(axis=1, keepdims=True) - _TOL
    return [(int(i), int(j)) for i, j in zip(*np.nonzero(row_best & col_best), strict=True)]


def _tableau(m: FloatArray, identity_first: bool) -> FloatArray:
    rows = m.shape[0]
    eye = np.eye(rows)
    body = np.hstack([eye, m]) if identity_first else np.hstack([m, eye])
    return np.hstack([body, np.ones((rows, 1))])


def _pivot(tableau: FloatArray, basis: list[int], entering: int) -> int:
    """Pivot ``entering`` into the basis by the minimum-ratio test; returns the leaving label."""
    col = tableau[:, entering]
    ratios = np.where(col > _TOL, tableau[:, -1] / np.where(col > _TOL, col, 1.0), np.inf)
    if not np.isfinite(ratios).any():
        raise ArithmeticError("unbounded pivot")
    row = int(np.argmin(ratios))
    tableau[row] /= tableau[row, entering]
    for r in range(tableau.shape[0]):
        if r != row:
            tableau[r] -= tableau[r, entering] * tableau[row]
    leaving = basis[row]
    basis[row] = entering
    return leaving


def lemke_howson(
    a: FloatArray, b: FloatArray, dropped_label: int = 0
) -> tuple[FloatArray, FloatArray]:
    """One end of the Lemke-Howson path of the bimatrix game (A, B) from ``dropped_label``
    (0..m-1 row strategies, m..m+n-1 column strategies). Payoffs are shifted to be positive,
    which does not change the equilibria."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    m, n = a.shape
    a = a - a.min() + 1.0
    b = b - b.min() + 1.0
    # Row tableau (n rows): [B^T | I_n | 1], labels: row strategies 0..m-1, then m..m+n-1.
    row_t = _tableau(b.T, identity_first=False)
    row_basis = list(range(m, m + n))
    # Column tableau (m rows): [I_m | A | 1], labels 0..m-1 slack, m..m+n-1 column strategies.
    col_t = _tableau(a, identity_first=True)
    col_basis = list(range(m))
    entering = dropped_label
    # The dropped label enters the tableau in which it is non-basic.
    in_row = entering < m
    for _ in range(10 * (m + n) ** 2):
        if in_row:
            leaving = _pivot(row_t, row_basis, entering)
        else:
            leaving = _pivot(col_t, col_basis, entering)
        if leaving == dropped_label:
            break
        entering = leaving
        in_row = not in_row
    else:
        raise ArithmeticError("Lemke-Howson did not terminate")
    x = np.zeros(m)
    y = np.zeros(n)
    for r, label in enumerate(row_basis):
        if label < m:
            x[label] = row_t[r, -1]
    for r, label in enumerate(col_basis):
        if label >= m:
            y[label - m] = col_t[r, -1]
    if x.sum() <= 0 or y.sum() <= 0:
        raise ArithmeticError("degenerate end point")
    return x / x.sum(), y / y.sum()


def solve_bimatrix(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A Nash equilibrium (x, y) of the bimatrix game (A, B), selected deterministically."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    m, n = a.shape
    pure = pure_bimatrix_equilibria(a, b)
    if pure:
        i, j = max(pure, key=lambda ij: (a[ij] + b[ij], -ij[0], -ij[1]))
        x = np.zeros(m)
        y = np.zeros(n)
        x[i] = y[j] = 1.0
        return x, y
    for label in range(m + n):
        try:
            x, y = lemke_howson(a, b, label)
        except ArithmeticError:
            continue
        if is_bimatrix_equilibrium(a, b, x, y, tol=1e-6 * max(1.0, float(np.abs(a).max()))):
            return x, y
    raise ArithmeticError("no equilibrium found (degenerate game)")


def equilibrium_values(a: FloatArray, b: FloatArray) -> tuple[float, float, FloatArray, FloatArray]:
    """(NashQ^1, NashQ^2, x, y): eq. (24)'s payoffs π^1 π^2 Q^i at the selected equilibrium."""
    x, y = solve_bimatrix(a, b)
    return float(x @ a @ y), float(x @ b @ y), x, y


def pure_equilibria(payoffs: FloatArray) -> list[tuple[int, ...]]:
    """All pure equilibria of an N-player game; ``payoffs`` has shape (N, A_1, ..., A_N), with
    payoffs[i][profile] player i's payoff."""
    p = np.asarray(payoffs, float)
    n = p.shape[0]
    best = np.ones(p.shape[1:], dtype=bool)
    for i in range(n):
        best &= p[i] >= p[i].max(axis=i, keepdims=True) - _TOL
    return [tuple(int(k) for k in idx) for idx in zip(*np.nonzero(best), strict=True)]


def is_pure_equilibrium(payoffs: FloatArray, profile: tuple[int, ...]) -> bool:
    """True when no player gains by changing only its own action in ``profile``."""
    p = np.asarray(payoffs, float)
    for i in range(p.shape[0]):
        idx = list(profile)
        here = p[i][tuple(idx)]
        for alt in range(p.shape[1 + i]):
            idx[i] = alt
            if p[i][tuple(idx)] > here + _TOL:
                return False
        idx[i] = profile[i]
    return True
