"""The core sensor part against independent computations: Monte Carlo, the Kalman update, scipy."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from beliefplan import (
    GaussianBelief,
    GaussianLikelihood,
    InvalidBelief,
    InvalidProblem,
    LinearGaussianMeasurement,
    ThresholdRule,
)
from beliefplan.validation import check_number

means = st.floats(-2.0, 2.0)
sds = st.floats(0.05, 1.0)


@settings(max_examples=30, deadline=None)
@given(means, sds, sds, st.integers(1, 7), st.one_of(st.none(), st.floats(-1.0, 1.0)))
def test_scalar_outcomes_are_kalman_posteriors_of_equally_probable_bins(mu, sd, noise, n, t):
    belief = GaussianBelief([mu], [[sd**2]])
    look = LinearGaussianMeasurement(noise**2, bins=n, threshold=t)
    bins = look.predict(belief)
    assert bins.probabilities.tolist() == [1.0 / n] * n
    # every posterior is the Kalman update of its measurement
    for z, post in zip(bins.measurements, bins.beliefs, strict=True):
        want, _ = belief.update(GaussianLikelihood(z, [[noise**2]]))
        np.testing.assert_allclose(post.mean, want.mean, rtol=0, atol=1e-12)
        np.testing.assert_allclose(post.cov, want.cov, rtol=1e-12)
    # each representative lies inside its bin, and its measurement classifies into it
    lo = np.concatenate([[-np.inf], bins.edges])
    hi = np.concatenate([bins.edges, [np.inf]])
    assert np.all((lo <= bins.values + 1e-12) & (bins.values <= hi + 1e-12))
    assert [bins.classify(z) for z in bins.measurements] == list(range(n))


@settings(max_examples=15, deadline=None)
@given(means, sds, sds, st.integers(2, 6), st.floats(-1.0, 1.0))
def test_monte_carlo_bins_are_equally_probable_and_keep_the_threshold_probability(mu, sd, noise, n, t):
    """Sample true worlds and real measurements: the classifier's bins, against the predicted outcomes."""
    rng = np.random.default_rng(0)
    belief = GaussianBelief([mu], [[sd**2]])
    bins = LinearGaussianMeasurement(noise**2, bins=n, threshold=t).predict(belief)
    w = rng.normal(mu, sd, 200_000)
    z = w + rng.normal(0.0, noise, w.size)
    k = bins.classify(z[:, None])
    assert k.tolist()[:50] == [bins.classify([v]) for v in z[:50]]
    freq = np.bincount(k, minlength=n) / w.size
    np.testing.assert_allclose(freq, 1.0 / n, atol=4 * math.sqrt(1.0 / n / w.size) + 1e-3)
    # P(w >= t | bin) by Monte Carlo against each outcome's posterior
    for j, post in enumerate(bins.beliefs):
        inside = k == j
        if inside.sum() < 2000:
            continue
        p_mc = float((w[inside] >= t).mean())
        p_post = float(stats.norm.sf(t, post.mean[0], math.sqrt(post.cov[0, 0])))
        assert p_post == pytest.approx(p_mc, abs=5 * math.sqrt(0.25 / inside.sum()) + 1e-3)


def test_conditional_mean_bins_keep_the_mean():
    belief = GaussianBelief([0.3], [[0.25]])
    bins = LinearGaussianMeasurement(0.1, bins=5).predict(belief)
    means = np.array([b.mean[0] for b in bins.beliefs])
    assert bins.probabilities @ means == pytest.approx(0.3, abs=1e-12)


def test_a_vector_state_is_binned_along_its_direction():
    belief = GaussianBelief([0.0, 1.0], [[1.0, 0.3], [0.3, 0.5]])
    c = np.array([1.0, -1.0])
    look = LinearGaussianMeasurement(np.diag([0.2, 0.4]), bins=4, direction=c, threshold=-0.5)
    bins = look.predict(belief)
    for z, post, v in zip(bins.measurements, bins.beliefs, bins.values, strict=True):
        want, _ = belief.update(GaussianLikelihood(z, np.diag([0.2, 0.4])))
        np.testing.assert_allclose(post.mean, want.mean, atol=1e-12)
        assert c @ post.mean == pytest.approx(v, abs=1e-12)
    assert [bins.classify(z) for z in bins.measurements] == [0, 1, 2, 3]
    with pytest.raises(InvalidBelief, match="needs a direction"):
        LinearGaussianMeasurement(np.eye(2), bins=3).predict(belief)


def test_an_uninformative_look_has_one_outcome():
    belief = GaussianBelief([0.0, 0.0], np.eye(2))
    # measures only the second coordinate; the decision is about the first
    look = LinearGaussianMeasurement(0.1, H=[[0.0, 1.0]], bins=4, direction=[1.0, 0.0])
    bins = look.predict(belief)
    assert bins.probabilities.tolist() == [1.0] and bins.classify([3.0]) == 0


def test_bad_measurements_are_named():
    bins = LinearGaussianMeasurement(0.1, bins=3).predict(GaussianBelief([0.0], [[1.0]]))
    with pytest.raises(InvalidBelief, match="measurement must be 1 finite"):
        bins.classify([float("nan")])
    with pytest.raises(InvalidProblem, match="bins must be a whole number >= 1, got 0"):
        LinearGaussianMeasurement(0.1, bins=0)
    with pytest.raises(InvalidBelief, match="R must be positive definite"):
        LinearGaussianMeasurement(-1.0, bins=2).predict(GaussianBelief([0.0], [[1.0]]))


@given(st.floats(0.001, 0.499), st.floats(0.0, 1.0))
def test_threshold_rule_is_fig2(delta, p):
    rule = ThresholdRule(delta)
    final = rule.final_decision(p)
    assert (final is not None and final.name == "pass") == (p >= 1 - delta)
    assert (final is not None and final.name == "detour") == (p <= delta)
    assert [d.name for d in rule.decisions(p)] == (["pass", "detour"] if p >= 1 - delta else ["detour"])


@pytest.mark.parametrize("value, message", [
    ("high", "delta must be a finite number in (0, 0.5), got 'high'"),
    (True, "got True"), (math.nan, "got nan"), (0.5, "got 0.5"), ([1, 2], "got [1, 2]"), (None, "got None"),
])
def test_check_number_refuses_what_is_not_a_number_in_range(value, message):
    with pytest.raises(InvalidProblem, match=re.escape(message)):
        check_number("delta", value, gt=0, lt=0.5)
    with pytest.raises(InvalidProblem):
        ThresholdRule(value)


def test_check_number_converts():
    assert check_number("bins", 4.0, ge=1, integer=True) == 4
    assert isinstance(check_number("x", np.float32(0.25)), float)
    with pytest.raises(InvalidProblem, match="corridor: bins must be a whole number >= 1, got 2.5"):
        check_number("bins", 2.5, ge=1, integer=True, owner="corridor")


def test_check_number_refuses_an_int_beyond_the_floats_and_shortens_long_values():
    with pytest.raises(InvalidProblem, match="bins must be a whole number >= 1, got a number beyond 1e308"):
        check_number("bins", 10**400, ge=1, integer=True)
    with pytest.raises(InvalidProblem) as info:
        check_number("name", "x" * 10_000)
    assert len(str(info.value)) < 200
