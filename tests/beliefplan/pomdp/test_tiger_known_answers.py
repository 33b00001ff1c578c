"""Known answers for Tiger, from a plain dynamic programme written here.

With a uniform prior every reachable belief of Tiger is determined by the
net count ``n`` of "hear-left" minus "hear-right" since the last reset:
:math:`P(\\text{tiger-left}) = \\sigma(n \\log\\frac{a}{1-a})`.  The DP below runs
over those belief points with numpy, independently of beliefplan's search
(no Problem, no Belief objects), and is compared with ``beliefplan.plan``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import expit

import beliefplan


def _beliefs(H: int, accuracy: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = np.arange(-H - 1, H + 2)
    b = expit(n * np.log(accuracy / (1.0 - accuracy)))  # P(tiger-left)
    p_left = accuracy * b + (1.0 - accuracy) * (1.0 - b)  # P(hear-left)
    return n, b, p_left


def _listen(V: np.ndarray, p_left: np.ndarray) -> np.ndarray:
    """Expected next value of listening: hear-left moves n up, hear-right down (edges: junk)."""
    up = np.append(V[1:], V[-1])
    down = np.insert(V[:-1], 0, V[0])
    return p_left * up + (1.0 - p_left) * down


def tiger_terminal_dp(H: int, accuracy: float = 0.85) -> float:
    """Tiger with terminal doors: listen costs 1, the tiger's door 100, the other -10."""
    n, b, p_left = _beliefs(H, accuracy)
    doors = np.minimum(100 * b - 10 * (1 - b), -10 * b + 100 * (1 - b))
    V = doors.copy()
    for _ in range(H):
        V = np.minimum(doors, 1.0 + _listen(V, p_left))
    return float(V[n == 0][0])


def tiger_reset_dp(H: int, accuracy: float = 0.85, gamma: float = 0.95) -> float:
    """Discounted Tiger (listen -1, treasure +10, tiger -100, reset); returns the *reward*."""
    n, b, p_left = _beliefs(H, accuracy)
    i0 = int(np.flatnonzero(n == 0)[0])
    V = np.zeros_like(b)  # cost-to-go with no step left
    for _ in range(H):
        listen = 1.0 + gamma * _listen(V, p_left)
        open_left = 100 * b - 10 * (1 - b) + gamma * V[i0]
        open_right = -10 * b + 100 * (1 - b) + gamma * V[i0]
        V = np.minimum(listen, np.minimum(open_left, open_right))
    return float(-V[i0])


@pytest.mark.parametrize("h", range(1, 9))
def test_tiger_matches_plain_dp(h: int) -> None:
    p = beliefplan.plan(beliefplan.make("tiger"), horizon=h)
    assert p.expected_cost == pytest.approx(tiger_terminal_dp(h), abs=1e-9)


@pytest.mark.parametrize("h", range(1, 9))
def test_tiger_reset_matches_plain_dp(h: int) -> None:
    p = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=h)
    assert p.expected_reward == pytest.approx(tiger_reset_dp(h), abs=1e-9)
    assert p.expected_cost == pytest.approx(-tiger_reset_dp(h), abs=1e-9)


@pytest.mark.parametrize("accuracy", [0.6, 0.7, 0.95])
def test_tiger_other_accuracies_match_plain_dp(accuracy: float) -> None:
    p = beliefplan.plan(beliefplan.make("tiger", accuracy=accuracy), horizon=5)
    assert p.expected_cost == pytest.approx(tiger_terminal_dp(5, accuracy), abs=1e-9)


def test_tiger_short_horizons_by_hand() -> None:
    # h=0: open a door blind: 0.5*100 + 0.5*(-10) = 45.
    # h=1: listen, then open the door the tiger was not heard behind:
    #      1 + 0.85*(-10) + 0.15*100 = 7.5 < 45.
    assert beliefplan.plan(beliefplan.make("tiger"), horizon=0).expected_cost == pytest.approx(45)
    p1 = beliefplan.plan(beliefplan.make("tiger"), horizon=1)
    assert p1.expected_cost == pytest.approx(7.5)
    assert p1.first_action is not None and p1.first_action.name == "listen"


def test_dp_reproduces_the_literature_value() -> None:
    # Sanity of the oracle itself: Kaelbling et al.'s infinite-horizon value 19.371.
    assert abs(tiger_reset_dp(400) - 19.371) < 0.01


def test_tiger_reset_long_horizon_approaches_the_infinite_horizon_value() -> None:
    p = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=200)
    assert p.expected_reward is not None
    assert abs(p.expected_reward - 19.371) < 0.01
    assert p.expected_reward == pytest.approx(tiger_reset_dp(200), abs=1e-6)
