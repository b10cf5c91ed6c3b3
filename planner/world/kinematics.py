"""UAV kinematics, eq. (1) of the paper: fixed speed V, fixed altitude, heading control only.

    x_i(k) = x_i(k-1) + V cos(psi_i(k)) dt
    y_i(k) = y_i(k-1) + V sin(psi_i(k)) dt
    psi_i(k) = psi_i(k-1) + dpsi_i,   dpsi_i in [dpsi_min, dpsi_max]

Headings are in radians, measured counter-clockwise from the +x (east) axis, as the paper's
"angles relative to the right horizontal direction".

>>> import numpy as np
>>> p, h = uav_step(np.array([[0.0, 0.0]]), np.array([0.0]), np.array([1.5]),
...                 np.array([np.pi / 2]), dt_s=1.0, turn_limit_rad=np.array([np.pi / 2]))
>>> np.round(p, 6).tolist(), float(h[0])
([[0.0, 1.5]], 1.5707963267948966)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def wrap_angle_rad(angle_rad: FloatArray | float) -> FloatArray:
    """Wrap to [-pi, pi).

    A Python ``float`` gives a ``float``: the same arithmetic without an array (Python's float
    ``%`` and numpy's remainder both take the divisor's sign, to the last bit); a target's step
    wraps a few scalars at every physics sample."""
    if type(angle_rad) is float:
        return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi  # type: ignore[return-value]
    return (np.asarray(angle_rad, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def clamp_heading_change(dpsi_rad: FloatArray, turn_limit_rad: FloatArray) -> FloatArray:
    """Bound each heading change to [-turn_limit, +turn_limit] (eq. 1's [dpsi_min, dpsi_max])."""
    limit = np.asarray(turn_limit_rad, dtype=float)
    return np.clip(np.asarray(dpsi_rad, dtype=float), -limit, limit)


def uav_step(
    position_m: FloatArray,
    heading_rad: FloatArray,
    speed_mps: FloatArray,
    dpsi_rad: FloatArray,
    dt_s: float,
    turn_limit_rad: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """One step of eq. (1) for N UAVs at once.

    position_m (N, 2), heading_rad (N,), speed_mps (N,), dpsi_rad (N,) -> new (position, heading).
    The heading change is first bounded by ``turn_limit_rad`` (N,); the new heading is then used
    for the whole step, exactly as eq. (1) reads.
    """
    heading = wrap_angle_rad(
        np.asarray(heading_rad) + clamp_heading_change(dpsi_rad, turn_limit_rad)
    )
    v = np.asarray(speed_mps, dtype=float)
    step = np.stack([v * np.cos(heading), v * np.sin(heading)], axis=1) * dt_s
    return np.asarray(position_m, dtype=float) + step, heading


def turn_toward(
    heading_rad: FloatArray,
    commanded_rad: FloatArray,
    max_rate_rad_s: FloatArray,
    dt_s: float,
) -> FloatArray:
    """Move each heading toward its commanded heading by at most ``max_rate * dt`` (the shorter
    way round). ``max_rate`` may be ``inf`` for an instant turn."""
    error = wrap_angle_rad(np.asarray(commanded_rad) - np.asarray(heading_rad))
    limit = np.asarray(max_rate_rad_s, dtype=float) * dt_s
    return wrap_angle_rad(np.asarray(heading_rad) + np.clip(error, -limit, limit))


def advance_uavs(
    position_m: FloatArray,
    heading_rad: FloatArray,
    commanded_heading_rad: FloatArray,
    speed_mps: FloatArray,
    max_rate_rad_s: FloatArray,
    dt_s: float,
) -> tuple[FloatArray, FloatArray]:
    """One physics sub-step: turn toward the commanded heading under the rate limit, then fly
    straight at fixed speed for ``dt_s``. With an infinite rate, a decision step made of any
    number of sub-steps equals one step of eq. (1)."""
    heading = turn_toward(heading_rad, commanded_heading_rad, max_rate_rad_s, dt_s)
    v = np.asarray(speed_mps, dtype=float)
    step = np.stack([v * np.cos(heading), v * np.sin(heading)], axis=1) * dt_s
    return np.asarray(position_m, dtype=float) + step, heading
