"""The point-based solver's inner loops in plain numpy: the reference for :mod:`.kernels`, and for short runs.

Every function here has the signature and the results of its compiled twin
in :mod:`beliefplan.pomdp.kernels` (``tests/beliefplan/pomdp/test_kernels.py``
checks that they agree on random inputs).  The solver takes this path when a
run is too short to pay for numba's import and the loading of the compiled
code (about a second on a quiet machine; :class:`~.pointbased.SolverOptions`
``kernels``), e.g. Tiger within 0.1 s.

``upper_sweep`` is Jacobi here (all nodes at once, vectorized) where the
compiled one is Gauss-Seidel; both only lower values that stay upper bounds,
and both stop at the same fixed point.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "eval_batch", "alpha_batch", "saw_value", "saw_add", "lower_value", "dominated_by", "dominates",
    "upper_sweep",
]


def _saw_many(W: np.ndarray, c: np.ndarray, ptr: np.ndarray, idx: np.ndarray, inv: np.ndarray,  # noqa: N803
              d: np.ndarray, n_pts: int, F: np.ndarray) -> np.ndarray:  # noqa: N803
    """The sawtooth bound at each row of ``W`` (unnormalized beliefs)."""
    out = W @ c
    if n_pts:
        lens = np.diff(ptr[: n_pts + 1])
        # a point whose support is not inside a row's has phi = 0 there, its term 0: only the points
        # whose first support state is in some row's support can lower a row
        rel = np.flatnonzero(lens > 0)
        rel = rel[(W[:, idx[ptr[rel]]] > 0.0).any(axis=0)]
        if len(rel) == n_pts:
            phi = np.minimum.reduceat(W[:, idx[: ptr[n_pts]]] * inv[: ptr[n_pts]], ptr[:n_pts], axis=1)
            out = out + np.minimum(0.0, (phi * d[:n_pts]).min(axis=1))
        elif len(rel):
            ln = lens[rel]
            ends = np.cumsum(ln)
            pos = np.repeat(ptr[rel] - ends + ln, ln) + np.arange(int(ends[-1]))
            phi = np.minimum.reduceat(W[:, idx[pos]] * inv[pos], ends - ln, axis=1)
            out = out + np.minimum(0.0, (phi * d[rel]).min(axis=1))
    if F.shape[0]:
        out = np.minimum(out, (W @ F.T).max(axis=1))
    return out


def saw_value(w: np.ndarray, c: np.ndarray, ptr: np.ndarray, idx: np.ndarray, inv: np.ndarray,
              d: np.ndarray, order: np.ndarray, n_pts: int, F: np.ndarray) -> float:  # noqa: N803
    return float(_saw_many(w[None, :], c, ptr, idx, inv, d, n_pts, F)[0])


def lower_value(b: np.ndarray, V: np.ndarray, m: int) -> tuple[float, int]:  # noqa: N803
    if m == 0:
        return -np.inf, -1
    vals = V[:m] @ b
    j = int(np.argmax(vals))
    return float(vals[j]), j


def eval_batch(b: np.ndarray, indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, n2: int,
               O: np.ndarray, col_block: np.ndarray, col_action: np.ndarray,  # noqa: N803, E741
               V: np.ndarray, m: int,  # noqa: N803
               c: np.ndarray, ptr: np.ndarray, idx: np.ndarray, inv: np.ndarray, d: np.ndarray,
               order: np.ndarray, n_pts: int, F: np.ndarray, g: float, qL: np.ndarray,  # noqa: N803
               qU: np.ndarray,  # noqa: N803
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n_rows = indptr.shape[0] - 1
    rows = np.repeat(np.arange(n_rows), np.diff(indptr))
    bp = np.bincount(rows, weights=data * b[indices], minlength=n_rows)
    W = bp.reshape(-1, n2)[col_block] * O.T  # noqa: N806
    p = W.sum(axis=1)
    if m:
        vals = W @ V[:m].T
        j = vals.argmax(axis=1)
        lo = vals[np.arange(len(j)), j]
    else:
        j = np.zeros(len(p), dtype=np.int64)
        lo = np.full(len(p), -np.inf)
    up = np.maximum(_saw_many(W, c, ptr, idx, inv, d, n_pts, F), lo)
    dead = p <= 0.0
    lo[dead] = 0.0
    up[dead] = 0.0
    n_a = len(qL)
    qL += g * np.bincount(col_action, weights=lo, minlength=n_a)
    qU += g * np.bincount(col_action, weights=up, minlength=n_a)
    return W, p, lo, up, j


def alpha_batch(alpha: np.ndarray, a: int, g: float, indptr: np.ndarray, indices: np.ndarray,
                data: np.ndarray, n2: int, O: np.ndarray, col_block: np.ndarray,  # noqa: N803, E741
                col_action: np.ndarray, j: np.ndarray, V: np.ndarray) -> None:  # noqa: N803
    n_rows = indptr.shape[0] - 1
    cols = np.flatnonzero(col_action == a)
    if not len(cols):
        return
    G = np.zeros((n_rows // n2, n2))  # noqa: N806
    np.add.at(G, col_block[cols], O[:, cols].T * V[j[cols]])
    rows = np.repeat(np.arange(n_rows), np.diff(indptr))
    alpha += g * np.bincount(indices, weights=data * G.ravel()[rows], minlength=len(alpha))


def dominated_by(alpha: np.ndarray, V: np.ndarray, m: int, tol: float) -> bool:  # noqa: N803
    return bool(m and np.any(np.all(V[:m] >= alpha - tol, axis=1)))


def dominates(alpha: np.ndarray, V: np.ndarray, m: int) -> np.ndarray:  # noqa: N803
    return np.all(alpha >= V[:m], axis=1)


def upper_sweep(vU: np.ndarray, ptr: np.ndarray, act: np.ndarray, p: np.ndarray,  # noqa: N803
                child: np.ndarray, fb: np.ndarray, R: np.ndarray, dec: np.ndarray, g: float,  # noqa: N803
                tol: float, max_sweeps: int) -> int:
    n, n_a = R.shape
    node = np.repeat(np.arange(n), np.diff(ptr))
    key = node * n_a + act
    has = child >= 0
    kid = np.where(has, child, 0)
    sweeps = 0
    for _ in range(max_sweeps):
        sweeps += 1
        w = np.where(has, p * vU[kid], 0.0) + fb
        q = R + g * np.bincount(key, weights=w, minlength=n * n_a).reshape(n, n_a)
        v = np.maximum(q.max(axis=1), dec)
        drop = vU - v
        np.minimum(vU, v, out=vU)
        if drop.max(initial=0.0) <= tol:
            break
    return sweeps


def saw_add(B: np.ndarray, v: np.ndarray, d: np.ndarray, ptr: np.ndarray, idx: np.ndarray,  # noqa: N803
            inv: np.ndarray, m: int, b: np.ndarray, v_new: float, d_new: float, nz: np.ndarray,
            tol: float) -> tuple[int, int]:
    removed = 0
    if m and d_new < 0.0:
        phi = (B[:m, nz] / b[nz]).min(axis=1)
        dominated = phi * d_new <= d[:m] - tol
        removed = int(dominated.sum())
        if removed:
            keep = np.flatnonzero(~dominated)
            k = len(keep)
            lens = np.diff(ptr[: m + 1])
            entries = np.repeat(~dominated, lens)
            nnz = int(entries.sum())
            idx[:nnz] = idx[: ptr[m]][entries]
            inv[:nnz] = inv[: ptr[m]][entries]
            ptr[1 : k + 1] = np.cumsum(lens[keep])
            B[:k] = B[keep]
            v[:k] = v[keep]
            d[:k] = d[keep]
            m = k
    e = int(ptr[m])
    B[m] = b
    v[m] = v_new
    d[m] = d_new
    idx[e : e + len(nz)] = nz
    inv[e : e + len(nz)] = 1.0 / b[nz]
    ptr[m + 1] = e + len(nz)
    return m + 1, removed
