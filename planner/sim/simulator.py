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

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.world.fusion import FusionCenter, fuse
from planner.world.geometry import WorldMap
from planner.world.kinematics import wrap_angle_rad
from planner.sim.policy import Policy
from planner.tactics.safety import SafetyResult, enforce_safety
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


class LiveRun:
    """The state of one run between decisions: the world (with its generator), the stations'
    filters and the fusion centre, the fused track history and the step counter.

    :meth:`snapshot` is what the policy sees at the current step; :meth:`apply` flies one
    decision step of heading changes (the turn limit and the safety layer first, as in the
    companion), observing, filtering and fusing at every physics sub-step. :meth:`clone` is an
    exact copy (the generator's state included) that can be flown on without touching this run:
    what a clairvoyant reference rolls forward (planner/sim/clairvoyant.py). ``on_sample(index)``
    is called after every physics sample (the run's record hangs there)."""

    def __init__(
        self,
        scenario: Scenario,
        world_map: WorldMap,
        world_rng: np.random.Generator,
        total_steps: int | None = None,
    ) -> None:
        sc = scenario
        self.scenario = sc
        #: How many decision steps the run has (the scenario's, unless the caller asks fewer or
        #: more): how far ahead there is anything to foresee.
        self.total_steps = sc.time.steps if total_steps is None else total_steps
        self.map = world_map
        self.world = World(sc, world_map, world_rng)
        self.target_ids = tuple(t.target_id for t in sc.targets)
        self.fusion = FusionCenter(
            sc.ground_stations,
            self.target_ids,
            self.world.physics_dt_s,
            sc.fusion.process_noise_mps2,
            sc.fusion.method,
        )
        self.history = TrackHistory(self.target_ids, sc.algorithm.dt_o_s, self.world.physics_dt_s)
        self.step = 0
        self.index = 0
        #: The latest (Z, M, 4) station estimates and (M, 4) fused states, and D (N, M).
        self.station_states = np.zeros((len(sc.ground_stations), len(sc.targets), 4))
        self.fused = np.zeros((len(sc.targets), 4))
        self.perf = np.zeros((len(sc.uavs), len(sc.targets)))

    def sample(self) -> FloatArray:
        """Observe, filter, fuse at this physics instant; D (N, M) of eq. (2) now."""
        world, fusion, method = self.world, self.fusion, self.fusion.method
        time_s = world.time_s
        for i, obs in enumerate(world.observe()):
            tid = self.target_ids[i]
            fusion.update(tid, obs)
            xs, ps = fusion.station_estimates(tid)
            self.station_states[:, i] = xs
            state, cov = fuse(xs, ps, method)
            self.fused[i] = state
            self.history.append(tid, time_s, state, cov)
        self.perf = world.sensing()
        return self.perf

    def poses(self) -> list[tuple[float, float, float]]:
        """The team as its telemetry shows it (planner/wire.py): what a companion sees."""
        w = self.world
        return [
            telemetry_pose(float(p[0]), float(p[1]), float(h))
            for p, h in zip(w.position_m, w.heading_rad, strict=True)
        ]

    def snapshot(self) -> Snapshot:
        sc, k = self.scenario, self.step
        return build_snapshot(sc, self.map, k, k * sc.time.dt_s, self.poses(), self.history.views())

    def apply(
        self,
        snap: Snapshot,
        dpsi: FloatArray,
        on_sample: Callable[[int], None] | None = None,
    ) -> SafetyResult:
        """Fly one decision step of the heading changes ``dpsi`` asked at ``snap``; the action
        as the safety layer let it through (D at the step's end is :attr:`perf`)."""
        sc = self.scenario
        substeps = sc.time.substeps
        safe = enforce_safety(snap, dpsi, substeps)
        self.world.commanded_rad = np.array(
            [
                commanded_heading_rad(float(wrap_angle_rad(u.heading_rad + d)), sc.link.autopilot)
                for u, d in zip(snap.uavs, safe.heading_change_rad, strict=True)
            ]
        )
        for _ in range(substeps):
            self.world.advance()
            self.index += 1
            self.sample()
            if on_sample is not None:
                on_sample(self.index)
        self.step += 1
        return safe

    def clone(self) -> LiveRun:
        """An exact copy to fly on: the world, its generator, the filters and the history are
        copied; the scenario and the map, which no step changes, are shared."""
        return copy.deepcopy(self, {id(self.scenario): self.scenario, id(self.map): self.map})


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
        live = LiveRun(sc, self.world, np.random.default_rng(world_seq), n_steps)
        world = live.world
        policy.reset(sc, np.random.default_rng(policy_seq))
        sees_the_run = getattr(policy, "sees_the_run", False)

        uav_ids = tuple(u.uav_id for u in sc.uavs)
        target_ids = live.target_ids
        n, m, z = len(sc.uavs), len(sc.targets), len(sc.ground_stations)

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

        def record(index: int) -> None:
            nonlocal min_sep, min_clear
            pos = world.position_m
            rec_t[index] = world.time_s
            rec_uav[index] = pos
            rec_head[index] = world.heading_rad
            rec_tgt[index] = world.target_states()[:, :2]
            rec_station[index] = live.station_states[:, :, :2]
            rec_fused[index] = live.fused
            rec_sensed[index] = live.perf > 0
            min_sep = min(min_sep, min_pairwise_separation_m(pos))
            if self.world.polygons:
                min_clear = min(min_clear, float(obstacle_clearance_m(pos, self.world).min()))

        live.sample()
        record(0)
        for k in range(n_steps):
            modes.append(world.target_modes())
            snap = live.snapshot()
            if sees_the_run:  # a clairvoyant reference: told the run itself, to roll it forward
                policy.see_run(live)  # type: ignore[attr-defined]
            dpsi = np.asarray(policy.decide(snap), dtype=float).reshape(-1)
            if dpsi.shape != (n,) or not np.all(np.isfinite(dpsi)):
                raise ValueError(
                    f"policy {policy.name!r} returned {dpsi!r}; expected {n} finite heading changes"
                )
            # The turn limit and the safety layer (planner/tactics/safety.py), as in the companion.
            safe = live.apply(snap, dpsi, record)
            replaced[k] = safe.replaced
            applied[k] = safe.heading_change_rad
            sensing[k] = live.perf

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
