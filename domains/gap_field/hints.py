"""The gap field's search hints: the hindsight value, an admissible bound for branch-and-bound.

In any true world a plan drives a path to the goal through gaps open in that
world, so it costs at least the shortest such path; averaged over the live
gaps open or closed independently, that is the *hindsight* value
:math:`E[d_\\omega(x, \\mathrm{goal})]`.  A look's cells keep
:math:`P(w \\ge W)` exact (:mod:`.sensor`), so the value is a martingale over
looks and bounds every action's value from below (``docs/gap-field.md``).
"""

from __future__ import annotations

from itertools import product
from typing import TYPE_CHECKING, cast

import numpy as np

from beliefplan import Action, Belief, Pose, SearchHints

from .belief import FieldBelief, GapBelief

if TYPE_CHECKING:  # pragma: no cover
    from .problem import GapFieldProblem

__all__ = ["GapFieldHints"]

#: Live gaps up to which the lower bound enumerates every combination of open and closed gaps.
_ENUMERATE = 10
#: Subtracted from the admissible bounds (relative): they hold to rounding, not exactly.
_BOUND_SLACK = 1e-9
#: Most live sets whose distance tables are kept (the cache is emptied beyond).
_CACHE = 4096


class GapFieldHints(SearchHints):
    """The hindsight value as :meth:`lower_bound` and :meth:`action_lower_bound` (module docstring).

    Parameters
    ----------
    field : GapFieldProblem
    """

    def __init__(self, field: GapFieldProblem) -> None:
        self.field = field
        pos, edges = field.positions, field.sketch.edges
        self._eu = [e[0] for e in edges] + [e[1] for e in edges]
        self._ev = [e[1] for e in edges] + [e[0] for e in edges]
        self._ew = list(np.linalg.norm(pos[self._eu] - pos[self._ev], axis=1)) if self._eu else []
        self._lb_cache: dict[tuple[int, ...], tuple[np.ndarray, list[tuple[int, ...]]]] = {}
        self._optimistic_cache: dict[tuple[int, ...], np.ndarray] = {}

    def _to_goal(self, open_gaps: tuple[int, ...]) -> np.ndarray:
        """Distances (m) to the goal on the certain roadmap with the crossings of ``open_gaps`` added."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        f = self.field
        su, sv, sw = list(self._eu), list(self._ev), list(self._ew)
        for i in open_gaps:
            for s, e in f.crossing_ends(i):
                su.append(s)
                sv.append(e)
                sw.append(f.gaps[i].sketch.pass_length)
        # distances *to* the goal: Dijkstra from the goal on the reversed graph
        n = len(f.positions)
        m = coo_matrix((np.maximum(sw, 1e-12), (sv, su)), shape=(n, n)).tocsr()
        return dijkstra(m, directed=True, indices=f.sketch.goal)

    def _bound_table(self, live: tuple[int, ...]) -> tuple[np.ndarray, list[tuple[int, ...]]]:
        """Times to the goal for every subset of the live gaps taken as open (cached per live set)."""
        hit = self._lb_cache.get(live)
        if hit is None:
            rows, subsets = [], []
            for bits in product((0, 1), repeat=len(live)):
                rows.append(self._to_goal(tuple(i for i, bit in zip(live, bits) if bit)))
                subsets.append(bits)
            hit = (np.array(rows) * self.field.tpm, subsets)
            if len(self._lb_cache) > _CACHE:
                self._lb_cache.clear()
            self._lb_cache[live] = hit
        return hit

    def _optimistic(self, live: tuple[int, ...]) -> np.ndarray:
        """Times to the goal with every live gap open (cached per live set)."""
        hit = self._optimistic_cache.get(live)
        if hit is None:
            hit = self._optimistic_cache[live] = self._to_goal(live) * self.field.tpm
        return hit

    def hindsight(self, belief: Belief, pose: Pose) -> float:
        """:math:`E[d_\\omega(x, goal)]` over the live gaps open or closed independently (the others closed).

        Every plan costs at least this from ``(pose, belief)`` (module
        docstring).  Exact for up to 10 live gaps; beyond, the optimistic
        distance (every live gap open), also a lower bound.
        """
        b: FieldBelief = belief  # type: ignore[assignment]
        live = b.live
        if len(live) > _ENUMERATE:
            return float(self._optimistic(live)[cast(int, pose)])  # the field's poses are node indices
        table, subsets = self._bound_table(live)
        ps = np.array([self.field.p_open(b, i) for i in live])
        weights = np.array([float(np.prod(np.where(np.array(bits, dtype=bool), ps, 1.0 - ps)))
                            for bits in subsets]) if live else np.ones(1)
        col = table[:, cast(int, pose)]
        return float(weights @ np.where(np.isfinite(col), col, 0.0))

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        """The hindsight value (:meth:`hindsight`), admissible for branch-and-bound."""
        lb = self.hindsight(belief, pose)
        return lb - _BOUND_SLACK * max(1.0, abs(lb))

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """A look: its cost and the hindsight value at the viewpoint (a martingale over its outcomes).

        A crossing: its cost and the hindsight values where it may end.
        """
        f = self.field
        b: FieldBelief = belief  # type: ignore[assignment]
        kind, i, j = f.parse(action)
        c = f.action_cost(b, pose, action)
        if kind == "look":
            lb = c + self.hindsight(b, action.target)
        else:
            start, end, _, _ = f.crossing(i, j)
            p = f.p_open(b, i)
            lb = c + p * self.hindsight(b.replace(i, GapBelief.finished("passed")), end) \
                + (1.0 - p) * self.hindsight(b.replace(i, GapBelief.finished("blocked")), start)
        return lb - _BOUND_SLACK * max(1.0, abs(lb))
