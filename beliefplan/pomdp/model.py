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
from ..interfaces import (
    Action,
    Belief,
    CostModel,
    Decision,
    Outcome,
    Pose,
    Problem,
    SearchHints,
    SensorModel,
    Simulator,
    Step,
)
from .arrays import SparseArrays
from .storage import Table, dense_search

if TYPE_CHECKING:  # pragma: no cover
    from .bounds import AlphaBounds

__all__ = ["DiscretePOMDP"]


class _Sensor(SensorModel):
    def __init__(self, model: DiscretePOMDP) -> None:
        self.m = model

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        m = self.m
        assert isinstance(belief, DiscreteBelief)
        a = m.action_index[action]
        pred = m._T.push(belief.probs, a)  # b'(s')
        joint = m._O.weighted(pred, a)  # (s', o)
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

    def predicted_belief(self, belief: Belief, pose: Pose, action: Action) -> Belief | None:
        """:math:`b T_a`: the belief after the transition, before the observation (the prior of eq. 1)."""
        assert isinstance(belief, DiscreteBelief)
        m = self.m
        pred = m._T.push(belief.probs, m.action_index[action])
        return DiscreteBelief._trusted(pred / pred.sum(), belief.labels, belief.key_decimals)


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


class _Hints(SearchHints):
    """The model's informed value bounds (:meth:`DiscretePOMDP.alpha_bounds`), for the generic search."""

    def __init__(self, model: DiscretePOMDP) -> None:
        self.m = model

    def value_bounds(self, belief: Belief, pose: Pose, horizon: int) -> tuple[float, float]:
        """Bounds on the optimal cost at ``belief``: informed alpha vectors, within the cost ranges.

        The alpha vectors bound the recurrence of the model's own hooks; a
        subclass that overrides one of them gets the cost ranges only.
        """
        m = self.m
        lo_r, hi_r = m.range_bounds(horizon)
        if not isinstance(belief, DiscreteBelief) or not m._own_recurrence():
            return lo_r, hi_r
        return m.alpha_bounds(horizon).within(belief.probs, horizon, lo_r, hi_r)


class _World(Simulator):
    """The model's true world: a state that moves by ``T`` and is observed by ``O``."""

    m: DiscretePOMDP

    def __init__(self, model: DiscretePOMDP) -> None:
        super().__init__(model)
        self.m = model

    def step(self, world: Any, belief: Belief | None, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        m = self.m
        a = m.action_index[action]
        s = int(world)
        s2 = m._T.sample(a, s, rng)
        o = m._O.sample(a, s2, rng)
        name = m.observation_names[o]
        return Step(name, float(m.C[a, s]), s2, reading=Reading(name=name))

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        m = self.m
        assert m.D is not None
        return float(m.D[m.decision_index[decision], int(world)])


class DiscretePOMDP(Problem):
    """A finite POMDP, optionally with terminal decisions.

    Parameters
    ----------
    T : array_like, shape (A, S, S), or sequence of A scipy.sparse matrices (S, S)
        ``T[a, s, s']`` transition probabilities.
    O : array_like, shape (A, S, Z), or sequence of A scipy.sparse matrices (S, Z)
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
    observed : array_like of int, shape (S,), optional
        For a model of mixed observability, the value of the fully observable
        state variables in each state (:attr:`SparseArrays.observed`).
    storage : {"auto", "dense", "sparse"}, optional
        How ``T`` and ``O`` are held, each on its own (:mod:`beliefplan.pomdp.storage`):
        ``"auto"`` (the default) holds each table sparse, one CSR matrix per
        action, when that takes less memory than the dense array.  The values
        are the same either way; :attr:`T` and :attr:`O` give dense views of
        a sparse table while those stay below 256 MiB, and
        :meth:`sparse_arrays` never builds them.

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
        observed: Any = None,
        storage: str = "auto",
    ) -> None:
        # private read-only copies: the search caches what it derives from them on the problem
        self._T = Table.build("T", T, n_actions=None, n_rows=None, n_cols=None, storage=storage, square=True)
        n_a, n_s, _ = self._T.shape
        self._O = Table.build("O", O, n_actions=n_a, n_rows=n_s, n_cols=None, storage=storage)
        C = np.array(C, dtype=float)
        if C.shape != (n_a, n_s):
            raise InvalidProblem(f"C must have shape ({n_a}, {n_s}), got {C.shape}")
        if not np.all(np.isfinite(C)):
            raise InvalidProblem("C must be finite")
        if D is not None:
            D = np.array(D, dtype=float)
            if D.ndim != 2 or D.shape[1] != n_s:
                raise InvalidProblem(f"D must have shape (K, {n_s}), got {D.shape}")
            if not np.all(np.isfinite(D)):
                raise InvalidProblem("D must be finite")
        if observed is not None:
            observed = np.array(observed, dtype=np.int64)
            if observed.shape != (n_s,) or (observed.size and observed.min() < 0):
                raise InvalidProblem(f"observed must be {n_s} whole numbers >= 0, got shape {observed.shape}")
            observed.setflags(write=False)
        for arr in (C,) if D is None else (C, D):
            arr.setflags(write=False)
        self.C, self.D, self.observed = C, D, observed
        n_z = self._O.shape[2]
        self.key_decimals = key_decimals
        self.state_names = tuple(state_names or (f"s{i}" for i in range(n_s)))
        self.observation_names = tuple(observation_names or (f"o{i}" for i in range(n_z)))
        names = tuple(action_names or (f"a{i}" for i in range(n_a)))
        if len(self.state_names) != n_s or len(names) != n_a or len(self.observation_names) != n_z:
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
            capabilities=(_Hints(self), _World(self)),
            discount=discount,
            rewards=rewards,
            name=name,
        )

    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        return self._actions

    # ---------------------------------------------------------------- storage
    @property
    def T(self) -> np.ndarray:
        """``T[a, s, s']``, dense and read-only (a view built once, for a sparse model below 256 MiB)."""
        return self._T.to_dense()

    @property
    def O(self) -> np.ndarray:  # noqa: E743 - the standard name
        """``O[a, s', o]``, dense and read-only (as :attr:`T`)."""
        return self._O.to_dense()

    @property
    def n_states(self) -> int:
        return self._T.shape[1]

    @property
    def n_observations(self) -> int:
        return self._O.shape[2]

    @property
    def storage(self) -> dict[str, str]:
        """How each table is held: ``{"T": "dense" or "sparse", "O": ...}``."""
        return {t.name: "dense" if t.dense is not None else "sparse" for t in (self._T, self._O)}

    @property
    def nbytes(self) -> int:
        """Bytes that ``T``, ``O``, ``C`` and ``D`` hold."""
        return self._T.nbytes + self._O.nbytes + self.C.nbytes + (0 if self.D is None else self.D.nbytes)

    def sparse_arrays(self) -> SparseArrays:
        """The model's arrays with ``T`` and ``O`` as one CSR matrix per action (:class:`SparseArrays`).

        A table held sparse is handed over as it is (no copy, no dense array
        built); a dense one is converted.
        """
        cached = self.__dict__.get("_sparse_arrays")
        if cached is None:
            cached = SparseArrays(T=self._T.to_csr(), O=self._O.to_csr(), C=self.C,
                                  start=self.initial_belief.probs,  # type: ignore[attr-defined]
                                  discount=float(self.discount), D=self.D, observed=self.observed)
            self.__dict__["_sparse_arrays"] = cached
        return cached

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
            T, O = self._search_tables()  # noqa: E741
            cached = informed_bounds(T, O, self.C, self.D, self.discount, max(int(horizon), 1),
                                     points=start[None, :], deadline=deadline)
            self._alpha_bounds = cached
        return cached

    def _dense_search(self) -> bool:
        """:func:`beliefplan.pomdp.storage.dense_search` for this model (computed once)."""
        got = self.__dict__.get("_dense_search_choice")
        if got is None:
            n_a, n_s, _ = self._T.shape
            nnz = sum(int(self._T.col_counts(a) @ self._O.row_counts(a)) for a in range(n_a))
            got = dense_search(n_a, n_s, self.n_observations, nnz)
            self.__dict__["_dense_search_choice"] = got
        return got

    def _search_tables(self) -> tuple[Any, Any]:
        """``(T, O)`` as the search and its bounds use them: dense arrays where the search's
        dense products fit (:func:`beliefplan.pomdp.storage.dense_search`), else CSR matrices."""
        forced = self.__dict__.get("_force_dense_search")  # set by benchmarks and tests only
        if self._dense_search() if forced is None else forced:
            return self._T.to_dense(limit=None), self._O.to_dense(limit=None)
        return self._T.to_csr(), self._O.to_csr()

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
        otherwise the cost model's :meth:`~beliefplan.CostModel.value_range`.
        """
        if self.D is None and self._own_recurrence():
            return self.range_bounds_upto(horizon)[horizon]
        return self.costs.value_range(horizon, self.discount)

    def range_bounds_upto(self, horizon: int) -> list[tuple[float, float]]:
        """:meth:`range_bounds` for ``h = 0 .. horizon`` in one pass (cached; the same numbers)."""
        cached = self._ranges
        if len(cached) > horizon:
            return cached
        if not self._own_recurrence():
            out = [self.costs.value_range(h, self.discount) for h in range(horizon + 1)]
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

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        return self._decisions
