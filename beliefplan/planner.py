"""The planner's front door: :func:`plan` finds the contingent plan that minimizes the expected
total cost (Miura & Shirai's eq. 3).

It checks the options and hands the problem to the search that fits it:

* the expectimin search of :mod:`beliefplan.expectimin` (memoization, hill-climbing,
  probability pruning, branch-and-bound: its docstring says what is exact and what
  hill-climbing may miss);
* finite POMDPs: the same recurrence vectorized per node, :mod:`beliefplan.pomdp.search`;
* ``horizon=None``: the point-based infinite-horizon solver, :mod:`beliefplan.pomdp.pointbased`;
* ``decompose=True``: one factor at a time, :mod:`beliefplan.decompose`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from typing import Any

from .errors import InvalidBelief, InvalidProblem
from .expectimin import CLIMB_TIE, ENGINES, MAX_HORIZON, PlannerOptions, Search
from .interfaces import Belief, Pose, Problem
from .plans.plan import Plan, PlanNode, PlanStats
from .pomdp import search as pomdp_search
from .validation import check_problem

__all__ = ["CLIMB_TIE", "ENGINES", "MAX_HORIZON", "PlannerOptions", "plan"]


def _start_belief(problem: Problem, belief: Any) -> Belief:
    """The belief to plan from (``None``: the problem's), checked to be of its belief type and shape
    (and ``problem`` to be one: :func:`~beliefplan.validation.check_problem`)."""
    own = check_problem(problem, "plan").initial_belief
    if belief is None:
        return own
    if not isinstance(belief, Belief):
        raise InvalidBelief(f"belief must be a Belief, got {type(belief).__name__}")
    if not isinstance(belief, type(own)):  # a domain's refinement of its type is one (light-dark's cells)
        raise InvalidBelief(f"{problem.name} plans over {type(own).__name__}, got a {type(belief).__name__}")
    for attr in ("probs", "mean"):  # discrete and grid beliefs, Gaussians
        mine, theirs = getattr(own, attr, None), getattr(belief, attr, None)
        if mine is not None and getattr(mine, "shape", None) != getattr(theirs, "shape", None):
            raise InvalidBelief(f"{problem.name}: belief.{attr} has shape {getattr(theirs, 'shape', None)}, "
                                f"expected {mine.shape}")
    return belief


def _check_joint_size(problem: Problem, belief: Belief | None) -> None:
    """Refuse a factored problem with more live factors than its declared ``joint_limit``, before any work."""
    if not problem.capabilities:
        return
    from .decompose.factors import Factors

    f = problem.capability(Factors)
    if f is None or f.joint_limit is None:
        return
    live = len(tuple(f.live(problem.initial_belief if belief is None else belief)))
    if live > f.joint_limit:
        raise InvalidProblem(f"{problem.name}: {live} live factors are more than the joint-belief search "
                             f"handles ({f.joint_limit}): plan with decompose=True (--decompose), or give a "
                             "time or node budget to try anyway")


def plan(
    problem: Problem,
    *,
    horizon: int | None,
    prune_below: float = 0.0,
    memoize: bool = True,
    hill_climb: bool | None = None,
    restarts: int = 2,
    branch_and_bound: bool = True,
    time_budget: float | None = None,
    node_budget: int | None = None,
    belief: Belief | None = None,
    pose: Pose = None,
    engine: str = "auto",
    check_model: bool = True,
    target_gap: float | None = None,
    decompose: bool = False,
) -> Plan:
    """Find the contingent plan that minimizes the expected total cost (eq. 3).

    Parameters
    ----------
    problem : Problem
    horizon : int or None
        Most non-terminal steps (observations, moves) before the branch ends;
        at the horizon the best final decision is taken (cost 0 if none exist).
        ``None``: a finite POMDP's discounted infinite horizon, by the point-based solver of
        :mod:`beliefplan.pomdp.pointbased` (an :class:`~beliefplan.plans.alpha.AlphaPlan`).
    prune_below : float, optional
        Outcomes less likely than this are not expanded; ``plan.bound`` covers the loss.
    memoize : bool, optional
        The transposition table keyed by (pose, belief, steps left).
    hill_climb : bool or None, optional
        Climb the hints' ``viewpoint_graph()`` instead of trying every action (``None``:
        ``problem.default_hill_climb``, exhaustive and exact unless a domain says otherwise).
    restarts : int, optional
        Extra evenly spread hill-climbing starts besides the problem's own.
    branch_and_bound : bool, optional
        Abandon actions that admissible lower bounds show cannot win.
    time_budget, node_budget : optional
        Stop expanding after this many seconds or decision nodes; ``plan.bound`` covers it.
    belief, pose : optional
        Plan from here instead of the problem's initial belief and pose.
    engine : {"auto", "generic"}, optional
        ``"auto"``: finite POMDPs through the vectorized :mod:`beliefplan.pomdp.search`.
    check_model : bool, optional
        Refuse outcome probabilities and costs that cannot be right (``InvalidProblem``).
    target_gap : float, optional
        With ``horizon=None``: stop at this gap of the bounds at the start (default 1e-3).
    decompose : bool, optional
        Plan one factor at a time: :func:`beliefplan.decompose.plan_decomposed` (``docs/decomposition.md``).

    :class:`PlannerOptions` says more about each option; the result is exact without
    hill-climbing, pruning and budgets (the module docstring says what climbing may miss).

    Returns
    -------
    Plan
        With ``expected_cost``, ``first_action``, the contingent tree, ``bound`` and ``stats``.

    Examples
    --------
    >>> import beliefplan
    >>> p = beliefplan.plan(beliefplan.make("tiger"), horizon=2)
    >>> p.first_action.name
    'listen'
    """
    if decompose or horizon is None or target_gap is not None:
        return _elsewhere(problem, decompose, horizon, belief, pose, check_model, time_budget, target_gap,
                          (prune_below, memoize, hill_climb, restarts, branch_and_bound, node_budget, engine))
    climb = getattr(problem, "default_hill_climb", False) if hill_climb is None else hill_climb
    opts = PlannerOptions(
        horizon=horizon, prune_below=prune_below, memoize=memoize, hill_climb=bool(climb),
        restarts=restarts, branch_and_bound=branch_and_bound, time_budget=time_budget,
        node_budget=node_budget, engine=engine, check_model=bool(check_model))
    b0, stats = _start_belief(problem, belief), PlanStats()
    root = _search(problem, opts, b0, problem.initial_pose if pose is None else pose, stats)
    return Plan(root=root, expected_cost=float(root.expected_cost), bound=float(root.bound), stats=stats,
                options=replace(opts), rewards=problem.rewards, problem_name=problem.name,
                discount=problem.discount, notes=tuple(str(n) for n in problem.notes()))


def _elsewhere(problem: Problem, decompose: bool, horizon: int | None, belief: Belief | None, pose: Pose,
               check_model: bool, time_budget: float | None, target_gap: float | None,
               search: tuple[Any, ...]) -> Plan:
    """The planners besides the finite-horizon search: by decomposition, or for the infinite horizon.

    ``decompose=True`` refuses the joint search's options (``time_budget``, ``target_gap`` and
    ``search``, which must be at their defaults).
    """
    if not decompose:
        return _infinite(problem, horizon, time_budget, target_gap, belief)
    check_problem(problem, "plan")
    if (time_budget, target_gap, *search) != (None, None, 0.0, True, None, 2, True, None, "auto"):
        raise InvalidProblem("decompose=True takes horizon, belief, pose and check_model only; the search "
                             "options (prune_below, memoize, hill_climb, ...) do not apply to it")
    from .decompose.planner import plan_decomposed

    return plan_decomposed(problem, horizon=horizon, belief=belief, pose=pose, check_model=check_model)


def _infinite(problem: Problem, horizon: int | None, time_budget: float | None, target_gap: float | None,
              belief: Belief | None) -> Plan:
    """The discounted infinite horizon: an alpha-vector policy (``target_gap`` needs ``horizon=None``)."""
    check_problem(problem, "plan")
    if horizon is not None:
        raise InvalidProblem(f"target_gap applies to horizon=None (infinite horizon) only, "
                             f"got horizon={horizon!r}")
    from .pomdp.pointbased import plan_infinite

    return plan_infinite(problem, time_budget=time_budget, target_gap=target_gap, belief=belief)


def _search(problem: Problem, opts: PlannerOptions, b0: Belief, x0: Pose, stats: PlanStats) -> PlanNode:
    """The root of the plan from ``(b0, x0)``: the vectorized search where it applies, else the generic one.

    The recursion limit is raised for the horizon's depth while the search runs,
    and ``stats.seconds`` is the time it took.
    """
    if opts.time_budget is None and opts.node_budget is None:
        _check_joint_size(problem, b0)
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 6 * opts.horizon + 2000))
    t0 = time.perf_counter()
    try:
        if opts.engine == "auto" and opts.memoize and x0 is None and pomdp_search.applies(problem):
            root = pomdp_search.solve(problem, opts, b0, stats)  # type: ignore[arg-type]
        else:
            root = Search(problem, opts, stats).solve(b0, x0, opts.horizon, 1.0)
    finally:
        sys.setrecursionlimit(limit)
    stats.seconds = time.perf_counter() - t0
    return root
