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
    outcomes are the bins of its fused width (:func:`beliefplan.fused_mean_cells`
    with the threshold :math:`W`, so :math:`P(w \\ge W)` is exact in every
    bin) further cut where Fig. 2 decides differently; after a crossing, or
    once Fig. 2 rules a gap out, the gap is done.
Bounds
    The hindsight value over the live gaps (:mod:`beliefplan.decompose.bounds`)
    is an admissible lower bound, martingale over the looks, for
    branch-and-bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from beliefplan import (
    Action,
    Belief,
    Condition,
    CostModel,
    Decision,
    InvalidProblem,
    Outcome,
    Pose,
    Problem,
    Reading,
    SensorModel,
    Step,
    ThresholdRule,
    fused_mean_cells,
    normal_bin_edges,
)
from beliefplan.conditions import as_reading
from beliefplan.measurement import merge_cuts

from .belief import FieldBelief, GapBelief

if TYPE_CHECKING:  # pragma: no cover
    from beliefplan.decompose import Factors
from .gaps import Gap
from .layouts import Sketch
from .params import OWNER, GapFieldParams

__all__ = ["GapFieldProblem", "DETOUR", "WIDTH", "JOINT_LIMIT"]

#: The final motion that avoids every uncertain gap.
DETOUR = Decision("detour")
#: The measured variable of a look's outcomes: the fused width of the gap (metres).
WIDTH = "d"
#: Most live gaps the joint-belief search is offered (beliefplan.plan refuses more without a budget):
#: measured on series fields of 4 gaps with 3 viewpoints each at about a minute (docs/gap-field.md).
JOINT_LIMIT = 4
#: Live gaps up to which the lower bound enumerates every combination of open and closed gaps.
_ENUMERATE = 10
#: Subtracted from the admissible bounds (relative): they hold to rounding, not exactly.
_BOUND_SLACK = 1e-9
#: A look that removes less than this share of the width's variance is uninformative.
_INFORMATIVE = 1e-12
#: Fig. 2's cuts are not made where the readings beyond them are less likely than this.
_NEGLIGIBLE = 1e-9


class _Sensor(SensorModel):
    def __init__(self, problem: GapFieldProblem) -> None:
        self.problem = problem

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        return self.problem.predict(belief, action)  # type: ignore[arg-type]


class _Costs(CostModel):
    def __init__(self, problem: GapFieldProblem) -> None:
        self.problem = problem
        p = problem
        finite = p.dist[np.isfinite(p.dist)]
        span = float(finite.max()) if finite.size else 0.0
        longest = max((g.sketch.pass_length for g in p.gaps), default=0.0)
        self.action_cost_range = (0.0, (span + longest) * p.tpm + p.params.observation_time)
        self.decision_cost_range = (0.0, (2 * span + longest) * p.tpm)

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        return self.problem.cost_of(belief, pose, action)  # type: ignore[arg-type]

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        return self.problem.cost_of_decision(belief, pose, decision)  # type: ignore[arg-type]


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

    def __init__(self, params: GapFieldParams, sketch: Sketch, gaps: Sequence[Gap]) -> None:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        self.params = params
        self.sketch = sketch
        self.gaps = tuple(gaps)
        self.tpm = params.time_per_meter
        self.W = params.robot_width
        self.rule = ThresholdRule(params.delta)
        pos = np.asarray(sketch.positions, dtype=float)
        self.positions = pos
        n = len(pos)
        sketch.edges = sorted({(min(e), max(e)) for e in sketch.edges if e[0] != e[1]})
        u = np.array([e[0] for e in sketch.edges], dtype=int)
        v = np.array([e[1] for e in sketch.edges], dtype=int)
        w = np.linalg.norm(pos[u] - pos[v], axis=1) if len(u) else np.zeros(0)
        m = coo_matrix((np.maximum(w, 1e-12), (u, v)), shape=(n, n)).tocsr()
        self.dist, self.predecessors = dijkstra(m, directed=False, return_predecessors=True)
        if not np.isfinite(self.dist[sketch.start, sketch.goal]):
            raise InvalidProblem(f"{OWNER}: the goal cannot be reached from the start on the certain roadmap")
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
        self._std_edges = normal_bin_edges(params.bins)[1:-1]
        from scipy.special import ndtri

        self._z_delta = float(ndtri(params.delta))  # < 0: P(w >= W) = delta at mean W + sd * z_delta
        self._lb_cache: dict[tuple[int, ...], tuple[np.ndarray, list[tuple[int, ...]]]] = {}
        self._look_cache: dict[Any, list[tuple[float, GapBelief, Condition, str]]] = {}
        prior = FieldBelief([self.settle(GapBelief([(h.label, h.weight, h.mean, h.var)
                                                    for h in g.hypotheses])) for g in self.gaps])
        super().__init__(initial_belief=prior, initial_pose=int(sketch.start), sensor=_Sensor(self),
                         costs=_Costs(self), name="gap-field")
        #: Enough steps that the horizon never binds: every live gap's looks and one crossing.
        self.default_horizon = len(prior.live) * (params.looks + 1)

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

    def _g(self, belief: FieldBelief, i: int) -> GapBelief:
        return belief.gaps[i]

    def passable_now(self, belief: FieldBelief, i: int) -> bool:
        """Fig. 2 (a): gap ``i`` may be passed, :math:`P(w \\ge W) \\ge 1 - \\delta`."""
        part = belief.gaps[i]
        return part.live and part.p_wide(self.W) >= 1.0 - self.params.delta

    def _lookable(self, belief: FieldBelief, i: int) -> bool:
        part = belief.gaps[i]
        return part.live and part.looks < self.params.looks and not self.passable_now(belief, i)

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
        if self.params.looks >= 2:
            return ("a look after the first at the same gap is predicted from the bin's representative "
                    "posterior: exact for one look, an approximation for more (docs/gap-field.md)",)
        return ()

    # ---------------------------------------------------------------- costs
    def travel(self, x: Pose, y: Pose) -> float:
        """Time from pose ``x`` to pose ``y`` on the certain roadmap."""
        return float(self.dist[x, y]) * self.tpm  # type: ignore[index]

    def crossing(self, i: int, j: int) -> tuple[int, int, float, float]:
        """Gap ``i``'s crossing ``j``: its start and far mouth, and the times through and back (s)."""
        _, start, end = self._crosses[i][j]
        g = self.gaps[i].sketch
        return start, end, g.pass_length * self.tpm, g.blocked_length * self.tpm

    def cost_of(self, b: FieldBelief, x: Pose, a: Action) -> float:
        """:math:`C_m + C_v`: drive to the viewpoint and look, or drive to the mouth and cross.

        A crossing's cost is its expectation: through (``pass_length``) with
        :math:`P(w \\ge W)`, to the gap and back (``blocked_length``) otherwise.
        """
        kind, i, j = self._parse(a)
        if kind == "look":
            return self.travel(x, a.target) + self.params.observation_time
        if kind == "cross":
            start, _, through, back = self.crossing(i, j)
            p = self._p_open(b, i)
            return self.travel(x, start) + (p * through + (1.0 - p) * back)
        raise InvalidProblem(f"{OWNER}: {a.name!r} is not an action of this field")

    def _p_open(self, b: FieldBelief, i: int) -> float:
        return min(max(b.gaps[i].p_wide(self.W), 0.0), 1.0)

    def cost_of_decision(self, b: FieldBelief, x: Pose, d: Decision) -> float:
        """Detour: the certain roadmap to the goal.  Pass: the crossing, then the certain roadmap.

        Computed in the order the planner sums a crossing's outcomes, so that
        a pass and a crossing followed by the detour cost the same to the bit.
        """
        goal = self.sketch.goal
        if d.name == DETOUR.name:
            return self.travel(x, goal)
        kind, i, j = self._parse(d)
        if kind != "pass":
            raise InvalidProblem(f"{OWNER}: {d.name!r} is not a decision of this field")
        cross = self._crosses[i][j][0]
        start, end, _, _ = self.crossing(i, j)
        p = self._p_open(b, i)
        c = self.cost_of(b, x, cross)
        total = 0.0
        if p > 0.0:
            total += p * self.travel(end, goal)
        if p < 1.0:
            total += (1.0 - p) * self.travel(start, goal)
        return c + total

    def _parse(self, a: Action) -> tuple[str, int, int]:
        hit = self._by_name.get(a.name)
        if hit is None:
            raise InvalidProblem(f"{OWNER}: {a.name!r} is not an action or decision of this field")
        return hit

    # ---------------------------------------------------------------- outcomes
    def predict(self, b: FieldBelief, a: Action, extra: dict[Any, tuple[float, ...]] | None = None
                ) -> list[Outcome]:
        """The outcomes of a look (per hypothesis, the fused width's bins) or a crossing (open, blocked)."""
        kind, i, j = self._parse(a)
        part = b.gaps[i]
        if part.done:
            raise InvalidProblem(f"{OWNER}: {a.name!r} acts on gap {self.gaps[i].name}, which is done")
        if kind == "cross":
            start, end, _, _ = self.crossing(i, j)
            p = self._p_open(b, i)
            out = []
            if p > 0.0:
                out.append(Outcome(p, b.replace(i, GapBelief.finished("passed")), end, "open",
                                   Condition(observation=("open",))))
            if p < 1.0:
                out.append(Outcome(1.0 - p, b.replace(i, GapBelief.finished("blocked")), start, "blocked",
                                   Condition(observation=("blocked",))))
            return out
        if kind != "look":
            raise InvalidProblem(f"{OWNER}: {a.name!r} is a decision, not an action")
        v = int(a.target)
        key = (i, part.key, v)
        cells = self._look_cache.get(key) if extra is None else None
        if cells is None:
            cells = self._look_cells(part, i, v, extra)
            if extra is None:
                if len(self._look_cache) > 200_000:
                    self._look_cache.clear()
                self._look_cache[key] = cells
        return [Outcome(pr, b.replace(i, post), v, tag, cond) for pr, post, cond, tag in cells]

    def _look_cells(self, part: GapBelief, i: int, v: int, extra: dict[Any, tuple[float, ...]] | None
                    ) -> list[tuple[float, GapBelief, Condition, str]]:
        """A look's outcomes ``(probability, posterior, condition, label)``, one per distinct posterior."""
        noise = self.gaps[i].noise_at(v)
        names = self.gaps[i].hypotheses
        groups: dict[Any, list[tuple[float, GapBelief, Condition, str]]] = {}
        for label, weight, mean, var in part.hypotheses:
            if weight <= 0.0:
                continue
            h = next(n for n, hyp in enumerate(names) if hyp.label == label)
            cuts = None if extra is None else extra.get(Condition.interval(WIDTH, hypothesis=label).discrete)
            cells = self._cells(mean, var, float(noise[h]), part.looks + 1, label, cuts)
            for k, (prob, post, cond, tag) in enumerate(cells):
                if prob * weight > 0.0:  # cut for a plan (extra): every cell its own outcome
                    key = (label, post.key) if extra is None else (label, k)
                    groups.setdefault(key, []).append((prob * weight, post, cond, tag))
        out = []
        for g in groups.values():
            if len(g) == 1:
                out.append(g[0])
                continue
            cond = g[0][2]
            for c in g[1:]:
                cond = cond.union(c[2])
            out.append((sum(c[0] for c in g), g[0][1], cond, "|".join(c[3] for c in g)))
        return out

    def _cells(self, mean: float, var: float, R: float, looks: int, label: str | None,
               extra: Sequence[float] | None) -> list[tuple[float, GapBelief, Condition, str]]:
        """One hypothesis's look: cells of the fused width, exact in :math:`P(w \\ge W)`, and posteriors."""
        post_var = 1.0 / (1.0 / var + 1.0 / R)
        moved = var - post_var
        prefix = f"{label} " if label else ""
        if not moved > _INFORMATIVE * var:
            part = self.settle(GapBelief([(label, 1.0, mean, var)], looks))
            cond = Condition.interval(WIDTH, hypothesis=label, unit="m")
            return [(1.0, part, cond, f"{prefix}d~{mean:.4f}")]
        spread, s0, s1 = math.sqrt(moved), math.sqrt(var), math.sqrt(post_var)
        edges = mean + spread * self._std_edges
        decide = [c for c in (self.W + s1 * self._z_delta, self.W - s1 * self._z_delta)
                  if _NEGLIGIBLE <= 0.5 * math.erfc((mean - c) / (spread * math.sqrt(2.0)))
                  <= 1 - _NEGLIGIBLE]
        points = merge_cuts(edges, decide)
        if extra:
            points = merge_cuts(points, extra)
        probs, reps = fused_mean_cells(mean, s0, s1, points, threshold=self.W)
        ends = (-math.inf, *points.tolist(), math.inf)
        tags = [f"{prefix}d~{m:.4f}" for m in reps.tolist()]
        if len(set(tags)) < len(tags):  # far from W the cells' representatives agree to 4 digits
            tags = [f"{t} [{k + 1}/{len(tags)}]" for k, t in enumerate(tags)]
        out = []
        for k, (pr, m) in enumerate(zip(probs.tolist(), reps.tolist())):
            part = self.settle(GapBelief([(label, 1.0, m, post_var)], looks))
            cond = Condition.interval(WIDTH, ends[k], ends[k + 1], hypothesis=label, unit="m")
            out.append((pr, part, cond, tags[k]))
        return out

    def outcomes_cut(self, belief: Belief, pose: Pose, action: Action,
                     cuts: dict[Any, tuple[float, ...]]) -> Sequence[Outcome] | None:
        """A look's outcomes with each report's cells also cut at ``cuts`` (a plan made for another field)."""
        kind, _, _ = self._parse(action)
        if kind != "look":
            return None
        return self.predict(belief, action, dict(cuts))  # type: ignore[arg-type]

    # ---------------------------------------------------------------- bounds
    def _bound_table(self, live: tuple[int, ...]) -> tuple[np.ndarray, list[tuple[int, ...]]]:
        """Distances to the goal for every subset of the live gaps taken as open (cached per live set)."""
        hit = self._lb_cache.get(live)
        if hit is None:
            from itertools import product

            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import dijkstra

            pos, n = self.positions, len(self.positions)
            eu = [e[0] for e in self.sketch.edges] + [e[1] for e in self.sketch.edges]
            ev = [e[1] for e in self.sketch.edges] + [e[0] for e in self.sketch.edges]
            ew = list(np.linalg.norm(pos[eu] - pos[ev], axis=1)) if eu else []
            rows = []
            subsets = []
            for bits in product((0, 1), repeat=len(live)):
                su, sv, sw = list(eu), list(ev), list(ew)
                for i, bit in zip(live, bits):
                    if bit:
                        for _, s, e in self._crosses[i]:
                            su.append(s)
                            sv.append(e)
                            sw.append(self.gaps[i].sketch.pass_length)
                # distances *to* the goal: Dijkstra from the goal on the reversed graph
                m = coo_matrix((np.maximum(sw, 1e-12), (sv, su)), shape=(n, n)).tocsr()
                rows.append(dijkstra(m, directed=True, indices=self.sketch.goal))
                subsets.append(bits)
            hit = (np.array(rows) * self.tpm, subsets)
            if len(self._lb_cache) > 4096:
                self._lb_cache.clear()
            self._lb_cache[live] = hit
        return hit

    def hindsight(self, belief: Belief, pose: Pose) -> float:
        """:math:`E[d_\\omega(x, goal)]` over the live gaps open or closed independently (the others closed).

        Every plan costs at least this from ``(pose, belief)``: in any world it
        drives a path to the goal through open gaps, and a look's cells keep
        :math:`P(w \\ge W)` exact, so the value is a martingale over looks
        (``docs/gap-field.md``).  Exact for up to 10 live gaps; beyond, the
        optimistic distance (every live gap open), also a lower bound.
        """
        b: FieldBelief = belief  # type: ignore[assignment]
        live = b.live
        if len(live) > _ENUMERATE:
            return float(self._optimistic(live)[pose])  # type: ignore[index]
        table, subsets = self._bound_table(live)
        ps = np.array([self._p_open(b, i) for i in live])
        weights = np.array([float(np.prod(np.where(np.array(bits, dtype=bool), ps, 1.0 - ps)))
                            for bits in subsets]) if live else np.ones(1)
        col = table[:, pose]  # type: ignore[index]
        return float(weights @ np.where(np.isfinite(col), col, 0.0))

    @cached_property
    def _optimistic_cache(self) -> dict[tuple[int, ...], np.ndarray]:
        return {}

    def _optimistic(self, live: tuple[int, ...]) -> np.ndarray:
        hit = self._optimistic_cache.get(live)
        if hit is None:
            from scipy.sparse import coo_matrix
            from scipy.sparse.csgraph import dijkstra

            pos, n = self.positions, len(self.positions)
            su = [e[0] for e in self.sketch.edges] + [e[1] for e in self.sketch.edges]
            sv = [e[1] for e in self.sketch.edges] + [e[0] for e in self.sketch.edges]
            sw = list(np.linalg.norm(pos[su] - pos[sv], axis=1)) if su else []
            for i in live:
                for _, s, e in self._crosses[i]:
                    su.append(s)
                    sv.append(e)
                    sw.append(self.gaps[i].sketch.pass_length)
            m = coo_matrix((np.maximum(sw, 1e-12), (sv, su)), shape=(n, n)).tocsr()
            hit = dijkstra(m, directed=True, indices=self.sketch.goal) * self.tpm
            self._optimistic_cache[live] = hit
        return hit

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        """The hindsight value (:meth:`hindsight`), admissible for branch-and-bound."""
        lb = self.hindsight(belief, pose)
        return lb - _BOUND_SLACK * max(1.0, abs(lb))

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """A look: its cost and the hindsight value at the viewpoint (a martingale over its outcomes).

        A crossing: its cost and the hindsight values where it may end.
        """
        b: FieldBelief = belief  # type: ignore[assignment]
        kind, i, j = self._parse(action)
        c = self.cost_of(b, pose, action)
        if kind == "look":
            lb = c + self.hindsight(b, action.target)
        else:
            start, end, _, _ = self.crossing(i, j)
            p = self._p_open(b, i)
            lb = c + p * self.hindsight(b.replace(i, GapBelief.finished("passed")), end) \
                + (1.0 - p) * self.hindsight(b.replace(i, GapBelief.finished("blocked")), start)
        return lb - _BOUND_SLACK * max(1.0, abs(lb))

    # ---------------------------------------------------------------- factors
    def factors(self) -> Factors:
        """The declaration that the belief is the product of the gaps' factors.

        A :class:`beliefplan.decompose.Factors`.

        A look or a crossing of gap ``i`` touches factor ``i`` only; the
        detour none; a pass is a crossing and the detour.  The roadmap holds
        the certain edges both ways and each gap's crossing as a passage;
        a series field also declares its cut nodes and rooms.
        """
        return self._factors

    @cached_property
    def _factors(self) -> Factors:
        import networkx as nx

        from beliefplan.decompose import Crossing, Factors

        g = nx.DiGraph()
        pos = self.positions
        g.add_nodes_from(range(len(pos)))
        for u, v in self.sketch.edges:
            c = float(np.linalg.norm(pos[u] - pos[v])) * self.tpm
            g.add_edge(u, v, cost=c)
            g.add_edge(v, u, cost=c)
        for i, gap in enumerate(self.gaps):
            for _, s, e in self._crosses[i]:
                g.add_edge(s, e, cost=gap.sketch.pass_length * self.tpm, factor=i)
        crossings: dict[str, Crossing] = {}
        for i, gap in enumerate(self.gaps):
            for act, s, e in self._crosses[i]:
                least = min(gap.sketch.pass_length, gap.sketch.blocked_length) * self.tpm
                crossings[act.name] = Crossing(i, s, (e, s), least)

        def touches(a: Action) -> frozenset[int]:
            hit = self._by_name.get(a.name)
            return frozenset() if hit is None else frozenset((hit[1],))

        series = regions = poses = None
        if self.sketch.cuts is not None and self.sketch.regions is not None:
            series = tuple((i, int(c)) for i, c in enumerate(self.sketch.cuts))
            table = list(self.sketch.regions)
            regions = table.__getitem__

            def poses(i: int) -> set[Pose]:
                return {a.target for a in self._looks[i]} | {s for _, s, _ in self._crosses[i]}

        return Factors(
            names=tuple(gap.name for gap in self.gaps),
            part=lambda b, i: b.gaps[i],  # type: ignore[attr-defined]
            replace=lambda b, i, part: b.replace(i, part),  # type: ignore[attr-defined]
            live=lambda b: b.live,  # type: ignore[attr-defined]
            touches=touches,
            crossing=lambda a: crossings.get(a.name),
            pass_probability=lambda b, i: self._p_open(b, i),  # type: ignore[arg-type]
            passable=self.is_open,
            travel=self.travel,
            roadmap=g,
            goal=int(self.sketch.goal),
            steps=self.params.looks + 1,
            series=series,
            regions=regions,
            poses=poses,
            actions=lambda b, x, i: self.gap_actions(b, i) if b.gaps[i].live else [],  # type: ignore[attr-defined]
            joint_limit=JOINT_LIMIT,
        )

    # ---------------------------------------------------------------- simulation
    def sample_world(self, rng: np.random.Generator) -> tuple[tuple[int, float], ...]:
        """Per gap its true correspondence hypothesis and width, drawn from its prior."""
        world = []
        for g in self.gaps:
            w = np.array([h.weight for h in g.hypotheses])
            k = int(rng.choice(w.size, p=w / w.sum()))
            h = g.hypotheses[k]
            world.append((k, float(rng.normal(h.mean, math.sqrt(h.var)))))
        return tuple(world)

    def is_open(self, world: Any, i: int) -> bool:
        """Whether gap ``i`` is truly wide enough in ``world``."""
        return bool(world[i][1] >= self.W)

    def step(self, world: Any, belief: Belief | None, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        """A look measures the true width with the viewpoint's noise; a crossing passes or is turned back.

        The look's reading is the true hypothesis (the viewpoints resolve the
        correspondences, Figs. 9-10) and the fused width: the posterior mean
        under the plan's belief at the node, the scale of the outcomes' intervals.
        """
        if belief is None:
            raise InvalidProblem(f"{OWNER}: simulating {action.name!r} needs the plan's belief at the node "
                                 "(a plan read from JSON has none)")
        b: FieldBelief = belief  # type: ignore[assignment]
        kind, i, j = self._parse(action)
        k, width = world[i]
        if kind == "cross":
            start, end, through, back = self.crossing(i, j)
            ok = width >= self.W
            cost = self.travel(pose, start) + (through if ok else back)
            label = "open" if ok else "blocked"
            return Step(label, cost, world, (f"{self.gaps[i].name} {label}",), Reading(name=label))
        label = self.gaps[i].hypotheses[k].label
        R = float(self.gaps[i].noise_at(int(action.target))[k])
        z = width + float(rng.normal(0.0, math.sqrt(R)))
        reading = self.fused_reading(b, i, label, R, z)
        return Step(f"{label or ''} d~{reading.value:.4f}".strip(), self.cost_of(b, pose, action), world,
                    reading=reading)

    def fused_reading(self, b: FieldBelief, i: int, label: str | None, R: float, z: float) -> Reading:
        """The reading of a measured width ``z`` (noise ``R``) under hypothesis ``label``: its fused mean."""
        for lab, _, mean, var in b.gaps[i].hypotheses:
            if lab == label:
                post = 1.0 / (1.0 / var + 1.0 / R)
                return Reading(name=label, value=post * (mean / var + z / R))
        raise InvalidProblem(f"{OWNER}: the belief about gap {self.gaps[i].name} holds no hypothesis "
                             f"{label!r}")

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """A look's measured width (a number, or ``(hypothesis, width)``) as its fused reading; else as given.

        A :class:`~beliefplan.Reading` is taken as it is (its value already the
        fused width); a crossing's measurement is ``"open"`` or ``"blocked"``.
        """
        kind, i, _ = self._parse(action)
        if kind == "look" and belief is not None and not isinstance(measurement, Reading):
            m = measurement
            label = None
            if isinstance(m, tuple) and len(m) == 2 and isinstance(m[0], str):
                label, m = m
            if isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m):
                g = self.gaps[i]
                k = next((n for n, h in enumerate(g.hypotheses) if h.label == label), None)
                if k is None:
                    raise InvalidProblem(f"{OWNER}: gap {g.name} has no hypothesis {label!r}")
                noise = float(g.noise_at(int(action.target))[k])
                return self.fused_reading(belief, i, label, noise, float(m))
        return as_reading(measurement)

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Detour: the certain roadmap.  Pass: through if truly wide enough, else back from the mouth."""
        goal = self.sketch.goal
        if decision.name == DETOUR.name:
            return self.travel(pose, goal)
        kind, i, j = self._parse(decision)
        start, end, through, back = self.crossing(i, j)
        if world[i][1] >= self.W:
            return self.travel(pose, start) + through + self.travel(end, goal)
        return self.travel(pose, start) + back + self.travel(start, goal)

    # ---------------------------------------------------------------- pictures
    def plot_plan(self, plan: Any, path: str) -> None:
        """The field, the roadmap, the gaps with their beliefs, and the plan's likeliest route and looks."""
        from .plots import plot_field

        plot_field(self, path, plan=plan)

    def __repr__(self) -> str:
        p = self.params
        return f"<GapFieldProblem {p.layout}, {len(self.gaps)} gaps, {len(self.positions)} nodes>"
