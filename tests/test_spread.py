"""The prediction error model (planner/predict/spread.py): σ(t)² = σ₀² + (κ v t)², by hand."""

import math

import numpy as np
import pytest

from conftest import rice_disc_probability
from scipy.special import ndtr

from planner.predict.spread import (
    PREDICTION_GROWTH,
    closed_loop_spread_m,
    disc_probability,
    edge_probability,
    position_sigma_m,
    spread_m,
)


def test_spread_grows_with_lead_time_as_the_root_sum_of_squares():
    got = spread_m(5.0, 3.0, 0.5, np.array([0.0, 1.0, 8.0]))
    np.testing.assert_allclose(got, [5.0, math.hypot(5.0, 1.5), math.hypot(5.0, 12.0)])


def test_spread_scales_with_the_target_speed_not_with_the_map():
    grid = np.array([0.0, 10.0, 30.0])
    slow = spread_m(0.0, 1.0, PREDICTION_GROWTH, grid)
    fast = spread_m(0.0, 3.0, PREDICTION_GROWTH, grid)
    # κ v t exactly when σ₀ = 0: 0.6 · 1 · 30 = 18 m, three times that for a target 3x as fast.
    np.testing.assert_allclose(slow, [0.0, 6.0, 18.0])
    np.testing.assert_allclose(fast, 3.0 * slow)


def test_a_standing_target_keeps_its_position_error():
    np.testing.assert_allclose(spread_m(2.5, 0.0, 0.6, np.arange(5.0)), np.full(5, 2.5))


def test_position_sigma_is_the_mean_of_the_two_position_variances():
    cov = np.diag([9.0, 16.0, 100.0, 100.0])  # the velocity variances do not enter
    assert position_sigma_m(cov) == pytest.approx(math.sqrt(12.5))
    cov[0, 1] = cov[1, 0] = 5.0  # nor does the x-y covariance: a trace, not an eigenvalue
    assert position_sigma_m(cov) == pytest.approx(math.sqrt(12.5))
    assert position_sigma_m(np.diag([-1e-12, 0.0, 1.0, 1.0])) == 0.0  # round-off below 0


def test_the_planners_share_the_one_model():
    from planner.tactics.lookahead import LookaheadPolicy
    from planner.tactics.strategy_policy import StrategyPolicy

    assert PREDICTION_GROWTH == 0.6
    assert LookaheadPolicy().growth == PREDICTION_GROWTH
    assert StrategyPolicy().prediction_growth == PREDICTION_GROWTH


def test_disc_probability_matches_the_rice_density_integrated():
    rng = np.random.default_rng(3)
    radius = rng.uniform(20.0, 80.0, 60)
    sigma = np.exp(rng.uniform(np.log(0.5), np.log(300.0), 60))
    gap = radius + sigma * rng.uniform(-9.0, 9.0, 60)  # across the edge, both tails included
    gap = np.abs(gap)
    got = disc_probability(radius, gap, sigma)
    want = [rice_disc_probability(r, g, s) for r, g, s in zip(radius, gap, sigma)]
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_disc_probability_by_hand():
    # At the centre: 1 - exp(-r² / 2σ²).
    for r, s in [(1.0, 1.0), (50.0, 20.0), (40.0, 400.0)]:
        want = 1 - math.exp(-r * r / (2 * s * s))
        assert float(disc_probability(r, 0.0, s)) == pytest.approx(want)
    # Far wider than the disc: about r² / 2σ², while Φ's reading stays near 1/2 at any gap.
    assert float(disc_probability(50.0, 100.0, 1000.0)) == pytest.approx(1.25e-3, rel=0.01)
    assert float(edge_probability(50.0, 100.0, 1000.0)) == pytest.approx(0.48, abs=0.01)
    # σ -> 0 is the hard disc, 1/2 exactly on the edge.
    assert disc_probability(50.0, np.array([0.0, 49.9, 50.0, 50.1]), 0.0).tolist() == [
        1.0, 1.0, 0.5, 0.0
    ]  # fmt: skip
    # Beyond 8 σ of the edge: 0 and 1, where the exact values are within 1e-14 of them.
    far = np.array([50.0 + 8.01 * 3.0, 50.0 - 8.01 * 3.0])
    assert disc_probability(50.0, far, 3.0).tolist() == [0.0, 1.0]
    inside = float(disc_probability(50.0, 50.0 + 7.99 * 3.0, 3.0))
    assert 0.0 < inside < 1e-13


def test_disc_probability_broadcasts_like_numpy():
    got = disc_probability(np.array([40.0, 60.0])[:, None, None], np.full((1, 3, 4), 50.0), 10.0)
    assert got.shape == (2, 3, 4)
    assert np.all(got[0] < 0.5) and np.all(got[1] > 0.5)
    # The same inputs everywhere: every element is the one value, that of the Rice density.
    want = [rice_disc_probability(40.0, 50.0, 10.0), rice_disc_probability(60.0, 50.0, 10.0)]
    np.testing.assert_allclose(got, np.array(want)[:, None, None] * np.ones((2, 3, 4)), atol=1e-9)


def test_edge_probability_is_the_normal_distribution_of_the_gap_to_the_edge():
    assert float(edge_probability(50.0, 40.0, 10.0)) == pytest.approx(0.841344746, abs=1e-9)
    assert float(edge_probability(50.0, 60.0, 10.0)) == pytest.approx(0.158655254, abs=1e-9)
    assert float(edge_probability(50.0, 49.0, 0.0)) == 1.0  # σ floored: the hard disc


def test_closed_loop_spread_grows_only_by_what_the_uav_cannot_make_up():
    grid = np.array([0.0, 10.0, 20.0])
    # κ v = 0.6 · 5 = 3 m/s: a 1 m/s UAV falls behind at 2 m/s, a 2.5 m/s one at 0.5, a 4 m/s one
    # not at all.
    got = closed_loop_spread_m(4.0, 5.0, np.array([1.0, 2.5, 4.0]), 0.6, grid)
    np.testing.assert_allclose(got[0], [4.0, math.hypot(4.0, 20.0), math.hypot(4.0, 40.0)])
    np.testing.assert_allclose(got[1], [4.0, math.hypot(4.0, 5.0), math.hypot(4.0, 10.0)])
    np.testing.assert_allclose(got[2], [4.0, 4.0, 4.0])
    # With a standing UAV it is the open-loop spread.
    np.testing.assert_allclose(
        closed_loop_spread_m(4.0, 5.0, np.zeros(1), 0.6, grid)[0], spread_m(4.0, 5.0, 0.6, grid)
    )


def test_disc_probability_switches_to_the_normal_limit_only_for_a_tiny_sigma():
    from scipy.special import chndtr

    from planner.predict.spread import SHARP_SIGMA_RATIO

    r = 50.0
    gaps = r + np.array([-2.0, -0.5, 0.0, 0.5, 2.0])
    above = 1.01 * SHARP_SIGMA_RATIO * r  # still the χ², bit for bit
    np.testing.assert_array_equal(
        disc_probability(r, r + (gaps - r) * above, above),
        chndtr((r / above) ** 2, 2.0, ((r + (gaps - r) * above) / above) ** 2),
    )
    below = 0.99 * SHARP_SIGMA_RATIO * r  # the limit, within 2e-5 of the χ² (still finite here)
    g = r + (gaps - r) * below
    limit = disc_probability(r, g, below)
    np.testing.assert_allclose(limit, ndtr((r - g) / below), rtol=0, atol=0)
    np.testing.assert_allclose(limit, chndtr((r / below) ** 2, 2.0, (g / below) ** 2), atol=2e-5)


def test_disc_probability_broadcasts_each_element_as_alone():
    rng = np.random.default_rng(8)
    radius = np.array([30.0, 55.0])[:, None, None]  # (N, 1, 1)
    gap = rng.uniform(0.0, 150.0, (2, 3, 5))  # (N, K, T)
    sigma = rng.uniform(1.0, 90.0, (2, 1, 5))  # (N, 1, T)
    got = disc_probability(radius, gap, sigma)
    assert got.shape == (2, 3, 5)
    for i, k, t in np.ndindex(2, 3, 5):
        alone = float(disc_probability(radius[i, 0, 0], gap[i, k, t], sigma[i, 0, t]))
        assert got[i, k, t] == alone
