"""Budgets that hold (issue 23): ``--time-budget`` bounds the whole command, simulation included.

The property checked by default is the reservation itself (the plan a budget
returns is small enough to write in the rest of it) and the partial
simulation; the slow case times the command that took 12 s under a 2 s budget.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from cli_contract import assert_contract, cli, run_main, strict_json

import beliefplan
from beliefplan._budget import SECONDS_PER_NODE
from beliefplan.simulate import MAX_EPISODES


def write_pomdp(path, n_obs: int, seed: int = 0) -> None:
    """A finite POMDP of 3 states and 3 actions with ``n_obs`` observations, all of them distinct
    (random rows), so that a plan of horizon 2 holds about ``n_obs**2`` nodes."""
    rng = np.random.default_rng(seed)
    lines = ["discount: 0.95", "values: reward", "states: 3", "actions: 3", f"observations: {n_obs}",
             "start: uniform"]
    for a in range(3):
        lines += [f"T: {a}", "identity" if a == 0 else "uniform"]
    for a in range(3):
        lines.append(f"O: {a}")
        for _ in range(3):
            row = np.round(rng.dirichlet(np.ones(n_obs)), 12)
            row[-1] = 1.0 - row[:-1].sum()
            lines.append(" ".join(repr(float(x)) for x in row))
    for a in range(3):
        for s in range(3):
            lines.append(f"R: {a} : {s} : * : * {float(rng.normal()):.3f}")
    path.write_text("\n".join(lines) + "\n")


def test_a_budget_returns_a_plan_small_enough_to_write_in_it(tmp_path):
    path = tmp_path / "obs64.pomdp"
    write_pomdp(path, 64)
    problem = beliefplan.make("pomdp-file", path=str(path))
    full = beliefplan.plan(problem, horizon=2)
    budget = 0.2
    assert full.tree_size() * SECONDS_PER_NODE > budget  # the whole plan would not fit
    t0 = time.perf_counter()
    cut = beliefplan.plan(problem, horizon=2, time_budget=budget)
    assert cut.stats.budget_exhausted
    assert cut.tree_size() * SECONDS_PER_NODE + (time.perf_counter() - t0) <= budget * 1.5
    assert cut.expected_cost >= full.expected_cost - 1e-9  # an estimate, covered by its bound
    assert cut.expected_cost - cut.bound <= full.expected_cost + 1e-9


def test_without_a_budget_the_plan_is_whole(tmp_path):
    path = tmp_path / "obs8.pomdp"
    write_pomdp(path, 8)
    problem = beliefplan.make("pomdp-file", path=str(path))
    a = beliefplan.plan(problem, horizon=2)
    b = beliefplan.plan(problem, horizon=2, time_budget=30)
    assert not b.stats.budget_exhausted and a.expected_cost == b.expected_cost


@pytest.mark.slow
def test_plan_under_a_two_second_budget_takes_about_two_seconds(tmp_path):
    path = tmp_path / "obs256.pomdp"
    write_pomdp(path, 256)
    args = ("plan", str(path), "--horizon", "2", "--time-budget", "2", "--json")
    t0 = time.perf_counter()
    proc = cli(*args)
    wall = time.perf_counter() - t0
    assert_contract(proc, args)
    assert proc.returncode == 0 and wall < 2 + 2.5, wall  # 12.1 s before the reserve; start-up ~1 s
    out = strict_json(proc.stdout)
    assert out["stats"]["budget_exhausted"]


# ------------------------------------------------------------------ simulation
@pytest.fixture(scope="module")
def tiger():
    problem = beliefplan.make("tiger")
    return problem, beliefplan.plan(problem, horizon=3)


def test_a_simulation_under_a_time_budget_is_partial_and_says_so(tiger):
    problem, p = tiger
    t0 = time.perf_counter()
    res = beliefplan.simulate(problem, p, episodes=MAX_EPISODES, seed=1, time_budget=0.1)
    assert time.perf_counter() - t0 < 1.0
    assert res.partial and 1 <= res.episodes < res.requested == MAX_EPISODES
    assert res.to_dict()["partial"] is True and res.costs.shape == (res.episodes,)
    whole = beliefplan.simulate(problem, p, episodes=res.episodes, seed=1)
    assert not whole.partial and np.array_equal(whole.costs, res.costs)  # the same draws, cut short


def test_too_many_episodes_are_refused_before_any_work(tiger):
    problem, p = tiger
    with pytest.raises(beliefplan.InvalidProblem, match="at most 1,000,000"):
        beliefplan.simulate(problem, p, episodes=MAX_EPISODES + 1, seed=1)
    args = ("simulate", "tiger", "--episodes", "10000000", "--seed", "1")
    proc = run_main(*args)
    assert_contract(proc, args)
    assert proc.returncode == 2 and "at most 1,000,000" in proc.stderr


def test_simulate_on_the_command_line_stops_at_its_budget():
    args = ("simulate", "tiger", "--horizon", "3", "--episodes", "1000000", "--seed", "1", "--time-budget",
            "0.3", "--json")
    t0 = time.perf_counter()
    proc = run_main(*args)
    assert time.perf_counter() - t0 < 2.0
    assert_contract(proc, args)
    out = strict_json(proc.stdout)
    assert out["partial"] is True and out["episodes"] < out["requested"] == 1_000_000
