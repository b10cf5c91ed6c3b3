"""The reward of Sect. 4.2, eq. (27)-(30), and the state sections of eq. (25).

Per UAV and step k -> k+1:

- Δ1 = d_uo(k+1) - d_uo(k): distance to the nearest obstacle surface or other UAV (the paper:
  "the obstacle can be a fixed barrier or other UAVs closest to the UAV");
- Δ2 = d_ut(k+1) - d_ut(k): distance to the UAV's virtual tracking point;
- Δ3 = μ = |Δ1 / Δ2| (eq. 27), compared with 1;
- Δ4 = d_s(k+1) - d_s(k), d_s the sum of distances to the other UAVs (eq. 28).

How the terms combine (the paper lists them as cases of one function; we add them,
docs/paper-notes.md, eq. 29): r = (the sign-case value of eq. 29 for Δ1..Δ4)
+ (-500 if d_uo(k+1) < 5 m) + (+500 if d_ut(k+1) < 5 m); and at the end of a learning cycle each
UAV also gets its share of the cycle term (+100 if Φ ∈ [D̄ - ξ, D̄ + ξ], else -100), assigned
by its tracking contribution ς_i of eq. (30) (:func:`cycle_rewards`). A zero difference counts
with the "> 0" cases (it is neither approaching an obstacle nor closing on the tracking point), and
Δ3 = 1 (or Δ2 = 0) with the "> 1" cases.

>>> sign_case_reward(1.0, -2.0, 0.5, 1.0)  # away from obstacles, closing, slowly, dispersing
150.0
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

COLLISION_DISTANCE_M = 5.0
COLLISION_REWARD = -500.0
REACH_DISTANCE_M = 5.0
REACH_REWARD = 500.0
BAND_REWARD = 100.0

# Eq. (29), indexed by (Δ1 > 0, Δ2 > 0, Δ3 > 1, Δ4 > 0).
_TABLE = {
    (False, True, False, False): -200.0,
    (False, True, False, True): -175.0,
    (False, True, True, False): -150.0,
    (False, True, True, True): -125.0,
    (True, True, False, False): -100.0,
    (True, True, False, True): -75.0,
    (True, True, True, False): -50.0,
    (True, True, True, True): -25.0,
    (False, False, False, False): 25.0,
    (False, False, False, True): 50.0,
    (False, False, True, False): 75.0,
    (False, False, True, True): 100.0,
    (True, False, False, False): 125.0,
    (True, False, False, True): 150.0,
    (True, False, True, False): 175.0,
    (True, False, True, True): 200.0,
}


def sign_case_reward(d1: float, d2: float, d3: float, d4: float) -> float:
    """The sixteen sign cases of eq. (29) for Δ1, Δ2, Δ3 (= μ of eq. 27) and Δ4."""
    return _TABLE[(d1 >= 0.0, d2 >= 0.0, d3 >= 1.0, d4 >= 0.0)]


def mu(d1: float, d2: float) -> float:
    """Eq. (27): |Δ1 / Δ2| (inf when Δ2 = 0)."""
    return abs(d1 / d2) if d2 != 0 else math.inf


def step_reward(
    d_uo_k: float, d_uo_k1: float, d_ut_k: float, d_ut_k1: float, d_s_k: float, d_s_k1: float
) -> float:
    """Eq. (29) for one UAV and one step, with the collision and reach terms added."""
    d1 = d_uo_k1 - d_uo_k
    d2 = d_ut_k1 - d_ut_k
    r = sign_case_reward(d1, d2, mu(d1, d2), d_s_k1 - d_s_k)
    if d_uo_k1 < COLLISION_DISTANCE_M:
        r += COLLISION_REWARD
    if d_ut_k1 < REACH_DISTANCE_M:
        r += REACH_REWARD
    return r


def tracking_contribution(sensing: FloatArray, flight_m: FloatArray) -> FloatArray:
    """Eq. (30): ς_i = Σ_k D_it(k) / Σ_k dis_i(k); ``sensing`` (E, N), ``flight_m`` (E, N)."""
    num = np.asarray(sensing, dtype=float).sum(axis=0)
    den = np.asarray(flight_m, dtype=float).sum(axis=0)
    return np.where(den > 0, num / np.maximum(den, 1e-12), 0.0)


def _complement(share: FloatArray) -> FloatArray:
    """(1 - share_i) / (K - 1) over the K entries (the whole to a lone one); sums to 1."""
    k = len(share)
    return (1.0 - share) / (k - 1) if k > 1 else np.ones(k)


def cycle_rewards(phi: float, d_bar: float, xi: float, contribution: FloatArray) -> FloatArray:
    """The Φ-band term of eq. (29) for a cycle, assigned by tracking contribution (eq. 30).

    Φ = Σ_k Σ_i D_it(k). In the band the team earns +100, shared as ς_i / Σ ς: the UAVs that
    sensed most per metre flown get most. Outside it the team gets -100 (our assignment; the
    paper says only that the total "needs to be assigned to each individual"):

    * below the band (too little sensing), shared over all UAVs by the complement,
      (1 - ς_i / Σ ς) / (N - 1): it falls on those that contributed least, not on the best
      trackers;
    * above it (more sensing than needed), shared by the same complement among the UAVs that
      took part (ς_i > 0) only: the paper wants the small contributors to "give up
      participation" and rewards the actions that do, so a UAV that sensed nothing gets none
      of it.

    Equal shares when no UAV sensed anything; a lone UAV takes the whole term
    (docs/paper-notes.md, "Φ band")."""
    c = np.asarray(contribution, dtype=float)
    n = len(c)
    share = c / c.sum() if c.sum() > 0 else np.full(n, 1.0 / max(n, 1))
    if d_bar - xi <= phi <= d_bar + xi:
        return BAND_REWARD * share
    if phi < d_bar - xi or not (c > 0).any():
        return -BAND_REWARD * _complement(share)
    blame = np.zeros(n)
    took_part = c > 0
    blame[took_part] = _complement(c[took_part] / c[took_part].sum())
    return -BAND_REWARD * blame


def distance_section(d_m: float, d_bar_m: float, sections: int) -> int:
    """Eq. (25): 0-based section index of a distance: 0 for (0, d̄], 1 for (d̄, 2d̄], ...,
    the last section also taking everything beyond."""
    if d_m <= 0:
        return 0
    return min(int(math.ceil(d_m / d_bar_m)) - 1, sections - 1)
