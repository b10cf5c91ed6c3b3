"""Baseline policies.

The passive baseline (Sect. 5; Quintero et al. 2015 as the paper cites it): each UAV turns toward
the current fused estimate of the target's position, under the same speed and turn limits as any
other policy; with several targets, toward the nearest one. It does not predict and does not avoid
obstacles or other UAVs (the metrics report the clearances it keeps).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.world.kinematics import clamp_heading_change, wrap_angle_rad
from planner.sim.snapshot import Snapshot


def heading_change_toward(
    positions_m: NDArray[np.float64],
    headings_rad: NDArray[np.float64],
    aims_m: NDArray[np.float64],
    turn_limit_rad: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The bounded heading change that turns each UAV (N, 2) toward its aim point (N, 2)."""
    delta = np.asarray(aims_m) - np.asarray(positions_m)
    bearing = np.arctan2(delta[:, 1], delta[:, 0])
    return clamp_heading_change(wrap_angle_rad(bearing - headings_rad), turn_limit_rad)


class PassivePolicy:
    """Fly straight at the nearest target's current estimated position."""

    name = "passive"

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        del scenario, rng  # the passive policy is deterministic and keeps no state

    def decide(self, snapshot: Snapshot) -> NDArray[np.float64]:
        positions = snapshot.uav_positions_m()
        targets = snapshot.track_positions_m()
        limits = np.array([u.turn_limit_rad for u in snapshot.uavs])
        if len(targets) == 0:
            return np.zeros(len(positions))
        gaps = np.linalg.norm(positions[:, None, :] - targets[None, :, :], axis=2)
        aims = targets[np.argmin(gaps, axis=1)]
        return heading_change_toward(positions, snapshot.uav_headings_rad(), aims, limits)
