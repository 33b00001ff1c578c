"""The corridor domain (Fig. 1-2 in one dimension)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import beliefplan
from beliefplan.beliefs import discretize_normal
from beliefplan.errors import InvalidProblem
from beliefplan.termination import DETOUR, PASS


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


def test_unknown_parameter_is_refused():
    # bad values of known parameters: test_bad_parameters_are_named
    with pytest.raises(InvalidProblem):
        beliefplan.make("corridor", wheels=3)


def _with_hints(problem, hints_type):
    """``problem`` with its search hints replaced by an instance of ``hints_type`` (a CorridorBounds)."""
    hints = hints_type(problem)
    problem.branch_bounds = hints
    problem.capabilities = tuple(hints if isinstance(c, beliefplan.SearchHints) else c
                                 for c in problem.capabilities)
    return problem


def test_cheap_action_bounds_never_change_the_optimum():
    from domains.corridor import Corridor
    from domains.corridor.bounds import CorridorBounds

    class NoActionBound(CorridorBounds):  # the same hints without the cheap bound
        def action_lower_bound(self, belief, pose, action, horizon):
            return -math.inf

    class Counting(CorridorBounds):
        calls = 0

        def action_lower_bound(self, belief, pose, action, horizon):
            Counting.calls += 1
            return super().action_lower_bound(belief, pose, action, horizon)

    params = dict(spacing=1.0, bins=3)
    counted = _with_hints(Corridor(**params), Counting)
    with_bound = beliefplan.plan(counted, horizon=2, hill_climb=False)
    without = beliefplan.plan(_with_hints(Corridor(**params), NoActionBound), horizon=2, hill_climb=False)
    off = beliefplan.plan(_with_hints(Corridor(**params), NoActionBound), horizon=2, hill_climb=False,
                          branch_and_bound=False)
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
        assert counted.branch_bounds.action_lower_bound(b, x, a, 1) <= q + 1e-9


# --------------------------------------------------------------------------
# The bounds and the vectorized prediction (issue 9: corridor's default plan)

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from beliefplan import GaussianBelief  # noqa: E402
from domains.corridor import Corridor  # noqa: E402

EXHAUSTIVE = dict(hill_climb=False, branch_and_bound=False)


@st.composite
def small_corridors(draw, max_viewpoints=7, max_bins=3):
    """A random small corridor, a random belief over the width and a pose on the grid."""
    u = lambda lo, hi: draw(st.floats(lo, hi, allow_nan=False))  # noqa: E731
    gap = u(2.0, 4.0)
    n = draw(st.integers(2, max_viewpoints - 1))
    prob = Corridor(
        gap_position=gap, spacing=gap / n * 0.99, robot_width=u(0.6, 1.2), delta=u(0.02, 0.3),
        sigma0=u(0.005, 0.05), sigma_per_m=u(0.0, 0.1), move_cost=u(0.5, 2.0),
        observe_cost=u(0.0, 0.6), after_gap=u(0.0, 12.0), side=u(1.0, 8.0),
        detour_rest=u(0.0, 10.0), bins=draw(st.integers(1, max_bins)),
    )
    sd = u(0.03, 0.3)  # mostly undecided beliefs: the mean within 2.5 sd of the robot's width
    belief = GaussianBelief([prob.robot_width + sd * u(-2.5, 2.5)], [[sd**2]])
    pose = draw(st.sampled_from(prob.viewpoints[:-1]))
    return prob, belief, pose


def _exact_q(prob, belief, pose, action, horizon):
    """Q of an action from the exhaustive search of its outcomes."""
    return prob.action_cost(belief, pose, action) + sum(
        o.probability
        * beliefplan.plan(prob, horizon=horizon - 1, belief=o.belief, pose=o.pose, **EXHAUSTIVE).expected_cost
        for o in prob.outcomes(belief, pose, action)
    )


def _check_bounds(prob, belief, pose, horizon, exact_to):
    v = beliefplan.plan(prob, horizon=horizon, belief=belief, pose=pose, **EXHAUSTIVE).expected_cost
    tol = 1e-9 * (1 + abs(v))
    lb = prob.branch_bounds.lower_bound(belief, pose, horizon)
    assert lb <= v + tol
    if horizon <= exact_to:
        assert lb == pytest.approx(v, abs=1e-6)
    looks = []
    for a in prob.actions(belief, pose):
        q = _exact_q(prob, belief, pose, a, horizon)
        looks.append(q)
        alb = prob.branch_bounds.action_lower_bound(belief, pose, a, horizon)
        assert alb <= q + 1e-9 * (1 + abs(q))
        if horizon <= exact_to:
            assert alb == pytest.approx(q, abs=1e-6)
    q_wide = prob.p_wide(belief)
    if prob.delta < q_wide < 1 - prob.delta:  # the analytic bound of the plans that look first
        mu, var = np.array(belief.mean[0]), np.array(belief.cov[0, 0])
        cont = float(prob.branch_bounds.continuation(mu, var, np.array(float(pose)), horizon))
        assert cont <= min(looks) + 1e-9 * (1 + abs(cont))


@settings(max_examples=40)
@given(small_corridors(), st.integers(1, 2))
def test_bounds_are_admissible_and_exact_up_to_two_steps(case, horizon):
    prob, belief, pose = case
    _check_bounds(prob, belief, pose, horizon, exact_to=2)


@settings(max_examples=8)
@given(small_corridors(max_viewpoints=4, max_bins=2))
def test_bounds_are_admissible_with_three_steps(case):
    # the first horizon where the analytic pass-probability bound enters the action bound
    prob, belief, pose = case
    _check_bounds(prob, belief, pose, 3, exact_to=2)


@settings(max_examples=40)
@given(small_corridors(), st.integers(1, 2), st.booleans())
def test_default_plan_equals_the_exhaustive_one(case, horizon, hill_climb):
    prob, belief, pose = case
    exact = beliefplan.plan(prob, horizon=horizon, belief=belief, pose=pose, **EXHAUSTIVE)
    opts = {} if not hill_climb else {"hill_climb": True}
    fast = beliefplan.plan(prob, horizon=horizon, belief=belief, pose=pose, **opts)
    assert fast.expected_cost == pytest.approx(exact.expected_cost, abs=1e-9)
    if fast.first_action != exact.first_action:  # only a tie may choose otherwise
        a = fast.first_action
        if isinstance(a, beliefplan.Decision):
            q = prob.decision_cost(belief, pose, a)
        else:
            q = _exact_q(prob, belief, pose, a, horizon)
        assert q == pytest.approx(exact.expected_cost, abs=1e-9)


@settings(max_examples=50)
@given(st.floats(0.3, 1.7), st.floats(1e-4, 0.2), st.integers(0, 19), st.integers(1, 7))
def test_outcomes_are_filterpys_update_to_the_bit(mu, sd, i, bins):
    # the vectorized prediction against the validated path it replaced
    prob = Corridor(bins=bins)
    b = GaussianBelief([mu], [[sd**2]])
    a = prob.actions(b, 0.0)[i]
    r = prob.noise_sd(a.target) ** 2
    probs, zs = discretize_normal(mu, math.sqrt(sd**2 + r), bins)
    reference, _ = b.update_batch(zs, [[r]])
    outs = prob.outcomes(b, 0.0, a)
    assert [o.probability for o in outs] == probs.tolist()
    assert [o.belief.mean.tolist() for o in outs] == [p.mean.tolist() for p in reference]
    assert [o.belief.cov.tolist() for o in outs] == [p.cov.tolist() for p in reference]
    assert [o.belief for o in outs] == reference
    assert all(o.pose == a.target for o in outs)
    # and those of the core's sensor part, which the fast path stands for
    core = beliefplan.LinearGaussianMeasurement(r, bins=bins, name="w").predict(b)
    assert [o.probability for o in outs] == core.probabilities.tolist()
    assert [o.belief.mean.tolist() for o in outs] == [p.mean.tolist() for p in core.beliefs]
    assert [o.belief.cov.tolist() for o in outs] == [p.cov.tolist() for p in core.beliefs]
    # labels name the bin and its posterior mean, as they always have
    assert [o.label for o in outs] == [f"bin{k} w~{o.belief.mean[0]:.4f}" for k, o in enumerate(outs)]


class _PassIsFree(Corridor):
    """Passing costs 0, detouring 1, looking nothing: the optimum is 1 - the most probable pass."""

    def pass_time(self, x, p_wide):
        return 0.0

    def detour_time(self, x):
        return 1.0


@settings(max_examples=30)
@given(small_corridors(max_viewpoints=5, max_bins=3), st.integers(1, 3))
def test_pass_probability_bound_holds_for_the_plan_that_maximizes_it(case, horizon):
    prob, belief, pose = case
    params = {k: getattr(prob, k) for k in (
        "gap_position", "robot_width", "delta", "sigma0", "sigma_per_m", "spacing", "bins")}
    free = _PassIsFree(**params, move_cost=1e-12, observe_cost=0.0)
    if not free.delta < free.p_wide(belief) < 1 - free.delta:
        return
    best = 1.0 - beliefplan.plan(free, horizon=horizon, belief=belief, pose=pose, **EXHAUSTIVE).expected_cost
    mu, var = np.array(belief.mean[0]), np.array(belief.cov[0, 0])
    assert best <= float(free.branch_bounds.pass_probability(mu, var, horizon)) + 1e-9


def test_pass_probability_bound_covers_the_normal_and_its_contractions():
    from domains.corridor.bounds import pass_probability_bound

    t = np.linspace(-1.0, 8.0, 200)
    bound = pass_probability_bound(t)
    assert np.all(bound[t <= 0] == 1.0)
    # N(0, 1) is dominated by itself
    assert np.all(bound >= stats.norm.sf(t))
    # so is the two-point contraction at E[Z | Z >= a], E[Z | Z < a]: it reaches E[Z | Z >= a]
    for a in (-1.0004, 0.0005, 0.5003, 2.0007, 4.0005):  # off the table's grid
        top = stats.norm.pdf(a) / stats.norm.sf(a)
        assert pass_probability_bound(np.array([top]))[0] >= stats.norm.sf(a)
    assert np.all(np.diff(bound) <= 0)


@pytest.mark.parametrize(
    "width, cost, first",
    [(0.8, 16.685893644526725, "look@7.5"), (0.9, 18.212741334533817, "look@8.5"),
     (0.95, 19.29777472168897, "look@8"), (1.0, 19.6619037896906, "detour")],
)
def test_default_plan_at_horizon_3_is_the_one_measured_before_the_bounds(width, cost, first):
    # values of the exhaustive search at commit 85b1192 (before the tight bounds)
    p = beliefplan.plan(beliefplan.make("corridor", robot_width=width), horizon=3)
    assert p.expected_cost == pytest.approx(cost, abs=1e-9)
    assert p.first_action.name == first
    assert p.stats.nodes_expanded <= 100  # 1440-3361 before: the bounds cut nearly everything


def test_decision_cost_range_covers_a_grid_that_ends_short_of_the_gap():
    # a 2 m gap, 0.99 m spacing: the last viewpoint is 1.98, not gap - spacing = 1.01; the lower
    # end of the range once assumed the latter, and branch-and-bound (value_bounds) lost the optimum
    prob = Corridor(gap_position=2.0, spacing=0.99, robot_width=1.0, delta=0.125, sigma0=0.03125,
                    sigma_per_m=0.0625, observe_cost=0.0, after_gap=0.0, side=1.0, detour_rest=0.0,
                    bins=1)
    b = GaussianBelief([1.25], [[0.0625]])
    lo, hi = prob.costs.decision_cost_range
    assert lo <= prob.pass_time(prob.viewpoints[-1], 1.0)
    fast = beliefplan.plan(prob, horizon=1, belief=b, pose=0.0)
    exact = beliefplan.plan(prob, horizon=1, belief=b, pose=0.0, **EXHAUSTIVE)
    assert fast.expected_cost == pytest.approx(exact.expected_cost, abs=1e-9)  # 2.0, look@1.98
    assert fast.first_action.name == "look@1.98"


# --------------------------------------------------------------------------
# The core's shared parts: Fig. 2's rule, bin_index, parameter validation


@settings(max_examples=60)
@given(st.floats(1e-3, 0.499), st.floats(0.3, 1.7), st.floats(1e-3, 0.5), st.integers(1, 3))
def test_termination_is_the_core_threshold_rule(delta, mu, sd, horizon):
    import domains.corridor as corridor

    prob = Corridor(delta=delta)
    rule = beliefplan.ThresholdRule(delta)
    b = GaussianBelief([mu], [[sd**2]])
    p = prob.p_wide(b)
    assert prob.rule == rule
    assert tuple(prob.decisions(b, 0.0)) == rule.decisions(p)
    assert prob.final_decision(b, 0.0) == rule.final_decision(p)
    assert corridor.PASS is PASS and corridor.DETOUR is DETOUR
    # a node the rule decides is valued by its decision in the bound too
    final = rule.final_decision(p)
    if final is not None:
        assert prob.branch_bounds.lower_bound(b, 0.0, horizon) == prob.decision_cost(b, 0.0, final)


def test_step_bins_a_measurement_as_the_standardized_predictive_did():
    # the rule step() used before bin_index: floor(n * Phi((z - mu) / sd)), the last bin closed
    rng = np.random.default_rng(2024)
    probs = {n: Corridor(bins=n) for n in range(1, 8)}
    for _ in range(400):
        n = int(rng.integers(1, 8))
        prob = probs[n]
        b = GaussianBelief([rng.uniform(0.5, 1.5)], [[rng.uniform(0.01, 0.3) ** 2]])
        x = float(rng.choice(prob.viewpoints))
        a = prob.actions(b, 0.0)[prob.viewpoints.index(x)]
        world = float(b.sample(rng)[0])
        seed = int(rng.integers(2**32))
        z = world + np.random.default_rng(seed).normal(0.0, prob.noise_sd(x))  # what step draws
        mu, var = float(b.mean[0]), float(b.cov[0, 0])
        sd = math.sqrt(var + prob.noise_sd(x) ** 2)
        k = min(int(stats.norm.cdf(z, mu, sd) * n), n - 1)
        step = prob.capability(beliefplan.Simulator).step(np.array([world]), b, 0.0, a,
                                                        np.random.default_rng(seed))
        assert step.label == prob.outcomes(b, 0.0, a)[k].label
        # the core's sensor part classifies the same measurement alike
        look = beliefplan.LinearGaussianMeasurement(prob.noise_sd(x) ** 2, bins=n, name="w")
        assert look.classify(b, [z]) == k


@pytest.mark.parametrize(
    "params, name",
    [
        ({"bins": "many"}, "bins"),
        ({"bins": 2.5}, "bins"),
        ({"bins": True}, "bins"),
        ({"bins": 0}, "bins"),
        ({"gap_std": -1}, "gap_std"),
        ({"gap_std": 0.0}, "gap_std"),
        ({"delta": 0.7}, "delta"),
        ({"delta": 0.5}, "delta"),
        ({"delta": 0.0}, "delta"),
        ({"sigma0": 0.0}, "sigma0"),
        ({"sigma_per_m": -0.1}, "sigma_per_m"),
        ({"observe_cost": -1.0}, "observe_cost"),
        ({"detour_rest": float("inf")}, "detour_rest"),
        ({"move_cost": float("nan")}, "move_cost"),
        ({"robot_width": "wide"}, "robot_width"),
        ({"gap_mean": float("nan")}, "gap_mean"),
        ({"spacing": 10.0}, "spacing"),
        ({"spacing": 20.0}, "spacing"),
    ],
)
def test_bad_parameters_are_named(params, name):
    with pytest.raises(InvalidProblem, match=rf"^corridor: {name} "):
        beliefplan.make("corridor", **params)


def test_edge_parameters_are_accepted():
    assert Corridor(bins=1).bins == 1
    assert Corridor(bins=4.0).bins == 4 and isinstance(Corridor(bins=4.0).bins, int)
    assert Corridor(observe_cost=0, sigma_per_m=0, after_gap=0, detour_rest=0).observe_cost == 0.0
    assert Corridor(delta=0.499).rule.delta == 0.499


# --------------------------------------------------------------------------
# Bad input never hangs and never lies (issue 14): sizes refused before any work, ranges that
# keep the arithmetic finite, and any value either refused by name or planned to a finite cost

import contextlib  # noqa: E402
import signal  # noqa: E402
import warnings  # noqa: E402

from domains.corridor import problem as corridor_problem  # noqa: E402


@contextlib.contextmanager
def _deadline(seconds: float):
    """Fail (TimeoutError) instead of hanging: the cases below once ran for minutes."""
    def expire(*_):
        raise TimeoutError(f"still working after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize(
    "params, message",
    [
        # the cases: 3.4 GB in 60 s; 10^10 viewpoints; OverflowError (34, 'Numerical result ...')
        ({"bins": 100_000_000}, r"bins must be a whole number in \[1, 25\], got 100000000$"),
        ({"spacing": 1e-9}, r"spacing must be a finite number in \[0.001, 1e\+06\], got 1e-09$"),
        ({"gap_position": 1e300}, r"gap_position must be a finite number in \[0.001, 1e\+06\], got 1e\+300$"),
        ({"gap_std": 1e300}, r"gap_std must be a finite number in \[0.001, 1e\+06\], got 1e\+300$"),
        # one past each limit, which the old checks accepted
        ({"bins": 26}, r"bins must be a whole number in \[1, 25\], got 26$"),
        ({"spacing": 0.049}, r"spacing 0.049 and gap_position 10 give 205 viewpoints; at most 200$"),
        ({"gap_position": 100.5}, r"spacing 0.5 and gap_position 100.5 give 201 viewpoints; at most 200$"),
        ({"spacing": 0.25, "bins": 13},
         r"bins 13 at 40 viewpoints \(spacing 0.25, gap_position 10\) give 520 outcomes per belief; "
         r"at most 500 \(viewpoints x bins\)$"),
        ({"spacing": 0.099}, r"bins 5 at 102 viewpoints .* give 510 outcomes per belief; at most 500"),
        # numbers out of their physical range, or too large for a float
        ({"gap_mean": -2e6}, r"gap_mean must be a finite number in \[-1e\+06, 1e\+06\], got -2000000.0$"),
        ({"sigma0": 1e-4}, r"sigma0 must be a finite number in \[0.001, 1e\+06\]"),
        ({"sigma_per_m": 1e7}, r"sigma_per_m must be a finite number in \[0, 1e\+06\]"),
        ({"move_cost": 1e300}, r"move_cost must be a finite number in \(0, 1e\+09\], got 1e\+300$"),
        ({"observe_cost": 2e9}, r"observe_cost must be a finite number in \[0, 1e\+09\]"),
        ({"delta": 1e-12}, r"delta must be a finite number in \[1e-09, 0.5\), got 1e-12$"),
        ({"bins": 10**400}, r"bins must be a whole number in \[1, 25\], got a number beyond 1e308$"),
        ({"side": -(10**400)}, r"side must be a finite number in \[0.001, 1e\+06\], got a number beyond"),
    ],
)
def test_sizes_and_ranges_are_refused_before_any_work(params, message, monkeypatch):
    def built(*args, **kwargs):
        raise AssertionError("the sensor was built before the parameters were checked")

    monkeypatch.setattr(corridor_problem, "LinearGaussianSensor", built)
    with _deadline(5), pytest.raises(InvalidProblem, match=rf"^corridor: {message}"):
        Corridor(**params)


@pytest.mark.parametrize(
    "params",
    [
        {"bins": 25}, {"spacing": 0.05 + 1e-12, "bins": 2}, {"spacing": 0.1, "bins": 5},
        {"gap_position": 1e6, "spacing": 1e6 / 150, "bins": 3, "gap_std": 1e6, "gap_mean": -1e6, "side": 1e6},
        {"gap_std": 1e-3, "sigma0": 1e-3, "sigma_per_m": 0.0, "robot_width": 1e-3, "delta": 1e-9},
        {"sigma_per_m": 1e6, "move_cost": 1e9, "observe_cost": 1e9, "after_gap": 1e6, "detour_rest": 1e6},
        {"gap_mean": 1e6, "gap_std": 1e6, "sigma0": 1e6, "delta": 0.5 - 1e-12},
    ],
)
def test_the_ends_of_the_ranges_plan_to_finite_costs_without_warnings(params):
    prob = Corridor(**params)
    assert len(prob.viewpoints) <= corridor_problem.MAX_VIEWPOINTS
    assert len(prob.viewpoints) * prob.bins <= corridor_problem.MAX_LOOK_OUTCOMES
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = beliefplan.plan(prob, horizon=1)
    assert math.isfinite(plan.expected_cost)


from parameter_fuzz import assert_refused_by_name_or_planned, inside, wild_parameters  # noqa: E402

_C = corridor_problem
_CORRIDOR_RANGES = {
    "gap_position": inside(_C.MIN_LENGTH, _C.MAX_LENGTH), "gap_mean": inside(-_C.MAX_LENGTH, _C.MAX_LENGTH),
    "gap_std": inside(_C.MIN_LENGTH, _C.MAX_LENGTH), "robot_width": inside(_C.MIN_LENGTH, _C.MAX_LENGTH),
    "delta": inside(_C.MIN_DELTA, 0.4999), "sigma0": inside(_C.MIN_LENGTH, _C.MAX_LENGTH),
    "sigma_per_m": inside(0.0, _C.MAX_LENGTH), "spacing": inside(_C.MIN_LENGTH, _C.MAX_LENGTH),
    "move_cost": inside(1e-300, _C.MAX_COST), "observe_cost": inside(0.0, _C.MAX_COST),
    "after_gap": inside(0.0, _C.MAX_LENGTH), "side": inside(_C.MIN_LENGTH, _C.MAX_LENGTH),
    "detour_rest": inside(0.0, _C.MAX_LENGTH), "bins": inside(1, _C.MAX_BINS, integer=True),
}


@settings(max_examples=50)
@given(wild_parameters(_CORRIDOR_RANGES))
def test_any_parameters_are_refused_by_name_or_plan_to_a_finite_cost(params):
    assert_refused_by_name_or_planned("corridor", Corridor, params)
