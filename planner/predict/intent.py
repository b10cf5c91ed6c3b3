"""Intent estimation, Sect. 3.2, eq. (8)-(13).

From the fused track, two consecutive observation windows of Δt_o each (the current one ending now
and the previous one before it) give:

- ṽ, v̄: the target's mean speed in the current and the previous window (the mean magnitude of
  the fused velocity estimates in the window: smoother than differencing noisy positions);
- f̃, f̄: the mean obstacle density of eq. (10), (1/κ) Σ_k 1 / ||p_t(k) - p_o(k)||, where p_o(k) is
  the nearest point of the nearest obstacle within δ of the target (a sample with no obstacle
  within δ adds 0).

Eq. (9): x = α (ṽ - v̄) + β (f̃ - f̄); eq. (8): f(x) = 1 / (1 + e^-x). f > 0.5 is trend motion,
f < 0.5 reverse motion, f = 0.5 maintaining motion; since estimates are never exactly equal, we
call |f - 0.5| <= ``maintain_band`` maintaining (docs/paper-notes.md, eq. 8-9).
Eq. (11): η = 2.5 - f - |f - 0.5| in [1, 2]; eq. (12): h = h̄ / η samples; eq. (13): Δt_p = η Δt̄_p.

>>> round(eta(0.5), 6), round(eta(1.0), 6), round(eta(0.0), 6)
(2.0, 1.0, 2.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]

#: |f(x) - 0.5| at or below this counts as maintaining motion.
DEFAULT_MAINTAIN_BAND = 0.025

MAINTAIN, TREND, REVERSE = "maintain", "trend", "reverse"


def sigmoid(x: float) -> float:
    """Eq. (8)."""
    return 1.0 / (1.0 + math.exp(-x))


def eta(f: float) -> float:
    """Eq. (11): η = 2.5 - f - |f - 0.5|."""
    return 2.5 - f - abs(f - 0.5)


def sample_count(h_bar: int, eta_value: float) -> int:
    """Eq. (12): h = h̄ / η, rounded, at least 2."""
    return max(2, int(round(h_bar / eta_value)))


def prediction_window_s(dt_p_bar_s: float, eta_value: float) -> float:
    """Eq. (13): Δt_p = η Δt̄_p."""
    return eta_value * dt_p_bar_s


def obstacle_density(positions_m: FloatArray, world: WorldMap, delta_m: float) -> float:
    """Eq. (10): mean of 1/distance to the nearest obstacle within δ (0 for samples with none)."""
    pts = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    if not len(pts) or not world.polygons:
        return 0.0
    d = world.obstacle_distance_m(pts)
    inv = np.where(d <= delta_m, 1.0 / np.maximum(d, 0.5), 0.0)
    return float(inv.mean())


@dataclass(frozen=True)
class IntentEstimate:
    """One target's intent at one decision step."""

    target_id: str
    time_s: float
    v_current_mps: float
    v_previous_mps: float
    f_current: float
    f_previous: float
    x: float
    probability: float  # f(x) of eq. (8)
    motion: str  # maintain / trend / reverse
    eta: float  # eq. (11)
    samples: int  # h of eq. (12)
    prediction_window_s: float  # Δt_p of eq. (13)


#: Two sample times closer than this are the same instant (the filter rate's float steps).
_SAME_TIME_S = 1e-9


def window(times_s: FloatArray, end_s: float, length_s: float) -> NDArray[np.bool_]:
    """Mask of the samples in the half-open window (end - length, end]: consecutive windows of
    the same length share no sample (docs/paper-notes.md, eq. 8-13).

    >>> window(np.array([0.0, 0.1, 0.2, 0.3]), 0.3, 0.2).tolist()
    [False, False, True, True]
    """
    t = np.asarray(times_s)
    return (t > end_s - length_s + _SAME_TIME_S) & (t <= end_s + _SAME_TIME_S)


def estimate_intent(
    target_id: str,
    times_s: FloatArray,
    positions_m: FloatArray,
    velocities_mps: FloatArray,
    world: WorldMap,
    *,
    alpha: float,
    beta: float,
    delta_m: float,
    dt_o_s: float,
    h_bar: int,
    dt_p_bar_s: float,
    maintain_band: float = DEFAULT_MAINTAIN_BAND,
) -> IntentEstimate:
    """Eq. (8)-(13) from a fused track history (K samples, oldest first)."""
    t = np.asarray(times_s, dtype=float)
    pos = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    vel = np.asarray(velocities_mps, dtype=float).reshape(-1, 2)
    now = float(t[-1]) if len(t) else 0.0
    cur = window(t, now, dt_o_s)
    prev = window(t, now - dt_o_s, dt_o_s)
    speed = np.linalg.norm(vel, axis=1)
    v_cur = float(speed[cur].mean()) if cur.any() else 0.0
    v_prev = float(speed[prev].mean()) if prev.any() else v_cur
    f_cur = obstacle_density(pos[cur], world, delta_m)
    f_prev = obstacle_density(pos[prev], world, delta_m) if prev.any() else f_cur
    x = alpha * (v_cur - v_prev) + beta * (f_cur - f_prev)
    prob = sigmoid(x)
    if abs(prob - 0.5) <= maintain_band:
        motion = MAINTAIN
    elif prob > 0.5:
        motion = TREND
    else:
        motion = REVERSE
    e = eta(prob)
    return IntentEstimate(
        target_id=target_id,
        time_s=now,
        v_current_mps=v_cur,
        v_previous_mps=v_prev,
        f_current=f_cur,
        f_previous=f_prev,
        x=x,
        probability=prob,
        motion=motion,
        eta=e,
        samples=sample_count(h_bar, e),
        prediction_window_s=prediction_window_s(dt_p_bar_s, e),
    )
