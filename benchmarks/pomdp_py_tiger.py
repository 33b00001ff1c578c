"""The classic Tiger with resets (``tiger-reset``) as pomdp-py model classes.

Kaelbling, Littman & Cassandra's Tiger with rewards (listen -1, the right door
+10, the tiger's door -100), listening accuracy 0.85, the tiger placed anew at
random after a door is opened, discount 0.95: the problem beliefplan builds
with ``make("tiger-reset")``, written here with our own small pomdp-py classes
(listening leaves the state unchanged exactly; opening resets it uniformly).
The ``peers`` and ``dp`` suites time pomdp-py on it.  Importing this module
does not import pomdp-py; :func:`tiger_model` does (and raises ``ImportError``
where it is not installed).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

__all__ = ["GAMMA", "ACC", "ACTIONS", "PomdpPyTiger", "tiger_model"]

GAMMA = 0.95
ACC = 0.85
ACTIONS = ("listen", "open-left", "open-right")


@dataclass(frozen=True)
class PomdpPyTiger:
    """Tiger's pomdp-py states, actions, observations and models.

    Attributes
    ----------
    S, A, Z : list
        States (tiger left, tiger right), actions (:data:`ACTIONS`) and observations.
    T, O, R : pomdp_py model
        Transition, observation and reward models.
    pi : pomdp_py.RolloutPolicy
        Uniformly random actions (the rollout policy of POUCT).
    pomdp_py : module
        The imported ``pomdp_py``.
    """

    S: list[Any]
    A: list[Any]
    Z: list[Any]
    T: Any
    O: Any  # noqa: E741 - the standard name
    R: Any
    pi: Any
    pomdp_py: Any

    def belief(self) -> Any:
        """A fresh uniform belief (``pomdp_py.Histogram``)."""
        return self.pomdp_py.Histogram({self.S[0]: 0.5, self.S[1]: 0.5})

    def agent(self) -> Any:
        """A fresh ``pomdp_py.Agent`` at the uniform belief."""
        return self.pomdp_py.Agent(self.belief(), self.pi, self.T, self.O, self.R)

    def value(self, belief: Any, horizon: int) -> float:
        """pomdp-py's exact finite-horizon value (``pomdp_py.value``) at ``belief``."""
        return self.pomdp_py.value(belief, self.S, self.A, self.Z, self.T, self.O, self.R, GAMMA,
                                   horizon=horizon)


def tiger_model() -> PomdpPyTiger:
    """Build Tiger with resets for pomdp-py.

    Returns
    -------
    PomdpPyTiger

    Raises
    ------
    ImportError
        If pomdp-py is not installed.
    """
    import pomdp_py

    S = [pomdp_py.SimpleState(s) for s in ("tiger-left", "tiger-right")]
    A = [pomdp_py.SimpleAction(a) for a in ACTIONS]
    Z = [pomdp_py.SimpleObservation(o) for o in ("hear-left", "hear-right")]
    side = {S[0]: 0, S[1]: 1}
    heard = {Z[0]: 0, Z[1]: 1}

    class Transition(pomdp_py.TransitionModel):
        def probability(self, next_state: Any, state: Any, action: Any) -> float:
            if action.name == "listen":
                return 1.0 if next_state == state else 0.0
            return 0.5

        def sample(self, state: Any, action: Any) -> Any:
            return state if action.name == "listen" else random.choice(S)

        def get_all_states(self) -> list[Any]:
            return list(S)  # a list: ValueIteration indexes it

    class Observation(pomdp_py.ObservationModel):
        def probability(self, observation: Any, next_state: Any, action: Any) -> float:
            if action.name != "listen":
                return 0.5
            return ACC if heard[observation] == side[next_state] else 1.0 - ACC

        def sample(self, next_state: Any, action: Any) -> Any:
            if action.name != "listen":
                return random.choice(Z)
            right = random.random() < ACC
            return Z[side[next_state]] if right else Z[1 - side[next_state]]

        def get_all_observations(self) -> list[Any]:
            return list(Z)

    class Reward(pomdp_py.RewardModel):
        def sample(self, state: Any, action: Any, next_state: Any) -> float:
            if action.name == "listen":
                return -1.0
            tiger_behind = (action.name == "open-left") == (side[state] == 0)
            return -100.0 if tiger_behind else 10.0

    class Policy(pomdp_py.RolloutPolicy):
        def sample(self, state: Any) -> Any:
            return random.choice(A)

        def rollout(self, state: Any, history: Any = None) -> Any:
            return random.choice(A)

        def get_all_actions(self, state: Any = None, history: Any = None) -> list[Any]:
            return list(A)

    return PomdpPyTiger(S=S, A=A, Z=Z, T=Transition(), O=Observation(), R=Reward(), pi=Policy(),
                        pomdp_py=pomdp_py)
