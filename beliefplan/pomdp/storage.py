"""How :class:`~beliefplan.DiscretePOMDP` holds its transitions and observations.

A finite POMDP's transition table :math:`T_a(s, s')` and observation table
:math:`O_a(s', o)` are held, each on its own, either as one dense
``(A, R, K)`` array or as one CSR matrix per action, whichever takes less
memory (``storage="auto"``).  Small models (Tiger, the classic Cassandra
files) stay dense, where numpy's dense kernels are fastest; the standard
benchmarks are sparse (TagAvoid's transitions: 18,240 non-zeros of 3.8
million entries; RockSample(11,11)'s: one per row of 249,856), and their dense
arrays would not fit.

:class:`Table` is one such table with the few operations the model's hooks
need (a belief pushed through it, a row sampled, a dense or CSR view), so the
hooks do not care how it is held.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..beliefs import PROBABILITY_TOL
from ..errors import InvalidProblem

__all__ = ["Table", "STORAGES", "DENSE_VIEW_LIMIT", "DENSE_SEARCH_LIMIT", "csr_bytes", "format_size",
           "dense_search", "row_products"]

#: The ways a table may be held: ``"auto"`` picks the smaller of the other two.
STORAGES = ("auto", "dense", "sparse")

#: The most bytes a dense view (``model.T``, ``model.O``) of a sparse table may take.
DENSE_VIEW_LIMIT = 2**28

#: The most bytes the finite-horizon search's dense products ``T O`` (``8 A S^2 Z``) may take
#: for it to use them; beyond, it works on CSR matrices (see :func:`dense_search`).
DENSE_SEARCH_LIMIT = 2**26
#: Products ``T O`` with at most this many entries (2 MiB) are always searched dense.
DENSE_SEARCH_SMALL = 2**18
#: ... and larger ones while at least this share of their entries are non-zero.
DENSE_SEARCH_DENSITY = 0.25

#: How far a probability may be below 0, or a row's sum from 1.


def csr_bytes(nnz: int, rows: int) -> int:
    """Bytes of CSR matrices with ``nnz`` stored numbers over ``rows`` rows in all (int32 indices)."""
    return 12 * int(nnz) + 4 * (int(rows) + 1)


def format_size(n: float) -> str:
    """``n`` bytes in MiB or GiB, three significant digits (``'2.6 GiB'``)."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} bytes"


def dense_search(n_actions: int, n_states: int, n_observations: int, nnz_products: int | None = None
                 ) -> bool:
    """Whether the finite-horizon search and its bounds work on dense arrays for a model of this shape.

    They do where the dense products :math:`T_a(s, s') O_a(s', o)` (``A S^2 Z``
    entries, ``nnz_products`` of them non-zero) fit in :data:`DENSE_SEARCH_LIMIT`
    bytes and are either small (:data:`DENSE_SEARCH_SMALL` entries) or dense
    (:data:`DENSE_SEARCH_DENSITY`); elsewhere CSR matrices are faster.  The
    values are the same either way, to round-off.  Measured with
    ``python benchmarks/bench_sparse.py`` (docs/pomdp-files.md, "Sparse models"):
    on the classic files and random dense models of up to 40 states the dense
    path is 2 to 9 times faster for a first plan, on Hallway2 (7 % non-zero)
    the sparse one twice as fast, on RockSample(4,4) (0.3 %) 12 times.  Without
    ``nnz_products`` the answer is whether the dense path could be taken (its memory).
    """
    entries = n_actions * n_states * n_states * n_observations
    if 8 * entries > DENSE_SEARCH_LIMIT:
        return False
    if nnz_products is None:
        return True
    return entries <= DENSE_SEARCH_SMALL or nnz_products >= DENSE_SEARCH_DENSITY * entries


def row_products(Ta: sp.spmatrix, Ob: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every product ``Ta[s, t] * Ob[t, o]`` of two sparse matrices' non-zeros, as flat arrays.

    Returns ``(s, t, o, value)``, one entry per pair of a stored entry of
    ``Ta`` and a stored entry of row ``t`` of ``Ob`` (in ``Ta``'s COO order):
    the non-zeros of :math:`T_a(s, s') O_a(s', o)` for a finite POMDP, without
    the dense ``(S, S, Z)`` array.
    """
    T = Ta.tocoo()
    counts = np.diff(Ob.indptr)[T.col]
    first = np.repeat(Ob.indptr[T.col], counts)
    starts = np.cumsum(counts) - counts
    pos = first + (np.arange(int(counts.sum())) - np.repeat(starts, counts))
    return (np.repeat(T.row, counts).astype(np.int64), np.repeat(T.col, counts).astype(np.int64),
            Ob.indices[pos].astype(np.int64), np.repeat(T.data, counts) * Ob.data[pos])


def _canonical(m: Any, shape: tuple[int, int]) -> sp.csr_matrix:
    """``m`` as a float CSR matrix with sorted indices, no duplicates and no stored zeros."""
    if sp.isspmatrix_csr(m) and m.dtype == np.float64 and m.has_canonical_format and not (m.data == 0).any():
        out = m  # already canonical: held as it is
    else:
        out = sp.csr_matrix(m, dtype=float)
        out.sum_duplicates()
        out.eliminate_zeros()
        out.sort_indices()
    if out.shape != shape:
        raise ValueError(f"shape {out.shape}")
    return out


def _check_dense(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise InvalidProblem(f"{name} must be finite")
    if np.any(arr < -PROBABILITY_TOL):
        raise InvalidProblem(f"{name} must be >= 0, found {float(arr.min())!r}")
    sums = arr.sum(axis=2)
    bad = np.argwhere(np.abs(sums - 1.0) > PROBABILITY_TOL)
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise InvalidProblem(f"{name} rows must sum to 1; row {idx} sums to {float(sums[idx])!r}")


def _check_sparse(name: str, mats: Sequence[sp.csr_matrix]) -> None:
    for a, m in enumerate(mats):
        if not np.all(np.isfinite(m.data)):
            raise InvalidProblem(f"{name} must be finite")
        if m.data.size and m.data.min() < -PROBABILITY_TOL:
            raise InvalidProblem(f"{name} must be >= 0, found {float(m.data.min())!r}")
        sums = np.asarray(m.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(sums - 1.0) > PROBABILITY_TOL)
        if bad.size:
            r = int(bad[0])
            raise InvalidProblem(f"{name} rows must sum to 1; row {(a, r)} sums to {float(sums[r])!r}")


def _is_sparse_input(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and any(sp.issparse(v) for v in value)


class Table:
    """One stochastic table of a finite POMDP: ``A`` matrices of shape ``(R, K)``, rows summing to 1.

    Held either dense (:attr:`dense`, a read-only ``(A, R, K)`` array) or
    sparse (:attr:`sparse`, ``A`` CSR matrices); exactly one of the two is set.
    Built by :meth:`build`, which validates.
    """

    __slots__ = ("name", "shape", "dense", "sparse", "_view")

    def __init__(self, name: str, shape: tuple[int, int, int], dense: np.ndarray | None,
                 sparse: tuple[sp.csr_matrix, ...] | None) -> None:
        self.name = name
        self.shape = shape
        self.dense = dense
        self.sparse = sparse
        self._view: np.ndarray | None = None

    # ------------------------------------------------------------ building
    @classmethod
    def build(cls, name: str, value: Any, *, n_actions: int | None, n_rows: int | None,
              n_cols: int | None, storage: str = "auto", square: bool = False) -> Table:
        """Validate ``value`` (an ``(A, R, K)`` array_like, or a sequence of sparse matrices) and hold it.

        ``n_actions``, ``n_rows``, ``n_cols``: the sizes it must have (``None``: any);
        ``square``: each matrix must be square (a transition table).
        """
        if storage not in STORAGES:
            raise InvalidProblem(f"storage must be one of {STORAGES}, got {storage!r}")
        want = f"({'A' if n_actions is None else n_actions}, {'S' if n_rows is None else n_rows}, " \
               f"{('S' if square else 'K') if n_cols is None else n_cols})"
        if _is_sparse_input(value):
            mats = list(value)
            if not mats:
                raise InvalidProblem(f"{name} must have shape {want}, got no matrices")
            shape0 = mats[0].shape
            if len(shape0) != 2:
                raise InvalidProblem(f"{name}[0] must be a matrix, got shape {shape0}")
            r, k = int(shape0[0]), int(shape0[1])
            shape = (len(mats), r, k)
            if (n_actions is not None and shape[0] != n_actions) or (n_rows is not None and r != n_rows) or (
                    n_cols is not None and k != n_cols):
                raise InvalidProblem(f"{name} must have shape {want}, got {shape}")
            try:
                csr = tuple(_canonical(m, (r, k)) for m in mats)
            except (ValueError, TypeError) as exc:
                raise InvalidProblem(f"{name} must be {len(mats)} matrices of shape ({r}, {k}): {exc}") \
                    from None
            _check_sparse(name, csr)
            table = cls(name, shape, None, csr)
            if square and r != k:
                raise InvalidProblem(f"{name} must have shape {want}, got {shape}")
        else:
            arr = np.array(value, dtype=float)  # a private copy
            wrong = arr.ndim != 3 or (square and arr.shape[1] != arr.shape[2]) or any(
                n is not None and arr.shape[i] != n for i, n in enumerate((n_actions, n_rows, n_cols)))
            if wrong:
                raise InvalidProblem(f"{name} must have shape {want}, got {arr.shape}")
            _check_dense(name, arr)
            arr.setflags(write=False)
            table = cls(name, (int(arr.shape[0]), int(arr.shape[1]), int(arr.shape[2])), arr, None)
        return table.held(storage)

    def held(self, storage: str) -> Table:
        """This table held the way ``storage`` asks (itself when it already is)."""
        a, r, k = self.shape
        if storage == "auto":
            nnz = self.nnz
            storage = "sparse" if csr_bytes(nnz, a * r) < 8 * a * r * k else "dense"
        if storage == "sparse" and self.sparse is None:
            assert self.dense is not None
            return Table(self.name, self.shape, None, tuple(_canonical(m, (r, k)) for m in self.dense))
        if storage == "dense" and self.dense is None:
            arr = self.to_dense()
            return Table(self.name, self.shape, arr, None)
        return self

    # ------------------------------------------------------------ facts
    @property
    def nnz(self) -> int:
        """Stored non-zeros (for a dense table: its non-zero entries)."""
        if self.sparse is not None:
            return int(sum(m.nnz for m in self.sparse))
        assert self.dense is not None
        return int(np.count_nonzero(self.dense))

    @property
    def nbytes(self) -> int:
        """Bytes held."""
        if self.sparse is not None:
            return int(sum(m.data.nbytes + m.indices.nbytes + m.indptr.nbytes for m in self.sparse))
        assert self.dense is not None
        return int(self.dense.nbytes)

    @property
    def dense_bytes(self) -> int:
        a, r, k = self.shape
        return 8 * a * r * k

    # ------------------------------------------------------------ views
    def to_dense(self, limit: int | None = DENSE_VIEW_LIMIT) -> np.ndarray:
        """The ``(A, R, K)`` array (read-only; built once and kept for a sparse table).

        Raises
        ------
        InvalidProblem
            If a sparse table's dense array would take more than ``limit`` bytes.
        """
        if self.dense is not None:
            return self.dense
        if self._view is not None:
            return self._view
        if limit is not None and self.dense_bytes > limit:
            raise InvalidProblem(
                f"{self.name} is held sparse and its dense {self.shape} array would need "
                f"{format_size(self.dense_bytes)}, more than {format_size(limit)}; use sparse_arrays()"
            )
        assert self.sparse is not None
        arr = np.stack([m.toarray() for m in self.sparse]) if self.sparse else np.zeros(self.shape)
        arr.setflags(write=False)
        self._view = arr
        return arr

    def col_counts(self, a: int) -> np.ndarray:
        """Non-zeros in each column of action ``a``'s matrix."""
        if self.dense is not None:
            return np.count_nonzero(self.dense[a], axis=0)
        assert self.sparse is not None
        return np.bincount(self.sparse[a].indices, minlength=self.shape[2])

    def row_counts(self, a: int) -> np.ndarray:
        """Non-zeros in each row of action ``a``'s matrix."""
        if self.dense is not None:
            return np.count_nonzero(self.dense[a], axis=1)
        assert self.sparse is not None
        return np.diff(self.sparse[a].indptr)

    def to_csr(self) -> tuple[sp.csr_matrix, ...]:
        """One CSR matrix per action (the held ones for a sparse table; new ones otherwise)."""
        if self.sparse is not None:
            return self.sparse
        assert self.dense is not None
        _, r, k = self.shape
        return tuple(_canonical(m, (r, k)) for m in self.dense)

    # ------------------------------------------------------------ operations
    def push(self, probs: np.ndarray, a: int) -> np.ndarray:
        """``probs @ table[a]``: a distribution over the rows pushed through action ``a``'s matrix."""
        if self.dense is not None:
            return probs @ self.dense[a]
        assert self.sparse is not None
        return np.asarray(self.sparse[a].T @ probs)

    def weighted(self, weights: np.ndarray, a: int) -> np.ndarray:
        """``weights[:, None] * table[a]``, dense ``(R, K)``."""
        if self.dense is not None:
            return weights[:, None] * self.dense[a]
        assert self.sparse is not None
        m = self.sparse[a]
        out = np.zeros(m.shape)
        rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
        out[rows, m.indices] = weights[rows] * m.data
        return out

    def row(self, a: int, r: int) -> tuple[np.ndarray | None, np.ndarray]:
        """``(columns, probabilities)`` of row ``r`` of action ``a``; ``columns`` is None for a dense row."""
        if self.dense is not None:
            return None, self.dense[a, r]
        assert self.sparse is not None
        m = self.sparse[a]
        lo, hi = m.indptr[r], m.indptr[r + 1]
        return m.indices[lo:hi], m.data[lo:hi]

    def sample(self, a: int, r: int, rng: np.random.Generator) -> int:
        """A column drawn from row ``r`` of action ``a``.

        For a sparse row the draw is over its stored entries only, with the
        same cumulative sums, so one seed gives the same column dense or sparse.
        """
        cols, p = self.row(a, r)
        if cols is None:
            return int(rng.choice(p.size, p=p))
        return int(cols[int(rng.choice(p.size, p=p))])
