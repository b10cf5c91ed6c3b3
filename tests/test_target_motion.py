"""Eq. (3)-(5): target speed model, transition matrix, and behaviours."""

import math
from pathlib import Path

import numpy as np
import pytest

from planner.config import Behaviour, SpeedModel, TargetSpec, scenario_from_mapping
from planner.world.geometry import WorldMap
from planner.world.target_motion import (
    TargetMover,
    _norm,
    _unit,
    target_speed_mps,
    transition_matrix,
)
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
    points = [np.array([100.0, 60.0]), np.array([100.0, 100.0])]
    reached_at, held = [], []
    prev_before = mover.state.position_m.copy()
    for k in range(400):
        before, index = mover.state.position_m.copy(), mover.point_index
        st = mover.step(k * 0.1, 0.1, far, rng)
        if mover.point_index != index:
            # A point counts as reached from the position at the start of the step, within
            # ARRIVAL_RADIUS_M = 6 m, and not before (the previous step started farther out).
            assert mover.point_index == index + 1
            assert np.linalg.norm(before - points[index]) <= 6.0
            assert np.linalg.norm(prev_before - points[index]) > 6.0
            reached_at.append(k)
        elif mover.point_index == 2:
            # Both used up: it holds its course (the heading it had), in a straight line.
            assert mover.mode == "hold-course"
            held.append(st.heading_rad)
        prev_before = before
    assert len(reached_at) == 2
    # (For the next 4 s: later the arena's north edge makes it steer.)
    assert len(held) > 40 and max(held[:40]) - min(held[:40]) < 1e-12
    # 40 m at a bit more than 2 m/s: the first point after ~16 s, the second ~17 s later.
    assert 140 < reached_at[0] < 180 and 300 < reached_at[1] < 350


@pytest.mark.slow  # 1500 steps of a whole scenario's targets: several seconds each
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


# ---------------------------------------------------------------- hand-built movers

BOX = [(40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0)]  # centre (50, 50), 20 m x 20 m


def _spec(kind="waypoints", points=((100.0, 60.0),), start=(30.0, 50.0), heading_deg=0.0,
          speed=None, noise=0.0, **behaviour):
    beh = dict(
        kind=kind,
        points_m=tuple(tuple(p) for p in points),
        loop=False,
        cover_range_m=80.0,
        decoy_rate_hz=0.0,
        decoy_turn_deg=(30.0, 70.0),
        decoy_duration_s=3.0,
        max_turn_rate_deg_s=120.0,
        cover_max_s=8.0,
        cover_cooldown_s=12.0,
    )
    beh.update(behaviour)
    return TargetSpec(
        target_id="T",
        start_m=tuple(start),
        heading_deg=heading_deg,
        speed=speed or MODEL,
        behaviour=Behaviour(**beh),
        process_noise_mps2=noise,
    )  # fmt: skip


def _mover(spec, obstacles=(), width=200.0, height=100.0):
    return TargetMover(spec, WorldMap(width, height, list(obstacles)))


NO_UAVS = np.zeros((0, 2))


def test_transition_matrix_by_hand():
    # Gamma of eq. (3) with dt = 0.5 s.
    assert transition_matrix(0.5).tolist() == [
        [1.0, 0.0, 0.5, 0.0],
        [0.0, 1.0, 0.0, 0.5],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]


def test_eq4_eq5_cover_factor_below_and_at_the_cap():
    # d_obs = 10 m of L_cover = 20 m: exponent (20 / 65) * 0.5.
    assert target_speed_mps(MODEL, 20.0, 10.0, 1.0) == pytest.approx(
        1.5 + math.exp(-(20 / 65) * 0.5), abs=1e-12
    )
    # d_obs = L_cover and 2 L_cover: the factor is 1 either way.
    assert target_speed_mps(MODEL, 20.0, 20.0, 1.0) == pytest.approx(1.5 + math.exp(-20 / 65))
    assert target_speed_mps(MODEL, 20.0, 40.0, 1.0) == pytest.approx(1.5 + math.exp(-20 / 65))
    # No UAV at all (inf): the speed is V.
    assert target_speed_mps(MODEL, math.inf, 10.0, 2.0) == 1.5


def test_mover_starts_from_its_spec():
    mv = _mover(_spec(start=(12.0, 34.0), heading_deg=90.0))
    st = mv.state
    assert st.position_m.tolist() == [12.0, 34.0]
    assert st.velocity_mps.tolist() == [0.0, 0.0]
    assert st.heading_rad == pytest.approx(math.pi / 2)
    assert st.speed_mps == 1.5
    assert mv.point_index == 0
    assert mv.boost_mps == 1.0
    assert mv.next_boost_draw_s == 0.0
    assert mv.decoy_offset_rad == 0.0
    assert mv.avoid_side == 0.0
    assert mv.mode == "destination"
    assert mv.cover_since_s is None and mv.cover_ready_s == 0.0


def test_waypoint_arrival_radius_is_inclusive():
    # A waypoint counts as reached at ARRIVAL_RADIUS_M = 6 m exactly, not at 6.01 m.
    mv = _mover(_spec(points=((100.0, 60.0), (100.0, 100.0))))
    mv.state.position_m = np.array([93.99, 60.0])
    assert mv._goal_heading(NO_UAVS, 0.0) == pytest.approx(0.0)
    assert mv.point_index == 0
    mv.state.position_m = np.array([94.0, 60.0])
    assert mv._goal_heading(NO_UAVS, 0.0) == pytest.approx(math.atan2(40.0, 6.0))
    assert mv.point_index == 1 and mv.mode == "destination"


def test_last_waypoint_holds_course_or_loops():
    pts = ((100.0, 60.0), (100.0, 100.0))
    mv = _mover(_spec(points=pts))
    mv.point_index = 1
    mv.state.position_m = np.array([100.0, 95.0])
    mv.state.heading_rad = 1.234
    assert mv._goal_heading(NO_UAVS, 0.0) == 1.234  # holds its current heading
    assert mv.point_index == 2 and mv.mode == "hold-course"
    looping = _mover(_spec(points=pts, loop=True))
    looping.point_index = 1
    looping.state.position_m = np.array([100.0, 95.0])
    # Back to the first point, (100, 60), straight south.
    assert looping._goal_heading(NO_UAVS, 0.0) == pytest.approx(-math.pi / 2)
    assert looping.point_index == 0 and looping.mode == "destination"


def test_looping_waypoints_all_within_reach_stop_after_one_wrap():
    # Both points within 6 m: index 0 -> 1 -> wraps to 0 and stops there (no endless loop).
    mv = _mover(_spec(points=((100.0, 60.0), (102.0, 60.0)), loop=True))
    mv.state.position_m = np.array([101.0, 60.0])
    assert mv._goal_heading(NO_UAVS, 0.0) == pytest.approx(math.pi)  # toward (100, 60)
    assert mv.point_index == 0


def test_evasive_flees_the_nearest_of_several_uavs():
    mv = _mover(_spec(kind="evasive", points=()))
    mv.state.position_m = np.array([100.0, 50.0])
    uavs = np.array([[100.0, 90.0], [96.0, 47.0], [130.0, 50.0]])  # nearest: 5 m south-west
    assert mv._goal_heading(uavs, 0.0) == pytest.approx(math.atan2(3.0, 4.0))
    assert mv.mode == "flee"
    # Without UAVs an evasive target with no destination left holds its course.
    mv.state.heading_rad = -0.5
    assert mv._goal_heading(NO_UAVS, 0.0) == -0.5 and mv.mode == "hold-course"


def _cover_mover(**behaviour):
    # The box centred on (50, 50); a UAV 50 m north of its centre at (50, 100) sees the target at
    # (30, 70) (above the box's top-left corner); destination far south-east at (90, 10).
    spec = _spec(kind="evasive", points=((90.0, 10.0),), start=(30.0, 70.0), **behaviour)
    return _mover(spec, [BOX], width=200.0, height=120.0)


UAV_NORTH = np.array([[50.0, 100.0]])
# Hiding point: centre + (away from the UAV, unit) * (half the box diagonal + 3 * 2 m clearance).
HIDE = np.array([50.0, 50.0 - (0.5 * math.hypot(20, 20) + 6.0)])


def test_hiding_point_by_hand():
    mv = _cover_mover()
    assert mv._hiding_point(UAV_NORTH[0]) == pytest.approx(HIDE, abs=1e-12)
    # From a UAV to the west at (0, 50) the point is east of the box.
    assert mv._hiding_point(np.array([0.0, 50.0])) == pytest.approx(
        [50.0 + 0.5 * math.hypot(20, 20) + 6.0, 50.0], abs=1e-12
    )
    # A UAV exactly over the centroid gives no direction: no hiding point.
    assert mv._hiding_point(np.array([50.0, 50.0])) is None


def test_hiding_point_is_kept_inside_the_arena():
    # Box near the south-west corner: the point behind it (seen from the north-east) would be
    # outside; it is clamped to 2 * clearance = 4 m from the edges.
    corner_box = [(5.0, 5.0), (15.0, 5.0), (15.0, 15.0), (5.0, 15.0)]
    spec = _spec(kind="evasive", points=((90.0, 10.0),), start=(20.0, 20.0))
    mv = _mover(spec, [corner_box], width=100.0, height=50.0)
    assert mv._hiding_point(np.array([60.0, 50.0])) == pytest.approx([4.0, 4.0], abs=1e-12)
    # ... and from the south-west, behind the box toward (96, 46) at most: unclamped here.
    p = mv._hiding_point(np.array([0.0, 0.0]))
    reach = 0.5 * math.hypot(10, 10) + 6.0
    assert p == pytest.approx([10.0 + reach / math.sqrt(2), 10.0 + reach / math.sqrt(2)])
    # Far side clamps: a box by the north-east corner seen from the south-west.
    ne_box = [(85.0, 35.0), (95.0, 35.0), (95.0, 45.0), (85.0, 45.0)]
    mv = _mover(_spec(kind="evasive", start=(80.0, 30.0)), [ne_box], width=100.0, height=50.0)
    assert mv._hiding_point(np.array([40.0, 0.0])) == pytest.approx([96.0, 46.0], abs=1e-12)


def test_no_hiding_point_when_the_obstacle_is_beyond_cover_range():
    mv = _cover_mover(cover_range_m=20.0)
    # The target at (30, 70) is hypot(10, 10) = 14.1 m from the box's corner: within 20 m.
    assert mv._hiding_point(UAV_NORTH[0]) is not None
    mv.state.position_m = np.array([30.0, 85.0])  # hypot(10, 25) = 26.9 m from it
    assert mv._hiding_point(UAV_NORTH[0]) is None
    assert _mover(_spec(kind="evasive"))._hiding_point(UAV_NORTH[0]) is None  # no obstacles


def test_cover_dash_heads_for_the_hiding_point():
    mv = _cover_mover()
    h = mv._goal_heading(UAV_NORTH, 0.0)
    d = HIDE - np.array([30.0, 70.0])
    assert mv.mode == "cover"
    assert h == pytest.approx(math.atan2(d[1], d[0]), abs=1e-12)
    assert mv.cover_since_s == 0.0


def test_cover_lasts_cover_max_then_cools_down():
    mv = _cover_mover()
    for t in (0.0, 4.0, 8.0):  # a dash lasts cover_max_s = 8 s, inclusive
        mv._goal_heading(UAV_NORTH, t)
        assert mv.mode == "cover", t
    assert mv.cover_since_s == 0.0
    mv._goal_heading(UAV_NORTH, 8.5)
    assert mv.mode == "destination"
    assert mv.cover_since_s is None
    assert mv.cover_ready_s == pytest.approx(8.5 + 12.0)
    mv._goal_heading(UAV_NORTH, 20.4)  # still cooling down
    assert mv.mode == "destination"
    mv._goal_heading(UAV_NORTH, 20.5)  # ready again: a new dash starts
    assert mv.mode == "cover" and mv.cover_since_s == 20.5


def test_leaving_cover_starts_the_cooldown():
    mv = _cover_mover()
    mv._goal_heading(UAV_NORTH, 1.0)
    assert mv.mode == "cover"
    # The UAV moves out of cover range (80 m): the dash ends at once, cooldown from now.
    far = np.array([[195.0, 115.0]])
    mv._goal_heading(far, 2.0)
    assert mv.mode == "destination"
    assert mv.cover_since_s is None and mv.cover_ready_s == pytest.approx(14.0)


def test_no_cover_when_the_uav_is_out_of_range_or_cannot_see():
    mv = _cover_mover(cover_range_m=40.0)
    # UAV 30 m north of the target: within 40 m, sees it -> cover.
    mv._goal_heading(np.array([[30.0, 100.0]]), 0.0)
    assert mv.mode == "cover"
    mv = _cover_mover(cover_range_m=40.0)
    mv._goal_heading(np.array([[30.0, 110.01]]), 0.0)  # 40.01 m away: out of range
    assert mv.mode == "destination"
    mv = _cover_mover(cover_range_m=40.0)
    mv._goal_heading(np.array([[30.0, 110.0]]), 0.0)  # exactly 40 m: in range
    assert mv.mode == "cover"
    # A UAV behind the box (south-east of it) does not see the target: no cover dash.
    mv = _cover_mover()
    mv._goal_heading(np.array([[70.0, 30.0]]), 0.0)
    assert mv.mode == "destination"


def test_no_cover_when_it_lies_against_the_way_to_the_destination():
    # Destination due north at (30, 110): the hiding point (50, 29.9) is 153 deg away from it
    # (cos < -0.5), so the target keeps to its destination.
    spec = _spec(kind="evasive", points=((30.0, 110.0),), start=(30.0, 70.0))
    mv = _mover(spec, [BOX], width=200.0, height=120.0)
    mv._goal_heading(np.array([[60.0, 90.0]]), 0.0)
    assert mv.mode == "destination"


def test_steer_keeps_a_clear_desired_heading():
    mv = _mover(_spec())
    assert mv._steer(0.3, 10.0) == pytest.approx(0.3)
    assert mv.avoid_side == 0.0


def test_steer_round_an_obstacle_by_hand():
    # At (30, 50) facing the box 10 m east, look-ahead 10 m: the end must keep 2 m from the box.
    # +-10..30 deg ends are within 2 m of the box's left side (x = 40); 40 deg first clears:
    # end (37.66, 56.43) is 2.34 m from it. +40 is tried before -40.
    mv = _mover(_spec(), [BOX])
    assert math.degrees(mv._steer(0.0, 10.0)) == pytest.approx(40.0)
    assert mv.avoid_side == 1.0
    # Having chosen a side, it keeps it: the right side is now tried first... set it to -1.
    mv.avoid_side = -1.0
    assert math.degrees(mv._steer(0.0, 10.0)) == pytest.approx(-40.0)
    assert mv.avoid_side == -1.0
    # A clear desired heading resets the side.
    assert mv._steer(math.pi, 10.0) == pytest.approx(-math.pi)
    assert mv.avoid_side == 0.0


def test_steer_keeps_the_arena_margin():
    # At (10, 50) facing west, look-ahead 10 m: the end must stay at x >= 2 m, so
    # 10 + 10 cos(theta) >= 2 -> the first clear candidate is 180 + 40 = 220 deg = -140 deg.
    mv = _mover(_spec(start=(10.0, 50.0)))
    assert math.degrees(mv._steer(math.pi, 10.0)) == pytest.approx(-140.0)
    assert mv.avoid_side == 1.0


def test_steer_with_nowhere_to_go_turns_round():
    # A 5 m x 5 m arena: every 10 m look-ahead leaves it; the answer is desired + pi.
    mv = _mover(_spec(start=(2.5, 2.5)), width=5.0, height=5.0)
    assert mv._steer(0.5, 10.0) == pytest.approx(0.5 - math.pi)


def test_step_by_hand_boost_turn_rate_and_eq3():
    # One 0.1 s step from (30, 50), heading 0, toward (30, 100) due north, one UAV 40 m south.
    # R is the first uniform draw in [1, 2]; the heading turns at most 120 deg/s * 0.1 s = 12 deg.
    spec = _spec(points=((30.0, 100.0),), heading_deg=0.0)
    mv = _mover(spec)
    uav = np.array([[30.0, 10.0]])
    st = mv.step(0.0, 0.1, uav, np.random.default_rng(3))
    boost = np.random.default_rng(3).uniform(1.0, 2.0)
    assert mv.boost_mps == pytest.approx(boost, abs=0)
    assert mv.next_boost_draw_s == 1.0
    speed = 1.5 + boost * math.exp(-(40.0 / 65.0))  # no obstacle: cover factor 1
    assert st.speed_mps == pytest.approx(speed, abs=1e-12)
    assert math.degrees(st.heading_rad) == pytest.approx(12.0)
    twelve = math.radians(12.0)
    v = speed * np.array([math.cos(twelve), math.sin(twelve)])
    assert st.velocity_mps == pytest.approx(v, abs=1e-12)
    assert st.position_m == pytest.approx(np.array([30.0, 50.0]) + 0.1 * v, abs=1e-12)
    assert mv.state is st


def test_step_draws_the_boost_once_per_second_of_world_time():
    mv = _mover(_spec())
    rng = np.random.default_rng(0)
    mv.step(0.0, 0.1, NO_UAVS, rng)
    first = mv.boost_mps
    mv.step(0.9, 0.1, NO_UAVS, rng)
    assert mv.boost_mps == first and mv.next_boost_draw_s == 1.0
    mv.step(1.0, 0.1, NO_UAVS, rng)
    assert mv.boost_mps != first and mv.next_boost_draw_s == 2.0
    mv.step(3.7, 0.1, NO_UAVS, rng)
    assert mv.next_boost_draw_s == 4.0


def test_step_process_noise_on_the_velocity():
    # Eq. (3)'s omega_X: velocity noise of sigma = process_noise * dt, after the boost draw.
    # No UAVs: speed V = 1.5 exactly; heading 0 toward (100, 50).
    spec = _spec(points=((100.0, 50.0),), noise=2.0)
    mv = _mover(spec)
    st = mv.step(0.0, 0.5, NO_UAVS, np.random.default_rng(6))
    rng = np.random.default_rng(6)
    rng.uniform(1.0, 2.0)
    noise = rng.normal(0.0, 2.0 * 0.5, size=2)
    v = np.array([1.5, 0.0]) + noise
    assert st.speed_mps == 1.5
    assert st.velocity_mps == pytest.approx(v, abs=1e-12)
    assert st.position_m == pytest.approx(np.array([30.0, 50.0]) + 0.5 * v, abs=1e-12)


def test_step_decoy_turn_by_hand():
    # Decoy rate 50 Hz over 0.1 s: p = 1 - exp(-5) = 0.993; the draws after the boost are
    # u < p (a turn), side (u < 0.5: left), and the size in [40, 60] deg.
    spec = _spec(points=((100.0, 50.0),), decoy_rate_hz=50.0, decoy_turn_deg=(40.0, 60.0),
                 max_turn_rate_deg_s=3600.0)  # fmt: skip
    seed = 1
    rng = np.random.default_rng(seed)
    rng.uniform(1.0, 2.0)
    fire = rng.random() < 1.0 - math.exp(-5.0)
    side = 1.0 if rng.random() < 0.5 else -1.0
    size = rng.uniform(40.0, 60.0)
    assert fire
    mv = _mover(spec)
    st = mv.step(2.0, 0.1, NO_UAVS, np.random.default_rng(seed))
    assert mv.decoy_offset_rad == pytest.approx(side * math.radians(size), abs=1e-12)
    assert mv.decoy_until_s == pytest.approx(2.0 + 3.0)
    # With a 360 deg/step turn rate the heading is the decoy heading itself.
    assert st.heading_rad == pytest.approx(side * math.radians(size), abs=1e-12)
    # During the decoy no new draw happens; after it the offset is cleared (and maybe redrawn).
    mv.step(4.9, 0.1, NO_UAVS, np.random.default_rng(99))
    assert mv.decoy_offset_rad == pytest.approx(side * math.radians(size), abs=1e-12)


def test_step_without_decoys_draws_nothing_more():
    # decoy_rate_hz = 0: the draws are the boost and the (here zero) velocity noise only, so
    # the generator is left exactly one uniform and two normals further on.
    mv = _mover(_spec())
    rng = np.random.default_rng(4)
    mv.step(0.0, 0.1, NO_UAVS, rng)
    ref = np.random.default_rng(4)
    ref.uniform(1.0, 2.0)
    ref.normal(0.0, 0.0, size=2)
    assert rng.random() == ref.random()
    assert mv.decoy_offset_rad == 0.0


def test_step_lookahead_grows_with_speed():
    # A fast target (5 m/s: look-ahead 3 * 5 = 15 m > 10 m) sees the box 12 m ahead and steers;
    # a slow one (1.5 m/s: look-ahead 10 m) does not yet.
    fast = SpeedModel(5.0, 0.0, 0.0, 65.0, 20.0)
    slow = SpeedModel(1.5, 0.0, 0.0, 65.0, 20.0)
    for model, steers in ((fast, True), (slow, False)):
        spec = _spec(points=((100.0, 50.0),), start=(28.0, 50.0), speed=model,
                     max_turn_rate_deg_s=3600.0)  # fmt: skip
        mv = _mover(spec, [BOX])
        st = mv.step(0.0, 0.01, NO_UAVS, np.random.default_rng(0))
        assert (abs(st.heading_rad) > 0.1) == steers, model


def test_step_blocked_heading_steps_along_the_steered_one():
    # 0.2 m from the box and facing it, turning at most 1 deg/s: the lagging heading would put the
    # target inside the box, so it steps along the steered heading instead.
    spec = _spec(points=((100.0, 50.0),), start=(39.8, 50.0), max_turn_rate_deg_s=1.0)
    mv = _mover(spec, [BOX])
    st = mv.step(0.0, 1.0, NO_UAVS, np.random.default_rng(0))
    chosen = _mover(spec, [BOX])._steer(0.0, 10.0)
    assert abs(chosen) > math.radians(45)
    assert st.heading_rad == pytest.approx(math.radians(1.0) * np.sign(chosen))
    v = 1.5 * np.array([math.cos(chosen), math.sin(chosen)])
    assert st.velocity_mps == pytest.approx(v, abs=1e-12)
    assert st.position_m == pytest.approx(np.array([39.8, 50.0]) + v, abs=1e-12)


def test_step_fully_blocked_stays_put():
    # A 3 m x 3 m arena and 1.5 m/s for 1 s from its middle: both the heading and the steered
    # heading (turned round) lead out of the arena, so the target stays put with zero velocity.
    spec = _spec(points=((100.0, 1.5),), start=(1.5, 1.5), max_turn_rate_deg_s=1.0)
    mv = _mover(spec, width=3.0, height=3.0)
    st = mv.step(0.0, 1.1, NO_UAVS, np.random.default_rng(0))
    assert st.position_m.tolist() == [1.5, 1.5]
    assert st.velocity_mps.tolist() == [0.0, 0.0]
    assert st.speed_mps == 1.5


def test_hiding_point_behind_the_nearest_of_two_obstacles():
    # Two boxes; the target at (150, 50) is nearest the second one (centre (150, 80), 20 m off),
    # so the point lies behind that one as seen from a UAV to its south at (150, 20).
    second = [(140.0, 70.0), (160.0, 70.0), (160.0, 90.0), (140.0, 90.0)]
    spec = _spec(kind="evasive", start=(150.0, 60.0 - 10.0))
    mv = _mover(spec, [BOX, second], width=200.0, height=120.0)
    reach = 0.5 * math.hypot(20, 20) + 6.0
    assert mv._hiding_point(np.array([150.0, 20.0])) == pytest.approx([150.0, 80.0 + reach])


def test_hiding_point_cover_range_is_inclusive():
    # The target at (20, 50) is exactly 20 m from the box's left side x = 40.
    mv = _cover_mover(cover_range_m=20.0)
    mv.state.position_m = np.array([20.0, 50.0])
    assert mv._hiding_point(UAV_NORTH[0]) is not None
    mv.state.position_m = np.array([19.99, 50.0])
    assert mv._hiding_point(UAV_NORTH[0]) is None


def test_hiding_point_from_a_uav_close_to_the_centroid():
    # 0.5 m from the centroid is still a direction: the point is behind the box from there.
    mv = _cover_mover()
    reach = 0.5 * math.hypot(20, 20) + 6.0
    assert mv._hiding_point(np.array([50.5, 50.0])) == pytest.approx([50.0 - reach, 50.0])
    # Only a UAV closer than 1e-9 m to it gives none; at exactly 1e-9 m there is still one.
    # (A box centred on the origin, so that the offset 1e-9 is exact.)
    origin_box = [(-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0)]
    spec = _spec(kind="evasive", start=(15.0, 0.0))
    mv = _mover(spec, [origin_box], width=100.0, height=100.0)
    assert mv._hiding_point(np.array([1e-9, 0.0])) is not None
    assert mv._hiding_point(np.array([5e-10, 0.0])) is None


def _decoy_spec(**extra):
    # 5 Hz over 0.1 s: p = 1 - exp(-0.5) = 0.393 per step; turns of 40-60 deg for 3 s.
    return _spec(points=((100.0, 50.0),), decoy_rate_hz=5.0, decoy_turn_deg=(40.0, 60.0),
                 max_turn_rate_deg_s=3600.0, **extra)  # fmt: skip


def _decoy_draws(seed):
    """The draws a step makes at a boost time: boost, decoy?, side, size (by hand)."""
    rng = np.random.default_rng(seed)
    rng.uniform(1.0, 2.0)
    fire = rng.random() < 1.0 - math.exp(-0.5)
    if not fire:
        return False, 0.0, 0.0
    side = 1.0 if rng.random() < 0.5 else -1.0
    return True, side, rng.uniform(40.0, 60.0)


def test_decoy_turn_to_the_right():
    fire, side, size = _decoy_draws(2)
    assert fire and side == -1.0  # seed 2: a turn, to the right
    mv = _mover(_decoy_spec())
    st = mv.step(0.0, 0.1, NO_UAVS, np.random.default_rng(2))
    assert mv.decoy_offset_rad == pytest.approx(-math.radians(size), abs=1e-12)
    assert st.heading_rad == pytest.approx(-math.radians(size), abs=1e-12)
    assert mv.decoy_until_s == pytest.approx(3.0)


def test_no_decoy_turn_when_the_draw_misses():
    fire, _, _ = _decoy_draws(1)
    assert not fire  # seed 1: u >= p, no turn this step
    mv = _mover(_decoy_spec())
    st = mv.step(0.0, 0.1, NO_UAVS, np.random.default_rng(1))
    assert mv.decoy_offset_rad == 0.0
    assert st.heading_rad == pytest.approx(0.0)


def test_decoy_ends_exactly_at_its_end_time():
    mv = _mover(_decoy_spec())
    mv.step(0.0, 0.1, NO_UAVS, np.random.default_rng(2))
    assert mv.decoy_offset_rad != 0.0 and mv.decoy_until_s == pytest.approx(3.0)
    mv.decoy_until_s = 3.0
    # At t = 3.0 (= the end time) it is cleared; seed 1 draws no new turn.
    mv.step(3.0, 0.1, NO_UAVS, np.random.default_rng(1))
    assert mv.decoy_offset_rad == 0.0


def test_no_decoy_offset_during_a_cover_dash():
    # In cover the target heads straight for the hiding point, decoy or not.
    mv = _cover_mover(decoy_rate_hz=5.0, max_turn_rate_deg_s=3600.0)
    mv.decoy_offset_rad = math.radians(50.0)
    mv.decoy_until_s = 10.0
    st = mv.step(0.0, 0.1, UAV_NORTH, np.random.default_rng(0))
    assert mv.mode == "cover"
    d = HIDE - np.array([30.0, 70.0])
    assert st.heading_rad == pytest.approx(math.atan2(d[1], d[0]), abs=1e-12)


def test_speed_uses_the_nearest_of_several_uavs():
    # UAVs 30 m and 50 m away (no obstacle: cover factor 1): v = V + R exp(-30 / 65).
    mv = _mover(_spec(start=(100.0, 50.0), points=((150.0, 50.0),)))
    uavs = np.array([[100.0, 80.0], [60.0, 20.0]])
    st = mv.step(0.0, 0.1, uavs, np.random.default_rng(3))
    boost = np.random.default_rng(3).uniform(1.0, 2.0)
    assert st.speed_mps == pytest.approx(1.5 + boost * math.exp(-30.0 / 65.0), abs=1e-12)


@pytest.mark.parametrize(("gap", "cover"), [(10.0, 0.5), (19.0, 0.95), (21.0, 1.0), (60.0, 1.0)])
def test_speed_uses_the_obstacle_up_to_the_cover_scale(gap, cover):
    # A wall `gap` m north of the target (cover scale 20 m), a UAV 30 m south: the cover factor
    # is gap / 20 below the scale and 1 beyond it, v = V + R exp(-(30 / 65) * cover).
    wall = [(0.0, 50.0 + gap), (200.0, 50.0 + gap), (200.0, 99.0), (0.0, 99.0)]
    mv = _mover(_spec(start=(100.0, 50.0), points=((150.0, 50.0),)), obstacles=[wall])
    st = mv.step(0.0, 0.1, np.array([[100.0, 20.0]]), np.random.default_rng(3))
    boost = np.random.default_rng(3).uniform(1.0, 2.0)
    want = 1.5 + boost * math.exp(-(30.0 / 65.0) * cover)
    assert st.speed_mps == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize(("speed", "gap", "steers"), [(3.2, 12.5, False), (5.0, 13.5, True)])
def test_lookahead_is_three_seconds_or_ten_metres(speed, gap, steers):
    # Look-ahead max(10, 3 v): 3.2 m/s -> 10 m, so a box 12.5 m ahead leaves the end 2.5 m
    # clear; 5 m/s -> 15 m, so a box 13.5 m ahead is in the way.
    model = SpeedModel(speed, 0.0, 0.0, 65.0, 20.0)
    spec = _spec(points=((100.0, 50.0),), start=(40.0 - gap, 50.0), speed=model,
                 max_turn_rate_deg_s=3600.0)  # fmt: skip
    st = _mover(spec, [BOX]).step(0.0, 0.01, NO_UAVS, np.random.default_rng(0))
    assert (abs(st.heading_rad) > 0.1) == steers


@pytest.mark.parametrize(
    ("start", "desired", "kept"),
    [
        ((12.0, 50.0), math.pi, True),  # end x = 2 = margin: allowed
        ((188.0, 50.0), 0.0, True),  # end x = 198 = width - margin: allowed
        ((189.0, 50.0), 0.0, False),  # end x = 199: inside the arena but within the margin
        ((100.0, 12.0), -math.pi / 2, True),  # end y = 2
        ((100.0, 88.0), math.pi / 2, True),  # end y = 98 = height - margin
        ((100.0, 89.0), math.pi / 2, False),  # end y = 99
    ],
)
def test_steer_margin_edges(start, desired, kept):
    mv = _mover(_spec(start=start), width=200.0, height=100.0)
    got = mv._steer(desired, 10.0)
    assert (abs(math.remainder(got - desired, 2 * math.pi)) < 1e-9) == kept


def test_steer_checks_the_segment_from_the_target_itself():
    # A short wall (x 35..36, y 60..80) between the target at (30, 70) and the end (40, 70) of
    # its desired heading: the end keeps 4 m of clearance, but the segment crosses the wall.
    wall = [(35.0, 60.0), (36.0, 60.0), (36.0, 80.0), (35.0, 80.0)]
    mv = _mover(_spec(start=(30.0, 70.0)), [wall])
    assert abs(mv._steer(0.0, 10.0)) > math.radians(30)


def _pocket(avoid_side, lookahead_box):
    """A target at (5, 50) on a floor (y <= 48) with a box east of it; the arena's west edge
    is 5 m away."""
    floor = [(0.0, 40.0), (200.0, 40.0), (200.0, 48.0), (0.0, 48.0)]
    mv = _mover(_spec(start=(5.0, 50.0)), [floor, lookahead_box])
    mv.avoid_side = avoid_side
    return mv


def test_steer_tries_the_other_side_after_its_own():
    # Keeping to the right (-1): desired east is blocked by the box (12.5..20, 49..60), every
    # clockwise candidate ends in or near the floor or outside the arena, and so does 180 deg;
    # then the left side is tried from +10: +20..+50 end in or near the box, +60 is clear.
    box = [(12.5, 49.0), (20.0, 49.0), (20.0, 60.0), (12.5, 60.0)]
    mv = _pocket(-1.0, box)
    assert math.degrees(mv._steer(0.0, 10.0)) == pytest.approx(60.0)
    assert mv.avoid_side == -1.0


def test_steer_other_side_starts_at_ten_degrees():
    # As above with a 30 m look-ahead and a low box (30..40, 48..50.5) across the desired path:
    # +10 deg passes over it and is the first clear candidate once the right side has failed.
    box = [(30.0, 48.0), (40.0, 48.0), (40.0, 50.5), (30.0, 50.5)]
    mv = _pocket(-1.0, box)
    assert math.degrees(mv._steer(0.0, 30.0)) == pytest.approx(10.0)


def test_steer_own_side_in_ten_degree_steps():
    # Keeping to the left (+1) at (29, 50), 11 m from the box: 10 and 20 deg end within 2 m of
    # it, 30 deg (end (37.66, 55)) is the first clear one.
    mv = _mover(_spec(start=(29.0, 50.0)), [BOX])
    mv.avoid_side = 1.0
    assert math.degrees(mv._steer(0.0, 10.0)) == pytest.approx(30.0)


def test_step_boxed_in_by_obstacles_stays_put():
    # A 0.2 m cell between four boxes: no candidate is clear (the answer is desired + pi), and a
    # 1.5 m step either way enters a box, so the target stays where it is.
    boxes = [
        [(0.0, 0.0), (49.9, 0.0), (49.9, 100.0), (0.0, 100.0)],
        [(50.1, 0.0), (100.0, 0.0), (100.0, 100.0), (50.1, 100.0)],
        [(49.9, 0.0), (50.1, 0.0), (50.1, 49.9), (49.9, 49.9)],
        [(49.9, 50.1), (50.1, 50.1), (50.1, 100.0), (49.9, 100.0)],
    ]
    spec = _spec(points=((90.0, 50.0),), start=(50.0, 50.0), max_turn_rate_deg_s=1.0)
    mv = _mover(spec, boxes, width=100.0, height=100.0)
    st = mv.step(0.0, 1.0, NO_UAVS, np.random.default_rng(0))
    assert st.position_m.tolist() == [50.0, 50.0]
    assert st.velocity_mps.tolist() == [0.0, 0.0]


def test_unit_vector_by_hand():
    assert _unit(np.array([3.0, 4.0])).tolist() == pytest.approx([0.6, 0.8])
    assert _unit(np.array([0.0, 0.0])).tolist() == [0.0, 0.0]
    # At most 1e-12 long counts as no direction; just above it is normalised.
    assert _unit(np.array([1e-12, 0.0])).tolist() == [0.0, 0.0]
    assert _unit(np.array([2e-12, 0.0])).tolist() == pytest.approx([1.0, 0.0])


def test_norm_of_a_2_vector_by_hand_and_against_numpy():
    assert _norm(np.array([3.0, 4.0])) == 5.0  # by hand
    assert _norm(np.array([-5.0, 12.0])) == 13.0
    assert _norm(np.zeros(2)) == 0.0
    # numpy's last bit depends on the BLAS kernel (the docstring): within one rounding of it.
    rng = np.random.default_rng(5)
    for v in np.concatenate([rng.normal(0.0, 50.0, (3000, 2)), rng.normal(0.0, 1e-6, (500, 2))]):
        assert _norm(v) == pytest.approx(float(np.linalg.norm(v)), rel=3e-16, abs=0.0)


def test_first_clear_candidate_on_the_right_sets_the_right_side():
    # A box (40..60, 50.5..90) above the desired path from (30, 50): 0 and +10 deg end within
    # 2 m of it, -10 deg (end (39.85, 48.26), 2.245 m from its corner) is the first clear one.
    box = [(40.0, 50.5), (60.0, 50.5), (60.0, 90.0), (40.0, 90.0)]
    mv = _mover(_spec(), [box])
    assert math.degrees(mv._steer(0.0, 10.0)) == pytest.approx(-10.0)
    assert mv.avoid_side == -1.0


def test_cover_taken_up_to_120_degrees_from_the_destination():
    # Destination due east of the target: the hiding point (50, 29.9) is 63 deg to the right of
    # that (cos 0.45 > -0.5), so the target still runs for cover.
    spec = _spec(kind="evasive", points=((190.0, 70.0),), start=(30.0, 70.0))
    mv = _mover(spec, [BOX], width=200.0, height=120.0)
    mv._goal_heading(UAV_NORTH, 0.0)
    assert mv.mode == "cover"


def test_decoy_can_start_at_time_zero():
    # The first decoy window is open from t = 0 (nothing pending at the start).
    mv = _mover(_decoy_spec())
    mv.step(0.0, 0.1, NO_UAVS, np.random.default_rng(2))
    assert mv.decoy_offset_rad != 0.0


class _RecordingWorld:
    """A 200 m x 100 m world that records the look-ahead ends it is asked about (the order in
    which ``_steer`` tries its candidates) and, with ``block_east``, blocks the segment due east
    from (100, 50), the desired heading of the tests below, so that the others are tried."""

    width_m, height_m = 200.0, 100.0

    def __init__(self, block_east=True):
        self.ends = None
        self.asked = []
        self.block_east = block_east

    def line_of_sight(self, starts, ends):
        self.ends = np.array(ends)
        self.asked.append(len(ends))
        east = (np.abs(self.ends[:, 1] - 50.0) < 1e-9) & (self.ends[:, 0] > 100.0)
        return ~east if self.block_east else np.ones(len(ends), dtype=bool)

    def obstacle_distance_m(self, points):
        return np.full(len(points), 50.0)

    def within_obstacle_distance(self, points, distance_m):
        return np.zeros(len(points), dtype=bool)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_steer_tries_its_own_side_then_round_then_the_other_side(side):
    # Keeping to a side: the desired heading, then 10..170 deg on its own side, 180 deg, then
    # 10..170 deg on the other side, every candidate once.
    mv = _mover(_spec(start=(100.0, 50.0)))
    mv.world = world = _RecordingWorld()
    mv.avoid_side = side
    mv._steer(0.0, 10.0)
    d = world.ends - np.array([100.0, 50.0])
    got = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    steps = [10.0 * k for k in range(1, 18)]
    want = [0.0] + [side * s for s in steps] + [180.0] + [-side * s for s in steps]
    assert len(got) == 36
    assert abs(abs(got[18]) - 180.0) < 1e-9
    np.testing.assert_allclose(np.delete(got, 18), np.delete(np.array(want), 18), atol=1e-9)


def test_steer_without_a_side_alternates_from_ten_degrees():
    # No side chosen yet: 0, +10, -10, +20, -20, ..., +170, -170, then 180 deg.
    mv = _mover(_spec(start=(100.0, 50.0)))
    mv.world = world = _RecordingWorld()
    mv._steer(0.0, 10.0)
    d = world.ends - np.array([100.0, 50.0])
    got = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    want = [0.0] + [s * 10.0 * k for k in range(1, 18) for s in (1.0, -1.0)]
    np.testing.assert_allclose(got[:-1], want, atol=1e-9)
    assert abs(abs(got[-1]) - 180.0) < 1e-9 and len(got) == 36
    assert world.asked == [1, 36]  # the desired heading alone first, then all of them
    assert mv.avoid_side == 1.0  # +10 deg, the first clear one, chose the side


def test_steer_takes_the_desired_heading_when_it_is_clear_and_forgets_its_side():
    mv = _mover(_spec(start=(100.0, 50.0)))
    mv.world = world = _RecordingWorld(block_east=False)
    mv.avoid_side = -1.0
    assert mv._steer(0.0, 10.0) == 0.0
    assert world.asked == [1] and mv.avoid_side == 0.0
    # Blocked, the same heading is not taken: -10 deg on the side kept.
    mv.world = world = _RecordingWorld()
    mv.avoid_side = -1.0
    assert mv._steer(0.0, 10.0) == pytest.approx(math.radians(-10.0))
    assert world.asked == [1, 36] and mv.avoid_side == -1.0
