"""Differential tests of the planner against a naive exhaustive expectimin.

The oracle :func:`naive_value` below is eq. 3 by brute force over the
Problem's own hooks: no memo, no pruning, no bounds, no hill-climbing.  Every
speed-up of :func:`beliefplan.plan` is checked against it or against the
planner's own exact mode (memo on/off, branch-and-bound on/off), and every
approximation (hill-climbing, pruning, budgets) against its promise.
"""

from __future__ import annotations

import math
from typing import Any

from hypothesis import given
from hypothesis import strategies as st
from strategies import pomdp_specs, viewpoint_specs

import beliefplan
from beliefplan.plans import DecisionNode


# ------------------------------------------------------------------- oracle
def naive_value(p: Any, h: int, b: Any = None, x: Any = None) -> float:
    """Brute-force eq. 3 from belief ``b`` at pose ``x`` with ``h`` steps left."""
    b = p.initial_belief if b is None else b
    x = p.initial_pose if x is None else x
    final = p.final_decision(b, x)
    if final is not None:  # Fig. 2 a/c: the branch ends with a final decision
        return float(p.costs.decision_cost(b, x, final))
    options = [float(p.costs.decision_cost(b, x, d)) for d in p.decisions(b, x)]
    if h > 0:
        for a in p.actions(b, x):
            future = sum(
                o.probability * naive_value(p, h - 1, o.belief, o.pose)
                for o in p.outcomes(b, x, a)
            )
            options.append(float(p.costs.action_cost(b, x, a)) + p.discount * future)
    return min(options) if options else 0.0


def close(a: float, b: float, tol: float = 1e-9) -> bool:
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)


# ------------------------------------------------------- random problems
@st.composite
def problems(draw: Any, *, kinds: tuple[str, ...] = ("pomdp", "viewpoint")) -> tuple[Any, int]:
    """``(problem, horizon)`` small enough for the naive oracle."""
    kind = draw(st.sampled_from(kinds))
    if kind == "pomdp":
        spec = draw(pomdp_specs())
        branching = len(spec.T) * len(spec.O[0][0])
        return spec.build(), draw(st.integers(0, 3 if branching <= 6 else 2))
    spec = draw(viewpoint_specs())
    branching = len(spec.accuracy) * len(spec.prior)
    return spec.build(), draw(st.integers(0, 3 if branching <= 8 else 2))


EXACT: dict[str, Any] = dict(hill_climb=False, prune_below=0.0)


@given(problems())
def test_exact_plan_equals_naive_expectimin(case: tuple[Any, int]) -> None:
    problem, h = case
    expected = naive_value(problem, h)
    for memoize in (True, False):
        for bnb in (True, False):
            got = beliefplan.plan(
                problem, horizon=h, memoize=memoize, branch_and_bound=bnb, **EXACT
            )
            assert close(got.expected_cost, expected), (memoize, bnb, got.expected_cost, expected)
            assert got.bound == 0.0
            assert got.stats.pruned == 0
            if not memoize:
                assert got.stats.memo_hits == 0


@given(problems())
def test_memo_and_branch_and_bound_never_change_the_value(case: tuple[Any, int]) -> None:
    problem, h = case
    h += 1  # one step deeper than the oracle can afford
    ref = beliefplan.plan(problem, horizon=h, memoize=True, branch_and_bound=False, **EXACT)
    for memoize, bnb in ((True, True), (False, True)):
        got = beliefplan.plan(problem, horizon=h, memoize=memoize, branch_and_bound=bnb, **EXACT)
        assert close(got.expected_cost, ref.expected_cost)


@given(problems(), st.data())
def test_stats_are_sane(case: tuple[Any, int], data: Any) -> None:
    problem, h = case
    memoize = data.draw(st.booleans(), label="memoize")
    p = beliefplan.plan(problem, horizon=h, memoize=memoize, **EXACT)
    st_ = p.stats
    decided_at_root = problem.final_decision(problem.initial_belief, problem.initial_pose)
    if h > 0 and decided_at_root is None:
        assert st_.nodes_expanded > 0
    if isinstance(p.root, DecisionNode):
        assert st_.nodes_expanded > 0 and st_.actions_evaluated > 0
    if not memoize:
        assert st_.memo_hits == 0
    assert st_.pruned == 0 and st_.pruned_mass == 0.0
    assert st_.leaves >= 1 and st_.seconds >= 0.0
    assert not st_.budget_exhausted


@given(viewpoint_specs(), st.integers(1, 2), st.integers(0, 2))
def test_hill_climbing_is_never_better_than_exhaustive(spec: Any, h: int, restarts: int) -> None:
    problem = spec.build()
    exact = beliefplan.plan(problem, horizon=h, **EXACT).expected_cost
    climbed = beliefplan.plan(problem, horizon=h, hill_climb=True, restarts=restarts)
    assert climbed.expected_cost >= exact - 1e-9
    # without branch-and-bound a climb values each action at most once (with it, an
    # action abandoned against one climb's value may be valued again as another's start)
    climbed = beliefplan.plan(problem, horizon=h, hill_climb=True, restarts=restarts, branch_and_bound=False)
    assert climbed.stats.actions_evaluated <= beliefplan.plan(
        problem, horizon=h, **EXACT, branch_and_bound=False
    ).stats.actions_evaluated


@given(problems(), st.sampled_from([0.05, 0.2, 0.4]))
def test_pruned_plan_lies_within_its_bound(case: tuple[Any, int], prune_below: float) -> None:
    problem, h = case
    h += 1
    exact = beliefplan.plan(problem, horizon=h, **EXACT).expected_cost
    for memoize in (True, False):
        pruned = beliefplan.plan(
            problem, horizon=h, hill_climb=False, prune_below=prune_below, memoize=memoize
        )
        assert abs(pruned.expected_cost - exact) <= pruned.bound + 1e-9
        if pruned.stats.pruned == 0:
            assert close(pruned.expected_cost, exact)


@given(problems(), st.integers(1, 12))
def test_budget_stopped_plan_lies_within_its_bound(case: tuple[Any, int], budget: int) -> None:
    problem, h = case
    h += 1
    exact = beliefplan.plan(problem, horizon=h, **EXACT)
    cut = beliefplan.plan(problem, horizon=h, hill_climb=False, node_budget=budget)
    assert abs(cut.expected_cost - exact.expected_cost) <= cut.bound + 1e-9
    assert cut.stats.nodes_expanded <= budget
    if not cut.stats.budget_exhausted:
        assert close(cut.expected_cost, exact.expected_cost)


@given(problems())
def test_bound_is_zero_and_plan_exact_without_approximation(case: tuple[Any, int]) -> None:
    problem, h = case
    p = beliefplan.plan(problem, horizon=h, **EXACT)
    assert p.bound == 0.0 and p.exact


def test_plan_from_another_belief_and_pose() -> None:
    tiger = beliefplan.make("tiger")
    b = beliefplan.DiscreteBelief([0.9, 0.1])
    got = beliefplan.plan(tiger, horizon=3, belief=b, **EXACT).expected_cost
    assert close(got, naive_value(tiger, 3, b, None))


def test_unknown_decision_cost_range_does_not_break_branch_and_bound() -> None:
    from strategies import ViewpointSpec

    spec = ViewpointSpec(
        kind="grid", size=(2, 3), start=5, goal=1,
        accuracy=(0.487, 0.99, 0.636, 0.411, 0.941, 0.897),
        prior=(0.38504243001031013, 0.38329764453961457, 0.23165992545007538),
        look_cost=0.941, move_cost=1.447, right_cost=-4.783, wrong_cost=23.793,
        threshold=0.956, discount=1.0,
    )  # fmt: skip
    problem = spec.build()
    problem.costs.decision_cost_range = None  # the CostModel default: "unknown"
    expected = naive_value(problem, 2)
    got = beliefplan.plan(problem, horizon=2, hill_climb=False)  # branch_and_bound defaults on
    assert close(got.expected_cost, expected), (got.expected_cost, expected)
