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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beliefplan.pomdp import DiscretePOMDP

__all__ = ["PomdpSpec"]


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
    T : ndarray, shape (A, S, S)
        ``T[a, s, s']``.
    O : ndarray, shape (A, S, Z)
        ``O[a, s', o]``.
    R : ndarray, shape (A, S, S, Z)
        ``R[a, s, s', o]`` as written in the file (a reward or a cost).
    """

    name: str
    states: tuple[str, ...]
    actions: tuple[str, ...]
    observations: tuple[str, ...]
    discount: float
    values: str
    start: np.ndarray
    T: np.ndarray
    O: np.ndarray  # noqa: E741 - the standard name
    R: np.ndarray

    @property
    def rewards(self) -> bool:
        """True when the file states rewards (``values: reward``)."""
        return self.values == "reward"

    @property
    def immediate(self) -> np.ndarray:
        """:math:`r(a, s) = \\sum_{s'} T(s,a,s') \\sum_o O(s',a,o) R(s,a,s',o)`, shape (A, S)."""
        return np.einsum("ast,ato,asto->as", self.T, self.O, self.R)

    @property
    def cost(self) -> np.ndarray:
        """Expected immediate cost ``C[a, s]``: ``-immediate`` for rewards, else ``immediate``."""
        r = self.immediate
        return -r if self.rewards else r

    def to_pomdp(self, *, name: str | None = None) -> DiscretePOMDP:
        """The :class:`~beliefplan.DiscretePOMDP` of this file (no terminal decisions)."""
        return DiscretePOMDP(
            T=self.T,
            O=self.O,
            C=self.cost,
            start=self.start,
            discount=self.discount,
            state_names=self.states,
            action_names=self.actions,
            observation_names=self.observations,
            rewards=self.rewards,
            name=self.name if name is None else name,
        )
