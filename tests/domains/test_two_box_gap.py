"""The gap normal that keeps P(gap >= W) exact (domains/two_box/gap.py), against sampled worlds and quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from domains.two_box import make_two_box
from domains.two_box.belief import cov_matrix, pass_probability
from domains.two_box.gap import MATCH_SIGMAS, gap_normal
from sensors.stereo import distance_distribution_linear, distance_sf
from beliefplan import GaussianBelief


def _cov(a, b, rho):
    return np.array([[a * a, rho * a * b], [rho * a * b, b * b]])


@settings(max_examples=80, deadline=None)
@given(d=st.floats(0.2, 2.0), angle=st.floats(0, 2 * math.pi), sa=st.floats(1e-3, 0.05),
       sb=st.floats(1e-3, 0.05), rho=st.floats(-0.9, 0.9), z=st.floats(-4.5, 4.5))
def test_the_normal_keeps_the_exact_tail_at_w(d, angle, sa, sb, rho, z):
    """Within MATCH_SIGMAS of the mean, the normal's P(gap >= W) is distance_sf's, to 1e-9."""
    left = np.zeros(2)
    right = d * np.array([math.cos(angle), math.sin(angle)])
    cl, cr = _cov(sa, sb, rho), _cov(sb, sa, -rho)
    lin_mean, lin_var = distance_distribution_linear(GaussianBelief(left, cl), GaussianBelief(right, cr))
    w = lin_mean + z * math.sqrt(lin_var)
    mean, var = gap_normal(left, cl, right, cr, w)
    assert var == pytest.approx(lin_var, rel=1e-12)
    exact = distance_sf(right - left, cl + cr, w)[0]
    assert float(pass_probability(mean, var, w)) == pytest.approx(exact, rel=1e-9, abs=1e-15)
    assert mean >= lin_mean - 1e-12  # the norm's curvature only lengthens the gap


def test_far_from_w_the_linearized_mean_is_kept():
    c = 1e-4 * np.eye(2)
    lin = gap_normal([0, 0], c, [1.0, 0.0], c)
    sd = math.sqrt(lin[1])
    assert gap_normal([0, 0], c, [1.0, 0.0], c, 1.0 - (MATCH_SIGMAS + 0.1) * sd) == lin
    assert gap_normal([0, 0], c, [1.0, 0.0], c, 1.0 + (MATCH_SIGMAS + 0.1) * sd) == lin
    assert gap_normal([0, 0], c, [1.0, 0.0], c, 1.0)[0] > lin[0]


@pytest.fixture(scope="module")
def problems():
    return make_two_box(calibration_worlds=0), make_two_box(calibration_worlds=0, exact_gap=0)


def test_sampled_worlds_pass_as_often_as_the_planner_predicts(problems):
    """Issue 13 part 5: worlds drawn from the corner normals (as simulate draws them) against p_pass.

    The exact gap agrees within 4 standard errors for every combination; the
    linearized one of the first release is off for L1-R1 (0.486 against 0.498).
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
            assert abs(by_label[h.label].p_pass(w) - hit) > 10 * se  # the bias the exact gap removes
            assert h.p_pass(w) == pytest.approx(0.498, abs=0.002)


def test_the_exact_gap_is_a_planning_choice_only(problems):
    """Same corners, same weights; only the gap normals of combinations near W move (and not the calibration)."""
    from domains.two_box.calibration import scenario_fingerprint

    exact, linear = problems
    for a, b in zip(exact.initial_belief.hypotheses, linear.initial_belief.hypotheses):
        assert (a.label, a.weight, a.left_mean, a.right_mean, a.gap_var) == \
            (b.label, b.weight, b.left_mean, b.right_mean, b.gap_var)
        assert a.gap_mean >= b.gap_mean
    assert scenario_fingerprint(exact.scenario) == scenario_fingerprint(linear.scenario)
