"""The expectimin search of eq. 3, made tractable: the engine behind :func:`beliefplan.plan`.

:class:`Search` evaluates the recurrence of Miura & Shirai's eq. 3 depth first.
At a decision node (pose :math:`x_i`, belief :math:`D_i`, ``h`` steps left) it
takes the cheapest of

* a final decision allowed now (its expected cost under :math:`D_i`), and
* every candidate action :math:`a`:
  :math:`Q(a) = C_m + C_v + \\gamma \\sum_s P_{obsd}(s)\\, C_o(x_{i+1}, D_{i+1}^s)`,

and a branch ends when the problem's termination test makes a final decision
(Fig. 2 a/c) or no steps are left.  Four devices keep it tractable, each
switchable so that the exact search remains available as a reference:

memoization
    A transposition table keyed by (pose, belief key, steps left): the
    paper's observation that the optimal plan from a pose and belief "is
    independent of how such information has been acquired".
hill-climbing
    Over the problem's viewpoint graph at each DP stage (the paper's ref. [8]),
    from the action with the least cheap lower bound, the problem's starts and
    evenly spread restarts; each climb compares neighbours against its own
    current value, so branch-and-bound never changes where it goes.  Off
    (exhaustive, exact) unless the problem sets ``default_hill_climb``.
probability pruning
    Outcomes under ``prune_below`` are not expanded; they are valued by the
    best decision available there, clipped into the problem's value range, and
    each adds its probability times its possible error to a rigorous bound.
branch-and-bound
    An action is abandoned once its partial value plus admissible lower bounds
    on its remaining outcomes cannot beat the incumbent (first, where the
    problem's :class:`~beliefplan.SearchHints` give an
    :meth:`~beliefplan.SearchHints.action_lower_bound`, before its outcomes
    are enumerated at all).  Child values are
    always computed in full, so this never changes the result or the memo.

Finite POMDPs go through :mod:`beliefplan.pomdp.search`, the same
recurrence vectorized per node (``engine="generic"`` keeps them here).
Budgets: a node or time budget stops expanding; unexpanded nodes are valued
like pruned ones and the bound covers them (both searches share that code,
:mod:`beliefplan._budget`).

What is exact, and what hill-climbing may miss
----------------------------------------------
With ``hill_climb=False`` and ``prune_below=0`` (and no budget) :func:`~beliefplan.plan`
returns the exact optimum of the recurrence; memoization and branch-and-bound
never change it (with hill-climbing on or off: a property test over random
viewpoint problems checks both).

With hill-climbing, each decision node values only the actions its climbs
visit.  The starts are the action with the least
:meth:`~beliefplan.SearchHints.action_lower_bound` (where the problem's
:class:`~beliefplan.SearchHints` give one), the hints'
:meth:`~beliefplan.SearchHints.hill_climb_starts` and
``restarts + 1`` evenly spread actions.  The first climb always runs; a later
one runs only if its start is already better than the best found so far.  A
climb moves to the best neighbour in the hints' ``viewpoint_graph()`` while that
lowers the Q-value by more than round-off (:data:`CLIMB_TIE`): on a plateau of
equal values it stops.  An optimal action is missed when no climb reaches it:
it lies behind a ridge of worse neighbours, or in a basin whose only starts
were no better than the incumbent.  ``plan.bound`` does not cover that loss,
and ``plan.exact`` is then False.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

from ._budget import Budget, clipped_estimate
from .beliefs import PROBABILITY_TOL  # how far outcome probabilities may sum from one
from .errors import InvalidProblem
from .interfaces import Action, Belief, Decision, Pose, Problem, SearchHints
from .plans.plan import Branch, DecisionNode, LeafNode, PlanNode, PlanStats
from .validation import check_number

__all__ = ["CLIMB_TIE", "ENGINES", "MAX_HORIZON", "PlannerOptions", "Search", "check_cost", "check_outcomes"]


#: ``"auto"``: the vectorized search of :mod:`beliefplan.pomdp.search` where it
#: applies (a plain :class:`~beliefplan.DiscretePOMDP` with memoization on), the
#: generic one elsewhere; ``"generic"``: always the generic search.
ENGINES = ("auto", "generic")
#: The longest horizon :func:`plan` accepts: the search recurses once per step, and a
#: plan's JSON nests no deeper than its nodes (docs/limits.md).
MAX_HORIZON = 10_000
#: A hill-climbing step must lower the Q-value by more than this, relative to it
#: (``max(1, |Q|)``): smaller differences are round-off, and a climb that followed
#: them would walk a plateau by the last bits of its values, which memoization
#: (beliefs equal to ``key_decimals``, values equal to round-off) may change.
CLIMB_TIE = 1e-9


@dataclass(frozen=True)
class PlannerOptions:
    """Options of :func:`plan`, as the plan keeps them (``plan.options``).

    Attributes
    ----------
    horizon : int
        Most non-terminal steps (observations, moves) before a branch ends; at
        the horizon the best final decision is taken (cost 0 if none exist).
    prune_below : float
        Outcome branches with conditional probability under this are not
        expanded (``0`` keeps all).  The plan's ``bound`` covers the loss.
    memoize : bool
        Use the transposition table keyed by (pose, belief, steps left).
    hill_climb : bool
        Hill-climb over the hints' ``viewpoint_graph()`` at each stage instead of
        trying every action; no effect when the problem has no graph.
        :func:`plan`'s default ``None`` takes ``problem.default_hill_climb``,
        which is ``False`` (exhaustive, exact) unless a domain has measured
        that climbing is faster and keeps its optimum.  Branch-and-bound and
        memoization never change what a climb returns; the module docstring
        says what it may miss.
    restarts : int
        Extra evenly spread hill-climbing starts besides the problem's own.
    branch_and_bound : bool
        Abandon actions that admissible lower bounds show cannot win.
    time_budget, node_budget : float or None, int or None
        Stop expanding after this many seconds or decision nodes; unexpanded
        nodes are valued like pruned ones, once the time is up a node whose
        actions were not all valued keeps the best found, and ``plan.bound``
        says what that may cost (finite wherever the problem's value bounds
        are).  The search returns within one action evaluation of the time
        budget.
    engine : {"auto", "generic"}
        ``"auto"`` runs finite POMDPs (:class:`~beliefplan.DiscretePOMDP`
        overriding none of the search's hooks, with ``memoize=True``) through
        the vectorized search of :mod:`beliefplan.pomdp.search`, which
        computes the same values; ``"generic"`` forces the generic search.
    check_model : bool
        Refuse what a domain returns when it cannot be right: outcome
        probabilities that are negative, not finite or do not sum to one
        (within :data:`~beliefplan.beliefs.PROBABILITY_TOL`), costs that are
        not finite; the :class:`~beliefplan.InvalidProblem` names the domain,
        the action and the outcome.  ``False`` skips the checks
        (``benchmarks/bench_checks.py`` measures what they cost).
    """

    horizon: int
    prune_below: float = 0.0
    memoize: bool = True
    hill_climb: bool = False
    restarts: int = 2
    branch_and_bound: bool = True
    time_budget: float | None = None
    node_budget: int | None = None
    engine: str = "auto"
    check_model: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.horizon, int) or isinstance(self.horizon, bool) or self.horizon < 0:
            raise InvalidProblem(f"horizon must be an integer >= 0, got {self.horizon!r}")
        if self.horizon > MAX_HORIZON:
            raise InvalidProblem(f"horizon must be at most {MAX_HORIZON} (the deepest plan the search "
                                 f"can recurse into and write), got {self.horizon!r}")
        object.__setattr__(self, "prune_below", check_number("prune_below", self.prune_below, ge=0.0, lt=1.0))
        check_number("restarts", self.restarts, ge=0, integer=True)
        if self.time_budget is not None:
            check_number("time_budget", self.time_budget, gt=0.0)
        if self.node_budget is not None:
            check_number("node_budget", self.node_budget, ge=1, integer=True)
        if self.engine not in ENGINES:
            names = ", ".join(map(repr, ENGINES))
            raise InvalidProblem(f"engine must be one of {names}, got {self.engine!r}")


def check_outcomes(problem: Problem, pose: Pose, action: Action, outs: Any) -> None:
    """Refuse outcome probabilities that are not finite, negative, or do not sum to one."""
    total = 0.0
    for o in outs:
        p = o.probability
        if not 0.0 <= p < math.inf:  # also NaN
            raise InvalidProblem(f"{problem.name}: outcome {o.label!r} of {action.name} at pose {pose!r} has "
                                 f"probability {p!r}; expected a finite number >= 0")
        total += p
    if not abs(total - 1.0) <= PROBABILITY_TOL:
        raise InvalidProblem(f"{problem.name}: the outcome probabilities of {action.name} at pose {pose!r} "
                             f"sum to {total!r}; expected 1 (within {PROBABILITY_TOL:g})")


def check_cost(problem: Problem, what: str, pose: Pose, cost: float) -> float:
    if not -math.inf < cost < math.inf:
        raise InvalidProblem(f"{problem.name}: {what} at pose {pose!r} is {cost!r}; expected a finite number")
    return cost


class _QValue(NamedTuple):
    """What valuing one action by eq. 3 gives (:meth:`Search.q_value`)."""

    value: float  # inf when branch-and-bound abandoned the action
    error: float  # bound on |value - optimum| from pruning and budgets below
    action_cost: float
    branches: tuple[Branch, ...]


class _Choice(NamedTuple):
    """The best way found so far to end or continue at a node: a decision or an action."""

    value: float = math.inf
    decision: Decision | None = None
    action: Action | None = None
    action_cost: float = 0.0
    branches: tuple[Branch, ...] = ()


class _NodeActions:
    """One node's actions, valued lazily: outcomes, cheap bounds and Q-values are kept per action.

    :meth:`evaluate` is what exhaustive search and hill-climbing call; it
    updates :attr:`best` (which starts at the best final decision).
    """

    def __init__(self, search: Search, b: Belief, x: Pose, h: int, mass: float, best: _Choice) -> None:
        self.search, self.b, self.x, self.h, self.mass = search, b, x, h, mass
        self.actions = list(search.p.actions(b, x))
        self.best = best
        self.worst_err = 0.0
        self.skipped = False  # actions left unvalued when the budget ran out
        self.exact: dict[int, float] = {}  # Q-values computed in full
        self.known_lb: dict[int, float] = {}  # Q(i) >= this, where i was abandoned
        self._outcomes: dict[int, Any] = {}
        self._bounds: dict[int, float | None] = {}

    def outcomes(self, i: int) -> Any:
        if i not in self._outcomes:
            s, a = self.search, self.actions[i]
            outs = s.p.outcomes(self.b, self.x, a)
            if s.o.check_model:
                check_outcomes(s.p, self.x, a, outs)
            self._outcomes[i] = outs
        return self._outcomes[i]

    def bound(self, i: int) -> float | None:
        """The hints' cheap bound on action ``i`` (no outcome enumeration); ``None``: they give none."""
        if i not in self._bounds:
            hints = self.search.hints
            self._bounds[i] = (None if hints is None
                               else hints.action_lower_bound(self.b, self.x, self.actions[i], self.h))
        return self._bounds[i]

    def evaluate(self, i: int, threshold: float) -> float:
        """Q-value of action ``i`` if it is below ``threshold``, else ``inf``.

        With branch-and-bound off every call computes Q in full.  With it
        on, an action is abandoned as soon as bounds show Q >= threshold;
        the bound is remembered, and a later call with a higher threshold
        computes it again (its children come from the memo).
        """
        s = self.search
        if i in self.exact:
            return self.exact[i]
        if s.budget.past_deadline():  # the rest of this node is covered by its bound
            self.skipped = True
            return math.inf
        if not s.o.branch_and_bound:
            threshold = math.inf
        if self.known_lb.get(i, -math.inf) >= threshold:
            return math.inf
        if threshold < math.inf and s.hints is not None:
            cheap = self.bound(i)
            if cheap is not None and cheap >= threshold:
                s.stats.bb_cutoffs += 1
                self.known_lb[i] = cheap
                return math.inf
        q = s.q_value(self.b, self.x, self.h, self.actions[i], self.outcomes(i), threshold, self.mass)
        self.worst_err = max(self.worst_err, q.error)
        if q.value == math.inf:
            self.known_lb[i] = threshold
            return math.inf
        self.exact[i] = q.value
        if q.value < self.best.value:
            self.best = _Choice(q.value, None, self.actions[i], q.action_cost, q.branches)
        return q.value


class Search:
    """One run of the search; holds the memo and the statistics."""

    def __init__(self, problem: Problem, opts: PlannerOptions, stats: PlanStats) -> None:
        self.p = problem
        self.o = opts
        self.g = problem.discount
        self.stats = stats
        self.memo: dict[tuple[Any, Belief, int], PlanNode] = {}
        # stop expanding at 90 % of the time budget: what is in flight then still has to finish
        self.budget = Budget(self.stats, opts.node_budget, opts.time_budget, 0.9)
        #: The problem's search hints (``None``: it declares none), asked for once.
        self.hints = problem.capability(SearchHints)
        graph = self.hints.viewpoint_graph() if opts.hill_climb and self.hints is not None else None
        self.graph = graph if graph is not None and graph.number_of_nodes() > 0 else None
        self._vb_cache: dict[int, tuple[float, float]] = {}

    # ---------------------------------------------------------- bounds
    def value_bounds(self, b: Belief, x: Pose, h: int) -> tuple[float, float]:
        """The hints' value bounds at this node, else the cost model's range for ``h`` (kept per ``h``)."""
        if self.hints is not None:
            vb = self.hints.value_bounds(b, x, h)
            if vb is not None:
                return vb
        cached = self._vb_cache.get(h)
        if cached is None:
            cached = self._vb_cache[h] = self.p.costs.value_range(h, self.g)
        return cached

    def lower(self, b: Belief, x: Pose, h: int) -> float:
        lo = self.value_bounds(b, x, h)[0]
        if self.hints is not None:
            lo = max(lo, self.hints.lower_bound(b, x, h))
        return lo

    def estimate_leaf(self, b: Belief, x: Pose, h: int, reason: str) -> LeafNode:
        """Value a node without expanding it, with the error that may cost."""
        if h == 0:  # no step left: the value is exact, the leaf that expand() makes
            leaf = self.expand(b, x, 0, 0.0)
            assert isinstance(leaf, LeafNode)
            return replace(leaf, reason=reason)
        cost, d = self.p.horizon_cost(b, x)
        lo, hi = self.value_bounds(b, x, h)
        if self.hints is not None:
            lo = max(lo, self.hints.lower_bound(b, x, h))
        est, err = clipped_estimate(cost, lo, hi)
        self.stats.leaves += 1
        return LeafNode(b, x, h, est, d, reason, err)

    # ---------------------------------------------------------- search
    def solve(self, b: Belief, x: Pose, h: int, mass: float) -> PlanNode:
        if self.o.memoize:
            k = (x, b, h)
            hit = self.memo.get(k)
            if hit is not None:
                self.stats.memo_hits += 1
                return hit
            n = self.expand(b, x, h, mass)
            self.memo[k] = n
            return n
        return self.expand(b, x, h, mass)

    def expand(self, b: Belief, x: Pose, h: int, mass: float) -> PlanNode:
        p = self.p
        final = p.final_decision(b, x)
        if final is not None:
            self.stats.leaves += 1
            cost = p.decision_cost(b, x, final)
            if self.o.check_model:
                check_cost(p, f"the cost of decision {final.name}", x, cost)
            return LeafNode(b, x, h, cost, final, "decided")
        if h == 0:
            cost, d = p.horizon_cost(b, x)
            self.stats.leaves += 1
            return LeafNode(b, x, 0, cost, d, "horizon")
        if self.budget.exhausted():
            return self.estimate_leaf(b, x, h, "budget")
        self.stats.nodes_expanded += 1

        choice = _Choice()
        for d in p.decisions(b, x):
            c = p.decision_cost(b, x, d)
            if self.o.check_model:
                check_cost(p, f"the cost of decision {d.name}", x, c)
            if c < choice.value:
                choice = _Choice(c, decision=d)
        node = _NodeActions(self, b, x, h, mass, choice)
        actions = node.actions
        if self.graph is not None and len(actions) > 1:
            self.stats.hill_climbed = True
            self.hill_climb(b, x, actions, node.evaluate, node.bound, lambda: node.best.value)
        else:
            order: list[int] = list(range(len(actions)))
            if self.o.branch_and_bound and len(actions) > 1:
                # the hints' cheap bound (no outcome enumeration), else one from the outcomes
                lbs = [node.bound(i) for i in order]
                lbs = [self.action_lower_bound(b, x, h, a, node.outcomes(i)) if lb is None else lb
                       for i, (a, lb) in enumerate(zip(actions, lbs))]
                order = sorted(order, key=lambda i: (lbs[i], i))
            for i in order:
                node.evaluate(i, node.best.value)
        return self.finish(b, x, h, node)

    def finish(self, b: Belief, x: Pose, h: int, node: _NodeActions) -> PlanNode:
        """The plan node for the best choice at ``(x, b, h)``, with its error bound."""
        best, worst_err = node.best, node.worst_err
        if node.skipped:
            if best.decision is None and best.action is None:
                return self.estimate_leaf(b, x, h, "budget")
            # the optimum lies in [lower bound, best value + worst_err]
            gap = best.value - self.lower(b, x, h)
            worst_err = max(worst_err, gap if math.isfinite(gap) else math.inf)
        if best.action is None:
            self.stats.leaves += 1
            if best.decision is None:  # no decision and no action: nothing to do
                cost, decision = self.p.horizon_cost(b, x)
                return LeafNode(b, x, h, cost, decision, "horizon", worst_err)
            return LeafNode(b, x, h, best.value, best.decision, "best-decision", worst_err)
        return DecisionNode(b, x, h, best.value, best.action, best.action_cost, best.branches, worst_err)

    def action_lower_bound(self, b: Belief, x: Pose, h: int, a: Action, outs: Any) -> float:
        c = self.p.action_cost(b, x, a)
        return c + self.g * sum(o.probability * self.lower(o.belief, o.pose, h - 1) for o in outs)

    def q_value(
        self, b: Belief, x: Pose, h: int, a: Action, outs: Any, incumbent: float, mass: float
    ) -> _QValue:
        """Eq. 3 for action ``a``: its Q-value (``inf`` if abandoned above ``incumbent``) and branches."""
        p, g, st = self.p, self.g, self.stats
        st.actions_evaluated += 1
        c = p.action_cost(b, x, a)
        if self.o.check_model:
            check_cost(p, f"the cost of {a.name}", x, c)
        bnb = self.o.branch_and_bound and incumbent < math.inf
        lbs = [self.lower(o.belief, o.pose, h - 1) for o in outs] if bnb else None
        rest_lb = sum(o.probability * lb for o, lb in zip(outs, lbs)) if lbs is not None else 0.0
        if bnb and c + g * rest_lb >= incumbent:
            st.bb_cutoffs += 1
            return _QValue(math.inf, 0.0, c, ())
        total = 0.0
        err = 0.0
        branches = []
        for j, o in enumerate(outs):
            if o.probability < self.o.prune_below:
                st.pruned += 1
                st.pruned_mass += mass * o.probability
                child: PlanNode = self.estimate_leaf(o.belief, o.pose, h - 1, "pruned")
            else:
                child = self.solve(o.belief, o.pose, h - 1, mass * o.probability)
            total += o.probability * child.expected_cost
            err += o.probability * child.bound
            branches.append(Branch(float(o.probability), o.label, child, o.condition))
            if lbs is not None:
                rest_lb -= o.probability * lbs[j]
                if j + 1 < len(outs) and c + g * (total + rest_lb) >= incumbent:
                    st.bb_cutoffs += 1
                    return _QValue(math.inf, g * err, c, ())
        return _QValue(c + g * total, g * err, c, tuple(branches))

    def hill_climb(
        self, b: Belief, x: Pose, actions: list[Action], evaluate: Any, alb: Any, best_so_far: Any
    ) -> None:
        """Hill-climbing over the viewpoint graph (actions outside it are always tried).

        A climb moves from its start to the best neighbour (the first in
        action order among equals) while that lowers the Q-value by more than
        round-off (:data:`CLIMB_TIE`, relative; equal values within it are
        ties).  The first climb's start is valued in full, whatever a decision
        costs; a later climb runs only from a start better than everything
        found so far (the decisions, the actions off the graph and the earlier
        climbs), by the same margin.
        Neighbours are compared against the climb's own current value.  So
        every comparison a climb makes is against a value that both settings
        of branch-and-bound know exactly, and an action it abandons is
        certainly no better than what it was compared with: the climbs take
        the same paths and end at the same values with and without it.

        The starts are, in this order: the action with the least cheap lower
        bound (among those for which the problem's hints give an
        :meth:`~beliefplan.SearchHints.action_lower_bound`), the hints'
        :meth:`~beliefplan.SearchHints.hill_climb_starts`, and ``restarts + 1``
        evenly spread actions.
        """
        assert self.graph is not None
        graph = self.graph
        index = {a: i for i, a in enumerate(actions)}
        on_graph = [i for i, a in enumerate(actions) if a in graph]
        for i, a in enumerate(actions):
            if a not in graph:
                evaluate(i, math.inf)
        if not on_graph:
            return
        starts: list[int] = []
        bounded = [i for i in on_graph if alb(i) is not None]
        if bounded:
            starts.append(min(bounded, key=lambda i: (alb(i), i)))
        assert self.hints is not None  # a graph comes from the hints
        starts += [index[a] for a in self.hints.hill_climb_starts(b, x) if a in index]
        n = len(on_graph)
        k = min(n, self.o.restarts + 1)
        starts += [on_graph[(j * n) // k] for j in range(k)]
        for n_start, s in enumerate(dict.fromkeys(starts)):
            if n_start == 0:
                cur, cur_val = s, evaluate(s, math.inf)
            else:  # a later climb only from a start better than everything found so far
                incumbent = best_so_far()
                cur, cur_val = s, evaluate(s, incumbent)
                if not _lower(cur_val, incumbent):
                    continue
            while True:
                nbrs = sorted(index[a] for a in graph.neighbors(actions[cur]) if a in index)
                step, step_val = None, cur_val
                for j in nbrs:
                    v = evaluate(j, step_val)
                    if _lower(v, step_val):
                        step, step_val = j, v
                if step is None:
                    break
                cur, cur_val = step, step_val


def _lower(v: float, than: float) -> bool:
    """Whether ``v`` is below ``than`` by more than round-off (:data:`CLIMB_TIE`)."""
    return v < than - CLIMB_TIE * max(1.0, abs(than)) if math.isfinite(than) else v < than

