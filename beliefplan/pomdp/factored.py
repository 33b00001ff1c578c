"""A finite POMDP split by its observed part, as the point-based solver reads it.

Many standard POMDPs have a state part that the agent always knows: the
robot's cell in RockSample and Tag.  Ong, Png, Hsu and Lee (RSS 2009) call
these *mixed observability* MDPs (MOMDPs): with the observed part :math:`x`
and the hidden part :math:`y`, a belief is a pair :math:`(x, b_Y)`, and an
alpha vector belongs to one value of :math:`x` and is indexed by :math:`y`
alone.  RockSample(7,8) has 12,545 states, but a belief has at most 256
non-zeros, all in the group of states sharing the robot's cell.

:class:`Factored` groups the states by their observed value (one group holding
every state when the model has no observed part) and gives, for every group
``x`` and action ``a``, the successor blocks: the transition rows of the
group's states restricted to the states of each group ``x2`` they can reach,
with the observation probabilities of those states (:class:`Block`).  Every
solver step then works on dense vectors of one group's size.  Blocks are
built on first use and kept.

The arrays are read from :class:`~beliefplan.pomdp.arrays.SparseArrays`;
its optional ``observed`` array (one integer per state, the value of the
state's observed part) defines the groups.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import InvalidProblem
from .arrays import SparseArrays

__all__ = ["Batch", "Block", "Factored", "observed_of"]

#: Probabilities below this are treated as zero when blocks are built.
ZERO = 1e-15


@dataclass(frozen=True, eq=False)
class Block:
    """The successors of group ``x`` under one action that lie in group ``x2``.

    Attributes
    ----------
    x2 : int
        The successor group.
    T : scipy.sparse.csr_matrix, shape (n_x, n_x2)
        :math:`T_a(s, s')` for ``s`` in group ``x`` and ``s'`` in group ``x2``.
    Tt : scipy.sparse.csr_matrix, shape (n_x2, n_x)
        Its transpose (the predicted belief is ``Tt @ b``).
    O : ndarray, shape (n_x2, k)
        :math:`O_a(s', o)` for the ``k`` observations that can follow.
    obs : ndarray of int, shape (k,)
        Those observations' indices.
    """

    x2: int
    T: sp.csr_matrix
    Tt: sp.csr_matrix
    O: np.ndarray  # noqa: E741 - the standard name
    obs: np.ndarray


@dataclass(frozen=True, eq=False)
class Batch:
    """Every action's successor block into one group ``x2``, stacked so that one product serves them all.

    Column ``c`` of the batch is the observation ``obs[c]`` after action
    ``action[c]`` through block ``block[c]`` (an index into ``blocks``).

    Attributes
    ----------
    x2 : int
    blocks : tuple of Block
    block_action : ndarray of int
        The action of each block.
    Tt : scipy.sparse.csr_matrix, shape (len(blocks) * n_x2, n_x)
        The blocks' ``Tt`` stacked: ``(Tt @ b).reshape(len(blocks), n_x2)`` are their predicted beliefs.
    O : ndarray, shape (n_x2, columns)
        The blocks' observation columns side by side.
    block, action, obs : ndarray of int, shape (columns,)
    """

    x2: int
    blocks: tuple[Block, ...]
    block_action: np.ndarray
    Tt: sp.csr_matrix
    O: np.ndarray  # noqa: E741
    block: np.ndarray
    action: np.ndarray
    obs: np.ndarray


def observed_of(arrays: SparseArrays) -> np.ndarray | None:
    """The model's ``observed`` array (one group label per state), or ``None`` if it has none."""
    obs = getattr(arrays, "observed", None)
    if obs is None:
        return None
    obs = np.asarray(obs)
    if obs.ndim != 1 or obs.shape[0] != arrays.n_states or not np.issubdtype(obs.dtype, np.integer):
        raise InvalidProblem(
            f"observed must be one integer per state, shape ({arrays.n_states},), got {obs.dtype} {obs.shape}"
        )
    return obs


class Factored:
    """The states of a finite POMDP grouped by their observed part (see the module docstring).

    Parameters
    ----------
    arrays : SparseArrays
    observed : array_like of int, shape (S,), optional
        Group label of each state; default: the arrays' own ``observed``, else one group.

    Attributes
    ----------
    groups : list of ndarray
        ``groups[x]`` holds the (sorted) states of group ``x``.
    group_of, local : ndarray of int, shape (S,)
        The group of each state and its position within the group.
    R : list of ndarray
        ``R[x]`` has shape ``(A, n_x)``: the rewards (negated costs) in group ``x``.
    decisions : list of ndarray
        ``decisions[x]`` has shape ``(K, n_x)``: the rewards of the terminal decisions.
    """

    def __init__(self, arrays: SparseArrays, observed: Any = None) -> None:
        self.arrays = arrays
        n_s = arrays.n_states
        labels = observed_of(arrays) if observed is None else np.asarray(observed)
        if labels is None:
            labels = np.zeros(n_s, dtype=np.int64)
        if labels.shape != (n_s,):
            raise InvalidProblem(f"observed must have shape ({n_s},), got {labels.shape}")
        values, group_of = np.unique(labels, return_inverse=True)
        self.observed_values = values
        self.group_of = group_of.astype(np.int64)
        order = np.argsort(self.group_of, kind="stable")
        counts = np.bincount(self.group_of, minlength=len(values))
        bounds = np.concatenate([[0], np.cumsum(counts)])
        self.groups = [order[bounds[x] : bounds[x + 1]] for x in range(len(values))]
        self.local = np.empty(n_s, dtype=np.int64)
        for g in self.groups:
            self.local[g] = np.arange(len(g))
        self.n_actions = arrays.n_actions
        self.n_observations = arrays.n_observations
        self.discount = float(arrays.discount)
        rewards = -np.asarray(arrays.C, dtype=float)
        self.R = [rewards[:, g] for g in self.groups]
        D = arrays.D
        dec = np.zeros((0, n_s)) if D is None or not np.size(D) else -np.asarray(D, dtype=float)
        self.n_decisions = dec.shape[0]
        self.decisions = [dec[:, g] for g in self.groups]
        self._blocks: dict[tuple[int, int], tuple[Block, ...]] = {}
        self._batches: dict[int, tuple[Batch, ...]] = {}

    @property
    def n_groups(self) -> int:
        return len(self.groups)

    def size(self, x: int) -> int:
        return len(self.groups[x])

    def split(self, probs: Any) -> list[tuple[int, float, np.ndarray]]:
        """A flat belief as ``(group, probability, belief within the group)`` for its groups."""
        b = np.asarray(probs, dtype=float)
        out = []
        for x, g in enumerate(self.groups):
            part = b[g]
            p = float(part.sum())
            if p > ZERO:
                out.append((x, p, part / p))
        return out

    def blocks(self, x: int, a: int) -> tuple[Block, ...]:
        """The successor blocks of group ``x`` under action ``a`` (built once)."""
        key = (x, a)
        hit = self._blocks.get(key)
        if hit is None:
            hit = self._blocks[key] = self._build(x, a)
        return hit

    def batches(self, x: int) -> tuple[Batch, ...]:
        """Every action's blocks from group ``x``, one :class:`Batch` per successor group (built once)."""
        hit = self._batches.get(x)
        if hit is None:
            by: dict[int, list[tuple[int, Block]]] = {}
            for a in range(self.n_actions):
                for blk in self.blocks(x, a):
                    by.setdefault(blk.x2, []).append((a, blk))
            out = []
            for x2, items in sorted(by.items()):
                blocks = tuple(blk for _, blk in items)
                widths = [blk.O.shape[1] for blk in blocks]
                out.append(
                    Batch(
                        x2=x2,
                        blocks=blocks,
                        block_action=np.array([a for a, _ in items], dtype=np.int64),
                        Tt=sp.vstack([blk.Tt for blk in blocks]).tocsr(),
                        O=np.ascontiguousarray(np.hstack([blk.O for blk in blocks])),
                        block=np.repeat(np.arange(len(blocks)), widths),
                        action=np.repeat([a for a, _ in items], widths).astype(np.int64),
                        obs=np.concatenate([blk.obs for blk in blocks]).astype(np.int64),
                    )
                )
            hit = self._batches[x] = tuple(out)
        return hit

    def _build(self, x: int, a: int) -> tuple[Block, ...]:
        arr = self.arrays
        rows = arr.T[a][self.groups[x]].tocoo()
        keep = rows.data > ZERO
        r, c, v = rows.row[keep], rows.col[keep], rows.data[keep]
        g2 = self.group_of[c]
        out = []
        O_a = arr.O[a]
        for x2 in np.unique(g2):
            sel = g2 == x2
            n2 = self.size(int(x2))
            T = sp.csr_matrix((v[sel], (r[sel], self.local[c[sel]])), shape=(self.size(x), n2))
            T.sum_duplicates()
            Od = O_a[self.groups[int(x2)]].toarray()
            # only the observations that can follow some reachable successor
            reach = np.asarray(T.sum(axis=0)).ravel() > ZERO
            cols = np.flatnonzero(Od[reach].sum(axis=0) > ZERO)
            out.append(Block(int(x2), T, T.T.tocsr(), np.ascontiguousarray(Od[:, cols]), cols))
        return tuple(out)

    def flat(self, x: int, b: np.ndarray) -> np.ndarray:
        """The within-group belief ``b`` of group ``x`` as a flat vector over all states."""
        out = np.zeros(self.arrays.n_states)
        out[self.groups[x]] = b
        return out
