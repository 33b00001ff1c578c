"""simulate: executing a plan delivers its expected cost, reproducibly."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import pomdp_specs, viewpoint_specs

import beliefplan
from beliefplan import InvalidProblem

# Simulation is costly: a fifth of the profile's examples (at least 8).
assert settings.default is not None  # the profile conftest.py loads
FEW = settings(max_examples=max(8, settings.default.max_examples // 5))
EPISODES = 1000


def assert_within_4_se(problem: Any, plan: Any, seed: int) -> None:
    res = beliefplan.simulate(problem, plan, episodes=EPISODES, seed=seed)
    assert res.planned_cost == plan.expected_cost
    # A rare costly event (a wrong decision with probability 1e-3, say) may not occur in
    # any episode: the sample spread is then 0 although the plan's mean includes it.  An
    # event of probability q is missed by all N episodes with probability (1 - q)^N, below
    # 1e-4 once q > ln(1e-4) / -N, so allow that probability times the range of episode
    # costs on top of 4 standard errors (+ 1e-9 for round-off).
    lo, hi = problem.value_bounds(problem.initial_belief, problem.initial_pose, plan.root.horizon)
    rare = (hi - lo) * -np.log(1e-4) / EPISODES if np.isfinite(hi - lo) else 0.0
    tol = 4 * res.stderr + rare + 1e-9
    assert abs(res.mean_cost - plan.expected_cost) <= tol, res.to_dict()
    assert sum(res.leaf_counts.values()) == EPISODES


@FEW
@given(pomdp_specs(), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_simulated_mean_matches_plan_on_random_pomdps(spec: Any, h: int, seed: int) -> None:
    problem = spec.build()
    assert_within_4_se(problem, beliefplan.plan(problem, horizon=h, hill_climb=False), seed)


@FEW
@given(viewpoint_specs(), st.integers(0, 2), st.integers(0, 2**32 - 1))
def test_simulated_mean_matches_plan_on_viewpoint_problems(spec: Any, h: int, seed: int) -> None:
    problem = spec.build()
    assert_within_4_se(problem, beliefplan.plan(problem, horizon=h), seed)


@pytest.mark.parametrize(
    "name,h", [("tiger", 1), ("tiger", 4), ("tiger-reset", 3), ("tiger-reset", 6)]
)
@pytest.mark.parametrize("seed", [0, 1])
def test_simulated_mean_matches_plan_on_tiger(name: str, h: int, seed: int) -> None:
    problem = beliefplan.make(name)
    assert_within_4_se(problem, beliefplan.plan(problem, horizon=h), seed)


def test_same_seed_same_result_and_generator_accepted() -> None:
    problem = beliefplan.make("tiger")
    plan = beliefplan.plan(problem, horizon=3)
    a = beliefplan.simulate(problem, plan, episodes=300, seed=7)
    b = beliefplan.simulate(problem, plan, episodes=300, seed=7)
    np.testing.assert_array_equal(a.costs, b.costs)
    assert a.leaf_counts == b.leaf_counts and a.mean_cost == b.mean_cost
    c = beliefplan.simulate(problem, plan, episodes=300, seed=np.random.default_rng(7))
    np.testing.assert_array_equal(a.costs, c.costs)
    d = beliefplan.simulate(problem, plan, episodes=300, seed=8)
    assert not np.array_equal(a.costs, d.costs)


def test_generator_is_consumed_not_copied() -> None:
    problem = beliefplan.make("tiger")
    plan = beliefplan.plan(problem, horizon=2)
    rng = np.random.default_rng(3)
    first = beliefplan.simulate(problem, plan, episodes=200, seed=rng)
    second = beliefplan.simulate(problem, plan, episodes=200, seed=rng)
    assert not np.array_equal(first.costs, second.costs)


def test_simulation_does_not_touch_the_global_generator() -> None:
    problem = beliefplan.make("tiger")
    plan = beliefplan.plan(problem, horizon=2)
    np.random.seed(123)  # noqa: NPY002 - the legacy global state is the point
    state = cast("tuple[Any, ...]", np.random.get_state())  # noqa: NPY002 - the legacy tuple
    before = state[1].copy()
    beliefplan.simulate(problem, plan, episodes=50, seed=1)
    np.testing.assert_array_equal(cast("tuple[Any, ...]", np.random.get_state())[1], before)  # noqa: NPY002


def test_result_fields_are_consistent() -> None:
    problem = beliefplan.make("tiger")
    res = beliefplan.simulate(problem, beliefplan.plan(problem, horizon=2), episodes=400, seed=5)
    assert res.episodes == 400 and res.costs.shape == (400,)
    assert res.mean_cost == pytest.approx(float(res.costs.mean()))
    assert res.stderr == pytest.approx(float(res.costs.std(ddof=1) / np.sqrt(400)))
    lo, hi = res.ci95
    assert lo < res.mean_cost < hi
    assert set(res.to_dict()) >= {"episodes", "planned_cost", "mean_cost", "stderr", "ci95"}


@pytest.mark.parametrize("episodes", [0, -3, 2.5])
def test_bad_episode_count_raises(episodes: Any) -> None:
    problem = beliefplan.make("tiger")
    with pytest.raises(InvalidProblem, match="episodes"):
        beliefplan.simulate(problem, beliefplan.plan(problem, horizon=1), episodes=episodes)
