"""Upper bounds on the discounted infinite-horizon value: the fast informed bound and a sawtooth point set.

Rewards are maximized here (``R = -C``).  Two bounds, each an upper bound on
the optimal value :math:`V^*` at every belief, are combined by their minimum:

Fast informed bound (Hauskrecht 2000, eq. 8)
    One vector per action, the fixed point of

    .. math::

        Q(s, a) = R(s, a) + \\gamma \\sum_{x', o} \\max_{a'} \\sum_{s' \\in x'}
                  T_a(s, s') O_a(s', o)\\, Q(s', a'),

    where the observed part :math:`x'` of the next state counts as part of the
    observation (mixed observability, Ong et al. 2009; without an observed
    part there is one :math:`x'`).  Terminal decisions enter as vectors of
    fixed value.  :func:`fast_informed_bound` iterates from the MDP's
    Q-values, which satisfy :math:`H Q \\le Q`; the operator is monotone, so
    every iterate is an upper bound and they decrease to the fixed point: the
    iteration may stop at any time (a time limit) and still be sound.
Sawtooth interpolation (Hauskrecht 2000, sec. 4.2; Smith and Simmons 2005, sec. 3.2)
    Corner values :math:`c(s) = \\max_a Q(s, a)` and points
    :math:`(b_i, v_i)` with :math:`v_i \\ge V^*(b_i)`:

    .. math::

        U(b) = c \\cdot b + \\min\\big(0, \\min_i \\phi_i(b)\\,(v_i - c \\cdot b_i)\\big), \\qquad
        \\phi_i(b) = \\min_{s:\\, b_i(s) > 0} b(s) / b_i(s),

    the least concave-majorant-like interpolation through the corners and one
    point at a time.  :math:`U` is positively homogeneous of degree one, so the
    solver evaluates it at unnormalized successor beliefs
    :math:`P(o \\mid b, a)\\, b_{ao}` directly (:meth:`Sawtooth.values`).

References
----------
M. Hauskrecht, "Value-function approximations for partially observable Markov
decision processes", JAIR 13:33-94, 2000.
T. Smith and R. Simmons, "Point-based POMDP algorithms: improved analysis and
implementation", UAI 2005.
S. C. W. Ong, S. W. Png, D. Hsu and W. S. Lee, "POMDPs for robotic tasks with
mixed observability", RSS 2009.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.sparse as sp

from .factored import ZERO, Factored

__all__ = ["FIBResult", "fast_informed_bound", "Sawtooth"]


class FIBResult:
    """The fast informed bound: ``Q`` of shape ``(A + K, S)`` (actions, then decisions), and how it ended.

    Attributes
    ----------
    Q : ndarray, shape (A + K, S)
        Upper bounds on the optimal Q-values of the actions, then the decisions' rewards.
    iterations : int
    residual : float
        The last iteration's largest change (0 at the fixed point).
    converged : bool
    seconds : float
    """

    def __init__(
        self, Q: np.ndarray, iterations: int, residual: float, converged: bool, seconds: float
    ) -> None:
        self.Q, self.iterations, self.residual, self.converged, self.seconds = (
            Q,
            iterations,
            residual,
            converged,
            seconds,
        )

    @property
    def values(self) -> np.ndarray:
        """:math:`\\max_a Q(s, a)`: the bound at each corner of the simplex."""
        return self.Q.max(axis=0)


class _Keys:
    """Every action's terms :math:`T_a(s,s') O_a(s',o)` grouped by the key ``(a, s, x', o)``.

    Keys with one term are valued by the next state's best Q (no maximum over
    a sum is needed); the others through a sparse matrix product.
    """

    def __init__(self, fm: Factored) -> None:
        arr = fm.arrays
        n_s = arr.n_states
        S_t, S2_t, O_t, VAL = [], [], [], []
        for a in range(arr.n_actions):
            T = arr.T[a].tocoo()
            keep = T.data > ZERO
            s, s2, tv = T.row[keep].astype(np.int64), T.col[keep].astype(np.int64), T.data[keep]
            O_a = arr.O[a].tocsr()
            # one term per (s, s2, o) with O_a(s2, o) > 0
            counts = np.diff(O_a.indptr)[s2]
            rep = np.repeat(np.arange(len(s)), counts)
            starts = O_a.indptr[s2]
            offs = np.arange(len(rep)) - np.repeat(np.cumsum(counts) - counts, counts)
            pos = np.repeat(starts, counts) + offs
            o = O_a.indices[pos]
            val = tv[rep] * O_a.data[pos]
            ok = val > ZERO
            S_t.append(s[rep][ok] + a * n_s)  # the row: (action, state)
            S2_t.append(s2[rep][ok])
            O_t.append(o[ok].astype(np.int64))
            VAL.append(val[ok])
        s_t, s2_t, o_t, val = (np.concatenate(v) for v in (S_t, S2_t, O_t, VAL))
        x2 = fm.group_of[s2_t]
        n_z, n_x = max(arr.n_observations, 1), max(fm.n_groups, 1)
        key = (s_t * n_x + x2) * n_z + o_t
        uniq, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        single = cnt[inv] == 1
        self.n_rows = arr.n_actions * n_s
        self.s1, self.s2_1, self.v1 = s_t[single], s2_t[single], val[single]
        multi = ~single
        if multi.any():
            mk, minv = np.unique(inv[multi], return_inverse=True)
            self.E = sp.csr_matrix((val[multi], (minv, s2_t[multi])), shape=(len(mk), n_s))
            self.key_state = (uniq[mk] // n_z) // n_x
        else:
            self.E = None
            self.key_state = np.zeros(0, dtype=np.int64)

    def future(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """:math:`\\sum_{x',o} \\max_{a'} \\sum_{s'} T_a(s,s') O_a(s',o) Q(s', a')` at every ``(a, s)``."""
        out = np.bincount(self.s1, weights=self.v1 * V[self.s2_1], minlength=self.n_rows).astype(float)
        if self.E is not None:
            best = np.asarray((self.E @ Q.T).max(axis=1)).ravel()
            out += np.bincount(self.key_state, weights=best, minlength=self.n_rows)
        return out


def fast_informed_bound(
    fm: Factored, *, tol: float = 1e-9, deadline: float | None = None, max_iterations: int = 100_000
) -> FIBResult:
    """The fast informed bound of the factored model ``fm`` (see the module docstring).

    Parameters
    ----------
    fm : Factored
    tol : float, optional
        Stop when no Q-value changes by more than ``tol`` times the value scale.
    deadline : float, optional
        A :func:`time.perf_counter` time after which the iteration stops (the
        result is then a looser, still admissible bound).
    max_iterations : int, optional

    Returns
    -------
    FIBResult
    """
    t0 = time.perf_counter()
    arr = fm.arrays
    g = fm.discount
    R = -np.asarray(arr.C, dtype=float)
    n_a, n_s = R.shape
    dec = np.zeros((0, n_s)) if arr.D is None or not np.size(arr.D) else -np.asarray(arr.D, dtype=float)
    top = max(float(R.max(initial=0.0)) / (1.0 - g), float(dec.max(initial=-np.inf)))
    scale = max(1.0, abs(top), float(np.abs(R).max(initial=0.0)) / (1.0 - g))
    V = np.full(n_s, top)
    # the MDP first: V <- max(dec, max_a R_a + g T_a V), from a constant upper bound (monotone decreasing)
    it = 0
    residual = np.inf
    Tall = sp.vstack([t.tocsr() for t in arr.T]).tocsr()  # (A * S, S): one product serves every action
    while it < max_iterations:
        it += 1
        Qm = R + g * (Tall @ V).reshape(n_a, n_s)
        Vn = np.max(np.vstack([Qm, dec]), axis=0) if dec.size else Qm.max(axis=0)
        Vn = np.minimum(Vn, V)  # monotone from an upper bound; the minimum only guards round-off
        residual = float(np.abs(Vn - V).max())
        V = Vn
        if residual <= tol * scale or (deadline is not None and time.perf_counter() >= deadline):
            break
    Q = np.vstack([R + g * (Tall @ V).reshape(n_a, n_s), dec])
    Q = np.minimum(Q, np.vstack([np.full((n_a, n_s), top), dec]))
    keys = _Keys(fm)
    iterations = 0
    residual = np.inf
    while iterations < max_iterations:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        iterations += 1
        V = Q.max(axis=0)
        Qa = R + g * keys.future(Q, V).reshape(n_a, n_s)
        Qa = np.minimum(Qa, Q[:n_a])
        residual = float(np.abs(Qa - Q[:n_a]).max())
        Q[:n_a] = Qa
        if residual <= tol * scale:
            break
    return FIBResult(Q, iterations, residual, residual <= tol * scale, time.perf_counter() - t0)


class Sawtooth:
    """The sawtooth upper bound of one group of states (see the module docstring).

    Parameters
    ----------
    corners : ndarray, shape (n,)
        Upper bounds on the value at the group's corners.
    vectors : ndarray, shape (m, n), optional
        Extra upper-bound vectors (the fast informed bound's): the bound is
        also at most :math:`\\max_j \\beta_j \\cdot b`.
    """

    def __init__(self, corners: np.ndarray, vectors: np.ndarray | None = None, kernels: Any = None) -> None:
        self.c = np.asarray(corners, dtype=float).copy()
        self.vectors = None if vectors is None else np.ascontiguousarray(vectors, dtype=float)
        self.n = self.c.shape[0]
        self.F = np.zeros((0, self.n)) if self.vectors is None else self.vectors
        if kernels is None:
            from . import kernels_np as kernels
        self.K = kernels
        self._B = np.zeros((8, self.n))  # the points' beliefs, one per row (grown by doubling)
        self._v = np.zeros(8)
        self.m = 0
        self._pack()

    def _pack(self) -> None:
        """Lay the points' supports out CSR-like with ``1 / b_i(s)`` (for :meth:`values` and the kernels).

        Arrays have spare room (``_ptr[m]`` entries of ``_idx`` and ``_inv`` are in use).
        """
        B = self._B[: self.m]
        rows, cols = np.nonzero(B > 0.0)
        # each support largest entry first: the compiled evaluation stops a point early once it cannot win
        srt = np.lexsort((-B[rows, cols], rows))
        rows, cols = rows[srt], cols[srt]
        cap = len(self._v)
        self._ptr = np.zeros(cap + 1, dtype=np.int64)
        np.cumsum(np.bincount(rows, minlength=self.m), out=self._ptr[1 : self.m + 1])
        room = max(2 * len(cols), 8 * self.n)
        self._idx = np.zeros(room, dtype=np.int64)
        self._inv = np.zeros(room)
        self._idx[: len(cols)] = cols
        self._inv[: len(cols)] = 1.0 / B[rows, cols]
        self._d = np.zeros(cap)
        self._d[: self.m] = np.minimum(0.0, self._v[: self.m] - B @ self.c)
        self._order = np.argsort(self._d[: self.m], kind="stable")  # the most promising points first

    def __len__(self) -> int:
        return self.m

    def lower_corner(self, s: int, v: float) -> bool:
        """Lower the corner value ``c[s]`` to ``v`` (an upper bound on the value at the corner belief).

        The sawtooth stays an upper bound with any corners that are (Hauskrecht 2000,
        sec. 4.2: it rests on the convexity of :math:`V^*` alone); the points' ``d_i``
        are recomputed.  Returns whether ``c[s]`` fell.
        """
        if not v < self.c[s]:
            return False
        self.c[s] = v
        m = self.m
        self._d[:m] = np.minimum(0.0, self._v[:m] - self._B[:m] @ self.c)
        self._order = np.argsort(self._d[:m], kind="stable")
        return True

    @property
    def points(self) -> list[tuple[np.ndarray, float]]:
        """The stored points ``(b_i, v_i)``."""
        return [(self._B[i].copy(), float(self._v[i])) for i in range(self.m)]

    def add(self, b: np.ndarray, v: float) -> int:
        """Add the point ``(b, v)`` (``v`` must be an upper bound on the value at ``b``).

        Points that the new one dominates are removed: a point :math:`(b_i, v_i)`
        whose interpolation by the new point alone, :math:`c \\cdot b_i + \\phi(b_i)(v - c \\cdot b)`,
        is at most :math:`v_i` bounds nothing more tightly anywhere, since
        :math:`\\phi(b') \\ge \\phi_i(b')\\,\\phi(b_i)` for every :math:`b'` (Smith and
        Simmons 2005 prune such points too).  Returns how many were removed.
        """
        b = np.ascontiguousarray(b, dtype=float)
        d = min(0.0, float(v) - float(self.c @ b))
        nz = np.flatnonzero(b > 0.0)
        nz = nz[np.argsort(-b[nz], kind="stable")]
        if self.m + 1 > len(self._v):  # room for one more point
            cap = 2 * len(self._v)
            self._B = np.vstack([self._B, np.zeros_like(self._B)])
            self._v = np.resize(self._v, cap)
            self._d = np.resize(self._d, cap)
            self._ptr = np.concatenate([self._ptr, np.full(cap + 1 - len(self._ptr), self._ptr[self.m])])
        if self._ptr[self.m] + len(nz) > len(self._idx):
            room = 2 * (self._ptr[self.m] + len(nz))
            self._idx = np.resize(self._idx, room)
            self._inv = np.resize(self._inv, room)
        tol = 1e-12 * max(1.0, abs(float(v)))
        m, removed = self.K.saw_add(
            self._B, self._v, self._d, self._ptr, self._idx, self._inv, self.m, b, float(v), d, nz, tol
        )
        self.m = int(m)
        self._order = np.argsort(self._d[: self.m], kind="stable")
        return int(removed)

    def values(self, W: np.ndarray) -> np.ndarray:
        """The (homogeneous) bound at each column of ``W`` (shape ``(n, k)``, unnormalized beliefs)."""
        out = self.c @ W
        if self.m:
            self._first = self._idx[self._ptr[: self.m]]
            self._last = self._idx[self._ptr[1 : self.m + 1] - 1]
            # a point whose support is not inside the column's has phi = 0: test two of its states first
            rel = np.flatnonzero(((W[self._first] > 0.0) & (W[self._last] > 0.0)).any(axis=1))
            if len(rel):
                if len(rel) == self.m:
                    nnz = self._ptr[self.m]
                    idx, inv = self._idx[:nnz], self._inv[:nnz]
                    ptr, d = self._ptr[: self.m], self._d[: self.m]
                else:
                    lens = self._ptr[rel + 1] - self._ptr[rel]
                    starts = np.repeat(self._ptr[rel] - np.cumsum(lens) + lens, lens)
                    pos = starts + np.arange(int(lens.sum()))
                    idx, inv, d = self._idx[pos], self._inv[pos], self._d[rel]
                    ptr = np.cumsum(lens) - lens
                phi = np.minimum.reduceat(W[idx] * inv[:, None], ptr, axis=0)
                out = out + np.minimum(0.0, (phi * d[:, None]).min(axis=0))
        if self.vectors is not None:
            out = np.minimum(out, (self.vectors @ W).max(axis=0))
        return out

    def value(self, b: np.ndarray) -> float:
        """The bound at one belief ``b`` of the group."""
        return float(self.values(b[:, None])[0])
