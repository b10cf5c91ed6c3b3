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


def test_flown_paths_of_several_uavs_are_each_uavs_own_to_the_last_bit():
    # Three UAVs, each with its own position, heading, speed and turn rate (one without a
    # limit), flown in one batch: each path is the one it flies alone, and the physics'.
    pos = np.array([[10.0, 10.0], [50.0, -3.0], [0.0, 7.5]])
    head = np.array([0.3, -2.9, 3.1])
    dpsi = np.radians([45.0, -90.0, 170.0])
    speed = np.array([1.5, 2.0, 0.7])
    rate = np.array([math.radians(90), math.radians(20), math.inf])
    batch = flown_path_m(pos, head, dpsi, speed, rate, 1.0, 10, 2)
    assert batch.shape == (3, 20, 2)
    for j in range(3):
        alone = flown_path_m(pos[j], float(head[j]), dpsi[j : j + 1], float(speed[j]),
                             float(rate[j]), 1.0, 10, 2)  # fmt: skip
        assert batch[j].tobytes() == alone[0].tobytes()
    p, h = pos.copy(), head.copy()
    for k in range(20):
        p, h = advance_uavs(p, h, head + dpsi, speed, rate, 0.1)
        assert batch[:, k] == pytest.approx(p, abs=1e-12)
    # The UAV without a turn limit is on its new heading after the first sub-step.
    step = batch[2, 1] - batch[2, 0]
    assert math.atan2(step[1], step[0]) == pytest.approx(
        float(np.angle(np.exp(1j * (3.1 + math.radians(170))))), abs=1e-12
    )
    assert float(np.hypot(*step)) == pytest.approx(0.07, abs=1e-12)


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
@pytest.mark.parametrize(("name", "seeds"), [("scenario1", [0]), ("scenario2", [1])])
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


@pytest.mark.slow
def test_passive_keeps_d_min_in_a_pack_beside_an_obstacle(tmp_path):
    """A generated cluttered map (family seed 46, its fifth scenario: 5 UAVs, 2 targets, 9
    obstacles), passive, seed 0: three UAVs flying at one target pack 6-8 m from an obstacle
    near step 105. There UAV 5's straight-on action had no predicted breach (obstacle 0.07 m
    above d_min, UAVs 0.43 m above); the ranking before flew -15 degrees instead (1.01 m from
    the obstacle, predicted to break d_min to UAV 4), and two UAVs came to 4.42 m."""
    from planner.sim.simulator import Simulator
    from planner.sim.factory import make_policy
    from uavtrack.scenarios import load_family, write_scenarios

    files = write_scenarios(load_family("cluttered"), 46, 5, tmp_path, force=True, progress=False)
    scenario = load_scenario(files[4])
    assert (len(scenario.uavs), len(scenario.targets)) == (5, 2)
    record = Simulator(scenario).run(make_policy("passive", scenario), seed=0)
    d_min = scenario.algorithm.d_min_m
    assert record.min_obstacle_clearance_m >= d_min
    assert record.min_uav_separation_m >= d_min


# ------------------------------------------------------------ independent re-computation
# The box of small_mapping spans x 140..160, y 50..70 in a 300 m x 120 m arena; d_min = 5 m.
_ACTIONS = np.radians([0.0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])


def _sim_paths(pose, dpsis, rate_deg_s=90.0):
    """(A, 30, 2): 30 physics sub-steps (3 decision steps of 1 s at 10 Hz) for each heading
    change in ``dpsis``, flown by the simulator's own kinematics, the action held."""
    dpsis = np.atleast_1d(np.asarray(dpsis, dtype=float))
    n = len(dpsis)
    p, h = np.tile(np.asarray(pose[:2], dtype=float), (n, 1)), np.full(n, float(pose[2]))
    out = np.empty((n, 30, 2))
    for k in range(30):
        p, h = advance_uavs(p, h, pose[2] + dpsis, np.full(n, 1.5),
                            np.full(n, math.radians(rate_deg_s)), 0.1)  # fmt: skip
        out[:, k] = p
    return out


def _sim_path(pose, dpsi):
    return _sim_paths(pose, [dpsi])[0]


def _box_distance(pts):
    dx = np.maximum(np.maximum(140.0 - pts[:, 0], pts[:, 0] - 160.0), 0.0)
    dy = np.maximum(np.maximum(50.0 - pts[:, 1], pts[:, 1] - 70.0), 0.0)
    return np.hypot(dx, dy)


def _static_series(pts):
    """Sect. 2.4 at each checked point: against the box (minus d_min) and the geofence
    (distance inside the arena)."""
    inside = np.min([pts[:, 0], 300.0 - pts[:, 0], pts[:, 1], 120.0 - pts[:, 1]], axis=0)
    return np.minimum(inside, _box_distance(pts) - 5.0)


def _static(pts):
    return float(np.min(_static_series(pts)))


def _moving_series(pts, other_paths, bystanders=()):
    """The margin to the other UAVs and the bystanders at each checked point."""
    m = np.full(len(pts), math.inf)
    for o in other_paths:  # time-aligned
        m = np.minimum(m, np.hypot(*(pts - o).T) - 5.0)
    for b in bystanders:
        m = np.minimum(m, np.hypot(*(pts - np.asarray(b)).T) - 5.0)
    return m


def _moving(pts, other_paths, bystanders=()):
    return float(np.min(_moving_series(pts, other_paths, bystanders)))


def _first_breach(pts, other_paths, bystanders=()):
    """The first checked point closer than d_min to another UAV or a bystander, else 30."""
    below = np.flatnonzero(_moving_series(pts, other_paths, bystanders) < 0.0)
    return int(below[0]) if len(below) else len(pts)


def _value(st, mv, breach):
    """The rule's ranking as (band, key, key), larger is safer: keeps the static margin with
    its 0.25 m slack and breaks d_min nowhere (by margin); breaks d_min nowhere but uses the
    slack (by margin); keeps the slack but breaks d_min to another UAV or a bystander (the
    later first breach, then the margin); the rest (by static margin)."""
    m = min(st, mv)
    if st >= SAFETY_FILTER_MARGIN_M:
        return (3, m, 0.0) if m >= 0.0 else (1, breach, m)
    return (2, m, 0.0) if m >= 0.0 else (0, st, 0.0)


def _expected_action(pose, proposal, other_paths, bystanders=(), limit_deg=90.0):
    """The documented rule, written out: keep a proposal with margin >= 0.25 m; else rank the
    actions within the turn limit by :func:`_value`; near-ties to the action nearest the
    proposal; replace only when that is better than the proposal."""
    own_path = _sim_path(pose, proposal)
    own_st = _static(own_path)
    own_mv = _moving(own_path, other_paths, bystanders)
    if min(own_st, own_mv) >= SAFETY_FILTER_MARGIN_M:
        return proposal
    cands = [a for a in _ACTIONS if abs(a) <= math.radians(limit_deg) + 1e-9]
    paths = dict(zip(cands, _sim_paths(pose, cands), strict=True))
    value = {
        a: _value(_static(paths[a]), _moving(paths[a], other_paths, bystanders),
                  _first_breach(paths[a], other_paths, bystanders))
        for a in cands
    }  # fmt: skip
    best = max(value.values())

    def near(a):
        v = value[a]
        if v[0] != best[0]:
            return False
        if v[0] == 1:  # breaching: the same first breach, then the margin
            return v[1] == best[1] and v[2] >= best[2] - 1e-9
        return v[1] >= best[1] - 1e-9

    pick = min((a for a in value if near(a)), key=lambda a: abs(a - proposal))
    own = _value(own_st, own_mv, _first_breach(own_path, other_paths, bystanders))
    return pick if value[pick] > own else proposal


def _check_flown(snap, result, poses, proposals, bystanders=()):
    """Each UAV's flown action is the rule's choice against the others' flown paths, and its
    reported margin is the margin of that path."""
    paths = [_sim_path(p, a) for p, a in zip(poses, result.heading_change_rad, strict=True)]
    for j, pose in enumerate(poses):
        others = [paths[k] for k in range(len(poses)) if k != j]
        want = _expected_action(pose, proposals[j], others, bystanders)
        assert result.heading_change_rad[j] == pytest.approx(want, abs=1e-12), j
        assert result.replaced[j] == (want != proposals[j])
        true_margin = min(_static(paths[j]), _moving(paths[j], others, bystanders))
        assert result.margin_m[j] == pytest.approx(true_margin, abs=1e-9), j


def test_margins_of_kept_actions_by_hand(small_mapping):
    """Straight flight along each wall of the geofence: the margin is the distance inside."""
    # West wall 10 m (flying north), east wall 12 m (flying south).
    snap, sc = _snapshot(small_mapping, [(10.0, 60.0, math.pi / 2), (288.0, 60.0, -math.pi / 2)])
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.margin_m == pytest.approx([10.0, 12.0], abs=1e-9)
    assert not r.replaced.any()
    # South wall 7 m (east), north wall 9 m (west).
    snap, sc = _snapshot(small_mapping, [(100.0, 7.0, 0.0), (200.0, 111.0, math.pi)])
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.margin_m == pytest.approx([7.0, 9.0], abs=1e-9)
    # Toward the box's west face from x = 100: after 3 s at 1.5 m/s, x = 104.5, 35.5 m from
    # the box, minus d_min: 30.5 (the geofence is 60 m away). The other UAV 40 m off, parallel.
    snap, sc = _snapshot(small_mapping, [(100.0, 60.0, 0.0), (100.0, 100.0, 0.0)])
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.margin_m == pytest.approx([30.5, 20.0], abs=1e-9)  # UAV 2: 20 m to the north wall


def test_uav_margin_is_time_aligned(small_mapping):
    # Two UAVs in line, 6 m apart, same heading and speed: always 6 m apart (margin 1 m), though
    # the leader's early points are only 1.65 m from the follower's late ones.
    snap, sc = _snapshot(small_mapping, [(50.0, 30.0, 0.0), (56.0, 30.0, 0.0)])
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert not r.replaced.any()
    assert r.margin_m == pytest.approx([1.0, 1.0], abs=1e-9)


def test_bystanders_count_as_obstacles(small_mapping):
    poses = [(50.0, 30.0, 0.0), (50.0, 90.0, 0.0)]
    snap, sc = _snapshot(small_mapping, poses)
    # A bystander beside the path: nearest at the path's end (54.5, 30), sqrt(5.5² + 6²) m away.
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps, np.array([[60.0, 36.0]]))
    assert not r.replaced.any()
    assert r.margin_m[0] == pytest.approx(math.hypot(5.5, 6.0) - 5.0, abs=1e-9)
    # ... and given flat, as (x, y) pairs.
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps, [60.0, 36.0])
    assert r.margin_m[0] == pytest.approx(math.hypot(5.5, 6.0) - 5.0, abs=1e-9)
    # Without it, the margin is the south wall's 30 m; with an empty list too.
    assert enforce_safety(snap, np.zeros(2), sc.time.substeps).margin_m[0] == pytest.approx(30.0)
    empty = enforce_safety(snap, np.zeros(2), sc.time.substeps, np.zeros((0, 2)))
    assert empty.margin_m[0] == pytest.approx(30.0)
    # A bystander 3 m ahead: the straight action is replaced by a turn away from it.
    ahead = [(53.0, 30.0)]
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps, np.array(ahead))
    assert r.replaced.tolist() == [True, False]
    _check_flown(snap, r, poses, [0.0, 0.0], ahead)
    assert not enforce_safety(snap, np.zeros(2), sc.time.substeps).replaced.any()


def test_second_pass_rechecks_a_uav_against_later_choices(small_mapping):
    """Two UAVs converging: UAV 1's first choice was made against UAV 2's proposal, which UAV 2
    then replaced; the second pass re-decides UAV 1 against UAV 2's actual choice, so each
    flies the rule's choice against the other's flown path (one pass leaves UAV 1 on 90°)."""
    poses = [(86.0, 81.4, -0.07), (90.6, 82.5, -1.86)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.replaced.all()
    _check_flown(snap, r, poses, [0.0, 0.0])


def test_obstacles_and_geofence_come_before_other_uavs(small_mapping):
    """UAV 2, 4.4 m from the north wall and climbing toward it, with UAV 1 close by: the action
    with the best overall margin would cut the geofence margin below 0.25 m; the rule takes the
    best among those that keep it."""
    poses = [(124.3, 111.6, -1.56), (122.0, 115.6, 1.29)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    _check_flown(snap, r, poses, [0.0, 0.0])
    own = _sim_path(poses[1], r.heading_change_rad[1])
    assert _static(own) >= SAFETY_FILTER_MARGIN_M
    # The trade-off is real: an action nearer the proposal (0) is as good overall (the margin to
    # UAV 1 binds: -0.123 m for every left turn) but breaks the geofence margin.
    other = _sim_path(poses[0], r.heading_change_rad[0])
    chosen = float(r.heading_change_rad[1])
    overall = {a: min(_static(p), _moving(p, [other]))
               for a, p in zip(_ACTIONS, _sim_paths(poses[1], _ACTIONS), strict=True)}  # fmt: skip
    assert any(
        overall[a] >= overall[chosen] - 1e-9
        and abs(a) < abs(chosen)
        and _static(_sim_path(poses[1], a)) < SAFETY_FILTER_MARGIN_M
        for a in _ACTIONS
    )


@pytest.mark.parametrize("proposal_deg", [15.0, -15.0, 7.0, -7.0])
def test_equally_safe_actions_go_to_the_one_nearest_the_proposal(small_mapping, proposal_deg):
    """A UAV on the box's axis (y = 60, the arena's middle too) flying at its west face: turns
    of +θ and -θ are mirror images, equally safe; the one on the proposal's side wins."""
    poses = [(133.0, 60.0, 0.0), (20.0, 110.0, math.pi)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.radians([proposal_deg, 0.0]), sc.time.substeps)
    assert r.replaced[0]
    flown = float(r.heading_change_rad[0])
    mirror_margin = min(_static(_sim_path(poses[0], -flown)), _moving(_sim_path(poses[0], -flown),
                        [_sim_path(poses[1], 0.0)]))  # fmt: skip
    assert r.margin_m[0] == pytest.approx(mirror_margin, abs=1e-9)  # a true tie
    assert math.copysign(1.0, flown) == math.copysign(1.0, proposal_deg)
    _check_flown(snap, r, poses, [math.radians(proposal_deg), 0.0])


def test_when_no_action_keeps_the_static_margin_the_largest_static_margin_wins(small_mapping):
    # 1 m inside d_min of the box's west face (x 136), flying at it, with UAV 2 close on its
    # left: every action breaks the static margin; the largest static margin wins regardless
    # of UAV 2.
    poses = [(136.0, 60.0, 0.0), (131.0, 66.0, 0.0)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert max(_static(p) for p in _sim_paths(poses[0], _ACTIONS)) < SAFETY_FILTER_MARGIN_M
    _check_flown(snap, r, poses, [0.0, 0.0])


def test_an_unsafe_proposal_that_nothing_beats_is_kept(small_mapping):
    # Flying straight away from the box's west face from 1 m inside d_min: the margin (-1 m at
    # the start, the path's first point -0.85) is below 0.25 m, but no action does better than
    # leaving straight on, so it is kept and not counted as replaced.
    poses = [(136.0, 60.0, math.pi), (40.0, 110.0, 0.0)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.margin_m[0] == pytest.approx(-1.0 + 0.15, abs=1e-9)
    assert r.heading_change_rad[0] == 0.0 and not r.replaced[0]
    _check_flown(snap, r, poses, [0.0, 0.0])


def test_inside_a_pack_the_latest_breach_wins_over_the_least_bad_margin(small_mapping):
    # UAV 1 at (60, 60) flying east with two neighbours holding still ahead of it, (65.7, 61.0)
    # and (65.2, 54.1), each about 5.8 m away: every action comes within d_min of one of them.
    # Turning left 90° has the least-bad margin (-0.18 m) but breaks d_min at the 6th point
    # (0.6 s); turning right 90° is worse at the end (-0.29 m) but holds d_min until the 26th
    # (2.6 s), which leaves the neighbours two decision steps to move apart. The right turn wins.
    poses = [(60.0, 60.0, 0.0), (270.0, 60.0, math.pi / 2)]
    by = [(65.7, 61.0), (65.2, 54.1)]
    paths = dict(zip(_ACTIONS.tolist(), _sim_paths(poses[0], _ACTIONS), strict=True))
    left, right = paths[math.radians(90)], paths[math.radians(-90)]
    assert max(_moving(p, [], by) for p in paths.values()) < 0.0
    assert _moving(left, [], by) == pytest.approx(-0.178, abs=1e-3)
    assert _moving(right, [], by) == pytest.approx(-0.290, abs=1e-3)
    assert max(_moving(p, [], by) for p in paths.values()) == _moving(left, [], by)
    assert (_first_breach(left, [], by), _first_breach(right, [], by)) == (5, 25)
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps, np.array(by))
    assert r.replaced[0]
    assert r.heading_change_rad[0] == pytest.approx(math.radians(-90), abs=1e-12)
    assert r.margin_m[0] == pytest.approx(_moving(right, [], by), abs=1e-9)
    _check_flown(snap, r, poses, [0.0, 0.0], by)


def test_a_breaching_proposal_is_kept_when_nothing_breaches_later(small_mapping):
    # The same pack with the proposal already the right turn: nothing breaks d_min later, so it
    # is kept (not replaced), although other actions have a larger margin at the end.
    poses = [(60.0, 60.0, 0.0), (270.0, 60.0, math.pi / 2)]
    by = np.array([(65.7, 61.0), (65.2, 54.1)])
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.radians([-90.0, 0.0]), sc.time.substeps, by)
    assert not r.replaced[0] and r.heading_change_rad[0] == pytest.approx(math.radians(-90))
    assert r.margin_m[0] < 0.0


def test_replacement_stays_within_the_turn_limit(small_mapping):
    # Turn limit 45°: the replacement for flying into the box is at most ±45°, and ±45° is
    # allowed (the limit is inclusive).
    for u in small_mapping["uavs"]:
        u["turn_limit_deg"] = 45
    poses = [(131.0, 60.0, 0.0), (20.0, 110.0, math.pi)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.replaced[0]
    assert abs(r.heading_change_rad[0]) == pytest.approx(math.radians(45), abs=1e-12)
    paths = [_sim_path(p, a) for p, a in zip(poses, r.heading_change_rad, strict=True)]
    assert r.margin_m[0] == pytest.approx(min(_static(paths[0]), _moving(paths[0], paths[1:])))
    # A proposal beyond the limit is bounded to it (eq. 1) before the check.
    r = enforce_safety(snap, np.radians([0.0, 80.0]), sc.time.substeps)
    assert r.proposed_rad[1] == pytest.approx(math.radians(45))


@pytest.mark.parametrize("seed", range(4))
def test_random_single_uav_situations_follow_the_rule(small_mapping, seed):
    """UAV 1 at random near the box and the walls, with random bystanders and proposal; UAV 2
    far away flying safely: the flown action is the documented rule's choice."""
    rng = np.random.default_rng(seed)
    replaced = 0
    for _ in range(5):
        x, y = rng.uniform([125.0, 4.0], [175.0, 116.0])
        pose = (float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
        other = (30.0 if x > 150 else 270.0, 60.0, math.pi / 2)
        poses = [pose, other]
        by = [tuple(pose[:2] + rng.uniform(-8.0, 8.0, 2)) for _ in range(int(rng.integers(0, 3)))]
        proposal = float(rng.choice(_ACTIONS))
        snap, sc = _snapshot(small_mapping, poses)
        r = enforce_safety(snap, np.array([proposal, 0.0]), sc.time.substeps,
                           np.array(by) if by else None)  # fmt: skip
        _check_flown(snap, r, poses, [proposal, 0.0], by)
        replaced += int(r.replaced[0])
    assert replaced >= 1  # the situations exercise the replacement


def test_no_bystanders_means_none_at_the_origin(small_mapping):
    # 10 m from the south and west walls, flying east: the margin is the 10 m to the south wall
    # (a phantom bystander at (0, 0) would make it 14.2 - 5 m).
    snap, sc = _snapshot(small_mapping, [(10.0, 10.0, 0.0), (100.0, 100.0, 0.0)])
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    assert r.margin_m[0] == pytest.approx(10.0, abs=1e-9)


def test_result_types_and_a_column_of_proposals(small_mapping):
    snap, sc = _snapshot(small_mapping, [(133.0, 60.0, 0.0), (20.0, 100.0, 0.0)])
    r = enforce_safety(snap, np.zeros((2, 1)), sc.time.substeps)  # (N, 1) is read as (N,)
    assert r.replaced.dtype == np.bool_ and r.replaced.tolist() == [True, False]
    assert r.proposed_rad.shape == r.heading_change_rad.shape == r.margin_m.shape == (2,)


def test_reported_margins_are_against_the_final_plans(small_mapping):
    """UAV 2's replacement in the last pass moves the path UAV 1 was checked against; UAV 1's
    reported margin is still that of its flown path against UAV 2's flown path (it used to be
    the margin against UAV 2's earlier plan, 7 mm more pessimistic here)."""
    poses = [(101.774, 63.967, -2.3350), (98.842, 62.381, -0.0328)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps)
    paths = [_sim_path(p, a) for p, a in zip(poses, r.heading_change_rad, strict=True)]
    for j in range(2):
        other = [paths[1 - j]]
        true_margin = min(_static(paths[j]), _moving(paths[j], other))
        assert r.margin_m[j] == pytest.approx(true_margin, abs=1e-9), j
    assert r.replaced[1]  # UAV 2 did move in the last pass


def test_an_action_that_breaks_d_min_nowhere_beats_one_that_keeps_the_slack_but_breaks_it(
    small_mapping,
):
    """UAV 1 at x = 100, 0.6 m inside the south geofence, heading 6 degrees south of east: flying
    on, it ends 3 s later at y = 0.6 - 4.5 sin 6 deg = 0.13 m (inside the geofence, within the
    0.25 m slack), and a bystander at (104.5, 5.43) stays 5.3 m off: no breach anywhere. Every
    turn left keeps the slack but runs into the bystander (below d_min = 5 m); every turn right
    leaves the arena. Flying on is kept, not replaced by a turn that breaks d_min."""
    poses = [(100.0, 0.6, math.radians(-6.0)), (250.0, 100.0, math.pi)]
    by = [(104.5, 5.43)]
    snap, sc = _snapshot(small_mapping, poses)
    r = enforce_safety(snap, np.zeros(2), sc.time.substeps, np.array(by))
    _check_flown(snap, r, poses, [0.0, 0.0], by)
    assert not r.replaced[0] and r.heading_change_rad[0] == 0.0
    own = _sim_path(poses[0], 0.0)
    assert 0.0 <= _static(own) < SAFETY_FILTER_MARGIN_M
    assert _static(own) == pytest.approx(0.6 - 4.5 * math.sin(math.radians(6.0)), abs=0.01)
    assert _moving(own, [], by) == pytest.approx(0.3, abs=0.03)
    # The situation is the one the band is for: an action keeps the slack, and each that does
    # breaks d_min to the bystander (the ranking before flew the latest such breach).
    others = [_sim_path(poses[1], 0.0)]
    keep = [a for a, p in zip(_ACTIONS, _sim_paths(poses[0], _ACTIONS), strict=True)
            if _static(p) >= SAFETY_FILTER_MARGIN_M]  # fmt: skip
    assert keep and all(a > 0 for a in keep)
    assert all(_moving(_sim_path(poses[0], a), others, by) < 0.0 for a in keep)
    assert r.margin_m[0] == pytest.approx(min(_static(own), _moving(own, others, by)), abs=1e-9)


def test_the_ranking_bands_by_hand():
    """_score's bands on hand-made margins (static, to other UAVs, first breach of 30 points):
    no breach and the slack kept > no breach within the slack (d_min exactly is no breach) >
    the slack kept with a breach (later first breach higher) > the slack broken; inside each
    band the larger margin (or later breach) wins."""
    from planner.tactics.safety import _score

    static = np.array([2.0, 2.0, 0.2, 0.1, 0.1, 2.0, 2.0, 0.1])
    moving = np.array([0.5, 0.05, 3.0, 3.0, 0.0, -0.1, -0.1, -0.1])
    breach = np.array([30, 30, 30, 30, 30, 12, 20, 20])
    s = _score(static, moving, breach)
    order = [0, 1, 2, 3, 4, 6, 5, 7]  # safest first
    assert all(s[a] > s[b] for a, b in zip(order, order[1:], strict=False)), s
    # Within the slack the margin orders them: 0.2 above 0.1 above 0.0 (exactly d_min).
    assert s[2] - s[3] == pytest.approx(0.1) and s[3] - s[4] == pytest.approx(0.1)
    # The slack broken (and no breach): by the static margin alone, below every band.
    assert s[7] == pytest.approx(0.1)


def test_path_margins_and_first_breach_are_their_definition(small_mapping):
    # _margins against the definitions above (the box's distance by hand, the geofence, the
    # other UAVs and the bystanders at each checked point): the static and moving margins and
    # the first point where either is below zero, for random paths by the box, across the
    # geofence, among other UAVs and bystanders.
    from planner.tactics.safety import _margins

    w = WorldMap.from_scenario(scenario_from_mapping(small_mapping, "small"))
    rng = np.random.default_rng(12)
    breaches = near_box = 0
    for _ in range(200):
        a, k = int(rng.integers(1, 6)), 20
        start = rng.uniform([-5.0, -5.0], [305.0, 125.0], (a, 1, 2))
        step = rng.uniform(-2.0, 2.0, (a, 1, 2))
        paths = start + step * np.arange(1, k + 1)[None, :, None]
        others = [rng.uniform(0.0, 300.0, 2) + np.arange(k)[:, None] * rng.uniform(-2, 2, 2)
                  for _ in range(int(rng.integers(0, 3)))]  # fmt: skip
        bystanders = rng.uniform([0.0, 0.0], [300.0, 120.0], (int(rng.integers(0, 3)), 2))
        static, moving, breach = _margins(paths, w, 5.0, others, bystanders)
        for i, path in enumerate(paths):
            st, mv = _static_series(path), _moving_series(path, others, bystanders)
            assert static[i] == pytest.approx(st.min(), abs=1e-9)
            assert moving[i] == pytest.approx(mv.min(), abs=1e-9)
            below = np.flatnonzero(np.minimum(st, mv) < 0.0)
            assert breach[i] == (below[0] if len(below) else k)
            breaches += int(len(below) > 0)
            near_box += int(_box_distance(path).min() < 5.0)
    assert breaches > 50 and near_box > 10
    # By hand: a square 2 m above a path that runs west along y = 58 and leaves the arena. The
    # path breaks d_min = 5 at the square first (its 3rd point, at x = 24, is sqrt(4² + 2²) =
    # 4.47 m from the square's corner; the 2nd, at x = 26, is 6.32 m off) and the geofence only
    # later (x < 0 from its 16th point; -10 at its end): the first breach is the square's,
    # though the path's smallest margin is the geofence's.
    corner = WorldMap(200.0, 150.0, [[(10, 60), (20, 60), (20, 70), (10, 70)]])
    path = np.stack([30.0 - 2.0 * np.arange(1, 21), np.full(20, 58.0)], axis=1)[None]
    static, moving, breach = _margins(path, corner, 5.0, [], np.zeros((0, 2)))
    assert static.tolist() == [-10.0] and moving.tolist() == [math.inf]
    assert breach.tolist() == [2]
    # A margin of exactly 0 is not a breach: a path that ends on the west edge (x = 0) and one
    # whose last point is exactly d_min from a bystander keep the constraint.
    edge = np.array([[[2.0, 100.0], [1.0, 100.0], [0.0, 100.0]]])
    static, moving, breach = _margins(edge, corner, 5.0, [], np.array([[0.0, 140.0]]))
    assert static.tolist() == [0.0] and moving.tolist() == [35.0] and breach.tolist() == [3]
    static, moving, breach = _margins(edge, corner, 5.0, [], np.array([[0.0, 105.0]]))
    assert moving.tolist() == [0.0] and breach.tolist() == [3]
