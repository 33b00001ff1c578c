"""The gap normal of the first look (domains/two_box/gap.py), against sampled worlds and the Rice
distribution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from beliefplan import GaussianBelief
from domains.two_box import make_two_box
from domains.two_box.belief import cov_matrix
from domains.two_box.gap import gap_normal
from sensors.stereo import distance_distribution_linear, distance_sf


def _cov(a, b, rho):
    return np.array([[a * a, rho * a * b], [rho * a * b, b * b]])


@settings(max_examples=60, deadline=None)
@given(d=st.floats(0.2, 2.0), angle=st.floats(0, 2 * math.pi), sa=st.floats(1e-3, 0.05),
       sb=st.floats(1e-3, 0.05), rho=st.floats(-0.9, 0.9))
def test_the_mean_is_the_exact_median_and_the_sd_the_linearized_one(d, angle, sa, sb, rho):
    left = np.zeros(2)
    right = d * np.array([math.cos(angle), math.sin(angle)])
    cl, cr = _cov(sa, sb, rho), _cov(sb, sa, -rho)
    lin_mean, lin_var = distance_distribution_linear(GaussianBelief(left, cl), GaussianBelief(right, cr))
    mean, var = gap_normal(left, cl, right, cr)
    assert var == pytest.approx(lin_var, rel=1e-12)
    assert distance_sf(right - left, cl + cr, mean)[0] == pytest.approx(0.5, abs=1e-9)
    assert mean >= lin_mean - 1e-12  # the norm's curvature only lengthens the gap
    assert gap_normal(left, cl, right, cr, exact=False) == (pytest.approx(lin_mean), pytest.approx(lin_var))


@settings(max_examples=40, deadline=None)
@given(d=st.floats(0.05, 3.0), sigma=st.floats(1e-3, 0.3))
def test_an_isotropic_gap_has_the_rice_median(d, sigma):
    mean, _ = gap_normal([0.0, 0.0], 0.5 * sigma**2 * np.eye(2), [d, 0.0], 0.5 * sigma**2 * np.eye(2))
    assert mean == pytest.approx(sigma * float(stats.rice.median(d / sigma)), rel=1e-8)


@pytest.fixture(scope="module")
def problems():
    return make_two_box(calibration_worlds=0), make_two_box(calibration_worlds=0, exact_gap=0)


def test_sampled_worlds_pass_as_often_as_the_planner_predicts(problems):
    """Issue 13 part 5: worlds drawn from the corner normals (as simulate draws them) against p_pass.

    At the default width every combination agrees within 4 standard errors;
    the linearized gap of the first release is off for L1-R1 (0.486 against 0.498).
    """
    exact, linear = problems
    w = exact.scenario.robot_width
    rng = np.random.default_rng(7)
    n = 400_000
    by_label = {h.label: h for h in linear.initial_belief.hypotheses}
    for h in exact.initial_belief.hypotheses:
        left = rng.multivariate_normal(h.left_mean, cov_matrix(h.left_cov), size=n)
        right = rng.multivariate_normal(h.right_mean, cov_matrix(h.right_cov), size=n)
        hit = float(np.mean(np.linalg.norm(right - left, axis=1) >= w))
        se = max(math.sqrt(hit * (1 - hit) / n), 1 / n)
        assert abs(h.p_pass(w) - hit) < 4 * se, (h.label, h.p_pass(w), hit)
        if h.label == "L1-R1":
            assert abs(by_label[h.label].p_pass(w) - hit) > 10 * se  # the bias the exact median removes
            assert h.p_pass(w) == pytest.approx(0.498, abs=0.002)


def test_the_gap_does_not_depend_on_the_width_and_is_a_planning_choice_only(problems):
    """Same corners and weights; the width does not enter the belief; the calibration is shared."""
    from domains.two_box.calibration import scenario_fingerprint

    exact, linear = problems
    other = make_two_box(calibration_worlds=0, robot_width=0.64)
    assert other.initial_belief.key == exact.initial_belief.key
    for a, b in zip(exact.initial_belief.hypotheses, linear.initial_belief.hypotheses):
        assert (a.label, a.weight, a.left_mean, a.right_mean, a.gap_var) == \
            (b.label, b.weight, b.left_mean, b.right_mean, b.gap_var)
        assert a.gap_mean >= b.gap_mean
    assert scenario_fingerprint(exact.scenario) == scenario_fingerprint(linear.scenario)
