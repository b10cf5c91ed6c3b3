"""What a policy sees at a decision step: fused tracks, the team's poses, the map, the time.

Both harnesses build the same snapshot: the in-process simulator from its own state, the companion
from the MAVLink messages it receives (tracks from the ground station, poses from the team).
Arrays in snapshots are made read-only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import AlgorithmParams
from planner.geometry import WorldMap

FloatArray = NDArray[np.float64]


def frozen_array(values: object) -> FloatArray:
    """A read-only float copy of ``values``."""
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class TrackView:
    """A fused track of one target: the latest estimate and its recent history (filter rate).

    ``history_time_s`` (K,), ``history_position_m`` (K, 2) and ``history_velocity_mps`` (K, 2)
    hold the fused states of the last few seconds, oldest first, ending with the latest
    estimate; the trunk trajectory and intent estimation (Sect. 3.1-3.2) sample their
    observation windows from it.
    """

    target_id: str
    time_s: float
    position_m: FloatArray
    velocity_mps: FloatArray
    covariance: FloatArray
    history_time_s: FloatArray
    history_position_m: FloatArray
    history_velocity_mps: FloatArray

    @classmethod
    def from_history(
        cls,
        target_id: str,
        times_s: FloatArray,
        positions_m: FloatArray,
        velocities_mps: FloatArray,
        covariance: FloatArray | None = None,
    ) -> TrackView:
        """A track whose latest estimate is the last sample of its history."""
        t = np.asarray(times_s, dtype=float)
        p = np.asarray(positions_m, dtype=float).reshape(-1, 2)
        v = np.asarray(velocities_mps, dtype=float).reshape(-1, 2)
        cov = np.eye(4) if covariance is None else covariance
        return cls(
            target_id,
            float(t[-1]),
            frozen_array(p[-1]),
            frozen_array(v[-1]),
            frozen_array(cov),
            frozen_array(t),
            frozen_array(p),
            frozen_array(v),
        )


@dataclass(frozen=True)
class UavPose:
    """One UAV as the team knows it."""

    uav_id: int
    position_m: FloatArray
    heading_rad: float
    speed_mps: float
    sensing_radius_m: float
    turn_limit_rad: float


@dataclass(frozen=True)
class Snapshot:
    """Everything a policy may use at one decision step."""

    step: int
    time_s: float
    dt_s: float
    tracks: tuple[TrackView, ...]
    uavs: tuple[UavPose, ...]
    world: WorldMap
    algorithm: AlgorithmParams

    def uav_positions_m(self) -> FloatArray:
        return np.array([u.position_m for u in self.uavs], dtype=float).reshape(-1, 2)

    def uav_headings_rad(self) -> FloatArray:
        return np.array([u.heading_rad for u in self.uavs], dtype=float)

    def track_positions_m(self) -> FloatArray:
        return np.array([t.position_m for t in self.tracks], dtype=float).reshape(-1, 2)
