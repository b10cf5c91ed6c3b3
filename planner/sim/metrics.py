"""Tracking metrics of Sect. 5 and Def. 5, computed from a run's arrays.

- tracking loss (Sect. 5.1): the number of decision steps at whose end no UAV senses the target
  (outside every sensing disc, or line of sight blocked: docs/paper-notes.md, "tracking loss");
- escape probability (Def. 5): the length of the target's true trajectory outside every UAV's
  sensing range over its total length, from the physics-rate samples;
- sensing performance D_it per UAV and step (eq. 2), flight distance per UAV (eq. 30's dis_i),
  minimum UAV-UAV separation and UAV-obstacle clearance (Sect. 2.4), fused-track position RMSE;
- unreachable steps (beyond the paper): the decision steps at whose end no UAV could have been
  within its sensing radius of the target with line of sight to it, flying from its start at
  its full speed V of eq. (1) by any path. No policy could have sensed the target there, so
  for the path the target took in this run they bound its tracking loss from below
  (docs/paper-notes.md, "The reach bound").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from planner.sim.simulator import RunRecord
from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]


def lost_steps(sensing: FloatArray) -> NDArray[np.bool_]:
    """(S, M): True where no UAV senses target j at the end of step k. ``sensing`` is (S, N, M)."""
    return ~(np.asarray(sensing) > 0).any(axis=1)


def tracking_loss(sensing: FloatArray) -> NDArray[np.int64]:
    """(M,) tracking loss per target: the count of lost steps.

    >>> import numpy as np
    >>> tracking_loss(np.array([[[0.5]], [[0.0]], [[0.0]]])).tolist()
    [2]
    """
    return lost_steps(sensing).sum(axis=0).astype(np.int64)


def unreachable_steps(
    uav_start_m: FloatArray,
    speed_mps: FloatArray,
    sensing_radius_m: FloatArray,
    elapsed_s: FloatArray,
    target_position_m: FloatArray,
    world: WorldMap | None = None,
) -> NDArray[np.int64]:
    """(M,) per target, the steps k at whose end no UAV could be where it senses the target.

    ``uav_start_m`` (N, 2), ``speed_mps`` and ``sensing_radius_m`` (N,); ``elapsed_s`` (S,) the
    time from the start to the end of step k; ``target_position_m`` (S, M, 2) the true target
    there. In time t a UAV of eq. (1) gets at most V·t from its start by any path (turn limits,
    obstacles and the safety layer only make it less). Eq. (2) senses only within r and, with a
    ``world``, with line of sight: from :meth:`WorldMap.visible_region`. So step k is lost
    whatever the team does where, for every UAV i, the distance from x_i(0) to the part of the
    disc of radius r_i round p_j that sees p_j is more than V_i·t_k. Without a world (or
    obstacles) that part is the whole disc: |p_j − x_i(0)| − r_i > V_i·t_k.

    >>> import numpy as np
    >>> p = np.array([[[30.0, 0]], [[30.0, 0]], [[30.0, 0]]])   # a target standing 30 m away
    >>> unreachable_steps(np.zeros((1, 2)), np.array([10.0]), np.array([5.0]),
    ...                   np.array([1.0, 2.0, 3.0]), p).tolist()   # 25 > 10, 25 > 20, 25 <= 30
    [2]
    """
    start = np.asarray(uav_start_m, dtype=float).reshape(-1, 2)
    position = np.asarray(target_position_m, dtype=float)
    radius = np.asarray(sensing_radius_m, dtype=float).reshape(-1)
    travel = np.outer(np.asarray(elapsed_s, dtype=float), np.asarray(speed_mps, dtype=float))
    gap = np.linalg.norm(position[:, :, None, :] - start, axis=3)  # S, M, N
    beyond_disc = gap > radius[None, None, :] + travel[:, None, :]
    lost = beyond_disc.all(axis=2)
    if world is None or not world.polygons:
        return lost.sum(axis=0).astype(np.int64)
    # A UAV that can reach the target's own place senses it there (the place sees itself; on
    # an obstacle the visible part is the whole disc). Only the steps where every UAV's reach
    # ends short of the target, but some UAV's inside the disc, need the visible part.
    on_target = (travel[:, None, :] >= gap).any(axis=2)
    for k, j in zip(*np.nonzero(~lost & ~on_target), strict=True):
        lost[k, j] = not _sees_in_time(
            world, position[k, j], start, radius, travel[k], ~beyond_disc[k, j]
        )
    return lost.sum(axis=0).astype(np.int64)


def _sees_in_time(
    world: WorldMap,
    target_m: FloatArray,
    start_m: FloatArray,
    radius_m: FloatArray,
    travel_m: FloatArray,
    candidate: NDArray[np.bool_],
) -> bool:
    """True when some candidate UAV can get within ``travel_m`` of the target's visible region."""
    for r in np.unique(radius_m[candidate]):
        group = np.nonzero(candidate & (radius_m == r))[0]
        region = world.visible_region(target_m, float(r))
        to_region_m = shapely.distance(shapely.points(start_m[group]), region)
        if (np.asarray(to_region_m, dtype=float) <= travel_m[group]).any():
            return True
    return False


def escape_probability(target_position_m: FloatArray, sensed: NDArray[np.bool_]) -> FloatArray:
    """(M,) Def. 5: unsensed trajectory length / total trajectory length.

    ``target_position_m`` (T, M, 2); ``sensed`` (T, N, M). A segment between samples t-1 and t
    counts as escaped when the target is sensed by no UAV at t. A target that never moves has
    escape probability 0 if sensed at the end, else 1.

    >>> import numpy as np
    >>> p = np.array([[[0.0, 0]], [[1.0, 0]], [[3.0, 0]]])
    >>> s = np.array([[[True]], [[True]], [[False]]])
    >>> escape_probability(p, s).round(6).tolist()
    [0.666667]
    """
    pos = np.asarray(target_position_m, dtype=float)
    seen = np.asarray(sensed).any(axis=1)  # (T, M)
    seg = np.linalg.norm(np.diff(pos, axis=0), axis=2)  # (T-1, M)
    total = seg.sum(axis=0)
    escaped = (seg * ~seen[1:]).sum(axis=0)
    still = total <= 1e-12
    out = np.where(still, 0.0, escaped / np.where(still, 1.0, total))
    return np.where(still & ~seen[-1], 1.0, out)


def flight_distance_m(uav_position_m: FloatArray) -> FloatArray:
    """(N,) path length flown by each UAV; ``uav_position_m`` is (T, N, 2)."""
    return np.linalg.norm(np.diff(np.asarray(uav_position_m), axis=0), axis=2).sum(axis=0)


def track_rmse_m(fused_state: FloatArray, target_position_m: FloatArray) -> float:
    """Root-mean-square fused position error over all samples and targets."""
    err = np.asarray(fused_state)[..., :2] - np.asarray(target_position_m)
    return float(np.sqrt(np.mean(np.sum(err**2, axis=-1))))


@dataclass(frozen=True)
class RunMetrics:
    """The per-run numbers ``uavtrack evaluate`` reports."""

    seed: int
    steps: int
    tracking_loss: dict[str, int]
    escape_probability: dict[str, float]
    min_uav_separation_m: float
    min_obstacle_clearance_m: float
    track_rmse_m: float
    flight_distance_m: dict[str, float]
    mean_sensing: dict[str, float]
    #: Decisions (UAV x step) whose action the safety layer replaced.
    safety_replacements: int = 0
    #: Per target, the steps no UAV could have reached in time (:func:`unreachable_steps`); empty
    #: where the record carries no scenario (or the sweep record predates the field).
    unreachable_steps: dict[str, int] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return None if not np.isfinite(x) else round(float(x), 6)

        return {
            "seed": self.seed,
            "steps": self.steps,
            "tracking_loss": dict(self.tracking_loss),
            "escape_probability": {k: num(v) for k, v in self.escape_probability.items()},
            "min_uav_separation_m": num(self.min_uav_separation_m),
            "min_obstacle_clearance_m": num(self.min_obstacle_clearance_m),
            "track_rmse_m": num(self.track_rmse_m),
            "flight_distance_m": {k: num(v) for k, v in self.flight_distance_m.items()},
            "mean_sensing": {k: num(v) for k, v in self.mean_sensing.items()},
            "safety_replacements": self.safety_replacements,
            "unreachable_steps": dict(self.unreachable_steps),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunMetrics:
        """The inverse of :meth:`to_json` (a sweep record holds these fields): a smallest
        distance written as null was over nothing (inf), any other null was not a number."""

        def num(x: Any, missing: float = math.nan) -> float:
            return missing if x is None else float(x)

        return cls(
            seed=int(data["seed"]),
            steps=int(data["steps"]),
            tracking_loss={str(k): int(v) for k, v in data["tracking_loss"].items()},
            escape_probability={str(k): num(v) for k, v in data["escape_probability"].items()},
            min_uav_separation_m=num(data["min_uav_separation_m"], math.inf),
            min_obstacle_clearance_m=num(data["min_obstacle_clearance_m"], math.inf),
            track_rmse_m=num(data["track_rmse_m"]),
            flight_distance_m={str(k): num(v) for k, v in data["flight_distance_m"].items()},
            mean_sensing={str(k): num(v) for k, v in data["mean_sensing"].items()},
            safety_replacements=int(data.get("safety_replacements", 0)),
            unreachable_steps={
                str(k): int(v) for k, v in data.get("unreachable_steps", {}).items()
            },
        )


def run_metrics(record: RunRecord) -> RunMetrics:
    loss = tracking_loss(record.sensing)
    escape = escape_probability(record.target_position_m, record.physics_sensed)
    dist = flight_distance_m(record.uav_position_m)
    per_uav_sensing = record.sensing.sum(axis=2).mean(axis=0)  # mean over steps of Σ_targets D
    return RunMetrics(
        seed=record.seed,
        steps=int(record.sensing.shape[0]),
        tracking_loss={t: int(v) for t, v in zip(record.target_ids, loss, strict=True)},
        escape_probability={t: float(v) for t, v in zip(record.target_ids, escape, strict=True)},
        min_uav_separation_m=record.min_uav_separation_m,
        min_obstacle_clearance_m=record.min_obstacle_clearance_m,
        track_rmse_m=track_rmse_m(record.fused_state, record.target_position_m),
        flight_distance_m={str(u): float(d) for u, d in zip(record.uav_ids, dist, strict=True)},
        mean_sensing={
            str(u): float(s) for u, s in zip(record.uav_ids, per_uav_sensing, strict=True)
        },
        safety_replacements=(
            0 if record.safety_replaced is None else int(record.safety_replaced.sum())
        ),
        unreachable_steps=_unreachable(record),
    )


def _unreachable(record: RunRecord) -> dict[str, int]:
    """:func:`unreachable_steps` of a simulator's record (physics sample (k + 1)·substeps is the
    end of step k); empty without the scenario, which holds the speeds and radii."""
    sc = record.scenario
    if sc is None:
        return {}
    steps = int(record.sensing.shape[0])
    ends = sc.time.substeps * np.arange(1, steps + 1)
    counts = unreachable_steps(
        record.uav_position_m[0],
        np.array([u.speed_mps for u in sc.uavs]),
        np.array([u.sensing_radius_m for u in sc.uavs]),
        record.physics_time_s[ends] - record.physics_time_s[0],
        record.target_position_m[ends],
        WorldMap.from_scenario(sc),
    )
    return {t: int(v) for t, v in zip(record.target_ids, counts, strict=True)}
