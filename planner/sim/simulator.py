"""The in-process simulator: world physics and filtering at the physics rate, decisions every Δt.

One decision step k (Δt = ``time.dt_s``) is ``time.substeps`` physics sub-steps. At the start of
the step the policy gets a :class:`~planner.sim.snapshot.Snapshot` and returns a heading change per
UAV; the harness bounds it (eq. 1) and each UAV turns toward the new heading at its turn-rate limit
while flying at fixed speed. In each sub-step the targets move (eq. 3-5), every ground station
observes every target (eq. 3) and its Kalman filters update, the fusion centre fuses, and the
record stores truth, estimates, and which UAV senses which target (eq. 2).

All random draws come from child generators of one seeded ``numpy.random.SeedSequence``: the
world (targets and sensors) and the policy have their own streams, so a policy that draws random
numbers does not change the world's noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.world.fusion import FusionCenter, fuse
from planner.world.geometry import WorldMap
from planner.world.kinematics import wrap_angle_rad
from planner.sim.policy import Policy
from planner.tactics.safety import enforce_safety
from planner.world.separation import min_pairwise_separation_m, obstacle_clearance_m
from planner.sim.snapshot import Snapshot, TrackHistory, TrackView, UavPose, frozen_array
from planner.wire import commanded_heading_rad, telemetry_pose
from planner.world.world import World

FloatArray = NDArray[np.float64]

@dataclass(frozen=True)
class RunRecord:
    """Everything one run produced, as arrays (T physics samples, S decision steps).

    physics_time_s (T,), uav_position_m (T, N, 2), uav_heading_rad (T, N),
    target_position_m (T, M, 2), fused_state (T, M, 4), station_position_m (T, Z, M, 2),
    physics_sensed (T, N, M) bool, decision_time_s (S,), sensing (S, N, M) = D_it at the end of
    step k, heading_change_rad (S, N) as applied, min separation / clearance over every sample.
    """

    scenario: Scenario
    seed: int
    policy: str
    uav_ids: tuple[int, ...]
    target_ids: tuple[str, ...]
    physics_time_s: FloatArray
    uav_position_m: FloatArray
    uav_heading_rad: FloatArray
    target_position_m: FloatArray
    fused_state: FloatArray
    station_position_m: FloatArray
    physics_sensed: NDArray[np.bool_]
    decision_time_s: FloatArray
    sensing: FloatArray
    heading_change_rad: FloatArray
    min_uav_separation_m: float
    min_obstacle_clearance_m: float
    #: (S, M): each target's true behaviour mode at the start of step k (destination, cover,
    #: flee, hold-course) — ground truth for judging the intent estimates; policies never see it.
    target_mode: tuple[tuple[str, ...], ...] = ()
    #: (S, N): the safety layer replaced the policy's action of UAV j at step k.
    safety_replaced: NDArray[np.bool_] | None = None


class Simulator:
    """Runs one scenario with one policy and one seed. Stateless between runs."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.world = WorldMap.from_scenario(scenario)

    def run(self, policy: Policy, seed: int, steps: int | None = None) -> RunRecord:
        sc = self.scenario
        n_steps = sc.time.steps if steps is None else steps
        substeps = sc.time.substeps
        world_seq, policy_seq = np.random.SeedSequence(seed).spawn(2)
        world = World(sc, self.world, np.random.default_rng(world_seq))
        policy.reset(sc, np.random.default_rng(policy_seq))

        uav_ids = tuple(u.uav_id for u in sc.uavs)
        target_ids = tuple(t.target_id for t in sc.targets)
        n, m, z = len(sc.uavs), len(sc.targets), len(sc.ground_stations)
        fusion = FusionCenter(
            sc.ground_stations,
            target_ids,
            world.physics_dt_s,
            sc.fusion.process_noise_mps2,
            sc.fusion.method,
        )
        history = TrackHistory(target_ids, sc.algorithm.dt_o_s, world.physics_dt_s)
        autopilot = sc.link.autopilot

        total = n_steps * substeps + 1
        rec_t = np.empty(total)
        rec_uav = np.empty((total, n, 2))
        rec_head = np.empty((total, n))
        rec_tgt = np.empty((total, m, 2))
        rec_fused = np.empty((total, m, 4))
        rec_station = np.empty((total, z, m, 2))
        rec_sensed = np.zeros((total, n, m), dtype=bool)
        sensing = np.zeros((n_steps, n, m))
        applied = np.zeros((n_steps, n))
        replaced = np.zeros((n_steps, n), dtype=bool)
        decision_t = np.arange(n_steps) * sc.time.dt_s

        min_sep = math.inf
        min_clear = math.inf
        modes: list[tuple[str, ...]] = []

        def sample(index: int) -> FloatArray:
            """Observe, filter, fuse and record at one physics instant; returns D (N, M)."""
            nonlocal min_sep, min_clear
            time_s = world.time_s
            truth = world.target_states()[:, :2]
            for i, obs in enumerate(world.observe()):
                fusion.update(target_ids[i], obs)
                xs, ps = fusion.station_estimates(target_ids[i])
                rec_station[index, :, i] = xs[:, :2]
                state, cov = fuse(xs, ps, fusion.method)
                rec_fused[index, i] = state
                history.append(target_ids[i], time_s, state, cov)
            pos = world.position_m
            perf = world.sensing()
            rec_t[index] = time_s
            rec_uav[index] = pos
            rec_head[index] = world.heading_rad
            rec_tgt[index] = truth
            rec_sensed[index] = perf > 0
            min_sep = min(min_sep, min_pairwise_separation_m(pos))
            if self.world.polygons:
                min_clear = min(min_clear, float(obstacle_clearance_m(pos, self.world).min()))
            return perf

        sample(0)
        index = 0
        for k in range(n_steps):
            modes.append(world.target_modes())
            # The team as its telemetry shows it (planner/wire.py): what a companion sees.
            poses = [
                telemetry_pose(float(p[0]), float(p[1]), float(h))
                for p, h in zip(world.position_m, world.heading_rad, strict=True)
            ]
            snap = build_snapshot(sc, self.world, k, k * sc.time.dt_s, poses, history.views())
            dpsi = np.asarray(policy.decide(snap), dtype=float).reshape(-1)
            if dpsi.shape != (n,) or not np.all(np.isfinite(dpsi)):
                raise ValueError(
                    f"policy {policy.name!r} returned {dpsi!r}; expected {n} finite heading changes"
                )
            # The turn limit and the safety layer (planner/tactics/safety.py), as in the companion.
            safe = enforce_safety(snap, dpsi, substeps)
            dpsi = safe.heading_change_rad
            replaced[k] = safe.replaced
            applied[k] = dpsi
            world.commanded_rad = np.array(
                [
                    commanded_heading_rad(float(wrap_angle_rad(pose[2] + d)), autopilot)
                    for pose, d in zip(poses, dpsi, strict=True)
                ]
            )
            perf = np.zeros((n, m))
            for _ in range(substeps):
                world.advance()
                index += 1
                perf = sample(index)
            sensing[k] = perf

        return RunRecord(
            scenario=sc,
            seed=seed,
            policy=policy.name,
            uav_ids=uav_ids,
            target_ids=target_ids,
            physics_time_s=rec_t,
            uav_position_m=rec_uav,
            uav_heading_rad=rec_head,
            target_position_m=rec_tgt,
            fused_state=rec_fused,
            station_position_m=rec_station,
            physics_sensed=rec_sensed,
            decision_time_s=decision_t,
            sensing=sensing,
            heading_change_rad=applied,
            min_uav_separation_m=min_sep,
            min_obstacle_clearance_m=min_clear,
            target_mode=tuple(modes),
            safety_replaced=replaced,
        )


def build_snapshot(
    scenario: Scenario,
    world_map: WorldMap,
    step: int,
    time_s: float,
    poses: list[tuple[float, float, float]],
    tracks: tuple[TrackView, ...],
) -> Snapshot:
    """The snapshot of decision step ``step``: the UAVs at ``poses`` (x, y, heading), in the
    scenario's UAV order, with their fixed parameters from the scenario, and the fused tracks."""
    uavs = tuple(
        UavPose(
            uav_id=u.uav_id,
            position_m=frozen_array(pose[:2]),
            heading_rad=float(pose[2]),
            speed_mps=float(u.speed_mps),
            sensing_radius_m=float(u.sensing_radius_m),
            turn_limit_rad=math.radians(u.turn_limit_deg),
            turn_rate_rad_s=(
                math.inf if u.turn_rate_deg_s is None else math.radians(u.turn_rate_deg_s)
            ),
        )
        for u, pose in zip(scenario.uavs, poses, strict=True)
    )
    return Snapshot(
        step=step,
        time_s=time_s,
        dt_s=scenario.time.dt_s,
        tracks=tracks,
        uavs=uavs,
        world=world_map,
        algorithm=scenario.algorithm,
    )
