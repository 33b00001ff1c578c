"""Finite POMDPs as beliefplan problems.

:class:`DiscretePOMDP` turns the arrays of a finite POMDP into a
:class:`~beliefplan.Problem`, so that Tiger, Cassandra ``.pomdp`` files and the
random toy domains of the property tests all run through the same planner.

With belief :math:`b`, action :math:`a` and observation :math:`o`, the outcome
enumeration is the belief-MDP of Kaelbling, Littman & Cassandra (1998):

.. math::

    b'(s') = \\sum_s b(s) T(s, a, s'), \\quad
    P(o \\mid b, a) = \\sum_{s'} b'(s') O(s', a, o), \\quad
    b_{ao}(s') \\propto b'(s') O(s', a, o),

which is eq. 1 of Miura & Shirai with a transition in front.  The planner then
computes :math:`V_h(b) = \\min_a [c(b, a) + \\gamma \\sum_o P(o|b,a) V_{h-1}(b_{ao})]`
with :math:`V_0 = 0` (or the best terminal decision, where the problem has
terminal decisions).  Rewards are negative costs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..beliefs import DiscreteBelief
from ..conditions import Condition, Reading
from ..errors import InvalidProblem
from ..interfaces import Action, Belief, CostModel, Decision, Outcome, Pose, Problem, SensorModel, Step
from .arrays import SparseArrays

if TYPE_CHECKING:  # pragma: no cover
    from .bounds import AlphaBounds

__all__ = ["DiscretePOMDP"]


def _stochastic(name: str, arr: np.ndarray, axis: int, tol: float = 1e-6) -> None:
    if not np.all(np.isfinite(arr)):
        raise InvalidProblem(f"{name} must be finite")
    if np.any(arr < -tol):
        raise InvalidProblem(f"{name} must be >= 0, found {arr.min()!r}")
    sums = arr.sum(axis=axis)
    bad = np.argwhere(np.abs(sums - 1.0) > tol)
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise InvalidProblem(f"{name} rows must sum to 1; row {idx} sums to {sums[idx]!r}")


class _Sensor(SensorModel):
    def __init__(self, model: DiscretePOMDP) -> None:
        self.m = model

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        m = self.m
        assert isinstance(belief, DiscreteBelief)
        a = m.action_index[action]
        pred = belief.probs @ m.T[a]  # b'(s')
        joint = pred[:, None] * m.O[a]  # (s', o)
        p_obs = joint.sum(axis=0)
        merged: dict[Belief, list[Any]] = {}
        for o in np.flatnonzero(p_obs > 1e-15):
            post = DiscreteBelief(joint[:, o] / p_obs[o], m.state_names, key_decimals=m.key_decimals)
            if post in merged:
                merged[post][0] += float(p_obs[o])
                merged[post][1].append(m.observation_names[o])
            else:
                merged[post] = [float(p_obs[o]), [m.observation_names[o]]]
        total = sum(v[0] for v in merged.values())
        return [Outcome(v[0] / total, b, pose, "|".join(v[1]), Condition(observation=tuple(v[1])))
                for b, v in merged.items()]


class _Costs(CostModel):
    def __init__(self, model: DiscretePOMDP) -> None:
        self.m = model
        self.action_cost_range = (float(model.C.min()), float(model.C.max()))
        if model.D is not None and model.D.size:
            self.decision_cost_range = (float(model.D.min()), float(model.D.max()))

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        assert isinstance(belief, DiscreteBelief)
        return float(belief.probs @ self.m.C[self.m.action_index[action]])

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        assert isinstance(belief, DiscreteBelief)
        m = self.m
        k = m.decision_index.get(decision) if m.D is not None else None
        if k is None:
            known = ", ".join(d.name for d in m.decision_index) or "none: it has no terminal decisions"
            raise InvalidProblem(f"{m.name!r} has no decision {decision.name!r} (its decisions: {known})")
        return float(belief.probs @ m.D[k])


class DiscretePOMDP(Problem):
    """A finite POMDP, optionally with terminal decisions.

    Parameters
    ----------
    T : array_like, shape (A, S, S)
        ``T[a, s, s']`` transition probabilities.
    O : array_like, shape (A, S, Z)
        ``O[a, s', o]`` observation probabilities after arriving in ``s'``.
    C : array_like, shape (A, S)
        Expected immediate cost of action ``a`` in state ``s`` (negated reward).
    start : array_like, shape (S,)
        Initial belief.
    D : array_like, shape (K, S), optional
        Cost of terminal decision ``k`` in state ``s``; taking one ends the branch.
    discount : float, optional
    state_names, action_names, observation_names, decision_names : sequences of str, optional
    rewards : bool, optional
        The problem was stated in rewards (plans then report ``expected_reward``).
    name : str, optional

    Examples
    --------
    >>> import numpy as np
    >>> m = DiscretePOMDP(T=[np.eye(2)], O=[[[0.85, 0.15], [0.15, 0.85]]], C=[[1.0, 1.0]],
    ...                   start=[0.5, 0.5], D=[[100.0, -10.0], [-10.0, 100.0]])
    >>> [a.name for a in m.actions(m.initial_belief, None)], len(m.decisions(m.initial_belief, None))
    (['a0'], 2)
    """

    def __init__(
        self,
        *,
        T: Any,
        O: Any,  # noqa: E741 - the standard name
        C: Any,
        start: Any,
        D: Any = None,
        discount: float = 1.0,
        state_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
        observation_names: Sequence[str] | None = None,
        decision_names: Sequence[str] | None = None,
        rewards: bool = False,
        name: str = "pomdp",
        key_decimals: int = 10,
    ) -> None:
        # private read-only copies: the search caches what it derives from them on the problem
        T = np.array(T, dtype=float)
        O = np.array(O, dtype=float)  # noqa: E741
        C = np.array(C, dtype=float)
        if T.ndim != 3 or T.shape[1] != T.shape[2]:
            raise InvalidProblem(f"T must have shape (A, S, S), got {T.shape}")
        n_a, n_s = T.shape[0], T.shape[1]
        if O.ndim != 3 or O.shape[:2] != (n_a, n_s):
            raise InvalidProblem(f"O must have shape ({n_a}, {n_s}, Z), got {O.shape}")
        if C.shape != (n_a, n_s):
            raise InvalidProblem(f"C must have shape ({n_a}, {n_s}), got {C.shape}")
        if not np.all(np.isfinite(C)):
            raise InvalidProblem("C must be finite")
        _stochastic("T", T, 2)
        _stochastic("O", O, 2)
        if D is not None:
            D = np.array(D, dtype=float)
            if D.ndim != 2 or D.shape[1] != n_s:
                raise InvalidProblem(f"D must have shape (K, {n_s}), got {D.shape}")
            if not np.all(np.isfinite(D)):
                raise InvalidProblem("D must be finite")
        for arr in (T, O, C) if D is None else (T, O, C, D):
            arr.setflags(write=False)
        self.T, self.O, self.C, self.D = T, O, C, D
        self.key_decimals = key_decimals
        self.state_names = tuple(state_names or (f"s{i}" for i in range(n_s)))
        self.observation_names = tuple(observation_names or (f"o{i}" for i in range(O.shape[2])))
        names = tuple(action_names or (f"a{i}" for i in range(n_a)))
        if len(self.state_names) != n_s or len(names) != n_a or len(self.observation_names) != O.shape[2]:
            raise InvalidProblem("the numbers of names do not match the array shapes")
        self._actions = tuple(Action(n) for n in names)
        self.action_index = {a: i for i, a in enumerate(self._actions)}
        k = 0 if D is None else D.shape[0]
        dnames = tuple(decision_names or (f"d{i}" for i in range(k)))
        if len(dnames) != k:
            raise InvalidProblem(f"{len(dnames)} decision names for {k} decisions")
        self._decisions = tuple(Decision(n) for n in dnames)
        self.decision_index = {d: i for i, d in enumerate(self._decisions)}
        b0 = DiscreteBelief(start, self.state_names, key_decimals=key_decimals)
        self._alpha_bounds: AlphaBounds | None = None
        self._ranges: list[tuple[float, float]] = []
        super().__init__(
            initial_belief=b0,
            sensor=_Sensor(self),
            costs=_Costs(self),
            discount=discount,
            rewards=rewards,
            name=name,
        )

    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        return self._actions

    def sparse_arrays(self) -> SparseArrays:
        """The model's arrays with ``T`` and ``O`` as one CSR matrix per action (:class:`SparseArrays`)."""
        return SparseArrays.from_dense(self.T, self.O, self.C, self.initial_belief.probs,  # type: ignore[attr-defined]
                                       self.discount, self.D)

    def predicted_belief(self, belief: Belief, pose: Pose, action: Action) -> Belief | None:
        """:math:`b T_a`: the belief after the transition, before the observation (the prior of eq. 1)."""
        assert isinstance(belief, DiscreteBelief)
        pred = belief.probs @ self.T[self.action_index[action]]
        return DiscreteBelief._trusted(pred / pred.sum(), belief.labels, belief.key_decimals)

    # ---------------------------------------------------------------- bounds
    def alpha_bounds(self, horizon: int, *, deadline: float | None = None) -> AlphaBounds:
        """Informed admissible bounds for every ``h <= horizon`` (computed once, then cached).

        The fast informed bound below and blind policies above
        (:func:`beliefplan.pomdp.bounds.informed_bounds`); by value iteration
        over states, so they cost :math:`O(h A Z S^2 (A + K))` once per problem.
        With a ``deadline`` (:func:`time.perf_counter`) they may stop short of
        ``horizon``; ``max_horizon`` says how far they reach.
        """
        cached = self._alpha_bounds
        # under a deadline, bounds that reach less far are used rather than computed again
        if cached is None or (cached.max_horizon < horizon and deadline is None):
            from .bounds import informed_bounds

            start = self.initial_belief.probs  # type: ignore[attr-defined]
            cached = informed_bounds(self.T, self.O, self.C, self.D, self.discount, max(int(horizon), 1),
                                     points=start[None, :], deadline=deadline)
            self._alpha_bounds = cached
        return cached

    def _own_recurrence(self) -> bool:
        """Whether this problem computes the recurrence of this class's own hooks (not a subclass's)."""
        cls = type(self)
        hooks = ("actions", "decisions", "final_decision", "outcomes", "action_cost", "decision_cost",
                 "horizon_cost")
        return all(getattr(cls, n) is getattr(DiscretePOMDP, n) for n in hooks) and (
            type(self.sensor) is _Sensor and type(self.costs) is _Costs
        )

    def range_bounds(self, horizon: int) -> tuple[float, float]:
        """The value range that the cost ranges alone give, ``h = horizon`` steps left.

        With this class's own recurrence and no decisions, every plan takes
        exactly ``h`` actions, so the range is :math:`\\sum_{j<h} \\gamma^j [c_{lo}, c_{hi}]`;
        otherwise :meth:`Problem.value_bounds`.
        """
        if self.D is None and self._own_recurrence():
            return self.range_bounds_upto(horizon)[horizon]
        return Problem.value_bounds(self, self.initial_belief, None, horizon)

    def range_bounds_upto(self, horizon: int) -> list[tuple[float, float]]:
        """:meth:`range_bounds` for ``h = 0 .. horizon`` in one pass (cached; the same numbers)."""
        cached = self._ranges
        if len(cached) > horizon:
            return cached
        if not self._own_recurrence():
            out = [Problem.value_bounds(self, self.initial_belief, None, h) for h in range(horizon + 1)]
            self._ranges = out
            return out
        a_lo, a_hi = self.costs.action_cost_range  # type: ignore[misc]
        d = self.costs.decision_cost_range
        g = self.discount
        out = []
        lo, hi = math.inf, -math.inf
        acc_lo = acc_hi = 0.0
        for k in range(horizon + 1):
            gk = g**k
            if d is not None:
                lo = min(lo, acc_lo + gk * d[0])
                hi = max(hi, acc_hi + gk * d[1])
                out.append((lo, hi))
            else:  # no decisions: exactly k actions, then the end (cost 0)
                out.append((acc_lo, acc_hi))
            acc_lo += gk * a_lo
            acc_hi += gk * a_hi
        self._ranges = out
        return out

    def value_bounds(self, belief: Belief, pose: Pose, horizon: int) -> tuple[float, float]:
        """Bounds on the optimal cost at ``belief``: informed alpha vectors, within the cost ranges.

        The alpha vectors bound the recurrence of this class's own hooks; a
        subclass that overrides one of them gets the cost ranges only.
        """
        lo_r, hi_r = self.range_bounds(horizon)
        if not isinstance(belief, DiscreteBelief) or not self._own_recurrence():
            return lo_r, hi_r
        return self.alpha_bounds(horizon).within(belief.probs, horizon, lo_r, hi_r)

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        return self._decisions

    # ------------------------------------------------------------ simulation
    def step(self, world: Any, belief: Belief | None, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        a = self.action_index[action]
        s = int(world)
        s2 = int(rng.choice(self.T.shape[1], p=self.T[a, s]))
        o = int(rng.choice(self.O.shape[2], p=self.O[a, s2]))
        name = self.observation_names[o]
        return Step(name, float(self.C[a, s]), s2, reading=Reading(name=name))

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        assert self.D is not None
        return float(self.D[self.decision_index[decision], int(world)])
