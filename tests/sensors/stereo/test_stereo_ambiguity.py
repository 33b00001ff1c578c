"""Worst-case view test of section V.C and occlusion, against brute-force loops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from beliefplan import GaussianBelief, InvalidProblem
from beliefplan.beliefs import chi2_gate, mahalanobis2
from sensors.stereo import Box, StereoRig, mahalanobis_test, occludes, worst_case_resolves

RIG = StereoRig()
T = np.array([0.0, 2.0])


def _first_view_pair(wrong_disparity=65.0):
    """T and the false F produced by a wrong match of the left column from the origin."""
    xl, _ = RIG.project(T)
    f = RIG.triangulate(xl, xl - wrong_disparity)
    return f, RIG.point_covariance(f), RIG.point_covariance(T)


def _brute_force(t, f, cov_f, cov_t, positions, rig, dps, confidence):
    gate = chi2_gate(confidence, 2)
    out = np.zeros(len(positions), dtype=bool)
    dmins = np.zeros(len(positions))
    for k, pos in enumerate(positions):
        r = rig.looking_at(pos, t)
        best = math.inf
        for true, other, cov_other in ((t, f, cov_f), (f, t, cov_t)):
            if not r.visible(true):
                continue
            xl, xr = r.project(true)
            for lens in ("left", "right"):
                for d in dps:
                    a, b = (xl, xl - d) if lens == "left" else (xr + d, xr)
                    partner = b if lens == "left" else a
                    if not (-0.5 <= partner < r.image_width - 0.5):
                        continue
                    fp = r.triangulate(a, b)
                    d2 = mahalanobis2(other, cov_other, fp, r.point_covariance(fp))
                    best = min(best, d2)
        dmins[k] = best
        out[k] = r.visible(t) and r.visible(f) and best > gate
    return out, dmins


def test_vectorized_test_equals_brute_force_loop():
    f, cov_f, cov_t = _first_view_pair()
    xs, zs = np.linspace(-2.5, 2.5, 6), np.linspace(-1.0, 1.0, 4)
    grid = np.stack(np.meshgrid(xs, zs), -1)
    res = worst_case_resolves(
        T, f, cov_f, grid, RIG, cov_T=cov_t, samples=24, disparity_range=(10.0, 120.0)
    )
    assert res.resolves.shape == (4, 6)
    dps = np.linspace(10.0, 120.0, 24)
    ok, dmin = _brute_force(T, f, cov_f, cov_t, grid.reshape(-1, 2), RIG, dps, 0.99)
    assert np.array_equal(res.resolves.ravel(), ok)
    assert np.allclose(res.min_distance.ravel(), dmin, rtol=1e-9)


@pytest.mark.parametrize("s", [-0.5, -1.0, -2.0, -3.0])
def test_view_along_the_line_of_sight_never_resolves(s):
    """A rig whose left lens sits on the line through T and F sees F' = F: never resolves."""
    f, cov_f, cov_t = _first_view_pair()
    left0, _ = RIG.lens_centers()
    direction = (T - left0) / np.linalg.norm(T - left0)
    lens = left0 + s * direction  # on the line through T and F, behind the first rig
    h = math.atan2(direction[0], direction[1])
    centre = lens + (RIG.baseline / 2) * np.array([math.cos(h), -math.sin(h)])
    u, v = f - lens, T - lens
    assert abs(u[0] * v[1] - u[1] * v[0]) < 1e-9  # lens, F and T are collinear
    res = worst_case_resolves(
        T, f, cov_f, [centre], RIG, cov_T=cov_t, samples=512, disparity_range=(5.0, 150.0)
    )
    assert not res.resolves[0]
    assert res.min_distance[0] < res.threshold


def test_a_view_from_the_side_resolves():
    f, cov_f, cov_t = _first_view_pair()
    res = worst_case_resolves(T, f, cov_f, [[2.0, 0.5]], RIG, cov_T=cov_t)
    assert res.resolves[0]


def test_bad_arguments():
    f, cov_f, _ = _first_view_pair()
    with pytest.raises(InvalidProblem):
        worst_case_resolves(T, f, cov_f, [[0.0, 0.0]], RIG, disparity_range=(0.0, 10.0))
    with pytest.raises(InvalidProblem):
        worst_case_resolves(T, f, cov_f, [1.0, 2.0, 3.0, 4.0], RIG)


@given(dx=st.floats(-5, 5), dy=st.floats(-5, 5), conf=st.floats(0.5, 0.999))
def test_mahalanobis_test_is_the_chi2_gate(dx, dy, conf):
    a = GaussianBelief([0.0, 0.0], [[1.0, 0.2], [0.2, 2.0]])
    b = GaussianBelief([dx, dy], [[0.5, 0.0], [0.0, 0.5]])
    s = np.array([[1.5, 0.2], [0.2, 2.5]])
    d = np.array([dx, dy])
    d2 = float(d @ np.linalg.solve(s, d))
    from scipy import stats

    assert mahalanobis_test(a, b, conf) == (d2 <= stats.chi2.ppf(conf, 2))


BOXES = [Box(-1.0, -0.2, 2.0, 2.6), Box(0.3, 1.1, 2.2, 2.8)]


def _blocked(o, p, boxes, n=4001):
    t = np.linspace(0.0, 1.0, n)[:-1]
    pts = o + t[:, None] * (p - o)
    for b in boxes:
        inside = (pts[:, 0] > b.x_min + 1e-6) & (pts[:, 0] < b.x_max - 1e-6)
        inside &= (pts[:, 1] > b.z_min + 1e-6) & (pts[:, 1] < b.z_max - 1e-6)
        if inside.any():
            return True
    return False


def test_occlusion_equals_sampling_the_sight_line():
    rng = np.random.default_rng(4)
    views = np.column_stack([rng.uniform(-3, 3, 300), rng.uniform(-1, 5, 300)])
    feature = np.array(BOXES[0].corners["right_front"])
    for b in BOXES:  # viewpoints inside a box are meaningless
        inside = (views[:, 0] > b.x_min) & (views[:, 0] < b.x_max)
        inside &= (views[:, 1] > b.z_min) & (views[:, 1] < b.z_max)
        views = views[~inside]
    got = occludes(views, BOXES, feature)
    want = np.array([_blocked(v, feature, BOXES) for v in views])
    assert got.any() and (~got).any()
    assert np.array_equal(got, want)


def test_occlusion_cases():
    corner = BOXES[0].corners["right_front"]  # (-0.2, 2.0)
    assert not occludes([[0.0, 0.0]], BOXES, corner)[0]  # seen from the front
    assert occludes([[-0.6, 4.0]], BOXES, corner)[0]  # behind its own box
    assert occludes([[2.0, 3.0]], BOXES, corner)[0]  # the other box is in the way
    with_rig = occludes([[0.0, 0.0]], BOXES, corner, rig=RIG)
    assert with_rig.shape == (1,) and not with_rig[0]
