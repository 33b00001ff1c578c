"""The contents of a ``.pomdp`` file as arrays, and the :class:`~beliefplan.DiscretePOMDP` they make.

A ``.pomdp`` file gives the transition ``T[a, s, s']``, the observation
``O[a, s', o]`` and a reward (or cost) ``R[a, s, s', o]`` that may depend on
the end state and the observation.  The reward is reduced to the expected
immediate reward of the belief MDP,

.. math::

    r(a, s) = \\sum_{s'} T(s, a, s') \\sum_o O(s', a, o) R(s, a, s', o),

and the cost handed to :class:`~beliefplan.DiscretePOMDP` is :math:`C = -r`
for ``values: reward`` and :math:`C = r` for ``values: cost``.  The planner
then evaluates :math:`V_h(b) = \\mathrm{opt}_a [r(b,a) + \\gamma \\sum_o
P(o|b,a) V_{h-1}(b_{ao})]` with :math:`V_0 = 0` -- the finite-horizon form of
Miura & Shirai's eq. 3 with a transition in front; ``.pomdp`` files have no
terminal decisions.

``T`` and ``O`` are held as one CSR matrix per action (``T_sparse``,
``O_sparse``), and ``R`` as the file's entries: the dense arrays ``T``, ``O``
and ``R`` are views built on request, for files small enough.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from beliefplan.errors import InvalidProblem
from beliefplan.pomdp import DiscretePOMDP

from .limits import format_bytes
from .rewards import RewardEntry, dense_rewards

__all__ = ["PomdpSpec", "MAX_DENSE_VIEW"]

#: The most bytes a dense view (``spec.T``, ``spec.O``, ``spec.R``) may take.
MAX_DENSE_VIEW = 2**28


@dataclass(frozen=True, eq=False)
class PomdpSpec:
    """The contents of a ``.pomdp`` file as arrays (read-only).

    Attributes
    ----------
    name : str
        The file stem (``"pomdp"`` for text without a path).
    states, actions, observations : tuple of str
        Names as declared; ``"0"``, ``"1"``, ... where the file gives a count.
    discount : float
        :math:`\\gamma`.
    values : str
        ``"reward"`` or ``"cost"``.
    start : ndarray, shape (S,)
    T_sparse : tuple of scipy.sparse.csr_matrix
        ``T_sparse[a]``, shape (S, S): ``T[a, s, s']``, each row summing to 1.
    O_sparse : tuple of scipy.sparse.csr_matrix
        ``O_sparse[a]``, shape (S, Z): ``O[a, s', o]``.
    immediate : ndarray, shape (A, S)
        :math:`r(a, s) = \\sum_{s'} T(s,a,s') \\sum_o O(s',a,o) R(s,a,s',o)`, as
        written in the file (a reward or a cost).
    reward_entries : tuple of RewardEntry
        The file's ``R:`` entries in order (for :attr:`R`).
    """

    name: str
    states: tuple[str, ...]
    actions: tuple[str, ...]
    observations: tuple[str, ...]
    discount: float
    values: str
    start: np.ndarray
    T_sparse: tuple[sp.csr_matrix, ...]
    O_sparse: tuple[sp.csr_matrix, ...]
    immediate: np.ndarray
    reward_entries: tuple[RewardEntry, ...] = field(default=(), repr=False)

    @property
    def rewards(self) -> bool:
        """True when the file states rewards (``values: reward``)."""
        return self.values == "reward"

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(S, A, Z)``."""
        return len(self.states), len(self.actions), len(self.observations)

    @property
    def nnz(self) -> int:
        """Stored non-zeros of ``T`` and ``O``."""
        return int(sum(m.nnz for m in self.T_sparse) + sum(m.nnz for m in self.O_sparse))

    def _dense(self, what: str, shape: tuple[int, ...]) -> None:
        need = 8 * int(np.prod(shape))
        if need > MAX_DENSE_VIEW:
            raise InvalidProblem(
                f"{self.name}: the dense {what} {shape} would need {format_bytes(need)}, more than "
                f"{format_bytes(MAX_DENSE_VIEW)}; use T_sparse, O_sparse and immediate"
            )

    @property
    def T(self) -> np.ndarray:
        """``T[a, s, s']``, dense (read-only; for files whose array takes at most 256 MiB)."""
        S, A, _ = self.shape
        self._dense("T", (A, S, S))
        return _stack(self.T_sparse)

    @property
    def O(self) -> np.ndarray:  # noqa: E743 - the standard name
        """``O[a, s', o]``, dense (as :attr:`T`)."""
        S, A, Z = self.shape
        self._dense("O", (A, S, Z))
        return _stack(self.O_sparse)

    @property
    def R(self) -> np.ndarray:
        """``R[a, s, s', o]`` as written in the file, dense (as :attr:`T`; zeros where no entry is)."""
        S, A, Z = self.shape
        self._dense("R", (A, S, S, Z))
        return dense_rewards((A, S, S, Z), self.reward_entries)

    @property
    def cost(self) -> np.ndarray:
        """Expected immediate cost ``C[a, s]``: ``-immediate`` for rewards, else ``immediate``."""
        r = self.immediate
        return -r if self.rewards else r

    def to_pomdp(self, *, name: str | None = None) -> DiscretePOMDP:
        """The :class:`~beliefplan.DiscretePOMDP` of this file (no terminal decisions).

        Each table is held sparse or dense, whichever is smaller
        (:class:`~beliefplan.DiscretePOMDP`'s ``storage="auto"``).
        """
        return DiscretePOMDP(
            T=list(self.T_sparse),
            O=list(self.O_sparse),
            C=self.cost,
            start=self.start,
            discount=self.discount,
            state_names=self.states,
            action_names=self.actions,
            observation_names=self.observations,
            rewards=self.rewards,
            name=self.name if name is None else name,
        )


def _stack(mats: tuple[sp.csr_matrix, ...]) -> np.ndarray:
    out = np.stack([m.toarray() for m in mats])
    out.setflags(write=False)
    return out
