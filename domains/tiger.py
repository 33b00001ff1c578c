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
"""

from __future__ import annotations

import numpy as np

from beliefplan import check_number, check_params
from beliefplan.pomdp import DiscretePOMDP

__all__ = ["make_tiger", "make_tiger_reset"]

STATES = ("tiger-left", "tiger-right")
OBSERVATIONS = ("hear-left", "hear-right")


def _check(owner: str, accuracy: float, discount: float, **payoffs: float) -> None:
    """Refuse bad parameters with :class:`~beliefplan.errors.InvalidProblem` naming the parameter."""
    check_number("accuracy", accuracy, ge=0, le=1, owner=owner)
    check_number("discount", discount, gt=0, le=1, owner=owner)
    check_params(owner, payoffs)  # costs and rewards: any finite number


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
    _check("tiger", accuracy, discount, listen_cost=listen_cost, tiger_cost=tiger_cost,
           treasure_cost=treasure_cost)
    check_number("prior_left", prior_left, ge=0, le=1, owner="tiger")
    problem = DiscretePOMDP(
        T=[np.eye(2)],
        O=[_hearing(accuracy)],
        C=[[listen_cost, listen_cost]],
        D=[[tiger_cost, treasure_cost], [treasure_cost, tiger_cost]],
        start=[prior_left, 1.0 - prior_left],
        discount=discount,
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
    _check("tiger-reset", accuracy, discount, listen_reward=listen_reward,
           treasure_reward=treasure_reward, tiger_reward=tiger_reward)
    uniform = np.full((2, 2), 0.5)
    reward = np.array(
        [
            [listen_reward, listen_reward],  # listen
            [tiger_reward, treasure_reward],  # open-left: tiger-left is bad
            [treasure_reward, tiger_reward],  # open-right
        ]
    )
    problem = DiscretePOMDP(
        T=[np.eye(2), uniform, uniform],
        O=[_hearing(accuracy), uniform, uniform],
        C=-reward,
        start=[0.5, 0.5],
        discount=discount,
        state_names=STATES,
        action_names=("listen", "open-left", "open-right"),
        observation_names=OBSERVATIONS,
        rewards=True,
        name="tiger-reset",
    )
    problem.default_horizon = 10
    return problem
