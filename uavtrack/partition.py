"""`uavtrack partition`: run the strategy policy to a time and draw the MDA-Voronoi picture."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.partition.mda import mda_partition
from planner.partition.regions import coverage_holes, reachable_radius_m
from planner.sim.simulator import Simulator
from planner.sim.snapshot import Snapshot
from planner.tactics.strategy_policy import StrategyInfo, StrategyPolicy


@dataclass
class _Capture:
    """Wraps the strategy policy and keeps the snapshot and decision of one step."""

    inner: StrategyPolicy
    at_step: int
    name: str = "strategy"
    snapshot: Snapshot | None = None
    info: StrategyInfo | None = None

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.inner.reset(scenario, rng)

    def decide(self, snapshot: Snapshot) -> NDArray[np.float64]:
        out = self.inner.decide(snapshot)
        if snapshot.step == self.at_step:
            self.snapshot, self.info = snapshot, self.inner.last_info
        return out


def draw_partition(scenario: Scenario, time_s: float, seed: int, out: Path) -> dict[str, float]:
    """Fly the scenario with the strategy policy up to ``time_s``, then draw. Returns the region
    and hole areas (m²) it drew."""
    from uavtrack.plots import plot_partition

    step = int(round(time_s / scenario.time.dt_s))
    policy = _Capture(StrategyPolicy(), step)
    Simulator(scenario).run(policy, seed, steps=step + 1)
    snap, info = policy.snapshot, policy.info
    assert snap is not None and info is not None
    a = scenario.algorithm
    pm = policy.inner.planning_map(snap.world, a.d_min_m, a.grid_resolution_m)
    pos = snap.uav_positions_m()
    head = snap.uav_headings_rad()
    labels, _ = mda_partition(pm, pos, head, a.alpha_tilde, a.beta_tilde)
    dt_p = min((it.prediction_window_s for it in info.intents), default=a.dt_p_bar_s)
    radius = np.array([u.sensing_radius_m for u in snap.uavs])
    reach = np.array([reachable_radius_m(u.sensing_radius_m, dt_p, u.speed_mps) for u in snap.uavs])
    holes = coverage_holes(labels, pm.cell_x, pm.cell_y, pm.cell_area_m2, pos, radius, reach)
    paths = [(p.points_m, p.probability) for ps in info.paths.values() for p in ps]
    plot_partition(
        scenario.name,
        snap.time_s,
        pm,
        labels,
        holes.eco_mask,
        pos,
        head,
        snap.uav_ids(),
        radius,
        reach,
        [np.asarray(o.vertices_m) for o in scenario.obstacles],
        snap.track_positions_m(),
        paths,
        info.plans,
        out,
    )
    return {
        "teco_area_m2": holes.teco_area_m2,
        **{
            f"region_U{u.uav_id}_m2": float(holes.region_area_m2[i])
            for i, u in enumerate(snap.uavs)
        },
    }
