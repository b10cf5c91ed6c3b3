"""Intent estimation (eq. 8-13) on synthetic tracks, and the trunk trajectory (eq. 6-7)."""

import math

import numpy as np
import pytest

from planner.world.geometry import WorldMap
from planner.predict.intent import (
    MAINTAIN,
    REVERSE,
    TREND,
    estimate_intent,
    eta,
    obstacle_density,
    prediction_window_s,
    sample_count,
    sigmoid,
)
from planner.predict.trunk import BranchMemory, lce_line, predict_paths, resample_window

WALL = [[(100, 0), (110, 0), (110, 200), (100, 200)]]  # a wall along x = 100..110
PARAMS = dict(alpha=1.0, beta=3.0, delta_m=20.0, dt_o_s=2.5, h_bar=12, dt_p_bar_s=1.5)


def test_eq8_to_eq13_hand_values():
    assert sigmoid(0.0) == 0.5
    assert sigmoid(1.0) == pytest.approx(1 / (1 + math.exp(-1)))
    assert eta(0.8) == pytest.approx(2.5 - 0.8 - 0.3)  # 1.4
    assert eta(0.2) == pytest.approx(2.5 - 0.2 - 0.3)  # 2.0
    assert sample_count(12, 1.4) == 9 and sample_count(12, 2.0) == 6 and sample_count(12, 1.0) == 12
    assert prediction_window_s(1.5, 1.4) == pytest.approx(2.1)
    world = WorldMap(200, 200, WALL)
    # Distances 10 and 40 to the wall: 1/10 and 0 (outside delta) -> mean 0.05.
    assert obstacle_density(np.array([[90.0, 50], [60.0, 50]]), world, 20.0) == pytest.approx(0.05)


def _track(x0, speeds, dt=0.1, y=50.0):
    """A track moving along +x with a piecewise speed profile (one value per sample)."""
    v = np.asarray(speeds, dtype=float)
    x = x0 + np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
    t = np.arange(len(v)) * dt
    pos = np.stack([x, np.full_like(x, y)], axis=1)
    vel = np.stack([v, np.zeros_like(v)], axis=1)
    return t, pos, vel


def test_intent_classes_on_synthetic_tracks():
    world = WorldMap(200, 200, WALL)
    # Straight line at constant speed, far from the wall: maintaining.
    t, p, v = _track(10.0, [2.0] * 51)
    est = estimate_intent("T", t, p, v, world, **PARAMS)
    assert est.motion == MAINTAIN and est.probability == pytest.approx(0.5)
    assert est.eta == pytest.approx(2.0) and est.samples == 6 and est.prediction_window_s == 3.0
    # Approaching the wall and speeding up: trend.
    t, p, v = _track(70.0, [1.5] * 25 + [3.0] * 26)
    est = estimate_intent("T", t, p, v, world, **PARAMS)
    assert est.motion == TREND and est.probability > 0.6
    assert est.f_current > est.f_previous and est.v_current_mps > est.v_previous_mps
    assert est.eta < 1.6 and est.samples > 6  # eq. (11)-(12): more samples, shorter window
    # Leaving the wall (moving -x from x = 98) and slowing down: reverse.
    t, p, v = _track(0.0, [3.0] * 25 + [1.5] * 26)
    p[:, 0] = 98.0 - p[:, 0]
    v[:, 0] = -v[:, 0]
    est = estimate_intent("T", t, p, v, world, **PARAMS)
    assert est.motion == REVERSE and est.probability < 0.4


def test_lce_line_is_the_principal_axis_in_the_direction_of_motion():
    rng = np.random.default_rng(0)
    s = np.linspace(0, 20, 12)
    d = np.array([math.cos(0.3), math.sin(0.3)])
    pts = 50 + s[:, None] * d + rng.normal(0, 0.3, (12, 2))
    line = lce_line(pts, 50.0)
    assert abs(float(line.direction @ d)) == pytest.approx(1.0, abs=2e-3)
    assert float(line.direction @ d) > 0
    assert line.covered == 12
    assert np.linalg.norm(line.end_m - pts[-1]) < 1.0


def test_resample_window_takes_h_evenly_spaced_samples():
    t = np.arange(0, 6.01, 0.1)
    pos = np.stack([t * 2.0, np.zeros_like(t)], axis=1)
    s = resample_window(t, pos, 6.0, 2.5, 6)
    assert s[:, 0].tolist() == pytest.approx([7.0, 8.0, 9.0, 10.0, 11.0, 12.0])


def test_prediction_branches_round_an_obstacle_with_angle_then_count_probabilities():
    world = WorldMap(300, 300, [[(140, 90), (160, 90), (160, 130), (140, 130)]])
    # Moving east along y = 100, toward a block spanning y 90..130: the lower edge is closer.
    pts = np.stack([np.linspace(80, 100, 12), np.full(12, 100.0)], axis=1)
    line = lce_line(pts, 50.0)
    paths = predict_paths("T", line, 2.5, 40.0, world)
    assert len(paths) == 2
    left, right = paths  # left goes round the top (y 130), right round the bottom (y 90)
    assert left.points_m[:, 1].max() > 130 and right.points_m[:, 1].min() < 90
    assert right.probability > left.probability
    assert left.probability + right.probability == pytest.approx(1.0)
    for p in paths:
        assert not world.inside_obstacle(p.points_m).any()
    # Eq. (6): after the target went round the top three times, the top branch dominates.
    mem = BranchMemory()
    for _ in range(3):
        mem.record(("T", 0), 0)
    left2, right2 = predict_paths("T", line, 2.5, 40.0, world, mem)
    assert left2.probability == pytest.approx((3 + left.probability) / 4)
    assert left2.probability > right2.probability


def test_straight_prediction_without_obstacles_runs_at_the_target_speed():
    pts = np.stack([np.linspace(0, 10, 12), np.full(12, 5.0)], axis=1)
    (path,) = predict_paths("T", lce_line(pts, 50.0), 2.0, 10.0, WorldMap(100, 100, []))
    assert path.probability == 1.0
    assert path.points_m[-1] == pytest.approx([30.0, 5.0], abs=0.2)
    assert path.times_s[-1] == pytest.approx(10.0)


# ----------------------------------------------------------------------------- intent, by hand

from planner.predict.intent import IntentEstimate, window  # noqa: E402
from planner.predict.trunk import LceLine, PredictedPath, _polyline  # noqa: E402


def test_window_is_half_open_and_consecutive_windows_share_no_sample():
    """(end - length, end]: the sample at end - length belongs to the previous window only."""
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert window(t, 4.0, 2.0).tolist() == [False, False, False, True, True]
    assert window(t, 2.0, 2.0).tolist() == [False, True, True, False, False]
    # 10 Hz over 2.5 s: 25 samples in each window, none in both, the float steps of t aside.
    t = np.arange(51) * 0.1
    cur, prev = window(t, t[-1], 2.5), window(t, t[-1] - 2.5, 2.5)
    assert cur.sum() == 25 and prev.sum() == 25 and not (cur & prev).any()
    assert np.nonzero(cur)[0].tolist() == list(range(26, 51))
    assert np.nonzero(prev)[0].tolist() == list(range(1, 26))


def test_window_boundaries_allow_a_float_step_of_one_nanosecond():
    """Times within 1e-9 s of a boundary count as on it: end itself is in, end - length out."""
    t = np.array([1.0 + 0.5e-9, 1.0 + 2e-9, 3.0 - 1e-6, 3.0 + 0.5e-9, 3.0 + 2e-9])
    assert window(t, 3.0, 2.0).tolist() == [False, True, True, True, False]
    assert window(np.array([]), 1.0, 1.0).tolist() == []
    # Exactly at the tolerance: end - length + 1e-9 is out (open), end + 1e-9 still in (closed).
    t = np.array([3.0 - 2.0 + 1e-9, 3.0 + 1e-9])
    assert window(t, 3.0, 2.0).tolist() == [False, True]


def test_obstacle_density_eq10_boundaries_and_clamp():
    """Eq. (10): 1/d for d <= delta (d = delta counts), 0 beyond; 1/max(d, 0.5 m) near contact."""
    world = WorldMap(200, 200, WALL)
    # d = 20 (= delta): 1/20; d = 20.5: 0; d = 0.2: 1/0.5; d = 0 (on the wall): 1/0.5; d = 0.5: 2.
    pts = np.array([[80.0, 50], [79.5, 50], [99.8, 50], [100.0, 50], [99.5, 50]])
    assert obstacle_density(pts, world, 20.0) == pytest.approx((0.05 + 0 + 2 + 2 + 2) / 5)
    # d = 1: 1/1 (the clamp acts below 0.5 m only).
    assert obstacle_density(np.array([[99.0, 50]]), world, 20.0) == pytest.approx(1.0)
    assert obstacle_density(np.array([[79.5, 50]]), world, 20.5) == pytest.approx(1 / 20.5)
    # No samples, or no obstacles: exactly 0 (not nan).
    assert obstacle_density(np.zeros((0, 2)), world, 20.0) == 0.0
    assert obstacle_density(np.array([[99.0, 50]]), WorldMap(200, 200, []), 20.0) == 0.0


def test_eta_sample_count_and_window_by_hand():
    """Eq. (11)-(13)."""
    assert eta(0.3) == pytest.approx(2.5 - 0.3 - 0.2)  # reverse motion: 2
    assert eta(0.7) == pytest.approx(2.5 - 0.7 - 0.2)  # 1.6
    assert sigmoid(-2.0) == pytest.approx(1 / (1 + math.exp(2.0)))
    assert sample_count(12, 1.6) == 8  # 7.5 -> 8
    assert sample_count(13, 2.0) == 6  # 6.5 -> 6 (round half to even)
    assert sample_count(2, 2.0) == 2 and sample_count(1, 1.0) == 2  # at least 2
    assert prediction_window_s(2.0, 1.6) == pytest.approx(3.2)


def _hand_track():
    """51 samples at 10 Hz (t = 0 .. 5 s) by a wall at x = 100..110 (delta = 20 m).

    Sample 0 (t = 0) is in neither window: speed 10, at x = 99.9 (density 2).
    Previous window, samples 1..25 (t = 0.1 .. 2.5): speed 2 except sample 25 (t = 2.5, on the
    boundary) at 5; x = 90 (d = 10: 0.1) for samples 1..20 and 25, x = 70 (d = 30 > delta: 0)
    for 21..24.  Current window, samples 26..50: speed 3 except sample 50 at 4; x = 95 (d = 5:
    0.2) except sample 26 at x = 99.8 (d = 0.2, clamped to 0.5: 2).
    """
    t = np.arange(51) * 0.1
    speed = np.array([10.0] + [2.0] * 24 + [5.0] + [3.0] * 24 + [4.0])
    x = np.array([99.9] + [90.0] * 20 + [70.0] * 4 + [90.0] + [99.8] + [95.0] * 24)
    pos = np.stack([x, np.full(51, 50.0)], axis=1)
    vel = np.stack([np.zeros(51), speed], axis=1)  # moving along +y: |v| = speed
    return t, pos, vel


def test_estimate_intent_eq8_to_eq13_by_hand_on_a_synthetic_track():
    world = WorldMap(200, 200, WALL)
    t, pos, vel = _hand_track()
    est = estimate_intent(
        "T9", t, pos, vel, world, alpha=0.5, beta=2.0, delta_m=20.0, dt_o_s=2.5, h_bar=12,
        dt_p_bar_s=1.5,
    )  # fmt: skip
    v_cur = (24 * 3.0 + 4.0) / 25  # 3.04
    v_prev = (24 * 2.0 + 5.0) / 25  # 2.12
    f_cur = (2.0 + 24 * 0.2) / 25  # 0.272
    f_prev = (21 * 0.1 + 4 * 0.0) / 25  # 0.084
    x = 0.5 * (v_cur - v_prev) + 2.0 * (f_cur - f_prev)  # 0.46 + 0.376 = 0.836
    f = 1 / (1 + math.exp(-x))  # 0.6976
    e = 2.5 - f - abs(f - 0.5)  # 1.6048
    assert isinstance(est, IntentEstimate) and est.target_id == "T9"
    assert est.time_s == pytest.approx(5.0)
    assert est.v_current_mps == pytest.approx(v_cur, abs=1e-12)
    assert est.v_previous_mps == pytest.approx(v_prev, abs=1e-12)
    assert est.f_current == pytest.approx(f_cur, abs=1e-12)
    assert est.f_previous == pytest.approx(f_prev, abs=1e-12)
    assert est.x == pytest.approx(0.836, abs=1e-12)
    assert est.probability == pytest.approx(f, abs=1e-12) and est.motion == TREND
    assert est.eta == pytest.approx(e, abs=1e-12)
    assert est.samples == round(12 / e) == 7
    assert est.prediction_window_s == pytest.approx(1.5 * e, abs=1e-12)


def test_estimate_intent_reverse_and_the_maintain_band_edges():
    world = WorldMap(200, 200, WALL)
    t, pos, vel = _hand_track()
    kw = dict(delta_m=20.0, dt_o_s=2.5, h_bar=12, dt_p_bar_s=1.5)
    # alpha = -1: x = -(3.04 - 2.12) = -0.92 -> f = 0.285, reverse, eta = 2 (eq. 11).
    est = estimate_intent("T", t, pos, vel, world, alpha=-1.0, beta=0.0, **kw)
    assert est.x == pytest.approx(-0.92) and est.motion == REVERSE
    assert est.eta == pytest.approx(2.0) and est.samples == 6
    # Only the density term: x = 3 (0.272 - 0.084) = 0.564.
    est = estimate_intent("T", t, pos, vel, world, alpha=0.0, beta=3.0, **kw)
    assert est.x == pytest.approx(0.564)
    assert est.probability == pytest.approx(1 / (1 + math.exp(-0.564)))
    band = abs(est.probability - 0.5)  # 0.1374: the band's edge itself
    at = estimate_intent("T", t, pos, vel, world, alpha=0.0, beta=3.0, maintain_band=band, **kw)
    assert at.motion == MAINTAIN  # |f - 0.5| <= band
    below = estimate_intent(
        "T", t, pos, vel, world, alpha=0.0, beta=3.0, maintain_band=band - 1e-9, **kw
    )
    assert below.motion == TREND
    # The default band is 0.025: f = sigmoid(0.12) = 0.530 is already trend, 0.51 maintaining.
    small = estimate_intent("T", t, pos, vel, world, alpha=0.12 / 0.92, beta=0.0, **kw)
    assert small.probability == pytest.approx(1 / (1 + math.exp(-0.12))) and small.motion == TREND
    tiny = estimate_intent("T", t, pos, vel, world, alpha=0.04 / 0.92, beta=0.0, **kw)
    assert tiny.motion == MAINTAIN


def test_estimate_intent_without_a_previous_window_is_maintaining():
    """A track younger than one window: the previous window falls back to the current one."""
    world = WorldMap(200, 200, WALL)
    t, pos, vel = _hand_track()
    t, pos, vel = t[26:] - t[26], pos[26:], vel[26:]  # 25 samples, t = 0 .. 2.4 s
    est = estimate_intent("T", t, pos, vel, world, **PARAMS)
    assert est.v_current_mps == pytest.approx(76 / 25) == est.v_previous_mps
    assert est.f_current == pytest.approx(6.8 / 25) == est.f_previous
    assert est.x == 0.0 and est.motion == MAINTAIN and est.time_s == pytest.approx(2.4)
    # An empty track: time 0, speed 0, density 0.
    empty = estimate_intent("T", np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)), world, **PARAMS)
    assert (empty.time_s, empty.v_current_mps, empty.f_current, empty.x) == (0.0, 0.0, 0.0, 0.0)
    assert empty.motion == MAINTAIN and empty.samples == 6


# ----------------------------------------------------------------------------- trunk, by hand


def test_resample_window_starts_at_the_first_sample_of_a_young_track():
    """A track younger than the window is not extrapolated backwards (max(t_0, end - length))."""
    t = np.array([1.0, 2.0, 3.0])
    pos = np.stack([10.0 * t, -t], axis=1)
    s = resample_window(t, pos, 3.0, 5.0, 5)  # linspace(1, 3, 5)
    assert s == pytest.approx(np.array([[10, -1], [15, -1.5], [20, -2], [25, -2.5], [30, -3]]))
    assert resample_window(t, pos, 3.0, 1.0, 3) == pytest.approx(
        np.array([[20, -2], [25, -2.5], [30, -3]])
    )


def test_lce_line_points_along_the_motion_even_when_it_runs_backwards():
    """The principal axis has no sign: L_o is turned to the direction of motion (first -> last)."""
    pts = np.stack([np.linspace(100.0, 80.0, 11), np.full(11, 7.0)], axis=1)  # moving -x
    line = lce_line(pts, 5.0)
    assert line.direction.tolist() == pytest.approx([-1.0, 0.0], abs=1e-12)
    assert line.start_m.tolist() == pytest.approx([100.0, 7.0])
    assert line.end_m.tolist() == pytest.approx([80.0, 7.0])
    assert line.centre_m.tolist() == pytest.approx([90.0, 7.0])
    assert line.variance_m2 == pytest.approx(np.var(np.linspace(0.0, 20.0, 11)))  # 40
    assert line.covered == 11 and line.score == pytest.approx(1.0)
    up = lce_line(pts[:, ::-1], 5.0)  # moving -y
    assert up.direction.tolist() == pytest.approx([0.0, -1.0], abs=1e-12)


def test_lce_coverage_term_chooses_among_the_candidate_lines():
    """Eq. (7) with r = 0.5: the principal axis (-20.94 deg) has only 2 samples within r, the
    axis turned by -5 deg has 5, and wins: 13.226/13.325 * 5/6 * exp(-0.417/0.5) = 0.2576 against
    1 * 2/6 * exp(-0.504/0.5) = 0.1217 (without ℧/h the principal axis would win)."""
    s = np.array([[0.0, 2.0], [2.0, 1.0], [4.0, 1.0], [6.0, -1.0], [8.0, -2.0], [10.0, -1.0]])
    line = lce_line(s, 0.5)
    centre = s.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((s - centre).T))
    axis = vecs[:, 1] * np.sign(vecs[0, 1])  # principal axis, pointing +x like the motion
    a = math.atan2(axis[1], axis[0]) - math.radians(5.0)
    u = np.array([math.cos(a), math.sin(a)])
    assert line.direction.tolist() == pytest.approx(u.tolist(), abs=1e-9)
    d = s - centre
    perp = np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])
    assert line.covered == int((perp <= 0.5).sum()) == 5
    assert line.variance_m2 == pytest.approx(float(np.var(d @ u)))
    score = np.var(d @ u) / np.var(d @ axis) * 5 / 6 * math.exp(-perp.mean() / 0.5)
    assert line.score == pytest.approx(score)
    assert line.start_m.tolist() == pytest.approx((centre + u * (d[0] @ u)).tolist())
    assert line.end_m.tolist() == pytest.approx((centre + u * (d[-1] @ u)).tolist())


def test_lce_line_of_a_standing_target():
    """All samples at one point: no axis, no motion; the line defaults to +x with score 0."""
    line = lce_line(np.full((5, 2), 3.0), 10.0)
    assert line.direction.tolist() == [1.0, 0.0]
    assert line.start_m.tolist() == [3.0, 3.0] == line.end_m.tolist()
    assert line.covered == 5 and line.score == 0.0 and line.variance_m2 == 0.0


def test_polyline_sampling_at_the_target_speed():
    pts, times = _polyline([np.array([0.0, 0.0]), np.array([3.0, 0.0]), np.array([3.0, 4.0])],
                           2.0, 1.2)  # fmt: skip
    assert times.tolist() == pytest.approx([0.0, 0.5, 1.0, 1.2])
    assert pts == pytest.approx(np.array([[0, 0], [1, 0], [2, 0], [2.4, 0]]))
    pts, times = _polyline([np.array([0.0, 0.0]), np.array([3.0, 0.0]), np.array([3.0, 4.0])],
                           4.0, 2.0)  # fmt: skip
    assert times.tolist() == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])  # horizon on the grid
    assert pts == pytest.approx(np.array([[0, 0], [2, 0], [3, 1], [3, 3], [3, 4]]))  # stops at end
    path = PredictedPath(pts, times, 1.0)
    assert path.length_m == pytest.approx(2 + math.sqrt(2) + 2 + 1) and path.branch == ""  # chords


def test_branch_memory_eq6_counts_with_the_prior_as_one_observation():
    mem = BranchMemory()
    prior = np.array([0.25, 0.75])
    assert mem.probabilities(("T", 2), prior).tolist() == pytest.approx([0.25, 0.75])
    mem.record(("T", 2), 0)
    mem.record(("T", 2), 0)
    mem.record(("T", 2), 1)
    mem.record(("U", 2), 1)
    assert mem.counts == {("T", 2): [2, 1], ("U", 2): [0, 1]}
    assert mem.probabilities(("T", 2), prior).tolist() == pytest.approx([2.25 / 4, 1.75 / 4])


def _east_line(end_x=100.0, y=100.0):
    pts = np.stack([np.linspace(end_x - 20.0, end_x, 12), np.full(12, y)], axis=1)
    return lce_line(pts, 50.0)


def _grown_box_vertices(x0, y0, x1, y1, r=2.0):
    """The vertices of a box grown by r with 4 segments per quarter circle (by hand)."""
    out = []
    for (cx, cy), a0 in (((x1, y0), -90), ((x1, y1), 0), ((x0, y1), 90), ((x0, y0), 180)):
        for k in range(5):
            a = math.radians(a0 + 22.5 * k)
            out.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return np.array(out)


def test_branches_go_to_the_tangent_vertices_with_probabilities_by_inverse_angle():
    """Sect. 3.1 / eq. (6): the two branches aim at the grown box's tangent vertices as seen from
    the end of L_o, and p_i is proportional to 1/θ_i."""
    world = WorldMap(300, 300, [[(140, 90), (160, 90), (160, 130), (140, 130)]])
    left, right = predict_paths("T", _east_line(), 2.5, 40.0, world)
    assert (left.branch, right.branch) == ("0:left", "0:right")
    v = _grown_box_vertices(140, 90, 160, 130) - [100.0, 100.0]
    ang = np.arctan2(v[:, 1], v[:, 0])
    # Left tangent: (140 + 2 cos 135°, 130 + 2 sin 135°), 39.14°; right: at 247.5°, -16.83°.
    assert v[np.argmax(ang)].tolist() == pytest.approx([40 - math.sqrt(2), 30 + math.sqrt(2)])
    for path, theta in ((left, ang.max()), (right, ang.min())):
        first = path.points_m[1] - path.points_m[0]
        assert math.atan2(first[1], first[0]) == pytest.approx(theta, abs=1e-9)
        assert path.points_m[0].tolist() == pytest.approx([100.0, 100.0])
        assert path.length_m == pytest.approx(100.0)  # 2.5 m/s for 40 s
        assert path.times_s.tolist() == pytest.approx(np.arange(0, 40.01, 0.5).tolist())
    inv = 1 / np.array([ang.max(), -ang.min()])
    assert [left.probability, right.probability] == pytest.approx((inv / inv.sum()).tolist())


def test_branch_probability_clamps_the_angle_at_one_degree():
    """A box whose grown lower edge lies on the line: θ_right = 0 counts as 1°, and that branch
    goes on along the original direction (eastwards along the edge)."""
    world = WorldMap(300, 300, [[(140, 102), (160, 102), (160, 130), (140, 130)]])
    left, right = predict_paths("T", _east_line(), 2.0, 50.0, world)
    v = _grown_box_vertices(140, 102, 160, 130) - [100.0, 100.0]
    theta_left = float(np.arctan2(v[:, 1], v[:, 0]).max())
    inv = np.array([1 / theta_left, 1 / math.radians(1.0)])
    assert [left.probability, right.probability] == pytest.approx((inv / inv.sum()).tolist())
    assert right.points_m[:, 1] == pytest.approx(np.full(len(right.points_m), 100.0), abs=1e-6)
    assert right.points_m[-1].tolist() == pytest.approx([200.0, 100.0], abs=1e-6)


def test_branches_round_the_first_obstacle_met_not_the_farthest():
    world = WorldMap(
        400,
        300,
        [
            [(200, 60), (210, 60), (210, 140), (200, 140)],  # 0: farther, larger
            [(140, 95), (150, 95), (150, 115), (140, 115)],  # 1: met first
        ],
    )
    paths = predict_paths("T", _east_line(), 3.0, 50.0, world)
    assert [p.branch for p in paths] == ["1:left", "1:right"]
    # Obstacle 1 alone gives the same branches (the far one does not matter for the choice).
    alone = predict_paths("T", _east_line(), 3.0, 50.0, WorldMap(400, 300, [world.polygons[1]
                                                                         .exterior.coords[:-1]]))
    assert paths[0].points_m[1].tolist() == pytest.approx(alone[0].points_m[1].tolist())


def test_an_obstacle_the_target_already_hugs_does_not_branch_the_prediction():
    """The end of L_o lies within the 2 m clearance of a wall alongside: straight on."""
    world = WorldMap(300, 300, [[(50, 101), (250, 101), (250, 120), (50, 120)]])
    (path,) = predict_paths("T", _east_line(), 2.0, 10.0, world)
    assert path.probability == 1.0 and path.branch == ""
    assert path.points_m[-1].tolist() == pytest.approx([120.0, 100.0])
    # An obstacle beside the way but beyond the clearance does not branch it either.
    world = WorldMap(300, 300, [[(50, 103), (250, 103), (250, 120), (50, 120)]])
    (path,) = predict_paths("T", _east_line(), 2.0, 10.0, world)
    assert path.points_m[-1].tolist() == pytest.approx([120.0, 100.0])


def test_a_standing_target_predicts_a_point():
    (path,) = predict_paths("T", _east_line(), 0.0, 2.0, WorldMap(300, 300, []))
    assert path.length_m == pytest.approx(0.0, abs=1e-5)
    assert path.times_s.tolist() == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])


# Sample sets on which each candidate line of eq. (7) wins (found by a seeded search; each wins by
# a margin of 0.07-0.21 in score): turn of the principal axis in degrees, or "chord".
_LCE_CASES = [
    (0.0, 0.5, [[0, 2], [2, 1], [4, 1], [6, 1], [8, 0.5], [10, -0.5], [12, -1.5]]),
    (5.0, 1.0, [[0, -2], [2, -1.5], [4, -1.5], [6, 2], [8, 1.5]]),
    (-5.0, 1.0, [[0, -1.5], [2, -2], [4, 0.5], [6, -1], [8, 0.5], [10, 2]]),
    (10.0, 1.0, [[0, -1], [2, -1.5], [4, -1.5], [6, 0.5], [8, 1], [10, -2]]),
    (-10.0, 1.0, [[0, 2], [2, 1], [4, -1], [6, -2], [8, 0.5]]),
    (20.0, 1.0, [[0, -2], [2, -1], [4, 0.5], [6, 1.5], [8, -2]]),
    (-20.0, 1.5, [[0, -2], [2, 2], [4, 1.5], [6, -1], [8, -1]]),
    ("chord", 1.0, [[0, -0.5], [2, -2], [4, -0.5], [6, -1], [8, 1.5]]),
]


@pytest.mark.parametrize("backwards", [False, True])
@pytest.mark.parametrize(("turn", "radius", "samples"), _LCE_CASES)
def test_lce_line_picks_the_best_scoring_candidate(turn, radius, samples, backwards):
    """Eq. (7): the candidates are the principal axis turned by 0, ±5, ±10, ±20° and the chord;
    the score Var/Var_max · ℧/h · exp(-mean d / r) is recomputed here (numpy's eigh). Run
    backwards, the same line must point the other way (the axis follows the motion)."""
    s = np.array(samples, dtype=float)[:: -1 if backwards else 1]
    centre = s.mean(axis=0)
    d = s - centre
    _, vecs = np.linalg.eigh(np.cov(d.T))
    axis = vecs[:, 1] * np.sign(vecs[:, 1] @ (s[-1] - s[0]))
    if turn == "chord":
        u = (s[-1] - s[0]) / np.linalg.norm(s[-1] - s[0])
    else:
        a = math.atan2(axis[1], axis[0]) + math.radians(turn)
        u = np.array([math.cos(a), math.sin(a)])
    line = lce_line(s, radius)
    assert line.direction == pytest.approx(u, abs=1e-9)
    perp = np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])
    covered = int((perp <= radius).sum())
    assert line.covered == covered
    score = np.var(d @ u) / np.var(d @ axis) * covered / len(s) * math.exp(-perp.mean() / radius)
    assert line.score == pytest.approx(score, rel=1e-9)


def _line_at(origin, direction):
    """An L_o ending at ``origin`` with the given direction (only the end and the direction
    enter L_p)."""
    o = np.asarray(origin, dtype=float)
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return LceLine(o - 20 * u, u, o - 20 * u, o, 1.0, 12, 1.0)


BOX = [(140, 90), (160, 90), (160, 130), (140, 130)]


@pytest.mark.parametrize("turn_deg", [90, 180, 270])
def test_branches_turn_with_the_scene(turn_deg):
    """The block scene turned about the end of L_o by 90°, 180°, 270° (moving north, west,
    south): the same two branches, turned, with the same probabilities."""
    c, s = round(math.cos(math.radians(turn_deg))), round(math.sin(math.radians(turn_deg)))

    def rot(p):
        x, y = p[0] - 100.0, p[1] - 100.0
        return (100.0 + c * x - s * y, 100.0 + s * x + c * y)

    base = predict_paths("T", _line_at((100, 100), (1, 0)), 2.5, 40.0, WorldMap(300, 300, [BOX]))
    world = WorldMap(300, 300, [[rot(p) for p in BOX]])
    turned = predict_paths("T", _line_at((100, 100), (c, s)), 2.5, 40.0, world)
    assert [p.branch for p in turned] == ["0:left", "0:right"]
    for b, t in zip(base, turned, strict=True):
        assert t.probability == pytest.approx(b.probability, abs=1e-9)
        assert t.points_m == pytest.approx(np.array([rot(p) for p in b.points_m]), abs=1e-6)


def test_a_short_branch_ending_inside_the_clearance_goes_on_toward_its_tangent():
    """Reach 55 m, the tangents ~50 m away: going on eastwards from either tangent vertex would
    end inside the grown block, so each branch is the straight line through its tangent."""
    world = WorldMap(300, 300, [BOX])
    v = _grown_box_vertices(140, 90, 160, 130) - [100.0, 100.0]
    ang = np.arctan2(v[:, 1], v[:, 0])
    paths = predict_paths("T", _line_at((100, 100), (1, 0)), 2.5, 22.0, world)
    for path, a in zip(paths, (ang.max(), ang.min()), strict=True):
        end = np.array([100.0, 100.0]) + 55.0 * np.array([math.cos(a), math.sin(a)])
        assert path.points_m[-1] == pytest.approx(end, abs=1e-6)


def test_a_branch_along_an_edge_goes_on_in_the_original_direction():
    """From (0, 110) the top tangent is the corner point (140, 132) (the top edge is in line of
    sight's shadow boundary): from there the branch goes on east along the edge y = 132."""
    world = WorldMap(300, 300, [BOX])
    left, _ = predict_paths("T", _line_at((0, 110), (1, 0)), 4.0, 50.0, world)
    reach, out = 200.0, math.hypot(140, 22)
    assert left.points_m[-1] == pytest.approx([140.0 + reach - out, 132.0], abs=1e-6)
    assert left.points_m[:, 1].max() == pytest.approx(132.0)


def test_the_last_hull_vertex_can_be_a_tangent():
    """From (100, 86) aiming at the block's centre, the right tangent is the grown corner point
    (160, 88) (angle atan2(2, 60) = 1.91°, the smallest of all the grown vertices)."""
    world = WorldMap(300, 300, [BOX])
    v = _grown_box_vertices(140, 90, 160, 130) - [100.0, 86.0]
    assert v[np.argmin(np.arctan2(v[:, 1], v[:, 0]))] == pytest.approx([60.0, 2.0])
    _, right = predict_paths("T", _line_at((100, 86), (50, 24)), 2.0, 40.0, world)
    first = right.points_m[1] - right.points_m[0]
    assert math.atan2(first[1], first[0]) == pytest.approx(math.atan2(2, 60), abs=1e-9)


def test_an_obstacle_alongside_does_not_hide_the_one_ahead():
    """The wall the target hugs (obstacle 0) is skipped, and obstacle 1 ahead still branches."""
    world = WorldMap(300, 300, [[(50, 101), (250, 101), (250, 120), (50, 120)],
                                [(140, 60), (160, 60), (160, 99), (140, 99)]])  # fmt: skip
    paths = predict_paths("T", _line_at((100, 100), (1, 0)), 2.0, 40.0, world)
    assert [p.branch for p in paths] == ["1:left", "1:right"]


def test_a_standing_target_near_a_wall_is_not_branched():
    """Speed 0, 2.5 m before a wall (0.5 m before its clearance): nothing is met."""
    world = WorldMap(300, 300, [[(102.5, 50), (110, 50), (110, 150), (102.5, 150)]])
    (path,) = predict_paths("T", _line_at((100, 100), (1, 0)), 0.0, 2.0, world)
    assert path.probability == 1.0 and path.times_s.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert path.points_m == pytest.approx(np.full((5, 2), 100.0))


def test_polyline_horizon_within_a_nanosecond_of_a_step_is_that_step():
    seg = [np.zeros(2), np.array([10.0, 0.0])]
    assert _polyline(seg, 1.0, 2.0 + 5e-10)[1].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert _polyline(seg, 1.0, 2.0 + 1e-9)[1].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert _polyline(seg, 1.0, 2.0 + 3e-9)[1].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0, 2.0 + 3e-9]


def test_lce_chord_of_a_sub_metre_window():
    """The chord case scaled by 0.1 (samples within 1 m, r = 0.1): still the chord wins."""
    s = np.array(_LCE_CASES[-1][2], dtype=float) * 0.1
    line = lce_line(s, 0.1)
    chord = (s[-1] - s[0]) / np.linalg.norm(s[-1] - s[0])
    assert line.direction == pytest.approx(chord, abs=1e-9)


def test_lce_line_of_two_samples_is_their_axis_with_score_one():
    """Two samples: the principal axis is the chord itself (score 1 = Var/Var_max · 2/2 · e^0)."""
    line = lce_line(np.array([[0.0, 0.0], [10.0, 10.0]]), 5.0)
    assert line.direction == pytest.approx(np.array([1.0, 1.0]) / math.sqrt(2))
    assert line.score == pytest.approx(1.0) and line.variance_m2 == pytest.approx(50.0)
    small = lce_line(np.array([[0.0, 0.0], [0.3, 0.3], [0.6, 0.6]]), 5.0)
    assert small.score == pytest.approx(1.0)
    assert small.variance_m2 == pytest.approx(0.12)  # 2 · 0.18 / 3


def test_lce_coverage_counts_samples_exactly_at_the_radius():
    """℧(L) counts d_i <= r: four samples 0.5 m either side of the axis, r = 0.5: all covered."""
    s = np.array([[0.0, 0.5], [0.0, -0.5], [10.0, 0.5], [10.0, -0.5]])
    line = lce_line(s, 0.5)
    assert line.covered == 4
    assert line.score == pytest.approx(math.exp(-1.0))


@pytest.mark.parametrize(
    "heading",
    [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, -1), (1, -1), (-1, 1)],
)
def test_lce_line_follows_the_motion_in_every_heading(heading):
    """Eq. (7): L_o runs first -> last whatever sign the SVD gives the principal axis (three
    collinear samples 1 m apart: the axis is the heading, start and end the first and last)."""
    u = np.array(heading, dtype=float) / math.hypot(*heading)
    s = np.array([[5.0, 5.0]]) + np.arange(3)[:, None] * u  # 0, 1, 2 m along u
    line = lce_line(s, 1.0)
    assert line.direction.tolist() == pytest.approx(u.tolist(), abs=1e-12)
    assert line.start_m.tolist() == pytest.approx(s[0].tolist(), abs=1e-12)
    assert line.end_m.tolist() == pytest.approx(s[-1].tolist(), abs=1e-12)
    assert line.score == pytest.approx(1.0) and line.covered == 3


def test_estimate_intent_reads_float32_times_at_double_precision():
    """Windows (eq. 8-13) of float32 times: the 1 ns boundary tolerance still holds. Times 0, 1,
    2 s, Δt_o = 1 + 1.1e-8 s: the boundary now - Δt_o = 1 - 1.1e-8 lies 11 ns before the sample
    at 1 s, so that sample is in the current window (1, 2 s; speeds 2 and 4 -> 3) and only the
    sample at 0 in the previous one (speed 1). Compared in float32, 1 - 1e-8 rounds to 1.0 and
    the sample at 1 s would move to the previous window."""
    t = np.array([0.0, 1.0, 2.0], dtype=np.float32)
    pos = np.array([[10.0, 10.0], [11.0, 10.0], [13.0, 10.0]])
    vel = np.array([[1.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    est = estimate_intent(
        "T", t, pos, vel, WorldMap(200, 200, []), alpha=1.0, beta=0.0, delta_m=20.0,
        dt_o_s=1.0 + 1.1e-8, h_bar=12, dt_p_bar_s=1.5,
    )  # fmt: skip
    assert est.v_current_mps == pytest.approx(3.0, abs=1e-12)
    assert est.v_previous_mps == pytest.approx(1.0, abs=1e-12)
    assert est.x == pytest.approx(2.0, abs=1e-12) and est.time_s == 2.0


def test_estimate_intent_speeds_of_float32_velocities_are_double_precision_norms():
    """ṽ is the mean |v| in float64 even when the fused velocities arrive as float32 (a float32
    norm of (0.1, 0.2) differs from the double one by ~9e-9)."""
    vel32 = np.array([[0.1, 0.2], [0.3, 0.7]], dtype=np.float32)
    v64 = vel32.astype(np.float64)
    expected = float(np.mean(np.sqrt(v64[:, 0] ** 2 + v64[:, 1] ** 2)))
    est = estimate_intent(
        "T", np.array([0.0, 0.1]), np.array([[10.0, 10.0], [10.0, 10.1]]), vel32,
        WorldMap(200, 200, []), **PARAMS,
    )  # fmt: skip
    assert est.v_current_mps == pytest.approx(expected, rel=1e-13, abs=0)
    assert est.v_previous_mps == est.v_current_mps  # no previous window: the current one


def test_lce_line_of_a_window_within_a_nanometre_is_a_standing_target():
    """Samples spread by at most 1e-9 m (exactly) have no axis: the default +x is kept (no SVD of
    rounding noise), and no other candidate beats it by more than the 1e-12 score margin."""
    line = lce_line(np.array([[0.0, 1e-9], [0.0, -1e-9]]), 1.0)
    assert line.direction.tolist() == [1.0, 0.0]
    assert line.score == 0.0 and line.covered == 2


def test_lce_line_of_float32_samples_is_computed_in_double_precision():
    """Eq. (7) on float32 samples: the direction is the float64 principal axis (numpy's eigh of the
    covariance) to 1e-12, not a float32 one (off by ~1e-8)."""
    s32 = np.array([[0.0, 0.0], [1.1, 2.3], [2.2, 4.1], [3.3, 6.7]], dtype=np.float32)
    s = s32.astype(np.float64)
    _, vecs = np.linalg.eigh(np.cov((s - s.mean(axis=0)).T))
    axis = vecs[:, 1] * np.sign(vecs[:, 1] @ (s[-1] - s[0]))
    line = lce_line(s32, 50.0)
    assert line.direction.tolist() == pytest.approx(axis.tolist(), rel=0, abs=1e-13)


# A U-shaped block open to the north: west arm x 140..150 (top y 130), floor y 60..70, east arm
# x 200..210 (top y 130 + east_top).
def _u_block(east_top):
    return [(140, 60), (210, 60), (210, 130 + east_top), (200, 130 + east_top), (200, 70),
            (150, 70), (150, 130), (140, 130)]  # fmt: skip


def test_a_branch_along_an_edge_ends_before_a_later_arm_of_the_obstacle():
    """From (0, 110) east at 4 m/s for 40 s (reach 160 m): the left tangent is the grown west arm's
    corner point (140, 132) (out = hypot(140, 22) = 141.72 m); the branch goes on east along
    y = 132 for the remaining 160 - 141.72 = 18.28 m, which stops short of the east arm (grown
    from x = 198): it is not turned away by a part of the obstacle it never reaches."""
    world = WorldMap(300, 300, [_u_block(5.0)])
    left, _ = predict_paths("T", _line_at((0, 110), (1, 0)), 4.0, 40.0, world)
    out = math.hypot(140, 22)
    assert left.points_m[-1] == pytest.approx([140.0 + 160.0 - out, 132.0], abs=1e-6)


def test_a_branch_that_would_cut_an_obstacle_by_half_a_millimetre_turns_to_its_tangent():
    """As above but reach 240 m and the east arm's top 0.5 mm higher than the west one's: going on
    along y = 132 would cut 0.5 mm into the grown east arm (x 200..210), so the branch goes
    straight through its tangent vertex (140, 132) instead: end (0, 110) + 240 (140, 22)/141.72."""
    world = WorldMap(300, 300, [_u_block(0.0005)])
    left, _ = predict_paths("T", _line_at((0, 110), (1, 0)), 4.0, 60.0, world)
    out = math.hypot(140, 22)
    end = [240.0 * 140 / out, 110.0 + 240.0 * 22 / out]
    assert left.points_m[-1] == pytest.approx(end, abs=1e-6)


def test_a_branch_whose_tangent_is_within_a_metre_goes_on_the_full_reach():
    """The end of L_o 2.3 m from the grown block's south-west corner (centre (140, 90)), heading
    north-east into it: the left tangent is the grown corner vertex at 202.5° (0.885 m away),
    going on north-east from it would enter the block, so the branch is the straight line from
    the origin through that vertex, of full length 2 m/s · 10 s = 20 m."""
    world = WorldMap(300, 300, [BOX])
    o = np.array([140.0, 90.0]) - 2.3 * np.array([math.sqrt(0.5), math.sqrt(0.5)])
    v = _grown_box_vertices(140, 90, 160, 130) - o
    ang = (np.arctan2(v[:, 1], v[:, 0]) - math.pi / 4 + math.pi) % (2 * math.pi) - math.pi
    tangent = v[np.argmax(ang)]
    assert tangent.tolist() == pytest.approx(
        [2.3 * math.sqrt(0.5) - 2 * math.cos(math.radians(22.5)),
         2.3 * math.sqrt(0.5) - 2 * math.sin(math.radians(22.5))]  # fmt: skip
    )
    assert np.linalg.norm(tangent) < 1.0
    left, _ = predict_paths("T", _line_at(o, (1, 1)), 2.0, 10.0, world)
    end = o + 20.0 * tangent / np.linalg.norm(tangent)
    assert left.points_m[-1] == pytest.approx(end, abs=1e-6)
    assert left.length_m == pytest.approx(20.0)


def test_lce_line_offers_no_chord_when_first_and_last_sample_are_a_nanometre_apart():
    """A looping window (first and last samples exactly 1e-9 m apart) has no chord direction: the
    candidates of eq. (7) are only the turned principal axes, although the chord (+x) would score
    higher (recomputed here with numpy's eigh, r = 0.5)."""
    s = np.array([[0.0, 0.0], [-4.0, 5.0], [-4.0, 2.0], [6.0, 3.0], [1e-9, 0.0]])
    d = s - s.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov(d.T))
    axis = vecs[:, 1] * np.sign(vecs[:, 1] @ (s[-1] - s[0]))

    def score(u):
        perp = np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])
        covered = (perp <= 0.5).sum()
        return np.var(d @ u) / np.var(d @ axis) * covered / 5 * math.exp(-perp.mean() / 0.5)

    a0 = math.atan2(axis[1], axis[0])
    turned = [np.array([math.cos(a0 + math.radians(t)), math.sin(a0 + math.radians(t))])
              for t in (0, 5, -5, 10, -10, 20, -20)]  # fmt: skip
    best = max(turned, key=score)
    assert score(np.array([1.0, 0.0])) > score(best) + 1e-4  # the chord would win
    line = lce_line(s, 0.5)
    assert line.direction.tolist() == pytest.approx(best.tolist(), abs=1e-9)
    assert line.score == pytest.approx(score(best), rel=1e-9)
