"""Eq. (3) observation model, per-station Kalman filters (filterpy), and the two fusions."""

import numpy as np
import pytest

from planner.config import GroundStationSpec
from planner.world.fusion import FusionCenter, fuse, gain_schedule, make_station_filter, observe
from planner.world.target_motion import transition_matrix

STATIONS = [GroundStationSpec(f"GS{j}", (0.0, 0.0), 3.0, 0.5) for j in range(4)]


@pytest.fixture(autouse=True)
def _fresh_schedules():
    """Each test makes its own gain schedules: none is left from another test (or process)."""
    gain_schedule.cache_clear()
    yield
    gain_schedule.cache_clear()


def test_average_fusion_hand_values():
    xs = np.array([[0.0, 0, 1, 0], [2.0, 4, 1, 0], [4.0, 2, 1, 3]])
    ps = np.stack([np.eye(4) * v for v in (1.0, 2.0, 3.0)])
    state, cov = fuse(xs, ps, "average")
    assert state.tolist() == pytest.approx([2.0, 2.0, 1.0, 1.0])
    assert cov[0, 0] == pytest.approx((1 + 2 + 3) / 9)


def test_inverse_covariance_fusion_hand_values():
    # Variances 1 and 3: weights 3/4 and 1/4; fused variance 3/4.
    xs = np.array([[0.0, 0, 0, 0], [4.0, 8, 0, 0]])
    ps = np.stack([np.eye(4), 3 * np.eye(4)])
    state, cov = fuse(xs, ps, "inverse_covariance")
    assert state.tolist() == pytest.approx([1.0, 2.0, 0.0, 0.0])
    assert cov[0, 0] == pytest.approx(0.75)


def test_filter_uses_gamma_and_identity_h():
    fc = FusionCenter(STATIONS[:1], ["T"], 0.1, 0.5)
    fc.update("T", np.array([[0.0, 0.0, 1.0, 0.0]]))
    kf = fc.tracks[(0, "T")].schedule._filter
    assert kf.F.tolist() == transition_matrix(0.1).tolist()
    assert kf.H.tolist() == np.eye(4).tolist()
    assert kf.R.diagonal().tolist() == pytest.approx([9.0, 9.0, 0.25, 0.25])


@pytest.mark.parametrize("method", ["average", "inverse_covariance"])
def test_fused_rmse_below_raw_observation_noise(method):
    # A target on a curving path at ~2.5 m/s, observed at 10 Hz for 60 s by four stations.
    rng = np.random.default_rng(5)
    fc = FusionCenter(STATIONS, ["T"], 0.1, 0.5, method)
    raw_err, fused_err = [], []
    for k in range(600):
        t = 0.1 * k
        truth = np.array([2.5 * t, 20 * np.sin(t / 10), 2.5, 2.0 * np.cos(t / 10)])
        z = observe(truth, STATIONS, rng)
        fc.update("T", z)
        raw_err.append(np.linalg.norm(z[:, :2] - truth[:2], axis=1) ** 2)
        if k >= 20:  # after the filters have settled
            fused_err.append(np.sum((fc.fused("T", t).position_m - truth[:2]) ** 2))
    raw_rmse = float(np.sqrt(np.mean(raw_err)))
    fused_rmse = float(np.sqrt(np.mean(fused_err)))
    assert raw_rmse == pytest.approx(3.0 * np.sqrt(2), rel=0.05)  # sigma_p per axis = 3 m
    assert fused_rmse < 0.5 * raw_rmse


def _textbook_q(dt, q):
    """White-noise-acceleration process noise for [x, y, vx, vy], written out by hand:
    per axis q^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]], the axes independent."""
    a, b, c = dt**4 / 4, dt**3 / 2, dt**2
    return q**2 * np.array(
        [[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]], dtype=float
    )


def _textbook_kalman(zs, dt, q, sp, sv):
    """An independent Kalman filter (plain numpy, textbook equations) started on zs[0] with
    P0 = R, then predict + update on each later observation. Returns the final x and P."""
    F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    R = np.diag([sp**2, sp**2, sv**2, sv**2])
    Q = _textbook_q(dt, q)
    x = np.array(zs[0], dtype=float)
    P = R.copy()
    for z in zs[1:]:
        x = F @ x  # predict
        P = F @ P @ F.T + Q
        S = P + R  # H = I
        K = np.linalg.solve(S.T, P.T).T  # P S^-1
        x = x + K @ (np.asarray(z, dtype=float) - x)  # update
        P = (np.eye(4) - K) @ P
    return x, P


def test_filter_matrices_by_hand():
    # dt = 0.5 s, q = 0.7 m/s^2, sigma_p = 2.5 m, sigma_v = 0.4 m/s.
    st = GroundStationSpec("GS", (0.0, 0.0), 2.5, 0.4)
    fc = FusionCenter([st], ["T"], 0.5, 0.7)
    z0 = np.array([10.0, -4.0, 1.5, 0.25])
    fc.update("T", z0[None])
    track = fc.tracks[(0, "T")]
    kf = track.schedule._filter
    # Q = 0.49 * [[1/64, 1/16], [1/16, 1/4]] per axis.
    assert kf.Q == pytest.approx(_textbook_q(0.5, 0.7), abs=1e-15)
    assert kf.Q[0, 0] == pytest.approx(0.49 / 64)
    assert kf.Q[0, 2] == pytest.approx(0.49 / 16)
    assert kf.Q[2, 2] == pytest.approx(0.49 / 4)
    assert kf.Q[0, 1] == 0.0 and kf.Q[0, 3] == 0.0
    # R = diag(6.25, 6.25, 0.16, 0.16); the filter starts on the first observation, P = R.
    assert kf.R == pytest.approx(np.diag([6.25, 6.25, 0.16, 0.16]), abs=1e-15)
    assert track.P == pytest.approx(np.diag([6.25, 6.25, 0.16, 0.16]), abs=1e-15)
    assert track.x.reshape(4).tolist() == z0.tolist() and track.observations == 1
    assert kf.F == pytest.approx(np.array(transition_matrix(0.5)), abs=0)


def test_one_predict_update_step_matches_the_textbook_filter():
    st = GroundStationSpec("GS", (0.0, 0.0), 2.5, 0.4)
    fc = FusionCenter([st], ["T"], 0.5, 0.7)
    zs = np.array([[10.0, -4.0, 1.5, 0.25], [11.5, -3.0, 1.0, 0.75]])
    for z in zs:
        fc.update("T", z[None])
    x_ref, p_ref = _textbook_kalman(zs, 0.5, 0.7, 2.5, 0.4)
    xs, ps = fc.station_estimates("T")
    assert xs[0] == pytest.approx(x_ref, abs=1e-10)
    assert ps[0] == pytest.approx(p_ref, abs=1e-10)
    # Hand check of one component: predicted x = 10 + 0.5 * 1.5 = 10.75; the x-vx block of
    # P- = F R F' + Q is [[6.25 + 0.04 + 0.49/64, 0.08 + 0.49/16], [., 0.16 + 0.49/4]]; the x gain
    # row of K = P- (P- + R)^-1 applied to the innovations (0.75, -0.5) gives the estimate.
    pxx = 6.25 + 0.25 * 0.16 + 0.49 / 64
    pxv = 0.5 * 0.16 + 0.49 / 16
    pvv = 0.16 + 0.49 / 4
    block = np.array([[pxx, pxv], [pxv, pvv]])
    gain = block @ np.linalg.inv(block + np.diag([6.25, 0.16]))
    x_hand = np.array([10.75, 1.5]) + gain @ np.array([11.5 - 10.75, 1.0 - 1.5])
    assert xs[0][[0, 2]] == pytest.approx(x_hand, abs=1e-10)


def test_many_steps_and_two_stations_match_the_textbook_filter():
    # Two stations with different noises, 30 observations each; both fusions from the
    # independent filters' results.
    stations = [
        GroundStationSpec("A", (0.0, 0.0), 3.0, 0.5),
        GroundStationSpec("B", (0.0, 0.0), 1.0, 2.0),
    ]
    rng = np.random.default_rng(1)
    zs = {0: [], 1: []}
    fcs = {
        m: FusionCenter(stations, ["T"], 0.1, 0.5, m) for m in ("average", "inverse_covariance")
    }
    for k in range(30):
        truth = np.array([1.0 + 0.2 * k, 2.0 - 0.1 * k, 2.0, -1.0])
        z = observe(truth, stations, rng)
        for fc in fcs.values():
            fc.update("T", z)
        zs[0].append(z[0])
        zs[1].append(z[1])
    refs = [
        _textbook_kalman(zs[j], 0.1, 0.5, *sig) for j, sig in enumerate([(3.0, 0.5), (1.0, 2.0)])
    ]
    x_ref = np.stack([r[0] for r in refs])
    p_ref = np.stack([r[1] for r in refs])
    xs, ps = fcs["average"].station_estimates("T")
    assert xs == pytest.approx(x_ref, abs=1e-9)
    assert ps == pytest.approx(p_ref, abs=1e-9)
    avg = fcs["average"].fused("T", 2.9)
    assert avg.target_id == "T" and avg.time_s == 2.9
    assert avg.state == pytest.approx(x_ref.mean(axis=0), abs=1e-9)
    assert avg.covariance == pytest.approx((p_ref[0] + p_ref[1]) / 4, abs=1e-9)
    assert avg.position_m == pytest.approx(x_ref.mean(axis=0)[:2], abs=1e-9)
    assert avg.velocity_mps == pytest.approx(x_ref.mean(axis=0)[2:], abs=1e-9)
    info = fcs["inverse_covariance"].fused("T", 2.9)
    i0, i1 = np.linalg.inv(p_ref[0]), np.linalg.inv(p_ref[1])
    cov = np.linalg.inv(i0 + i1)
    assert info.covariance == pytest.approx(cov, abs=1e-9)
    assert info.state == pytest.approx(cov @ (i0 @ x_ref[0] + i1 @ x_ref[1]), abs=1e-9)


def test_fused_velocity_estimate_converges():
    # A straight target at (2.5, -1.0) m/s; after 8 s of 10 Hz observations by four stations
    # (sigma_v = 0.5 m/s each) the fused velocity is within 0.15 m/s per axis (RMS over the
    # last 12 s), well below the raw noise, and its variance below a quarter of
    # sigma_v^2 / Z = 0.0625.
    rng = np.random.default_rng(8)
    fc = FusionCenter(STATIONS, ["T"], 0.1, 0.5)
    v = np.array([2.5, -1.0])
    errs = []
    for k in range(200):
        truth = np.concatenate([np.array([5.0, 50.0]) + v * 0.1 * k, v])
        fc.update("T", observe(truth, STATIONS, rng))
        if k >= 80:
            errs.append(fc.fused("T", 0.1 * k).velocity_mps - v)
    err = np.sqrt(np.mean(np.square(errs), axis=0))
    assert np.all(err < 0.15)
    assert np.all(fc.fused("T", 20.0).covariance.diagonal()[2:] < 0.0625 / 4)


def test_observe_draws_position_and_velocity_noise_with_their_own_sigmas():
    # Eq. (3), second line: Z = H X + w_z, w_z ~ N(0, diag(sp^2, sp^2, sv^2, sv^2)), H = I.
    stations = [
        GroundStationSpec("A", (0.0, 0.0), 3.0, 0.5),
        GroundStationSpec("B", (0.0, 0.0), 1.0, 2.0),
    ]
    truth = np.array([100.0, 200.0, 2.0, -1.0])
    z = observe(truth, stations, np.random.default_rng(4))
    assert z.shape == (2, 4)
    # The same standard-normal draws, station by station, scaled by hand.
    n = np.random.default_rng(4).normal(0.0, 1.0, size=(2, 4))
    assert z[0] == pytest.approx(truth + n[0] * [3.0, 3.0, 0.5, 0.5], abs=1e-12)
    assert z[1] == pytest.approx(truth + n[1] * [1.0, 1.0, 2.0, 2.0], abs=1e-12)
    assert observe(truth, [], np.random.default_rng(4)).shape == (0, 4)  # no station, no row
    # And statistically: 2000 draws, sample standard deviations within 7 %.
    rng = np.random.default_rng(9)
    draws = np.stack([observe(truth, stations, rng) for _ in range(2000)]) - truth
    sd = draws.std(axis=0)
    assert sd[0] == pytest.approx([3.0, 3.0, 0.5, 0.5], rel=0.07)
    assert sd[1] == pytest.approx([1.0, 1.0, 2.0, 2.0], rel=0.07)
    # Zero mean: within 4 standard errors (sigma / sqrt(2000)) on every component.
    sigma = np.array([[3.0, 3.0, 0.5, 0.5], [1.0, 1.0, 2.0, 2.0]])
    assert np.all(np.abs(draws.mean(axis=0)) < 4 * sigma / np.sqrt(2000))


def test_average_fusion_full_covariance_and_default_method():
    # (1/Z) sum of states and (1/Z^2) sum of covariances, Z = 2; "average" is the default.
    xs = np.array([[1.0, 2, 3, 4], [3.0, 6, 5, 0]])
    p0 = np.array([[4.0, 1, 0, 0], [1, 3, 0, 0], [0, 0, 2, 0.5], [0, 0, 0.5, 1]])
    p1 = np.diag([2.0, 5, 2, 3])
    state, cov = fuse(xs, np.stack([p0, p1]))
    assert state.tolist() == pytest.approx([2.0, 4.0, 4.0, 2.0])
    assert cov == pytest.approx((p0 + p1) / 4, abs=1e-15)
    assert fuse(xs[:1], p0[None])[1] == pytest.approx(p0, abs=1e-15)  # one station: itself


def test_inverse_covariance_fusion_with_correlated_covariances():
    # Information fusion against the formula solved differently: P = (A + B)^-1 with A, B the
    # information matrices; x = P (A x0 + B x1). Built from Cholesky factors, not inverses.
    rng = np.random.default_rng(2)
    l0 = np.tril(rng.normal(size=(4, 4))) + 3 * np.eye(4)
    l1 = np.tril(rng.normal(size=(4, 4))) + 2 * np.eye(4)
    p0, p1 = l0 @ l0.T, l1 @ l1.T
    xs = rng.normal(size=(2, 4))
    state, cov = fuse(xs, np.stack([p0, p1]), "inverse_covariance")
    a = np.linalg.solve(p0, np.eye(4))
    b = np.linalg.solve(p1, np.eye(4))
    expected_cov = np.linalg.solve(a + b, np.eye(4))
    assert cov == pytest.approx(expected_cov, abs=1e-10)
    assert state == pytest.approx(np.linalg.solve(a + b, a @ xs[0] + b @ xs[1]), abs=1e-10)


def test_unknown_fusion_method_is_refused():
    with pytest.raises(ValueError, match="unknown fusion method 'median'"):
        fuse(np.zeros((1, 4)), np.eye(4)[None], "median")


def test_station_estimates_only_from_stations_that_observed():
    fc = FusionCenter(STATIONS[:3], ["T", "U"], 0.1, 0.5)
    assert fc.target_ids == ("T", "U") and fc.stations == tuple(STATIONS[:3])
    assert (fc.dt_s, fc.process_noise_mps2, fc.method) == (0.1, 0.5, "average")
    with pytest.raises(KeyError, match="'T'"):
        fc.station_estimates("T")
    fc.update_station(2, "T", np.array([1.0, 2.0, 3.0, 4.0]))
    fc.update_station(0, "T", np.array([5.0, 6.0, 7.0, 8.0]))
    xs, ps = fc.station_estimates("T")
    # Station order, not arrival order; each filter starts on its own first observation.
    assert xs.tolist() == [[5.0, 6.0, 7.0, 8.0], [1.0, 2.0, 3.0, 4.0]]
    assert ps.shape == (2, 4, 4)
    assert sorted(fc.tracks) == [(0, "T"), (2, "T")]
    with pytest.raises(KeyError):
        fc.fused("U", 0.0)


def test_station_filter_state_is_a_float_column():
    # filterpy's convention: x is a (4, 1) float column, even from integer observations.
    kf = make_station_filter(STATIONS[0], np.array([1, 2, 3, 4]), 0.1, 0.5)
    assert kf.x.shape == (4, 1)
    assert kf.x.dtype == np.float64
    assert kf.x.ravel().tolist() == [1.0, 2.0, 3.0, 4.0]


def _filterpy_run(station, zs, dt, q):
    """filterpy's own filter, predict + update on every observation after the first."""
    kf = make_station_filter(station, zs[0], dt, q)
    for z in zs[1:]:
        kf.predict()
        kf.update(np.asarray(z, dtype=float).reshape(4, 1))
    return kf


def test_the_shared_schedule_gives_filterpys_numbers_to_the_last_bit():
    # 1500 observations at 10 Hz: past the step where the covariance stops changing (about
    # 1000), so the stationary end of the schedule is used too. Two targets and a station with
    # other noises share nothing but what they should.
    stations = [
        GroundStationSpec("A", (0.0, 0.0), 3.0, 0.5),
        GroundStationSpec("B", (9.0, 9.0), 1.0, 2.0),
    ]
    rng = np.random.default_rng(3)
    fc = FusionCenter(stations, ["T", "U"], 0.1, 0.5)
    zs = {(j, t): [] for j in range(2) for t in "TU"}
    for k in range(1500):
        for t, v in (("T", 1.0), ("U", -2.0)):
            z = observe(np.array([v * 0.1 * k, 3.0, v, 0.0]), stations, rng)
            fc.update(t, z)
            for j in range(2):
                zs[(j, t)].append(z[j])
    for (j, t), seq in zs.items():
        kf = _filterpy_run(stations[j], seq, 0.1, 0.5)
        track = fc.tracks[(j, t)]
        assert track.observations == 1500 and track.x.shape == (4, 1)
        assert track.x.tobytes() == kf.x.tobytes()
        assert track.P.tobytes() == kf.P.tobytes()
    a, b = fc.schedules
    assert a.stationary and b.stationary
    assert 100 < len(a.covariances) < 1500
    # The two stations' noises differ, so do their schedules; the same noises share one.
    assert a is not b and not np.array_equal(a.covariances[5], b.covariances[5])
    assert FusionCenter(stations[:1], ["V"], 0.1, 0.5).schedules[0] is a
    assert FusionCenter(stations[:1], ["V"], 0.2, 0.5).schedules[0] is not a


def test_the_schedule_before_it_is_stationary_and_a_cloned_centre():
    import copy

    st = GroundStationSpec("C", (0.0, 0.0), 2.5, 0.4)
    zs = np.random.default_rng(6).normal(size=(12, 4)) * 3.0
    fc = FusionCenter([st], ["T"], 0.5, 0.7)
    for z in zs[:6]:
        fc.update("T", z[None])
    twin = copy.deepcopy(fc)
    assert twin.schedules[0] is fc.schedules[0]  # shared, not copied
    for z in zs[6:]:
        fc.update("T", z[None])
    kf = _filterpy_run(st, zs, 0.5, 0.7)
    assert fc.tracks[(0, "T")].x.tobytes() == kf.x.tobytes()
    assert fc.tracks[(0, "T")].P.tobytes() == kf.P.tobytes()
    # The clone went on from where it was copied: its track is that of the first six.
    kf6 = _filterpy_run(st, zs[:6], 0.5, 0.7)
    assert twin.tracks[(0, "T")].x.tobytes() == kf6.x.tobytes()
    assert twin.tracks[(0, "T")].observations == 6
    # K_k of the schedule is filterpy's gain of the k-th update.
    gain, cov = fc.schedules[0].at(5)
    assert gain.tobytes() == kf6.K.tobytes() and cov.tobytes() == kf6.P.tobytes()
    assert fc.schedules[0].at(0)[0] is None
    # The schedule stops at the first repeat of P: the last two entries are the same, the one
    # before them is not, and the gain after the last, made by filterpy from there, is the last.
    sched = fc.schedules[0]
    assert sched.at(5000)[1] is sched.covariances[-1]
    assert sched.stationary and len(sched.covariances) < 5000
    assert np.array_equal(sched.covariances[-2], sched.covariances[-1])
    assert not np.array_equal(sched.covariances[-3], sched.covariances[-2])
    kf = make_station_filter(st, np.zeros(4), 0.5, 0.7)
    kf.P = sched.covariances[-1].copy()
    kf.predict()
    kf.update(np.zeros((4, 1)))
    assert kf.K.tobytes() == sched.gains[-1].tobytes()
    assert kf.P.tobytes() == sched.covariances[-1].tobytes()


def test_integer_observations_make_a_float_state():
    fc = FusionCenter(STATIONS[:1], ["T"], 0.1, 0.5)
    fc.update_station(0, "T", np.array([1, 2, 3, 4]))
    assert fc.tracks[(0, "T")].x.dtype == np.float64
    fc.update_station(0, "T", np.array([2, 2, 3, 4]))
    track = fc.tracks[(0, "T")]
    assert track.x.dtype == np.float64 and track.x.shape == (4, 1)
