"""The distance tail without linearization (sensors.stereo.distance.distance_sf), against independent
answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import stats

from beliefplan import GaussianBelief, InvalidProblem
from sensors.stereo.distance import distance_sf, prob_distance_at_least


@settings(max_examples=60, deadline=None)
@given(d=st.floats(0.0, 5.0), sigma=st.floats(0.01, 2.0), w=st.floats(0.05, 6.0),
       angle=st.floats(0.0, 2 * math.pi))
@example(d=6.570620198706568e-162, sigma=1.0, w=1.0, angle=0.0)  # |mu|^2 underflowed (was 0.5975)
def test_an_isotropic_difference_is_rice_distributed(d, sigma, w, angle):
    """|v| / sigma is Rice(d / sigma) for v ~ N(mu, sigma^2 I), |mu| = d (scipy.stats.rice)."""
    mu = d * np.array([math.cos(angle), math.sin(angle)])
    sf, cdf = distance_sf(mu, sigma**2 * np.eye(2), w)
    # Below b = 1e-100 the Rice law is the Rayleigh law to the last bit; scipy's rice is not
    # reliable there (rice.sf(2, 6.57e-162) = 0.2368, against exp(-2) = 0.1353)
    law = stats.rice(d / sigma) if d / sigma > 1e-100 else stats.rayleigh()
    want_sf, want_cdf = float(law.sf(w / sigma)), float(law.cdf(w / sigma))
    assert sf == pytest.approx(want_sf, abs=1e-10)
    assert cdf == pytest.approx(want_cdf, abs=1e-10)
    assert sf + cdf == pytest.approx(1.0, abs=1e-10)


def test_an_anisotropic_difference_matches_monte_carlo():
    """The two-box L1-R1 gap: long along the lines of sight, 7 mm across (2 million samples)."""
    mu = np.array([0.6096, 0.0112])
    cov = np.array([[5.1e-5, 9.0e-5], [9.0e-5, 6.0e-4]])
    rng = np.random.default_rng(3)
    v = rng.multivariate_normal(mu, cov, size=2_000_000)
    for w in (0.60, 0.61, 0.62):
        hit = np.linalg.norm(v, axis=1) >= w
        se = math.sqrt(hit.mean() * (1 - hit.mean()) / hit.size)
        sf, cdf = distance_sf(mu, cov, w)
        assert abs(sf - hit.mean()) < 4 * se + 1e-12
        assert sf + cdf == pytest.approx(1.0, abs=1e-11)


def test_the_linearized_tail_is_the_limit_of_a_small_spread_across():
    """With no spread across the difference the norm is linear in v: the normal's tail."""
    mu, w = np.array([1.0, 0.0]), 1.01
    cov = np.diag([1e-4, 1e-12])
    assert distance_sf(mu, cov, w)[0] == pytest.approx(stats.norm.sf(w, 1.0, 1e-2), rel=1e-6)
    wide = np.diag([1e-4, 4e-4])  # spread across lengthens the norm: a larger tail
    assert distance_sf(mu, wide, w)[0] > stats.norm.sf(w, 1.0, 1e-2) + 0.003  # +2e-4 m of mean


def test_the_small_tail_keeps_its_relative_precision():
    mu, cov = np.array([1.0, 0.0]), np.diag([1e-4, 1e-4])
    sf, cdf = distance_sf(mu, cov, 0.93)  # 7 sd below: P(|v| < W) is about 1e-12
    assert sf == pytest.approx(1.0, abs=1e-11)
    assert cdf == pytest.approx(float(stats.rice.cdf(93.0, 100.0)), rel=1e-6)
    assert 0 < cdf < 1e-10


def test_the_mixture_methods_agree_where_the_distance_is_nearly_linear():
    b1 = GaussianBelief([0.0, 0.0], [[1e-4, 0.0], [0.0, 1e-6]])
    b2 = GaussianBelief([1.0, 0.0], [[1e-4, 0.0], [0.0, 1e-6]])
    lin = prob_distance_at_least(b1, b2, 1.005)
    exact = prob_distance_at_least(b1, b2, 1.005, method="exact")
    grid = prob_distance_at_least(b1, b2, 1.005, method="grid", n=41, bins=400)
    assert exact == pytest.approx(lin, abs=2e-4)
    assert exact == pytest.approx(grid, abs=2e-2)


@pytest.mark.parametrize("cov, w, match", [
    ([[1.0, 0.0], [0.0, -1.0]], 1.0, "positive definite"),
    ([[1.0, 2.0], [0.0, 1.0]], 1.0, "symmetric"),
    ([[1.0, 0.0], [0.0, float("nan")]], 1.0, "positive definite"),
    ([[1.0, 0.0], [0.0, 1.0]], 0.0, "positive finite"),
    ([[1.0, 0.0], [0.0, 1.0]], float("inf"), "positive finite"),
])
def test_bad_input_is_named(cov, w, match):
    with pytest.raises(InvalidProblem, match=match):
        distance_sf([1.0, 0.0], cov, w)
