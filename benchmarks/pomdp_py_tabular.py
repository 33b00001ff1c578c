"""A finite POMDP's own arrays as pomdp-py models, so that pomdp-py's POUCT plans on the very same instance.

``pomdp_py.problems.rocksample`` builds RockSample from its own rules (its
own sensor, rewards and coordinates); to compare on the instance the other
solvers read (``RockSample_7_8.pomdpx``, ...), this module wraps the flat
model (:class:`beliefplan.pomdp.arrays.SparseArrays`) instead: states,
actions and observations are indices; transitions, observations and rewards
are drawn from the CSR rows.  The agent's belief is tracked exactly (Bayes'
rule on the arrays, :class:`_Belief`) and POUCT samples its simulations'
start states from it, so nothing but POUCT's own search is approximate.

:func:`run_pouct` runs episodes in the real model with POUCT choosing every
action in ``planning_time`` seconds.  pomdp-py draws from Python's global
``random``, which each episode seeds.  Importing this module does not import
pomdp-py; :func:`run_pouct` does.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["POUCTResult", "run_pouct"]


@dataclass(frozen=True)
class POUCTResult:
    """Discounted rewards of POUCT's episodes.

    Attributes
    ----------
    rewards : list of float
    steps : list of int
    seconds : float
        Wall-clock time of all episodes.
    planning_time, max_depth : float, int
    """

    rewards: list[float]
    steps: list[int]
    seconds: float
    planning_time: float
    max_depth: int

    @property
    def mean(self) -> float:
        return float(np.mean(self.rewards))

    @property
    def ci95(self) -> tuple[float, float]:
        n = len(self.rewards)
        se = float(np.std(self.rewards, ddof=1) / math.sqrt(n)) if n > 1 else math.inf
        return (self.mean - 1.96 * se, self.mean + 1.96 * se)


def _models(arrays: Any) -> dict[str, Any]:
    import pomdp_py

    T = [t.tocsr() for t in arrays.T]  # noqa: N806
    O = [o.tocsr() for o in arrays.O]  # noqa: N806, E741
    R = -np.asarray(arrays.C, dtype=float)  # noqa: N806
    n_a = arrays.n_actions

    def draw(m: Any, row: int) -> int:
        lo, hi = m.indptr[row], m.indptr[row + 1]
        u = random.random()
        acc = 0.0
        for k in range(lo, hi):
            acc += m.data[k]
            if u < acc:
                return int(m.indices[k])
        return int(m.indices[hi - 1])

    class State(pomdp_py.State):
        def __init__(self, i: int) -> None:
            self.i = i

        def __hash__(self) -> int:
            return self.i

        def __eq__(self, other: object) -> bool:
            return isinstance(other, State) and other.i == self.i

    class Action(pomdp_py.Action):
        def __init__(self, i: int) -> None:
            self.i = i
            self.name = str(i)

        def __hash__(self) -> int:
            return self.i

        def __eq__(self, other: object) -> bool:
            return isinstance(other, Action) and other.i == self.i

    class Obs(pomdp_py.Observation):
        def __init__(self, i: int) -> None:
            self.i = i

        def __hash__(self) -> int:
            return self.i

        def __eq__(self, other: object) -> bool:
            return isinstance(other, Obs) and other.i == self.i

    actions = [Action(a) for a in range(n_a)]
    states: dict[int, Any] = {}
    obs: dict[int, Any] = {}

    def st(i: int) -> Any:
        s = states.get(i)
        if s is None:
            s = states[i] = State(i)
        return s

    def ob(i: int) -> Any:
        o = obs.get(i)
        if o is None:
            o = obs[i] = Obs(i)
        return o

    class Trans(pomdp_py.TransitionModel):
        def sample(self, state: Any, action: Any) -> Any:
            return st(draw(T[action.i], state.i))

        def probability(self, next_state: Any, state: Any, action: Any) -> float:
            return float(T[action.i][state.i, next_state.i])

    class Observe(pomdp_py.ObservationModel):
        def sample(self, next_state: Any, action: Any) -> Any:
            return ob(draw(O[action.i], next_state.i))

        def probability(self, observation: Any, next_state: Any, action: Any) -> float:
            return float(O[action.i][next_state.i, observation.i])

    class Reward(pomdp_py.RewardModel):
        def sample(self, state: Any, action: Any, next_state: Any) -> float:
            return float(R[action.i, state.i])

    class Rollout(pomdp_py.RolloutPolicy):
        def sample(self, state: Any) -> Any:
            return random.choice(actions)

        def rollout(self, state: Any, history: Any = None) -> Any:
            return random.choice(actions)

        def get_all_actions(self, state: Any = None, history: Any = None) -> list[Any]:
            return actions

    class _Belief(pomdp_py.GenerativeDistribution):
        """The exact belief (a probability vector), sampled by its cumulative sums."""

        def __init__(self, probs: np.ndarray) -> None:
            self.support = np.flatnonzero(probs > 0)
            self.cum = np.cumsum(probs[self.support])

        def random(self) -> Any:
            k = int(np.searchsorted(self.cum, random.random() * self.cum[-1], side="right"))
            return st(int(self.support[min(k, len(self.support) - 1)]))

        def mpe(self) -> Any:
            return st(int(self.support[int(np.argmax(np.diff(np.concatenate([[0.0], self.cum]))))]))

    return {"T": T, "O": O, "R": R, "actions": actions, "st": st, "Belief": _Belief, "draw": draw,
            "models": (Trans(), Observe(), Reward(), Rollout()), "pomdp_py": pomdp_py}


def run_pouct(arrays: Any, *, episodes: int, seed: int, planning_time: float = 1.0, steps: int = 90,
              max_depth: int = 90, exploration_const: float | None = None,
              log: Any = None) -> POUCTResult:
    """POUCT (pomdp-py) in ``episodes`` episodes of ``arrays``, ``planning_time`` seconds a step.

    Each episode draws its start state from the start belief, stops after
    ``steps`` steps or in a state that no action leaves or rewards, and
    sums the discounted rewards.  The exploration constant defaults to the
    span of the rewards (the usual choice for UCT), at least 1.
    """
    mods = _models(arrays)
    pomdp_py = mods["pomdp_py"]
    T, O, R = mods["T"], mods["O"], mods["R"]  # noqa: N806, E741
    Belief = mods["Belief"]  # noqa: N806
    trans, observe, reward, rollout = mods["models"]
    g = float(arrays.discount)
    span = float(R.max() - R.min()) if R.size else 1.0
    c = max(1.0, span) if exploration_const is None else exploration_const
    stay = np.ones(arrays.n_states, dtype=bool)
    for a in range(arrays.n_actions):
        stay &= (np.abs(T[a].diagonal() - 1.0) <= 1e-12) & (R[a] == 0.0)
    start = np.asarray(arrays.start, dtype=float)
    rewards, lengths = [], []
    t0 = time.perf_counter()
    for e in range(episodes):
        random.seed(seed + 104729 * e)
        probs = start.copy()
        s = mods["st"](int(np.searchsorted(np.cumsum(start), random.random(), side="right")))
        agent = pomdp_py.Agent(Belief(probs), rollout, trans, observe, reward)
        planner = pomdp_py.POUCT(max_depth=max_depth, discount_factor=g, planning_time=planning_time,
                                 exploration_const=c, rollout_policy=rollout)
        total, disc, taken = 0.0, 1.0, 0
        for _ in range(steps):
            if stay[s.i]:
                break
            a = planner.plan(agent)
            total += disc * float(R[a.i, s.i])
            s2 = trans.sample(s, a)
            o = observe.sample(s2, a)
            # Bayes' rule on the arrays
            probs = (T[a.i].T @ probs) * O[a.i][:, o.i].toarray().ravel()
            z = probs.sum()
            if z <= 0:
                raise ValueError(f"observation {o.i} after action {a.i} has probability 0")
            probs /= z
            agent.set_belief(Belief(probs))
            agent.update_history(a, o)
            planner.update(agent, a, o)
            s = s2
            disc *= g
            taken += 1
        rewards.append(total)
        lengths.append(taken)
        if log is not None:
            log(f"POUCT episode {e + 1}/{episodes}: {total:.3f} in {taken} steps")
    return POUCTResult(rewards, lengths, time.perf_counter() - t0, planning_time, max_depth)
