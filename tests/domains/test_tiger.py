"""Tiger's parameters: every bad one is refused by name (the core's check_number)."""

from __future__ import annotations

import pytest

import beliefplan
from beliefplan.errors import InvalidProblem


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
