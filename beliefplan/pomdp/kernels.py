"""Compiled inner loops of the point-based solver (numba), one call per successor batch.

:mod:`beliefplan.pomdp.pointbased` spends its time in a few loops over small
arrays: the predicted successor beliefs of one belief under every action and
observation, the lower and upper bound at each of them, and the backed-up
alpha vector.  In numpy each is a dozen calls on arrays of a few hundred
entries, so the interpreter's overhead, not the arithmetic, dominated (a
py-spy profile of RockSample(7,8) showed about 14 ms a backup).  Here each is
one compiled function, with the same arithmetic as the numpy reference it
replaces (:meth:`beliefplan.pomdp.upper.Sawtooth.values` for the sawtooth;
``tests/beliefplan/pomdp/test_kernels.py`` checks them against each other).

The functions are compiled on first use and cached on disk (``cache=True``),
so a process pays the compilation once per machine and later processes load
it; numba is imported only when the solver runs (``import beliefplan`` does not
import it).

Layouts
-------
A batch (:class:`~beliefplan.pomdp.factored.Batch`) of group ``x`` into group
``x2`` holds ``nblk`` blocks of ``n2`` successor states each; ``Tt`` is its
stacked transposed transition matrix in CSR (``indptr``, ``indices``,
``data``; row ``i * n2 + s2`` is block ``i``'s successor ``s2``); ``O`` has one
column per (block, observation) with ``col_block`` and ``col_action``.  Alpha
vectors are rows of ``V`` (the first ``m`` are in use).  A sawtooth's points
are in CSR too: point ``i``'s support ``idx[ptr[i]:ptr[i+1]]`` with
``1 / b_i(s)`` in ``inv`` and ``d_i = min(0, v_i - c . b_i)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "eval_batch", "alpha_batch", "saw_value", "saw_add", "lower_value", "dominated_by", "dominates",
    "upper_sweep",
]


@njit(cache=True, nogil=True)
def _saw(w: np.ndarray, c: np.ndarray, ptr: np.ndarray, idx: np.ndarray, inv: np.ndarray,
         d: np.ndarray, order: np.ndarray, n_pts: int, F: np.ndarray) -> float:  # noqa: N803
    """The sawtooth bound at one unnormalized belief ``w`` (Hauskrecht 2000, sec. 4.2)."""
    n = w.shape[0]
    cw = 0.0
    for s in range(n):
        cw += c[s] * w[s]
    best = 0.0
    for ii in range(n_pts):
        i = order[ii]
        di = d[i]
        if di >= 0.0:
            continue
        phi = math.inf
        for k in range(ptr[i], ptr[i + 1]):
            v = w[idx[k]] * inv[k]
            if v < phi:
                phi = v
                if phi * di >= best:  # phi only falls from here, so this point cannot win
                    break
        if phi * di < best:
            best = phi * di
    u = cw + best
    if F.shape[0]:
        top = -math.inf
        for r in range(F.shape[0]):
            acc = 0.0
            for s in range(n):
                acc += F[r, s] * w[s]
            if acc > top:
                top = acc
        if top < u:
            u = top
    return u


@njit(cache=True, nogil=True)
def saw_value(w: np.ndarray, c: np.ndarray, ptr: np.ndarray, idx: np.ndarray, inv: np.ndarray,
              d: np.ndarray, order: np.ndarray, n_pts: int, F: np.ndarray) -> float:  # noqa: N803
    """The sawtooth bound (corners ``c``, points in ``order``, FIB vectors ``F``) at the belief ``w``."""
    return _saw(w, c, ptr, idx, inv, d, order, n_pts, F)


@njit(cache=True, nogil=True)
def lower_value(b: np.ndarray, V: np.ndarray, m: int) -> tuple[float, int]:  # noqa: N803
    """``(max_j V[j] . b, argmax)`` over the first ``m`` rows of ``V``."""
    best, arg = -math.inf, -1
    n = b.shape[0]
    for j in range(m):
        acc = 0.0
        for s in range(n):
            acc += V[j, s] * b[s]
        if acc > best:
            best, arg = acc, j
    return best, arg


@njit(cache=True, nogil=True)
def eval_batch(b: np.ndarray, indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, n2: int,
               O: np.ndarray, col_block: np.ndarray, col_action: np.ndarray,  # noqa: N803, E741
               V: np.ndarray, m: int,  # noqa: N803
               c: np.ndarray, ptr: np.ndarray, idx: np.ndarray, inv: np.ndarray, d: np.ndarray,
               order: np.ndarray, n_pts: int, F: np.ndarray, g: float, qL: np.ndarray, qU: np.ndarray,  # noqa: N803
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One batch's successors of ``b``: their beliefs, probabilities and both bounds.

    Returns ``W`` (``(columns, n2)``: the unnormalized successor beliefs
    :math:`P(o \\mid b, a)\\, b_{ao}`), ``p`` (their probabilities), ``lo`` and
    ``up`` (``P(o) V_L(b_ao)`` and ``P(o) V_U(b_ao)``, the upper at least the
    lower) and ``j`` (the best lower vector at each).  ``g * lo`` and ``g * up``
    are added to ``qL`` and ``qU`` at each column's action.
    """
    n_rows = indptr.shape[0] - 1
    bp = np.zeros(n_rows)
    for r in range(n_rows):
        acc = 0.0
        for k in range(indptr[r], indptr[r + 1]):
            acc += data[k] * b[indices[k]]
        bp[r] = acc
    n_cols = O.shape[1]
    W = np.empty((n_cols, n2))  # noqa: N806
    p = np.empty(n_cols)
    for col in range(n_cols):
        base = col_block[col] * n2
        tot = 0.0
        for s2 in range(n2):
            w = bp[base + s2] * O[s2, col]
            W[col, s2] = w
            tot += w
        p[col] = tot
    lo = np.empty(n_cols)
    up = np.empty(n_cols)
    j = np.zeros(n_cols, dtype=np.int64)
    if m > 0:
        vals = W @ V[:m].T
        for col in range(n_cols):
            best, arg = vals[col, 0], 0
            for k in range(1, m):
                if vals[col, k] > best:
                    best, arg = vals[col, k], k
            lo[col] = best
            j[col] = arg
    else:
        lo[:] = -math.inf
    for col in range(n_cols):
        if p[col] <= 0.0:
            lo[col] = 0.0
            up[col] = 0.0
        else:
            u = _saw(W[col], c, ptr, idx, inv, d, order, n_pts, F)
            up[col] = u if u > lo[col] else lo[col]
        a = col_action[col]
        qL[a] += g * lo[col]
        qU[a] += g * up[col]
    return W, p, lo, up, j


@njit(cache=True, nogil=True)
def alpha_batch(alpha: np.ndarray, a: int, g: float, indptr: np.ndarray, indices: np.ndarray,
                data: np.ndarray, n2: int, O: np.ndarray, col_block: np.ndarray,  # noqa: N803, E741
                col_action: np.ndarray, j: np.ndarray, V: np.ndarray) -> None:  # noqa: N803
    """Add one batch's part of the backed-up vector of action ``a`` to ``alpha``.

    :math:`\\alpha \\mathrel{+}= \\gamma \\sum_{o} T_a\\, \\mathrm{diag}(O_{a,o})\\, \\alpha_{j(o)}`
    over the batch's columns of action ``a`` (Pineau et al. 2003, eq. 10-12).
    """
    n_rows = indptr.shape[0] - 1
    G = np.zeros(n_rows)  # noqa: N806
    for col in range(O.shape[1]):
        if col_action[col] != a:
            continue
        base = col_block[col] * n2
        jc = j[col]
        for s2 in range(n2):
            G[base + s2] += O[s2, col] * V[jc, s2]
    for r in range(n_rows):
        gr = G[r]
        if gr != 0.0:
            for k in range(indptr[r], indptr[r + 1]):
                alpha[indices[k]] += g * data[k] * gr


@njit(cache=True, nogil=True)
def dominated_by(alpha: np.ndarray, V: np.ndarray, m: int, tol: float) -> bool:  # noqa: N803
    """Whether some row of ``V[:m]`` is at least ``alpha - tol`` everywhere."""
    n = alpha.shape[0]
    for j in range(m):
        ok = True
        for s in range(n):
            if V[j, s] < alpha[s] - tol:
                ok = False
                break
        if ok:
            return True
    return False


@njit(cache=True, nogil=True)
def dominates(alpha: np.ndarray, V: np.ndarray, m: int) -> np.ndarray:  # noqa: N803
    """Which rows of ``V[:m]`` ``alpha`` is at least everywhere (boolean, shape ``(m,)``)."""
    n = alpha.shape[0]
    out = np.zeros(m, dtype=np.bool_)
    for j in range(m):
        ok = True
        for s in range(n):
            if alpha[s] < V[j, s]:
                ok = False
                break
        out[j] = ok
    return out


@njit(cache=True, nogil=True)
def upper_sweep(vU: np.ndarray, ptr: np.ndarray, act: np.ndarray, p: np.ndarray,  # noqa: N803
                child: np.ndarray, fb: np.ndarray, R: np.ndarray, dec: np.ndarray, g: float,  # noqa: N803
                tol: float, max_sweeps: int) -> int:
    """Value iteration of the upper bound over the graph of sampled beliefs, in place.

    Node ``i`` has the rewards ``R[i]`` (one per action), the best decision
    ``dec[i]`` and, for its columns ``ptr[i]:ptr[i+1]`` (an action and an
    observation of probability ``p``), either a child node ``child >= 0``,
    valued ``p * vU[child] + fb`` (``fb`` a margin for the difference between
    the child's belief and the node's), or an upper bound ``fb`` on
    ``P(o) V^*`` there.
    Each sweep sets ``vU[i] = min(vU[i], max(dec[i], max_a R[i, a] + g * sum))``
    (Gauss-Seidel, last node first); every value stays an upper bound on
    :math:`V^*` at its belief, since the Bellman operator maps upper bounds to
    upper bounds.  Stops once no value falls by more than ``tol``; returns the
    number of sweeps.
    """
    n = vU.shape[0]
    n_a = R.shape[1]
    q = np.empty(n_a)
    sweeps = 0
    for _ in range(max_sweeps):
        sweeps += 1
        change = 0.0
        for i in range(n - 1, -1, -1):
            for a in range(n_a):
                q[a] = R[i, a]
            for k in range(ptr[i], ptr[i + 1]):
                ch = child[k]
                q[act[k]] += g * (p[k] * vU[ch] + fb[k] if ch >= 0 else fb[k])
            v = dec[i]
            for a in range(n_a):
                if q[a] > v:
                    v = q[a]
            if v < vU[i]:
                if vU[i] - v > change:
                    change = vU[i] - v
                vU[i] = v
        if change <= tol:
            break
    return sweeps


@njit(cache=True, nogil=True)
def saw_add(B: np.ndarray, v: np.ndarray, d: np.ndarray, ptr: np.ndarray, idx: np.ndarray,  # noqa: N803
            inv: np.ndarray, m: int, b: np.ndarray, v_new: float, d_new: float, nz: np.ndarray,
            tol: float) -> tuple[int, int]:
    """Add a sawtooth point in place, removing the points it dominates (:meth:`.upper.Sawtooth.add`).

    ``B``, ``v``, ``d`` (``min(0, v - c . b)``), ``ptr``, ``idx``, ``inv`` are the
    points' arrays with room for one more point and its support ``nz`` (sorted
    by decreasing ``b``).  Point ``i`` is dominated when
    :math:`\\phi(b_i)\\, d_{new} \\le d_i - tol`, with
    :math:`\\phi(b_i) = \\min_{s \\in nz} b_i(s) / b(s)`.  Returns ``(m, removed)``.
    """
    removed = 0
    e = ptr[m]
    if m > 0 and d_new < 0.0:
        k = 0
        e = 0
        for i in range(m):
            start, end = ptr[i], ptr[i + 1]
            phi = math.inf
            dom = True
            for q in range(nz.shape[0]):
                s = nz[q]
                r = B[i, s] / b[s]
                if r < phi:
                    phi = r
                    if phi * d_new > d[i] - tol:  # phi only falls: no longer dominated
                        dom = False
                        break
            if dom and phi * d_new > d[i] - tol:
                dom = False
            if dom:
                removed += 1
                continue
            if k != i:
                for s in range(B.shape[1]):
                    B[k, s] = B[i, s]
                v[k] = v[i]
                d[k] = d[i]
            ptr[k] = e
            if e != start:
                for q in range(start, end):
                    idx[e + q - start] = idx[q]
                    inv[e + q - start] = inv[q]
            e += end - start
            k += 1
        m = k
    for s in range(B.shape[1]):
        B[m, s] = b[s]
    v[m] = v_new
    d[m] = d_new
    ptr[m] = e
    for q in range(nz.shape[0]):
        idx[e] = nz[q]
        inv[e] = 1.0 / b[nz[q]]
        e += 1
    ptr[m + 1] = e
    return m + 1, removed
