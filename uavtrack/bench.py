"""`uavtrack bench`: timings of the planner, as JSON records.

Each record is ``{"name": str, "params": {...}, "p50_ms": float, "p99_ms": float, "mean_ms":
float, "repeats": int}``. ``decision_step`` times one full decision of the strategy policy for N
UAVs and M targets on the paper's 250 m x 400 m arena with scenario 2's two obstacles,
``lookahead_decision_step`` the same for the look-ahead team planner (the strategy's decision
included: planner/tactics/lookahead.py);
``partition_grid`` times the 1 m grid MDA-Voronoi partition (eq. 16) with the coverage holes of
Def. 4; ``stage_game_solve`` the five 13 x 13 stage games of one Nash-Q decision at N = 5;
``train_scenario2`` a short Nash-Q training on scenario 2 (``total_s``, ``steps_per_s`` and the
projection to the full 500 x 80 steps), ``train_scenario2_parallel`` 4 cycles of it with two
learned at a time on two processes (``--parallel-cycles 2 --jobs 2``), and, with
``--full-training`` only, ``train_scenario2_full``: the whole 500 x 80 run that way, timed, not
projected; ``simulator_step`` one decision step of the in-process
simulator (10 physics sub-steps, four ground-station filters per target) with the passive
policy on scenario 2; ``live_map_picture`` the operator's picture at one new decision step
(N = 5, M = 2: scenario 2's team).
The decisions are timed as the companion makes them: after a policy's first decision the
objects then alive are left out of the garbage collector's passes
(:func:`uavtrack.service.freeze_long_lived`); the training records run as ``uavtrack train``
does, without it.
Wall-clock times on a shared machine: compare runs on the same machine only.
"""

from __future__ import annotations

import gc
import math
import time
from pathlib import Path

import numpy as np

from planner.config import ConfigError
from planner.world.geometry import WorldMap
from planner.partition.mda import mda_partition
from planner.partition.regions import coverage_holes, reachable_radius_m
from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array
from planner.tactics.lookahead import LookaheadPolicy
from planner.tactics.strategy_policy import StrategyPolicy
from uavtrack.service import freeze_long_lived

CASES = [(5, 2), (20, 2), (50, 2), (5, 10), (20, 10), (50, 10)]
SCENARIO = Path(__file__).resolve().parents[1] / "configs" / "scenario2.yaml"


def _stats(name: str, params: dict[str, int], times_s: list[float]) -> dict[str, object]:
    ms = np.asarray(times_s) * 1e3
    return {
        "name": name,
        "params": params,
        "p50_ms": round(float(np.percentile(ms, 50)), 3),
        "p99_ms": round(float(np.percentile(ms, 99)), 3),
        "mean_ms": round(float(ms.mean()), 3),
        "repeats": len(ms),
    }


def _snapshot(scenario, world: WorldMap, n: int, m: int, rng: np.random.Generator) -> Snapshot:
    uavs = []
    while len(uavs) < n:
        p = rng.uniform([5, 5], [world.width_m - 5, world.height_m - 5])
        if world.obstacle_distance_m(p[None])[0] > 8:
            uavs.append(
                UavPose(
                    len(uavs) + 1,
                    frozen_array(p),
                    float(rng.uniform(-math.pi, math.pi)),
                    1.3,
                    50.0,
                    math.radians(90),
                )
            )
    tracks = []
    t = np.arange(0.0, 6.01, 0.1)
    while len(tracks) < m:
        start = rng.uniform([20, 20], [world.width_m - 20, world.height_m - 20])
        ang = rng.uniform(-math.pi, math.pi)
        vel = 2.5 * np.array([math.cos(ang), math.sin(ang)])
        pts = start + t[:, None] * vel + rng.normal(0, 0.3, (len(t), 2))
        if world.inside_obstacle(pts).any() or not world.inside_arena(pts).all():
            continue
        vels = np.repeat(vel[None], len(t), 0)
        tracks.append(TrackView.from_history(f"T{len(tracks) + 1}", t, pts, vels))
    return Snapshot(60, 6.0, 1.0, tuple(tracks), tuple(uavs), world, scenario.algorithm)


def _picture_record(scenario, snaps: list[Snapshot]) -> dict[str, object]:
    """``live_map_picture``: the operator's picture (uavtrack/web/picture.py) of scenario 2's
    team at one new decision step: intents and predicted paths of every target, the
    MDA-Voronoi regions, the JSON document. What ``groundstation --web`` spends per step."""
    import json

    from uavtrack.web.picture import Picture

    picture = Picture(scenario)
    times = []
    for k, snap in enumerate(snaps):
        for i, track in enumerate(snap.tracks):
            for t, p, v in zip(track.history_time_s, track.history_position_m,
                               track.history_velocity_mps, strict=True):  # fmt: skip
                picture.track(100.0 * k + t, i, np.array([*p, *v]), np.eye(4) * 0.25)
        for u in snap.uavs:
            picture.member(u.uav_id, *u.position_m, u.heading_rad, 7)
        picture.advance(k + 1, 100.0 * k + 6.0)
        t0 = time.perf_counter()
        json.dumps(picture.state(0.0), allow_nan=False)
        times.append(time.perf_counter() - t0)
    return _stats("live_map_picture", {"N": len(scenario.uavs), "M": len(scenario.targets)}, times)


def run_bench(
    repeats: int = 30, quick: bool = False, full_training: bool = False
) -> list[dict[str, object]]:
    from planner.sim.baselines import PassivePolicy
    from planner.sim.simulator import Simulator
    from uavtrack.config_io import load_scenario

    if not SCENARIO.exists():
        raise ConfigError(f"{SCENARIO}: the bench needs the shipped scenario 2 config")
    scenario = load_scenario(SCENARIO)
    world = WorldMap.from_scenario(scenario)
    rng = np.random.default_rng(2024)
    records: list[dict[str, object]] = []
    cases = CASES[:1] if quick else CASES
    a = scenario.algorithm
    for n, m in cases:
        snaps = [_snapshot(scenario, world, n, m, rng) for _ in range(repeats + 1)]
        policy = StrategyPolicy()
        for name, timed in (("decision_step", policy), ("lookahead_decision_step",
                                                          LookaheadPolicy())):  # fmt: skip
            timed.reset(scenario, np.random.default_rng(0))
            timed.decide(snaps[0])  # builds the planning map, compiles the kernels
            freeze_long_lived()  # as the companion does after its first decision
            times = []
            for snap in snaps[1:]:
                t0 = time.perf_counter()
                timed.decide(snap)
                times.append(time.perf_counter() - t0)
            records.append(_stats(name, {"N": n, "M": m}, times))
            gc.unfreeze()  # the other records run as their commands do
        if m == cases[0][1]:
            pm = policy.planning_map(world, a.d_min_m, a.grid_resolution_m)
            times = []
            for snap in snaps[1:]:
                t0 = time.perf_counter()
                pos, head = snap.uav_positions_m(), snap.uav_headings_rad()
                labels, _ = mda_partition(pm, pos, head, a.alpha_tilde, a.beta_tilde)
                reach = np.full(n, reachable_radius_m(50.0, a.dt_p_bar_s, 1.3))
                coverage_holes(
                    labels, pm.cell_x, pm.cell_y, pm.cell_area_m2, pos, np.full(n, 50.0), reach
                )
                times.append(time.perf_counter() - t0)
            records.append(_stats("partition_grid", {"N": n, "resolution_cm": 100}, times))
        if (n, m) == (len(scenario.uavs), len(scenario.targets)):
            records.append(_picture_record(scenario, snaps[1:]))
    # Nash-Q: the stage games of one decision step at N = 5 (one 13 x 13 game per UAV), on
    # random payoffs: half general-sum, half zero-sum (which rarely have pure equilibria and so
    # take the Lemke-Howson path).
    from planner.learn.nash import solve_bimatrix

    times = []
    for k in range(max(repeats, 10) * 3):
        games = [rng.normal(size=(13, 13)) for _ in range(5)]
        t0 = time.perf_counter()
        for g in games:
            solve_bimatrix(g, -g if k % 2 else rng.normal(size=(13, 13)))
        times.append(time.perf_counter() - t0)
    records.append(_stats("stage_game_solve", {"N": 5, "actions": 13}, times))

    steps_per = 10 if quick else a.learning_steps
    records.append(_training_record(scenario, 1 if quick else 3, steps_per, "train_scenario2"))
    records.append(
        _training_record(scenario, 2 if quick else 4, steps_per, "train_scenario2_parallel",
                         PARALLEL_CYCLES)
    )  # fmt: skip
    if full_training:
        records.append(
            _training_record(scenario, a.learning_cycles, a.learning_steps,
                             "train_scenario2_full", PARALLEL_CYCLES)
        )  # fmt: skip

    sim = Simulator(scenario)
    steps = 20 if quick else 100
    t0 = time.perf_counter()
    sim.run(PassivePolicy(), 0, steps=steps)
    total = time.perf_counter() - t0
    rec = _stats("simulator_step", {"scenario": 2, "steps": steps}, [total / steps])
    rec["steps_per_s"] = round(steps / total, 1)
    records.append(rec)
    records += stack_records(quick)
    return records


#: Cycles learned at a time, and processes, of the parallel training records.
PARALLEL_CYCLES = 2


def _training_record(
    scenario, cycles: int, steps: int, name: str, parallel_cycles: int = 1
) -> dict[str, object]:
    """Nash-Q training on scenario 2, one cycle after the other or ``parallel_cycles`` at a
    time on as many worker processes (planner/learn/training.py): ``total_s`` from the start
    to the tables (the workers' start-up included), ``steps_per_s``, and, unless the run is
    the full one, the projection to 500 x 80."""
    from contextlib import nullcontext

    from planner.learn.training import train
    from uavtrack.train_pool import worker_batches

    a = scenario.algorithm
    t0 = time.perf_counter()
    pool = worker_batches(parallel_cycles) if parallel_cycles > 1 else nullcontext(None)
    with pool as batches:
        train(scenario, "nashq", cycles, steps, 0, a.sigma, a.gamma, a.initial_exploration,
              parallel_cycles=parallel_cycles, run_batch=batches)  # fmt: skip
    total = time.perf_counter() - t0
    params: dict[str, int] = {"cycles": cycles, "steps": steps}
    if parallel_cycles > 1:
        params.update(parallel_cycles=parallel_cycles, jobs=parallel_cycles)
    rec = _stats(name, params, [total])
    rec["total_s"] = round(total, 3)
    rec["steps_per_s"] = round(cycles * steps / total, 1)
    full = a.learning_cycles * a.learning_steps
    if cycles * steps != full:
        rec["projected_full_training_s"] = round(full / (cycles * steps) * total, 1)
    return rec


def stack_records(quick: bool) -> list[dict[str, object]]:
    """The MAVLink stack: ``stack_scenario1`` (the whole multi-process lockstep run of
    scenario 1 with the strategy policy: ``wall_s`` and per step), ``stack_scenario1_lookahead``
    (the same run with the look-ahead, the companion's default) and ``mock_50_vehicles``
    (sitl-mock alone with 50 vehicles streaming 10 Hz telemetry in real time: ``cpu_percent``
    of one core while it runs)."""
    import json
    import subprocess
    import sys
    import tempfile

    import yaml

    from uavtrack.demo import run_stack

    records: list[dict[str, object]] = []
    config = SCENARIO.with_name("scenario1.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        steps = 10 if quick else None
        for name, policy in (("stack_scenario1", "strategy"),
                             ("stack_scenario1_lookahead", "lookahead")):  # fmt: skip
            result = run_stack(config, policy, 0, Path(tmp) / name, steps=steps,
                               port_offset=7000, progress=None)
            wall = float(result["stack_wall_s"])
            rec = _stats(name, {"steps": result["steps"], "clock": "lockstep",
                                "policy": policy}, [wall / result["steps"]])  # fmt: skip
            rec["wall_s"] = round(wall, 2)
            rec["world_loop_s"] = round(float(result["wall_s"]), 2)
            records.append(rec)

        data = yaml.safe_load(config.read_text())
        base = data["uavs"][0]
        data["uavs"] = [
            {**base, "id": k + 1, "heading_deg": 0,
             "position_m": [10.0 + 23.0 * (k % 10), 10.0 + 18.0 * (k // 10)]}
            for k in range(50)
        ]  # fmt: skip
        data["mavlink"] = {"vehicle_port_base": 21000, "companion_port_base": 21100,
                           "gcs_port": 21250, "groundstation_port": 21260,
                           "groundstation_companion_port": 21270}  # fmt: skip
        cfg = Path(tmp) / "fifty.yaml"
        cfg.write_text(yaml.safe_dump(data))
        seconds = 3 if quick else 10
        subprocess.run(
            [sys.executable, "-m", "sitl_mock.cli", "--config", str(cfg), "--clock", "realtime",
             "--steps", str(seconds), "--out", str(Path(tmp) / "fifty"), "--log-level",
             "WARNING"],
            check=True, timeout=120,
        )  # fmt: skip
        fifty = json.loads((Path(tmp) / "fifty" / "result.json").read_text())
        rec = _stats("mock_50_vehicles", {"vehicles": 50, "telemetry_hz": 10, "seconds": seconds},
                     [fifty["wall_s"] / (seconds * 10)])
        rec["cpu_percent"] = round(100.0 * fifty["cpu_s"] / fifty["wall_s"], 1)
        records.append(rec)
    return records


def format_records(records: list[dict[str, object]]) -> str:
    lines = [f"{'record':<16}{'params':<28}{'p50 ms':>10}{'p99 ms':>10}"]
    for r in records:
        params = ", ".join(f"{k}={v}" for k, v in r["params"].items())  # type: ignore[union-attr]
        lines.append(f"{r['name']:<16}{params:<28}{r['p50_ms']:>10.2f}{r['p99_ms']:>10.2f}")
    return "\n".join(lines)
