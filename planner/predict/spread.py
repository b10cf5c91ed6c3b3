"""How far a target may be from its predicted path: the error model of every long-range plan.

The paper predicts a target over a short window only (eq. 6-7 and the prediction window
Δt_p of eq. 12-13) and gives no error model for it. The planners here look much farther ahead
(relay planning, planner/tactics/relay.py, over 120 s; the look-ahead,
planner/tactics/lookahead.py, over its horizon), so they need one. The look-ahead uses

    σ(t)² = σ₀² + (κ v t)²

per axis, t the lead time, σ₀ the fused track's position error now (from the Kalman
covariance of eq. 1's filters) and v the target's speed. The error grows in proportion to how
far the target can go in t, at a rate κ that does not depend on the map: a faster target strays
farther from any prediction in the same time. Relay planning's ``closed-loop`` option uses
:func:`closed_loop_spread_m`, the same error less what a re-planning UAV makes up; its default
keeps its own σ(t) = 5 m + 0.3 m/s · t (planner/tactics/relay.py).

κ = 0.6 was first chosen for the look-ahead on development maps (docs/lookahead.md, first
round) and then measured: on 16 generated development maps (four families, family seed 36,
seed 0), the straight-line extension that relay planning uses missed the true target position
by a root mean square of 0.52-0.62 × v t per axis at leads of 5-60 s, and 0.45-0.66 in every
family at every lead (docs/paper-notes.md, "Relay planning", the error model).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.special import chndtr, ndtr

FloatArray = NDArray[np.float64]

#: κ of σ(t)² = σ₀² + (κ v t)²: per-axis prediction error per metre a target can travel.
PREDICTION_GROWTH = 0.6


def spread_m(sigma0_m: float, speed_mps: float, growth: float, grid_s: FloatArray) -> FloatArray:
    """σ(t) = sqrt(σ₀² + (κ v t)²) on ``grid_s`` (κ = ``growth``).

    >>> spread_m(3.0, 2.0, 1.0, np.array([0.0, 2.0])).tolist()
    [3.0, 5.0]
    """
    t = np.asarray(grid_s, dtype=float)
    return np.sqrt(sigma0_m**2 + (growth * speed_mps * t) ** 2)


def closed_loop_spread_m(
    sigma0_m: float,
    target_speed_mps: float,
    uav_speeds_mps: FloatArray,
    growth: float,
    grid_s: FloatArray,
) -> FloatArray:
    """σ_i(t)² = σ₀² + (max(κ v - V_i, 0) t)² (N, T): the error a UAV that re-plans every step
    still has to make up at lead time t (docs/paper-notes.md, "Relay planning").

    A plan is made again at every decision step, so UAV i, flying at V_i, turns toward where
    the target really is as its deviation from the prediction shows. The deviation grows at
    κ v (per axis, :func:`spread_m`), and the UAV makes up to V_i of it per second: it falls
    behind only by the excess κ v - V_i, and not at all when it is the faster.

    >>> closed_loop_spread_m(3.0, 5.0, np.array([1.0, 4.0]), 0.6, np.array([0.0, 2.0])).tolist()
    [[3.0, 5.0], [3.0, 3.0]]
    """
    uav_speeds = np.atleast_1d(np.asarray(uav_speeds_mps, dtype=float))
    excess = np.maximum(growth * target_speed_mps - uav_speeds, 0.0)
    t = np.asarray(grid_s, dtype=float)
    return np.sqrt(sigma0_m**2 + (excess[:, None] * t[None, :]) ** 2)


#: Farther than this many σ from the disc's edge, the disc probability is 0 or 1 (off by less
#: than exp(-TAIL_SIGMAS² / 2) ≈ 1e-14).
TAIL_SIGMAS = 8.0
#: Below this σ / r the disc probability is taken in its limit Φ((r - gap) / σ): within 2e-5 of
#: the exact value there (scipy's non-central χ² returns NaN below about σ / r = 5e-6).
SHARP_SIGMA_RATIO = 1e-4


def edge_probability(radius_m: FloatArray, gap_m: FloatArray, sigma_m: FloatArray) -> FloatArray:
    """Φ((r - gap) / σ): the one-dimensional reading of :func:`disc_probability`, the error
    taken along the line from the UAV only. Close to it while σ ≪ r (off by up to about 0.02 at
    σ = r / 10, 0.05 at r / 4); for σ ≳ r it tends to 1/2 whatever the gap. Relay planning's
    first model and its default (planner/tactics/relay.py, with σ(t) = 5 m + 0.3 m/s · t).

    >>> float(edge_probability(50.0, 50.0, 7.0))
    0.5
    """
    r = np.asarray(radius_m, dtype=float)
    sigma = np.maximum(np.asarray(sigma_m, dtype=float), 1e-9)
    return ndtr((r - np.asarray(gap_m, dtype=float)) / sigma)


def disc_probability(radius_m: FloatArray, gap_m: FloatArray, sigma_m: FloatArray) -> FloatArray:
    """P(|X - u| ≤ r) for X ~ N(μ, σ² I₂) and |μ - u| = gap: the chance that a target whose
    predicted place is ``gap_m`` from a UAV is inside its sensing disc (eq. 2's r), element by
    element with numpy broadcasting.

    |X - u|² / σ² is non-central χ² with 2 degrees of freedom and non-centrality (gap / σ)², so
    the answer is its distribution function at (r / σ)² (scipy.special.chndtr). It tends to 0
    as σ grows (≈ r² / 2σ² at gap = 0), where Φ((r - gap) / σ), the one-dimensional reading,
    tends to 1/2 whatever the gap. For σ → 0 it is the hard disc (1/2 exactly at gap = r).

    >>> round(float(disc_probability(1.0, 0.0, 1.0)), 12)  # 1 - exp(-r² / 2σ²)
    0.393469340287
    """
    r, gap, sigma = np.broadcast_arrays(
        np.asarray(radius_m, dtype=float),
        np.asarray(gap_m, dtype=float),
        np.maximum(np.asarray(sigma_m, dtype=float), 1e-12),
    )
    # Beyond TAIL_SIGMAS σ of the edge the answer is 0 or 1 to within exp(-TAIL_SIGMAS² / 2)
    # (the 2-D error's tail): χ² is computed only inside that band, and only where σ is not
    # so small that it loses its accuracy (there: the Φ limit).
    out = np.where(gap < r, 1.0, 0.0)
    sharp = sigma < SHARP_SIGMA_RATIO * r
    out[sharp] = ndtr((r[sharp] - gap[sharp]) / sigma[sharp])
    band = ~sharp & (np.abs(gap - r) <= TAIL_SIGMAS * sigma)
    ratio_r, ratio_gap = r[band] / sigma[band], gap[band] / sigma[band]
    out[band] = chndtr(ratio_r**2, 2.0, ratio_gap**2)
    return out


def position_sigma_m(covariance: FloatArray) -> float:
    """σ₀: the per-axis standard deviation of a track's position, sqrt((P_xx + P_yy) / 2) of its
    4 × 4 state covariance (x, y, ẋ, ẏ); a negative trace from round-off counts as 0.

    >>> position_sigma_m(np.diag([9.0, 16.0, 1.0, 1.0]))  # sqrt(12.5)
    3.5355339059327378
    """
    cov = np.asarray(covariance, dtype=float)
    return math.sqrt(max(float(cov[0, 0] + cov[1, 1]), 0.0) / 2.0)


__all__ = [
    "PREDICTION_GROWTH",
    "SHARP_SIGMA_RATIO",
    "TAIL_SIGMAS",
    "closed_loop_spread_m",
    "disc_probability",
    "edge_probability",
    "position_sigma_m",
    "spread_m",
]
