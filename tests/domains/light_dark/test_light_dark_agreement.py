"""Light-dark: the plan's expected cost is what the world realizes (issue 23), over the allowed box.

The planner's value must be the expectation of the realized cost of following the plan.  Checked
three ways: an independent Monte Carlo of the plan written here with plain numpy (the robot's physics
and Kalman filter, not the library's simulator); the library's :func:`beliefplan.simulate`, as a
Hypothesis property over every parameter of the domain in its declared range; and the exact expected
distance over a cell (:mod:`domains.light_dark.cells`) against closed forms and 2-D quadrature.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from parameter_fuzz import inside

import beliefplan
from beliefplan.plans.nodes import LeafNode
from domains.light_dark import LightDark
from domains.light_dark import problem as L
from domains.light_dark.cells import CellBelief, mean_distance

ISSUE = {"motion_noise": 10.0, "initial_std": 100.0}  # issue 23's case: planned 6,749, realized 12,787


def independent_mc(p: LightDark, plan: Any, episodes: int, seed: int) -> tuple[float, float]:
    """The mean realized cost of ``plan`` and its standard error, by a vectorized simulation of the world.

    The true position starts ``N(start, initial_std^2 I)`` and the estimate at ``start``; a look drives
    by the estimate to the target (the true position moves as much, plus motion noise of variance
    ``motion_noise^2 * hop`` per axis), measures ``z = x + N(0, sigma(x_target)^2 I)`` and updates the
    estimate by the scalar Kalman filter (every covariance is a multiple of the identity); the branch
    is the one whose box holds the estimate; "go-to-goal" pays ``move * d + miss * (|x - est|^2 +
    2 motion_noise^2 d)``, ``d = |goal - est|``.
    """
    rng = np.random.default_rng(seed)
    start, goal = np.array(p.start, float), np.array(p.goal, float)
    x = start + rng.normal(0.0, p.initial_std, size=(episodes, 2))
    est = np.tile(start, (episodes, 1))
    var = np.full(episodes, p.initial_std**2)
    cost = np.zeros(episodes)

    def walk(node: Any, idx: np.ndarray, pose: Any) -> None:
        if len(idx) == 0:
            return
        if isinstance(node, LeafNode):
            d = np.hypot(*(goal - est[idx]).T)
            miss = np.sum((x[idx] - est[idx]) ** 2, axis=1)
            cost[idx] += p.move_cost * d + p.miss_cost * (miss + 2.0 * p.motion_noise**2 * d)
            return
        t = np.array(node.action.target, float)
        hop = math.hypot(t[0] - pose[0], t[1] - pose[1])
        cost[idx] += p.move_cost * hop + p.look_cost
        q = p.motion_noise**2 * hop
        x[idx] += t - est[idx]
        if q:
            x[idx] += rng.normal(0.0, math.sqrt(q), size=(len(idx), 2))
        prior, r = var[idx] + q, p.noise_sd(t[0]) ** 2
        z = x[idx] + rng.normal(0.0, math.sqrt(r), size=(len(idx), 2))
        k = prior / (prior + r)
        est[idx] = t + k[:, None] * (z - t)
        var[idx] = r * prior / (prior + r)
        taken = np.zeros(len(idx), bool)
        for b in node.branches:
            inside = np.ones(len(idx), bool)
            for axis, name in enumerate(("x", "y")):
                ranges = b.when.range_of(name)
                v = est[idx, axis]
                inside &= np.any([(v >= lo) & (v < hi) for lo, hi in ranges], axis=0)
            chosen = inside & ~taken
            taken |= chosen
            walk(b.node, idx[chosen], node.action.target)
        assert taken.all(), "an estimate that no branch of the plan covers"

    walk(plan.root, np.arange(episodes), p.start)
    return float(cost.mean()), float(cost.std(ddof=1) / math.sqrt(episodes))


def _agrees(planned: float, mean: float, stderr: float) -> bool:
    """``|z| < 4``, with room for rounding when the cost does not vary."""
    return abs(mean - planned) <= 4.0 * stderr + 1e-9 * (1.0 + abs(planned))


@pytest.mark.parametrize("kw, horizon, episodes", [
    pytest.param({}, 2, 40_000, id="defaults-h2"),
    pytest.param(ISSUE, 2, 400_000, marks=pytest.mark.slow, id="issue-h2-400k"),
    pytest.param(ISSUE, 2, 40_000, marks=pytest.mark.slow, id="issue-h2"),
    pytest.param({}, 3, 400_000, marks=pytest.mark.slow, id="defaults-h3-400k"),
    pytest.param({"motion_noise": 0.1}, 2, 400_000, marks=pytest.mark.slow, id="motion-h2-400k"),
    pytest.param({"n_outcomes": 1, "initial_std": 5.0}, 2, 400_000, marks=pytest.mark.slow,
                 id="one-bin-400k"),
])
def test_plan_is_what_an_independent_simulation_realizes(kw: dict, horizon: int, episodes: int) -> None:
    """The planned cost is within 4 standard errors of the plain-numpy simulation of the plan.

    Before issue 23's fix the final drive was charged at each cell's mean estimate: the issue's case
    planned 6,749.27 where this simulation gives 13,606 +- 32 (400,000 episodes), and the defaults at
    h = 3 planned 9.087975 against 9.092318 +- 0.0016 (z = 2.7)."""
    p = LightDark(**kw)
    plan = beliefplan.plan(p, horizon=horizon)
    mean, stderr = independent_mc(p, plan, episodes, seed=7)
    assert _agrees(plan.expected_cost, mean, stderr), (plan.expected_cost, mean, stderr)


# ------------------------------------------------------------ the property over the allowed box
@st.composite
def allowed_problems(draw: Any) -> tuple[dict, int]:
    """Parameters anywhere in light-dark's declared ranges, on a grid of at most 6 viewpoints (the size
    limits are the planner's time, not the model's validity), and a horizon of 1 or 2.

    Half the draws keep every number within 1e-2..1e2 of the defaults' scale, where looking pays (most
    draws over the whole box decide at once: 31 of 150 looked)."""
    moderate = draw(st.booleans())
    big, small = (100.0, 0.01) if moderate else (L.MAX_LENGTH, L.MIN_LENGTH)
    spacing = draw(inside(small, big))
    counts = [draw(st.integers(1, max(1, min(n, 1 + int(2 * big / spacing))))) for n in (3, 2)]
    corner = [draw(st.floats(-big, big - (c - 1) * spacing)) for c in counts]
    ends = [min(big, corner[i] + (counts[i] - 1) * spacing) for i in range(2)]
    bounds = (corner[0], ends[0], corner[1], ends[1])
    coordinate = inside(-big, big)
    kw = {
        "start": (draw(coordinate), draw(coordinate)),
        "goal": (draw(coordinate), draw(coordinate)),
        "light_x": draw(coordinate),
        "sigma_min": draw(inside(small, big)),
        "noise_gain": draw(inside(0.0, big)),
        "initial_std": draw(inside(small, big)),
        "spacing": spacing,
        "bounds": bounds,
        "move_cost": draw(inside(0.0, big if moderate else L.MAX_COST)),
        "look_cost": draw(inside(0.0, big if moderate else L.MAX_COST)),
        "miss_cost": draw(inside(0.0, big if moderate else L.MAX_COST)),
        "motion_noise": draw(st.one_of(st.just(0.0), inside(0.0, big))),
        "n_outcomes": draw(st.integers(1, 3)),
        "decide_below": draw(inside(0.0, big**2)),
    }
    return kw, draw(st.integers(1, 2))


def _check_agreement(kw: dict, horizon: int, episodes: int) -> None:
    p = LightDark(**kw)
    plan = beliefplan.plan(p, horizon=horizon)
    res = beliefplan.simulate(p, plan, episodes=episodes, seed=2023)
    assert math.isfinite(plan.expected_cost)
    assert _agrees(plan.expected_cost, res.mean_cost, res.stderr), (plan.expected_cost, res.mean_cost,
                                                                      res.stderr)


_ISSUE_EXAMPLE = ({"motion_noise": 10.0, "initial_std": 100.0}, 2)


@settings(max_examples=1, deadline=None)
@example(case=_ISSUE_EXAMPLE)
@given(case=allowed_problems())
def test_simulation_agrees_with_the_plan_over_the_allowed_box(case: tuple[dict, int]) -> None:
    """The default twin: one drawn problem and the issue's case, 100 episodes each."""
    _check_agreement(*case, episodes=100)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@example(case=_ISSUE_EXAMPLE)
@example(case=({}, 2))
@given(case=allowed_problems())
def test_simulation_agrees_with_the_plan_over_the_allowed_box_thoroughly(case: tuple[dict, int]) -> None:
    _check_agreement(*case, episodes=400)


# ------------------------------------------------------------ the expected distance over a cell
def _quadrature(c: Any, a: Any, lo: Any, hi: Any) -> float:
    """``E|c - diag(a) w|`` by scipy's adaptive 2-D quadrature over the box, split at the kink."""
    from scipy import integrate

    def cdf(v: float) -> float:
        return 0.5 * math.erfc(-v / math.sqrt(2.0))

    z = [cdf(hi[i]) - cdf(lo[i]) for i in range(2)]
    lo2, hi2 = [max(v, -12.0) for v in lo], [min(v, 12.0) for v in hi]

    def f(w2: float, w1: float) -> float:
        density = math.exp(-0.5 * (w1 * w1 + w2 * w2)) / (2 * math.pi)
        return math.hypot(c[0] - a[0] * w1, c[1] - a[1] * w2) * density

    v, _ = integrate.dblquad(f, lo2[0], hi2[0], lo2[1], hi2[1], epsabs=0.0, epsrel=1e-10)
    return v / (z[0] * z[1])


def test_mean_distance_closed_forms() -> None:
    """The Rayleigh mean sigma sqrt(pi/2) at the centre of a whole isotropic normal, and the Rice mean
    sigma sqrt(pi/2) L_1/2(-nu^2 / (2 sigma^2)) off it (Rice 1944), computed with scipy's Bessel I."""
    from scipy import special

    inf = math.inf
    v, bound = mean_distance([[0.0, 0.0]], [2.0, 2.0], [[-inf, -inf]], [[inf, inf]])
    assert abs(v[0] - 2.0 * math.sqrt(math.pi / 2)) <= 4e-16 * v[0] and bound[0] < 1e-15 * v[0]
    for nu, sigma in ((3.0, 1.0), (0.5, 2.0), (40.0, 0.3)):
        x = nu**2 / (4 * sigma**2)  # L_1/2(-2x) = e^-x [(1 + 2x) I0(x) + 2x I1(x)]
        rice = sigma * math.sqrt(math.pi / 2) * ((1 + 2 * x) * special.i0e(x) + 2 * x * special.i1e(x))
        v, _ = mean_distance([[nu, 0.0]], [sigma, sigma], [[-inf, -inf]], [[inf, inf]])
        assert v[0] == pytest.approx(rice, rel=1e-14)


_BOXES = dict(
    c=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    a=st.tuples(st.floats(0.05, 4), st.floats(0.05, 4)),
    cuts=st.lists(st.floats(-2.5, 2.5), min_size=4, max_size=4, unique=True),
    open_ends=st.tuples(st.booleans(), st.booleans()),
)


@settings(max_examples=1, deadline=None)
@example(c=(0.3, -0.2), a=(1.0, 2.0), cuts=[-0.4, 0.4, -0.5, 0.6], open_ends=(False, False))  # kink inside
@given(**_BOXES)
def test_mean_distance_against_quadrature(c: Any, a: Any, cuts: list, open_ends: Any) -> None:
    """Any box, the point inside it or not, against scipy's 2-D quadrature; the stated bound is tiny."""
    _check_box(c, a, cuts, open_ends)


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(**_BOXES)
def test_mean_distance_against_quadrature_thoroughly(c: Any, a: Any, cuts: list, open_ends: Any) -> None:
    _check_box(c, a, cuts, open_ends)


def _check_box(c: Any, a: Any, cuts: list, open_ends: Any) -> None:
    lo = [min(cuts[0], cuts[1]), min(cuts[2], cuts[3])]
    hi = [max(cuts[0], cuts[1]), max(cuts[2], cuts[3])]
    if open_ends[0]:
        lo[0] = -math.inf
    if open_ends[1]:
        hi[1] = math.inf
    v, bound = mean_distance([c], a, [lo], [hi])
    assert bound[0] <= 1e-14 * v[0]
    assert v[0] == pytest.approx(_quadrature(c, a, lo, hi), rel=1e-8)


def test_outcomes_carry_their_cells_and_average_to_the_whole() -> None:
    """Every outcome is a CellBelief whose cells make up the estimate's whole distribution: the
    probability-weighted expected distances equal the Rice mean of the unbinned estimate."""
    from scipy import special

    p = LightDark(n_outcomes=3)
    a = next(a for a in p.actions(p.initial_belief, p.start) if a.target == (3.0, 1.0))
    outs = p.outcomes(p.initial_belief, p.start, a)
    cells = [o.belief for o in outs if isinstance(o.belief, CellBelief)]
    assert len(cells) == len(outs)
    goal = (p.goal[0] - 3.0, p.goal[1] - 1.0)
    total = sum(o.probability * b.mean_distance(goal) for o, b in zip(outs, cells))
    prior, r = p.initial_std**2, p.noise_sd(3.0) ** 2
    sigma = prior / math.sqrt(prior + r)  # the estimate's spread: K sqrt(S)
    x = math.hypot(*goal) ** 2 / (4 * sigma**2)
    rice = sigma * math.sqrt(math.pi / 2) * ((1 + 2 * x) * special.i0e(x) + 2 * x * special.i1e(x))
    assert total == pytest.approx(rice, rel=1e-12)
    # and each is above the distance at its cell's mean (Jensen), which the planner charged before
    for b in cells:
        assert b.mean_distance(goal) >= math.hypot(goal[0] - b.mean[0], goal[1] - b.mean[1]) - 1e-12
