"""The safety layer: the last check on every heading change, whatever policy chose it.

Both harnesses run it on the policy's joint action before any command goes out (the in-process
simulator in ``Simulator.run``, the companion before its setpoint), so the same snapshot gives
the same flown actions in both. For each UAV, in snapshot order, the next ``LOOKAHEAD_STEPS``
decision steps are simulated at the physics rate exactly as the vehicle flies them (turn toward
the commanded heading at the turn-rate limit, fixed speed; after the first step, straight on),
and the margin is the smallest of

* clearance from every obstacle minus d_min (Sect. 2.4),
* distance from every other UAV minus d_min, time-aligned, each other UAV flying the action
  already settled for it (earlier UAVs) or proposed (later ones) — so two UAVs are never each
  "safe" against the other's old plan,
* distance from stationary bystanders (vehicles heard but not in the plan) minus d_min,
* distance inside the arena (the geofence).

An action whose margin is below ``SAFETY_FILTER_MARGIN_M`` is replaced by the safest of the 13
actions of eq. (26) within the turn limit: first those that keep the static margin (obstacles,
geofence) with it, among them the largest overall margin; if none does, the largest static margin;
ties go to the action nearest the proposal. The margin of 0.25 m is sampling slack, not d_min: an
action with no predicted breach at all (every checked point at least d_min from obstacles, the
geofence and the other UAVs) that comes within the slack of an obstacle ranks above every action
that keeps the slack but is predicted to break d_min to another UAV (and the proposal, if it is
such an action, is kept rather than replaced by one that breaks d_min). Without this a UAV 6 m
from an obstacle in a pack of three turned away from it into its neighbour, though flying on kept
every distance (docs/reliability.md, "A pack beside an obstacle").

When every action that keeps the static margin is predicted to come closer than d_min to another
UAV (a UAV inside a tight pack, its neighbours on every side), the margin over the whole
look-ahead no longer tells them apart usefully: the action with the least-bad margin three steps
ahead may be the one that breaks d_min during the very next step. Among such actions the one
whose first predicted breach comes *latest* wins, then the larger margin: it buys the
neighbours the most steps to move apart, and each of them runs this same rule (time to
violation, as in the collision-avoidance literature, e.g. Fiorini & Shiller 1998).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.tactics.actions import ACTIONS_RAD
from planner.world.geometry import WorldMap
from planner.world.kinematics import clamp_heading_change, wrap_angle_rad
from planner.sim.snapshot import Snapshot

FloatArray = NDArray[np.float64]

#: Sampling slack: at 10 Hz a 1.5 m/s UAV moves 0.15 m between checked points.
SAFETY_FILTER_MARGIN_M = 0.25
LOOKAHEAD_STEPS = 3
#: Sweeps over the team: a UAV settled early is checked again against the later ones' choices.
PASSES = 2


@dataclass(frozen=True)
class SafetyResult:
    proposed_rad: FloatArray  # (N,) the policy's actions, bounded to each turn limit (eq. 1)
    heading_change_rad: FloatArray  # (N,) what is flown
    replaced: NDArray[np.bool_]  # (N,) the policy's action was unsafe and replaced
    margin_m: FloatArray  # (N,) margin of the flown action


def flown_path_m(
    position_m: FloatArray,
    heading_rad: float | FloatArray,
    dpsi_rad: FloatArray,
    speed_mps: float | FloatArray,
    turn_rate_rad_s: float | FloatArray,
    dt_s: float,
    substeps: int,
    steps: int = LOOKAHEAD_STEPS,
) -> FloatArray:
    """(A, steps * substeps, 2): positions after each physics sub-step for each heading change
    in ``dpsi_rad`` (A,), flown as planner.world.kinematics.advance_uavs flies them.

    One UAV's candidates: ``position_m`` (2,) and scalars. Or A UAVs, each with its own action:
    ``position_m`` (A, 2) and ``heading_rad``, ``speed_mps``, ``turn_rate_rad_s`` (A,); every
    path is the same as that UAV's alone, to the last bit (element by element the same
    operations)."""
    dpsi = np.atleast_1d(np.asarray(dpsi_rad, dtype=float))
    a = len(dpsi)
    heading = np.broadcast_to(np.asarray(heading_rad, dtype=float), (a,))
    commanded = wrap_angle_rad(heading + dpsi)
    h = heading.copy()
    p = np.broadcast_to(np.asarray(position_m, dtype=float).reshape(-1, 2), (a, 2)).copy()
    sub_dt = dt_s / substeps
    limit = np.asarray(turn_rate_rad_s, dtype=float) * sub_dt
    step_m = (np.asarray(speed_mps, dtype=float) * sub_dt)[..., None]
    out = np.empty((a, steps * substeps, 2))
    for k in range(steps * substeps):
        error = wrap_angle_rad(commanded - h)
        h = wrap_angle_rad(h + np.clip(error, -limit, limit))
        p = p + step_m * np.stack([np.cos(h), np.sin(h)], axis=1)
        out[:, k] = p
    return out


def _margins(
    paths: FloatArray,
    world: WorldMap,
    d_min_m: float,
    others: list[FloatArray],
    bystanders_m: FloatArray,
) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
    """(static, moving, breach) for the candidate paths (A,): the margins to obstacles and the
    geofence, and to the other UAVs; and the index of the first checked point whose margin
    (either) is below zero, the number of points where there is none."""
    a, k, _ = paths.shape
    flat = paths.reshape(-1, 2)
    static = np.minimum.reduce(
        [flat[:, 0], world.width_m - flat[:, 0], flat[:, 1], world.height_m - flat[:, 1]]
    ).reshape(a, k)
    if world.polygons:
        static = np.minimum(static, world.obstacle_distance_m(flat).reshape(a, k) - d_min_m)
    moving = np.full((a, k), np.inf)
    for other in others:  # (k, 2), time-aligned
        moving = np.minimum(moving, np.linalg.norm(paths - other[None], axis=2) - d_min_m)
    if len(bystanders_m):
        d = np.linalg.norm(flat[:, None, :] - bystanders_m[None, :, :], axis=2).min(axis=1)
        moving = np.minimum(moving, d.reshape(a, k) - d_min_m)
    broken = np.minimum(static, moving) < 0.0
    breach = np.where(broken.any(axis=1), broken.argmax(axis=1), k)
    return static.min(axis=1), moving.min(axis=1), breach


#: Score bands, from the top: keeps the static margin with its slack and has no predicted
#: breach; has no predicted breach but comes within the slack of an obstacle or the geofence;
#: keeps the static margin with its slack, with a breach; the rest, by their static margin.
_STATIC_KEPT, _NO_BREACH, _IN_SLACK = 1e6, 1e4, 5e3


def _score(static: FloatArray, moving: FloatArray, breach: NDArray[np.int64]) -> FloatArray:
    """Obstacles and the geofence first (they are certain and do not move out of the way);
    then the other UAVs (which run this same check after or before this one): the overall
    margin when it is not negative, else the latest first breach, then the margin. An action
    that breaks d_min nowhere is above every one that breaks it somewhere, even when it uses
    the static margin's sampling slack."""
    ok = static >= SAFETY_FILTER_MARGIN_M
    margin = np.minimum(moving, static)
    # The breach's index (an integer) first; the negative margin, mapped into (-1, 0) by
    # m / (1 - m), orders actions whose first breach is at the same point.
    neg = np.minimum(margin, 0.0)
    late = breach + neg / (1.0 - neg)
    among_kept = np.where(margin >= 0.0, _NO_BREACH + margin, late - _NO_BREACH)
    in_slack = np.where(margin >= 0.0, _STATIC_KEPT + _IN_SLACK + margin, static)
    return np.where(ok, _STATIC_KEPT + among_kept, in_slack)


def enforce_safety(
    snapshot: Snapshot,
    dpsi_rad: FloatArray,
    substeps: int,
    bystanders_m: FloatArray | None = None,
) -> SafetyResult:
    """Bound the policy's joint action ``dpsi_rad`` (N,) to each UAV's turn limit (eq. 1),
    then replace every unsafe action (see the module docstring)."""
    uavs = snapshot.uavs
    d_min = snapshot.algorithm.d_min_m
    world = snapshot.world
    dt = snapshot.dt_s
    proposed = clamp_heading_change(
        np.asarray(dpsi_rad, dtype=float).reshape(-1), np.array([u.turn_limit_rad for u in uavs])
    )
    chosen = proposed.copy()
    by = np.zeros((0, 2)) if bystanders_m is None else np.asarray(bystanders_m).reshape(-1, 2)

    def path(j: int, dpsi: FloatArray) -> FloatArray:
        u = uavs[j]
        return flown_path_m(
            u.position_m, u.heading_rad, dpsi, u.speed_mps, u.turn_rate_rad_s, dt, substeps,
            LOOKAHEAD_STEPS,
        )  # fmt: skip

    # Every UAV's proposed action, in one batch (each path the same as on its own).
    planned = list(
        flown_path_m(
            np.array([u.position_m for u in uavs], dtype=float).reshape(-1, 2),
            np.array([u.heading_rad for u in uavs], dtype=float),
            chosen,
            np.array([u.speed_mps for u in uavs], dtype=float),
            np.array([u.turn_rate_rad_s for u in uavs], dtype=float),
            dt,
            substeps,
            LOOKAHEAD_STEPS,
        )
    )
    replaced = np.zeros(len(uavs), dtype=bool)
    margins = np.zeros(len(uavs))
    order = [j for _ in range(PASSES) for j in range(len(uavs))]
    checked_at = np.zeros(len(uavs), dtype=int)  # when each UAV's margin was last measured
    last_change = -1  # when a plan last changed
    for k, j in enumerate(order):
        u = uavs[j]
        others = [planned[i] for i in range(len(uavs)) if i != j]
        st, mv, br = _margins(planned[j][None], world, d_min, others, by)
        m = float(min(st[0], mv[0]))
        if m < SAFETY_FILTER_MARGIN_M:
            allowed = ACTIONS_RAD[np.abs(ACTIONS_RAD) <= u.turn_limit_rad + 1e-9]
            cand = path(j, allowed)
            cst, cmv, cbr = _margins(cand, world, d_min, others, by)
            score = _score(cst, cmv, cbr)
            best = float(score.max())
            # The safest; among (nearly) equally safe ones, the nearest to the proposal.
            near = np.flatnonzero(score >= best - 1e-9)
            pick = int(near[np.argmin(np.abs(allowed[near] - chosen[j]))])
            if score[pick] > _score(st, mv, br)[0]:
                chosen[j] = float(allowed[pick])
                planned[j] = cand[pick]
                replaced[j] = True
                m = float(min(cst[pick], cmv[pick]))
                last_change = k
        margins[j], checked_at[j] = m, k
    # A margin measured before a later UAV changed its plan is measured again against the final
    # plans (in the usual step nothing changed and this costs nothing).
    for j in np.flatnonzero(checked_at < last_change):
        others = [planned[i] for i in range(len(uavs)) if i != j]
        st, mv, _ = _margins(planned[j][None], world, d_min, others, by)
        margins[j] = float(min(st[0], mv[0]))
    return SafetyResult(proposed, chosen, replaced, margins)

