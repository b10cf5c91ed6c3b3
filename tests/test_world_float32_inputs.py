"""The world model computes in double precision whatever width its inputs arrive in.

Positions, headings and covariances may come in as float32 (the width of a MAVLink field, of a
log saved compactly) or as integers (whole metres, a policy's whole-radian turn). The functions of
planner/world/ convert them to float64 first (``dtype=float``), so that eq. (1)'s wrap and turn
limit, the arena bounds, the Sect. 2.4 separations and the fusion after eq. (3) keep float64
precision and return float64 arrays. Each expected value below is computed independently, in
Python floats, from the float32 value's exact float64 conversion.
"""

import math

import numpy as np
import pytest

from planner.world.fusion import fuse
from planner.world.geometry import WorldMap
from planner.world.kinematics import clamp_heading_change, turn_toward, wrap_angle_rad
from planner.world.separation import pairwise_separation_m


def _exact(values32):
    """The float64 values a float32 array holds exactly, as Python floats."""
    return [float(v) for v in np.asarray(values32, dtype=np.float32).ravel()]


def test_wrap_angle_of_float32_headings_is_computed_in_double():
    """Eq. (1)'s heading wrap to [-pi, pi): adding pi in float32 would cost ~1e-7 rad."""
    angles32 = np.array([3 * math.pi / 2, 1.0, 2.5, -4.0, 7.0], dtype=np.float32)
    got = wrap_angle_rad(angles32)
    assert got.dtype == np.float64
    expected = [(a + math.pi) % (2 * math.pi) - math.pi for a in _exact(angles32)]
    assert got.tolist() == pytest.approx(expected, abs=1e-12)


def test_turn_limit_from_a_float32_rate_is_rate_times_dt_in_double():
    """A float32 rate of 0.7 rad/s for 0.1 s bounds the turn to float64(r32) * 0.1 rad, not to
    the float32 product (1.5e-9 rad apart)."""
    rate32 = np.array([0.7], dtype=np.float32)
    got = turn_toward(np.array([0.0]), np.array([1.0]), rate32, 0.1)
    (limit,) = [r * 0.1 for r in _exact(rate32)]
    assert got.dtype == np.float64
    assert got[0] == pytest.approx(limit, abs=1e-15)
    # The other way round (command -1 rad): the same bound, negative.
    got = turn_toward(np.array([0.0]), np.array([-1.0]), rate32, 0.1)
    assert got[0] == pytest.approx(-limit, abs=1e-15)


def test_integer_heading_changes_are_clamped_into_a_float_array():
    """Whole-radian actions and limits still give a float action array: a later fractional
    correction of it (as the safety filter makes to its copy) must not be truncated."""
    out = clamp_heading_change(np.array([2, -3, 0, 1]), np.array([1, 1, 1, 2]))
    assert out.dtype == np.float64
    assert out.tolist() == [1.0, -1.0, 0.0, 1.0]
    out[0] -= 0.25
    assert out[0] == 0.75


def test_a_float32_point_just_beyond_the_arena_edge_is_outside():
    """float32(250.3) = 250.30000305 m lies 3 um beyond a 250.3 m arena edge: outside. Comparing
    in float32 (the edge rounded with it) would call it inside."""
    w = WorldMap(250.3, 300.7, [])
    (x_beyond,) = _exact([250.3])
    (y_beyond,) = _exact([300.7])
    assert x_beyond > 250.3 and y_beyond > 300.7  # the premise, in float64
    pts32 = np.array([[250.3, 10.0], [10.0, 300.7], [250.0, 300.0]], dtype=np.float32)
    assert w.inside_arena(pts32).tolist() == [False, False, True]


def test_separations_of_float32_positions_are_double_precision_distances():
    """Sect. 2.4's UAV-UAV distances: the float32 positions' exact values, hypot in float64."""
    p32 = np.array([[0.0, 0.0], [1.0, 1.0], [0.1, 0.7]], dtype=np.float32)
    d = pairwise_separation_m(p32)
    assert d.dtype == np.float64
    xy = np.array(_exact(p32)).reshape(3, 2).tolist()
    for i in range(3):
        for j in range(3):
            if i == j:
                assert d[i, j] == math.inf
            else:
                want = math.hypot(xy[i][0] - xy[j][0], xy[i][1] - xy[j][1])
                assert d[i, j] == pytest.approx(want, rel=1e-15, abs=0.0)


def _two_station_estimates32():
    xs32 = np.array([[0.1, 0.2, 0.3, 0.4], [0.2, 0.7, 1.1, -0.3]], dtype=np.float32)
    variances32 = np.array([0.1, 0.3], dtype=np.float32)
    ps32 = np.stack([np.eye(4, dtype=np.float32) * v for v in variances32])
    return xs32, ps32, np.array(_exact(xs32)).reshape(2, 4), _exact(variances32)


def test_average_fusion_of_float32_estimates_is_computed_in_double():
    """X̂ = (1/Z) Σ_j X̂_ij and P = (1/Z²) Σ_j P_ij, in float64 from the float32 inputs."""
    xs32, ps32, xs, (p1, p2) = _two_station_estimates32()
    state, cov = fuse(xs32, ps32, "average")
    assert state.dtype == np.float64 and cov.dtype == np.float64
    expected = [(xs[0, k] + xs[1, k]) / 2 for k in range(4)]
    assert state.tolist() == pytest.approx(expected, rel=1e-15, abs=0.0)
    assert np.diag(cov).tolist() == pytest.approx([(p1 + p2) / 4] * 4, rel=1e-15, abs=0.0)
    assert cov[0, 1] == 0.0


def test_information_fusion_of_float32_estimates_is_computed_in_double():
    """P = (Σ_j P_ij^-1)^-1 and X̂ = P Σ_j P_ij^-1 X̂_ij, by hand for diagonal covariances."""
    xs32, ps32, xs, (p1, p2) = _two_station_estimates32()
    state, cov = fuse(xs32, ps32, "inverse_covariance")
    assert state.dtype == np.float64 and cov.dtype == np.float64
    var = 1.0 / (1.0 / p1 + 1.0 / p2)
    expected = [var * (xs[0, k] / p1 + xs[1, k] / p2) for k in range(4)]
    assert state.tolist() == pytest.approx(expected, rel=1e-13, abs=0.0)
    assert np.diag(cov).tolist() == pytest.approx([var] * 4, rel=1e-13, abs=0.0)
