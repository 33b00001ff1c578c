"""The measured point as a 2-D normal (section V.A) and the product of views (eq. 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from beliefplan import GaussianBelief, GridBelief, InvalidProblem
from sensors.stereo import StereoRig, fuse_views, fused_covariance, inverse_2x2, local_covariance

RIG = StereoRig()


def test_fusion_of_two_views_equals_grid_bayes():
    p = np.array([0.3, 2.5])
    b1 = RIG.with_pose((-1.0, 0.0, 0.3)).measure(p, rng=1)
    b2 = RIG.with_pose((1.5, 0.5, -0.6)).measure(p, rng=2)
    fused = fuse_views([b1, b2])
    span = 6 * math.sqrt(np.linalg.eigvalsh(b1.cov).max())
    axes = [np.linspace(fused.mean[i] - span, fused.mean[i] + span, 401) for i in range(2)]
    prior = GridBelief.from_gaussian(axes, b1.mean, b1.cov)
    lik = stats.multivariate_normal(b2.mean, b2.cov).pdf(prior.points())
    post, _ = prior.fuse(lik)
    assert np.allclose(post.mean(), fused.mean, atol=1e-5)
    assert np.allclose(post.cov(), fused.cov, rtol=0.02, atol=1e-9)


def test_fuse_views_rejects_empty():
    with pytest.raises(InvalidProblem):
        fuse_views([])


def _spd_stack(rng, n):
    a = rng.normal(size=(n, 2, 2))
    return a @ np.swapaxes(a, -1, -2) + 0.1 * np.eye(2)


def test_inverse_2x2_equals_numpy():
    s = _spd_stack(np.random.default_rng(3), 50).reshape(5, 10, 2, 2)
    inv, det = inverse_2x2(s)
    assert np.allclose(inv, np.linalg.inv(s), rtol=1e-10, atol=0)
    assert np.allclose(det, np.linalg.det(s), rtol=1e-10, atol=0)


def test_fused_covariance_equals_the_core_update():
    rng = np.random.default_rng(4)
    obs, prior = _spd_stack(rng, 20), _spd_stack(rng, 1)[0]
    post = fused_covariance(obs, prior)
    belief = GaussianBelief([0.0, 0.0], prior)
    for o, p in zip(obs, post, strict=True):
        fused, _ = belief.update(GaussianBelief([1.0, -1.0], o))
        assert np.allclose(p, fused.cov, rtol=1e-9, atol=1e-12)


def test_local_covariance_broadcasts_and_is_nan_behind_the_rig():
    kw = dict(baseline=RIG.baseline, focal_px=RIG.focal_px, sigma_l=0.3, sigma_r=0.4)
    covs = local_covariance(np.linspace(-1, 1, 4)[:, None], np.array([1.0, 2.0, 3.0]), **kw)
    assert covs.shape == (4, 3, 2, 2)
    assert np.allclose(covs[2, 1], local_covariance(np.linspace(-1, 1, 4)[2], 2.0, **kw))
    assert np.all(np.isnan(local_covariance(0.0, 0.0, **kw)))
    assert math.isclose(
        float(local_covariance(0.0, 2.0, **kw)[1, 1]),
        (0.3**2 + 0.4**2) * 2.0**4 / (RIG.focal_px * RIG.baseline) ** 2,
        rel_tol=1e-12,
    )
