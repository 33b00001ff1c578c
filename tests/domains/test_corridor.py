"""The corridor domain (Fig. 1-2 in one dimension)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import beliefplan
from beliefplan.errors import InvalidProblem


def test_fig2_termination_cases():
    # (a) a surely wide gap is passed at once; (c) a surely narrow one is detoured.
    wide = beliefplan.make("corridor", gap_mean=1.5, gap_std=0.05)
    narrow = beliefplan.make("corridor", gap_mean=0.5, gap_std=0.05)
    for prob, decision in ((wide, "pass"), (narrow, "detour")):
        p = beliefplan.plan(prob, horizon=2)
        assert p.first_action.name == decision
        assert p.root.reason == "decided"


def test_uncertain_gap_is_observed_from_closer_than_the_start():
    prob = beliefplan.make("corridor")
    p = beliefplan.plan(prob, horizon=1, hill_climb=False)
    assert p.first_action.name.startswith("look@")
    assert p.first_action.target > 0  # moving in to see better pays
    # deciding now would cost more
    assert p.expected_cost < prob.detour_time(0.0)


def test_p_wide_matches_scipy():
    prob = beliefplan.make("corridor")
    b = prob.initial_belief
    expected = stats.norm.sf(prob.robot_width, b.mean[0], math.sqrt(b.cov[0, 0]))
    assert prob.p_wide(b) == pytest.approx(expected, rel=1e-12)


def test_outcomes_are_the_discretized_predictive_and_kalman_posteriors():
    prob = beliefplan.make("corridor", bins=7)
    b = prob.initial_belief
    a = prob.actions(b, 0.0)[10]
    outs = prob.outcomes(b, 0.0, a)
    assert sum(o.probability for o in outs) == pytest.approx(1.0)
    # the posterior means average back to the prior mean (the bins keep the mean)
    assert sum(o.probability * o.belief.mean[0] for o in outs) == pytest.approx(b.mean[0])
    # each posterior equals an independent scalar Kalman update
    r = prob.noise_sd(a.target) ** 2
    s2 = b.cov[0, 0]
    for o in outs:
        assert o.belief.cov[0, 0] == pytest.approx(s2 * r / (s2 + r))


def test_exact_equals_exhaustive_and_hill_climbing_is_never_better():
    prob = beliefplan.make("corridor", spacing=1.0, bins=3)
    exact = beliefplan.plan(prob, horizon=2, hill_climb=False)
    naive = beliefplan.plan(prob, horizon=2, hill_climb=False, memoize=False, branch_and_bound=False)
    hc = beliefplan.plan(prob, horizon=2)
    assert exact.expected_cost == pytest.approx(naive.expected_cost, abs=1e-9)
    assert hc.expected_cost >= exact.expected_cost - 1e-9


def test_simulation_agrees_with_the_plan():
    prob = beliefplan.make("corridor", spacing=1.0)
    p = beliefplan.plan(prob, horizon=1, hill_climb=False)
    res = beliefplan.simulate(prob, p, episodes=3000, seed=np.random.default_rng(7))
    assert abs(res.z_score) < 4


@pytest.mark.parametrize(
    "params",
    [
        {"gap_std": 0.0},
        {"gap_std": -1.0},
        {"delta": 0.7},
        {"bins": 0},
        {"spacing": 20.0},
        {"move_cost": float("nan")},
        {"wheels": 3},
    ],
)
def test_bad_parameters(params):
    with pytest.raises(InvalidProblem):
        beliefplan.make("corridor", **params)


def test_cheap_action_bounds_never_change_the_optimum():
    from domains.corridor import Corridor

    class NoActionBound(Corridor):  # the same problem without the cheap bound
        def action_lower_bound(self, belief, pose, action, horizon):
            return -math.inf

    class Counting(Corridor):
        calls = 0

        def action_lower_bound(self, belief, pose, action, horizon):
            Counting.calls += 1
            return super().action_lower_bound(belief, pose, action, horizon)

    params = dict(spacing=1.0, bins=3)
    counted = Counting(**params)
    with_bound = beliefplan.plan(counted, horizon=2, hill_climb=False)
    without = beliefplan.plan(NoActionBound(**params), horizon=2, hill_climb=False)
    off = beliefplan.plan(NoActionBound(**params), horizon=2, hill_climb=False, branch_and_bound=False)
    assert Counting.calls > 0
    assert with_bound.expected_cost == pytest.approx(off.expected_cost, abs=1e-9)
    assert without.expected_cost == pytest.approx(off.expected_cost, abs=1e-9)
    assert with_bound.first_action == off.first_action
    # the bound is admissible: never above the action's exact value with one step left
    b, x = counted.initial_belief, 0.0
    for a in counted.actions(b, x):
        q = counted.action_cost(b, x, a) + sum(
            o.probability
            * beliefplan.plan(counted, horizon=0, belief=o.belief, pose=o.pose).expected_cost
            for o in counted.outcomes(b, x, a)
        )
        assert counted.action_lower_bound(b, x, a, 1) <= q + 1e-9
