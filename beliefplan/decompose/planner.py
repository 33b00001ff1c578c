"""The decomposed planner: subproblems solved by the planner we have, composed along the roadmap.

:func:`plan_decomposed` (``beliefplan.plan(problem, decompose=True)``) plans a
problem that declares a product of independent factors
(:class:`~beliefplan.decompose.Factors`).  At a pose and belief it

1. picks sequences of the live factors: with a verified series structure
   (:func:`~beliefplan.decompose.check_series`) the factors ahead in their
   order; otherwise a route-level search, the ``routes`` shortest routes of
   the optimistic roadmap (every live passage open), each route's passages in
   the order it meets them, and all of them after one another;
2. values each sequence by its composed policy
   (:mod:`beliefplan.decompose.compose`): one exact expectimin search per
   factor, the stages sharing their searches across sequences and re-plans;
3. takes the first step of the cheapest.

The plan it returns is made as it is reached (:class:`~beliefplan.decompose.LazyPlan`):
after each observation, the branch's sub-plan is made by planning again from
the new belief, and kept only if it costs less than following the composed
policy on; so every node's ``expected_cost`` is the exact value of a plan the
problem can follow from there, an upper bound on the optimum, and the plan
as executed costs no more (``docs/decomposition.md`` has the proof).
``plan.bound`` is 0 where the decomposition is exact (a verified series) and
otherwise ``expected_cost`` minus a lower bound on the optimum, the
hindsight value (:mod:`beliefplan.decompose.bounds`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

from ..errors import InvalidProblem
from ..expectimin import PlannerOptions
from ..interfaces import Belief, Pose, Problem
from ..plans.nodes import DecisionNode, LeafNode, PlanNode, PlanStats
from ..validation import check_number
from .bounds import hindsight_bound, roads_of
from .compose import NEXT, Composer, End, Stage, put_back
from .factors import Factors, check_series, factors_of
from .lazy import LazyBranch, LazyPlan

__all__ = ["DecomposeOptions", "DecomposeStats", "plan_decomposed"]

#: A re-plan replaces the composed continuation only when it is cheaper by more than this (relative).
SWITCH_TOL = 1e-12


@dataclass(frozen=True)
class DecomposeOptions:
    """Options of :func:`plan_decomposed` (see there)."""

    routes: int = 4
    max_sequence: int = 16
    reorder: int = 3
    bound_budget: int = 512
    check_model: bool = True

    def __post_init__(self) -> None:
        check_number("routes", self.routes, ge=1, le=64, integer=True)
        check_number("reorder", self.reorder, ge=0, le=64, integer=True)
        check_number("max_sequence", self.max_sequence, ge=1, le=10_000, integer=True)
        check_number("bound_budget", self.bound_budget, ge=1, integer=True)


@dataclass
class DecomposeStats(PlanStats):
    """What a decomposed plan did, so far (nodes are made as they are reached, and these grow with them).

    Attributes
    ----------
    decisions : int
        Nodes made (each one a planning from its pose and belief).
    replans_kept : int
        Nodes where planning again beat following the composed policy on.
    first_decision_seconds : float
        Time of the root's decision (also ``seconds``).
    replan_seconds_max, replan_seconds_total : float
        The longest and the total time of the later decisions.
    stages : int
        Subproblem searches built (one per factor, belief and continuation).
    sequences : int
        Sequences of factors valued.
    series : bool
        The series structure was declared and verified: the decomposition is exact.
    bound_exact : bool
        The root's hindsight bound was computed in full (else it is a weaker lower bound).
    hindsight : float
        That lower bound on the optimum.
    """

    decisions: int = 0
    replans_kept: int = 0
    first_decision_seconds: float = 0.0
    replan_seconds_max: float = 0.0
    replan_seconds_total: float = 0.0
    stages: int = 0
    sequences: int = 0
    series: bool = False
    bound_exact: bool = False
    hindsight: float = math.nan
    decision_seconds: list[float] = field(default_factory=list, repr=False)


class _Cont(NamedTuple):
    """A composed continuation: the stage it is in and the stage's plan node at the current state."""

    stage: Stage | End
    node: PlanNode

    @property
    def value(self) -> float:
        return float(self.node.expected_cost)


class _Planner:
    def __init__(self, problem: Problem, f: Factors, opts: DecomposeOptions) -> None:
        self.problem, self.f, self.opts = problem, f, opts
        sub = PlannerOptions(horizon=f.steps, check_model=opts.check_model)
        self.composer = Composer(problem, f, sub)
        self.stats = DecomposeStats()
        self.series = f.series is not None and check_series(f) is None
        self.stats.series = self.series
        self.order = {i: k for k, (i, _) in enumerate(f.series or ())}

    # ------------------------------------------------------------ sequences
    def _route(self, pose: Pose, opened: frozenset[int]) -> list[int] | None:
        """The live passages, in order, of the shortest route from ``pose`` with ``opened`` passable.

        ``None`` when there is no route.
        """
        roads = roads_of(self.f)
        k = roads.index[pose]
        if not math.isfinite(roads.to_goal(opened)[0][k]):
            return None
        return roads.route_passages(opened, k)

    def sequences(self, pose: Pose, belief: Belief) -> list[tuple[int, ...]]:
        """The candidate sequences of live factors at ``(pose, belief)``.

        In a verified series: the live factors ahead, in order.  Otherwise a
        route-level search on the optimistic roadmap (every live passage
        open): its shortest route; for each passage on it, the shortest route
        with that passage closed (where to go if it is found blocked); then
        the shortest route avoiding every passage found so far, and so on, up
        to ``routes`` rounds.  The candidates are all their passages in that
        order, the same with each round's route first, and Weitzman's order
        (:meth:`_pandora`); :meth:`decide` improves each by local search.
        """
        live = frozenset(self.f.live(belief))
        if not live:
            return [()]
        if self.series:
            assert self.f.regions is not None and self.f.series is not None
            here = self.f.regions(pose)
            return [tuple(i for i, _ in self.f.series if i in live and self.order[i] >= here)]
        rounds: list[list[int]] = []
        closed: set[int] = set()
        for _ in range(self.opts.routes):
            main = self._route(pose, live - closed)
            if not main:
                break
            found = list(main)
            for q in main:
                alt = self._route(pose, live - closed - {q})
                found += [i for i in (alt or ()) if i not in found]
            rounds.append(found)
            closed |= set(found)
        every: list[int] = []
        for r in rounds:
            every += [i for i in r if i not in every]
        cap = self.opts.max_sequence
        out = [tuple(every[:cap])]
        for r in rounds[1:]:
            cand = tuple((r + [i for i in every if i not in r])[:cap])
            if cand not in out:
                out.append(cand)
        pandora = tuple(self._pandora(pose, belief, live)[:cap])
        if pandora and pandora not in out:
            out.append(pandora)
        return out

    def _pandora(self, pose: Pose, belief: Belief, live: frozenset[int]) -> list[int]:
        """The live factors whose passage could beat the way without any, by Weitzman's reservation value.

        Weitzman (1979), "Optimal search for the best alternative": boxes are
        opened in increasing order of :math:`r` with :math:`E[(r - X)^+] = c`;
        for a passage that is open with probability :math:`p`, making the
        route :math:`L` long, and a first step of cost :math:`c` (a look), that
        is :math:`r = L + c / p`.  Here :math:`L` is the optimistic route
        through the passage and :math:`c` its least first step from the pose.
        """
        f = self.f
        roads = roads_of(f)
        dist = roads.to_goal(live)[0]
        without = float(roads.to_goal(())[0][roads.index[pose]])
        keyed = []
        for i in live:
            p = f.pass_probability(belief, i)
            if p <= 0.0:
                continue
            best = math.inf
            for a, b, c in roads.passages.get(i, ()):
                best = min(best, f.travel(pose, roads.nodes[a]) + c + float(dist[b]))
            if best >= without:
                continue
            step = self._first_step(pose, belief, i)
            keyed.append((best + step / p, i))
        return [i for _, i in sorted(keyed)]

    def _first_step(self, pose: Pose, belief: Belief, i: int) -> float:
        """The least cost of an action touching factor ``i`` from ``pose``, less the travel to its mouth."""
        p, f = self.problem, self.f
        mine = frozenset((i,))
        acts = f.actions(belief, pose, i) if f.actions is not None else [
            a for a in p.actions(belief, pose) if f.touches(a) == mine]
        costs = [p.action_cost(belief, pose, a) for a in acts]
        if not costs:
            return 0.0
        roads = roads_of(f)
        ends = [roads.nodes[a] for a, _, _ in roads.passages.get(i, ())]
        base = min((f.travel(pose, s) for s in ends), default=0.0)
        return max(0.0, min(costs) - base)

    def value(self, seq: tuple[int, ...], pose: Pose, belief: Belief) -> _Cont:
        """The composed continuation of ``seq`` from ``(pose, belief)``."""
        head = self.composer.chain(seq, belief)
        self.stats.sequences += 1
        return _Cont(head, head.entry(pose))

    def decide(self, pose: Pose, belief: Belief) -> tuple[_Cont, tuple[int, ...]]:
        """The cheapest composed continuation from ``(pose, belief)``.

        Every candidate sequence is valued (:meth:`sequences`); the best is
        then improved by local search over its first ``reorder`` places:
        moving a factor to the front, or swapping two neighbours, while that
        lowers the value (in a verified series the order is the series').
        """
        best: _Cont | None = None
        best_seq: tuple[int, ...] = ()
        depth = 0 if self.series else self.opts.reorder
        for start in self.sequences(pose, belief):
            cont, seq = self._climb(start, pose, belief, depth)
            if best is None or cont.value < best.value:
                best, best_seq = cont, seq
        assert best is not None
        self.stats.stages = self.composer.stages_built
        return best, best_seq

    def _climb(self, seq: tuple[int, ...], pose: Pose, belief: Belief,
               depth: int) -> tuple[_Cont, tuple[int, ...]]:
        """Local search from ``seq``: a factor of the first ``depth + 1`` places moved to the front, two
        neighbours among the first ``depth`` swapped, while that lowers the value."""
        best = self.value(seq, pose, belief)
        improved = True
        while improved and depth:
            improved = False
            n = len(seq)
            moves = [(seq[m],) + seq[:m] + seq[m + 1:] for m in range(1, min(depth + 1, n))]
            moves += [seq[:j] + (seq[j + 1], seq[j]) + seq[j + 2:] for j in range(1, min(depth, n - 1))]
            for cand in moves:
                cont = self.value(cand, pose, belief)
                if cont.value < best.value - SWITCH_TOL * max(1.0, abs(best.value)):
                    best, seq, improved = cont, cand, True
                    break
        return best, seq

    # ------------------------------------------------------------ nodes
    def bound_at(self, pose: Pose, belief: Belief, value: float, *, root: bool = False) -> float:
        """0 in a verified series; else the value less a lower bound on the optimum (the hindsight value)."""
        if self.series:
            return 0.0
        if root:
            hb = hindsight_bound(self.f, belief, pose, budget=self.opts.bound_budget)
            self.stats.bound_exact, self.stats.hindsight = hb.exact, hb.value
            low = hb.value
        else:  # the optimistic distance: every live passage open (one shortest-path tree per live set)
            roads = roads_of(self.f)
            low = float(roads.to_goal(self.f.live(belief))[0][roads.index[pose]])
        return max(0.0, value - low)

    def node(self, pose: Pose, belief: Belief, incumbent: _Cont | None, *, root: bool = False) -> PlanNode:
        """The plan node at ``(pose, belief)``: planned again, or the incumbent continuation if cheaper."""
        t0 = time.perf_counter()
        fresh, _ = self.decide(pose, belief)
        cont = fresh
        if incumbent is not None:
            tol = SWITCH_TOL * max(1.0, abs(incumbent.value))
            if fresh.value < incumbent.value - tol:
                self.stats.replans_kept += 1
            else:
                cont = incumbent
        node = self.emit(cont, belief, root=root)
        dt = time.perf_counter() - t0
        st = self.stats
        st.decisions += 1
        st.decision_seconds.append(dt)
        if root:
            st.first_decision_seconds = st.seconds = dt
        else:
            st.replan_seconds_total += dt
            st.replan_seconds_max = max(st.replan_seconds_max, dt)
        st.nodes_expanded = self.composer.sub_stats.nodes_expanded
        st.memo_hits = self.composer.sub_stats.memo_hits
        st.bb_cutoffs = self.composer.sub_stats.bb_cutoffs
        st.actions_evaluated = self.composer.sub_stats.actions_evaluated
        st.leaves = self.composer.sub_stats.leaves
        return node

    def emit(self, cont: _Cont, belief: Belief, *, root: bool = False) -> PlanNode:
        """The problem's plan node for a composed continuation at the actual ``belief``."""
        stage, sn = cont
        while True:
            if isinstance(stage, End):
                assert isinstance(sn, LeafNode)
                bound = self.bound_at(sn.pose, belief, sn.expected_cost, root=root)
                return LeafNode(belief, sn.pose, 0, sn.expected_cost, sn.decision, "decided", bound)
            if isinstance(sn, LeafNode):
                if sn.decision is NEXT:
                    stage = stage.nxt
                    sn = stage.entry(sn.pose)
                    continue
                bound = self.bound_at(sn.pose, belief, sn.expected_cost, root=root)
                return LeafNode(belief, sn.pose, sn.horizon, sn.expected_cost, sn.decision, "decided", bound)
            assert isinstance(sn, DecisionNode)
            branches = []
            for br in sn.branches:
                child = br.node
                after = put_back(self.f, belief, child, stage.i)
                make = _Maker(self, child.pose, after, _Cont(stage, child))
                branches.append(LazyBranch(br.probability, br.label, br.condition, make, child.expected_cost,
                                           child.pose))
            bound = self.bound_at(sn.pose, belief, sn.expected_cost, root=root)
            return DecisionNode(belief, sn.pose, sn.horizon, sn.expected_cost, sn.action, sn.action_cost,
                                tuple(branches), bound)


class _Maker:
    """Makes a lazy branch's sub-plan by planning again at its state (a named callable, not a closure)."""

    __slots__ = ("planner", "pose", "belief", "cont")

    def __init__(self, planner: _Planner, pose: Pose, belief: Belief, cont: _Cont) -> None:
        self.planner, self.pose, self.belief, self.cont = planner, pose, belief, cont

    def __call__(self) -> PlanNode:
        return self.planner.node(self.pose, self.belief, self.cont)


def plan_decomposed(
    problem: Problem,
    *,
    horizon: int | None = None,
    belief: Belief | None = None,
    pose: Pose = None,
    routes: int = 4,
    max_sequence: int = 16,
    bound_budget: int = 512,
    check_model: bool = True,
) -> LazyPlan:
    """Plan a factored problem by decomposition (``beliefplan.plan(problem, decompose=True)``).

    Parameters
    ----------
    problem : Problem
        Declaring its factors as a capability (:class:`~beliefplan.decompose.Factors`).
    horizon : int, optional
        The decomposition has no horizon of its own: every factor takes at
        most :attr:`Factors.steps` steps.  A horizon smaller than the live
        factors times that is refused (it would cut plans the decomposition
        makes); ``None`` or a larger one is accepted.
    belief, pose : optional
        Plan from here instead of the problem's initial belief and pose.
    routes : int
        The route-level search's shortest optimistic routes (not in a series).
    max_sequence : int
        Most factors in one sequence.
    bound_budget : int
        Shortest-path computations of the root's hindsight bound.
    check_model : bool
        The subproblems' searches refuse outcomes and costs that cannot be right (as :func:`beliefplan.plan`).

    Returns
    -------
    LazyPlan
        Made as it is reached: the root now, every other node when an
        executor, a simulation or an evaluation reaches it.

    Raises
    ------
    InvalidProblem
        If the problem declares no factors, or ``horizon`` is too small.

    Notes
    -----
    ``expected_cost`` is the exact value of the composed policy at the root
    (exact to round-off in a verified series, where it is the optimum);
    following the lazy plan costs at most that (``docs/decomposition.md``):
    :func:`beliefplan.evaluate`, which makes every node, gives the plan's own
    value, which is at most ``expected_cost`` and at least the optimum.
    """
    f = factors_of(problem)
    if f is None:
        raise InvalidProblem(f"{problem!r} declares no factors (no Factors among its capabilities): "
                             "decompose=True needs a belief that is a product of independent factors")
    opts = DecomposeOptions(routes=routes, max_sequence=max_sequence, bound_budget=bound_budget,
                            check_model=bool(check_model))
    b0 = problem.initial_belief if belief is None else belief
    x0 = problem.initial_pose if pose is None else pose
    live = len(tuple(f.live(b0)))
    if horizon is not None:
        check_number("horizon", horizon, ge=0, integer=True)
        if horizon < live * f.steps:
            raise InvalidProblem(f"{problem.name}: decompose=True plans each of the {live} live factors with "
                                 f"up to {f.steps} steps; horizon {horizon} is smaller than {live * f.steps} "
                                 "(give None or at least that)")
    planner = _Planner(problem, f, opts)
    root = planner.node(x0, b0, None, root=True)
    return LazyPlan(root=root, expected_cost=float(root.expected_cost), bound=float(root.bound),
                    stats=planner.stats, options=opts, rewards=problem.rewards, problem_name=problem.name,
                    discount=problem.discount, notes=tuple(str(n) for n in problem.notes()))
