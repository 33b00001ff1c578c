"""The uncertainty map of Fig. 4 against a plain loop over the viewpoints."""

from __future__ import annotations

import math

import numpy as np

from beliefplan import GaussianBelief
from sensors.stereo import StereoRig, distance_distribution_linear, distance_support_width, uncertainty_map

RIG = StereoRig()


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
