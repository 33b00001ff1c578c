"""What the planner refuses, in its own words: bad options, a foreign belief, a model that cannot be right."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest
from hypothesis import given
from strategies import pomdp_specs, viewpoint_specs

import beliefplan
from beliefplan import (
    Action,
    CostModel,
    DiscreteBelief,
    GaussianBelief,
    InvalidBelief,
    InvalidProblem,
    Outcome,
    Problem,
    SensorModel,
)
from beliefplan.planner import MAX_HORIZON
from beliefplan.termination import DETOUR


@pytest.mark.parametrize("options, message", [
    ({"horizon": MAX_HORIZON + 1}, f"horizon must be at most {MAX_HORIZON}"),
    ({"horizon": 10**11}, "horizon must be at most"),
    ({"horizon": 2, "node_budget": math.nan}, "node_budget must be a whole number >= 1, got nan"),
    ({"horizon": 2, "node_budget": 2.5}, "node_budget must be a whole number"),
    ({"horizon": 2, "restarts": math.nan}, "restarts must be a whole number >= 0, got nan"),
    ({"horizon": 2, "prune_below": math.nan}, "prune_below must be a finite number in [0, 1), got nan"),
    ({"horizon": 2, "time_budget": math.inf}, "time_budget must be a finite number > 0, got inf"),
    ({"horizon": 2, "time_budget": "1"}, "time_budget must be a finite number > 0, got '1'"),
])
def test_bad_options_are_refused_by_name(options, message):
    with pytest.raises(InvalidProblem, match=re.escape(message)):
        beliefplan.plan(beliefplan.make("tiger"), **options)


def test_a_belief_of_another_type_or_size_is_refused():
    tiger = beliefplan.make("tiger")
    with pytest.raises(InvalidBelief, match="plans over DiscreteBelief, got a GaussianBelief"):
        beliefplan.plan(tiger, horizon=2, belief=GaussianBelief([0.0], [[1.0]]))
    with pytest.raises(InvalidBelief, match=r"belief.probs has shape \(3,\), expected \(2,\)"):
        beliefplan.plan(tiger, horizon=2, belief=DiscreteBelief([0.2, 0.3, 0.5]))
    with pytest.raises(InvalidBelief, match="belief must be a Belief, got list"):
        beliefplan.plan(tiger, horizon=2, belief=[0.5, 0.5])


def _liar(probabilities: list[float], cost: float = 1.0) -> Problem:
    """One look whose outcomes carry ``probabilities`` and cost ``cost``, then two decisions."""

    class Eye(SensorModel):
        def outcomes(self, belief, pose, action):
            return [Outcome(p, belief, pose, f"o{k}") for k, p in enumerate(probabilities)]

    class Costs(CostModel):
        def action_cost(self, belief, pose, action):
            return cost

        def decision_cost(self, belief, pose, decision):
            return 5.0

    class Liar(Problem):
        def actions(self, belief, pose):
            return [Action("look")]

        def decisions(self, belief, pose):
            return [DETOUR]

    return Liar(initial_belief=DiscreteBelief([1.0]), sensor=Eye(), costs=Costs(), name="liar")


@pytest.mark.parametrize("probabilities, cost, message", [
    ([0.7, 0.7], 1.0, "liar: the outcome probabilities of look at pose None sum to 1.4; expected 1"),
    ([1.2, -0.2], 1.0, "liar: outcome 'o1' of look at pose None has probability -0.2"),
    ([math.nan, 1.0], 1.0, "liar: outcome 'o0' of look at pose None has probability nan"),
    ([], 1.0, "sum to 0.0; expected 1"),
    ([1.0], math.nan, "liar: the cost of look at pose None is nan; expected a finite number"),
])
def test_a_model_that_cannot_be_right_is_refused_by_name(probabilities, cost, message):
    with pytest.raises(InvalidProblem, match=re.escape(message)):
        beliefplan.plan(_liar(probabilities, cost), horizon=2, branch_and_bound=False)
    # the switch turns the checks off (the planner then computes with what it was given)
    beliefplan.plan(_liar(probabilities, cost), horizon=1, check_model=False)


@given(viewpoint_specs())
def test_the_model_checks_never_change_the_plan(spec: Any):
    problem = spec.build()
    on = beliefplan.plan(problem, horizon=2)
    off = beliefplan.plan(spec.build(), horizon=2, check_model=False)
    assert on.expected_cost == off.expected_cost and on.first_action == off.first_action


@given(pomdp_specs())
def test_the_model_checks_never_change_a_pomdp_plan(spec: Any):
    on = beliefplan.plan(spec.build(), horizon=2, engine="generic")
    off = beliefplan.plan(spec.build(), horizon=2, engine="generic", check_model=False)
    assert on.expected_cost == off.expected_cost
