"""Conformance checks for domains, in the spirit of scikit-learn's ``check_estimator``.

:func:`check_domain` exercises a problem through the same hooks the planner
and the simulator call, and raises :class:`ConformanceError` listing every
violation it found.  The test suite runs it over every registered domain; a
third-party domain should run it in its own tests.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from typing import Any

import numpy as np

from .errors import BeliefPlanError
from .interfaces import Action, Belief, Decision, Outcome, Problem
from .planner import plan as run_plan
from .registry import make
from .simulate import simulate

__all__ = ["ConformanceError", "check_domain"]


class ConformanceError(BeliefPlanError, AssertionError):
    """A domain breaks the contract of the interfaces; the message lists how."""


def check_domain(
    problem: Problem | str,
    *,
    depth: int = 2,
    max_actions: int = 6,
    horizon: int = 2,
    episodes: int = 20,
    seed: int = 0,
    tol: float = 1e-6,
) -> list[str]:
    """Check that ``problem`` (or the registered domain of that name) honours the interfaces.

    Parameters
    ----------
    problem : Problem or str
    depth : int
        How many steps of outcomes to explore from the initial belief.
    max_actions : int
        Actions tried per node (spread over the action list).
    horizon : int
        Horizon of the trial plan.
    episodes : int
        Episodes of the trial simulation (skipped if the domain does not simulate).
    seed : int
    tol : float
        Tolerance on probability sums.

    Returns
    -------
    list of str
        Notes on checks that were skipped (for example "no simulation hooks").

    Raises
    ------
    ConformanceError
        Listing every violation found.
    """
    if isinstance(problem, str):
        problem = make(problem)
    errors: list[str] = []
    notes: list[str] = []

    def fail(msg: str) -> None:
        if len(errors) < 50:
            errors.append(msg)

    b0, x0 = problem.initial_belief, problem.initial_pose
    if not isinstance(b0, Belief):
        raise ConformanceError(f"initial_belief must be a Belief, got {type(b0).__name__}")
    try:
        hash(b0)
        hash(x0)
    except TypeError as exc:
        fail(f"initial belief and pose must be hashable: {exc}")
    if not isinstance(b0.key, Hashable) or b0 != b0:
        fail("belief.key must be hashable and a belief equal to itself")
    if not 0.0 < problem.discount <= 1.0:
        fail(f"discount must be in (0, 1], got {problem.discount!r}")

    a_range = problem.costs.action_cost_range
    d_range = problem.costs.decision_cost_range
    graph = problem.viewpoint_graph()

    def check_cost(where: str, what: str, c: float, range_name: str, rng: Any) -> None:
        if not math.isfinite(c):
            fail(f"{where}: {what} is not finite: {c!r}")
        elif rng is not None and not rng[0] - tol <= c <= rng[1] + tol:
            fail(f"{where}: {what} = {c} outside {range_name} {rng}")

    def check_node(b: Belief, x: Any, level: int) -> None:
        where = f"at depth {depth - level}"
        decisions = list(problem.decisions(b, x))
        for d in decisions:
            if not isinstance(d, Decision):
                fail(f"{where}: decisions() must yield Decision, got {d!r}")
                continue
            check_cost(where, f"decision_cost({d.name})", problem.decision_cost(b, x, d),
                       "decision_cost_range", d_range)
        final = problem.final_decision(b, x)
        if final is not None and not isinstance(final, Decision):
            fail(f"{where}: final_decision must return a Decision or None, got {final!r}")
        actions = list(problem.actions(b, x))
        if not actions and not decisions and final is None:
            fail(f"{where}: no action, no decision and no final decision")
        if graph is not None:
            stray = [n for n in graph.nodes if not isinstance(n, Action)]
            if stray:
                fail(f"viewpoint_graph nodes must be Actions, got {stray[0]!r}")
        if final is not None or level == 0:
            return
        step = max(1, len(actions) // max_actions)
        for a in actions[::step][:max_actions]:
            if not isinstance(a, Action) or isinstance(a, Decision):
                fail(f"{where}: actions() must yield non-terminal Actions, got {a!r}")
                continue
            check_cost(where, f"action_cost({a.name})", problem.action_cost(b, x, a),
                       "action_cost_range", a_range)
            outs = list(problem.outcomes(b, x, a))
            if not outs:
                fail(f"{where}: {a.name} has no outcomes")
                continue
            probs = np.array([o.probability for o in outs], dtype=float)
            if not all(isinstance(o, Outcome) for o in outs):
                fail(f"{where}: outcomes of {a.name} must be Outcome tuples")
                continue
            if np.any(~np.isfinite(probs)) or np.any(probs < 0) or abs(probs.sum() - 1) > tol:
                fail(f"{where}: outcome probabilities of {a.name} must be >= 0 and sum to 1, "
                     f"got sum {probs.sum()!r}")
            labels = [o.label for o in outs]
            if not all(isinstance(lbl, str) for lbl in labels) or len(set(labels)) != len(labels):
                fail(f"{where}: outcome labels of {a.name} must be distinct strings, got {labels}")
            for o in outs:
                if not isinstance(o.belief, Belief):
                    fail(f"{where}: posterior of {a.name}/{o.label} is not a Belief")
                    break
            # explore the most probable outcome further
            top = outs[int(np.argmax(probs))]
            if isinstance(top.belief, Belief):
                check_node(top.belief, top.pose, level - 1)

    try:
        check_node(b0, x0, depth)
        for h in range(horizon + 1):
            lo, hi = problem.value_bounds(b0, x0, h)
            if lo > hi:
                fail(f"value_bounds at horizon {h} is empty: ({lo}, {hi})")
        result = run_plan(problem, horizon=horizon)
        lo, hi = problem.value_bounds(b0, x0, horizon)
        if not lo - tol <= result.expected_cost <= hi + tol:
            fail(f"planned cost {result.expected_cost} outside value_bounds ({lo}, {hi})")
        exact = run_plan(problem, horizon=min(horizon, 1), hill_climb=False)
        if not math.isfinite(exact.expected_cost):
            fail("the exact horizon-1 plan has a non-finite cost")
    except BeliefPlanError as exc:
        fail(f"{type(exc).__name__}: {exc}")

    if not errors and episodes > 0:
        try:
            simulate(problem, result, episodes=episodes, seed=seed)
        except NotImplementedError:
            notes.append("no simulation hooks: simulation not checked")
        except BeliefPlanError as exc:
            fail(f"simulation failed: {type(exc).__name__}: {exc}")

    if errors:
        raise ConformanceError(f"{problem!r} breaks the interfaces:\n- " + "\n- ".join(errors))
    return notes
