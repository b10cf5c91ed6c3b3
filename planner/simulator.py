"""The in-process simulator: world physics and filtering at the physics rate, decisions every Δt.

One decision step k (Δt = ``time.dt_s``) is ``time.substeps`` physics sub-steps. At the start of
the step the policy gets a :class:`~planner.snapshot.Snapshot` and returns a heading change per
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
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.fusion import FusionCenter, fuse, observe
from planner.geometry import WorldMap
from planner.kinematics import advance_uavs, clamp_heading_change, wrap_angle_rad
from planner.policy import Policy
from planner.sensing import sensing_performance
from planner.separation import min_pairwise_separation_m, obstacle_clearance_m
from planner.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.target_motion import TargetMover

FloatArray = NDArray[np.float64]

#: Seconds of fused track history carried in each snapshot: two observation windows of the
#: largest size the intent estimator can ask for (h̄ samples at η = 1 over Δt_o), plus a step.
HISTORY_MARGIN_S = 1.0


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


class Simulator:
    """Runs one scenario with one policy and one seed. Stateless between runs."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.world = WorldMap.from_scenario(scenario)

    def run(self, policy: Policy, seed: int, steps: int | None = None) -> RunRecord:
        sc = self.scenario
        world = self.world
        n_steps = sc.time.steps if steps is None else steps
        substeps = sc.time.substeps
        dt_phys = sc.time.physics_dt_s
        world_seq, policy_seq = np.random.SeedSequence(seed).spawn(2)
        world_rng = np.random.default_rng(world_seq)
        policy.reset(sc, np.random.default_rng(policy_seq))

        uav_ids = tuple(u.uav_id for u in sc.uavs)
        target_ids = tuple(t.target_id for t in sc.targets)
        n, m, z = len(sc.uavs), len(sc.targets), len(sc.ground_stations)
        pos = np.array([u.position_m for u in sc.uavs], dtype=float)
        heading = wrap_angle_rad(np.radians([u.heading_deg for u in sc.uavs]))
        speed = np.array([u.speed_mps for u in sc.uavs], dtype=float)
        radius = np.array([u.sensing_radius_m for u in sc.uavs], dtype=float)
        limit = np.radians([u.turn_limit_deg for u in sc.uavs])
        rate = np.array(
            [
                math.inf if u.turn_rate_deg_s is None else math.radians(u.turn_rate_deg_s)
                for u in sc.uavs
            ]
        )
        movers = [TargetMover(t, world) for t in sc.targets]
        fusion = FusionCenter(
            sc.ground_stations, target_ids, dt_phys, sc.fusion.process_noise_mps2, sc.fusion.method
        )
        history_s = 2.0 * sc.algorithm.dt_o_s + HISTORY_MARGIN_S
        history_len = max(2, int(math.ceil(history_s / dt_phys)) + 1)
        histories: list[deque[tuple[float, ...]]] = [deque(maxlen=history_len) for _ in range(m)]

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
        decision_t = np.arange(n_steps) * sc.time.dt_s

        min_sep = math.inf
        min_clear = math.inf
        modes: list[tuple[str, ...]] = []
        latest_cov = [np.eye(4) for _ in range(m)]  # fused covariance at the last sample

        def sample(index: int, time_s: float) -> FloatArray:
            """Observe, filter, fuse and record at one physics instant; returns D (N, M)."""
            nonlocal min_sep, min_clear
            truth = np.array([mv.state.position_m for mv in movers])
            for i, mv in enumerate(movers):
                st = np.concatenate([mv.state.position_m, mv.state.velocity_mps])
                fusion.update(target_ids[i], observe(st, sc.ground_stations, world_rng))
                xs, ps = fusion.station_estimates(target_ids[i])
                rec_station[index, :, i] = xs[:, :2]
                state, latest_cov[i] = fuse(xs, ps, fusion.method)
                rec_fused[index, i] = state
                histories[i].append(tuple(float(x) for x in (time_s, *state)))
            perf = sensing_performance(pos, truth, radius, world)
            rec_t[index] = time_s
            rec_uav[index] = pos
            rec_head[index] = heading
            rec_tgt[index] = truth
            rec_sensed[index] = perf > 0
            min_sep = min(min_sep, min_pairwise_separation_m(pos))
            if world.polygons:
                min_clear = min(min_clear, float(obstacle_clearance_m(pos, world).min()))
            return perf

        sample(0, 0.0)
        index = 0
        for k in range(n_steps):
            t0 = k * sc.time.dt_s
            modes.append(tuple(mv.mode for mv in movers))
            snap = self._snapshot(k, t0, pos, heading, speed, radius, limit, histories, latest_cov)
            dpsi = np.asarray(policy.decide(snap), dtype=float).reshape(-1)
            if dpsi.shape != (n,) or not np.all(np.isfinite(dpsi)):
                raise ValueError(
                    f"policy {policy.name!r} returned {dpsi!r}; expected {n} finite heading changes"
                )
            dpsi = clamp_heading_change(dpsi, limit)
            applied[k] = dpsi
            commanded = wrap_angle_rad(heading + dpsi)
            perf = np.zeros((n, m))
            for s in range(substeps):
                t = t0 + s * dt_phys
                for mv in movers:
                    mv.step(t, dt_phys, pos, world_rng)
                pos, heading = advance_uavs(pos, heading, commanded, speed, rate, dt_phys)
                index += 1
                perf = sample(index, t0 + (s + 1) * dt_phys)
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
        )

    def _snapshot(
        self,
        step: int,
        time_s: float,
        pos: FloatArray,
        heading: FloatArray,
        speed: FloatArray,
        radius: FloatArray,
        limit: FloatArray,
        histories: list[deque[tuple[float, ...]]],
        covariances: list[FloatArray],
    ) -> Snapshot:
        sc = self.scenario
        tracks = []
        for i, target in enumerate(sc.targets):
            # The history's last sample is the fused estimate at this instant.
            hist = np.array(histories[i], dtype=float).reshape(-1, 5)
            tracks.append(
                TrackView.from_history(
                    target.target_id, hist[:, 0], hist[:, 1:3], hist[:, 3:5], covariances[i]
                )
            )
        uavs = tuple(
            UavPose(
                uav_id=u.uav_id,
                position_m=frozen_array(pos[j]),
                heading_rad=float(heading[j]),
                speed_mps=float(speed[j]),
                sensing_radius_m=float(radius[j]),
                turn_limit_rad=float(limit[j]),
            )
            for j, u in enumerate(sc.uavs)
        )
        return Snapshot(
            step=step,
            time_s=time_s,
            dt_s=sc.time.dt_s,
            tracks=tuple(tracks),
            uavs=uavs,
            world=self.world,
            algorithm=sc.algorithm,
        )
