"""Every registered domain honours the interfaces (beliefplan.testing.check_domain)."""

from __future__ import annotations

from pathlib import Path

import pytest

import beliefplan
from beliefplan.testing import ConformanceError, check_domain

DATA = Path(__file__).resolve().parents[2] / "domains" / "data"
# domains whose factory has a required parameter, with an example value
EXAMPLE_PARAMS = {"pomdp-file": {"path": str(DATA / "tiger.95.pomdp")}}


@pytest.mark.parametrize("name", beliefplan.domain_names())
def test_registered_domain_conforms(name):
    problem = beliefplan.make(name, **EXAMPLE_PARAMS.get(name, {}))
    check_domain(problem, horizon=1, episodes=10)


def test_builtin_domains_are_registered():
    names = set(beliefplan.domain_names())
    assert {"tiger", "tiger-reset", "corridor", "pomdp-file"} <= names or {
        "tiger",
        "tiger-reset",
        "corridor",
    } <= names


def test_check_domain_reports_a_broken_domain():
    from beliefplan import Action, CostModel, DiscreteBelief, Outcome, Problem, SensorModel

    class BadSensor(SensorModel):
        def outcomes(self, belief, pose, action):  # probabilities sum to 0.9
            return [Outcome(0.5, belief, pose, "a"), Outcome(0.4, belief, pose, "b")]

    class Costs(CostModel):
        def action_cost(self, belief, pose, action):
            return 1.0

    class Bad(Problem):
        def actions(self, belief, pose):
            return [Action("look")]

    bad = Bad(initial_belief=DiscreteBelief([1.0]), sensor=BadSensor(), costs=Costs())
    with pytest.raises(ConformanceError, match="sum to 1"):
        check_domain(bad, episodes=0)


def test_check_domain_reports_costs_outside_their_declared_range():
    from beliefplan import Action, CostModel, DiscreteBelief, Outcome, Problem, SensorModel

    class Eye(SensorModel):
        def outcomes(self, belief, pose, action):
            return [Outcome(1.0, belief, pose, "saw")]

    class Costs(CostModel):
        action_cost_range = (0.0, 1.0)

        def action_cost(self, belief, pose, action):
            return 3.0  # outside the declared range

    class Look(Problem):
        def actions(self, belief, pose):
            return [Action("look")]

    bad = Look(initial_belief=DiscreteBelief([1.0]), sensor=Eye(), costs=Costs())
    with pytest.raises(ConformanceError, match="outside action_cost_range"):
        check_domain(bad, episodes=0)
