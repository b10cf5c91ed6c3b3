"""What a UAV does when its tracks go stale (the ground-station link is lost): fly to where the
target should be by now and circle there.

The target is dead-reckoned from its last fused state (the constant-velocity model of eq. 3,
Γ X), held inside the arena; the UAV aims at that point until it is within half its sensing
radius, then at a point a quarter turn ahead on a circle of that radius around it, so that its
sensor sweeps the area the target is most likely in.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.world.geometry import WorldMap
from planner.sim.snapshot import TrackView

FloatArray = NDArray[np.float64]

#: A track older than this is stale (seconds).
STALE_AFTER_S = 3.0


def track_age_s(track: TrackView, time_s: float) -> float:
    return float(time_s - track.time_s)


def predicted_position_m(track: TrackView, time_s: float, world: WorldMap) -> FloatArray:
    """The target's position at ``time_s`` by constant velocity from its last estimate."""
    p = np.asarray(track.position_m) + np.asarray(track.velocity_mps) * track_age_s(track, time_s)
    return np.clip(p, [0.0, 0.0], [world.width_m, world.height_m])


def search_aim_m(position_m: FloatArray, centre_m: FloatArray, radius_m: float) -> FloatArray:
    """Where to steer: the centre while far; on the circle of ``radius_m`` about it, a quarter
    turn ahead (counter-clockwise), once inside it."""
    offset = np.asarray(position_m, dtype=float) - np.asarray(centre_m, dtype=float)
    dist = float(np.hypot(*offset))
    if dist > radius_m:
        return np.asarray(centre_m, dtype=float)
    angle = math.atan2(offset[1], offset[0]) if dist > 1e-9 else 0.0
    ahead = angle + math.pi / 2
    return np.asarray(centre_m, dtype=float) + radius_m * np.array(
        [math.cos(ahead), math.sin(ahead)]
    )
