"""A reference, not a controller: the strategy policy told each target's scripted route.

The scenario's evasive targets head for the destinations ``behaviour.points_m`` in turn (their
decoy turns, cover dashes and speed still come as they come). No real tracker knows them. This
policy is the strategy policy (Def. 6 + relay planning) whose relay plans see the rest of that
route, walked from the target's nearest point on it at its current speed, instead of the
extended trunk line. Its tracking loss is what better long-range prediction could buy at most
with these plans: if even it cannot halve passive's loss on a scenario, prediction is not what
limits the scenario (docs/results.md). Only ``uavtrack evaluate`` offers it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.tactics.relay import predicted_positions
from planner.sim.snapshot import TrackView
from planner.tactics.strategy_policy import StrategyPolicy, TargetPrediction

FloatArray = NDArray[np.float64]


def remaining_route_m(route_m: FloatArray, position_m: FloatArray) -> FloatArray:
    """The rest of a polyline route (P, 2) from the point on it nearest ``position_m``: that
    point's projection, then the vertices after it (the position itself first)."""
    route = np.asarray(route_m, dtype=float).reshape(-1, 2)
    p = np.asarray(position_m, dtype=float)
    best_gap, best_seg, best_point = np.inf, 0, route[0]
    for a in range(len(route) - 1):
        start, seg = route[a], route[a + 1] - route[a]
        length2 = float(seg @ seg)
        u = 0.0 if length2 <= 1e-12 else min(max(float((p - start) @ seg) / length2, 0.0), 1.0)
        q = start + u * seg
        gap = float(np.linalg.norm(p - q))
        if gap < best_gap:
            best_gap, best_seg, best_point = gap, a, q
    return np.vstack([p, best_point, route[best_seg + 1 :]])


@dataclass
class RouteOraclePolicy(StrategyPolicy):
    """The strategy policy with each target's scripted route as its long-range prediction."""

    name: str = "route-oracle"

    def long_future(
        self, track: TrackView, prediction: TargetPrediction, horizon_s: float
    ) -> tuple[FloatArray, FloatArray]:
        spec = next(t for t in self._scenario.targets if t.target_id == track.target_id)
        route = np.array([spec.start_m, *spec.behaviour.points_m], dtype=float)
        rest = remaining_route_m(route, track.position_m)
        seg = np.linalg.norm(np.diff(rest, axis=0), axis=1)
        speed = max(float(np.linalg.norm(track.velocity_mps)), 0.1)
        times = np.concatenate([[0.0], np.cumsum(seg)]) / speed
        keep = np.concatenate([[True], seg > 1e-9])
        future = predicted_positions(rest[keep], times[keep], horizon_s, 1.0)
        ahead = future[min(5, len(future) - 1)] - future[0]
        norm = float(np.linalg.norm(ahead))
        return future, (ahead / norm if norm > 1e-9 else prediction.direction)
