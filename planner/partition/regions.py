"""Sensing regions, maximum reachable regions, extreme coverage holes, and Theorem 1's bound.

Def. 2, eq. (17): S_i = Π_i ∩ C(P_i, r).  Def. 3, eq. (18): S̃_i = C(P_i, r + Δt_p V).
Def. 4: the extreme coverage hole ECO_i = Π_i - S̃_i; TECO is their union, with area S̄.
Theorem 1, eq. (19)-(21): for a trajectory Ω_j, N(Ω_j, C) counts the UAV discs it meets, and the
probability that target j is covered lies in [0, Θ_j], with
Θ_j = (1 / L(Ω_j)) Σ_{i : Ω_j ∩ C_i ≠ ∅} min(max(t_c) v_j, L(Ω_j ∩ Π_i)), max(t_c) = 2r / (v_j - V)
(the longest a UAV flying along the target's direction keeps a faster target in its disc).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def reachable_radius_m(sensing_radius_m: float, dt_p_s: float, speed_mps: float) -> float:
    """Eq. (18): r + Δt_p V."""
    return sensing_radius_m + dt_p_s * speed_mps


@dataclass(frozen=True)
class Holes:
    """Per-UAV region, sensing-region and ECO areas (m²) on the planning grid, and the TECO area."""

    region_area_m2: FloatArray
    sensing_area_m2: FloatArray
    eco_area_m2: FloatArray
    teco_area_m2: float
    eco_mask: NDArray[np.bool_]  # (C,) cells in some ECO


def coverage_holes(
    labels: IntArray,
    cell_x: FloatArray,
    cell_y: FloatArray,
    cell_area_m2: float,
    positions_m: FloatArray,
    sensing_radius_m: FloatArray,
    reach_radius_m: FloatArray,
) -> Holes:
    """Def. 2-4 on a labelled grid (labels from eq. 16, -1 for obstacle cells)."""
    n = len(positions_m)
    region = np.zeros(n)
    sensing = np.zeros(n)
    eco = np.zeros(n)
    eco_mask = np.zeros(len(labels), dtype=bool)
    for i in range(n):
        mine = labels == i
        d = np.hypot(cell_x[mine] - positions_m[i, 0], cell_y[mine] - positions_m[i, 1])
        region[i] = mine.sum() * cell_area_m2
        sensing[i] = (d <= sensing_radius_m[i]).sum() * cell_area_m2
        far = d > reach_radius_m[i]
        eco[i] = far.sum() * cell_area_m2
        idx = np.nonzero(mine)[0]
        eco_mask[idx[far]] = True
    return Holes(region, sensing, eco, float(eco.sum()), eco_mask)


def disc_hits(
    points_m: FloatArray, positions_m: FloatArray, sensing_radius_m: FloatArray
) -> IntArray:
    """Eq. (20) per UAV: 1 if the trajectory (P, 2) meets its disc, else 0 (eq. 19 is the sum)."""
    d = np.linalg.norm(points_m[None, :, :] - positions_m[:, None, :], axis=2)
    return (d <= np.asarray(sensing_radius_m)[:, None]).any(axis=1).astype(np.int64)


def coverage_probability_bound(
    points_m: FloatArray,
    owner: IntArray,
    positions_m: FloatArray,
    sensing_radius_m: FloatArray,
    uav_speed_mps: float,
    target_speed_mps: float,
) -> float:
    """Θ_j of eq. (21) for a trajectory sampled at points (P, 2) whose MDA-Voronoi owners are
    ``owner`` (P,). The segment from point k to k+1 is attributed to the owner of point k."""
    pts = np.asarray(points_m, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(seg.sum())
    if total <= 0:
        return 0.0
    hits = disc_hits(pts, positions_m, sensing_radius_m)
    gap = target_speed_mps - uav_speed_mps
    covered = 0.0
    for i in np.nonzero(hits)[0]:
        in_region = float(seg[owner[:-1] == i].sum())
        if gap > 0:
            covered += min(2.0 * float(sensing_radius_m[i]) / gap * target_speed_mps, in_region)
        else:
            covered += in_region
    return min(1.0, covered / total)
