"""A finite POMDP's arrays, with transitions and observations held sparse.

:class:`SparseArrays` is what the solvers of :mod:`beliefplan.pomdp` read: one
CSR matrix per action for the transitions :math:`T_a(s, s')` and for the
observations :math:`O_a(s', o)`, dense immediate costs :math:`C(a, s)`
(negated rewards) and the start belief.  The standard benchmarks are sparse:
RockSample(11,11) has 247,809 states but fewer than 2 non-zeros per row of
:math:`T_a`, so its dense ``(A, S, S)`` array would need 7 TB while its CSR
matrices need a few MB.

Models of *mixed observability* (Ong, Png, Hsu & Lee, "POMDPs for robotic
tasks with mixed observability", RSS 2009) split the state into a fully
observable part :math:`x` and a hidden part :math:`y`; a ``.pomdpx`` file marks
the variables of :math:`x` with ``fullyObs="true"``.  The flat model keeps
:math:`s = (x, y)` as one index, and :attr:`SparseArrays.observed` says which
:math:`x` each flat state has, so that a solver can exploit it (beliefs are
then distributions over :math:`y` for a known :math:`x`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

__all__ = ["SparseArrays"]


@dataclass(frozen=True, eq=False)
class SparseArrays:
    """The arrays of a finite POMDP with ``A`` actions, ``S`` states and ``Z`` observations.

    Attributes
    ----------
    T : tuple of scipy.sparse.csr_matrix
        ``T[a]`` has shape ``(S, S)``: ``T[a][s, s2]`` is :math:`P(s_2 \\mid s, a)`.
    O : tuple of scipy.sparse.csr_matrix
        ``O[a]`` has shape ``(S, Z)``: ``O[a][s2, o]`` is :math:`P(o \\mid s_2, a)`.
    C : ndarray, shape (A, S)
        Expected immediate cost of ``a`` in ``s`` (the negated reward).
    start : ndarray, shape (S,)
        The initial belief.
    discount : float
        :math:`\\gamma`.
    D : ndarray, shape (K, S), optional
        Costs of terminal decisions, where the problem has them.
    observed : ndarray of int, shape (S,), optional
        For a model of mixed observability, the index of the value of the
        fully observable state variables in each state (their joint value, in
        the mixed radix of the variables' declaration order); ``None`` for a
        flat model.  The model's observations then reveal it after every step
        (see :mod:`domains.pomdp_file.pomdpx` for when the reader adds it to
        the observation so that this holds).
    """

    T: tuple[sp.csr_matrix, ...]
    O: tuple[sp.csr_matrix, ...]  # noqa: E741 - the standard name
    C: np.ndarray
    start: np.ndarray
    discount: float
    D: np.ndarray | None = None
    observed: np.ndarray | None = None

    @property
    def n_actions(self) -> int:
        return len(self.T)

    @property
    def n_states(self) -> int:
        return int(self.C.shape[1])

    @property
    def n_observations(self) -> int:
        return int(self.O[0].shape[1])

    @property
    def n_observed(self) -> int:
        """How many values the fully observable variables take together (1 for a flat model)."""
        return 1 if self.observed is None or not self.observed.size else int(self.observed.max()) + 1

    @property
    def nnz(self) -> int:
        """Stored non-zeros of the transitions and observations together."""
        return int(sum(m.nnz for m in self.T) + sum(m.nnz for m in self.O))

    @classmethod
    def from_dense(cls, T: Any, O: Any, C: Any, start: Any, discount: float,  # noqa: E741
                   D: Any = None, observed: Any = None) -> SparseArrays:
        """From dense arrays ``T (A, S, S)``, ``O (A, S, Z)``, ``C (A, S)`` (no validation here)."""
        return cls(
            T=tuple(sp.csr_matrix(np.asarray(t, dtype=float)) for t in T),
            O=tuple(sp.csr_matrix(np.asarray(o, dtype=float)) for o in O),
            C=np.asarray(C, dtype=float),
            start=np.asarray(start, dtype=float),
            discount=float(discount),
            D=None if D is None else np.asarray(D, dtype=float),
            observed=None if observed is None else np.asarray(observed, dtype=np.int64),
        )

    def dense(self) -> tuple[np.ndarray, np.ndarray]:
        """``(T, O)`` as dense ``(A, S, S)`` and ``(A, S, Z)`` arrays (for small models only)."""
        return (np.stack([t.toarray() for t in self.T]), np.stack([o.toarray() for o in self.O]))

