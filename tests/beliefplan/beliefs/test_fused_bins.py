"""``bivariate_normal_cdf`` and ``discretize_fused_mean`` against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import integrate, stats

from beliefplan.beliefs import bivariate_normal_cdf, discretize_fused_mean, discretize_normal


def _scipy_phi2(h: float, k: float, rho: float) -> float:
    return float(stats.multivariate_normal([0.0, 0.0], [[1.0, rho], [rho, 1.0]]).cdf([h, k]))


def test_bivariate_cdf_matches_scipy_including_zero_arguments():
    rng = np.random.default_rng(0)
    h = rng.normal(scale=2.0, size=300)
    k = rng.normal(scale=2.0, size=300)
    r = rng.uniform(-0.98, 0.98, size=300)
    h[:20] = 0.0
    k[10:30] = 0.0
    ref = np.array([_scipy_phi2(*x) for x in zip(h, k, r)])
    assert np.max(np.abs(bivariate_normal_cdf(h, k, r) - ref)) < 1e-7  # scipy's own accuracy


def test_bivariate_cdf_known_values_and_limits():
    for rho in (-0.7, 0.0, 0.3, 0.9):
        assert bivariate_normal_cdf(0.0, 0.0, rho) == pytest.approx(
            0.25 + math.asin(rho) / (2 * math.pi), abs=1e-15)
    assert bivariate_normal_cdf(1.3, -0.4, 0.0) == pytest.approx(
        stats.norm.cdf(1.3) * stats.norm.cdf(-0.4), abs=1e-15)
    assert bivariate_normal_cdf(np.inf, 0.7, 0.5) == pytest.approx(stats.norm.cdf(0.7), abs=1e-15)
    assert bivariate_normal_cdf(-np.inf, 0.7, 0.5) == 0.0
    assert bivariate_normal_cdf(np.inf, np.inf, 0.5) == 1.0
    with pytest.raises(ValueError, match="rho"):
        bivariate_normal_cdf(0.0, 0.0, 1.0)


def _exact_bin_probability(mu, s0, s1, t, lo, hi):
    """P(X >= t | m in [lo, hi]) by quadrature over m (X | m ~ N(m, s1^2))."""
    spread = math.sqrt(s0**2 - s1**2)
    f = lambda m: stats.norm.pdf(m, mu, spread) * stats.norm.sf(t, m, s1)  # noqa: E731
    num = integrate.quad(f, lo, hi, epsabs=1e-14, epsrel=1e-12, limit=200)[0]
    den = stats.norm.cdf(hi, mu, spread) - stats.norm.cdf(lo, mu, spread)
    return num / den


@pytest.mark.parametrize("mu,s0,s1,t,n", [
    (0.6098, 0.00716, 0.0040, 0.61, 4),
    (0.6098, 0.00716, 0.0010, 0.61, 6),
    (0.0, 1.0, 0.3, 1.5, 5),
    (2.0, 0.5, 0.45, 1.0, 2),
])
def test_each_bin_keeps_the_exact_threshold_probability(mu, s0, s1, t, n):
    probs, reps, edges = discretize_fused_mean(mu, s0, s1, n, threshold=t)
    bounds = np.concatenate([[mu - 12 * s0], edges, [mu + 12 * s0]])
    for k in range(n):
        want = _exact_bin_probability(mu, s0, s1, t, bounds[k], bounds[k + 1])
        assert stats.norm.sf(t, reps[k], s1) == pytest.approx(want, abs=1e-9)
        assert bounds[k] <= reps[k] <= bounds[k + 1], "the representative lies in its bin"
    assert np.allclose(probs, 1.0 / n)


@given(
    mu=st.floats(-3, 3), s0=st.floats(0.05, 3), frac=st.floats(0.02, 0.98),
    t=st.floats(-4, 4), n=st.integers(1, 9),
)
def test_threshold_probability_is_a_martingale(mu, s0, frac, t, n):
    s1 = frac * s0
    probs, reps, _ = discretize_fused_mean(mu, s0, s1, n, threshold=t)
    lhs = float(np.sum(probs * stats.norm.sf((t - reps) / s1)))
    assert lhs == pytest.approx(stats.norm.sf((t - mu) / s0), abs=1e-12)


def test_vectorized_over_posterior_deviations_and_single_bin_formula():
    s1 = np.array([0.1, 0.5, 0.9])
    probs, reps, edges = discretize_fused_mean(0.2, 1.0, s1, 3, threshold=0.0)
    assert reps.shape == (3, 3) and edges.shape == (3, 2)
    for j, v in enumerate(s1):
        _, r, e = discretize_fused_mean(0.2, 1.0, float(v), 3, threshold=0.0)
        assert np.allclose(r, reps[j], atol=1e-14) and np.allclose(e, edges[j], atol=1e-14)
    _, one, _ = discretize_fused_mean(0.2, 1.0, 0.6, 1, threshold=0.0)
    assert one[0] == pytest.approx(0.0 + 0.6 * 0.2 / 1.0, abs=1e-14)
    # the conditional means (discretize_normal) misstate the probability: that is the point
    _, cm = discretize_normal(0.6098, math.sqrt(0.00716**2 - 0.004**2), 4)
    _, r4, _ = discretize_fused_mean(0.6098, 0.00716, 0.004, 4, threshold=0.61)
    assert stats.norm.sf(0.61, cm[-1], 0.004) > 0.95 > stats.norm.sf(0.61, r4[-1], 0.004)


@pytest.mark.parametrize("args,match", [
    ((0.0, 1.0, 1.0, 3), "post_std"),
    ((0.0, 1.0, 0.0, 3), "post_std"),
    ((0.0, 0.0, 0.5, 3), "prior_std"),
    ((0.0, 1.0, 0.5, 0), "n must be"),
])
def test_bad_arguments_are_named(args, match):
    with pytest.raises(ValueError, match=match):
        discretize_fused_mean(*args, threshold=0.0)
