"""Eq. (2) sensing performance, line of sight, and a target hidden behind an obstacle."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.world.geometry import WorldMap
from planner.sim.metrics import run_metrics
from planner.sim.policy import Policy
from planner.world.sensing import sensed, sensing_performance
from planner.sim.simulator import Simulator


def test_eq2_values():
    uav = np.array([[0.0, 0.0]])
    pts = np.array([[0.0, 0.0], [30.0, 40.0], [65.0, 0.0], [65.01, 0.0]])
    d = sensing_performance(uav, pts, np.array([65.0]))[0]
    assert d[0] == pytest.approx(1.0)
    assert d[1] == pytest.approx(math.exp(-50.0 / 65.0))
    assert d[2] == pytest.approx(math.exp(-1.0))  # the disc's edge still senses
    assert d[3] == 0.0


def test_obstacle_blocks_line_of_sight():
    world = WorldMap(200, 100, [[(90, 40), (110, 40), (110, 60), (90, 60)]])
    uav = np.array([[70.0, 50.0]])
    behind = np.array([[130.0, 50.0]])
    beside = np.array([[130.0, 95.0]])  # passes above the box, 75 m away
    r = np.array([80.0])
    assert sensing_performance(uav, behind, r, world)[0, 0] == 0.0
    assert sensing_performance(uav, behind, r)[0, 0] == pytest.approx(math.exp(-60 / 80))
    assert sensed(uav, beside, r, world)[0, 0]


class _Hold:
    """Keeps every UAV flying straight."""

    name = "hold"

    def reset(self, scenario, rng):
        pass

    def decide(self, snapshot):
        return np.zeros(len(snapshot.uavs))


def test_target_behind_a_wall_is_never_sensed(small_mapping):
    # A long wall between a UAV flying east along y = 20 and a target running east along y = 80,
    # 60 m apart, well inside the 80 m sensing radius: every step is lost.
    m = small_mapping
    m["obstacles"] = [
        {"id": "wall", "shape": "rectangle", "center_m": [150, 50], "size_m": [296, 6]}
    ]
    m["uavs"] = [dict(m["uavs"][0], position_m=[10, 20], sensing_radius_m=80)]
    m["targets"][0].update(
        start_m=[12, 80], behaviour={"kind": "waypoints", "points_m": [[295, 80]]}
    )
    m["targets"][0]["speed"].update(base_mps=1.5, boost_min_mps=0.01, boost_max_mps=0.02)
    sc = scenario_from_mapping(m, "wall")
    policy: Policy = _Hold()
    metrics = run_metrics(Simulator(sc).run(policy, seed=3))
    assert metrics.tracking_loss == {"T1": sc.time.steps}
    assert metrics.escape_probability["T1"] == pytest.approx(1.0)
    # Without the wall the same geometry is sensed at every step.
    m["obstacles"] = []
    metrics = run_metrics(Simulator(scenario_from_mapping(m, "open")).run(_Hold(), seed=3))
    assert metrics.tracking_loss == {"T1": 0}
    assert metrics.escape_probability["T1"] == 0.0
