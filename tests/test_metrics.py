"""Metrics against hand-computed values, and the collision measurements of Sect. 2.4."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

from planner.world.geometry import WorldMap
from planner.sim.metrics import (
    escape_probability,
    flight_distance_m,
    run_metrics,
    track_rmse_m,
    tracking_loss,
    unreachable_steps,
)
from planner.config import scenario_from_mapping
from planner.sim.simulator import RunRecord, Simulator
from planner.world.separation import min_pairwise_separation_m, obstacle_clearance_m


def test_tracking_loss_counts_steps_no_uav_senses():
    # 4 steps, 2 UAVs, 2 targets.
    s = np.zeros((4, 2, 2))
    s[0, 0, 0] = 0.9  # T0 sensed at step 0 by U0
    s[1, 1, 0] = 0.4  # ... at step 1 by U1
    s[3, :, 1] = 0.5  # T1 only at step 3
    assert tracking_loss(s).tolist() == [2, 3]


def test_escape_probability_is_unsensed_length_over_total():
    # Target moves 1, 1, 2, 4 m (total 8); unsensed at the ends of the 2 m and 4 m segments.
    pos = np.array([[[0.0, 0]], [[1.0, 0]], [[2.0, 0]], [[4.0, 0]], [[8.0, 0]]])
    seen = np.array([True, True, True, False, False]).reshape(5, 1, 1)
    assert escape_probability(pos, seen)[0] == pytest.approx(6 / 8)


def test_flight_distance_and_rmse():
    p = np.array([[[0.0, 0]], [[3.0, 4]], [[3.0, 10]]])
    assert flight_distance_m(p).tolist() == pytest.approx([11.0])
    fused = np.array([[[1.0, 0, 0, 0]], [[0.0, 1, 0, 0]]])
    truth = np.zeros((2, 1, 2))
    assert track_rmse_m(fused, truth) == pytest.approx(1.0)


def test_separation_and_clearance():
    world = WorldMap(100, 100, [[(40, 40), (60, 40), (60, 60), (40, 60)]])
    pts = np.array([[30.0, 50.0], [50.0, 50.0], [63.0, 64.0]])
    assert obstacle_clearance_m(pts, world).tolist() == pytest.approx([10.0, 0.0, 5.0])
    assert min_pairwise_separation_m(pts) == pytest.approx(np.hypot(13, 14))


def test_escape_probability_of_a_target_that_never_moves():
    # Def. 5 has no length to divide: a still target escapes (1) if unsensed at the end, else 0.
    pos = np.zeros((3, 2, 2))
    pos[:, 1] = [5.0, 5.0]
    seen = np.zeros((3, 1, 2), dtype=bool)
    seen[-1, 0, 0] = True  # target 0 sensed at the last sample; target 1 never
    assert escape_probability(pos, seen).tolist() == [0.0, 1.0]
    # Sensed earlier but not at the end: escaped.
    seen = np.zeros((3, 1, 2), dtype=bool)
    seen[0, 0, :] = True
    assert escape_probability(pos, seen).tolist() == [1.0, 1.0]


def test_escape_probability_with_several_uavs_and_targets():
    # T = 4 samples, N = 3 UAVs, M = 2 targets: a target is seen when ANY UAV senses it.
    # T0 moves 3, 4, 5 m (total 12) along x; T1 moves 0.5 m once (a short but real path).
    pos = np.zeros((4, 2, 2))
    pos[:, 0, 0] = [0.0, 3.0, 7.0, 12.0]
    pos[:, 1] = [[0.0, 0.0], [0.0, 0.5], [0.0, 0.5], [0.0, 0.5]]
    seen = np.zeros((4, 3, 2), dtype=bool)
    seen[1, 2, 0] = True  # T0 seen at the end of its 3 m segment by U2 only
    seen[3, 1, 0] = True  # ... and of its 5 m segment by U1 only: the 4 m one escaped
    seen[2, 0, 1] = True  # T1 unseen at the end of its one moving segment (sample 1)
    # T0: 4 / 12; T1: 0.5 / 0.5 (the later zero-length segments add nothing).
    assert escape_probability(pos, seen) == pytest.approx([4 / 12, 1.0], abs=1e-12)
    seen[1, 0, 1] = True  # now T1 is seen at the end of its moving segment
    assert escape_probability(pos, seen) == pytest.approx([4 / 12, 0.0], abs=1e-12)


def test_escape_probability_ignores_the_first_sample():
    # A segment counts by the sensing at its END: seen only at sample 0 -> everything escaped.
    pos = np.array([[[0.0, 0]], [[0.0, 2]], [[0.0, 3]]])
    seen = np.array([True, False, False]).reshape(3, 1, 1)
    assert escape_probability(pos, seen)[0] == pytest.approx(1.0)
    seen = np.array([False, True, True]).reshape(3, 1, 1)
    assert escape_probability(pos, seen)[0] == 0.0


def test_tracking_loss_with_more_uavs_than_targets():
    # (S, N, M) = (3, 3, 1): loss counts steps at which no UAV of three senses the target.
    s = np.zeros((3, 3, 1))
    s[0, 2, 0] = 0.5
    s[2, 1, 0] = 0.4
    assert tracking_loss(s).tolist() == [1]
    assert tracking_loss(s).dtype == np.int64
    assert tracking_loss(np.zeros((5, 2, 3))).tolist() == [5, 5, 5]


def test_unreachable_steps_by_hand():
    start = np.array([[0.0, 0.0], [100.0, 0.0]])
    speed = np.array([2.0, 1.0])
    radius = np.array([5.0, 5.0])
    elapsed = np.arange(1.0, 9.0)  # steps ending at 1..8 s
    # A: stands at (15, 0). UAV 0 needs 15 - 5 = 10 m, 5 s at 2 m/s: reachable from the step
    # ending at 5 s on (equality reaches), so the steps ending at 1-4 s are lost whatever is done.
    # UAV 1 is 85 m away and plays no part.
    a = np.tile([15.0, 0.0], (8, 1))
    # B: starts at UAV 1 and runs along y at 4 m/s. From UAV 1 the gap is 4t against a reach of
    # 5 + t: reachable while t <= 5/3 (the step ending at 1 s), lost for sure from 2 s on; UAV 0
    # (gap >= 100, reach <= 21) never reaches it: 7 steps.
    b = np.stack([np.full(8, 100.0), 4.0 * elapsed], axis=1)
    p = np.stack([a, b], axis=1)
    assert unreachable_steps(start, speed, radius, elapsed, p).tolist() == [4, 7]
    # No UAV at all can reach anything: every step counts; a UAV on the target: none.
    assert unreachable_steps(start[:1], speed[:1], radius[:1], elapsed, p[:, 1:]).tolist() == [8]
    on = np.tile([[0.0, 0.0]], (8, 1, 1))
    assert unreachable_steps(start, speed, radius, elapsed, on).tolist() == [0]


def test_unreachable_steps_behind_a_wall_by_hand():
    # T stands at (50, 50) with r = 10; UAV A starts at (80, 50) at 1 m/s; steps end at
    # 0.5, 1.5, ..., 29.5 s. Without the wall A reaches the disc after 30 - 10 = 20 m: 20 steps
    # lost (0.5-19.5 s). A wall across the arena from x = 55 hides the disc's east part, so A
    # must get to (55, 50), 25 m: 25 steps. A post (y 45..55 only) hides 45 degrees either
    # side of east: 23.99 m (tests/test_geometry.py), 24 steps.
    wall = [(55.0, 0.0), (60.0, 0.0), (60.0, 100.0), (55.0, 100.0)]
    post = [(55.0, 45.0), (60.0, 45.0), (60.0, 55.0), (55.0, 55.0)]
    # From 40 s on A can reach all of the disc (30 + 10 m), the target's own place too.
    elapsed = np.arange(45) + 0.5
    p = np.tile([50.0, 50.0], (45, 1, 1))
    a = (np.array([[80.0, 50.0]]), np.array([1.0]), np.array([10.0]), elapsed, p)
    assert unreachable_steps(*a).tolist() == [20]
    assert unreachable_steps(*a, WorldMap(100.0, 100.0, [])).tolist() == [20]
    assert unreachable_steps(*a, WorldMap(100.0, 100.0, [wall])).tolist() == [25]
    assert unreachable_steps(*a, WorldMap(100.0, 100.0, [wall])).dtype == np.int64  # a count
    # At exactly 25 s A gets there (equality reaches): of the steps ending at 24, 25, 26 s,
    # one is lost.
    exact = (a[0], a[1], a[2], np.array([24.0, 25.0, 26.0]), p[:3])
    assert unreachable_steps(*exact, WorldMap(100.0, 100.0, [wall])).tolist() == [1]
    assert unreachable_steps(*a, WorldMap(100.0, 100.0, [post])).tolist() == [24]
    # A second UAV west of the wall, 25 m due north with r = 5 (a radius of its own): it
    # reaches the disc after 20 m with nothing in the way, so the wall costs nothing.
    two = (
        np.array([[80.0, 50.0], [50.0, 75.0]]), np.array([1.0, 1.0]), np.array([10.0, 5.0]),
        elapsed, p,
    )  # fmt: skip
    assert unreachable_steps(*two, WorldMap(100.0, 100.0, [wall])).tolist() == [20]
    # The same UAV slower (0.5 m/s: 40 s for its 20 m): A's 25 steps again.
    slow = (two[0], np.array([1.0, 0.5]), *two[2:])
    assert unreachable_steps(*slow, WorldMap(100.0, 100.0, [wall])).tolist() == [25]
    # Each UAV is held to its own radius: B with r = 2 m at (50, 75) needs 25 - 2 = 23 m (it
    # would need 15 m with A's 10 m), so 23 steps, not 15.
    radii = (two[0], two[1], np.array([10.0, 2.0]), *two[3:])
    assert unreachable_steps(*radii, WorldMap(100.0, 100.0, [wall])).tolist() == [23]
    # A wall on the far side of the target, west of it, hides nothing from A: 20.
    west = [(40.0, 0.0), (45.0, 0.0), (45.0, 100.0), (40.0, 100.0)]
    assert unreachable_steps(*a, WorldMap(100.0, 100.0, [west])).tolist() == [20]


def test_a_runs_unreachable_steps_bound_its_loss(small_mapping, constant_policy):
    # The small scenario: both UAVs 56.6 m from T1 with r = 40 m at 1.5 m/s, T1 leaving east at
    # 2 m/s or more: the gap grows faster than the reach, so all 20 steps are unreachable and
    # lost, whatever the UAVs do.
    sc = scenario_from_mapping(small_mapping, "small")
    for turn in (0.0, 0.3):
        m = run_metrics(Simulator(sc).run(constant_policy(turn), seed=1))
        assert m.unreachable_steps == {"T1": 20} and m.tracking_loss == {"T1": 20}
    # UAV 1 starting ahead of T1 at (130, 20), 80.6 m away: T1 comes toward it and is out of
    # reach only for its first steps. Computed here again from the record's arrays (the end of
    # step k is physics sample 10 (k + 1)), with the same count.
    small_mapping["uavs"][0]["position_m"] = [130, 20]
    ahead = scenario_from_mapping(small_mapping, "ahead")
    rec = Simulator(ahead).run(constant_policy(0.0), seed=1)
    m = run_metrics(rec)
    ends = 10 * np.arange(1, 21)
    gap = np.linalg.norm(rec.target_position_m[ends, 0][:, None] - rec.uav_position_m[0], axis=2)
    count = int((gap > 40 + 1.5 * np.arange(1, 21)[:, None]).all(axis=1).sum())
    assert 0 < count < 20 and m.unreachable_steps == {"T1": count}
    assert m.unreachable_steps["T1"] <= m.tracking_loss["T1"]
    # A wall (x 107..113, y 10..60) between UAV 1 and T1's way: the record's count is the one
    # with line of sight, more than the disc's and still no more than the loss.
    small_mapping["obstacles"] = [
        {"id": "wall", "shape": "rectangle", "center_m": [110, 35], "size_m": [6, 50]}
    ]
    walled = scenario_from_mapping(small_mapping, "walled")
    rec = Simulator(walled).run(constant_policy(0.0), seed=1)
    m = run_metrics(rec)
    arrays = (
        rec.uav_position_m[0], np.array([1.5, 1.5]), np.array([40.0, 40.0]),
        np.arange(1.0, 21.0), rec.target_position_m[ends],
    )  # fmt: skip
    seen = unreachable_steps(*arrays, WorldMap.from_scenario(walled))[0]
    assert unreachable_steps(*arrays)[0] < seen == m.unreachable_steps["T1"]
    assert m.unreachable_steps["T1"] <= m.tracking_loss["T1"]
    # Counted again another way: a 1 m grid over each step's disc, each point tested with the
    # line of sight; a step is lost when every grid point that sees T1 is out of both UAVs'
    # reach. The grid's points are some of the region's, so it counts no fewer steps, and
    # with its spacing at most one more here.
    on_grid = _grid_unreachable(*arrays, WorldMap.from_scenario(walled), spacing_m=1.0)
    assert seen <= on_grid <= seen + 1


def _grid_unreachable(start, speed, radius, elapsed, positions, world, spacing_m):
    """Target 0's unreachable steps from a grid over the disc (one radius for every UAV)."""
    r = float(radius[0])
    axis = np.arange(-r, r + 1e-9, spacing_m)
    offsets = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    offsets = offsets[np.linalg.norm(offsets, axis=1) <= r]
    lost = 0
    for t, p in zip(elapsed, positions[:, 0], strict=True):
        pts = p + offsets
        sees = world.line_of_sight(pts, np.tile(p, (len(pts), 1)))
        near = np.linalg.norm(pts[sees][:, None, :] - start[None], axis=2).min(axis=0)
        lost += bool((near > speed * t).all())
    return lost


def test_flight_distance_per_uav():
    # Two UAVs: U0 goes 3-4-5 then 5 m up (10 m); U1 stands still (0 m).
    p = np.array([[[0.0, 0], [7, 7]], [[3.0, 4], [7, 7]], [[3.0, 9], [7, 7]]])
    assert flight_distance_m(p).tolist() == pytest.approx([10.0, 0.0])


def test_track_rmse_over_samples_and_targets():
    # Errors (3, 4) -> 25, (0, 0) -> 0, (1, 0) -> 1, (0, 2) -> 4: sqrt(30 / 4).
    fused = np.array([[[3.0, 4, 9, 9], [0.0, 0, 9, 9]], [[1.0, 0, 9, 9], [0.0, 2, 9, 9]]])
    truth = np.zeros((2, 2, 2))
    assert track_rmse_m(fused, truth) == pytest.approx(math.sqrt(30 / 4), abs=1e-12)


def _hand_record():
    """A RunRecord with hand-made arrays: S = 3 steps, N = 2 UAVs, M = 2 targets, T = 3."""
    sensing = np.array(
        [
            [[0.5, 0.0], [0.0, 0.0]],  # step 0: U0 senses A (0.5); B lost
            [[0.9, 0.4], [0.0, 0.6]],  # step 1: U0 senses both; U1 senses B
            [[0.0, 0.0], [0.3, 0.0]],  # step 2: U1 senses A; B lost
        ]
    )
    physics_sensed = np.zeros((3, 2, 2), dtype=bool)
    physics_sensed[1, 0, 0] = True  # A seen at the end of its first segment only
    physics_sensed[1, 1, 1] = True  # B seen at the end of its first segment only (by U1)
    target_position_m = np.array(
        [[[0.0, 0], [10, 10]], [[1.0, 0], [10, 13]], [[4.0, 0], [10, 14]]]
    )  # A: 1 + 3 m; B: 3 + 1 m
    uav_position_m = np.array(
        [[[0.0, 0], [0, 0]], [[3.0, 4], [0, 1]], [[3.0, 4], [0, 3]]]
    )  # U0: 5 m; U1: 3 m
    fused_state = np.zeros((3, 2, 4))
    fused_state[..., :2] = target_position_m
    fused_state[0, 0, :2] += [3.0, 4.0]  # one error of 5 m among 6 samples: sqrt(25 / 6)
    return RunRecord(
        scenario=None,
        seed=7,
        policy="hand",
        uav_ids=(3, 9),
        target_ids=("A", "B"),
        physics_time_s=np.array([0.0, 0.5, 1.0]),
        uav_position_m=uav_position_m,
        uav_heading_rad=np.zeros((3, 2)),
        target_position_m=target_position_m,
        fused_state=fused_state,
        station_position_m=np.zeros((3, 1, 2, 2)),
        physics_sensed=physics_sensed,
        decision_time_s=np.array([0.5, 1.0, 1.5]),
        sensing=sensing,
        heading_change_rad=np.zeros((3, 2)),
        min_uav_separation_m=2.5,
        min_obstacle_clearance_m=np.inf,
    )


def test_run_metrics_by_hand():
    m = run_metrics(_hand_record())
    assert m.seed == 7
    assert m.steps == 3
    assert m.tracking_loss == {"A": 0, "B": 2}
    # A: its 3 m segment ends unseen -> 3 / 4; B: its 1 m segment ends unseen -> 1 / 4.
    assert m.escape_probability == pytest.approx({"A": 0.75, "B": 0.25})
    assert m.min_uav_separation_m == 2.5
    assert m.min_obstacle_clearance_m == np.inf
    assert m.track_rmse_m == pytest.approx(math.sqrt(25 / 6), abs=1e-12)
    assert m.flight_distance_m == pytest.approx({"3": 5.0, "9": 3.0})
    # Mean over steps of the sum over targets (not a max): U0 (0.5 + 1.3 + 0) / 3 = 0.6,
    # U1 (0 + 0.6 + 0.3) / 3 = 0.3.
    assert m.mean_sensing == pytest.approx({"3": 0.6, "9": 0.3})
    assert m.safety_replacements == 0


def test_run_metrics_counts_safety_replacements_and_target_order():
    rec = _hand_record()
    sensed = rec.physics_sensed.copy()
    sensed[2, 0, 1] = True  # B now also seen after its 1 m segment (by U0): escape 0
    replaced = np.array([[True, False], [True, True]])
    rec = dataclasses.replace(rec, physics_sensed=sensed, safety_replaced=replaced)
    m = run_metrics(rec)
    assert m.escape_probability == pytest.approx({"A": 0.75, "B": 0.0})
    assert list(m.escape_probability) == ["A", "B"]
    assert m.safety_replacements == 3


def test_run_metrics_json_rounds_and_writes_null_for_infinite():
    rec = dataclasses.replace(_hand_record(), min_uav_separation_m=1.23456789)
    js = run_metrics(rec).to_json()
    assert js == {
        "seed": 7,
        "steps": 3,
        "tracking_loss": {"A": 0, "B": 2},
        "escape_probability": {"A": 0.75, "B": 0.25},
        "min_uav_separation_m": 1.234568,
        "min_obstacle_clearance_m": None,
        "track_rmse_m": round(math.sqrt(25 / 6), 6),
        "flight_distance_m": {"3": 5.0, "9": 3.0},
        "mean_sensing": {"3": 0.6, "9": 0.3},
        "safety_replacements": 0,
        "unreachable_steps": {},  # the hand record has no scenario: no speeds, no radii
    }
    nan = dataclasses.replace(rec, min_uav_separation_m=float("nan"), safety_replaced=None)
    assert run_metrics(nan).to_json()["min_uav_separation_m"] is None


@pytest.mark.parametrize(
    "change",
    [
        {"target_ids": ("A", "B", "C")},  # more ids than the arrays' targets
        {"uav_ids": (3,)},  # fewer ids than the arrays' UAVs
    ],
)
def test_run_metrics_refuses_ids_that_do_not_match_the_arrays(change):
    with pytest.raises(ValueError):
        run_metrics(dataclasses.replace(_hand_record(), **change))


def test_run_metrics_refuses_arrays_that_disagree_with_each_other():
    # Each per-target / per-UAV table is zipped strictly with its ids: a record whose sensing
    # has a third target (and third id) but whose trajectories have two is refused, not cut.
    rec = _hand_record()
    three = np.concatenate([rec.sensing, np.zeros((3, 2, 1))], axis=2)
    with pytest.raises(ValueError):
        run_metrics(dataclasses.replace(rec, sensing=three, target_ids=("A", "B", "C")))
    # ... and the other way round: a third target's trajectory but no sensing of it.
    pos = np.concatenate([rec.target_position_m, np.ones((3, 1, 2))], axis=1)
    seen = np.concatenate([rec.physics_sensed, np.zeros((3, 2, 1), dtype=bool)], axis=2)
    fused = np.concatenate([rec.fused_state, np.ones((3, 1, 4))], axis=1)
    three = dict(target_position_m=pos, physics_sensed=seen, fused_state=fused)
    with pytest.raises(ValueError):
        run_metrics(dataclasses.replace(rec, target_ids=("A", "B", "C"), **three))
    # A third UAV in the sensing table (and ids) but not in the positions: refused too.
    three = np.concatenate([rec.sensing, np.zeros((3, 1, 2))], axis=1)
    with pytest.raises(ValueError):
        run_metrics(dataclasses.replace(rec, sensing=three, uav_ids=(3, 9, 11)))
    # A third UAV in the positions (and ids) but not in the sensing table: refused.
    pos = np.concatenate([rec.uav_position_m, np.zeros((3, 1, 2))], axis=1)
    with pytest.raises(ValueError):
        run_metrics(dataclasses.replace(rec, uav_position_m=pos, uav_ids=(3, 9, 11)))


def test_escape_probability_of_a_still_target_divides_nothing():
    # No 0 / 0 for a target that never moves (no RuntimeWarning from numpy).
    pos = np.zeros((3, 1, 2))
    seen = np.array([False, False, True]).reshape(3, 1, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert escape_probability(pos, seen).tolist() == [0.0]
        assert escape_probability(pos, ~seen).tolist() == [1.0]


def test_escape_probability_path_of_1e12_m_counts_as_still():
    # A total path of at most 1e-12 m is "never moves": escape 0 when sensed at the end, even if
    # that whole 1e-12 m segment ended unseen.
    pos = np.array([[[0.0, 0.0]], [[1e-12, 0.0]], [[1e-12, 0.0]]])
    seen = np.array([False, False, True]).reshape(3, 1, 1)
    assert escape_probability(pos, seen).tolist() == [0.0]
    # Just above it, the ratio applies: all of the path escaped.
    pos = np.array([[[0.0, 0.0]], [[2e-12, 0.0]], [[2e-12, 0.0]]])
    assert escape_probability(pos, seen) == pytest.approx([1.0])


def test_run_metrics_come_back_from_their_json(small_mapping):
    """A sweep record's fields give back the run's metrics; distances over nothing (one UAV,
    no obstacle) come back as inf."""
    import json
    import math

    from planner.config import scenario_from_mapping
    from planner.sim.baselines import PassivePolicy
    from planner.sim.metrics import RunMetrics, run_metrics
    from planner.sim.simulator import Simulator

    small_mapping["obstacles"] = []
    small_mapping["uavs"] = small_mapping["uavs"][:1]
    sc = scenario_from_mapping(small_mapping, "one.yaml")
    metrics = run_metrics(Simulator(sc).run(PassivePolicy(), 3, steps=6))
    assert metrics.min_uav_separation_m == math.inf == metrics.min_obstacle_clearance_m
    back = RunMetrics.from_json(json.loads(json.dumps(metrics.to_json())))
    assert back.to_json() == metrics.to_json()  # the same, to the record's 6 decimals
    assert back.min_uav_separation_m == math.inf == back.min_obstacle_clearance_m
    assert back.tracking_loss == metrics.tracking_loss and back.seed == 3 and back.steps == 6
    assert back.track_rmse_m == pytest.approx(metrics.track_rmse_m, abs=1e-6)
