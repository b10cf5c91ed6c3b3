"""Eq. (3) observation model, per-station Kalman filters (filterpy), and the two fusions."""

import numpy as np
import pytest

from planner.config import GroundStationSpec
from planner.world.fusion import FusionCenter, fuse, observe
from planner.world.target_motion import transition_matrix

STATIONS = [GroundStationSpec(f"GS{j}", (0.0, 0.0), 3.0, 0.5) for j in range(4)]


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
    kf = fc.filters[(0, "T")]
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
