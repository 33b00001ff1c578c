"""Tiger's parameters: every bad one is refused by name (the core's check_number)."""

from __future__ import annotations

import functools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from parameter_fuzz import assert_refused_by_name_or_planned, inside, wild_parameters

import beliefplan
from beliefplan.errors import InvalidProblem
from domains.tiger import MAX_PAYOFF


@pytest.mark.parametrize(
    "domain, kw, name",
    [
        ("tiger", {"accuracy": 1.5}, "accuracy"),
        ("tiger", {"accuracy": "high"}, "accuracy"),
        ("tiger", {"discount": 0.0}, "discount"),
        ("tiger", {"discount": 1.01}, "discount"),
        ("tiger", {"prior_left": -0.1}, "prior_left"),
        ("tiger", {"prior_left": float("nan")}, "prior_left"),
        ("tiger", {"listen_cost": "x"}, "listen_cost"),
        ("tiger", {"tiger_cost": float("inf")}, "tiger_cost"),
        ("tiger", {"treasure_cost": None}, "treasure_cost"),
        ("tiger-reset", {"accuracy": -0.2}, "accuracy"),
        ("tiger-reset", {"discount": True}, "discount"),
        ("tiger-reset", {"listen_reward": float("nan")}, "listen_reward"),
        ("tiger-reset", {"treasure_reward": "ten"}, "treasure_reward"),
        ("tiger-reset", {"tiger_reward": float("-inf")}, "tiger_reward"),
    ],
)
def test_bad_parameters_are_named(domain: str, kw: dict, name: str) -> None:
    with pytest.raises(InvalidProblem, match=rf"^{domain}: {name} "):
        beliefplan.make(domain, **kw)


@pytest.mark.parametrize("kw", [{"accuracy": 0}, {"accuracy": 1}, {"discount": 1}, {"prior_left": 0.0}])
def test_range_ends_are_accepted(kw: dict) -> None:
    assert beliefplan.make("tiger", **kw).name == "tiger"


_IN_PAYOFFS = r"must be a finite number in \[-1e\+09, 1e\+09\]"
_TOO_BIG = r", got a number beyond 1e308$"


@pytest.mark.parametrize(
    "domain, kw, message",
    [
        # payoffs so large that the planner's sums overflow (issue 14); now refused with their range
        ("tiger", {"tiger_cost": 1e300}, rf"tiger_cost {_IN_PAYOFFS}, got 1e\+300$"),
        ("tiger", {"treasure_cost": -1e10}, rf"treasure_cost {_IN_PAYOFFS}, got -10000000000.0$"),
        ("tiger", {"listen_cost": 10**400}, rf"listen_cost {_IN_PAYOFFS}{_TOO_BIG}"),
        ("tiger", {"accuracy": 10**400}, rf"accuracy must be a finite number in \[0, 1\]{_TOO_BIG}"),
        ("tiger", {"prior_left": -(10**400)}, rf"prior_left must be a finite number in \[0, 1\]{_TOO_BIG}"),
        ("tiger-reset", {"listen_reward": -1e300}, rf"listen_reward {_IN_PAYOFFS}, got -1e\+300$"),
        ("tiger-reset", {"tiger_reward": "abc"}, rf"tiger_reward {_IN_PAYOFFS}, got 'abc'$"),
        ("tiger-reset", {"discount": 10**400}, rf"discount must be a finite number in \(0, 1\]{_TOO_BIG}"),
    ],
)
def test_payoffs_out_of_range_are_refused_with_their_range(domain: str, kw: dict, message: str) -> None:
    with pytest.raises(InvalidProblem, match=rf"^{domain}: {message}"):
        beliefplan.make(domain, **kw)


_PAYOFF = inside(-MAX_PAYOFF, MAX_PAYOFF)
_COMMON = {"accuracy": inside(0.0, 1.0), "discount": inside(1e-300, 1.0)}
_RANGES = {
    "tiger": {**_COMMON, "listen_cost": _PAYOFF, "tiger_cost": _PAYOFF, "treasure_cost": _PAYOFF,
              "prior_left": inside(0.0, 1.0)},
    "tiger-reset": {**_COMMON, "listen_reward": _PAYOFF, "treasure_reward": _PAYOFF, "tiger_reward": _PAYOFF},
}


@settings(max_examples=50)
@given(st.sampled_from(sorted(_RANGES)).flatmap(lambda d: st.tuples(st.just(d), wild_parameters(_RANGES[d]))))
def test_any_parameters_are_refused_by_name_or_plan_to_a_finite_cost(case: tuple[str, dict]) -> None:
    domain, params = case
    assert_refused_by_name_or_planned(domain, functools.partial(beliefplan.make, domain), params)
