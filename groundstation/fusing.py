"""The stations' observations of each sample, filtered and fused: what the ground-station
service broadcasts as UAVTRACK_TRACK, and what ``uavtrack replay`` rebuilds from a recording.

Observations (UAVTRACK_OBSERVATION) arrive one per station and target per physics sample. Those
of one sample are collected until every station has reported, then each station's Kalman
filter is updated and the estimates fused (planner/world/fusion.py). A sample that never
completes is fused with what came once a later sample of that target arrives; a late or
repeated one, or one with an unknown index or a non-finite value, is refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.config import Scenario
from planner.world.fusion import FusionCenter, fuse

#: One fused sample: (time_usec, target index, state (4,), covariance (4, 4)).
Fused = tuple[int, int, np.ndarray, np.ndarray]


class ObservationFuser:
    def __init__(self, scenario: Scenario) -> None:
        self.target_ids = tuple(t.target_id for t in scenario.targets)
        self.n_stations = len(scenario.ground_stations)
        self.fusion = FusionCenter(
            scenario.ground_stations,
            self.target_ids,
            scenario.time.physics_dt_s,
            scenario.fusion.process_noise_mps2,
            scenario.fusion.method,
        )
        #: (time_usec, target index) -> {station index: observation}
        self.pending: dict[tuple[int, int], dict[int, np.ndarray]] = {}
        self.last_sample_usec = [-1] * len(self.target_ids)

    def add(self, msg: Any) -> list[Fused] | None:
        """One UAVTRACK_OBSERVATION; the samples it completes (oldest first), or None when it is
        refused."""
        i, j = int(msg.target_index), int(msg.station_index)
        values = np.array([msg.x, msg.y, msg.vx, msg.vy], dtype=float)
        if i >= len(self.target_ids) or j >= self.n_stations or not np.all(np.isfinite(values)):
            return None
        usec = int(msg.time_usec)
        if usec <= self.last_sample_usec[i]:
            return None  # late or repeated
        out = []
        # An older sample of this target that never completed is fused with what came.
        for key in sorted(k for k in self.pending if k[1] == i and k[0] < usec):
            out.append(self._fuse(key))
        bucket = self.pending.setdefault((usec, i), {})
        bucket[j] = values
        if len(bucket) == self.n_stations:
            out.append(self._fuse((usec, i)))
        return out

    def _fuse(self, key: tuple[int, int]) -> Fused:
        usec, i = key
        bucket = self.pending.pop(key)
        tid = self.target_ids[i]
        for j in sorted(bucket):
            self.fusion.update_station(j, tid, bucket[j])
        self.last_sample_usec[i] = usec
        xs, ps = self.fusion.station_estimates(tid)
        state, cov = fuse(xs, ps, self.fusion.method)
        return usec, i, np.asarray(state, dtype=float), np.asarray(cov, dtype=float)
