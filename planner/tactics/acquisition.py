"""Acquisition: who flies at a target that nobody senses (beyond the paper).

Def. 6 and relay planning give every UAV a place on a target's *predicted* curves. Before first
contact, and after a target is lost, those curves come from a few old or distant observations,
and a UAV aims where the target would be if it kept that line; the UAVs' loss on generated
scenarios is dominated by these stretches. Acquisition
is the plain rule a pilot would follow: each target that no UAV senses gets one pursuer, the UAV
nearest to its fused estimate among those that sense nothing, and the pursuer flies at the
estimate. Pairs are made nearest first over all (target, free UAV) pairs, so the result does not
depend on the order of the targets or the UAVs; a UAV that senses some target is never taken off
it, and a target sensed by anyone gets no pursuer. A free UAV on a relay plan is taken too: on
the development data, leaving relay plans alone gave back the whole gain (docs/paper-notes.md,
"Acquisition").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def acquisition_pairs(
    sensing_now: NDArray[np.bool_],
    uav_positions_m: NDArray[np.float64],
    track_positions_m: NDArray[np.float64],
) -> list[tuple[int, int]]:
    """(uav, track) pairs: for the tracks that no UAV senses (``sensing_now`` (N, M), eq. 2),
    the nearest UAVs that sense no track, nearest pair first; ties to the lower indices. At
    most one pursuer per track and one track per UAV."""
    sensing_now = np.asarray(sensing_now, dtype=bool)
    n, m = sensing_now.shape
    if n == 0 or m == 0:
        return []
    free = np.flatnonzero(~sensing_now.any(axis=1))
    lost = np.flatnonzero(~sensing_now.any(axis=0))
    if len(free) == 0 or len(lost) == 0:
        return []
    pos = np.asarray(uav_positions_m, dtype=float)[free]
    tracks = np.asarray(track_positions_m, dtype=float)[lost]
    dist = np.linalg.norm(pos[:, None, :] - tracks[None, :, :], axis=2)  # (free, lost)
    # Stable sort on the flattened (UAV-major) distances: equal distances keep index order.
    pairs: list[tuple[int, int]] = []
    used_uav: set[int] = set()
    used_track: set[int] = set()
    for flat in np.argsort(dist, axis=None, kind="stable"):
        a, b = divmod(int(flat), len(lost))
        if a in used_uav or b in used_track:
            continue
        pairs.append((int(free[a]), int(lost[b])))
        used_uav.add(a)
        used_track.add(b)
        if len(used_uav) == len(free) or len(used_track) == len(lost):
            break
    return pairs
