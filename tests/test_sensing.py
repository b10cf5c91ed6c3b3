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


def test_target_behind_a_wall_is_never_sensed(small_mapping, constant_policy):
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
    policy: Policy = constant_policy(0.0)  # every UAV flies straight on
    metrics = run_metrics(Simulator(sc).run(policy, seed=3))
    assert metrics.tracking_loss == {"T1": sc.time.steps}
    assert metrics.escape_probability["T1"] == pytest.approx(1.0)
    # Without the wall the same geometry is sensed at every step.
    m["obstacles"] = []
    metrics = run_metrics(Simulator(scenario_from_mapping(m, "open")).run(constant_policy(0.0), seed=3))
    assert metrics.tracking_loss == {"T1": 0}
    assert metrics.escape_probability["T1"] == 0.0


def _two_uavs():
    """U0 at (0, 0) with r = 30 m, U1 at (100, 0) with r = 60 m, and five points."""
    uavs = np.array([[0.0, 0.0], [100.0, 0.0]])
    radii = np.array([30.0, 60.0])
    pts = np.array(
        [
            [20.0, 0.0],  # 20 m from U0 (inside 30), 80 m from U1 (outside 60)
            [50.0, 0.0],  # 50 m from both: outside U0's 30, inside U1's 60
            [100.0, 59.99],  # 59.99 m from U1: just inside its disc
            [100.0, 60.01],  # 60.01 m from U1: just outside; ~117 m from U0
            [0.0, -30.01],  # 30.01 m from U0: just outside its disc
        ]
    )
    return uavs, pts, radii


def test_eq2_each_uav_uses_its_own_radius():
    # Eq. (2) per UAV: D = exp(-d / r_i) for d <= r_i, else 0, with r_i the UAV's own radius.
    uavs, pts, radii = _two_uavs()
    d = sensing_performance(uavs, pts, radii)
    assert d.shape == (2, 5)
    expected = np.array(
        [
            [math.exp(-20 / 30), 0.0, 0.0, 0.0, 0.0],
            [0.0, math.exp(-50 / 60), math.exp(-59.99 / 60), 0.0, 0.0],
        ]
    )
    assert d == pytest.approx(expected, abs=1e-12)


def test_sensed_is_false_outside_every_disc_and_true_inside():
    uavs, pts, radii = _two_uavs()
    s = sensed(uavs, pts, radii)
    assert s.dtype == np.bool_
    assert s.tolist() == [
        [True, False, False, False, False],
        [False, True, True, False, False],
    ]


def test_sensed_is_false_at_the_far_side_and_true_at_the_edge():
    # d = r exactly is sensed (eq. 2's closed interval [0, r]); d = r + 1e-6 is not.
    uav = np.array([[10.0, 10.0]])
    pts = np.array([[10.0, 50.0], [10.0, 50.000001], [10.0, 10.0]])
    assert sensed(uav, pts, np.array([40.0])).tolist() == [[True, False, True]]


def _wall_world():
    # A 20 m x 20 m box centred on (50, 50).
    return WorldMap(200, 100, [[(40, 40), (60, 40), (60, 60), (40, 60)]])


def test_sensed_with_a_world_is_false_behind_an_obstacle():
    # Sect. 2.2: "behind the obstacle, there is no sensing". U0 at (20, 50) looks at (80, 50)
    # through the box: blocked. U1 at (80, 80) sees (80, 50) 30 m below it in the open.
    world = _wall_world()
    uavs = np.array([[20.0, 50.0], [80.0, 80.0]])
    pts = np.array([[80.0, 50.0], [20.0, 80.0]])
    radii = np.array([70.0, 70.0])
    # U0 -> (20, 80): 30 m, clear; U1 -> (20, 80): 60 m along y = 80, clear (box top is y = 60).
    assert sensed(uavs, pts, radii).tolist() == [[True, True], [True, True]]
    assert sensed(uavs, pts, radii, world).tolist() == [[False, True], [True, True]]
    d = sensing_performance(uavs, pts, radii, world)
    assert d == pytest.approx(
        np.array(
            [
                [0.0, math.exp(-30 / 70)],
                [math.exp(-30 / 70), math.exp(-60 / 70)],
            ]
        ),
        abs=1e-12,
    )


def test_line_of_sight_blocks_only_the_blocked_pairs():
    # Two UAVs, two points; each UAV has one blocked and one clear pair, so a mix-up of the
    # UAV and point indices of the blocked pairs shows.
    world = _wall_world()
    uavs = np.array([[20.0, 50.0], [50.0, 90.0]])
    pts = np.array([[80.0, 50.0], [50.0, 10.0]])
    radii = np.array([90.0, 90.0])
    # U0 -> (80, 50): through the box (blocked). U0 -> (50, 10): from (20, 50) to (50, 10)
    # passes x = 40 at y = 23.3, below the box: clear, d = 50.
    # U1 -> (80, 50): from (50, 90) to (80, 50) passes y = 60 at x = 72.5 > 60: clear, d = 50.
    # U1 -> (50, 10): straight down through the box (blocked).
    d = sensing_performance(uavs, pts, radii, world)
    assert d == pytest.approx(
        np.array([[0.0, math.exp(-50 / 90)], [math.exp(-50 / 90), 0.0]]), abs=1e-12
    )


def test_world_without_obstacles_changes_nothing():
    uavs, pts, radii = _two_uavs()
    open_world = WorldMap(200, 100, [])
    assert sensing_performance(uavs, pts, radii, open_world) == pytest.approx(
        sensing_performance(uavs, pts, radii), abs=0
    )
    # Out of range and blocked at once: still 0 (nothing to look up).
    world = _wall_world()
    far = sensing_performance(np.array([[0.0, 50.0]]), np.array([[100.0, 50.0]]), [30.0], world)
    assert far.tolist() == [[0.0]]
