"""SparseArrays holds a DiscretePOMDP's arrays without changing a number."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from strategies import pomdp_specs

import beliefplan


@given(pomdp_specs(states=(2, 5), actions=(1, 3), observations=(1, 4)))
def test_sparse_arrays_are_the_dense_arrays(spec):
    m = spec.build()
    arrays = m.sparse_arrays()
    T, O = arrays.dense()  # noqa: E741
    np.testing.assert_array_equal(T, m.T)
    np.testing.assert_array_equal(O, m.O)
    np.testing.assert_array_equal(arrays.C, m.C)
    np.testing.assert_array_equal(arrays.start, m.initial_belief.probs)
    assert arrays.discount == m.discount
    assert (arrays.n_actions, arrays.n_states, arrays.n_observations) == m.O.shape
    assert arrays.nnz == np.count_nonzero(m.T) + np.count_nonzero(m.O)
    if m.D is None:
        assert arrays.D is None
    else:
        np.testing.assert_array_equal(arrays.D, m.D)


def test_tiger_arrays():
    arrays = beliefplan.make("tiger").sparse_arrays()
    assert (arrays.n_actions, arrays.n_states, arrays.n_observations) == (1, 2, 2)
    assert arrays.nnz == 2 + 4 and arrays.D is not None and arrays.D.shape == (2, 2)
