"""Tracking strategies, Sect. 3.4, Def. 6 and Fig. 6 (a)-(e).

For UAV i with MDA-Voronoi region Π_i (eq. 16) and maximum reachable region S̃_i (eq. 18), a
predicted trajectory Ω_j takes part when Ω_j ∩ Π_i ∩ S̃_i ≠ ∅. The part of Ω_j inside is a
*curve*, from its entry point to its exit point. The TSIP is the first point of the curve where
the UAV can cover the target in time (it can get within r of the target's predicted position by
the target's arrival there: ||P_i - x(t)|| - r <= V t); the MTSIC runs from the TSIP to the exit.

- (a) no curve: the UAV is not involved ("yellow"); it patrols toward the nearest target.
- one curve: track its MTSIC.
- several curves whose pairwise *maximum* distance (the largest distance from a point of one to
  the other, within S̃_i) is within 2r: (c) follow the middle curve of the two farthest apart.
- several curves with some maximum distance above 2r: (b) the longest MTSIC; when even the
  *minimum* distance between every pair exceeds 2r, the case is (d), also the longest MTSIC.
- (e) several UAVs choosing the same target's trajectory is allowed; the policy reports it.

The virtual tracking point P̃_i moves at the UAV's speed V along the chosen curve, from the TSIP
toward the exit (:func:`advance_along`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

NOT_INVOLVED, SINGLE, LONGEST, MIDDLE, FAR_APART = "a", "single", "b", "c", "d"


@dataclass(frozen=True)
class Curve:
    """The part of one predicted path inside Π_i ∩ S̃_i: points (P, 2) and times (P,)."""

    target_id: str
    branch: str
    points_m: FloatArray
    times_s: FloatArray
    probability: float

    @property
    def entry_m(self) -> FloatArray:
        return self.points_m[0]

    @property
    def exit_m(self) -> FloatArray:
        return self.points_m[-1]


def polyline_length_m(points_m: FloatArray) -> float:
    return float(np.linalg.norm(np.diff(np.asarray(points_m), axis=0), axis=1).sum())


def curves_in_reach(
    target_id: str,
    branch: str,
    points_m: FloatArray,
    times_s: FloatArray,
    probability: float,
    owner: IntArray,
    uav_index: int,
    position_m: FloatArray,
    reach_radius_m: float,
) -> list[Curve]:
    """The maximal runs of consecutive path points owned by the UAV and inside its S̃ disc."""
    inside = (owner == uav_index) & (
        np.linalg.norm(np.asarray(points_m) - position_m, axis=1) <= reach_radius_m
    )
    curves: list[Curve] = []
    k = 0
    n = len(inside)
    while k < n:
        if not inside[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and inside[j + 1]:
            j += 1
        curves.append(
            Curve(target_id, branch, points_m[k : j + 1], times_s[k : j + 1], probability)
        )
        k = j + 1
    return curves


def tsip_index(
    curve: Curve, position_m: FloatArray, sensing_radius_m: float, speed_mps: float
) -> int:
    """Def. 6: index of the first point the UAV can cover in time; if none, the point where it
    comes closest to doing so."""
    gap = np.linalg.norm(curve.points_m - position_m, axis=1) - sensing_radius_m
    slack = gap - speed_mps * curve.times_s
    ok = np.nonzero(slack <= 0)[0]
    return int(ok[0]) if len(ok) else int(np.argmin(slack))


def mtsic(
    curve: Curve, position_m: FloatArray, sensing_radius_m: float, speed_mps: float
) -> FloatArray:
    """Def. 6: the curve from the TSIP to the exit point."""
    return curve.points_m[tsip_index(curve, position_m, sensing_radius_m, speed_mps) :]


def curve_distances_m(a_m: FloatArray, b_m: FloatArray) -> tuple[float, float]:
    """(minimum, maximum) distance between two curves: the closest pair of points, and the
    largest distance from a point of either curve to the other curve."""
    d = np.linalg.norm(np.asarray(a_m)[:, None, :] - np.asarray(b_m)[None, :, :], axis=2)
    return float(d.min()), float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def resample_by_length(points_m: FloatArray, count: int) -> FloatArray:
    """``count`` points at equal arc length along a polyline."""
    pts = np.asarray(points_m, dtype=float)
    if len(pts) == 1:
        return np.repeat(pts, count, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    s = np.linspace(0.0, cum[-1], count)
    return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)


def middle_curve(a_m: FloatArray, b_m: FloatArray, count: int = 20) -> FloatArray:
    """Fig. 6c: the curve midway between two curves (matched by relative arc length)."""
    return 0.5 * (resample_by_length(a_m, count) + resample_by_length(b_m, count))


@dataclass(frozen=True)
class Choice:
    """What one UAV will track: the Fig. 6 case, the target, and the curve P̃ moves along."""

    case: str
    target_id: str | None
    branch: str
    path_m: FloatArray  # the MTSIC (or middle curve) from its TSIP toward the exit


def choose_curve(
    curves: list[Curve], position_m: FloatArray, sensing_radius_m: float, speed_mps: float
) -> Choice | None:
    """Def. 6 / Fig. 6 (b)-(d) among the curves in reach; None when there is none (case a)."""
    if not curves:
        return None
    tails = [mtsic(c, position_m, sensing_radius_m, speed_mps) for c in curves]
    lengths = [polyline_length_m(t) for t in tails]
    longest = int(np.argmax(lengths))
    if len(curves) == 1:
        return Choice(SINGLE, curves[0].target_id, curves[0].branch, tails[0])
    two_r = 2.0 * sensing_radius_m
    pairs = []
    for a in range(len(curves)):
        for b in range(a + 1, len(curves)):
            dmin, dmax = curve_distances_m(curves[a].points_m, curves[b].points_m)
            pairs.append((dmax, dmin, a, b))
    if all(dmax <= two_r for dmax, _, _, _ in pairs):
        _, _, a, b = max(pairs)
        mid = middle_curve(tails[a], tails[b])
        first = curves[a] if lengths[a] >= lengths[b] else curves[b]
        return Choice(MIDDLE, first.target_id, first.branch, mid)
    case = FAR_APART if all(dmin > two_r for _, dmin, _, _ in pairs) else LONGEST
    c = curves[longest]
    return Choice(case, c.target_id, c.branch, tails[longest])


def advance_along(
    path_m: FloatArray, start_m: FloatArray, distance_m: float | FloatArray
) -> FloatArray:
    """The point ``distance_m`` further along a polyline from the projection of ``start_m`` onto
    it (clamped at the polyline's end): how the virtual tracking point P̃ moves at V. Several
    distances (K,) give the K points (K, 2), each the one that distance alone gives."""
    pts = np.asarray(path_m, dtype=float)
    dist = np.asarray(distance_m, dtype=float)
    if len(pts) == 1:
        return np.broadcast_to(pts[0], dist.shape + (2,)).copy()
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    rel = np.asarray(start_m) - pts[:-1]
    t = np.clip(np.einsum("ij,ij->i", rel, seg) / np.maximum(seg_len**2, 1e-12), 0.0, 1.0)
    proj = pts[:-1] + seg * t[:, None]
    k = int(np.argmin(np.linalg.norm(proj - start_m, axis=1)))
    s = np.minimum(cum[k] + t[k] * seg_len[k] + dist, cum[-1])
    return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=-1)
