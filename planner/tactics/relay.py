"""Relay planning: which UAV waits where on which target's predicted path (Fig. 1b, Theorem 1).

The paper's active tracking (Sect. 1, Fig. 1b) has slow UAVs "prepare in advance" on the trend of
a target's trajectory instead of flying at the target, and Theorem 1 says a UAV that has the
target in its disc does best by flying along the target's velocity: the faster target then needs
2r / (v - V) to cross the disc, where a head-on pass lasts only 2r / (v + V). Def. 6 places the
virtual tracking point on curves inside the maximum reachable region (eq. 18), r + Δt_p V, a few
metres beyond r; it says nothing of UAVs farther away (the paper's "patrol") nor of how the team
hands a target on from one UAV to the next. This module fills that gap (docs/paper-notes.md,
"relay planning"):

* each target's future is its trunk line (eq. 7) extended at its speed over a horizon H;
* a *plan* of UAV i for target j with meeting time t_m: fly straight to the predicted point
  P_j(t_m), arriving after τ = |P_j(t_m) - P_i| / V, then fly along the target's direction at V
  (Theorem 1). ``t_m = 0`` with the target in range is "fly along it now";
* the prediction is wrong by more the farther ahead it looks: the target's place at lead time t
  is taken as P_j(t) plus an isotropic Gaussian error of scale σ(t), the caller's, so a plan
  covers t with probability p(t), gap(t) the planned UAV's distance to P_j(t) (σ → 0:
  covered exactly when within r). Two models (planner/predict/spread.py):
  - ``fixed`` (the default): σ(t) = 5 m + 0.3 m/s · t and p(t) = Φ((r - gap(t)) / σ(t)),
    Φ the standard normal distribution (``edge_probability``);
  - ``closed-loop``: σ_ij(t)² = σ₀² + (max(κ v_j - V_i, 0) t)², the prediction erring by
    κ v_j t and a UAV that re-plans every step making up V_i of it per second
    (``closed_loop_spread_m``), and p(t) the exact chance of the disc (``disc_probability``);
* the team's value is, per target, the expected discounted time it is in view of at least one
  UAV, V_j = Σ_t w(t) (1 - Π_i (1 - p_ij(t))) with w(t) = exp(-t / T_w), treating the UAVs'
  misses as independent. Unlike a hard "within r" union, a second UAV on the same stretch adds
  Σ w p (1 - p): some redundancy where the first one's cover is doubtful (late, or at the
  edge of its disc);
* plans are chosen greedily, one UAV at a time, each adding the most value (V_j is monotone and
  submodular in the set of plans, so greedy is within 1 - 1/e of the best set). A UAV whose
  best plan adds less than ``min_gain_s`` gets none;
* ``keep_held`` (an option, off by default): a UAV that alone has a target in its disc now
  (its distance to P_j(0) at most r, no other UAV's so) plans for the targets it so holds only.
  Not in the paper. The plans score each future on a straight line at the target's speed, so a
  target faster than its UAV is scored as lost within (r - gap) / (v - V), while an evasive
  target turns toward its destinations and a UAV that re-plans every step keeps it far longer;
  where targets are as many as the UAVs or more, the greedy value then trades a target in hand
  for one nobody has (docs/paper-notes.md, "Relay planning", "A target in hand"). It bars
  relay plans only: a holder whose best plan adds too little keeps Def. 6, as any UAV.
* ``needs_spare`` (an option, off by default): a relay plan is a hand-over (Fig. 1b), and a
  hand-over needs a UAV to spare. With as many targets as UAVs or more (M >= N) none is spare,
  so no UAV gets a plan and every UAV keeps Def. 6 on its own region. Not in the paper; on
  held-out maps with M >= N relay planning cost the strategy more than it gave
  (docs/results-families.md, "The paper's parts, ablated, held out").

Pure numpy, no state: the policies call :func:`plan_relay` every decision step with the current
predictions, so a plan is re-made as the target moves.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.predict.spread import edge_probability

FloatArray = NDArray[np.float64]
#: p(t) from (r, gap, σ), elementwise with broadcasting (planner/predict/spread.py).
CoverProbability = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]

#: How far ahead the plans look (s), the spacing of the time grid and of the meeting times.
DEFAULT_HORIZON_S = 120.0
DEFAULT_STEP_S = 1.0
DEFAULT_MEETING_STEP_S = 4.0
#: The discount time T_w of w(t) = exp(-t / T_w).
DEFAULT_DISCOUNT_S = 90.0
#: The ``fixed`` error model σ(t) = σ₀ + σ̇ t (m, m/s).
DEFAULT_ERROR_M = 5.0
DEFAULT_ERROR_GROWTH_MPS = 0.3
#: A plan that adds less expected covered time than this (discounted s) is no plan.
DEFAULT_MIN_GAIN_S = 0.5


@dataclass(frozen=True)
class RelayPlan:
    """UAV i's plan: the target index j (-1: no plan adds value), the meeting time t_m (s), the
    meeting point P_j(t_m), the arrival time τ (s), the direction flown after arrival, and the
    expected discounted covered time the plan adds to the team (s)."""

    target: int
    meeting_time_s: float
    meeting_point_m: FloatArray
    arrival_s: float
    along: FloatArray
    gain_s: float


def predicted_positions(
    points_m: FloatArray, times_s: FloatArray, horizon_s: float, step_s: float
) -> FloatArray:
    """The predicted target positions on the plan's time grid 0, step, ..., horizon (T, 2):
    linear interpolation of (times, points); beyond the last point the target is held there (a
    prediction clipped at the arena's edge ends where the target must stop or turn)."""
    grid = np.arange(0.0, horizon_s + 1e-9, step_s)
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    ts = np.asarray(times_s, dtype=float).reshape(-1)
    if len(ts) == 1:
        return np.repeat(pts, len(grid), axis=0)
    x = np.interp(grid, ts, pts[:, 0])
    y = np.interp(grid, ts, pts[:, 1])
    return np.stack([x, y], axis=1)


def plan_positions(
    position_m: FloatArray,
    speed_mps: float | FloatArray,
    meeting_m: FloatArray,
    along: FloatArray,
    grid_s: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """UAV positions under plans to meet at each of K points (K, 2) then fly ``along`` (K, 2):
    (K, T, 2) positions on ``grid_s`` (T,), and the arrival times τ (K,).

    Batched over UAVs: ``position_m`` (U, 2), ``speed_mps`` (U,) and ``meeting_m`` (U, K, 2)
    give (U, K, T, 2) and (U, K), element by element the numbers of one UAV at a time."""
    p = np.asarray(position_m, dtype=float)
    speed = np.asarray(speed_mps, dtype=float)[..., None, None]
    to_meet = np.asarray(meeting_m, dtype=float) - p[..., None, :]
    dist = np.linalg.norm(to_meet, axis=-1)
    tau = dist / speed[..., 0]
    direction = np.where(dist[..., None] > 1e-9, to_meet / np.maximum(dist, 1e-9)[..., None], 0.0)
    t = np.asarray(grid_s, dtype=float)
    before = np.minimum(t, tau[..., None])
    after = np.maximum(t - tau[..., None], 0.0)
    fly = speed * before  # (..., K, T): how far toward the meeting point by t
    drift = speed * after  # and along after it
    u = np.asarray(along, dtype=float)
    # x and y each over the whole time grid (an innermost axis of T, not of 2): the same
    # products and sums, in the same order, as p + V·before·direction + V·after·along.
    pos = np.empty(fly.shape + (2,))
    for c in range(2):
        pos[..., c] = (
            p[..., c, None, None] + fly * direction[..., c, None] + drift * u[..., c, None]
        )
    return pos, tau


def plan_relay(
    uav_positions_m: FloatArray,
    uav_speeds_mps: FloatArray,
    sensing_radii_m: FloatArray,
    target_futures_m: list[FloatArray],
    target_directions: list[FloatArray],
    horizon_s: float = DEFAULT_HORIZON_S,
    step_s: float = DEFAULT_STEP_S,
    meeting_step_s: float = DEFAULT_MEETING_STEP_S,
    discount_s: float = DEFAULT_DISCOUNT_S,
    spreads_m: FloatArray | None = None,
    min_gain_s: float = DEFAULT_MIN_GAIN_S,
    cover_probability: CoverProbability = edge_probability,
    keep_held: bool = False,
    needs_spare: bool = False,
) -> list[RelayPlan]:
    """One plan per UAV (greedy expected cover, see the module docstring).

    ``target_futures_m[j]`` is target j's predicted positions on the grid 0, step, ..., horizon
    (from :func:`predicted_positions`), ``target_directions[j]`` its unit direction of travel,
    ``spreads_m[j]`` its prediction error σ_j(t) on that grid ((M, T); (M, N, T) for a σ of
    each UAV's own, as :func:`~planner.predict.spread.closed_loop_spread_m` gives; (T,) for
    every target alike; None: no error, a plan covers t exactly when within r).
    ``cover_probability(r, gap, σ)`` is p(t): Φ((r - gap) / σ) unless told otherwise.
    UAVs whose best plan adds less than ``min_gain_s`` get ``target = -1`` (no plan: the policy
    keeps Def. 6). ``keep_held``: a UAV that alone has a target within r now (of P_j(0)) plans
    only for the targets it alone holds (:func:`sole_holders`). ``needs_spare``: no plan at
    all when the targets are as many as the UAVs or more.
    """
    pos = np.asarray(uav_positions_m, dtype=float).reshape(-1, 2)
    n, m = len(pos), len(target_futures_m)
    grid = np.arange(0.0, horizon_s + 1e-9, step_s)
    weight = np.exp(-grid / discount_s) * step_s
    meet_idx = np.unique(
        np.round(np.arange(0.0, horizon_s + 1e-9, meeting_step_s) / step_s).astype(int)
    )
    meet_idx = meet_idx[meet_idx < len(grid)]
    k = len(meet_idx)
    plans = [RelayPlan(-1, 0.0, pos[i].copy(), 0.0, np.zeros(2), 0.0) for i in range(n)]
    if m == 0 or n == 0 or (needs_spare and m >= n):
        return plans
    spread = np.zeros(len(grid)) if spreads_m is None else np.asarray(spreads_m, dtype=float)
    if spread.ndim < 3:  # one σ_j(t) for every UAV
        spread = np.broadcast_to(spread, (m, len(grid)))[:, None, :]
    sigma = np.broadcast_to(spread, (m, n, len(grid)))
    # cover[i, j, o, t]: the probability that plan o of UAV i for target j covers target j at
    # grid time t. Options: o < k meet at grid index meet_idx[o]; o = k: fly along it now.
    cover = np.zeros((n, m, k + 1, len(grid)))
    speeds = np.asarray(uav_speeds_mps, dtype=float).reshape(n)
    radii = np.asarray(sensing_radii_m, dtype=float).reshape(n)
    meetings = np.zeros((n, m, k + 1, 2))
    arrivals = np.zeros((n, m, k + 1))
    gap_now = np.zeros((n, m))  # each UAV's distance to each target's P_j(0)
    for j, (future, along) in enumerate(zip(target_futures_m, target_directions, strict=True)):
        fut = np.asarray(future, dtype=float)
        u = np.asarray(along, dtype=float)
        alongs = np.repeat(u[None, :], k + 1, axis=0)
        # Every UAV at once: the same meeting points but the last, its own position.
        meetings[:, j, :k] = fut[meet_idx]
        meetings[:, j, k] = pos
        plan_pos, arrivals[:, j] = plan_positions(pos, speeds, meetings[:, j], alongs, grid)
        dx, dy = plan_pos[..., 0] - fut[:, 0], plan_pos[..., 1] - fut[:, 1]
        gap = np.sqrt(dx * dx + dy * dy)  # (N, K + 1, T): the norm, without a reduce
        cover[:, j] = cover_probability(radii[:, None, None], gap, sigma[j][:, None, :])
        if keep_held:
            gap_now[:, j] = gap[:, k, 0]  # "fly along now" at t = 0: the UAV where it is
    miss = np.ones((m, len(grid)))  # Π_i (1 - p_ij(t)) over the plans chosen so far
    # gains[i, j, o]: what plan o of UAV i for target j adds now. A choice changes target j's
    # miss only, so only that target's gains are computed again.
    gains = np.einsum("ijot,jt->ijo", cover, miss * weight[None, :])  # (N, M, O)
    free = np.ones(n, dtype=bool)
    # allowed[i, j]: UAV i may plan for target j (not if it alone holds another one).
    allowed = np.ones((n, m, 1), dtype=bool)
    if keep_held:
        held = sole_holders(gap_now, radii)
        allowed[..., 0] = ~held.any(axis=1)[:, None] | held
    for _ in range(n):
        open_gains = np.where(free[:, None, None] & allowed, gains, -np.inf)
        i, j, o = (int(x) for x in np.unravel_index(int(np.argmax(open_gains)), gains.shape))
        best = float(gains[i, j, o])
        if best < min_gain_s:
            break
        plans[i] = RelayPlan(
            j,
            float(grid[meet_idx[o]]) if o < k else 0.0,
            meetings[i, j, o].copy(),
            float(arrivals[i, j, o]),
            np.asarray(target_directions[j], dtype=float).copy(),
            best,
        )
        miss[j] *= 1.0 - cover[i, j, o]
        free[i] = False
        gains[:, j] = np.einsum("iot,t->io", cover[:, j], miss[j] * weight)
    return plans


def sole_holders(gap_m: FloatArray, radii_m: FloatArray) -> NDArray[np.bool_]:
    """(N, M): UAV i alone has target j within its sensing radius (``gap_m`` (N, M) each UAV's
    distance to each target, ``radii_m`` (N,)); a target two UAVs have, or none, has no
    holder."""
    inside = np.asarray(gap_m, dtype=float) <= np.asarray(radii_m, dtype=float)[:, None]
    return inside & (inside.sum(axis=0, keepdims=True) == 1)


def plan_aim_m(plan: RelayPlan, position_m: FloatArray, lead_m: float) -> FloatArray:
    """Where the UAV steers now under its plan: the meeting point until it is there, then
    ``lead_m`` ahead along the target's direction."""
    if float(np.linalg.norm(plan.meeting_point_m - position_m)) > lead_m:
        return np.asarray(plan.meeting_point_m, dtype=float)
    along = plan.along
    if float(np.linalg.norm(along)) < 1e-9:
        return np.asarray(plan.meeting_point_m, dtype=float)
    return np.asarray(position_m, dtype=float) + lead_m * along


__all__ = [
    "RelayPlan",
    "plan_aim_m",
    "plan_positions",
    "plan_relay",
    "predicted_positions",
    "sole_holders",
]
