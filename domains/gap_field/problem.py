"""The gap-field Problem: looks, crossings and final motions over a roadmap of uncertain gaps.

The pieces of eq. 3 on a roadmap whose uncertain edges pass through gaps:

Poses
    Roadmap nodes (``int``).  Moving between them takes ``time_per_meter``
    along the shortest path of the *certain* roadmap (the gaps' own edges
    excluded), computed once for all pairs.
Actions
    ``look@V:gK``: drive to viewpoint ``V`` and look at gap ``K`` (one
    ``observation_time``); offered while Fig. 2 leaves the gap undecided,
    :math:`\\delta < P(w \\ge W) < 1 - \\delta`, and it has looks left.
    ``cross@gK``: drive to the gap's mouth and through it, offered when
    Fig. 2 allows the pass, :math:`P(w \\ge W) \\ge 1 - \\delta`; it ends on
    the far side (``open``) or, the gap too narrow after all, back at the
    mouth (``blocked``).  A gap of a Delaunay field can be crossed both ways
    (``cross@gK>a``, ``cross@gK>b``).
Decisions
    ``detour``: the certain roadmap to the goal, every uncertain gap avoided.
    ``pass@gK``: cross gap ``K`` and then take the certain roadmap (the
    two-box domain's "pass", blocked case and all).
Beliefs and outcomes
    One :class:`~domains.gap_field.belief.GapBelief` per gap; a look's
    outcomes are the bins of its fused width (:func:`beliefplan.beliefs.fused_mean_cells`
    with the threshold :math:`W`, so :math:`P(w \\ge W)` is exact in every
    bin) further cut where Fig. 2 decides differently; after a crossing, or
    once Fig. 2 rules a gap out, the gap is done.
Capabilities
    :class:`~.hints.GapFieldHints` (the hindsight value over the live gaps,
    an admissible lower bound, martingale over the looks, for
    branch-and-bound), :class:`~.world.GapFieldWorld` (the true widths, for
    simulation) and the :class:`beliefplan.decompose.Factors` of
    :func:`~.factors.field_factors` (one factor per gap, for
    ``plan(decompose=True)``).

The problem itself writes what a field adds to the contract: its actions and
decisions (Fig. 2 per gap), a note, a picture, and the roadmap's geometry
that its sensor, costs and capabilities share.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from beliefplan import Action, Belief, Decision, InvalidProblem, Pose, Problem, ThresholdRule

from .belief import FieldBelief, GapBelief
from .costs import GapFieldCosts
from .factors import JOINT_LIMIT, field_factors
from .gaps import Gap
from .hints import GapFieldHints
from .layouts import Sketch
from .params import OWNER, GapFieldParams
from .sensor import WIDTH, GapFieldSensor
from .world import GapFieldWorld

__all__ = ["GapFieldProblem", "DETOUR", "WIDTH", "JOINT_LIMIT"]

#: The final motion that avoids every uncertain gap.
DETOUR = Decision("detour")


def _shortest(sketch: Sketch, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All-pairs shortest distances on the certain roadmap and their predecessors."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    n = len(pos)
    u = np.array([e[0] for e in sketch.edges], dtype=int)
    v = np.array([e[1] for e in sketch.edges], dtype=int)
    w = np.linalg.norm(pos[u] - pos[v], axis=1) if len(u) else np.zeros(0)
    m = coo_matrix((np.maximum(w, 1e-12), (u, v)), shape=(n, n)).tocsr()
    return dijkstra(m, directed=False, return_predecessors=True)


class GapFieldProblem(Problem):
    """A roadmap with uncertain gaps (the model is described in the module docstring).

    Build it with :func:`domains.gap_field.make_gap_field`; the constructor
    takes the parameters, the layout's sketch and the gaps already built.

    Attributes
    ----------
    params : GapFieldParams
    sketch : Sketch
        Node positions, certain edges, start and goal.
    gaps : tuple of Gap
    dist : ndarray (n, n)
        Shortest distances on the certain roadmap (m; ``inf`` where there is no certain path).
    predecessors : ndarray (n, n)
        ``predecessors[a, b]``: the node before ``b`` on a shortest certain path from ``a`` (for pictures).
    rule : ThresholdRule
        Fig. 2's rule on :math:`P(w \\ge W)`.
    """

    initial_belief: FieldBelief
    sensor: GapFieldSensor
    #: The final motion that avoids every uncertain gap (:data:`DETOUR`).
    detour = DETOUR

    def __init__(self, params: GapFieldParams, sketch: Sketch, gaps: Sequence[Gap]) -> None:
        self.params = params
        self.sketch = sketch
        self.gaps = tuple(gaps)
        self.tpm = params.time_per_meter
        self.W = params.robot_width
        self.rule = ThresholdRule(params.delta)
        self.positions = np.asarray(sketch.positions, dtype=float)
        sketch.edges = sorted({(min(e), max(e)) for e in sketch.edges if e[0] != e[1]})
        self.dist, self.predecessors = _shortest(sketch, self.positions)
        if not np.isfinite(self.dist[sketch.start, sketch.goal]):
            raise InvalidProblem(f"{OWNER}: the goal cannot be reached from the start on the certain roadmap")
        self._name_actions()
        prior = FieldBelief([self.settle(GapBelief([(h.label, h.weight, h.mean, h.var)
                                                    for h in g.hypotheses])) for g in self.gaps])
        world = GapFieldWorld(self)
        super().__init__(initial_belief=prior, initial_pose=int(sketch.start), sensor=GapFieldSensor(self),
                         costs=GapFieldCosts(self),
                         capabilities=(GapFieldHints(self), world, field_factors(self, world)),
                         name="gap-field")
        #: Enough steps that the horizon never binds: every live gap's looks and one crossing.
        self.default_horizon = len(prior.live) * (params.looks + 1)

    def _name_actions(self) -> None:
        """Every gap's looks, crossings (one per way) and passes, and each name's kind, gap and index."""
        self._looks = [[Action(f"look@{vp}:{g.name}", target=int(vp)) for vp in g.viewpoints]
                       for g in self.gaps]
        self._crosses: list[list[tuple[Action, int, int]]] = []
        self._passes: list[list[Decision]] = []
        for g in self.gaps:
            a, b = g.mouths
            ways = [(a, b)] if g.sketch.one_way else [(a, b), (b, a)]
            tag = [""] if g.sketch.one_way else [">b", ">a"]
            self._crosses.append([(Action(f"cross@{g.name}{t}", target=int(s)), int(s), int(e))
                                  for t, (s, e) in zip(tag, ways)])
            self._passes.append([Decision(f"pass@{g.name}{t}", target=int(s))
                                 for t, (s, _) in zip(tag, ways)])
        self._by_name: dict[str, tuple[str, int, int]] = {}
        for i in range(len(self.gaps)):
            for j, (act, _, _) in enumerate(self._crosses[i]):
                self._by_name[act.name] = ("cross", i, j)
            for j, dec in enumerate(self._passes[i]):
                self._by_name[dec.name] = ("pass", i, j)
            for j, act in enumerate(self._looks[i]):
                self._by_name[act.name] = ("look", i, j)

    # ---------------------------------------------------------------- Fig. 2
    def settle(self, part: GapBelief) -> GapBelief:
        """The factor with Fig. 2 applied: done when the gap can never be passed.

        That is when :math:`P(w \\ge W) \\le \\delta` (case c), or when it is
        undecided (case b) with no look left or nowhere to look from.
        """
        if part.done:
            return part
        p = part.p_wide(self.W)
        if p <= self.params.delta:
            return GapBelief.finished("ruled out")
        if p < 1.0 - self.params.delta and part.looks >= self.params.looks:
            return GapBelief.finished("ruled out")
        return part

    def passable_now(self, belief: FieldBelief, i: int) -> bool:
        """Fig. 2 (a): gap ``i`` may be passed, :math:`P(w \\ge W) \\ge 1 - \\delta`."""
        part = belief.gaps[i]
        return part.live and part.p_wide(self.W) >= 1.0 - self.params.delta

    def _lookable(self, belief: FieldBelief, i: int) -> bool:
        part = belief.gaps[i]
        return part.live and part.looks < self.params.looks and not self.passable_now(belief, i)

    def p_open(self, b: FieldBelief, i: int) -> float:
        """:math:`P(w \\ge W)` of gap ``i`` under ``b``, clipped into [0, 1]."""
        return min(max(b.gaps[i].p_wide(self.W), 0.0), 1.0)

    # ---------------------------------------------------------------- hooks
    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """Looks at the undecided gaps (Fig. 2 b) from their viewpoints; crossings of passable ones (a)."""
        b: FieldBelief = belief  # type: ignore[assignment]
        out: list[Action] = []
        for i in b.live:
            out += self.gap_actions(b, i)
        return out

    def gap_actions(self, b: FieldBelief, i: int) -> list[Action]:
        """The actions on gap ``i``: its crossings where Fig. 2 allows the pass, else its looks (if left)."""
        if self.passable_now(b, i):
            return [a for a, _, _ in self._crosses[i]]
        if self._lookable(b, i):
            return list(self._looks[i])
        return []

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        """The detour always; passing a gap (then the certain roadmap) where Fig. 2 allows it."""
        b: FieldBelief = belief  # type: ignore[assignment]
        out = [DETOUR]
        for i in b.live:
            if self.passable_now(b, i):
                out += self._passes[i]
        return out

    def notes(self) -> Sequence[str]:
        """For more than one look per gap: the later looks' prediction is approximate."""
        if self.params.looks >= 2:
            return ("a look after the first at the same gap is predicted from the bin's representative "
                    "posterior: exact for one look, an approximation for more (docs/gap-field.md)",)
        return ()

    def plot_plan(self, plan: Any, path: str) -> None:
        """The field, the roadmap, the gaps with their beliefs, and the plan's likeliest route and looks."""
        from .plots import plot_field

        plot_field(self, path, plan=plan)

    # ---------------------------------------------------------------- geometry
    def travel(self, x: Pose, y: Pose) -> float:
        """Time from pose ``x`` to pose ``y`` on the certain roadmap."""
        return float(self.dist[x, y]) * self.tpm  # type: ignore[index]

    def looks(self, i: int) -> list[Action]:
        """Gap ``i``'s looks, one per viewpoint."""
        return self._looks[i]

    def crossings(self, i: int) -> list[Action]:
        """Gap ``i``'s crossings, one per way it can be crossed."""
        return [a for a, _, _ in self._crosses[i]]

    def crossing_ends(self, i: int) -> list[tuple[int, int]]:
        """Gap ``i``'s crossings' start and far mouth, in the order of :meth:`crossings`."""
        return [(s, e) for _, s, e in self._crosses[i]]

    def crossing(self, i: int, j: int) -> tuple[int, int, float, float]:
        """Gap ``i``'s crossing ``j``: its start and far mouth, and the times through and back (s)."""
        _, start, end = self._crosses[i][j]
        g = self.gaps[i].sketch
        return start, end, g.pass_length * self.tpm, g.blocked_length * self.tpm

    def kind_of(self, a: Action) -> tuple[str, int, int] | None:
        """``(kind, gap, index)`` of a look, a crossing or a pass, or ``None`` (not this field's).

        The kind names one of the gap's looks, crossings or passes by index.
        """
        return self._by_name.get(a.name)

    def parse(self, a: Action) -> tuple[str, int, int]:
        """:meth:`kind_of`, refusing a name that is not one of this field's."""
        hit = self._by_name.get(a.name)
        if hit is None:
            raise InvalidProblem(f"{OWNER}: {a.name!r} is not an action or decision of this field")
        return hit

    def __repr__(self) -> str:
        p = self.params
        return f"<GapFieldProblem {p.layout}, {len(self.gaps)} gaps, {len(self.positions)} nodes>"
