"""The vectorized search for finite POMDPs against the generic one.

:mod:`beliefplan.pomdp.search` promises the values of the generic search
of :mod:`beliefplan.planner` (same recurrence, same memo, same pruning
estimates) with less work per node.  Each test plans one random POMDP with
both engines and compares; the generic search is itself checked against an
independent brute force in ``test_planner_differential.py``.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import pomdp_specs, prob_vectors

import beliefplan
from beliefplan.plans import DecisionNode
from beliefplan.pomdp import search as discrete_search

TOL = 1e-9


def both(problem: Any, h: int, **options: Any) -> tuple[Any, Any]:
    fast = beliefplan.plan(problem, horizon=h, **options)
    generic = beliefplan.plan(problem, horizon=h, engine="generic", **options)
    return fast, generic


def close(a: float, b: float) -> bool:
    return abs(a - b) <= TOL * max(1.0, abs(a), abs(b))


@given(pomdp_specs(), st.integers(0, 4), st.booleans())
def test_same_value_as_the_generic_search(spec: Any, h: int, bnb: bool) -> None:
    p = spec.build()
    assert discrete_search.applies(p)
    fast, generic = both(p, h, branch_and_bound=bnb)
    assert close(fast.expected_cost, generic.expected_cost)
    assert fast.bound == generic.bound == 0.0


@given(pomdp_specs(), st.integers(1, 4), st.sampled_from([0.05, 0.2, 0.45]))
def test_same_pruned_value_and_bound(spec: Any, h: int, prune: float) -> None:
    p = spec.build()
    fast, generic = both(p, h, prune_below=prune)
    assert close(fast.expected_cost, generic.expected_cost)
    # the bounds may differ (each takes the worst error over the actions it valued,
    # and branch-and-bound values different sets); each must cover the optimum
    exact = beliefplan.plan(p, horizon=h).expected_cost
    assert abs(fast.expected_cost - exact) <= fast.bound + 1e-9
    assert abs(generic.expected_cost - exact) <= generic.bound + 1e-9


@given(pomdp_specs(), st.integers(1, 4), st.integers(1, 6))
def test_same_value_under_a_node_budget(spec: Any, h: int, budget: int) -> None:
    p = spec.build()
    fast, generic = both(p, h, node_budget=budget, branch_and_bound=False)
    assert close(fast.expected_cost, generic.expected_cost)
    assert fast.bound == pytest.approx(generic.bound, rel=1e-9, abs=1e-8)
    exact = beliefplan.plan(p, horizon=h).expected_cost
    assert abs(fast.expected_cost - exact) <= fast.bound + 1e-9


@given(pomdp_specs(), st.integers(1, 3), st.data())
def test_same_value_from_another_belief(spec: Any, h: int, data: Any) -> None:
    p = spec.build()
    b = beliefplan.DiscreteBelief(data.draw(prob_vectors(n=spec.n_states)), p.state_names)
    fast, generic = both(p, h, belief=b)
    assert close(fast.expected_cost, generic.expected_cost)


@given(pomdp_specs(), st.integers(1, 3))
def test_the_plan_tree_is_consistent(spec: Any, h: int) -> None:
    """Every node's value is its action cost plus the discounted mean of its branches."""
    p = spec.build()
    plan = beliefplan.plan(p, horizon=h)

    def check(node: Any) -> None:
        if isinstance(node, DecisionNode):
            assert sum(b.probability for b in node.branches) == pytest.approx(1.0)
            mean = sum(b.probability * b.node.expected_cost for b in node.branches)
            assert node.expected_cost == pytest.approx(node.action_cost + p.discount * mean, abs=1e-9)
            for b in node.branches:
                check(b.node)

    check(plan.root)


def test_subclasses_that_change_the_recurrence_take_the_generic_search() -> None:
    tiger = beliefplan.make("tiger")

    class Forced(type(tiger)):  # type: ignore[misc]
        def final_decision(self, belief: Any, pose: Any) -> Any:
            return self._decisions[0] if belief.probs[0] > 0.9 else None

    forced = Forced.__new__(Forced)
    forced.__dict__.update(tiger.__dict__)
    assert discrete_search.applies(tiger) and not discrete_search.applies(forced)


def test_unknown_engine_is_named() -> None:
    with pytest.raises(beliefplan.InvalidProblem, match="engine must be one of"):
        beliefplan.plan(beliefplan.make("tiger"), horizon=1, engine="fast")


@pytest.mark.parametrize("engine", ["auto", "generic"])
@pytest.mark.parametrize("budget", [1e-6, 1e-3, 0.05])
def test_a_time_budget_gives_a_finite_bound_that_covers_the_optimum(engine: str, budget: float) -> None:
    problem = beliefplan.make("tiger-reset")
    exact = beliefplan.plan(problem, horizon=60).expected_cost
    cut = beliefplan.plan(problem, horizon=60, time_budget=budget, engine=engine)
    assert math.isfinite(cut.bound)
    assert abs(cut.expected_cost - exact) <= cut.bound + 1e-9


@pytest.mark.parametrize(("name", "h"), [("tiger-reset", 40), ("tiger", 30)])
def test_long_horizons_that_revisit_beliefs_agree(name: str, h: int) -> None:
    """Beliefs recur at many depths here: the per-belief prediction store is used."""
    fast, generic = both(beliefplan.make(name), h)
    assert close(fast.expected_cost, generic.expected_cost)
