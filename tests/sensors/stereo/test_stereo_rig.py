"""The stereo rig (section V.A): projection, triangulation and its covariance, checked independently."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from beliefplan import InvalidProblem
from sensors.stereo import StereoRig, heading_towards, point_covariances, rotation, world_to_local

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


@given(h=st.floats(-4.0, 4.0), x=st.floats(-3.0, 3.0), z=st.floats(-3.0, 3.0))
def test_rotation_is_the_rigs_frame_and_world_to_local_inverts_to_world(h, x, z):
    rig = RIG.with_pose((0.4, -0.7, h))
    r = rotation(h)
    assert np.allclose(r @ r.T, np.eye(2), atol=1e-12) and math.isclose(np.linalg.det(r), 1.0)
    assert np.array_equal(rig.rotation, r)
    local = np.array(world_to_local((x, z), rig.pose))
    assert np.allclose(rig.to_world(local), (x, z), atol=1e-12)
    assert np.allclose(rig.to_local((x, z)), local, atol=0)


def test_heading_towards_puts_the_target_on_the_optical_axis():
    positions = np.array([[0.0, 0.0], [1.0, -2.0], [-3.0, 1.0]])
    target = np.array([0.5, 2.0])
    h = heading_towards(positions, target)
    poses = np.concatenate([positions, h[:, None]], -1)
    xl, zl = world_to_local(target, poses)
    assert np.allclose(xl, 0.0, atol=1e-12)
    assert np.allclose(zl, np.linalg.norm(target - positions, axis=1))


def test_local_columns_equal_project_in_front_and_nan_behind():
    rig = RIG.with_pose((0.3, -0.5, 0.2))
    points = np.array([[0.1, 2.0], [-0.6, 3.5]])
    loc = rig.to_local(points)
    assert np.allclose(rig.local_columns(loc[:, 0], loc[:, 1]), rig.project(points), rtol=0, atol=0)
    xl, xr = rig.local_columns([0.0, 0.0], [0.0, -1.0])
    assert np.all(np.isnan(xl)) and np.all(np.isnan(xr))
