"""Hypothesis strategies and small test problems shared by the test suite.

Every strategy that draws a problem draws a *spec*: a frozen dataclass of
plain tuples and floats whose ``repr`` is valid Python, so a failing example
printed by Hypothesis can be pasted back (``from strategies import *``) and
rebuilt with ``spec.build()``.

* :func:`prob_vectors` -- probability vectors (with exact zeros now and then);
* :func:`spd_covariances` -- symmetric positive definite matrices with
  eigenvalues in a stated range;
* :func:`pomdp_specs` -- random small :class:`~beliefplan.DiscretePOMDP` s;
* :func:`viewpoint_specs` -- random small viewpoint problems
  (:class:`ViewpointProblem`): look from a node of a path or grid graph,
  pay the walking distance, see the true hypothesis with a node-dependent
  accuracy, then decide.  Poses and hill-climbing matter there.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np
from hypothesis import strategies as st

from beliefplan import (
    Action,
    CostModel,
    Decision,
    DiscreteBelief,
    DiscretePOMDP,
    Outcome,
    Problem,
    SearchHints,
    SensorModel,
    Simulator,
    Step,
)

__all__ = [
    "prob_vectors",
    "spd_covariances",
    "POMDPSpec",
    "pomdp_specs",
    "ViewpointSpec",
    "ViewpointProblem",
    "viewpoint_specs",
]

Matrix = tuple[tuple[float, ...], ...]


# ------------------------------------------------------------------ numbers
@st.composite
def prob_vectors(draw: Any, n: int | None = None, min_size: int = 2, max_size: int = 3) -> tuple:
    """A probability vector of length ``n`` (or ``min_size..max_size``), as a tuple."""
    if n is None:
        n = draw(st.integers(min_size, max_size))
    raw = [round(v, 4) for v in draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n))]
    if sum(raw) <= 0.0:
        raw[draw(st.integers(0, n - 1))] = 1.0
    total = sum(raw)
    return tuple(v / total for v in raw)


@st.composite
def spd_covariances(draw: Any, dim: int, min_eig: float = 0.1, max_eig: float = 2.0) -> Matrix:
    """A symmetric positive definite ``dim x dim`` matrix, eigenvalues in ``[min_eig, max_eig]``."""
    eig = draw(st.lists(st.floats(min_eig, max_eig), min_size=dim, max_size=dim))
    m = np.array(
        draw(st.lists(st.floats(-1.0, 1.0), min_size=dim * dim, max_size=dim * dim))
    ).reshape(dim, dim)
    q, _ = np.linalg.qr(m + 2.0 * np.eye(dim))
    cov = q @ np.diag(eig) @ q.T
    cov = (cov + cov.T) / 2.0
    return tuple(tuple(float(v) for v in row) for row in cov)


def _costs(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi).map(lambda v: round(v, 3))


def _discounts() -> st.SearchStrategy[float]:
    return st.one_of(st.just(1.0), st.floats(0.5, 1.0, exclude_min=True).map(lambda v: round(v, 4)))


# ------------------------------------------------------------- POMDP specs
@dataclass(frozen=True)
class POMDPSpec:
    """Arrays of a small :class:`~beliefplan.DiscretePOMDP` as nested tuples."""

    T: tuple[Matrix, ...]
    O: tuple[Matrix, ...]  # noqa: E741 - the standard name
    C: Matrix
    start: tuple[float, ...]
    D: Matrix | None = None
    discount: float = 1.0

    @property
    def n_states(self) -> int:
        return len(self.start)

    def build(self) -> DiscretePOMDP:
        return DiscretePOMDP(
            T=self.T, O=self.O, C=self.C, start=self.start, D=self.D, discount=self.discount
        )

    def with_action(self, T: Matrix, O: Matrix, C: tuple[float, ...]) -> POMDPSpec:  # noqa: E741
        """The same problem with one more action appended."""
        return dataclasses.replace(self, T=(*self.T, T), O=(*self.O, O), C=(*self.C, C))

    def with_cost(self, which: str, row: int, col: int, delta: float) -> POMDPSpec:
        """The same problem with ``C[row, col]`` (or ``D[row, col]``) raised by ``delta``."""
        arr = [list(r) for r in getattr(self, which)]
        arr[row][col] += delta
        changed: dict[str, Any] = {which: tuple(tuple(r) for r in arr)}
        return dataclasses.replace(self, **changed)


@st.composite
def stochastic_matrices(draw: Any, rows: int, cols: int) -> Matrix:
    return tuple(draw(prob_vectors(n=cols)) for _ in range(rows))


@st.composite
def pomdp_specs(
    draw: Any,
    *,
    states: tuple[int, int] = (2, 3),
    actions: tuple[int, int] = (1, 3),
    observations: tuple[int, int] = (2, 3),
    decisions: bool | None = None,
    cost_range: tuple[float, float] = (-10.0, 10.0),
    static: bool | None = None,
    discount: float | None = None,
) -> POMDPSpec:
    """A random small finite POMDP.

    Parameters
    ----------
    decisions : bool, optional
        Force (or forbid) 1-3 terminal decisions; drawn when ``None``.
    static : bool, optional
        Force every transition to be the identity (the state never changes).
    discount : float, optional
        Fixed discount; drawn from ``{1} | (0.5, 1)`` when ``None``.
    """
    s = draw(st.integers(*states))
    a = draw(st.integers(*actions))
    z = draw(st.integers(*observations))
    eye = tuple(tuple(1.0 if i == j else 0.0 for j in range(s)) for i in range(s))
    T = []
    for _ in range(a):
        ident = static if static is not None else draw(st.booleans())
        T.append(eye if ident else draw(stochastic_matrices(s, s)))
    O = tuple(draw(stochastic_matrices(s, z)) for _ in range(a))  # noqa: E741
    C = tuple(tuple(draw(_costs(*cost_range)) for _ in range(s)) for _ in range(a))
    has_d = draw(st.booleans()) if decisions is None else decisions
    D = None
    if has_d:
        k = draw(st.integers(1, 3))
        lo, hi = cost_range
        D = tuple(tuple(draw(_costs(2 * lo, 2 * hi)) for _ in range(s)) for _ in range(k))
    g = draw(_discounts()) if discount is None else discount
    return POMDPSpec(T=tuple(T), O=O, C=C, start=draw(prob_vectors(n=s)), D=D, discount=g)


# ------------------------------------------------------- viewpoint problems
@dataclass(frozen=True)
class ViewpointSpec:
    """A small viewpoint-planning problem in the spirit of Miura & Shirai.

    The agent stands on a node of a path graph (``kind="path"``, ``size=(n,)``)
    or a grid graph (``kind="grid"``, ``size=(rows, cols)``).  Looking from
    node ``v`` costs ``look_cost`` plus ``move_cost`` times the walking
    distance, and reports the true hypothesis with probability
    ``accuracy[v]`` (the other hypotheses share the rest).  Deciding on
    hypothesis ``k`` costs ``right_cost`` if it is true, ``wrong_cost``
    otherwise, plus ``move_cost`` times the distance to the ``goal`` node.  Once
    a hypothesis has probability ``threshold`` or more the branch ends with it.
    """

    kind: str
    size: tuple[int, ...]
    start: int
    goal: int
    accuracy: tuple[float, ...]
    prior: tuple[float, ...]
    look_cost: float
    move_cost: float
    right_cost: float
    wrong_cost: float
    threshold: float | None = None
    discount: float = 1.0

    def build(self, *, exclude: int | None = None) -> ViewpointProblem:
        return ViewpointProblem(self, exclude=exclude)

    def graph(self) -> nx.Graph:
        g = nx.path_graph(self.size[0]) if self.kind == "path" else nx.grid_2d_graph(*self.size)
        return g

    def replace(self, **changes: Any) -> ViewpointSpec:
        return dataclasses.replace(self, **changes)


class _ViewpointSensor(SensorModel):
    def __init__(self, problem: ViewpointProblem) -> None:
        self.p = problem

    def outcomes(self, belief: Any, pose: Hashable, action: Action) -> Sequence[Outcome]:
        lik = self.p.likelihoods[action.target]  # (state, observation)
        joint = belief.probs[:, None] * lik
        p_obs = joint.sum(axis=0)
        out = []
        for o in np.flatnonzero(p_obs > 0.0):
            post = DiscreteBelief(joint[:, o] / p_obs[o])
            out.append(Outcome(float(p_obs[o]), post, action.target, f"saw-{o}"))
        total = sum(o.probability for o in out)
        return [o._replace(probability=o.probability / total) for o in out]


class _ViewpointCosts(CostModel):
    def __init__(self, problem: ViewpointProblem) -> None:
        self.p = problem
        sp = problem.spec
        diam = max(max(d.values()) for d in problem.dist.values())
        self.action_cost_range = (sp.look_cost, sp.look_cost + sp.move_cost * diam)
        lo, hi = sorted((sp.right_cost, sp.wrong_cost))
        self.decision_cost_range = (lo, hi + sp.move_cost * diam)

    def action_cost(self, belief: Any, pose: Hashable, action: Action) -> float:
        sp = self.p.spec
        return sp.look_cost + sp.move_cost * self.p.dist[pose][action.target]

    def decision_cost(self, belief: Any, pose: Hashable, decision: Decision) -> float:
        p = self.p
        k = p.decision_index[decision]
        return float(belief.probs @ p.D[k]) + p.spec.move_cost * p.dist[pose][p.goal]


class _ViewpointHints(SearchHints):
    def __init__(self, graph: nx.Graph) -> None:
        self.graph = graph

    def viewpoint_graph(self) -> nx.Graph:
        return self.graph


class _ViewpointWorld(Simulator):
    problem: ViewpointProblem

    def step(self, world: Any, belief: Any, pose: Hashable, action: Action, rng: Any) -> Step:
        p = self.problem
        lik = p.likelihoods[action.target][int(world)]
        o = int(rng.choice(lik.size, p=lik))
        return Step(f"saw-{o}", p.action_cost(belief, pose, action), world)

    def realized_decision_cost(self, world: Any, pose: Hashable, decision: Decision) -> float:
        p = self.problem
        k = p.decision_index[decision]
        return float(p.D[k, int(world)]) + p.spec.move_cost * p.dist[pose][p.goal]


class ViewpointProblem(Problem):
    """A :class:`ViewpointSpec` as a Problem (``exclude`` drops one viewpoint)."""

    def __init__(self, spec: ViewpointSpec, *, exclude: int | None = None) -> None:
        self.spec = spec
        self.exclude = exclude
        g = spec.graph()
        nodes = list(g.nodes)
        self.nodes = nodes
        self.dist = dict(nx.all_pairs_shortest_path_length(g))
        self.goal = nodes[spec.goal]
        k = len(spec.prior)
        self.likelihoods = {}
        for v, acc in zip(nodes, spec.accuracy, strict=True):
            other = (1.0 - acc) / (k - 1)
            self.likelihoods[v] = np.full((k, k), other) + np.eye(k) * (acc - other)
        self.D = np.full((k, k), spec.wrong_cost) + np.eye(k) * (spec.right_cost - spec.wrong_cost)
        self._actions = tuple(
            Action(f"look@{v}", target=v) for i, v in enumerate(nodes) if i != exclude
        )
        self._decisions = tuple(Decision(f"decide-{i}") for i in range(k))
        self.decision_index = {d: i for i, d in enumerate(self._decisions)}
        self._graph = nx.relabel_nodes(g, {v: Action(f"look@{v}", target=v) for v in nodes})
        if exclude is not None:
            self._graph.remove_node(Action(f"look@{nodes[exclude]}", target=nodes[exclude]))
        super().__init__(
            initial_belief=DiscreteBelief(spec.prior),
            initial_pose=nodes[spec.start],
            sensor=_ViewpointSensor(self),
            costs=_ViewpointCosts(self),
            capabilities=(_ViewpointHints(self._graph), _ViewpointWorld(self)),
            discount=spec.discount,
            name="viewpoint",
        )

    def actions(self, belief: Any, pose: Hashable) -> Sequence[Action]:
        return self._actions

    def decisions(self, belief: Any, pose: Hashable) -> Sequence[Decision]:
        return self._decisions

    def final_decision(self, belief: Any, pose: Hashable) -> Decision | None:
        t = self.spec.threshold
        if t is not None and float(belief.probs.max()) >= t:
            return self._decisions[int(np.argmax(belief.probs))]
        return None

    def __repr__(self) -> str:
        return f"ViewpointProblem({self.spec!r}, exclude={self.exclude!r})"


@st.composite
def viewpoint_specs(draw: Any, *, threshold: bool | None = None) -> ViewpointSpec:
    """A random small viewpoint problem (3-5 viewpoints, 2-3 hypotheses)."""
    kind = draw(st.sampled_from(["path", "grid"]))
    size = (draw(st.integers(3, 5)),) if kind == "path" else (2, draw(st.integers(2, 3)))
    n = math.prod(size)
    k = draw(st.integers(2, 3))
    accuracy = tuple(
        round(v, 3) for v in draw(st.lists(st.floats(1.0 / k, 1.0), min_size=n, max_size=n))
    )
    has_t = draw(st.booleans()) if threshold is None else threshold
    return ViewpointSpec(
        kind=kind,
        size=size,
        start=draw(st.integers(0, n - 1)),
        goal=draw(st.integers(0, n - 1)),
        accuracy=accuracy,
        prior=draw(prob_vectors(n=k)),
        look_cost=draw(_costs(0.0, 2.0)),
        move_cost=draw(_costs(0.0, 2.0)),
        right_cost=draw(_costs(-10.0, 0.0)),
        wrong_cost=draw(_costs(5.0, 50.0)),
        threshold=draw(st.floats(0.8, 0.99).map(lambda v: round(v, 3))) if has_t else None,
        discount=draw(_discounts()),
    )
