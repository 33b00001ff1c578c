"""The point-based solver's compiled kernels against their numpy twins and against plain computations.

Every claim in :mod:`beliefplan.pomdp.kernels` is "the same result as
:mod:`beliefplan.pomdp.kernels_np`", and the numpy sawtooth is checked against
the formula written out here (a double loop over points and states).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from beliefplan.pomdp import kernels_np as KN
from beliefplan.pomdp.upper import Sawtooth


def _kernels(which: str):
    """The numpy kernels, or the compiled ones (slow tests: compiling takes seconds on a fresh clone)."""
    if which == "numpy":
        return KN
    return pytest.importorskip("beliefplan.pomdp.kernels")


#: Each test runs on both kernels: numpy by default, the compiled ones with the slow cases.
WHICH = pytest.mark.parametrize("which", ["numpy", pytest.param("numba", marks=pytest.mark.slow)])


def _plain_sawtooth(c, points, F, w):  # noqa: N803
    """Hauskrecht's sawtooth at the unnormalized belief ``w``, written out."""
    best = 0.0
    for b, v in points:
        d = min(0.0, v - float(c @ b))
        phi = min(w[s] / b[s] for s in range(len(b)) if b[s] > 0)
        best = min(best, phi * d)
    u = float(c @ w) + best
    if len(F):
        u = min(u, max(float(f @ w) for f in F))
    return u


def _random_sawtooth(rng, n, count, kernels):
    c = rng.uniform(5, 10, size=n)
    F = rng.uniform(6, 12, size=(int(rng.integers(0, 3)), n))  # noqa: N806
    saw = Sawtooth(c, F if len(F) else None, kernels)
    pts = []
    for _ in range(count):
        b = rng.dirichlet(np.ones(n))
        if n > 1 and rng.random() < 0.4:
            b[rng.integers(n)] = 0.0
            b /= b.sum()
        v = float(c @ b) - float(rng.uniform(0, 3))
        saw.add(b, v)
        pts.append((b, v))
    return saw, pts, F


@WHICH
@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 6), count=st.integers(0, 15), seed=st.integers(0, 2**31))
def test_sawtooth_kernels_agree_with_the_formula(which, n, count, seed):
    K = _kernels(which)  # noqa: N806
    rng = np.random.default_rng(seed)
    saw, pts, F = _random_sawtooth(np.random.default_rng(seed), n, count, K)  # noqa: N806
    # the kept points give the same bound as all points (pruning), in the kernel and in Sawtooth.values
    W = rng.dirichlet(np.ones(n), size=10) * rng.uniform(0.1, 1.0, size=(10, 1))  # noqa: N806
    W[:3, 0] = 0.0
    for w in W:
        want = _plain_sawtooth(saw.c, pts, F, w)
        got = K.saw_value(w, saw.c, saw._ptr, saw._idx, saw._inv, saw._d, saw._order, saw.m, saw.F)
        ref = float(saw.values(w[:, None])[0])
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9)
        assert math.isclose(ref, want, rel_tol=1e-9, abs_tol=1e-9)


@pytest.mark.slow
@settings(max_examples=20, deadline=None)
@given(st.integers(1, 6), st.integers(1, 30), st.integers(0, 2**31))
def test_sawtooth_add_is_the_same_in_both_kernels(n, count, seed):
    a, _, _ = _random_sawtooth(np.random.default_rng(seed), n, count, KN)
    b, _, _ = _random_sawtooth(np.random.default_rng(seed), n, count, _kernels("numba"))
    assert a.m == b.m
    m, nnz = a.m, a._ptr[a.m]
    assert np.array_equal(a._ptr[: m + 1], b._ptr[: m + 1])
    assert np.array_equal(a._idx[:nnz], b._idx[:nnz]) and np.allclose(a._inv[:nnz], b._inv[:nnz])
    assert np.allclose(a._B[:m], b._B[:m]) and np.allclose(a._d[:m], b._d[:m])


def test_a_lower_corner_keeps_the_sawtooth_an_upper_bound():
    rng = np.random.default_rng(3)
    saw, pts, F = _random_sawtooth(rng, 4, 12, KN)  # noqa: N806
    saw.lower_corner(2, saw.c[2] - 1.0)
    for w in rng.dirichlet(np.ones(4), size=30):
        assert math.isclose(float(saw.values(w[:, None])[0]), _plain_sawtooth(saw.c, pts, F, w), abs_tol=1e-9)


def _batch(rng, n, n2, nblk, cols_per_blk, n_a):
    """Random batch arrays: a stacked transposed transition (CSR), observation columns and labels."""
    T = sp.random(nblk * n2, n, density=0.5, random_state=np.random.RandomState(rng.integers(2**31)))  # noqa: N806
    Tt = sp.csr_matrix(T)  # noqa: N806
    O = rng.random((n2, nblk * cols_per_blk))  # noqa: N806, E741
    O[O < 0.2] = 0.0
    col_block = np.repeat(np.arange(nblk), cols_per_blk).astype(np.int64)
    col_action = rng.integers(0, n_a, size=nblk)[col_block].astype(np.int64)
    return Tt, O, col_block, col_action


@WHICH
@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 5), n2=st.integers(1, 5), nblk=st.integers(1, 3), cpb=st.integers(1, 3),
       m=st.integers(0, 6), seed=st.integers(0, 2**31))
def test_eval_and_alpha_batches_are_the_written_out_products(which, n, n2, nblk, cpb, m, seed):
    K = _kernels(which)  # noqa: N806
    rng = np.random.default_rng(seed)
    n_a, g = 3, 0.9
    Tt, O, cb, ca = _batch(rng, n, n2, nblk, cpb, n_a)  # noqa: N806, E741
    V = np.zeros((max(m, 1) + 3, n2))  # noqa: N806
    V[:m] = rng.normal(size=(m, n2))
    saw, pts, F = _random_sawtooth(rng, n2, int(rng.integers(0, 5)), KN)  # noqa: N806
    b = rng.dirichlet(np.ones(n))
    qL, qU = np.zeros(n_a), np.zeros(n_a)  # noqa: N806
    W_, p, lo, up, j = K.eval_batch(b, Tt.indptr, Tt.indices, Tt.data, n2, O, cb, ca, V, m, saw.c, saw._ptr,  # noqa: N806
                                    saw._idx, saw._inv, saw._d, saw._order, saw.m, saw.F, g, qL, qU)
    # the successor beliefs and their bounds, written out
    bp = (Tt @ b).reshape(nblk, n2)
    W = bp[cb] * O.T  # noqa: N806
    assert np.allclose(W_, W) and np.allclose(p, W.sum(axis=1))
    live = p > 0
    want_lo = np.where(live, (W @ V[:m].T).max(axis=1) if m else -np.inf, 0.0)
    want_up = np.array([max(_plain_sawtooth(saw.c, pts, F, w), want_lo[k]) if live[k] else 0.0
                        for k, w in enumerate(W)])
    assert np.allclose(lo, want_lo) and np.allclose(up, want_up)
    assert np.allclose(qL, [g * want_lo[ca == a].sum() for a in range(n_a)])
    assert np.allclose(qU, [g * want_up[ca == a].sum() for a in range(n_a)])
    if m:
        for a in range(n_a):
            alpha = np.zeros(n)
            K.alpha_batch(alpha, a, g, Tt.indptr, Tt.indices, Tt.data, n2, O, cb, ca, j, V)
            # alpha = g * sum over the action's columns of T diag(O_col) V[j(col)]
            want = np.zeros(n)
            for col in np.flatnonzero(ca == a):
                blk = Tt[cb[col] * n2 : (cb[col] + 1) * n2].toarray()  # (n2, n): the block's T transposed
                want += g * blk.T @ (O[:, col] * V[j[col]])
            assert np.allclose(alpha, want)


@WHICH
@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 6), m=st.integers(1, 5), seed=st.integers(0, 2**31))
def test_lower_value_and_dominance(which, n, m, seed):
    K = _kernels(which)  # noqa: N806
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(m + 2, n)).round(1)  # noqa: N806
    alpha = rng.normal(size=n).round(1)
    b = rng.dirichlet(np.ones(n))
    assert K.lower_value(b, V, m)[0] == pytest.approx(max(float(V[j] @ b) for j in range(m)))
    assert K.dominated_by(alpha, V, m, 0.0) == any(all(V[j] >= alpha) for j in range(m))
    assert list(K.dominates(alpha, V, m)) == [bool(all(alpha >= V[j])) for j in range(m)]


@WHICH
@settings(max_examples=12, deadline=None)
@given(n=st.integers(1, 6), n_a=st.integers(1, 3), seed=st.integers(0, 2**31))
def test_upper_sweeps_reach_the_fixed_point_from_above(which, n, n_a, seed):
    K = _kernels(which)  # noqa: N806
    rng = np.random.default_rng(seed)
    cols = rng.integers(0, 4, size=n)
    ptr = np.concatenate([[0], np.cumsum(cols)]).astype(np.int64)
    k = int(ptr[-1])
    act = rng.integers(0, n_a, size=k).astype(np.int64)
    p = rng.uniform(0.1, 1.0, size=k)
    # normalize each (node, action)'s probabilities to at most 1
    node = np.repeat(np.arange(n), cols)
    tot = np.zeros((n, n_a))
    np.add.at(tot, (node, act), p)
    p = p / np.maximum(1.0, tot[node, act])
    child = np.where(rng.random(k) < 0.7, rng.integers(0, n, size=k), -1).astype(np.int64)
    fb = np.where(child < 0, rng.uniform(0, 5, size=k), 0.0)
    R = rng.uniform(-1, 1, size=(n, n_a))  # noqa: N806
    dec = np.full(n, -np.inf)
    start = np.full(n, 100.0)
    a = start.copy()
    K.upper_sweep(a, ptr, act, p, child, fb, R, dec, 0.8, 1e-13, 100_000)
    # the fixed point, by plain value iteration from the same start
    v = start.copy()  # (0.8^200 times the span is far below the tolerance)
    for _ in range(200):
        q = R.copy()
        for i in range(n):
            for j in range(ptr[i], ptr[i + 1]):
                q[i, act[j]] += 0.8 * (p[j] * v[child[j]] + fb[j] if child[j] >= 0 else fb[j])
        v = np.minimum(v, q.max(axis=1))
    assert np.allclose(a, v, atol=1e-8)
