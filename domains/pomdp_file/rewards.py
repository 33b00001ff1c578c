"""The ``R:`` entries of a ``.pomdp`` file, and the expected immediate reward they give.

A ``.pomdp`` reward :math:`R(a, s, s', o)` may depend on the end state and the
observation; the planner needs only its expectation

.. math::

    r(a, s) = \\sum_{s'} T(s, a, s') \\sum_o O(s', a, o) R(s, a, s', o),

so :func:`expected_rewards` evaluates the entries only where
:math:`T(s, a, s') O(s', a, o) > 0` -- the non-zeros of the products, a few
per state on the standard benchmarks -- instead of over the ``A S^2 Z``
numbers of the dense array.  Each entry covers a product of index sets (one
index, or every one for ``*``); at each point the last entry that covers it
counts, as in the dense reader.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from beliefplan.pomdp import row_products

__all__ = ["RewardEntry", "expected_rewards", "dense_rewards"]


@dataclass(frozen=True, eq=False)
class RewardEntry:
    """One ``R:`` entry: the index it fixes on each axis and its value(s).

    ``fixed`` gives, for the axes (action, start state, end state,
    observation), the one index the entry names, or ``None`` for ``*`` (every
    index).  ``value`` is a number (``R: a : s : s' : o v``), a row over the
    observations (``R: a : s : s'``; the observation axis is then ``None``) or
    a matrix over end states and observations (``R: a : s``; both ``None``).
    """

    fixed: tuple[int | None, int | None, int | None, int | None]
    value: np.ndarray


def expected_rewards(T: Sequence[sp.csr_matrix], O: Sequence[sp.csr_matrix],  # noqa: E741
                     entries: Sequence[RewardEntry]) -> np.ndarray:
    """:math:`r(a, s)`, shape ``(A, S)``, from sparse ``T``, ``O`` and the ``R:`` entries in file order."""
    n_a = len(T)
    n_s = T[0].shape[0] if n_a else 0
    n_z = O[0].shape[1] if n_a else 0
    # all actions at once: T as one block-diagonal matrix over the rows (a, s), O stacked
    coo = [t.tocoo() for t in T]
    shift = np.repeat(np.arange(n_a, dtype=np.int64) * n_s, [c.nnz for c in coo])
    rows = np.concatenate([c.row for c in coo]).astype(np.int64) + shift
    cols = np.concatenate([c.col for c in coo]).astype(np.int64) + shift
    T_all = sp.csr_matrix((np.concatenate([c.data for c in coo]), (rows, cols)), shape=(n_a * n_s,) * 2)
    g, g2, po, w = row_products(T_all, sp.vstack(O, format="csr"))
    pa, ps, pt = g // n_s, g % n_s, g2 % n_s
    value = np.zeros(w.size)
    sizes = (n_a, n_s, n_s, n_z)
    axes = (pa, ps, pt, po)
    index: dict[tuple[bool, ...], tuple[np.ndarray, np.ndarray]] = {}
    for e in entries:
        fixed = e.fixed
        pattern = tuple(f is not None for f in fixed)
        if not any(pattern):
            hit = np.arange(w.size)
        else:
            if pattern not in index:  # points sorted by their indices on the fixed axes
                key = np.zeros(w.size, dtype=np.int64)
                for on, ax, n in zip(pattern, axes, sizes):
                    if on:
                        key = key * n + ax
                order = np.argsort(key, kind="stable")
                index[pattern] = (order, key[order])
            order, keys = index[pattern]
            k = 0
            for f, n in zip(fixed, sizes):
                if f is not None:
                    k = k * n + f
            hit = order[np.searchsorted(keys, k, "left"):np.searchsorted(keys, k, "right")]
        v = e.value
        if v.ndim == 0:
            value[hit] = float(v)
        elif v.ndim == 1:
            value[hit] = v[po[hit]]
        else:
            value[hit] = v[pt[hit], po[hit]]
    return np.bincount(pa * n_s + ps, weights=w * value, minlength=n_a * n_s).reshape(n_a, n_s)


def dense_rewards(shape: tuple[int, int, int, int], entries: Sequence[RewardEntry]) -> np.ndarray:
    """The dense ``R[a, s, s', o]`` the entries give (zeros where none does): for small files only."""
    R = np.zeros(shape)
    for e in entries:
        R[tuple(slice(None) if f is None else f for f in e.fixed)] = e.value
    R.setflags(write=False)
    return R
