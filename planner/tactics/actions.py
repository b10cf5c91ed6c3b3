"""The action set of eq. (26) and the safe choice among its actions.

A = {0°, ±15°, ±30°, ±45°, ±60°, ±75°, ±90°}: the heading change Δψ applied for one step of
eq. (1). :func:`safe_action_toward` picks, for one UAV, the action whose end point is nearest to an
aim point among those whose straight flight over the step keeps the collision constraint of
Sect. 2.4 (d_min from obstacles and from the other UAVs' positions predicted with Δψ = 0) and
stays inside the arena; if no action is safe, the one with the largest margin.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]

#: Eq. (26), radians, in the paper's order of magnitude: 0, then ±15° steps up to ±90°.
ACTIONS_RAD = np.radians([0.0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])
#: Extra margin kept beyond d_min when checking an action (the physics sub-steps curve a little).
SAFETY_MARGIN_M = 1.0
#: Points checked along each candidate step.
_CHECKS = 5


def action_end_points(
    position_m: FloatArray,
    heading_rad: float,
    speed_mps: float,
    dt_s: float,
    actions_rad: FloatArray = ACTIONS_RAD,
    steps: int = 1,
) -> FloatArray:
    """(A, steps*_CHECKS, 2): points along ``steps`` steps of eq. (1) for each action (the action
    is applied once, then the UAV flies straight)."""
    h = heading_rad + np.asarray(actions_rad)
    frac = np.linspace(1.0 / _CHECKS, float(steps), steps * _CHECKS)
    d = speed_mps * dt_s * frac
    return position_m[None, None, :] + np.stack(
        [np.cos(h)[:, None] * d[None, :], np.sin(h)[:, None] * d[None, :]], axis=2
    )


def action_margins_m(
    position_m: FloatArray,
    heading_rad: float,
    speed_mps: float,
    dt_s: float,
    world: WorldMap,
    others_m: FloatArray,
    others_heading_rad: FloatArray,
    others_speed_mps: FloatArray,
    d_min_m: float,
    steps: int = 2,
) -> FloatArray:
    """(A,) the smallest margin (m) over the next ``steps`` steps to the collision constraint:
    min(obstacle clearance - d_min, separation - d_min, distance inside the arena)."""
    pts = action_end_points(position_m, heading_rad, speed_mps, dt_s, steps=steps)
    a, k, _ = pts.shape
    flat = pts.reshape(-1, 2)
    clearance = world.obstacle_distance_m(flat).reshape(a, k) - d_min_m
    inside = np.minimum.reduce(
        [flat[:, 0], world.width_m - flat[:, 0], flat[:, 1], world.height_m - flat[:, 1]]
    ).reshape(a, k)
    margin = np.minimum(clearance, inside)
    if len(others_m):
        frac = np.linspace(1.0 / _CHECKS, float(steps), steps * _CHECKS)
        oh = np.asarray(others_heading_rad)
        ov = np.asarray(others_speed_mps)[:, None] * dt_s * frac[None, :]
        opos = np.asarray(others_m)[:, None, :] + np.stack(
            [np.cos(oh)[:, None] * ov, np.sin(oh)[:, None] * ov], axis=2
        )  # (O, k, 2)
        sep = np.linalg.norm(pts[:, None, :, :] - opos[None, :, :, :], axis=3).min(axis=1)
        margin = np.minimum(margin, sep - d_min_m)
    return margin.min(axis=1)


def safe_action_toward(
    position_m: FloatArray,
    heading_rad: float,
    speed_mps: float,
    turn_limit_rad: float,
    dt_s: float,
    aim_m: FloatArray,
    world: WorldMap,
    others_m: FloatArray,
    others_heading_rad: FloatArray,
    others_speed_mps: FloatArray,
    d_min_m: float,
) -> tuple[float, bool]:
    """The action of eq. (26) that best closes on ``aim_m`` while keeping d_min (+ margin).

    Returns (Δψ in radians, whether a safe action existed)."""
    margins = action_margins_m(
        position_m,
        heading_rad,
        speed_mps,
        dt_s,
        world,
        others_m,
        others_heading_rad,
        others_speed_mps,
        d_min_m,
    )
    return safe_action_among(
        margins, position_m, heading_rad, speed_mps, turn_limit_rad, dt_s, aim_m
    )


def safe_action_among(
    margins_m: FloatArray,
    position_m: FloatArray,
    heading_rad: float,
    speed_mps: float,
    turn_limit_rad: float,
    dt_s: float,
    aim_m: FloatArray,
) -> tuple[float, bool]:
    """:func:`safe_action_toward` given the actions' margins (A,) of :func:`action_margins_m`."""
    allowed = np.abs(ACTIONS_RAD) <= turn_limit_rad + 1e-9
    actions = ACTIONS_RAD[allowed]
    margins = np.asarray(margins_m, dtype=float)[allowed]
    ends = position_m + speed_mps * dt_s * np.stack(
        [np.cos(heading_rad + actions), np.sin(heading_rad + actions)], axis=1
    )
    gap = np.linalg.norm(ends - np.asarray(aim_m)[None, :], axis=1)
    safe = margins >= SAFETY_MARGIN_M
    if safe.any():
        choice = int(np.argmin(np.where(safe, gap, np.inf)))
        return float(actions[choice]), True
    return float(actions[int(np.argmax(margins))]), False
