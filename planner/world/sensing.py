"""UAV sensing model, eq. (2), normalised as docs/paper-notes.md (eq. 2) records.

The paper's D_iq = exp(-||P_i - q||) for ||P_i - q|| <= r is ~0 for any distance in metres, yet its
sum over a cycle is compared with D̄ = 200 / 360. We use the distance in units of the sensing
radius: D_iq = exp(-||P_i - q|| / r) inside the disc, 0 outside it, and 0 where an obstacle blocks
the line of sight (Sect. 2.2: "behind the obstacle, there is no sensing"). So 1 >= D > e^-1 ~ 0.368
whenever the point is sensed.

>>> import numpy as np
>>> round(float(sensing_performance(np.array([[0.0, 0.0]]), np.array([[0.0, 65.0]]),
...                                 np.array([65.0]))[0, 0]), 6)
0.367879
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]


def sensing_performance(
    uav_positions_m: FloatArray,
    points_m: FloatArray,
    sensing_radius_m: FloatArray,
    world: WorldMap | None = None,
) -> FloatArray:
    """D_iq of eq. (2) for N UAVs (N, 2) and K points (K, 2): an array of shape (N, K).

    ``sensing_radius_m`` is (N,). With a ``world``, pairs without line of sight get 0.
    """
    uavs = np.asarray(uav_positions_m, dtype=float).reshape(-1, 2)
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    radius = np.asarray(sensing_radius_m, dtype=float).reshape(-1, 1)
    dist = np.linalg.norm(uavs[:, None, :] - pts[None, :, :], axis=2)
    perf = np.where(dist <= radius, np.exp(-dist / radius), 0.0)
    if world is not None and world.polygons:
        inside = perf > 0
        if inside.any():
            ui, pi = np.nonzero(inside)
            clear = world.line_of_sight(uavs[ui], pts[pi])
            perf[ui[~clear], pi[~clear]] = 0.0
    return perf


def sensed(
    uav_positions_m: FloatArray,
    points_m: FloatArray,
    sensing_radius_m: FloatArray,
    world: WorldMap | None = None,
) -> NDArray[np.bool_]:
    """True where UAV i senses point k (inside the disc, line of sight clear): shape (N, K)."""
    return sensing_performance(uav_positions_m, points_m, sensing_radius_m, world) > 0.0
