"""The ``T:`` and ``O:`` entries of a ``.pomdp`` file, kept as written, and the sparse rows they make.

A ``.pomdp`` table is given by entries that cover rows ``(a, r)`` (``r`` a
start state for ``T``, an end state for ``O``) and columns ``c``, each entry
overriding what earlier ones said about the cells it covers.  Holding the
table dense while reading (``A R K`` numbers) is what made the reader refuse
TagAvoid; :class:`RowStore` instead keeps

* for every row, the last *row-level* entry that covered it (a whole row, a
  matrix, ``identity``, ``uniform`` or ``T: a : s : * p``): two ``(A, R)``
  integer arrays, whatever the entries' sizes;
* the *cell* entries (``T: a : s : s' p``), expanded over their wildcards
  into flat arrays, with their order;

and :meth:`RowStore.resolve` turns them into one CSR matrix per action, a cell
counting where it came after its row's last row-level entry, the later of two
cells counting where both name the same cell.  The result is the dense
reader's, number for number.

How many numbers the entries may make is checked as they come, against a
:class:`Budget` that the ``T:`` and ``O:`` stores share
(:func:`~.limits.nonzero_budget`), so a file that asks for too much fails at
the entry that crosses the limit, before anything of that size is allocated.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["RowStore", "RowEntry", "TooMany", "Budget"]


class Budget:
    """How many non-zeros the tables of one file may still make, shared by its stores."""

    def __init__(self, limit: int) -> None:
        self.limit = int(limit)
        self.held: dict[int, int] = {}  # per store: what it may make now

    def total(self) -> int:
        return sum(self.held.values())


class TooMany(Exception):
    """The entries of a table would make more non-zeros than the limit (raised with the count)."""

    def __init__(self, count: int) -> None:
        super().__init__(count)
        self.count = count


@dataclass(frozen=True)
class RowEntry:
    """One row-level entry: what every row it covers holds from then on.

    ``kind`` is ``"const"`` (every column ``value``), ``"vec"`` (the row
    ``values``), ``"mat"`` (row ``r`` is ``values[r]``) or ``"eye"`` (row ``r`` is
    the unit row ``r``); ``lines`` is the line to report for each row (one int,
    or one per row for a matrix).
    """

    seq: int
    kind: str
    value: float
    values: np.ndarray | None
    lines: int | np.ndarray

    def line(self, r: int) -> int:
        return int(self.lines if isinstance(self.lines, int) else self.lines[r])

    def row_nnz(self, rows: np.ndarray, n_cols: int) -> np.ndarray:
        """Non-zeros of each of ``rows`` under this entry."""
        if self.kind == "const":
            return np.full(rows.size, n_cols if self.value != 0.0 else 0, dtype=np.int64)
        if self.kind == "eye":
            return np.ones(rows.size, dtype=np.int64)
        assert self.values is not None
        if self.kind == "vec":
            return np.full(rows.size, int(np.count_nonzero(self.values)), dtype=np.int64)
        return np.count_nonzero(self.values[rows], axis=1).astype(np.int64)


class RowStore:
    """The entries of one table (``A`` actions, ``R`` rows, ``K`` columns) in the order given.

    Parameters
    ----------
    n_actions, n_rows, n_cols : int
    budget : Budget
        The non-zeros the entries may make, with the file's other store
        (:class:`TooMany` beyond).
    """

    def __init__(self, n_actions: int, n_rows: int, n_cols: int, budget: Budget) -> None:
        self.shape = (n_actions, n_rows, n_cols)
        self.budget = budget
        self.seq = 0
        self.entries: list[RowEntry] = []
        self.last = np.full((n_actions, n_rows), -1, dtype=np.int32)  # index into entries
        self.live = 0  # an upper bound on the non-zeros the row-level entries make
        self.cells: list[tuple[np.ndarray, np.ndarray, int, int, float, int]] = []  # (a, r, c, seq, p, line)
        self.n_cells = 0
        # _flat[k]: non-zeros of a row under entry k (-1: a matrix, row by row); _flat[-1] = 0
        # stands for "no entry" (index -1) as long as the array has a spare slot at its end
        self._flat = np.zeros(64, dtype=np.int64)

    def _next(self) -> int:
        self.seq += 1
        return self.seq

    # ------------------------------------------------------------ entries
    def set_rows(self, actions: np.ndarray, rows: np.ndarray | None, kind: str, *, value: float = 0.0,
                 values: np.ndarray | None = None, lines: int | np.ndarray = 0) -> None:
        """A row-level entry over ``actions`` x ``rows`` (``None``: every row)."""
        entry = RowEntry(self._next(), kind, float(value), values, lines)
        n_r, n_c = self.shape[1], self.shape[2]
        r_idx = np.arange(n_r) if rows is None else np.asarray(rows, dtype=np.int64)
        added = int(entry.row_nnz(r_idx, n_c).sum()) * len(actions)
        before = self.last[np.ix_(actions, r_idx)]
        removed = self._nnz_under(before, r_idx)  # what the covered rows held until now
        self._spend(self.live - removed + added + self.n_cells)
        self.entries.append(entry)
        self._note(entry)
        self.last[np.ix_(actions, r_idx)] = len(self.entries) - 1
        self.live += added - removed

    def _spend(self, mine: int) -> None:
        """Hold ``mine`` non-zeros from now on, or raise :class:`TooMany` (with the file's total)."""
        others = self.budget.total() - self.budget.held.get(id(self), 0)
        if others + mine > self.budget.limit:
            raise TooMany(others + mine)
        self.budget.held[id(self)] = mine

    def _nnz_under(self, ks: np.ndarray, rows: np.ndarray) -> int:
        """Non-zeros of the rows ``rows`` (columns of ``ks``) under the entries ``ks`` (-1: none)."""
        flat = self._flat[: len(self.entries) + 1]
        per = flat[ks]  # the same for every row of an entry, -1 for a matrix (and 0 for no entry)
        total = int(per[per > 0].sum())
        n_c = self.shape[2]
        for k in np.unique(ks[per < 0]):
            hit = ks == k
            total += int((hit * self.entries[int(k)].row_nnz(rows, n_c)[None, :]).sum())
        return total

    def _note(self, entry: RowEntry) -> None:
        """Keep what a row under ``entry`` holds, where that is the same for all its rows."""
        k = len(self.entries) - 1
        if k + 1 >= self._flat.size:
            self._flat = np.concatenate([self._flat, np.zeros(self._flat.size, dtype=np.int64)])
        self._flat[k] = -1 if entry.kind == "mat" else int(entry.row_nnz(np.zeros(1, dtype=np.int64),
                                                                          self.shape[2])[0])

    def set_cells(self, actions: np.ndarray, rows: np.ndarray, col: int, p: float, line: int) -> None:
        """A cell entry: column ``col`` of every row ``actions`` x ``rows`` is ``p``."""
        n = len(actions) * len(rows)
        self._spend(self.live + self.n_cells + n)
        a = np.repeat(np.asarray(actions, dtype=np.int64), len(rows))
        r = np.tile(np.asarray(rows, dtype=np.int64), len(actions))
        self.cells.append((a, r, col, self._next(), float(p), line))
        self.n_cells += n

    # ------------------------------------------------------------ resolving
    def _cells_of(self) -> tuple[np.ndarray, ...]:
        if not self.cells:
            z = np.zeros(0, dtype=np.int64)
            return z, z, z, z, np.zeros(0)
        a = np.concatenate([c[0] for c in self.cells])
        r = np.concatenate([c[1] for c in self.cells])
        col = np.concatenate([np.full(c[0].size, c[2], dtype=np.int64) for c in self.cells])
        seq = np.concatenate([np.full(c[0].size, c[3], dtype=np.int64) for c in self.cells])
        p = np.concatenate([np.full(c[0].size, c[4]) for c in self.cells])
        return a, r, col, seq, p

    def _base(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, values, row seq)`` the row-level entries make (rows ``a R + r``, all actions)."""
        n_r, n_c = self.shape[1], self.shape[2]
        last = self.last.ravel()
        given = np.flatnonzero(last >= 0)
        order = given[np.argsort(last[given], kind="stable")]  # the rows of each entry, together
        ks, starts = np.unique(last[order], return_index=True)
        ends = np.append(starts[1:], order.size)
        out_r, out_c, out_v = [], [], []
        for k, lo, hi in zip(ks.tolist(), starts.tolist(), ends.tolist()):
            e = self.entries[k]
            rows = order[lo:hi]
            if e.kind == "const":
                if e.value == 0.0:
                    continue
                out_r.append(np.repeat(rows, n_c))
                out_c.append(np.tile(np.arange(n_c), rows.size))
                out_v.append(np.full(rows.size * n_c, e.value))
            elif e.kind == "eye":
                out_r.append(rows)
                out_c.append(rows % n_r)
                out_v.append(np.ones(rows.size))
            else:
                assert e.values is not None
                if e.kind == "vec":
                    block = np.broadcast_to(e.values, (rows.size, n_c))
                else:
                    block = e.values[rows % n_r]
                rr, cc = np.nonzero(block)
                out_r.append(rows[rr])
                out_c.append(cc)
                out_v.append(block[rr, cc])
        if not out_r:
            z = np.zeros(0, dtype=np.int64)
            return z, z, np.zeros(0), z
        rows = np.concatenate(out_r).astype(np.int64)
        seqs = np.array([e.seq for e in self.entries], dtype=np.int64)
        return rows, np.concatenate(out_c).astype(np.int64), np.concatenate(out_v), seqs[last[rows]]

    def resolve(self, check: Callable[[int, np.ndarray], None], tol: float) -> tuple[sp.csr_matrix, ...]:
        """One CSR matrix per action, entries below zero clipped to 0 and rows renormalized to sum to 1.

        ``check(a, sums)`` is called with the row sums (before renormalizing)
        of each action that has a row more than ``tol`` from 1, in order, and
        raises for the first row that is not a distribution.  All actions are
        resolved at once (rows ``a R + r``), then handed out one matrix each.
        """
        n_a, n_r, n_c = self.shape
        br, bc, bv, bs = self._base()
        ca, cr, cc, cs, cp = self._cells_of()
        g = ca * n_r + cr
        seqs = np.array([e.seq for e in self.entries] + [0], dtype=np.int64)  # [-1] -> 0: no entry
        keep = cs > seqs[self.last.ravel()[g]]  # a cell given after its row's last row-level entry
        rows = np.concatenate([br, g[keep]])
        cols = np.concatenate([bc, cc[keep]])
        vals = np.concatenate([bv, cp[keep]])
        seq = np.concatenate([bs, cs[keep]])
        key = rows * n_c + cols
        o = np.lexsort((seq, key))  # by cell, then by order given: the last of each cell counts
        key, rows, cols, vals = key[o], rows[o], cols[o], vals[o]
        last_of = np.ones(key.size, dtype=bool)
        last_of[:-1] = key[1:] != key[:-1]
        rows, cols, vals = rows[last_of], cols[last_of], np.clip(vals[last_of], 0.0, None)
        nz = vals != 0.0
        rows, cols, vals = rows[nz], cols[nz], vals[nz]
        sums = np.bincount(rows, weights=vals, minlength=n_a * n_r).reshape(n_a, n_r)
        for a in np.flatnonzero((np.abs(sums - 1.0) > tol).any(axis=1)).tolist():
            check(a, sums[a])
        vals = vals / sums.ravel()[rows]
        # sorted by (row, column) already: the CSR arrays directly, one action's rows at a time
        indptr = np.zeros(n_a * n_r + 1, dtype=np.int64)
        np.cumsum(np.bincount(rows, minlength=n_a * n_r), out=indptr[1:])
        out = []
        for a in range(n_a):
            lo, hi = indptr[a * n_r], indptr[(a + 1) * n_r]
            m = sp.csr_matrix((vals[lo:hi], cols[lo:hi], indptr[a * n_r:(a + 1) * n_r + 1] - lo),
                              shape=(n_r, n_c))
            m.has_canonical_format = True
            out.append(m)
        return tuple(out)

    def line_of(self, a: int, r: int) -> int:
        """The line of the last entry that gave row ``(a, r)`` anything (0: none did)."""
        k = int(self.last[a, r])
        best_seq, line = (self.entries[k].seq, self.entries[k].line(r)) if k >= 0 else (0, 0)
        for ca, cr, _, seq, _, ln in self.cells:
            if seq > best_seq and np.any((ca == a) & (cr == r)):
                best_seq, line = seq, ln
        return line
