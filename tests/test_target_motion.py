"""Eq. (3)-(5): target speed model, transition matrix, and behaviours."""

import math
from pathlib import Path

import numpy as np
import pytest

from planner.config import SpeedModel, scenario_from_mapping
from planner.world.geometry import WorldMap
from planner.world.target_motion import TargetMover, target_speed_mps, transition_matrix
from uavtrack.config_io import load_scenario

ROOT = Path(__file__).resolve().parents[1]

MODEL = SpeedModel(
    base_mps=1.5, boost_min_mps=1.0, boost_max_mps=2.0, uav_scale_m=65, cover_scale_m=20
)


def test_eq4_eq5_normalised_speed_hand_values():
    # d_uav = 65 (one scale), d_obs = 10 (half the cover scale): 1.5 + 1.0 * exp(-0.5).
    assert target_speed_mps(MODEL, 65.0, 10.0, 1.0) == pytest.approx(1.5 + math.exp(-0.5))
    # Cover farther than delta counts as delta: 1.5 + 2 exp(-1).
    assert target_speed_mps(MODEL, 65.0, 80.0, 2.0) == pytest.approx(1.5 + 2 * math.exp(-1.0))
    # Touching an obstacle: full boost whatever the UAVs do.
    assert target_speed_mps(MODEL, 500.0, 0.0, 1.7) == pytest.approx(3.2)
    # Closer UAV -> faster; always faster than V.
    assert (
        target_speed_mps(MODEL, 10.0, 20.0, 1.0) > target_speed_mps(MODEL, 100.0, 20.0, 1.0) > 1.5
    )


def test_eq3_transition_matrix():
    g = transition_matrix(0.1)
    assert g @ np.array([1.0, 2.0, 3.0, -4.0]) == pytest.approx([1.3, 1.6, 3.0, -4.0])


def test_waypoint_target_reaches_its_points_without_noise(small_mapping):
    m = small_mapping
    m["obstacles"] = []
    m["targets"][0]["behaviour"] = {"kind": "waypoints", "points_m": [[100, 60], [100, 100]]}
    sc = scenario_from_mapping(m, "wp")
    mover = TargetMover(sc.targets[0], WorldMap.from_scenario(sc))
    rng = np.random.default_rng(0)
    far = np.array([[0.0, 0.0]])
    visited_first = False
    for k in range(400):
        st = mover.step(k * 0.1, 0.1, far, rng)
        visited_first |= bool(np.linalg.norm(st.position_m - [100, 60]) < 7)
    assert visited_first
    assert np.linalg.norm(mover.state.position_m - [100, 100]) < 7 or mover.point_index == 2


@pytest.mark.parametrize("config", ["scenario1.yaml", "scenario2.yaml"])
def test_targets_stay_out_of_obstacles_in_arena_and_faster_than_uavs(config):
    sc = load_scenario(ROOT / "configs" / config)
    world = WorldMap.from_scenario(sc)
    movers = [TargetMover(t, world) for t in sc.targets]
    rng = np.random.default_rng(11)
    uavs = np.array([u.position_m for u in sc.uavs], dtype=float)
    v_uav = max(u.speed_mps for u in sc.uavs)
    for k in range(1500):
        for mv in movers:
            st = mover_state = mv.step(k * 0.1, 0.1, uavs, rng)
            assert not world.inside_obstacle(st.position_m[None])[0]
            assert world.inside_arena(st.position_m[None])[0]
            assert mover_state.speed_mps > v_uav
        # The UAVs chase the first target slowly, so the targets feel a pursuer.
        aim = movers[0].state.position_m - uavs
        uavs = uavs + 0.1 * v_uav * aim / np.linalg.norm(aim, axis=1, keepdims=True)


def test_evasive_target_seeks_cover_from_a_close_uav():
    sc = load_scenario(ROOT / "configs" / "scenario1.yaml")
    world = WorldMap.from_scenario(sc)
    mover = TargetMover(sc.targets[0], world)
    rng = np.random.default_rng(0)
    mover.state.position_m = np.array([125.0, 268.0])  # just north of the oval
    uav = np.array([[125.0, 330.0]])  # a UAV further north sees it
    mover.step(0.0, 0.1, uav, rng)
    assert mover.mode == "cover"


def _open_evasive(mapping, drop_key: bool):
    """The small scenario with no obstacles at all (key empty or left out) and an evasive target
    whose one destination lies 10 m ahead, so it is used up within the first seconds."""
    m = mapping
    if drop_key:
        del m["obstacles"]
    else:
        m["obstacles"] = []
    m["targets"][0]["behaviour"] = {
        "kind": "evasive",
        "points_m": [[70, 60]],
        "decoy_rate_hz": 0.0,
    }
    return scenario_from_mapping(m, "open")


@pytest.mark.parametrize("drop_key", [False, True])
def test_evasive_target_in_the_open_flees_the_nearest_uav(small_mapping, drop_key):
    sc = _open_evasive(small_mapping, drop_key)
    assert sc.obstacles == ()
    mover = TargetMover(sc.targets[0], WorldMap.from_scenario(sc))
    rng = np.random.default_rng(0)
    uav = np.array([[50.0, 50.0]])  # south-west of the target, within cover range
    for k in range(80):
        mover.step(k * 0.1, 0.1, uav, rng)
    # Destination reached, no cover anywhere: it runs straight away from the UAV (north-east).
    assert mover.point_index == 1
    assert mover.mode == "flee"
    away = mover.state.position_m - uav[0]
    expected = math.atan2(away[1], away[0])
    assert abs(math.remainder(mover.state.heading_rad - expected, 2 * math.pi)) < math.radians(2)


def test_evasive_target_in_the_open_makes_decoy_turns(small_mapping):
    m = small_mapping
    m["obstacles"] = []
    m["targets"][0]["behaviour"] = {
        "kind": "evasive",
        "points_m": [[280, 60]],
        "decoy_rate_hz": 1.0,
        "decoy_turn_deg": [40, 40],
    }
    sc = scenario_from_mapping(m, "open")
    mover = TargetMover(sc.targets[0], WorldMap.from_scenario(sc))
    rng = np.random.default_rng(3)
    offsets = set()
    for k in range(50):
        mover.step(k * 0.1, 0.1, np.array([[20.0, 20.0]]), rng)
        offsets.add(round(math.degrees(mover.decoy_offset_rad)))
    # Every decoy turn is exactly ±40° (the configured [40, 40]); at 1 Hz some happen in 5 s.
    assert offsets - {0} and offsets <= {0, 40, -40}
