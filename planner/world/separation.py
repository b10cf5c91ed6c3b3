"""The collision constraint of Sect. 2.4, measured: UAV-UAV separation and UAV-obstacle clearance.

Each UAV must keep at least d_min from obstacles and from every other UAV. These functions measure
the distances; whether a policy keeps them is what the metrics report.

>>> import numpy as np
>>> round(float(min_pairwise_separation_m(np.array([[0.0, 0.0], [3.0, 4.0], [10.0, 0.0]]))), 6)
5.0
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]


def pairwise_separation_m(positions_m: FloatArray) -> FloatArray:
    """(N, N) distances between UAVs, with inf on the diagonal."""
    p = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return d


def min_pairwise_separation_m(positions_m: FloatArray) -> float:
    """Smallest UAV-UAV distance (inf for fewer than two UAVs)."""
    return float(pairwise_separation_m(positions_m).min()) if len(positions_m) > 1 else float("inf")


def obstacle_clearance_m(positions_m: FloatArray, world: WorldMap) -> FloatArray:
    """(N,) distance of each UAV to the nearest obstacle surface (0 when over an obstacle)."""
    return world.obstacle_distance_m(positions_m)
