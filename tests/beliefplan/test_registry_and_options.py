"""The domain registry and the validation of planner options and problems."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="attr-defined"
from __future__ import annotations

import importlib
import warnings
from typing import Any

import numpy as np
import pytest

import beliefplan
from beliefplan import BeliefPlanError, DiscretePOMDP, InvalidProblem
from beliefplan.errors import UnknownDomain
from beliefplan.planner import PlannerOptions
from beliefplan.registry import domain_names

# ``beliefplan.registry`` is the function; the module is reached by its full name
registry_module = importlib.import_module("beliefplan.registry")


@pytest.fixture
def scratch_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """Let a test register domains without leaking them into other tests."""
    beliefplan.registry()  # load the entry points into the real table first
    monkeypatch.setattr(registry_module, "_REGISTRY", dict(registry_module._REGISTRY))


def test_unknown_domain_lists_the_registered_names() -> None:
    with pytest.raises(UnknownDomain) as err:
        beliefplan.make("no-such-domain")
    msg = str(err.value)
    assert "no-such-domain" in msg
    for name in ("tiger", "tiger-reset"):
        assert name in msg
    assert isinstance(err.value, KeyError) and isinstance(err.value, BeliefPlanError)


def test_unknown_parameter_is_named() -> None:
    with pytest.raises(InvalidProblem, match="'colour'") as err:
        beliefplan.make("tiger", colour="red")
    assert "accuracy" in str(err.value)  # and the parameters it does take are listed


def test_builtin_domains_are_registered() -> None:
    names = domain_names()
    assert {"tiger", "tiger-reset"} <= set(names)
    assert names == sorted(names)
    assert beliefplan.make("tiger", accuracy=0.7).O[0, 0, 0] == pytest.approx(0.7)
    assert beliefplan.registry()["tiger"].parameters()["accuracy"] == 0.85


def _custom(*, cost: float = 2.0) -> DiscretePOMDP:
    """A one-action test domain."""
    return DiscretePOMDP(T=[np.eye(2)], O=[np.full((2, 2), 0.5)], C=[[cost, cost]], start=[0.5, 0.5])


@pytest.mark.usefixtures("scratch_registry")
def test_register_and_make_a_custom_factory() -> None:
    beliefplan.register("core-test-custom", _custom)
    assert "core-test-custom" in domain_names()
    assert beliefplan.registry()["core-test-custom"].description == "A one-action test domain."
    problem = beliefplan.make("core-test-custom", cost=3.0)
    assert beliefplan.plan(problem, horizon=2).expected_cost == pytest.approx(6.0)
    with pytest.raises(InvalidProblem, match="'costs'"):
        beliefplan.make("core-test-custom", costs=1.0)


@pytest.mark.usefixtures("scratch_registry")
def test_reregistering_warns_unless_overridden() -> None:
    beliefplan.register("core-test-dup", _custom)
    with pytest.warns(UserWarning, match="core-test-dup"):
        beliefplan.register("core-test-dup", lambda: _custom(cost=1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        beliefplan.register("core-test-dup", _custom, override=True)
        beliefplan.register("core-test-dup", _custom)  # the same factory again is fine


@pytest.mark.usefixtures("scratch_registry")
@pytest.mark.parametrize("name", ["Bad Name", "", "-lead", "UPPER", 3])
def test_register_rejects_bad_names(name: Any) -> None:
    with pytest.raises(InvalidProblem):
        beliefplan.register(name, _custom)


@pytest.mark.usefixtures("scratch_registry")
def test_register_rejects_non_callables() -> None:
    with pytest.raises(InvalidProblem, match="callable"):
        beliefplan.register("core-test-bad", 42)  # type: ignore[arg-type]


def test_scratch_registry_did_not_leak() -> None:
    assert not any(n.startswith("core-test-") for n in domain_names())


# ---------------------------------------------------------------- options
@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"horizon": -1}, "horizon"),
        ({"horizon": 1.5}, "horizon"),
        ({"horizon": True}, "horizon"),
        ({"prune_below": 1.0}, "prune_below"),
        ({"prune_below": 1.5}, "prune_below"),
        ({"prune_below": -0.1}, "prune_below"),
        ({"prune_below": float("nan")}, "prune_below"),
        ({"restarts": -1}, "restarts"),
        ({"time_budget": 0.0}, "time_budget"),
        ({"time_budget": -2.0}, "time_budget"),
        ({"node_budget": 0}, "node_budget"),
    ],
)
def test_planner_options_are_validated(changes: dict[str, Any], fragment: str) -> None:
    kwargs = {"horizon": 2, **changes}
    with pytest.raises(InvalidProblem, match=fragment):
        PlannerOptions(**kwargs)
    with pytest.raises(InvalidProblem, match=fragment):
        beliefplan.plan(beliefplan.make("tiger"), **kwargs)


def test_valid_options_round_trip_into_the_plan() -> None:
    p = beliefplan.plan(beliefplan.make("tiger"), horizon=3, prune_below=0.1, restarts=0)
    assert p.options == PlannerOptions(horizon=3, prune_below=0.1, restarts=0)


@pytest.mark.parametrize("discount", [0.0, -0.5, 1.5, float("nan"), "0.9"])
def test_problem_discount_is_validated(discount: Any) -> None:
    with pytest.raises(InvalidProblem, match="discount"):
        DiscretePOMDP(T=[np.eye(2)], O=[np.eye(2)], C=[[1, 1]], start=[0.5, 0.5], discount=discount)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"T": [[[0.5, 0.4], [0.0, 1.0]]]}, "T rows"),
        ({"O": [[[1.0, 0.0]]]}, "O must have shape"),
        ({"C": [[1.0]]}, "C must have shape"),
        ({"D": [[1.0]]}, "D must have shape"),
        ({"C": [[float("inf"), 1.0]]}, "C must be finite"),
        ({"T": [[[1.5, -0.5], [0.0, 1.0]]]}, "T must be >= 0"),
    ],
)
def test_discrete_pomdp_is_validated(kwargs: dict[str, Any], fragment: str) -> None:
    base = {"T": [np.eye(2)], "O": [np.eye(2)], "C": [[1.0, 1.0]], "start": [0.5, 0.5]}
    with pytest.raises(InvalidProblem, match=fragment):
        DiscretePOMDP(**{**base, **kwargs})
