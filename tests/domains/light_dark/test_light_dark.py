"""Light-dark (Platt et al. 2010): conformance, moving to sense, simulation, bad parameters,
admissible bounds and the default plan against the exhaustive search."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type,attr-defined,index,misc,union-attr"
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import spd_covariances

import beliefplan
from beliefplan import GaussianBelief
from beliefplan.errors import InvalidProblem
from beliefplan.registry import domain_names
from beliefplan.testing import check_domain
from domains.light_dark import GO, LightDark


def test_registered_and_conformant() -> None:
    assert "light-dark" in domain_names()
    p = beliefplan.make("light-dark")
    assert isinstance(p, LightDark)
    check_domain(p, horizon=1, episodes=20)


def test_moves_toward_the_light_before_deciding_when_that_pays() -> None:
    p = beliefplan.make("light-dark")
    plan = beliefplan.plan(p, horizon=1)
    # deciding blind costs move + miss_cost * trace(cov) = 2.83 + 20: the plan looks first
    assert plan.first_action != GO
    x, _ = plan.first_action.target
    assert abs(x - p.light_x) < abs(p.start[0] - p.light_x)
    assert plan.expected_cost < p.go_cost(p.initial_belief, p.initial_pose)


def test_decides_at_once_when_sensing_does_not_pay() -> None:
    p = beliefplan.make("light-dark", miss_cost=0.1)  # uncertainty is almost free
    plan = beliefplan.plan(p, horizon=2)
    assert plan.first_action == GO
    assert plan.expected_cost == pytest.approx(p.go_cost(p.initial_belief, p.initial_pose))


def test_outcomes_keep_the_mean_and_shrink_the_covariance() -> None:
    p = beliefplan.make("light-dark")
    a = next(a for a in p.actions(p.initial_belief, p.initial_pose) if a.target == (5.0, 2.0))
    outs = p.outcomes(p.initial_belief, p.initial_pose, a)
    assert len(outs) == p.n_outcomes**2
    assert sum(o.probability for o in outs) == pytest.approx(1.0)
    mean = sum(o.probability * o.belief.mean for o in outs)
    np.testing.assert_allclose(mean, 0.0, atol=1e-12)
    # Kalman: (1/s0^2 + 1/sigma^2)^-1 per axis
    expected = 1.0 / (1.0 / p.initial_std**2 + 1.0 / p.noise_sd(5.0) ** 2)
    for o in outs:
        np.testing.assert_allclose(np.diag(o.belief.cov), expected, rtol=1e-9)


@pytest.mark.parametrize("kw, episodes", [
    pytest.param({}, 400, id="still-400"),
    pytest.param({"motion_noise": 0.1}, 400, id="motion-400"),
    pytest.param({}, 1500, marks=pytest.mark.slow, id="still-1500"),
    pytest.param({"motion_noise": 0.1}, 1500, marks=pytest.mark.slow, id="motion-1500"),
])
def test_simulation_agrees_with_the_plan(kw: dict, episodes: int) -> None:
    p = beliefplan.make("light-dark", **kw)
    plan = beliefplan.plan(p, horizon=2 if not kw else 1)
    res = beliefplan.simulate(p, plan, episodes=episodes, seed=11)
    assert abs(res.mean_cost - plan.expected_cost) <= 4 * res.stderr


def test_plot(tmp_path) -> None:
    p = beliefplan.make("light-dark")
    out = tmp_path / "plan.png"
    p.plot_plan(beliefplan.plan(p, horizon=1), str(out))
    assert out.stat().st_size > 1000


# ------------------------------------------------------------ bounds
def _coord(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi).map(lambda v: round(v, 3))


@st.composite
def small_problems(draw: Any) -> tuple[LightDark, GaussianBelief, tuple[float, float], int]:
    """A light-dark problem on a coarse grid, a belief, a pose and a horizon small enough to solve exactly."""
    horizon = draw(st.integers(1, 3))
    spacing = 3.0 if horizon == 3 else draw(st.sampled_from([2.0, 3.0]))  # 6 or 12 viewpoints
    p = LightDark(
        goal=(draw(_coord(-1.0, 7.0)), draw(_coord(-2.0, 4.0))),
        light_x=draw(_coord(-1.0, 7.0)),
        sigma_min=draw(_coord(0.05, 1.0)),
        noise_gain=draw(_coord(0.0, 1.0)),
        spacing=spacing,
        move_cost=draw(_coord(0.0, 2.0)),
        look_cost=draw(_coord(0.0, 1.0)),
        miss_cost=draw(_coord(0.0, 20.0)),
        motion_noise=draw(st.sampled_from([0.0, 0.0, 0.05, 0.3])),
        n_outcomes=draw(st.integers(1, 2 if horizon == 3 else 3)),
        decide_below=draw(st.sampled_from([0.0, 0.02, 0.5])),
    )
    cov = np.array(draw(spd_covariances(2, min_eig=0.01, max_eig=3.0)))
    belief = GaussianBelief([draw(_coord(-2.0, 2.0)), draw(_coord(-2.0, 2.0))], cov)
    on_grid = tuple(float(v) for v in p.viewpoints[draw(st.integers(0, len(p.viewpoints) - 1))])
    pose = draw(st.one_of(st.just(on_grid), st.tuples(_coord(-1.0, 7.0), _coord(-2.0, 4.0))))
    return p, belief, pose, horizon


def _exact(p: LightDark, belief: GaussianBelief, pose: Any, horizon: int) -> float:
    """The optimum of eq. 3: every action, no branch-and-bound, no pruning (no bound is used)."""
    return beliefplan.plan(p, horizon=horizon, belief=belief, pose=pose,
                           hill_climb=False, branch_and_bound=False).expected_cost


def _tol(v: float) -> float:
    return 1e-9 * (1.0 + abs(v))


@settings(max_examples=settings.default.max_examples // 2)  # 12 by default, 100 in CI
@given(small_problems(), st.data())
def test_bounds_are_admissible(case: Any, data: Any) -> None:
    """lower_bound <= V <= value_bounds' upper end, and action_lower_bound <= Q, against the exact search."""
    p, b, x, h = case
    v = _exact(p, b, x, h)
    lo, hi = p.value_bounds(b, x, h)
    assert p.branch_bounds.lower_bound(b, x, h) <= v + _tol(v)
    assert lo <= v + _tol(v) and v <= hi + _tol(hi)
    actions = p.actions(b, x)
    a = actions[data.draw(st.integers(0, len(actions) - 1))]
    q = p.action_cost(b, x, a) + sum(
        o.probability * _exact(p, o.belief, o.pose, h - 1) for o in p.outcomes(b, x, a)
    )
    assert p.branch_bounds.action_lower_bound(b, x, a, h) <= q + _tol(q)


@settings(max_examples=25)
@given(small_problems())
def test_default_options_find_the_exhaustive_optimum(case: Any) -> None:
    """Hill-climbing, branch-and-bound (with the domain's bounds) and memo keep the optimum."""
    p, b, x, h = case
    h = min(h, 2)
    v = _exact(p, b, x, h)
    default = beliefplan.plan(p, horizon=h, belief=b, pose=x).expected_cost
    assert default == pytest.approx(v, rel=1e-9, abs=1e-9)
    bnb = beliefplan.plan(p, horizon=h, belief=b, pose=x, hill_climb=False).expected_cost
    assert bnb == pytest.approx(v, rel=1e-9, abs=1e-9)


@given(spd_covariances(2, min_eig=0.01, max_eig=3.0), st.integers(1, 4), _coord(-1.0, 7.0))
def test_outcome_offsets_within_max_offset(cov: Any, n: int, x: float) -> None:
    """Every bin's posterior offset is within the bound the lower bound subtracts from the drive."""
    p = LightDark(n_outcomes=n)
    b = GaussianBelief([0.0, 0.0], np.array(cov))
    a = min(p.actions(b, p.initial_pose), key=lambda a: abs(a.target[0] - x))
    reach = p.branch_bounds.max_offset(float(np.linalg.eigvalsh(b.cov)[-1]))
    for o in p.outcomes(b, p.initial_pose, a):
        assert math.hypot(*o.belief.mean) <= reach + 1e-12


def test_default_plan_is_the_exhaustive_optimum() -> None:
    """At the default grid and horizon the default options give the exhaustive plan (hill_climb=False),
    and at horizon 2 the search without any bound (no branch-and-bound) agrees too."""
    p = beliefplan.make("light-dark")
    h = p.default_horizon
    default = beliefplan.plan(p, horizon=h)
    exhaustive = beliefplan.plan(p, horizon=h, hill_climb=False)
    assert default.expected_cost == pytest.approx(exhaustive.expected_cost, rel=1e-12)
    assert default.first_action == exhaustive.first_action == next(
        a for a in p.actions(p.initial_belief, p.initial_pose) if a.target == (5.0, 1.0)
    )
    # the value is checked against an independent simulation in test_light_dark_agreement.py (9.092853
    # planned; 9.0879746 before issue 23 charged the final drive at each cell's mean estimate)
    p2 = beliefplan.make("light-dark")
    assert beliefplan.plan(p2, horizon=2).expected_cost == pytest.approx(_exact(
        p2, p2.initial_belief, p2.initial_pose, 2), rel=1e-12)


# ------------------------------------------------------------ the core's shared parts
@pytest.mark.parametrize(
    "kw, name",
    [
        ({"spacing": 0.0}, "spacing"),
        ({"spacing": -1.0}, "spacing"),
        ({"sigma_min": 0.0}, "sigma_min"),
        ({"sigma_min": -1.0}, "sigma_min"),
        ({"initial_std": float("nan")}, "initial_std"),
        ({"miss_cost": -1.0}, "miss_cost"),
        ({"light_x": "left"}, "light_x"),
        ({"light_x": float("inf")}, "light_x"),
        ({"noise_gain": -0.5}, "noise_gain"),
        ({"look_cost": -1.0}, "look_cost"),
        ({"motion_noise": True}, "motion_noise"),
        ({"decide_below": -0.1}, "decide_below"),
        ({"n_outcomes": "many"}, "n_outcomes"),
        ({"n_outcomes": 2.5}, "n_outcomes"),
        ({"n_outcomes": 0}, "n_outcomes"),
        ({"start": (1.0,)}, "start"),
        ({"goal": ("a", "b")}, "goal"),
        ({"bounds": (3.0, 1.0, 0.0, 1.0)}, "bounds"),
        ({"bounds": (0.0, 1.0)}, "bounds"),
        ({"spacing": 0.001}, "spacing"),
    ],
)
def test_bad_parameters_are_named(kw: dict, name: str) -> None:
    """Every bad parameter is refused by an InvalidProblem whose message names it."""
    with pytest.raises(InvalidProblem, match=rf"^light-dark: {name} "):
        beliefplan.make("light-dark", **kw)


def test_whole_float_n_outcomes_is_accepted() -> None:
    p = LightDark(n_outcomes=2.0)
    assert p.n_outcomes == 2 and isinstance(p.n_outcomes, int)


@pytest.mark.parametrize("n, motion_noise", [(1, 0.0), (2, 0.0), (3, 0.0), (4, 0.1)])
def test_step_bins_the_innovation_by_its_quantiles(n: int, motion_noise: float) -> None:
    """step's bin of a real measurement is floor(n * Phi(xi)) along each principal axis of S,
    computed here with scipy.stats (the rule before bin_index took np.searchsorted on the edges)."""
    from scipy import stats

    # under motion noise 4x4 outcomes need a coarser grid than the default's 35 viewpoints (issue 14)
    p = LightDark(n_outcomes=n, motion_noise=motion_noise, spacing=2.0 if motion_noise else 1.0)
    rng = np.random.default_rng(5)
    b = p.initial_belief
    for _ in range(200):
        a = p.actions(b, p.start)[int(rng.integers(len(p.viewpoints)))]
        world = (np.asarray(p.start) + b.sample(rng), np.asarray(p.start, float))
        seed = int(rng.integers(2**32))
        step = p.capability(beliefplan.Simulator).step(world, b, p.start, a, np.random.default_rng(seed))
        # the same draws as step: the motion noise (if any), then the measurement noise
        draw = np.random.default_rng(seed)
        target = np.asarray(a.target, float)
        x = world[0] + (target - world[1])
        prior = p.position_sensor.prior_cov(b, p.start, a.target)
        if motion_noise:
            x = x + draw.multivariate_normal(np.zeros(2), prior - b.cov)
        z = x + draw.normal(0.0, p.noise_sd(target[0]), size=2)
        lam, u = np.linalg.eigh(prior + np.eye(2) * p.noise_sd(target[0]) ** 2)
        xi = u.T @ (z - target) / np.sqrt(lam)
        i, j = (min(int(stats.norm.cdf(v) * n), n - 1) for v in xi)
        assert step.label == f"bin{i}{j}"


@pytest.mark.parametrize("motion_noise", [0.0, 0.2])
def test_predicted_belief_is_the_prior_of_the_look(motion_noise: float) -> None:
    """After the move: zero offset, the covariance grown by the motion noise; the outcomes average back."""
    p = LightDark(motion_noise=motion_noise)
    b = GaussianBelief([0.3, -0.2], [[0.5, 0.1], [0.1, 0.4]])
    a = next(a for a in p.actions(b, p.start) if a.target == (5.0, 1.0))
    prior = p.sensor.predicted_belief(b, p.start, a)
    d = math.hypot(5.0 - p.start[0], 1.0 - p.start[1])
    np.testing.assert_array_equal(prior.mean, [0.0, 0.0])
    np.testing.assert_allclose(prior.cov, b.cov + np.eye(2) * motion_noise**2 * d, rtol=1e-12)
    outs = p.outcomes(b, p.start, a)
    np.testing.assert_allclose(sum(o.probability * o.belief.mean for o in outs), prior.mean, atol=1e-12)


# ------------------------------------------------------------ bad input never hangs and never lies (issue 14)
from parameter_fuzz import assert_refused_by_name_or_planned, inside, wild_parameters  # noqa: E402

from domains.light_dark import problem as light_dark_problem  # noqa: E402

_L = light_dark_problem


@pytest.mark.parametrize(
    "kw, message",
    [
        # the cases: n_outcomes=1000000 hung; noise_gain=1e300 raised OverflowError (34, ...)
        ({"n_outcomes": 1_000_000}, r"n_outcomes must be a whole number in \[1, 12\], got 1000000$"),
        ({"noise_gain": 1e300}, r"noise_gain must be a finite number in \[0, 1e\+06\], got 1e\+300$"),
        # one past each limit, which the old checks accepted (they allowed 20000 viewpoints)
        ({"n_outcomes": 13}, r"n_outcomes must be a whole number in \[1, 12\], got 13$"),
        ({"bounds": (0, 6, -1, 4), "spacing": 0.25},
         r"spacing 0.25 over bounds \(0.0, 6.0, -1.0, 4.0\) gives 25 x 21 = 525 viewpoints; at most 500$"),
        ({"spacing": 0.1}, r"spacing 0.1 over bounds .* gives 61 x 41 = 2501 viewpoints; at most 500$"),
        ({"bounds": (0.0, 6.0, -1.0, 3.0), "spacing": 0.25},  # 425: within the grid, not with 3x3 bins
         None),
        ({"n_outcomes": 12, "bounds": (0, 6, -1, 4)},
         r"n_outcomes 12 \(144 outcomes per look\) at 42 viewpoints \(spacing 1, bounds \(0.0, 6.0, -1.0, "
         r"4.0\)\) gives 6048 outcomes per belief; at most 6000 \(viewpoints x n_outcomes\*\*2\)$"),
        ({"motion_noise": 0.1, "bounds": (0, 6, -1, 4)},
         r"spacing 1 over bounds .* gives 7 x 6 = 42 viewpoints; at most 40 under motion noise$"),
        ({"motion_noise": 0.1, "n_outcomes": 4},
         r"n_outcomes 4 .* gives 560 outcomes per belief; at most 360 under motion noise"),
        # numbers out of their physical range, or of the wrong kind
        ({"light_x": 1e300}, r"light_x must be a finite number in \[-1e\+06, 1e\+06\], got 1e\+300$"),
        ({"initial_std": 1e7}, r"initial_std must be a finite number in \[0.001, 1e\+06\]"),
        ({"sigma_min": 1e-4}, r"sigma_min must be a finite number in \[0.001, 1e\+06\]"),
        ({"miss_cost": 1e300}, r"miss_cost must be a finite number in \[0, 1e\+09\], got 1e\+300$"),
        ({"decide_below": 1e13}, r"decide_below must be a finite number in \[0, 1e\+12\]"),
        ({"motion_noise": 10**400}, r"motion_noise must be a finite number .*, got a number beyond 1e308$"),
        ({"start": (1e300, 0.0)}, r"start must be a pair of numbers in \[-1e\+06, 1e\+06\], got \(1e\+300,"),
        ({"start": ["1", "2"]}, r"start must be a pair of numbers"),
        ({"goal": "12"}, r"goal must be a pair of numbers"),
        ({"goal": np.zeros(3)}, r"goal must be a pair of numbers"),
        ({"bounds": "0613"}, r"bounds must be \(xmin, xmax, ymin, ymax\) in \[-1e\+06, 1e\+06\], got '0613'"),
        ({"bounds": (-1e308, 1e308, 0.0, 1.0)}, r"bounds must be \(xmin, xmax, ymin, ymax\) in"),
        ({"bounds": (0.0, 10**400, 0.0, 1.0)}, r"bounds must be"),
    ],
)
def test_sizes_and_ranges_are_refused_before_any_work(kw: dict, message: str | None, monkeypatch) -> None:
    def built(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("the sensor was built before the parameters were checked")

    if message is None:  # a case that is within every limit: it builds
        assert LightDark(**kw).viewpoints.shape == (425, 2)
        return
    monkeypatch.setattr(light_dark_problem, "PositionSensor", built)
    with pytest.raises(InvalidProblem, match=rf"^light-dark: ({message})"):
        LightDark(**kw)


def _rectangles() -> st.SearchStrategy[tuple[float, float, float, float]]:
    """``(xmin, xmax, ymin, ymax)``: a corner anywhere in range and sides of any length."""
    corner, side = inside(-_L.MAX_LENGTH, _L.MAX_LENGTH), inside(0.0, 100.0)
    return st.tuples(corner, side, corner, side).map(lambda r: (r[0], r[0] + r[1], r[2], r[2] + r[3]))


_LIGHT_DARK_RANGES = {
    "start": st.tuples(inside(-_L.MAX_LENGTH, _L.MAX_LENGTH), inside(-_L.MAX_LENGTH, _L.MAX_LENGTH)),
    "goal": st.lists(inside(-_L.MAX_LENGTH, _L.MAX_LENGTH), min_size=2, max_size=2),
    "light_x": inside(-_L.MAX_LENGTH, _L.MAX_LENGTH),
    "sigma_min": inside(_L.MIN_LENGTH, _L.MAX_LENGTH), "noise_gain": inside(0.0, _L.MAX_LENGTH),
    "initial_std": inside(_L.MIN_LENGTH, _L.MAX_LENGTH), "spacing": inside(_L.MIN_LENGTH, _L.MAX_LENGTH),
    "bounds": _rectangles(), "move_cost": inside(0.0, _L.MAX_COST), "look_cost": inside(0.0, _L.MAX_COST),
    "miss_cost": inside(0.0, _L.MAX_COST), "motion_noise": inside(0.0, _L.MAX_LENGTH),
    "n_outcomes": inside(1, _L.MAX_N_OUTCOMES, integer=True), "decide_below": inside(0.0, _L.MAX_LENGTH**2),
}


@settings(max_examples=50)
@given(wild_parameters(_LIGHT_DARK_RANGES))
def test_any_parameters_are_refused_by_name_or_plan_to_a_finite_cost(params: dict) -> None:
    assert_refused_by_name_or_planned("light-dark", LightDark, params)


def test_a_look_whose_bins_round_to_one_number_has_one_outcome() -> None:
    """The fuzzer's case (issue 23): a 1 mm prior seen where the noise is 1e18 m moves the estimate by
    1e-24 m, so the bins' edges round to the viewpoint's coordinate (``[1.0, 1.0)`` was an
    InvalidProblem from inside the search).  The look then has one outcome, the Kalman posterior."""
    p = LightDark(light_x=1e6, noise_gain=1e6, initial_std=1e-3, look_cost=0.0, decide_below=0.0)
    plan = beliefplan.plan(p, horizon=1)
    assert math.isfinite(plan.expected_cost)
    a = next(a for a in p.actions(p.initial_belief, p.start) if a.target == (1.0, 1.0))
    outs = p.outcomes(p.initial_belief, p.start, a)
    assert len(outs) == 1 and outs[0].probability == 1.0
    sigma = p.noise_sd(1.0)
    expected = 1.0 / (1.0 / p.initial_std**2 + 1.0 / sigma**2)
    np.testing.assert_allclose(np.diag(outs[0].belief.cov), expected, rtol=1e-12)
    res = beliefplan.simulate(p, plan, episodes=20, seed=3)
    assert math.isfinite(res.mean_cost)
