"""Trunk trajectory, Sect. 3.1, eq. (6)-(7): the LCE line of a window, and its prediction.

Eq. (7): T = L_o ∪ L_p. L_o is the line through the window's h samples that maximises the
variance of their projections (the first principal axis) — among candidate lines (the principal
axis, the same axis turned by ±5°, ±10°, ±20°, and the first-to-last chord) the one with the best
score Var(P_L)/Var_max · ℧(L)/h · exp(-mean_i d_i / r), where ℧(L) counts the samples within the
sensing radius r of the line (the samples "covered by the drone when it moves along L_o") and
d_i is sample i's distance to the line (the paper's exp(-Σ||·||) in metres, normalised by r;
docs/paper-notes.md, eq. 7). L_o runs from the first sample's projection to the last one's, in
the direction of motion.

L_p extends L_o from the last projection at the target's speed over the prediction horizon.
Where it meets an obstacle (grown by a small clearance), it branches round the obstacle's two
sides (Sect. 3.1): each branch goes to a tangent vertex as seen from the branching origin, then
on in the original direction. The branch probabilities start from the angles θ_i between each
branch and the line (smaller angle, larger probability: p_i ∝ 1/θ_i), and then follow eq. (6),
ρ_i = |θ_i| / ℭ, the share of the times the target was seen to pass that obstacle on side i —
with the angle prior counted as one pseudo-observation (:class:`BranchMemory`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray

from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]

#: Clearance of the predicted path from obstacle surfaces (targets hug obstacles).
PREDICTION_CLEARANCE_M = 2.0
#: Spacing of the predicted trajectory's points, in seconds of target motion.
PREDICTION_STEP_S = 0.5
_CANDIDATE_TURNS_RAD = np.radians([0.0, 5.0, -5.0, 10.0, -10.0, 20.0, -20.0])


def resample_window(
    times_s: FloatArray, positions_m: FloatArray, end_s: float, length_s: float, count: int
) -> FloatArray:
    """``count`` samples at equal intervals over (end - length, end] by linear interpolation:
    the discretised window S = [s_1, ..., s_h] of Sect. 3.1. Returns (h, 2)."""
    t = np.asarray(times_s, dtype=float)
    p = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    start = max(float(t[0]), end_s - length_s)
    at = np.linspace(start, end_s, count)
    return np.stack([np.interp(at, t, p[:, 0]), np.interp(at, t, p[:, 1])], axis=1)


@dataclass(frozen=True)
class LceLine:
    """L_o: a point on the line, its unit direction (of motion), and the segment it spans."""

    centre_m: FloatArray
    direction: FloatArray
    start_m: FloatArray
    end_m: FloatArray
    variance_m2: float
    covered: int
    score: float


def lce_line(samples_m: FloatArray, sensing_radius_m: float) -> LceLine:
    """Eq. (7): the LCE line of a window's samples (h, 2)."""
    s = np.asarray(samples_m, dtype=float).reshape(-1, 2)
    centre = s.mean(axis=0)
    d = s - centre
    motion = s[-1] - s[0]
    if len(s) >= 2 and float(np.abs(d).max()) > 1e-9:
        _, _, vt = np.linalg.svd(d, full_matrices=False)
        axis = vt[0]
    else:
        axis = np.array([1.0, 0.0])
    if float(axis @ motion) < 0:
        axis = -axis
    candidates = [
        np.array(
            [
                math.cos(a) * axis[0] - math.sin(a) * axis[1],
                math.sin(a) * axis[0] + math.cos(a) * axis[1],
            ]
        )
        for a in _CANDIDATE_TURNS_RAD
    ]
    norm = float(np.linalg.norm(motion))
    if norm > 1e-9:
        candidates.append(motion / norm)
    var_max = float(np.var(d @ axis)) or 1.0
    best: LceLine | None = None
    for u in candidates:
        proj = d @ u
        perp = np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])
        covered = int((perp <= sensing_radius_m).sum())
        variance = float(np.var(proj))
        score = (
            variance / var_max * covered / len(s) * math.exp(-float(perp.mean()) / sensing_radius_m)
        )
        if best is None or score > best.score + 1e-12:
            best = LceLine(
                centre,
                u,
                centre + u * float(proj[0]),
                centre + u * float(proj[-1]),
                variance,
                covered,
                score,
            )
    assert best is not None
    return best


@dataclass(frozen=True)
class PredictedPath:
    """One possible future path of a target: points (P, 2) at times from now (P,), with a
    probability; ``branch`` names the obstacle side ("", or "<obstacle>:left/right")."""

    points_m: FloatArray
    times_s: FloatArray
    probability: float
    branch: str = ""

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points_m, axis=0), axis=1).sum())


@dataclass
class BranchMemory:
    """Eq. (6) counts: per (target, obstacle), how often the target passed on each side."""

    counts: dict[tuple[str, int], list[int]] = field(default_factory=dict)

    def probabilities(self, key: tuple[str, int], prior: FloatArray) -> FloatArray:
        n = np.asarray(self.counts.get(key, [0, 0]), dtype=float)
        return (n + prior) / (n.sum() + 1.0)

    def record(self, key: tuple[str, int], side: int) -> None:
        self.counts.setdefault(key, [0, 0])[side] += 1


def _polyline(
    points: list[FloatArray], speed_mps: float, horizon_s: float
) -> tuple[FloatArray, FloatArray]:
    """Sample a polyline from its first point at ``speed`` every PREDICTION_STEP_S up to the
    horizon (or its end)."""
    pts = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    times = np.arange(0.0, horizon_s + 1e-9, PREDICTION_STEP_S)
    if times[-1] < horizon_s - 1e-9:
        times = np.append(times, horizon_s)
    s = np.minimum(times * speed_mps, cum[-1])
    x = np.interp(s, cum, pts[:, 0])
    y = np.interp(s, cum, pts[:, 1])
    return np.stack([x, y], axis=1), times


def predict_paths(
    target_id: str,
    line: LceLine,
    speed_mps: float,
    horizon_s: float,
    world: WorldMap,
    memory: BranchMemory | None = None,
) -> tuple[PredictedPath, ...]:
    """L_p: the straight extension of L_o, or its branches round the first obstacle it meets."""
    origin = line.end_m
    u = line.direction
    reach = max(speed_mps * horizon_s, 1e-6)
    end = origin + u * reach
    if not world.polygons:
        pts, times = _polyline([origin, end], speed_mps, horizon_s)
        return (PredictedPath(pts, times, 1.0),)
    seg = shapely.LineString([origin, end])
    hits = []
    for k, poly in enumerate(world.polygons):
        grown = poly.buffer(PREDICTION_CLEARANCE_M, quad_segs=4)
        if grown.contains(shapely.Point(origin)):
            continue  # already at the obstacle: it does not block the way ahead
        if seg.intersects(grown):
            hit = seg.intersection(grown)
            dist = float(shapely.Point(origin).distance(hit))
            hits.append((dist, k, grown))
    if not hits:
        pts, times = _polyline([origin, end], speed_mps, horizon_s)
        return (PredictedPath(pts, times, 1.0),)
    _, k, grown = min(hits)
    verts = np.asarray(shapely.convex_hull(grown).exterior.coords)[:-1]
    rel = verts - origin
    ang = np.arctan2(rel[:, 1], rel[:, 0]) - math.atan2(u[1], u[0])
    ang = (ang + np.pi) % (2 * np.pi) - np.pi
    sides = [verts[int(np.argmax(ang))], verts[int(np.argmin(ang))]]  # left, right
    thetas = np.array([abs(float(ang.max())), abs(float(ang.min()))])
    prior = 1.0 / np.maximum(thetas, math.radians(1.0))
    prior = prior / prior.sum()
    probs = prior if memory is None else memory.probabilities((target_id, k), prior)
    paths = []
    for side, (tangent, p) in enumerate(zip(sides, probs, strict=True)):
        out = tangent - origin
        out_len = float(np.linalg.norm(out))
        rest = max(reach - out_len, 0.0)
        beyond = tangent + u * rest
        if shapely.LineString([tangent, beyond]).crosses(grown) or shapely.LineString(
            [tangent + u * 1e-3, beyond]
        ).intersects(grown.buffer(-1e-3)):
            beyond = tangent + out / max(out_len, 1e-9) * rest
        pts, times = _polyline([origin, tangent, beyond], speed_mps, horizon_s)
        name = f"{k}:{'left' if side == 0 else 'right'}"
        paths.append(PredictedPath(pts, times, float(p), name))
    return tuple(paths)
