"""The Tiger problem in its two classic forms.

Two doors, a tiger behind one of them; listening tells which side the tiger
is on with probability ``accuracy``.

* ``tiger`` -- opening a door is a terminal decision (the paper's "final
  motion"): listening costs ``listen_cost``, the tiger's door ``tiger_cost``,
  the other door ``treasure_cost`` (a negative cost is a gain).  Undiscounted
  by default; the horizon is the most listens before a forced decision.
* ``tiger-reset`` -- Kaelbling, Littman & Cassandra (1998): rewards (listen
  -1, the right door +10, the tiger's door -100), accuracy 0.85, and after a
  door is opened the tiger is placed anew at random (the belief resets to
  uniform); discount 0.95; the horizon counts decision steps.

The parameters are checked before anything is built, each refused by name
with its range: ``accuracy`` and ``prior_left`` in ``[0, 1]``, ``discount``
in ``(0, 1]``, costs and rewards within ``+-MAX_PAYOFF`` (1e9).  Neither form
has a size parameter: two states, two observations, three actions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from beliefplan.pomdp import DiscretePOMDP
from beliefplan.validation import check_params

__all__ = ["make_tiger", "make_tiger_reset", "MAX_PAYOFF"]

STATES = ("tiger-left", "tiger-right")
OBSERVATIONS = ("hear-left", "hear-right")

#: Largest cost or reward in absolute value: a sum over the deepest plan (10,000
#: steps, the planner's ``MAX_HORIZON``) stays within 1e13, where a float still
#: resolves 1e-3, and ``1e300`` cannot overflow in the planner's sums.
MAX_PAYOFF = 1e9


def _check_all(owner: str, accuracy: Any, discount: Any, **payoffs: Any) -> dict[str, Any]:
    """Refuse bad parameters with :class:`~beliefplan.errors.InvalidProblem` naming the parameter.

    ``accuracy`` in ``[0, 1]``, ``discount`` in ``(0, 1]``, costs and rewards
    within ``+-MAX_PAYOFF``; returns them as floats.
    """
    p = check_params(owner, dict(accuracy=accuracy), ge=0, le=1)
    p |= check_params(owner, dict(discount=discount), gt=0, le=1)
    return p | check_params(owner, payoffs, ge=-MAX_PAYOFF, le=MAX_PAYOFF)


def _hearing(accuracy: float) -> np.ndarray:
    return np.array([[accuracy, 1.0 - accuracy], [1.0 - accuracy, accuracy]])


def make_tiger(
    *,
    accuracy: float = 0.85,
    listen_cost: float = 1.0,
    tiger_cost: float = 100.0,
    treasure_cost: float = -10.0,
    discount: float = 1.0,
    prior_left: float = 0.5,
) -> DiscretePOMDP:
    """Tiger with terminal doors: listen (cost 1) or open a door (100 tiger, -10 treasure)."""
    p = _check_all("tiger", accuracy, discount, listen_cost=listen_cost, tiger_cost=tiger_cost,
                   treasure_cost=treasure_cost)
    left = check_params("tiger", dict(prior_left=prior_left), ge=0, le=1)["prior_left"]
    tiger, treasure = p["tiger_cost"], p["treasure_cost"]
    problem = DiscretePOMDP(
        T=[np.eye(2)],
        O=[_hearing(p["accuracy"])],
        C=[[p["listen_cost"], p["listen_cost"]]],
        D=[[tiger, treasure], [treasure, tiger]],
        start=[left, 1.0 - left],
        discount=p["discount"],
        state_names=STATES,
        action_names=("listen",),
        observation_names=OBSERVATIONS,
        decision_names=("open-left", "open-right"),
        name="tiger",
    )
    problem.default_horizon = 5
    return problem


def make_tiger_reset(
    *,
    accuracy: float = 0.85,
    listen_reward: float = -1.0,
    treasure_reward: float = 10.0,
    tiger_reward: float = -100.0,
    discount: float = 0.95,
) -> DiscretePOMDP:
    """Classic discounted Tiger (Kaelbling et al. 1998): rewards, reset after opening, gamma 0.95."""
    p = _check_all("tiger-reset", accuracy, discount, listen_reward=listen_reward,
                   treasure_reward=treasure_reward, tiger_reward=tiger_reward)
    listen, treasure, tiger = p["listen_reward"], p["treasure_reward"], p["tiger_reward"]
    uniform = np.full((2, 2), 0.5)
    reward = np.array(
        [
            [listen, listen],  # listen
            [tiger, treasure],  # open-left: tiger-left is bad
            [treasure, tiger],  # open-right
        ]
    )
    problem = DiscretePOMDP(
        T=[np.eye(2), uniform, uniform],
        O=[_hearing(p["accuracy"]), uniform, uniform],
        C=-reward,
        start=[0.5, 0.5],
        discount=p["discount"],
        state_names=STATES,
        action_names=("listen", "open-left", "open-right"),
        observation_names=OBSERVATIONS,
        rewards=True,
        name="tiger-reset",
    )
    problem.default_horizon = 10
    return problem
