"""Misuse of the Python API raises our own errors, naming the argument (issue 23).

A walk over the public functions with arguments of the wrong kind: every
call must raise a :class:`~beliefplan.errors.BeliefPlanError` (never an
``AttributeError`` from deep inside), and the message must name the argument.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import beliefplan
from beliefplan.errors import BeliefPlanError, InvalidArgument, InvalidProblem, ParseError


@pytest.fixture(scope="module")
def tiger():
    return beliefplan.make("tiger")


@pytest.fixture(scope="module")
def tiger_plan(tiger):
    return beliefplan.plan(tiger, horizon=2)


WRONG = {"none": None, "name": "tiger", "int": 3, "float": 1.5, "nan": math.nan, "list": [1, 2],
         "dict": {"nodes": []}, "object": object(), "array": np.zeros(2), "bool": True}


def _calls(problem, plan):
    """(name, call, the word its message must name) for every public function and wrong argument."""
    out = []
    for k, bad in WRONG.items():
        out += [
            (f"plan-problem-{k}", lambda b=bad: beliefplan.plan(b, horizon=2), "problem"),
            (f"evaluate-problem-{k}", lambda b=bad: beliefplan.evaluate(b, plan), "problem"),
            (f"evaluate-plan-{k}", lambda b=bad: beliefplan.evaluate(problem, b), "plan"),
            (f"simulate-problem-{k}", lambda b=bad: beliefplan.simulate(b, plan, episodes=2, seed=0),
             "problem"),
            (f"simulate-plan-{k}", lambda b=bad: beliefplan.simulate(problem, b, episodes=2, seed=0), "plan"),
            *([] if k == "int" else [  # 3 episodes, 3 steps: valid
                (f"simulate-episodes-{k}",
                 lambda b=bad: beliefplan.simulate(problem, plan, episodes=b, seed=0), "episodes"),
                (f"plan-horizon-{k}",
                 lambda b=bad: beliefplan.plan(problem, horizon=b if b is not None else "x"), "horizon")]),
            (f"load_plan-{k}", lambda b=bad: beliefplan.load_plan(b),
             "tiger" if isinstance(bad, str) else "path"),
        ]
        if not isinstance(bad, (int, float)) or isinstance(bad, bool) or math.isnan(bad):
            out.append((f"plan-time_budget-{k}", lambda b=bad: beliefplan.plan(
                problem, horizon=2, time_budget=b if b is not None else "x"), "time_budget"))
        if (not isinstance(bad, int) or isinstance(bad, bool)) and k != "list":  # [1, 2] seeds numpy
            out.append((f"simulate-seed-{k}", lambda b=bad: beliefplan.simulate(
                problem, plan, episodes=2, seed=b if b is not None else -1), "seed"))
            if k != "name":
                out.append((f"make-{k}", lambda b=bad: beliefplan.make(b), "domain"))
    out += [
        ("evaluate-swapped", lambda: beliefplan.evaluate(plan, problem), "problem"),
        ("simulate-swapped", lambda: beliefplan.simulate(plan, problem, episodes=2, seed=0), "problem"),
        ("simulate-seed-negative", lambda: beliefplan.simulate(problem, plan, episodes=2, seed=-1), "seed"),
        ("simulate-seed-bad-list",
         lambda: beliefplan.simulate(problem, plan, episodes=2, seed=[1, "a"]), "seed"),
        ("executor-observe-inf", lambda: plan.executor().observe(-math.inf), "finite"),
    ]
    return out


def test_every_public_function_refuses_wrong_arguments_with_our_errors(tiger, tiger_plan):
    calls = _calls(tiger, tiger_plan)
    assert len(calls) > 90
    for name, call, word in calls:
        with pytest.raises(BeliefPlanError) as info:
            call()
        assert word in str(info.value), (name, str(info.value))


def test_a_domain_name_or_swapped_arguments_are_named_as_such(tiger, tiger_plan):
    with pytest.raises(InvalidArgument, match=r"evaluate: problem must be a Problem.*make\('tiger'\)"):
        beliefplan.evaluate("tiger", tiger_plan)
    with pytest.raises(InvalidArgument, match=r"arguments are evaluate\(problem, plan\)"):
        beliefplan.evaluate(tiger_plan, tiger)
    with pytest.raises(InvalidArgument, match=r"plan: problem must be a Problem"):
        beliefplan.plan("tiger", horizon=2)
    with pytest.raises(InvalidArgument, match=r"load_plan"):
        beliefplan.evaluate(tiger, tiger_plan.to_dict())
    # the misuse errors are still the errors a Python user expects
    assert issubclass(InvalidArgument, TypeError) and issubclass(InvalidArgument, InvalidProblem)


def test_valid_calls_are_unchanged(tiger, tiger_plan):
    assert math.isclose(beliefplan.evaluate(tiger, tiger_plan).expected_cost, tiger_plan.expected_cost)
    a = beliefplan.simulate(tiger, tiger_plan, episodes=50, seed=np.random.default_rng(3))
    b = beliefplan.simulate(tiger, tiger_plan, episodes=50, seed=np.random.SeedSequence(3))
    assert a.episodes == b.episodes == 50
    assert beliefplan.simulate(tiger, tiger_plan, episodes=np.int64(5), seed=np.int64(2)).episodes == 5


@pytest.mark.parametrize("depth", [50, 5_000, 100_000])
def test_a_deeply_nested_plan_file_is_a_parse_error_naming_the_depth(tmp_path, depth):
    path = tmp_path / "deep.json"
    path.write_text('{"nodes": [{"id": 0, "type": "leaf", "pose": ' + "[" * depth + "]" * depth + "}]}")
    with pytest.raises(ParseError) as info:
        beliefplan.load_plan(path)
    text = str(info.value)
    assert str(path) in text and ("levels deep" in text), text
    if depth > 1000:
        assert f"{depth + 3:,} levels deep" in text  # the pose's lists and the three around it


def test_a_plan_file_as_written_still_loads(tmp_path, tiger_plan):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(tiger_plan.to_dict()))
    again = beliefplan.load_plan(path)
    assert again.expected_cost == tiger_plan.expected_cost
