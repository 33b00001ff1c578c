"""The distance between two features (eq. 4): linearized, on a grid, and its support width."""

from __future__ import annotations

import math

import numpy as np

from beliefplan import GaussianBelief
from sensors.stereo import (
    StereoRig,
    distance_distribution_grid,
    distance_distribution_linear,
    distance_extremes,
    distance_support_width,
    prob_distance_at_least,
)

RIG = StereoRig()


def test_distance_linear_agrees_with_grid():
    b1 = RIG.measure((-0.4, 2.5))
    b2 = RIG.with_pose((0.3, 0.0, 0.1)).measure((0.5, 2.8))
    mean, var = distance_distribution_linear(b1, b2)
    d, p = distance_distribution_grid(b1, b2, n=41, k_sigma=4.0, bins=400)
    gm = float(d @ p)
    gv = float(((d - gm) ** 2) @ p)
    assert math.isclose(gm, mean, rel_tol=1e-3)
    assert math.isclose(gv, var, rel_tol=0.05)
    for w in (mean - 0.02, mean, mean + 0.01):
        lin = prob_distance_at_least(b1, b2, w)
        grid = prob_distance_at_least(b1, b2, w, method="grid", n=41, k_sigma=4.0, bins=400)
        assert abs(lin - grid) < 0.03


def test_distance_linear_matches_monte_carlo():
    b1 = GaussianBelief([0.0, 2.0], [[1e-4, 0.0], [0.0, 4e-4]])
    b2 = GaussianBelief([0.8, 2.2], [[2e-4, 1e-4], [1e-4, 3e-4]])
    rng = np.random.default_rng(7)
    x1 = rng.multivariate_normal(b1.mean, b1.cov, 200_000)
    x2 = rng.multivariate_normal(b2.mean, b2.cov, 200_000)
    d = np.linalg.norm(x1 - x2, axis=1)
    mean, var = distance_distribution_linear(b1, b2)
    assert math.isclose(d.mean(), mean, rel_tol=1e-3)
    assert math.isclose(d.var(), var, rel_tol=0.03)


def test_support_width_equals_brute_force_over_ellipse_boundaries():
    b1 = RIG.measure((-0.4, 2.5))
    b2 = RIG.with_pose((0.3, 0.0, 0.1)).measure((0.5, 2.8))
    k = 3.0
    a = np.linspace(0, 2 * np.pi, 1500, endpoint=False)
    circle = np.stack([np.cos(a), np.sin(a)], -1)
    # the extreme distances between two filled ellipses are attained on their boundaries
    e1 = b1.mean + k * circle @ np.linalg.cholesky(b1.cov).T
    e2 = b2.mean + k * circle @ np.linalg.cholesky(b2.cov).T
    dd = np.linalg.norm(e1[:, None] - e2[None], axis=-1)
    assert math.isclose(
        distance_support_width(b1, b2, k_sigma=k), dd.max() - dd.min(), rel_tol=1e-3
    )


def test_distance_extremes_over_a_stack_equal_the_pairwise_widths():
    rng = np.random.default_rng(5)
    beliefs = [RIG.with_pose((x, 0.0, 0.1 * x)).measure((0.2 * x, 2.5)) for x in rng.uniform(-1, 1, 6)]
    pairs = [(beliefs[i], beliefs[j]) for i in range(6) for j in range(6) if i != j]
    delta = np.array([a.mean - b.mean for a, b in pairs]).reshape(5, 6, 2)
    s1 = np.array([a.cov for a, _ in pairs]).reshape(5, 6, 2, 2)
    s2 = np.array([b.cov for _, b in pairs]).reshape(5, 6, 2, 2)
    dmax, dmin = distance_extremes(delta, s1, s2, 2.5, 720)
    want = [distance_support_width(a, b, k_sigma=2.5) for a, b in pairs]
    assert np.allclose((dmax - dmin).ravel(), want, rtol=1e-12, atol=0)
    assert np.all(dmin >= 0) and np.all(dmax >= np.linalg.norm(delta, axis=-1))
