"""The physical world of one run (planner/world/world.py): eq. (1) for the UAVs under the turn
rate, eq. (3)-(5) for the targets, eq. (3)'s observations and eq. (2)'s sensing, with its clock."""

import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.world.fusion import observe
from planner.world.geometry import WorldMap
from planner.world.world import World


def _world(mapping, seed=0):
    m = mapping
    m["uavs"][1].update(heading_deg=180, turn_rate_deg_s=45, speed_mps=2.0, sensing_radius_m=70)
    sc = scenario_from_mapping(m, "small")
    return World(sc, WorldMap.from_scenario(sc), np.random.default_rng(seed)), sc


def test_initial_state_from_the_scenario(small_mapping):
    w, sc = _world(small_mapping)
    assert w.position_m.tolist() == [[20.0, 20.0], [20.0, 100.0]]
    assert w.heading_rad.tolist() == pytest.approx([0.0, -math.pi])  # 180 deg wraps to -pi
    assert w.speed_mps.tolist() == [1.5, 2.0]
    assert w.radius_m.tolist() == [40.0, 70.0]
    assert w.turn_rate_rad_s.tolist() == [math.inf, pytest.approx(math.radians(45))]
    assert w.commanded_rad.tolist() == w.heading_rad.tolist()
    assert w.commanded_rad is not w.heading_rad
    assert w.moving.tolist() == [True, True] and w.moving.dtype == np.bool_
    assert (w.step, w.substep_index, w.time_s) == (0, 0, 0.0)
    assert (w.dt_s, w.substeps, w.physics_dt_s) == (1.0, 10, pytest.approx(0.1))
    assert len(w.movers) == 1 and w.movers[0].spec.target_id == "T1"
    assert w.target_states().tolist() == [[60.0, 60.0, 0.0, 0.0]]
    assert w.target_modes() == ("destination",)


def test_clock_counts_substeps_and_steps(small_mapping):
    w, _ = _world(small_mapping)
    w.advance()
    assert (w.step, w.substep_index) == (0, 1)
    assert w.time_s == pytest.approx(0.1)
    for _ in range(9):
        w.advance()
    assert (w.step, w.substep_index, w.time_s) == (1, 0, 1.0)
    for _ in range(13):
        w.advance()
    assert (w.step, w.substep_index) == (2, 3)
    assert w.time_s == pytest.approx(2.3)


def test_targets_get_the_world_time_of_each_substep(small_mapping):
    # The boost R of eq. (4) is drawn once per second of world time: at t = 0 (next draw 1.0),
    # and again at the sub-step that starts at t = 1.0 (next 2.0): the movers see t0 + s * dt.
    w, _ = _world(small_mapping)
    mv = w.movers[0]
    for _ in range(10):
        w.advance()
    assert mv.next_boost_draw_s == 1.0
    w.advance()
    assert mv.next_boost_draw_s == 2.0
    for _ in range(9):
        w.advance()
    assert mv.next_boost_draw_s == 2.0
    w.advance()
    assert mv.next_boost_draw_s == 3.0


def test_uavs_turn_under_their_rate_and_fly_at_their_speed(small_mapping):
    # U0 (instant turn) commanded to 90 deg flies 0.15 m north in one 0.1 s sub-step.
    # U1 (45 deg/s) from -180 deg commanded to 90 deg: the short way is -90 deg (clockwise),
    # so after 0.1 s it heads -180 - 4.5 = 175.5 deg and flies 0.2 m that way.
    w, _ = _world(small_mapping)
    w.commanded_rad = np.radians([90.0, 90.0])
    w.advance()
    assert np.degrees(w.heading_rad) == pytest.approx([90.0, 175.5], abs=1e-9)
    h = math.radians(175.5)
    assert w.position_m == pytest.approx(
        np.array([[20.0, 20.15], [20.0 + 0.2 * math.cos(h), 100.0 + 0.2 * math.sin(h)]]),
        abs=1e-12,
    )


def test_a_uav_that_does_not_move_stays_put(small_mapping):
    w, _ = _world(small_mapping)
    w.moving = np.array([True, False])
    for _ in range(10):
        w.advance()
    assert w.position_m[1].tolist() == [20.0, 100.0]
    assert w.position_m[0] == pytest.approx([21.5, 20.0], abs=1e-12)  # 1.5 m/s east for 1 s


def test_observe_every_target_from_every_station(small_mapping):
    m = small_mapping
    m["targets"].append(dict(m["targets"][0], id="T2", start_m=[250, 30]))
    w, sc = _world(m, seed=5)
    obs = w.observe()
    assert len(obs) == 2 and all(o.shape == (2, 4) for o in obs)
    # The same generator state gives the same draws, target by target, in target order.
    rng = np.random.default_rng(5)
    states = np.array([[60.0, 60.0, 0.0, 0.0], [250.0, 30.0, 0.0, 0.0]])
    assert w.target_states().tolist() == states.tolist()
    expected = [observe(s, sc.ground_stations, rng) for s in states]
    assert obs[0] == pytest.approx(expected[0], abs=0)
    assert obs[1] == pytest.approx(expected[1], abs=0)


def test_sensing_now_with_radii_and_line_of_sight(small_mapping):
    # The small map's box is 140..160 x 50..70. U0 (20, 20) r = 40; U1 (20, 100) r = 70.
    m = small_mapping
    m["targets"].append(dict(m["targets"][0], id="T2", start_m=[80, 60]))
    m["targets"].append(dict(m["targets"][0], id="T3", start_m=[175, 60]))
    m["uavs"][0]["position_m"] = [125, 60]
    w, _ = _world(m)
    d = w.sensing()
    # T1 (60, 60): 65 m from U0 > 40; from U1 hypot(40, 40) = 56.6 m <= 70 -> exp(-56.6 / 70).
    # T2 (80, 60): 45 m from U0 > 40; from U1 hypot(60, 40) = 72.1 > 70 -> 0.
    # T3 (175, 60): 50 m from U0 > 40 and behind the box anyway; far from U1.
    assert d.shape == (2, 3)
    assert d == pytest.approx(
        np.array([[0.0, 0.0, 0.0], [math.exp(-math.hypot(40, 40) / 70), 0.0, 0.0]]), abs=1e-12
    )
    # Now U0 with a 60 m radius: T2 at 45 m is sensed, T3 at 50 m is behind the box.
    w.radius_m = np.array([60.0, 70.0])
    d = w.sensing()
    assert d[0] == pytest.approx([0.0, math.exp(-45 / 60), 0.0], abs=1e-12)


def test_clock_and_target_time_with_a_step_that_is_not_one_second(small_mapping):
    # dt = 1.5 s at 10 Hz: 15 sub-steps of 0.1 s. The movers get t = 1.5 k + 0.1 s, so the
    # once-a-second boost draws happen at t = 0, 1.0 (sub-step 10 of step 0) and 2.0 (sub-step
    # 5 of step 1): next draw time 1.0 after advances 1-10, 2.0 after 11-20, 3.0 after 21-30.
    small_mapping["time"]["dt_s"] = 1.5
    w, _ = _world(small_mapping)
    assert (w.substeps, w.physics_dt_s) == (15, pytest.approx(0.1))
    mv = w.movers[0]
    seen = []
    for n in range(1, 31):
        w.advance()
        seen.append(mv.next_boost_draw_s)
        if n == 15:
            assert (w.step, w.substep_index, w.time_s) == (1, 0, 1.5)
        if n == 16:
            assert w.time_s == pytest.approx(1.6)
    assert seen == [1.0] * 10 + [2.0] * 10 + [3.0] * 10
    assert (w.step, w.substep_index, w.time_s) == (2, 0, 3.0)
