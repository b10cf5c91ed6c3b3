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
from planner.world.geometry import WorldMap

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
    #: Heading rate limit inside a step (inf: the turn is taken at once, eq. 1).
    turn_rate_rad_s: float = float("inf")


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

    def uav_ids(self) -> tuple[int, ...]:
        """The team in the order this snapshot lists it (a companion's: the order it heard it)."""
        return tuple(u.uav_id for u in self.uavs)

    def track_positions_m(self) -> FloatArray:
        return np.array([t.position_m for t in self.tracks], dtype=float).reshape(-1, 2)


#: Seconds of fused track history carried in each snapshot beyond two observation windows of the
#: largest size the intent estimator can ask for (h̄ samples at η = 1 over Δt_o).
HISTORY_MARGIN_S = 1.0
#: Seconds of history the long-horizon trend (the relay planner's extended trunk line) is fitted
#: over; the history carries at least this much.
TREND_WINDOW_S = 20.0


class TrackHistory:
    """The recent fused states of every target, at the filter rate, for building snapshots.

    The in-process simulator appends what its fusion centre produces; the companion appends the
    tracks it hears from the ground station. Both then build identical :class:`TrackView` s.
    """

    def __init__(self, target_ids: tuple[str, ...], dt_o_s: float, sample_dt_s: float) -> None:
        history_s = max(2.0 * dt_o_s, TREND_WINDOW_S) + HISTORY_MARGIN_S
        self.length = max(2, int(np.ceil(history_s / sample_dt_s)) + 1)
        self.target_ids = tuple(target_ids)
        self._samples: dict[str, list[tuple[float, ...]]] = {t: [] for t in self.target_ids}
        self._covariance: dict[str, FloatArray] = {}  # the newest sample's; set by append

    def append(
        self, target_id: str, time_s: float, state: FloatArray, covariance: FloatArray
    ) -> None:
        """Add one fused sample [x, y, vx, vy]; a sample not newer than the last is ignored.
        The covariance is copied: the caller may go on updating its own array in place."""
        samples = self._samples[target_id]
        if samples and time_s <= samples[-1][0]:
            return
        samples.append((float(time_s), *(float(x) for x in state)))
        if len(samples) > self.length:
            del samples[0]
        self._covariance[target_id] = np.array(covariance, dtype=float)

    def latest_time_s(self, target_id: str) -> float | None:
        samples = self._samples[target_id]
        return samples[-1][0] if samples else None

    def views(self) -> tuple[TrackView, ...]:
        """One view per target that has at least one sample, in target order."""
        out = []
        for tid in self.target_ids:
            if not self._samples[tid]:
                continue
            hist = np.array(self._samples[tid], dtype=float).reshape(-1, 5)
            out.append(
                TrackView.from_history(
                    tid, hist[:, 0], hist[:, 1:3], hist[:, 3:5], self._covariance[tid]
                )
            )
        return tuple(out)
