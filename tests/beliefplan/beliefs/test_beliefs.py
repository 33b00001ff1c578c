"""Belief types: Bayes fusion (eq. 1-2), Kalman vs grid Bayes, gating (eq. 5), validation."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="attr-defined"
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats
from strategies import prob_vectors, spd_covariances

from beliefplan import (
    DiscreteBelief,
    GaussianBelief,
    GaussianLikelihood,
    GaussianMixtureBelief,
    GridBelief,
    InvalidBelief,
)
from beliefplan.beliefs import chi2_gate, discretize_normal, mahalanobis2
from beliefplan.errors import FusionError

likelihoods = st.lists(st.floats(0.01, 1.0), min_size=3, max_size=3)
coords = st.floats(-1.0, 1.0)


# ------------------------------------------------------------ Bayes fusion
@given(prob_vectors(n=3), likelihoods, likelihoods)
def test_discrete_update_normalizes_and_is_order_independent(p: Any, l1: Any, l2: Any) -> None:
    b = DiscreteBelief(p)
    ab, e_a = b.update(l1)
    abb, e_ab = ab.update(l2)
    ba, e_b = b.update(l2)
    baa, e_ba = ba.update(l1)
    for post in (ab, abb, ba, baa):
        assert post.probs.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(abb.probs, baa.probs, atol=1e-12)
    assert abb == baa and hash(abb) == hash(baa)
    # one fusion with the product likelihood; the evidences chain (P(Y1) P(Y2|Y1) = P(Y1, Y2))
    both, e_both = b.update(np.multiply(l1, l2))
    np.testing.assert_allclose(both.probs, abb.probs, atol=1e-12)
    assert e_a * e_ab == pytest.approx(e_both) and e_b * e_ba == pytest.approx(e_both)
    # against Bayes rule written out
    direct = np.asarray(p) * l1
    np.testing.assert_allclose(ab.probs, direct / direct.sum(), atol=1e-12)


def test_discrete_update_impossible_observation_raises() -> None:
    with pytest.raises(FusionError):
        DiscreteBelief([1.0, 0.0]).update([0.0, 1.0])


@given(st.data())
def test_grid_fuse_normalizes_and_is_order_independent(data: Any) -> None:
    shape = data.draw(st.sampled_from([(4,), (3, 2)]), label="shape")
    n = math.prod(shape)
    p = np.array(data.draw(prob_vectors(n=n), label="p")).reshape(shape)
    l1 = np.array(data.draw(st.lists(st.floats(0.01, 1), min_size=n, max_size=n))).reshape(shape)
    l2 = np.array(data.draw(st.lists(st.floats(0.01, 1), min_size=n, max_size=n))).reshape(shape)
    g = GridBelief([np.arange(k, dtype=float) for k in shape], p)
    a = g.update(l1)[0].update(l2)[0]
    b = g.fuse(l2)[0].fuse(l1)[0]  # fuse is update under the paper's name
    assert a.probs.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(a.probs, b.probs, atol=1e-12)
    assert a == b


# ------------------------------------------------------- Kalman vs grid Bayes
def _grid_posterior(axes: list[np.ndarray], m0: Any, P0: Any, y0: Any, R: Any) -> GridBelief:
    grid = GridBelief.from_gaussian(axes, m0, P0)
    noise = stats.multivariate_normal(np.zeros(len(axes)), np.asarray(R))
    return grid.fuse_observation(y0, lambda u: noise.pdf(np.moveaxis(u, 0, -1)))[0]


@given(coords, st.floats(0.3, 1.5), coords, st.floats(0.3, 1.5))
def test_kalman_equals_grid_bayes_1d(m0: float, v0: float, y0: float, r: float) -> None:
    kalman, evidence = GaussianBelief([m0], [[v0]]).update(GaussianLikelihood([y0], [[r]]))
    assert evidence == pytest.approx(stats.norm.pdf(y0, m0, math.sqrt(v0 + r)), rel=1e-9)
    grid = _grid_posterior([np.linspace(-10, 10, 2001)], [m0], [[v0]], [y0], [[r]])
    np.testing.assert_allclose(grid.mean(), kalman.mean, atol=1e-6)
    np.testing.assert_allclose(grid.cov(), kalman.cov, atol=1e-5)
    fused, same = GaussianBelief([m0], [[v0]]).fuse(GaussianBelief([y0], [[r]]))
    assert fused == kalman and same == pytest.approx(evidence, rel=1e-12)


assert settings.default is not None  # the profile conftest.py loads


@settings(max_examples=max(10, settings.default.max_examples // 3))
@given(
    st.tuples(coords, coords),
    spd_covariances(2, 0.3, 1.2),
    st.tuples(coords, coords),
    spd_covariances(2, 0.3, 1.2),
)
def test_kalman_equals_grid_bayes_2d(m0: Any, P0: Any, y0: Any, R: Any) -> None:
    kalman, evidence = GaussianBelief(m0, P0).update(GaussianLikelihood(y0, R))
    assert evidence == pytest.approx(stats.multivariate_normal(m0, np.add(P0, R)).pdf(y0), rel=1e-9)
    axis = np.linspace(-7, 7, 221)
    grid = _grid_posterior([axis, axis], m0, P0, y0, R)
    np.testing.assert_allclose(grid.mean(), kalman.mean, atol=1e-4)
    np.testing.assert_allclose(grid.cov(), kalman.cov, atol=1e-3)


@given(st.tuples(coords, coords), spd_covariances(2), st.tuples(coords, coords), spd_covariances(2))
def test_gaussian_fuse_equals_information_form(m1: Any, P1: Any, m2: Any, P2: Any) -> None:
    i1, i2 = np.linalg.inv(P1), np.linalg.inv(P2)
    P = np.linalg.inv(i1 + i2)
    m = P @ (i1 @ np.asarray(m1) + i2 @ np.asarray(m2))
    fused, _ = GaussianBelief(m1, P1).fuse(GaussianBelief(m2, P2))
    np.testing.assert_allclose(fused.mean, m, atol=1e-9)
    np.testing.assert_allclose(fused.cov, P, atol=1e-9)
    other, _ = GaussianBelief(m2, P2).fuse(GaussianBelief(m1, P1))
    np.testing.assert_allclose(other.mean, fused.mean, atol=1e-9)
    np.testing.assert_allclose(other.cov, fused.cov, atol=1e-9)


@given(st.tuples(coords, coords), spd_covariances(2), spd_covariances(2), st.data())
def test_update_batch_equals_update_per_row(m: Any, P: Any, R: Any, data: Any) -> None:
    b = GaussianBelief(m, P)
    zs = np.array(data.draw(st.lists(st.tuples(coords, coords), min_size=1, max_size=4)))
    posts, evidences = b.update_batch(zs, R)
    for got, ev, z in zip(posts, evidences, zs, strict=True):
        want, want_ev = b.update(GaussianLikelihood(z, R))
        assert ev == pytest.approx(want_ev, rel=1e-9)
        np.testing.assert_allclose(got.mean, want.mean, atol=1e-9)
        np.testing.assert_allclose(got.cov, want.cov, atol=1e-9)


# ------------------------------------------------------------- mixtures
def test_mixture_gating_drops_far_components_and_keeps_near_ones() -> None:
    near = GaussianBelief([0.0, 0.0], np.eye(2) * 0.1)
    near2 = GaussianBelief([0.3, 0.0], np.eye(2) * 0.1)
    far = GaussianBelief([50.0, 50.0], np.eye(2) * 0.1)
    mix = GaussianMixtureBelief([0.2, 0.3, 0.5], [near, near2, far], labels=("L1", "L2", "L3"))
    fused, evidence = mix.update(GaussianBelief([0.1, 0.0], np.eye(2) * 0.1))
    assert fused.labels == ("L1", "L2")
    assert fused.weights.sum() == pytest.approx(1.0, abs=1e-12)
    # Bayes weights w_i N(mu_i - z; 0, C_i + C_z) among the survivors
    lik = [stats.multivariate_normal([0, 0], np.eye(2) * 0.2).pdf(np.subtract(c, [0.1, 0.0]))
           for c in ([0.0, 0.0], [0.3, 0.0])]  # fmt: skip
    w = np.array([0.2, 0.3]) * lik
    np.testing.assert_allclose(fused.weights, w / w.sum(), atol=1e-12)
    assert evidence == pytest.approx(w.sum(), rel=1e-9)
    with pytest.raises(FusionError):
        mix.fuse(GaussianBelief([-40.0, 20.0], np.eye(2) * 0.1))


@given(st.data())
def test_mixture_gate_is_eq5_against_the_chi2_quantile(data: Any) -> None:
    means = data.draw(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=4))
    covs = [data.draw(spd_covariances(2)) for _ in means]
    comps = [GaussianBelief(m, c) for m, c in zip(means, covs, strict=True)]
    mix = GaussianMixtureBelief(np.full(len(comps), 1.0 / len(comps)), comps)
    z = GaussianBelief(data.draw(st.tuples(coords, coords)), data.draw(spd_covariances(2)))
    gate = chi2_gate(0.99, 2)
    keep = [lab for lab, c in zip(mix.labels, comps, strict=True) if c.mahalanobis2(z) <= gate]
    if not keep:
        with pytest.raises(FusionError):
            mix.fuse(z)
        return
    fused, _ = mix.fuse(z)
    assert list(fused.labels) == keep
    assert fused.weights.sum() == pytest.approx(1.0, abs=1e-9)
    assert np.all(fused.weights >= 0)


@given(
    st.tuples(coords, coords), spd_covariances(2), st.tuples(coords, coords), spd_covariances(2)
)
def test_mahalanobis2_matches_direct_formula(ma: Any, ca: Any, mb: Any, cb: Any) -> None:
    d = np.subtract(ma, mb)
    direct = float(d @ np.linalg.inv(np.add(ca, cb)) @ d)
    assert mahalanobis2(ma, ca, mb, cb) == pytest.approx(direct, rel=1e-9, abs=1e-12)
    assert mahalanobis2(mb, cb, ma, ca) == pytest.approx(direct, rel=1e-9, abs=1e-12)
    assert GaussianBelief(ma, ca).mahalanobis2(GaussianBelief(mb, cb)) == pytest.approx(direct)


@given(st.floats(-100, 100), st.floats(0.01, 50), st.integers(1, 40))
def test_discretize_normal_keeps_the_mean_and_equal_masses(mean: float, std: float, n: int) -> None:
    probs, z = discretize_normal(mean, std, n)
    assert probs.shape == z.shape == (n,)
    np.testing.assert_allclose(probs, 1.0 / n, rtol=1e-12)
    assert float(probs @ z) == pytest.approx(mean, abs=1e-9 * max(1.0, std, abs(mean)))
    assert np.all(np.diff(z) > 0)  # bin representatives are increasing
    # law of total variance: the representatives spread less than the normal itself
    assert float(probs @ (z - mean) ** 2) <= std**2 * (1 + 1e-9)
    # each representative lies in its own equal-probability bin
    edges = stats.norm.ppf(np.linspace(0, 1, n + 1), mean, std)
    assert np.all((z >= edges[:-1]) & (z <= edges[1:]))


# ------------------------------------------------------ values, immutability
def _examples() -> list[Any]:
    g = GaussianBelief([1.0, 2.0], [[1.0, 0.2], [0.2, 2.0]])
    return [
        DiscreteBelief([0.25, 0.75]),
        GridBelief([np.linspace(0, 1, 5)], np.full(5, 0.2)),
        g,
        GaussianMixtureBelief([0.5, 0.5], [g, GaussianBelief([0.0, 0.0], np.eye(2))]),
    ]


@pytest.mark.parametrize("make", range(4), ids=["discrete", "grid", "gaussian", "mixture"])
def test_beliefs_are_hashable_values(make: int) -> None:
    a, b = _examples()[make], _examples()[make]
    assert a is not b and a == b and hash(a) == hash(b)
    assert len({a, b}) == 1
    assert a != object()


@pytest.mark.parametrize("make", range(4), ids=["discrete", "grid", "gaussian", "mixture"])
def test_beliefs_are_immutable(make: int) -> None:
    belief = _examples()[make]
    field = {0: "probs", 1: "probs", 2: "mean", 3: "weights"}[make]
    with pytest.raises(AttributeError):
        setattr(belief, field, None)
    with pytest.raises(AttributeError):
        belief.new_attribute = 1
    with pytest.raises(ValueError, match="read-only"):
        getattr(belief, field)[0] = 0.5  # the arrays are read-only views


def test_equal_up_to_round_off_is_equal() -> None:
    a = DiscreteBelief([0.3, 0.7])
    b = DiscreteBelief([0.1 + 0.2, 0.7])  # 0.30000000000000004
    assert a == b and hash(a) == hash(b)
    assert DiscreteBelief([0.3, 0.7]) != DiscreteBelief([0.31, 0.69])


def test_repr_is_valid_python() -> None:
    b = DiscreteBelief([0.25, 0.75], labels=("x", "y"))
    assert eval(repr(b), {"DiscreteBelief": DiscreteBelief}) == b
    g = GaussianBelief([1.0], [[2.0]])
    assert eval(repr(g), {"GaussianBelief": GaussianBelief}) == g


def test_grid_beliefs_on_different_axes_differ() -> None:
    p = np.full(5, 0.2)
    assert GridBelief([np.linspace(0, 1, 5)], p) != GridBelief([np.linspace(10, 11, 5)], p)


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "build, fragment",
    [
        (lambda: DiscreteBelief([-0.5, 1.5]), "-0.5"),
        (lambda: DiscreteBelief([0.3, 0.3]), "0.6"),
        (lambda: DiscreteBelief([float("nan"), 1.0]), "nan"),
        (lambda: DiscreteBelief([float("inf"), 0.0]), "inf"),
        (lambda: DiscreteBelief([[0.5, 0.5]]), "(1, 2)"),
        (lambda: DiscreteBelief([]), "empty"),
        (lambda: DiscreteBelief([0.5, 0.5], labels=("a",)), "labels"),
        (lambda: DiscreteBelief(["a", "b"]), "'a'"),
        (lambda: GaussianBelief([0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]]), "symmetric"),
        (lambda: GaussianBelief([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]), "positive definite"),
        (lambda: GaussianBelief([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]), "-1"),
        (lambda: GaussianBelief([0.0, 0.0], [[1.0]]), "(2, 2)"),
        (lambda: GaussianBelief([0.0], [[float("nan")]]), "nan"),
        (lambda: GaussianBelief([float("inf")], [[1.0]]), "inf"),
        (lambda: GridBelief([np.arange(3.0)], np.full(4, 0.25)), "(4,)"),
        (lambda: GridBelief([[0.0, 0.0, 1.0]], np.full(3, 1 / 3)), "increasing"),
        (lambda: GridBelief([np.arange(2.0)], [0.7, 0.7]), "1.4"),
        (lambda: GaussianMixtureBelief([0.6, 0.6], [GaussianBelief([0.0], [[1.0]])] * 2), "1.2"),
        (lambda: GaussianMixtureBelief([1.0], [GaussianBelief([0.0], [[1.0]])] * 2), "2 components"),
        (
            lambda: GaussianMixtureBelief(
                [0.5, 0.5], [GaussianBelief([0.0], [[1.0]]), GaussianBelief([0.0, 0.0], np.eye(2))]
            ),
            "dimension",
        ),
    ],
)
def test_invalid_beliefs_raise_naming_the_value(build: Any, fragment: str) -> None:
    with pytest.raises(InvalidBelief) as err:
        build()
    assert fragment in str(err.value)
    assert isinstance(err.value, ValueError)


@given(st.lists(st.floats(-1.0, 2.0), min_size=2, max_size=4))
def test_discrete_belief_accepts_exactly_the_probability_vectors(raw: list[float]) -> None:
    valid = all(v >= -1e-6 for v in raw) and abs(sum(raw) - 1.0) <= 1e-6
    if valid:
        b = DiscreteBelief(raw)
        assert b.probs.sum() == pytest.approx(1.0) and np.all(b.probs >= 0)
    else:
        with pytest.raises(InvalidBelief):
            DiscreteBelief(raw)


@given(st.integers(1, 3), st.data())
def test_spd_strategy_is_accepted_and_asymmetry_rejected(dim: int, data: Any) -> None:
    cov = np.array(data.draw(spd_covariances(dim)))
    GaussianBelief(np.zeros(dim), cov)
    if dim > 1:
        bad = cov.copy()
        bad[0, 1] += 0.5
        with pytest.raises(InvalidBelief, match="symmetric"):
            GaussianBelief(np.zeros(dim), bad)


def test_kalman_predict_matches_the_textbook_formula() -> None:
    b = GaussianBelief([1.0, 2.0], [[1.0, 0.2], [0.2, 0.5]])
    F = np.array([[1.0, 0.5], [0.0, 1.0]])
    Q = np.diag([0.1, 0.2])
    B = np.array([[0.5], [1.0]])
    u = np.array([2.0])
    assert b.predict() == b  # nothing moves, nothing is added
    p = b.predict(F=F, Q=Q)
    np.testing.assert_allclose(p.mean, F @ b.mean)
    np.testing.assert_allclose(p.cov, F @ b.cov @ F.T + Q)
    pu = b.predict(F=F, Q=Q, u=u, B=B)
    np.testing.assert_allclose(pu.mean, F @ b.mean + B @ u)
    np.testing.assert_allclose(pu.cov, p.cov)


def test_a_singular_or_misshapen_measurement_noise_is_an_invalid_belief_not_a_linalg_error():
    b = GaussianBelief([0.0, 0.0], np.eye(2))
    with pytest.raises(InvalidBelief, match="R must be positive definite"):
        b.update(GaussianLikelihood([0.1, 0.2], [[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(InvalidBelief, match=r"R must have shape \(2, 2\)"):
        b.update(GaussianLikelihood([0.1, 0.2], [[1.0]]))
    with pytest.raises(InvalidBelief, match=r"H must have shape \(1, 2\)"):
        b.update(GaussianLikelihood([0.1], [[1.0]], H=[[1.0, 0.0, 0.0]]))
    with pytest.raises(InvalidBelief, match="GaussianLikelihood"):
        b.update([0.1, 0.2])
