"""The physical world of one run: UAVs (eq. 1), targets (eq. 3-5), the stations' sensors (eq. 3).

Both harnesses step the same object: the in-process simulator (planner/sim/simulator.py) and the mock
autopilot (sitl_mock), which adds MAVLink around it. One physics sub-step moves every target,
then turns every UAV toward its commanded heading under its rate limit and flies it at fixed
speed. ``observe`` draws every station's noisy observation of every target, in target order.
All random draws come from the one generator passed in, in a fixed order, so that the same
seed gives the same world in both harnesses.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.world.fusion import observe
from planner.world.geometry import WorldMap
from planner.world.kinematics import advance_uavs, wrap_angle_rad
from planner.world.sensing import sensing_performance
from planner.world.target_motion import TargetMover

FloatArray = NDArray[np.float64]


class World:
    """UAV and target states and the clock of one run (time = step k and sub-step s)."""

    def __init__(self, scenario: Scenario, world_map: WorldMap, rng: np.random.Generator) -> None:
        sc = scenario
        self.scenario = sc
        self.map = world_map
        self.rng = rng
        self.dt_s = sc.time.dt_s
        self.substeps = sc.time.substeps
        self.physics_dt_s = sc.time.physics_dt_s
        self.position_m = np.array([u.position_m for u in sc.uavs], dtype=float).reshape(-1, 2)
        self.heading_rad = wrap_angle_rad(np.radians([u.heading_deg for u in sc.uavs]))
        self.speed_mps = np.array([u.speed_mps for u in sc.uavs], dtype=float)
        self.radius_m = np.array([u.sensing_radius_m for u in sc.uavs], dtype=float)
        self.turn_rate_rad_s = np.array(
            [
                math.inf if u.turn_rate_deg_s is None else math.radians(u.turn_rate_deg_s)
                for u in sc.uavs
            ]
        )
        #: Heading each UAV turns toward during the next sub-steps.
        self.commanded_rad = self.heading_rad.copy()
        #: UAVs that fly; the others stand still (a disarmed vehicle on the ground).
        self.moving = np.ones(len(sc.uavs), dtype=bool)
        self.movers = [TargetMover(t, world_map) for t in sc.targets]
        self.step = 0
        self.substep_index = 0
        self.time_s = 0.0

    def advance(self) -> None:
        """One physics sub-step of ``physics_dt_s``."""
        t0 = self.step * self.dt_s
        t = t0 + self.substep_index * self.physics_dt_s
        for mv in self.movers:
            mv.step(t, self.physics_dt_s, self.position_m, self.rng)
        speed = np.where(self.moving, self.speed_mps, 0.0)
        self.position_m, self.heading_rad = advance_uavs(
            self.position_m,
            self.heading_rad,
            self.commanded_rad,
            speed,
            self.turn_rate_rad_s,
            self.physics_dt_s,
        )
        self.substep_index += 1
        self.time_s = t0 + self.substep_index * self.physics_dt_s
        if self.substep_index == self.substeps:
            self.step += 1
            self.substep_index = 0
            self.time_s = self.step * self.dt_s

    def target_states(self) -> FloatArray:
        """(M, 4) true target states [x, y, vx, vy]."""
        return np.array(
            [np.concatenate([mv.state.position_m, mv.state.velocity_mps]) for mv in self.movers]
        ).reshape(-1, 4)

    def observe(self) -> list[FloatArray]:
        """Every station's observation of every target now (eq. 3): M arrays of (Z, 4)."""
        stations = self.scenario.ground_stations
        return [observe(state, stations, self.rng) for state in self.target_states()]

    def sensing(self) -> FloatArray:
        """(N, M) sensing performance of eq. (2) now."""
        return sensing_performance(
            self.position_m, self.target_states()[:, :2], self.radius_m, self.map
        )

    def target_modes(self) -> tuple[str, ...]:
        return tuple(mv.mode for mv in self.movers)
