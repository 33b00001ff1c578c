"""Light-dark (Platt et al. 2010): conformance, moving to sense, simulation, bad parameters."""

from __future__ import annotations

import numpy as np
import pytest

import beliefplan
from beliefplan.errors import InvalidProblem
from beliefplan.testing import check_domain
from domains.light_dark import GO, LightDark


def test_registered_and_conformant() -> None:
    assert "light-dark" in beliefplan.domain_names()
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


@pytest.mark.parametrize("kw", [{}, {"motion_noise": 0.1}])
def test_simulation_agrees_with_the_plan(kw: dict) -> None:
    p = beliefplan.make("light-dark", **kw)
    plan = beliefplan.plan(p, horizon=2 if not kw else 1)
    res = beliefplan.simulate(p, plan, episodes=1500, seed=11)
    assert abs(res.mean_cost - plan.expected_cost) <= 4 * res.stderr


def test_plot(tmp_path) -> None:
    p = beliefplan.make("light-dark")
    out = tmp_path / "plan.png"
    p.plot_plan(beliefplan.plan(p, horizon=1), str(out))
    assert out.stat().st_size > 1000


@pytest.mark.parametrize(
    "kw",
    [
        {"spacing": 0.0},
        {"spacing": -1.0},
        {"sigma_min": 0.0},
        {"initial_std": float("nan")},
        {"miss_cost": -1.0},
        {"n_outcomes": 0},
        {"n_outcomes": 2.5},
        {"start": (1.0,)},
        {"goal": ("a", "b")},
        {"bounds": (3.0, 1.0, 0.0, 1.0)},
        {"bounds": (0.0, 1.0)},
        {"spacing": 0.001},
    ],
)
def test_bad_parameters_raise_invalid_problem(kw: dict) -> None:
    with pytest.raises(InvalidProblem):
        beliefplan.make("light-dark", **kw)
