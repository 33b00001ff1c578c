"""The policies a decomposed plan is measured against: optimistic, pessimistic, hindsight, monolithic.

For a factored problem (:class:`~beliefplan.decompose.Factors`):

``optimistic``
    OMT, the free-space assumption with re-planning (Eyerich, Keller and
    Helmert, AAAI 2010, for the Canadian Traveller Problem): take the
    shortest route with every live passage assumed passable; at its first
    passage, cross it if the problem allows (Fig. 2), else look at it from its
    entry, the mouth (or, if there is no look from there, the cheapest look),
    and plan the route again after every observation.  A plan made as it is
    reached (:class:`~beliefplan.decompose.LazyPlan`); its expected cost is
    not known before it is made (``nan``; :func:`beliefplan.evaluate` gives
    it on small problems, :func:`beliefplan.simulate` estimates it).
``pessimistic``
    Avoid every passage: the best decision that touches no factor, now.
``hindsight``
    The perfect-information value: in each true world, the shortest roadmap
    route through the passages open in it.  A lower bound on every plan, not
    a plan: :func:`hindsight` gives its costs in sampled worlds.
``monolithic``
    The exact joint-belief planner, :func:`beliefplan.plan` at the
    problem's default horizon (feasible only for a few factors).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InvalidProblem
from ..interfaces import Action, Belief, Pose, Problem, Simulator
from ..plans.nodes import DecisionNode, LeafNode, PlanNode, PlanStats
from ..plans.plan import Plan
from ..simulate import SimulationResult, as_generator
from .bounds import hindsight_bound, hindsight_costs, roads_of
from .factors import Factors, factors_of
from .lazy import LazyBranch, LazyPlan

__all__ = ["BASELINES", "baseline", "optimistic", "pessimistic", "monolithic", "hindsight"]

#: The baselines by name (``beliefplan simulate DOMAIN --baseline NAME``).
BASELINES = ("optimistic", "hindsight", "pessimistic", "monolithic")


def _factors(problem: Problem) -> Factors:
    f = factors_of(problem)
    if f is None:
        raise InvalidProblem(f"{problem!r} declares no factors (a Factors capability): the baselines need "
                             "its roadmap and passages")
    return f


def _end(problem: Problem, f: Factors, belief: Belief, pose: Pose) -> LeafNode:
    """The best decision that touches no factor at ``pose`` (the way round every passage)."""
    final = problem.final_decision(belief, pose)
    options = [final] if final is not None else [
        d for d in problem.decisions(belief, pose) if not f.touches(d)]
    if not options:
        raise InvalidProblem(f"{problem!r}: at pose {pose!r} no decision touches no factor")
    costs = [problem.decision_cost(belief, pose, d) for d in options]
    k = int(np.argmin(costs))
    return LeafNode(belief, pose, 0, float(costs[k]), options[k], "decided")


class _Optimistic:
    """OMT's node at a pose and belief (module docstring)."""

    def __init__(self, problem: Problem, f: Factors) -> None:
        self.problem, self.f = problem, f
        self.roads = roads_of(f)
        self.stats = PlanStats()

    def first_passage(self, pose: Pose, live: frozenset[int]) -> tuple[int, Pose] | None:
        """The first live passage on the optimistic route from ``pose``, and its entry."""
        roads = self.roads
        dist, nxt = roads.to_goal(live)
        k = roads.index[pose]
        if not math.isfinite(dist[k]):
            return None
        while k != roads.goal:
            j = int(nxt[k])
            hit = roads.passage_at.get((k, j))
            on_path = hit is not None and abs(dist[k] - (hit[1] + dist[j])) <= 1e-9 * max(1.0, dist[k])
            if on_path and hit[0] in live:  # type: ignore[index]
                return hit[0], roads.nodes[k]  # type: ignore[index]
            k = j
        return None

    def choose(self, pose: Pose, belief: Belief) -> Action | None:
        p, f = self.problem, self.f
        live = frozenset(f.live(belief))
        while True:
            hit = self.first_passage(pose, live)
            if hit is None:
                return None
            i, entry = hit
            mine = frozenset((i,))
            acts = [a for a in p.actions(belief, pose) if f.touches(a) == mine]
            cross = [a for a in acts if (c := f.crossing(a)) is not None and c.start == entry]
            if cross:
                return cross[0]
            looks = [a for a in acts if f.crossing(a) is None]
            if looks:
                at_mouth = [a for a in looks if a.target == entry]
                if at_mouth:
                    return at_mouth[0]
                return min(looks, key=lambda a: p.action_cost(belief, pose, a))
            live = live - {i}  # nothing to do about it: as if closed

    def node(self, pose: Pose, belief: Belief) -> PlanNode:
        p = self.problem
        self.stats.nodes_expanded += 1
        a = self.choose(pose, belief)
        if a is None:
            return _end(p, self.f, belief, pose)
        branches = []
        for o in p.outcomes(belief, pose, a):
            if o.probability <= 0.0:
                continue
            branches.append(LazyBranch(float(o.probability), o.label, o.condition,
                                       _Make(self, o.pose, o.belief), math.nan, o.pose))
        cost = float(p.action_cost(belief, pose, a))
        return DecisionNode(belief, pose, 0, math.nan, a, cost, tuple(branches), math.inf)


class _Make:
    __slots__ = ("omt", "pose", "belief")

    def __init__(self, omt: _Optimistic, pose: Pose, belief: Belief) -> None:
        self.omt, self.pose, self.belief = omt, pose, belief

    def __call__(self) -> PlanNode:
        return self.omt.node(self.pose, self.belief)


def optimistic(problem: Problem, *, belief: Belief | None = None, pose: Pose = None) -> LazyPlan:
    """OMT, the free-space assumption with re-planning (module docstring), as a plan made as it is reached.

    Examples
    --------
    >>> import beliefplan
    >>> from beliefplan.decompose import baselines
    >>> field = beliefplan.make("gap-field", layout="series", gaps=2, nodes=9)
    >>> plan = baselines.optimistic(field)
    >>> plan.first_action.name.split("@")[0] in ("look", "cross", "detour")
    True
    """
    f = _factors(problem)
    omt = _Optimistic(problem, f)
    b0 = problem.initial_belief if belief is None else belief
    x0 = problem.initial_pose if pose is None else pose
    root = omt.node(x0, b0)
    cost = root.expected_cost if isinstance(root, LeafNode) else math.nan
    return LazyPlan(root=root, expected_cost=float(cost), bound=math.inf if math.isnan(cost) else 0.0,
                    stats=omt.stats, options="optimistic", rewards=problem.rewards,
                    problem_name=problem.name, discount=problem.discount)


def pessimistic(problem: Problem, *, belief: Belief | None = None, pose: Pose = None) -> Plan:
    """Avoid every passage: the best decision touching no factor, taken now.

    Its ``bound`` is its cost less the hindsight lower bound on the optimum.
    """
    f = _factors(problem)
    b0 = problem.initial_belief if belief is None else belief
    x0 = problem.initial_pose if pose is None else pose
    leaf = _end(problem, f, b0, x0)
    low = hindsight_bound(f, b0, x0).value
    leaf = LeafNode(leaf.belief, leaf.pose, 0, leaf.expected_cost, leaf.decision, "decided",
                    max(0.0, leaf.expected_cost - low))
    return Plan(root=leaf, expected_cost=leaf.expected_cost, bound=leaf.bound, stats=PlanStats(leaves=1),
                options="pessimistic", rewards=problem.rewards, problem_name=problem.name,
                discount=problem.discount)


def monolithic(problem: Problem, *, time_budget: float | None = None, node_budget: int | None = None,
               belief: Belief | None = None, pose: Pose = None) -> Plan:
    """The exact joint-belief planner at the problem's default horizon (:func:`beliefplan.plan`)."""
    from ..planner import plan

    horizon = int(getattr(problem, "default_horizon", 3))
    return plan(problem, horizon=horizon, time_budget=time_budget, node_budget=node_budget, belief=belief,
                pose=pose)


def hindsight(problem: Problem, *, episodes: int, seed: Any = None, worlds: Any = None) -> SimulationResult:
    """The perfect-information value in sampled worlds: a lower bound on every plan, not a plan.

    Parameters
    ----------
    problem : Problem
    episodes : int
        Worlds drawn by the problem's :class:`~beliefplan.Simulator` from ``seed`` (one after another).
    seed : int, Generator or None
    worlds : sequence, optional
        The worlds themselves instead (``episodes`` must then be their number).

    Returns
    -------
    SimulationResult
        ``costs`` the worlds' shortest roadmap routes through their open
        passages; ``planned_cost`` the hindsight value over the live factors
        at the start (:func:`~beliefplan.decompose.hindsight_bound`), also a
        lower bound on every plan (and at least the mean, which lets every
        factor be passed, also those the problem's risk rule has ruled out).
    """
    if not isinstance(episodes, (int, np.integer)) or isinstance(episodes, bool) or episodes < 1:
        raise InvalidProblem(f"episodes must be a positive integer, got {episodes!r}")
    f = _factors(problem)
    if worlds is None:
        sim = problem.capability(Simulator)
        if sim is None:
            raise InvalidProblem(f"{problem!r} declares no Simulator: give the worlds (worlds=...)")
        rng = as_generator(seed)
        worlds = [sim.sample_world(rng) for _ in range(int(episodes))]
    elif len(worlds) != episodes:
        raise InvalidProblem(f"{len(worlds)} worlds for {episodes} episodes")
    costs = hindsight_costs(f, worlds, problem.initial_pose)
    mean = float(costs.mean())
    se = float(costs.std(ddof=1) / math.sqrt(len(costs))) if len(costs) > 1 else math.inf
    low = hindsight_bound(f, problem.initial_belief, problem.initial_pose).value
    return SimulationResult(episodes=int(episodes), planned_cost=low, mean_cost=mean, stderr=se,
                            ci95=(mean - 1.96 * se, mean + 1.96 * se), leaf_counts={"hindsight": len(costs)},
                            costs=costs)


def baseline(problem: Problem, name: str, **options: Any) -> Plan:
    """The plan of baseline ``name`` (``optimistic``, ``pessimistic`` or ``monolithic``).

    Raises
    ------
    InvalidProblem
        For ``hindsight`` (a value, not a plan: use :func:`hindsight`) or an unknown name.
    """
    if name == "optimistic":
        return optimistic(problem, **options)
    if name == "pessimistic":
        return pessimistic(problem, **options)
    if name == "monolithic":
        return monolithic(problem, **options)
    if name == "hindsight":
        raise InvalidProblem("the hindsight baseline is a value, not a plan: use "
                             "beliefplan.decompose.baselines.hindsight(problem, episodes=..., seed=...)")
    raise InvalidProblem(f"unknown baseline {name!r}; expected one of {', '.join(map(repr, BASELINES))}")
