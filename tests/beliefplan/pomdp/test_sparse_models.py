"""Sparse models: the same problem held dense or sparse, searched on dense or CSR arrays, is the same.

:class:`~beliefplan.DiscretePOMDP` holds each table dense or as CSR matrices
(``storage``), and the vectorized search picks dense or CSR products
(:func:`beliefplan.pomdp.storage.dense_search`); none of it may change a value
beyond round-off.  Each test plans random POMDPs every way and compares.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import pomdp_specs

import beliefplan
from beliefplan import Simulator
from beliefplan.errors import InvalidProblem
from beliefplan.pomdp import DiscretePOMDP
from beliefplan.pomdp.bounds import informed_bounds
from beliefplan.pomdp.storage import DENSE_SEARCH_SMALL, dense_search

TOL = 1e-9


def close(a: float, b: float) -> bool:
    return abs(a - b) <= TOL * max(1.0, abs(a), abs(b))


def _variants(spec: Any) -> list[DiscretePOMDP]:
    """The problem held dense and sparse, each searched with dense and with CSR arrays."""
    out = []
    for storage in ("dense", "sparse"):
        for dense in (True, False):
            m = DiscretePOMDP(T=spec.T, O=spec.O, C=spec.C, start=spec.start, D=spec.D,
                              discount=spec.discount, storage=storage)
            m.__dict__["_force_dense_search"] = dense
            out.append(m)
    return out


@settings(max_examples=20, deadline=None)
@given(pomdp_specs(states=(1, 4), observations=(1, 3)), st.integers(0, 4), st.booleans(),
       st.sampled_from([0.0, 0.1, 0.3]))
def test_every_way_of_holding_and_searching_gives_the_same_plan(spec, h, bnb, prune):
    plans = [beliefplan.plan(m, horizon=h, branch_and_bound=bnb, prune_below=prune) for m in _variants(spec)]
    for p in plans[1:]:
        assert close(p.expected_cost, plans[0].expected_cost)
        assert close(p.bound, plans[0].bound)


@settings(max_examples=12, deadline=None)
@given(pomdp_specs(states=(1, 4)), st.integers(1, 4), st.integers(1, 5))
def test_the_same_under_a_node_budget(spec, h, budget):
    plans = [beliefplan.plan(m, horizon=h, node_budget=budget, branch_and_bound=False)
             for m in _variants(spec)]
    for p in plans[1:]:
        assert close(p.expected_cost, plans[0].expected_cost)


@settings(max_examples=20, deadline=None)
@given(pomdp_specs(states=(1, 5)), st.integers(0, 6), st.sampled_from(["fib", "qmdp"]))
def test_sparse_bounds_are_the_dense_bounds(spec, h, method):
    T, O = np.array(spec.T), np.array(spec.O)  # noqa: E741
    kw = dict(method=method, points=np.array(spec.start))
    dense = informed_bounds(T, O, spec.C, spec.D, spec.discount, h, **kw)
    csr = informed_bounds([sp.csr_matrix(t) for t in T], [sp.csr_matrix(o) for o in O], spec.C, spec.D,
                          spec.discount, h, **kw)
    assert dense.max_horizon == csr.max_horizon
    b = np.array(spec.start)
    for k in range(min(h, 6) + 1):
        lo, up = dense.bounds(b, k), csr.bounds(b, k)
        assert close(lo[0], up[0]) and close(lo[1], up[1])
        # and they bound the optimum
        v = beliefplan.plan(spec.build(), horizon=k).expected_cost
        assert up[0] <= v + 1e-9 and v <= up[1] + 1e-9


@settings(max_examples=12, deadline=None)
@given(pomdp_specs(states=(2, 4)), st.integers(0, 2**31 - 1))
def test_a_simulated_step_draws_the_same_dense_or_sparse(spec, seed):
    a, b = (DiscretePOMDP(T=spec.T, O=spec.O, C=spec.C, start=spec.start, D=spec.D,
                          discount=spec.discount, storage=s) for s in ("dense", "sparse"))
    ra, rb = np.random.default_rng(seed), np.random.default_rng(seed)
    wa, wb = a.capability(Simulator), b.capability(Simulator)
    assert wa is not None and wb is not None
    sa = sb = 0
    for _ in range(5):
        act = a.actions(a.initial_belief, None)[0]
        x, y = wa.step(sa, None, None, act, ra), wb.step(sb, None, None, act, rb)
        assert (x.label, x.world) == (y.label, y.world) and x.cost == y.cost
        sa, sb = x.world, y.world


# ------------------------------------------------------------- storage
def test_storage_auto_holds_each_table_the_smaller_way():
    n = 200
    eye = np.eye(n)[None]
    dense_obs = np.full((1, n, 2), 0.5)
    m = DiscretePOMDP(T=eye, O=dense_obs, C=np.zeros((1, n)), start=np.full(n, 1.0 / n))
    assert m.storage == {"T": "sparse", "O": "dense"}
    assert m.nbytes < 8 * n * n  # the identity is not held as 320 KB
    tiny = beliefplan.make("tiger")
    assert tiny.storage == {"T": "dense", "O": "dense"}


def test_sparse_arrays_never_builds_the_dense_arrays():
    n = 20_000  # the dense T would be 3.2 GB
    T = [sp.identity(n, format="csr")]
    O = [sp.csr_matrix(np.ones((n, 1)))]  # noqa: E741
    m = DiscretePOMDP(T=T, O=O, C=np.zeros((1, n)), start=np.full(n, 1.0 / n))
    arrays = m.sparse_arrays()
    assert arrays.T[0] is m._T.sparse[0] and m._T._view is None
    assert arrays.nnz == 2 * n and arrays.observed is None
    with pytest.raises(InvalidProblem, match=r"T is held sparse and its dense \(1, 20000, 20000\) array "
                                             r"would need 2.98 GiB"):
        _ = m.T
    # it still plans, on the sparse path
    assert not dense_search(1, n, 1, n)
    assert beliefplan.plan(m, horizon=2).expected_cost == 0.0


def test_sparse_input_is_validated_like_dense_input():
    bad = [sp.csr_matrix(np.array([[0.5, 0.4], [0.0, 1.0]]))]
    with pytest.raises(InvalidProblem, match=r"T rows must sum to 1; row \(0, 0\) sums to 0.9"):
        DiscretePOMDP(T=bad, O=[np.eye(2)], C=[[0.0, 0.0]], start=[0.5, 0.5])
    with pytest.raises(InvalidProblem, match=r"T must have shape \(A, S, S\)"):
        DiscretePOMDP(T=[sp.csr_matrix(np.ones((2, 3)) / 3)], O=[np.eye(2)], C=[[0.0, 0.0]], start=[0.5, 0.5])
    with pytest.raises(InvalidProblem, match="O must be >= 0"):
        DiscretePOMDP(T=[sp.identity(2, format="csr")], O=[sp.csr_matrix(np.array([[1.5, -0.5], [0, 1]]))],
                      C=[[0.0, 0.0]], start=[0.5, 0.5])
    with pytest.raises(InvalidProblem, match="observed must be 2 whole numbers"):
        DiscretePOMDP(T=[np.eye(2)], O=[np.eye(2)], C=[[0.0, 0.0]], start=[0.5, 0.5], observed=[0])


def test_the_observed_array_is_handed_on():
    m = DiscretePOMDP(T=[np.eye(4)], O=[np.full((4, 1), 1.0)], C=np.zeros((1, 4)), start=np.full(4, 0.25),
                      observed=[0, 0, 1, 1])
    a = m.sparse_arrays()
    assert a.observed.tolist() == [0, 0, 1, 1] and a.n_observed == 2


def test_the_search_goes_dense_where_small_or_dense_and_sparse_elsewhere():
    assert dense_search(3, 2, 2, 24)  # tiger
    entries = 5 * 92 * 92 * 17
    assert entries > DENSE_SEARCH_SMALL
    assert not dense_search(5, 92, 17, int(0.07 * entries))  # Hallway2: 7 % non-zero
    assert dense_search(5, 92, 17, entries)  # the same shape, dense
    assert not dense_search(5, 870, 30, 13_688)  # TagAvoid: 908 MB dense
