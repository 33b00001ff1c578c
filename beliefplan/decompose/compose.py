"""One factor at a time: the subproblems and their composition along a sequence of factors.

The *composed policy* of a sequence of factors :math:`(f_1, \\dots, f_k)`
handles them one after the other.  At stage :math:`j` it plays the optimal
plan of the subproblem of :math:`f_j` alone: the problem's actions that
touch :math:`f_j` only (looks, its crossing) and one more decision,
*next*, which hands over to stage :math:`j + 1` from wherever the robot is.
Its cost from pose :math:`y` is the composed value of the rest,

.. math::

    W_{k+1}(y) = \\min_{d \\text{ touching no factor}} C_d(y), \\qquad
    W_j(y) = V_{f_j}\\big(y;\\ \\text{next} \\mapsto W_{j+1}\\big),

each :math:`V_{f_j}` an exact expectimin search of eq. 3 by the planner we
have (:class:`beliefplan.expectimin.Search`, with its memoization and
branch-and-bound).  :math:`W_1(x)` is the exact expected cost of a plan the
problem can follow, so it bounds the optimum from above; adding a factor to
the sequence never raises it (the subproblem may hand over at once).

Because a factor's actions depend on the pose and on that factor only (the
contract of :class:`~beliefplan.decompose.Factors`), each stage searches over
a *canonical* joint belief -- the factor's own part over the problem's
initial belief -- so its memo is shared by every state that meets it; the
states of the real plan put the factor's part back into the actual belief
(:attr:`Factors.replace`).

Bounds for branch-and-bound inside a stage: the continuation :math:`W` is
1-Lipschitz in the travel cost (any plan from :math:`y` can drive to
:math:`z` first), so a stage's value from :math:`y` is at least
:math:`\\min(W(y), \\min_{\\text{passages } s \\to e} [\\mathrm{travel}(y, s) +
\\min(W(s), W(e))])`; an action's is its cost plus that bound where it ends.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from typing import Any, NamedTuple

from ..expectimin import PlannerOptions, Search, check_cost, check_outcomes
from ..interfaces import Action, Belief, CostModel, Decision, Pose, Problem, SearchHints
from ..plans.nodes import Branch, DecisionNode, LeafNode, PlanNode, PlanStats
from .factors import Factors

__all__ = ["NEXT", "Stage", "End", "Composer"]

#: The subproblems' extra decision: hand over to the next stage from here.
NEXT = Decision("<next stage>")


class End:
    """After the last stage: the best decision that touches no factor (the detour, say)."""

    key: Hashable = ("end",)

    def __init__(self, composer: Composer) -> None:
        self.c = composer
        self._leaves: dict[Pose, LeafNode] = {}

    def entry(self, pose: Pose) -> LeafNode:
        hit = self._leaves.get(pose)
        if hit is None:
            p, b = self.c.problem, self.c.problem.initial_belief
            final = p.final_decision(b, pose)
            options = [final] if final is not None else [
                d for d in p.decisions(b, pose) if not self.c.factors.touches(d)]
            if not options:
                raise _no_end(self.c.problem, pose)
            best, cost = None, math.inf
            for d in options:
                c = p.decision_cost(b, pose, d)
                if c < cost:
                    best, cost = d, c
            hit = self._leaves[pose] = LeafNode(b, pose, 0, float(cost), best, "decided")
        return hit

    def value(self, pose: Pose) -> float:
        return self.entry(pose).expected_cost


def _no_end(problem: Problem, pose: Pose) -> Exception:
    from ..errors import InvalidProblem

    return InvalidProblem(f"{problem!r}: at pose {pose!r} no decision touches no factor; a factored problem "
                          "needs one everywhere (the way to the goal that avoids every passage)")


class _SubCosts(CostModel):
    """The real problem's costs, and :data:`NEXT`'s: the continuation's value (no declared ranges)."""

    def __init__(self, real: Problem, nxt: Stage | End) -> None:
        self.real, self.nxt = real, nxt

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        return self.real.action_cost(belief, pose, action)

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        if decision is NEXT:
            return self.nxt.value(pose)
        return self.real.decision_cost(belief, pose, decision)


class _SubHints(SearchHints):
    """Bounds inside a stage: the continuation is 1-Lipschitz in the travel cost (module docstring)."""

    def __init__(self, sub: _Subproblem) -> None:
        self.sub = sub
        self._bounds: dict[Pose, float] = {}

    def value_bounds(self, belief: Belief, pose: Pose, horizon: int) -> tuple[float, float]:
        return (-math.inf, math.inf)

    def _bound(self, pose: Pose) -> float:
        hit = self._bounds.get(pose)
        if hit is None:
            f, nxt = self.sub.c.factors, self.sub.nxt
            hit = nxt.value(pose)
            for s, e in self.sub.passages:
                hit = min(hit, f.travel(pose, s) + min(nxt.value(s), nxt.value(e)))
            hit -= 1e-9 * max(1.0, abs(hit))
            self._bounds[pose] = hit
        return hit

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        sub = self.sub
        if sub.i not in sub.c.factors.live(belief):
            return sub.nxt.value(pose) - 1e-9 * max(1.0, abs(sub.nxt.value(pose)))
        return self._bound(pose)

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        sub = self.sub
        cost = sub.real.action_cost(belief, pose, action)
        cross = sub.c.factors.crossing(action)
        if cross is not None:
            rest = min(sub.nxt.value(q) for q in cross.landings)
            return cost + rest - 1e-9 * max(1.0, abs(cost + rest))
        return cost + self._bound(action.target)


class _Subproblem(Problem):
    """Factor ``i`` alone, handing over to ``nxt`` (a :class:`Stage` or :class:`End`) by :data:`NEXT`.

    The real problem's sensor; its costs with :data:`NEXT`'s (:class:`_SubCosts`); the bounds of
    :class:`_SubHints`.
    """

    def __init__(self, composer: Composer, i: int, nxt: Stage | End, belief: Belief) -> None:
        p = composer.problem
        self.c, self.i, self.nxt, self.real = composer, i, nxt, p
        self.passages = composer.passages(i)
        super().__init__(initial_belief=belief, initial_pose=p.initial_pose, sensor=p.sensor,
                         costs=_SubCosts(p, nxt), capabilities=(_SubHints(self),),
                         name=f"{p.name}/{composer.factors.names[i]}")

    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        f = self.c.factors
        if f.actions is not None:
            return f.actions(belief, pose, self.i)
        mine = frozenset((self.i,))
        return [a for a in self.real.actions(belief, pose) if f.touches(a) == mine]

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        return (NEXT,)

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        return self.real.final_decision(belief, pose)


class _After(NamedTuple):
    """What follows an action in a stage, wherever it was taken from: its expected value and branches."""

    value: float
    branches: tuple[Branch, ...]


class Stage:
    r"""One factor's subproblem with its continuation: a search whose memo holds the stage's plan nodes.

    The stage's value from any pose :math:`y` is :math:`\min(W(y), \min_a [c(y, a) + A_a])`, where
    :math:`A_a`, what follows action :math:`a` (its outcomes' values), does not depend on where
    :math:`a` was taken from (the contract of :class:`~beliefplan.decompose.Factors`): it is
    computed once per action, by the search, and every entry pose reuses it.
    """

    def __init__(self, composer: Composer, i: int, part_key: Hashable, belief: Belief,
                 nxt: Stage | End) -> None:
        self.c, self.i, self.nxt = composer, i, nxt
        self.key: Hashable = (i, part_key, nxt.key)
        self.belief = belief
        self.sub = _Subproblem(composer, i, nxt, belief)
        self.search = Search(self.sub, composer.options, composer.sub_stats)
        self._entries: dict[Pose, PlanNode] = {}
        self._after: dict[Action, _After] = {}

    def entry(self, pose: Pose) -> PlanNode:
        """The stage's plan from ``pose`` (its value includes everything after it)."""
        hit = self._entries.get(pose)
        if hit is None:
            hit = self._entries[pose] = self._first(pose)
        return hit

    def value(self, pose: Pose) -> float:
        return self.entry(pose).expected_cost

    def _first(self, pose: Pose) -> PlanNode:
        sub, b, h = self.sub, self.belief, self.c.factors.steps
        final = sub.final_decision(b, pose)
        if final is not None:
            return LeafNode(b, pose, h, float(sub.decision_cost(b, pose, final)), final, "decided")
        best: PlanNode = LeafNode(b, pose, h, self.nxt.value(pose), NEXT, "best-decision")
        for a in sub.actions(b, pose):
            after = self.after(a, pose)
            c = sub.action_cost(b, pose, a)
            if self.c.options.check_model:
                check_cost(sub, f"the cost of {a.name}", pose, c)
            v = c + after.value
            if v < best.expected_cost:
                best = DecisionNode(b, pose, h, v, a, c, after.branches)
        return best

    def after(self, a: Action, pose: Pose) -> _After:
        """What follows ``a``, taken from ``pose`` the first time (its outcomes do not depend on the pose)."""
        hit = self._after.get(a)
        if hit is None:
            sub, b, h = self.sub, self.belief, self.c.factors.steps
            outs = list(sub.outcomes(b, pose, a))
            if self.c.options.check_model:
                check_outcomes(sub, pose, a, outs)
            total, branches = 0.0, []
            for o in outs:
                child = self.search.solve(o.belief, o.pose, h - 1, 1.0)
                total += o.probability * child.expected_cost
                branches.append(Branch(float(o.probability), o.label, child, o.condition))
            hit = self._after[a] = _After(total, tuple(branches))
        return hit


class Composer:
    """The stages of one decomposition: shared by every sequence and every re-plan of one plan.

    Parameters
    ----------
    problem : Problem
    factors : Factors
    options : PlannerOptions
        Of the subproblems' searches (exact: no pruning, no budget).
    """

    def __init__(self, problem: Problem, factors: Factors, options: PlannerOptions) -> None:
        self.problem, self.factors, self.options = problem, factors, options
        self.sub_stats = PlanStats()
        self.end = End(self)
        self._stages: dict[Hashable, Stage] = {}
        self._passages: dict[int, list[tuple[Pose, Pose]]] = {}
        self.stages_built = 0

    def passages(self, i: int) -> list[tuple[Pose, Pose]]:
        """Factor ``i``'s passages on the roadmap, ``(entry, far end)``."""
        hit = self._passages.get(i)
        if hit is None:
            from .bounds import roads_of

            roads = roads_of(self.factors)
            hit = [(roads.nodes[a], roads.nodes[b]) for a, b, _ in roads.passages.get(i, ())]
            self._passages[i] = hit
        return hit

    def canonical(self, part: Belief, i: int) -> Belief:
        """Factor ``i``'s ``part`` over the problem's initial belief: the belief a stage searches over."""
        return self.factors.replace(self.problem.initial_belief, i, part)

    def chain(self, sequence: Sequence[int], belief: Belief) -> Stage | End:
        """The first stage of ``sequence`` for the factors' parts in ``belief`` (stages are shared)."""
        head: Stage | End = self.end
        f = self.factors
        for i in reversed(sequence):
            part = f.part(belief, i)
            key = (i, part.key, head.key)
            st = self._stages.get(key)
            if st is None:
                st = Stage(self, i, part.key, self.canonical(part, i), head)
                self._stages[key] = st
                self.stages_built += 1
            head = st
        return head


def put_back(f: Factors, actual: Belief, node: PlanNode, i: int) -> Belief:
    """The actual belief with factor ``i`` as it is at a stage's ``node``."""
    assert node.belief is not None
    return f.replace(actual, i, f.part(node.belief, i))


Continuation = Callable[[], Any]
