"""The safety layer (planner/tactics/safety.py): unsafe actions are replaced, safe ones kept, and no run
of any policy comes closer than d_min to an obstacle or another UAV."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.world.geometry import WorldMap
from planner.world.kinematics import advance_uavs
from planner.tactics.safety import SAFETY_FILTER_MARGIN_M, enforce_safety, flown_path_m
from planner.sim.simulator import build_snapshot
from uavtrack.config_io import load_scenario
from uavtrack.evaluate import evaluate

ROOT = Path(__file__).resolve().parents[1]



def _snapshot(small_mapping, poses, turn_rate_deg_s=90.0):
    for u in small_mapping["uavs"]:
        u["turn_rate_deg_s"] = turn_rate_deg_s
    sc = scenario_from_mapping(small_mapping, "small")
    return build_snapshot(sc, WorldMap.from_scenario(sc), 0, 0.0, poses, ()), sc


def test_flown_path_is_the_simulators_physics():
    pos, head = np.array([10.0, 10.0]), 0.3
    path = flown_path_m(pos, head, np.radians([45.0]), 1.5, math.radians(90), 1.0, 10)[0]
    p, h = pos[None], np.array([head])
    for k in range(20):
        p, h = advance_uavs(p, h, np.array([head + math.radians(45)]), np.array([1.5]),
                            np.array([math.radians(90)]), 0.1)  # fmt: skip
        assert path[k] == pytest.approx(p[0], abs=1e-12)


def test_action_into_an_obstacle_is_replaced(small_mapping):
    # The box spans x 140..160, y 50..70; a UAV at x 133 flying east has 2 m to spare.
    snap, sc = _snapshot(small_mapping, [(133.0, 60.0, 0.0), (20.0, 100.0, 0.0)])
    result = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert result.replaced.tolist() == [True, False]
    assert abs(result.heading_change_rad[0]) >= math.radians(45)
    path = flown_path_m(np.array([133.0, 60.0]), 0.0, result.heading_change_rad[:1], 1.5,
                        math.radians(90), 1.0, 10)[0]  # fmt: skip
    assert snap.world.obstacle_distance_m(path).min() >= sc.algorithm.d_min_m


def test_head_on_pair_is_separated(small_mapping):
    snap, sc = _snapshot(small_mapping, [(100.0, 20.0, 0.0), (109.0, 20.0, math.pi)])
    result = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert result.replaced.any()
    paths = [
        flown_path_m(np.array(p[:2]), p[2], result.heading_change_rad[j : j + 1], 1.5,
                     math.radians(90), 1.0, 10)[0]
        for j, p in enumerate([(100.0, 20.0, 0.0), (109.0, 20.0, math.pi)])
    ]  # fmt: skip
    assert np.linalg.norm(paths[0] - paths[1], axis=1).min() >= sc.algorithm.d_min_m


def test_geofence_turns_a_uav_back_into_the_arena(small_mapping):
    snap, sc = _snapshot(small_mapping, [(20.0, 118.0, math.pi / 2), (20.0, 20.0, 0.0)])
    result = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert result.replaced[0] and result.margin_m[0] >= 0.0


def test_safe_actions_are_left_alone(small_mapping):
    snap, sc = _snapshot(small_mapping, [(30.0, 30.0, 0.0), (30.0, 90.0, 0.0)])
    proposal = np.radians([30.0, -15.0])
    result = enforce_safety(snap, proposal, sc.time.substeps)
    assert not result.replaced.any()
    assert result.heading_change_rad.tolist() == proposal.tolist()
    assert (result.margin_m >= SAFETY_FILTER_MARGIN_M).all()


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seeds"), [("scenario1", range(0, 3)), ("scenario2", [1])])
def test_passive_runs_keep_d_min_now(name, seeds):
    # Flying straight at the target used to collide (min separation 0.17 m over seeds 0-19 of
    # scenario 1); with the safety layer no run comes closer than d_min.
    scenario = load_scenario(ROOT / "configs" / f"{name}.yaml")
    ev = evaluate(scenario, "passive", list(seeds), progress=None)
    d_min = scenario.algorithm.d_min_m
    for m in ev.metrics:
        assert m.min_uav_separation_m >= d_min
        assert m.min_obstacle_clearance_m >= d_min
    assert sum(m.safety_replacements for m in ev.metrics) > 0  # it had work to do
