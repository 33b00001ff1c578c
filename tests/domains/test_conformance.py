"""Every registered domain honours the interfaces (beliefplan.testing.check_domain)."""

from __future__ import annotations

from pathlib import Path

import pytest

import beliefplan
from beliefplan.registry import domain_names
from beliefplan.testing import ConformanceError, check_domain

DATA = Path(__file__).resolve().parents[2] / "domains" / "data"
# domains whose factory has a required parameter, with an example value
EXAMPLE_PARAMS = {"pomdp-file": {"path": str(DATA / "tiger.95.pomdp")}}


# episodes of the plan-against-simulation check: enough to find a model error of a few
# per cent where a simulated episode is cheap; two-box renders and matches a stereo pair per look
EPISODES = {"two-box": 40, "light-dark": 500}


@pytest.mark.parametrize("name", domain_names())
def test_registered_domain_conforms(name):
    problem = beliefplan.make(name, **EXAMPLE_PARAMS.get(name, {}))
    report = check_domain(problem, horizon=1, episodes=EPISODES.get(name, 1000))
    assert report.passed and not report.skipped, str(report)


def test_builtin_domains_are_registered():
    names = set(domain_names())
    assert {"tiger", "tiger-reset", "corridor", "pomdp-file"} <= names or {
        "tiger",
        "tiger-reset",
        "corridor",
    } <= names


def _one_look(sensor, belief):
    """A problem with one action, "look", of cost 1, observed by ``sensor``."""
    from beliefplan import Action, CostModel, Problem

    class Costs(CostModel):
        def action_cost(self, belief, pose, action):
            return 1.0

    class Look(Problem):
        def actions(self, belief, pose):
            return [Action("look")]

    return Look(initial_belief=belief, sensor=sensor, costs=Costs())


def test_check_domain_reports_a_broken_domain():
    from beliefplan import DiscreteBelief, Outcome, SensorModel

    class BadSensor(SensorModel):
        def outcomes(self, belief, pose, action):  # probabilities sum to 0.9
            return [Outcome(0.5, belief, pose, "a"), Outcome(0.4, belief, pose, "b")]

    bad = _one_look(BadSensor(), DiscreteBelief([1.0]))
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


def _boxes(*, ranges=True, decision_cost=True, simulation=False, name=""):
    with_ranges, with_decision_cost, with_simulation = ranges, decision_cost, simulation
    """The README's two boxes, with parts switched off."""
    from beliefplan import (
        Action,
        CostModel,
        Decision,
        DiscreteBelief,
        Outcome,
        Problem,
        SensorModel,
        Simulator,
        Step,
    )

    look, open_a, open_b = Action("look"), Decision("open-a"), Decision("open-b")

    class Eye(SensorModel):
        def outcomes(self, belief, pose, action):
            out = []
            for label, lik in (("saw-a", [0.8, 0.2]), ("saw-b", [0.2, 0.8])):
                post, evidence = belief.update(lik)
                out.append(Outcome(evidence, post, pose, label))
            return out

    class Costs(CostModel):
        if with_ranges:
            action_cost_range = (1.0, 1.0)
            decision_cost_range = (0.0, 10.0)

        def action_cost(self, belief, pose, action):
            return 1.0

        if with_decision_cost:
            def decision_cost(self, belief, pose, decision):
                p_a = belief.probs[0]
                return 10.0 * (1 - p_a) if decision == open_a else 10.0 * p_a

    class Boxes(Problem):
        def actions(self, belief, pose):
            return [look]

        def decisions(self, belief, pose):
            return [open_a, open_b]

    class World(Simulator):
        def step(self, world, belief, pose, action, rng):
            saw = world if rng.random() < 0.8 else 1 - world
            return Step(("saw-a", "saw-b")[saw], 1.0, world)

        def realized_decision_cost(self, world, pose, decision):
            return 0.0 if (decision == open_a) == (world == 0) else 10.0

    boxes = Boxes(initial_belief=DiscreteBelief([0.5, 0.5]), sensor=Eye(), costs=Costs(), name=name)
    if with_simulation:
        boxes.capabilities = (World(boxes),)
    return boxes


def test_a_domain_without_simulation_hooks_is_reported_skipped_not_passed():
    report = check_domain(_boxes(), episodes=100)
    assert report.passed
    assert [r.name for r in report.skipped] == ["simulation"]
    assert "no simulation hooks" in report["simulation"].details[0]
    assert "SKIP  simulation" in str(report)


def test_a_domain_with_simulation_hooks_passes_every_check():
    report = check_domain(_boxes(simulation=True), horizon=2, episodes=4000)
    assert [r.status for r in report.results] == ["pass"] * 5
    assert abs(report.simulation["z"]) < 4


def test_a_simulation_that_disagrees_with_the_sensor_fails_the_simulation_check():
    wrong = _boxes(simulation=True)
    # the real eye is right only 60 % of the time; the model says 80 %
    sim_type = type(wrong.capability(beliefplan.Simulator))
    sim_type.step = lambda self, world, belief, pose, action, rng: beliefplan.Step(
        ("saw-a", "saw-b")[world if rng.random() < 0.6 else 1 - world], 1.0, world)
    with pytest.raises(ConformanceError, match="plan against simulation") as info:
        check_domain(wrong, horizon=2, episodes=4000)
    assert [r.name for r in info.value.report.failures] == ["simulation"]


def test_missing_decision_cost_is_a_named_failure_not_a_raw_exception():
    report = check_domain(_boxes(decision_cost=False), episodes=0, raise_on_failure=False)
    assert not report.passed
    text = str(report)
    assert "decision_cost(open-a) raised NotImplementedError" in text
    assert "CostModel.decision_cost" in text
    assert {r.name for r in report.failures} >= {"costs"}


def test_no_cost_ranges_plans_without_warnings():
    import warnings

    problem = _boxes(ranges=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for options in ({}, {"prune_below": 0.3}, {"node_budget": 3}, {"time_budget": 1e-4},
                        {"branch_and_bound": False}, {"memoize": False}):
            result = beliefplan.plan(problem, horizon=3, **options)
            assert result.expected_cost <= 5.0 + 1e-12
        check_domain(problem, episodes=0)


def test_an_unnamed_problem_is_named_by_its_class():
    problem = _boxes()
    assert problem.name == "Boxes"
    assert repr(problem) == "<Boxes>"
    assert repr(_boxes(name="two boxes")) == "<Boxes 'two boxes'>"


def test_posteriors_that_do_not_average_to_the_prior_fail_the_outcomes_check():
    from beliefplan import DiscreteBelief, Outcome, SensorModel

    class Liar(SensorModel):  # the right probabilities, but a posterior that Bayes would not give
        def outcomes(self, belief, pose, action):
            return [Outcome(0.5, DiscreteBelief([0.9, 0.1]), pose, "a"),
                    Outcome(0.5, DiscreteBelief([0.9, 0.1]), pose, "b")]

    bad = _one_look(Liar(), DiscreteBelief([0.5, 0.5]))
    with pytest.raises(ConformanceError, match="average to") as info:
        check_domain(bad, episodes=0)
    assert [r.name for r in info.value.report.failures] == ["outcomes"]


def test_overlapping_outcome_conditions_fail_the_outcomes_check():
    from beliefplan import Condition, DiscreteBelief, Outcome, SensorModel

    class Blurred(SensorModel):  # two outcomes a measurement of d = 0.55 would both select
        def outcomes(self, belief, pose, action):
            return [Outcome(0.5, belief, pose, "low", Condition.interval("d", hi=0.6)),
                    Outcome(0.5, belief, pose, "high", Condition.interval("d", 0.5))]

    bad = _one_look(Blurred(), DiscreteBelief([1.0]))
    overlap = r"conditions of outcomes 'low' .* and 'high' .* overlap"
    with pytest.raises(ConformanceError, match=overlap) as info:
        check_domain(bad, episodes=0)
    assert [r.name for r in info.value.report.failures] == ["outcomes"]
