"""The hindsight value: what a robot that knew which passages are open would pay, a lower bound.

For a factored problem (:class:`~beliefplan.decompose.Factors`) every plan,
in every true world, drives a path of the roadmap to the goal that takes
only passable passages, and pays at least that path's roadmap cost.  So
in each world its cost is at least :math:`d_\\omega(x)`, the shortest
roadmap distance from the pose to the goal with the passages open as they
are in :math:`\\omega`, and its expected cost at least

.. math:: H(x, b) = E_{\\omega \\sim b}\\, d_\\omega(x),

the *hindsight* (perfect-information) value, where the live factors'
passages are open independently with their probabilities and the others
closed (a factor that is no longer live is never crossed again).
:func:`hindsight_bound` computes it by conditioning on the first unknown
passage of the optimistic shortest path (every unknown passage open): if
that path meets none, every world left agrees on its length; else the value
is :math:`p\\, H(\\text{open}) + (1 - p)\\, H(\\text{closed})`.  The recursion
stops after ``budget`` shortest-path computations, and a branch left open is
valued by its optimistic distance, which is a lower bound of it: the result
is always a lower bound, exact when the budget sufficed.
:func:`hindsight_costs` gives :math:`d_\\omega` of sampled worlds, the
hindsight baseline.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..interfaces import Belief, Pose
from .factors import Factors

__all__ = ["Roads", "HindsightBound", "hindsight_bound", "hindsight_costs", "roads_of"]


class Roads:
    """A factored problem's roadmap as arrays: shortest paths to the goal for a given set of open passages.

    Parameters
    ----------
    f : Factors
    """

    def __init__(self, f: Factors) -> None:
        nodes = list(f.roadmap.nodes)
        self.nodes = nodes
        self.index: dict[Hashable, int] = {n: k for k, n in enumerate(nodes)}
        self.goal = self.index[f.goal]
        eu, ev, ew = [], [], []
        self.passages: dict[int, list[tuple[int, int, float]]] = {}
        #: ``(from, to)`` node indices of a passage edge -> ``(factor, cost)``.
        self.passage_at: dict[tuple[int, int], tuple[int, float]] = {}
        for u, v, d in f.roadmap.edges(data=True):
            a, b, c = self.index[u], self.index[v], float(d["cost"])
            fac = d.get("factor")
            if fac is None:
                eu.append(a)
                ev.append(b)
                ew.append(c)
            else:
                self.passages.setdefault(int(fac), []).append((a, b, c))
                self.passage_at[(a, b)] = (int(fac), c)
        # reversed edges (Dijkstra runs from the goal), zero costs kept as tiny ones
        self._rows = np.asarray(ev, dtype=np.int32)
        self._cols = np.asarray(eu, dtype=np.int32)
        self._costs = np.maximum(np.asarray(ew, dtype=float), 1e-300)
        self._fac: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {
            fac: (np.array([b for _, b, _ in es], dtype=np.int32),
                  np.array([a for a, _, _ in es], dtype=np.int32),
                  np.maximum(np.array([c for _, _, c in es], dtype=float), 1e-300))
            for fac, es in self.passages.items()}
        self._cache: dict[frozenset[int], tuple[np.ndarray, np.ndarray]] = {}
        self.calls = 0

    def to_goal(self, open_: Iterable[int]) -> tuple[np.ndarray, np.ndarray]:
        """Distances to the goal from every node and the next hop on a shortest path, with ``open_`` passable.

        Returns ``(distance, next_hop)``; ``next_hop[k]`` is ``-9999`` at the
        goal and where the goal cannot be reached.
        """
        key = frozenset(open_)
        hit = self._cache.get(key)
        if hit is None:
            from scipy.sparse import csr_matrix
            from scipy.sparse.csgraph import dijkstra

            parts = [self._fac[fac] for fac in key if fac in self._fac]
            rows = np.concatenate([self._rows, *(p[0] for p in parts)])
            cols = np.concatenate([self._cols, *(p[1] for p in parts)])
            costs = np.concatenate([self._costs, *(p[2] for p in parts)])
            n = len(self.nodes)
            m = csr_matrix((costs, (rows, cols)), shape=(n, n))
            dist, pred = dijkstra(m, directed=True, indices=self.goal, return_predecessors=True)
            self.calls += 1
            hit = (dist, pred)
            if len(self._cache) > 65536:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def route_passages(self, open_: frozenset[int], start: int) -> list[int]:
        """The factors of the open passages on the shortest route from ``start``, in order (or none)."""
        dist, nxt = self.to_goal(open_)
        out: list[int] = []
        if not np.isfinite(dist[start]):
            return out
        k, steps = start, 0
        while k != self.goal and steps <= len(self.nodes):
            j = int(nxt[k])
            hit = self.passage_at.get((k, j))
            on_path = hit is not None and abs(dist[k] - (hit[1] + dist[j])) <= 1e-9 * max(1.0, dist[k])
            if on_path and hit[0] in open_ and hit[0] not in out:  # type: ignore[index]
                out.append(hit[0])  # type: ignore[index]
            k = j
            steps += 1
        return out

    def first_passage(self, open_: frozenset[int], start: int, unknown: frozenset[int]) -> int | None:
        """The factor of the first passage in ``unknown`` on the shortest path from ``start``, or ``None``."""
        for fac in self.route_passages(open_, start):
            if fac in unknown:
                return fac
        return None


@dataclass(frozen=True)
class HindsightBound:
    """What :func:`hindsight_bound` found.

    Attributes
    ----------
    value : float
        A lower bound on the hindsight value :math:`H(x, b)`, hence on every plan's expected cost.
    exact : bool
        Whether it is :math:`H(x, b)` itself (the budget sufficed).
    paths : int
        Shortest-path computations used.
    """

    value: float
    exact: bool
    paths: int


def roads_of(f: Factors) -> Roads:
    """The :class:`Roads` of ``f``, made once per declaration."""
    hit = _ROADS.get(id(f))
    if hit is None or hit[0] is not f:
        hit = (f, Roads(f))
        if len(_ROADS) > 64:
            _ROADS.clear()
        _ROADS[id(f)] = hit
    return hit[1]


_ROADS: dict[int, tuple[Factors, Roads]] = {}


def hindsight_bound(f: Factors, belief: Belief, pose: Pose, *, budget: int = 512) -> HindsightBound:
    """A lower bound on every plan's expected cost from ``(pose, belief)``: the hindsight value.

    See the module docstring.

    Parameters
    ----------
    f : Factors
    belief : Belief
        The joint belief; its live factors' passages are open with
        :attr:`Factors.pass_probability`, the others closed.
    pose : hashable
    budget : int
        Most shortest-path computations; beyond them a branch is valued by
        its optimistic distance (still a lower bound).

    Returns
    -------
    HindsightBound
    """
    roads = roads_of(f)
    start = roads.index[pose]
    live = tuple(f.live(belief))
    p = {i: float(f.pass_probability(belief, i)) for i in live}
    memo: dict[tuple[frozenset[int], frozenset[int]], float] = {}
    calls0 = roads.calls
    exact = True

    def value(opened: frozenset[int], closed: frozenset[int]) -> float:
        nonlocal exact
        key = (opened, closed)
        hit = memo.get(key)
        if hit is not None:
            return hit
        unknown = frozenset(live) - opened - closed
        optimistic = opened | unknown
        d = float(roads.to_goal(optimistic)[0][start])
        fac = roads.first_passage(optimistic, start, unknown) if unknown else None
        if fac is None:
            out = d
        elif roads.calls - calls0 >= budget:
            exact = False
            out = d
        else:
            q = p[fac]
            out = 0.0
            if q > 0.0:
                out += q * value(opened | {fac}, closed)
            if q < 1.0:
                out += (1.0 - q) * value(opened, closed | {fac})
        memo[key] = out
        return out

    import sys

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 4 * len(live) + 1000))
    try:
        v = value(frozenset(), frozenset())
    finally:
        sys.setrecursionlimit(limit)
    return HindsightBound(v, exact, roads.calls - calls0)


def hindsight_costs(f: Factors, worlds: Iterable[Any], pose: Pose) -> np.ndarray:
    """:math:`d_\\omega(x)` of each world: the roadmap distance with every passage open as it is in the world.

    The perfect-information value of that world, whatever the belief: every
    factor counts (also those a plan would have ruled out).
    """
    roads = roads_of(f)
    start = roads.index[pose]
    out = []
    for w in worlds:
        opened = frozenset(i for i in range(f.count) if f.passable(w, i))
        out.append(float(roads.to_goal(opened)[0][start]))
    return np.asarray(out, dtype=float)
