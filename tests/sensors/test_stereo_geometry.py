"""Geometry of the stereo rig (section V.A): independent checks of the linearized model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from beliefplan import GaussianBelief, GridBelief, InvalidProblem
from sensors.stereo import (
    StereoRig,
    distance_distribution_grid,
    distance_distribution_linear,
    distance_support_width,
    fuse_views,
    point_covariances,
    prob_distance_at_least,
    uncertainty_map,
)

RIG = StereoRig()


def _exact_triangulation(xl, xr, pose, f, b, cx):
    """Triangulation written out independently of the library (rig frame, then rotate)."""
    d = xl - xr
    z = f * b / d
    x = z * ((xl - cx) + (xr - cx)) / (2 * f)
    h = pose[2]
    return np.stack(
        [pose[0] + math.cos(h) * x + math.sin(h) * z, pose[1] - math.sin(h) * x + math.cos(h) * z],
        -1,
    )


@pytest.mark.parametrize(
    "point, pose",
    [
        ((0.0, 2.0), (0.0, 0.0, 0.0)),
        ((0.5, 3.0), (1.0, 0.0, 0.3)),
        ((-1.0, 1.5), (0.2, -1.0, -0.4)),
    ],
)
def test_linearized_covariance_matches_monte_carlo(point, pose):
    rig = RIG.with_pose(pose)
    xl, xr = rig.project(point)
    rng = np.random.default_rng(12345)
    noise = rng.normal(0.0, rig.pixel_sigma, size=(200_000, 2))
    pts = _exact_triangulation(
        xl + noise[:, 0], xr + noise[:, 1], pose, rig.focal_px, rig.baseline, rig.cx
    )
    mc = np.cov(pts.T)
    lin = rig.point_covariance(point)
    assert np.linalg.norm(lin - mc) / np.linalg.norm(mc) < 0.03
    # the depth direction dominates and both agree on it
    assert np.allclose(np.linalg.eigvalsh(lin), np.linalg.eigvalsh(mc), rtol=0.05)


@given(
    x=st.floats(-1.0, 1.0),
    z=st.floats(0.8, 6.0),
    px=st.floats(-1.0, 1.0),
    pz=st.floats(-2.0, 0.0),
    h=st.floats(-0.3, 0.3),
)
def test_triangulate_inverts_project(x, z, px, pz, h):
    rig = RIG.with_pose((px, pz, h))
    xl, xr = rig.project((x, z))
    assert np.allclose(rig.triangulate(xl, xr), (x, z), atol=1e-9)
    assert math.isclose(rig.disparity((x, z)), xl - xr, rel_tol=1e-12)


def test_vectorized_covariances_equal_the_scalar_ones():
    rng = np.random.default_rng(1)
    poses = np.column_stack(
        [rng.uniform(-1, 1, 30), rng.uniform(-2, 0, 30), rng.uniform(-0.5, 0.5, 30)]
    )
    point = (0.2, 2.5)
    covs = point_covariances(point, poses, RIG)
    for pose, cov in zip(poses, covs, strict=True):
        assert np.allclose(cov, RIG.with_pose(pose).point_covariance(point), rtol=1e-12, atol=0)
    grid = poses.reshape(5, 6, 3)
    assert np.allclose(point_covariances(point, grid, RIG).reshape(30, 2, 2), covs)


def test_lens_centers_are_one_baseline_apart_and_straddle_the_pose():
    rig = RIG.with_pose((1.0, 2.0, 0.7))
    left, right = rig.lens_centers()
    assert math.isclose(np.linalg.norm(right - left), rig.baseline)
    assert np.allclose((left + right) / 2, (1.0, 2.0))
    # the lens axis is perpendicular to the optical axis
    axis = np.array([math.sin(0.7), math.cos(0.7)])
    assert abs((right - left) @ axis) < 1e-12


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


def test_uncertainty_map_equals_a_loop_over_viewpoints():
    f1, f2 = np.array([-0.5, 3.0]), np.array([0.5, 3.2])
    xs, zs = np.linspace(-2, 2, 7), np.linspace(-1, 1.5, 5)
    prior = (GaussianBelief(f1, np.diag([1e-3, 4e-3])), GaussianBelief(f2, np.diag([2e-3, 2e-3])))
    for pr in (None, prior):
        um = uncertainty_map(f1, f2, xs, zs, RIG, prior=pr, n_angles=720)
        assert um.width.shape == (zs.size, xs.size)
        for i, z in enumerate(zs):
            for j, x in enumerate(xs):
                rig = RIG.looking_at((x, z), (f1 + f2) / 2)
                if not (rig.visible(f1) and rig.visible(f2)):
                    assert np.isnan(um.width[i, j])
                    continue
                m1, m2 = rig.measure(f1), rig.measure(f2)
                if pr is not None:
                    m1 = GaussianBelief(f1, m1.fuse(pr[0])[0].cov)
                    m2 = GaussianBelief(f2, m2.fuse(pr[1])[0].cov)
                w = distance_support_width(m1, m2, k_sigma=3.0, n_angles=3600)
                _, var = distance_distribution_linear(m1, m2)
                assert math.isclose(um.width[i, j], w, rel_tol=1e-3)
                assert math.isclose(um.width95[i, j], 2 * 1.959964 * math.sqrt(var), rel_tol=1e-5)


def test_uncertainty_grows_with_distance_from_the_features():
    f1, f2 = (-0.5, 3.0), (0.5, 3.0)
    um = uncertainty_map(f1, f2, [0.0], np.linspace(-3, 1, 9), RIG)
    w = um.width[:, 0]
    assert np.all(np.diff(w) < 0)  # closer (larger z) -> less uncertain


@pytest.mark.parametrize(
    "field, value",
    [
        ("baseline", 0.0),
        ("baseline", -0.1),
        ("focal_px", 0.0),
        ("focal_px", -5.0),
        ("pixel_sigma", 0.0),
    ],
)
def test_non_positive_parameters_are_rejected(field, value):
    with pytest.raises(InvalidProblem, match=field):
        StereoRig(**{field: value})


def test_points_behind_the_rig_are_rejected():
    with pytest.raises(InvalidProblem, match="in front"):
        RIG.project((0.0, -1.0))
    with pytest.raises(InvalidProblem):
        RIG.point_covariance((0.3, 0.0))
    with pytest.raises(InvalidProblem, match="disparity"):
        RIG.triangulate(300.0, 310.0)
    assert not RIG.visible((0.0, -1.0))
    assert RIG.visible((0.0, 2.0))
    assert not RIG.visible((5.0, 1.0))  # outside both images
    covs = point_covariances((0.0, -1.0), [[0.0, 0.0, 0.0]], RIG)
    assert np.all(np.isnan(covs))
