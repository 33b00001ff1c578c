"""Alpha-vector policies of finite POMDPs: values, actions and belief tracking.

An :class:`AlphaPolicy` is a set of alpha vectors, each with an action, per
group of states (:mod:`beliefplan.pomdp.factored`: one group for a model
without an observed part, one per observed value otherwise).  At a belief
:math:`(x, b)` its value is :math:`\\max_{\\alpha \\in \\Gamma_x} \\alpha \\cdot b`
and it takes the action of the maximizing vector (Sondik 1971; Kaelbling,
Littman and Cassandra 1998).  Rewards are maximized (``R = -C``).  An action
index ``A + k`` is the model's terminal decision ``k``, which ends the run.

The vectors that :func:`beliefplan.pomdp.pointbased.solve` returns are a
lower bound that this policy achieves: each was made by a Bellman backup of
vectors kept in the set (or is the value of a blind policy or of a decision),
so :math:`V_L \\le H V_L` for the greedy action, and by induction the
expected discounted reward of following the policy from :math:`b` is at least
:math:`V_L(b)` (Smith and Simmons 2005, Theorem 1; Hauskrecht 2000, sec. 7).
:func:`simulate_policy` measures it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import InvalidProblem, OutsidePlan
from ..jsonsafe import jsonable
from .factored import ZERO, Factored

__all__ = ["AlphaPolicy", "BeliefTracker", "PolicySimulation", "simulate_policy"]


@dataclass(eq=False)
class AlphaPolicy:
    """Alpha vectors with their actions, per group of states.

    Attributes
    ----------
    vectors : list of ndarray
        ``vectors[x]`` has shape ``(n_x, m_x)``: one column per vector of group ``x``.
    actions : list of ndarray of int
        ``actions[x][j]`` is the action of column ``j`` (``A + k``: decision ``k``).
    model : Factored
        The grouped model the vectors are indexed by.
    """

    vectors: list[np.ndarray]
    actions: list[np.ndarray]
    model: Factored = field(repr=False)

    def __post_init__(self) -> None:
        fm = self.model
        if len(self.vectors) != fm.n_groups or len(self.actions) != fm.n_groups:
            raise InvalidProblem(
                f"an alpha policy needs vectors for each of the model's {fm.n_groups} "
                f"groups, got {len(self.vectors)}"
            )
        top = fm.n_actions + fm.n_decisions
        for x, (V, act) in enumerate(zip(self.vectors, self.actions)):
            if V.ndim != 2 or V.shape[0] != fm.size(x) or V.shape[1] != len(act):
                raise InvalidProblem(
                    f"group {x}: vectors of shape {V.shape} for {fm.size(x)} states and {len(act)} actions"
                )
            if len(act) and (act.min() < 0 or act.max() >= top):
                raise InvalidProblem(f"group {x}: action index {int(act.max())} outside 0..{top - 1}")

    @property
    def n_vectors(self) -> int:
        return int(sum(V.shape[1] for V in self.vectors))

    def best(self, x: int, b: np.ndarray) -> tuple[float, int]:
        """``(value, column)`` of the best vector of group ``x`` at the within-group belief ``b``."""
        V = self.vectors[x]
        if V.shape[1] == 0:
            raise OutsidePlan(f"the policy has no vector for observed value {x}")
        vals = b @ V
        j = int(np.argmax(vals))
        return float(vals[j]), j

    def value(self, probs: Any) -> float:
        """:math:`V_L(b)` at a flat belief (summed over its groups)."""
        return float(sum(p * self.best(x, b)[0] for x, p, b in self.model.split(probs)))

    def action_index(self, x: int, b: np.ndarray) -> int:
        """The action (or ``A + k`` for decision ``k``) the policy takes at ``(x, b)``."""
        return int(self.actions[x][self.best(x, b)[1]])


class BeliefTracker:
    """The belief of an agent that follows an :class:`AlphaPolicy`: Bayes' rule on the grouped model.

    The observed part of the state is given with each observation when the
    model has one (``x2``); without one, there is a single group.
    """

    def __init__(self, policy: AlphaPolicy, probs: Any = None) -> None:
        self.policy = policy
        self.fm = policy.model
        start = self.fm.arrays.start if probs is None else np.asarray(probs, dtype=float)
        self._start = start
        self.reset()

    def reset(self, x: int | None = None) -> None:
        """Back to the start belief (within the start's group ``x`` if it spans several)."""
        parts = self.fm.split(self._start)
        if x is None:
            if len(parts) != 1:
                raise OutsidePlan(f"the start belief spans {len(parts)} observed values: say which one holds")
            self.x, self.b = parts[0][0], parts[0][2]
        else:
            hit = [p for p in parts if p[0] == x]
            if not hit:
                raise OutsidePlan(f"observed value {x} has probability 0 at the start")
            self.x, self.b = x, hit[0][2]
        self.done = False

    @property
    def action(self) -> int:
        """The policy's action index now."""
        return self.policy.action_index(self.x, self.b)

    def update(self, a: int, o: int, x2: int | None = None) -> None:
        """Bayes' rule after action ``a`` and observation ``o`` (and the observed group ``x2``)."""
        fm = self.fm
        if a >= fm.n_actions:
            self.done = True
            return
        best = None
        for blk in fm.blocks(self.x, a):
            if x2 is not None and blk.x2 != x2:
                continue
            hit = np.flatnonzero(blk.obs == o)
            if not hit.size:
                continue
            w = (blk.Tt @ self.b) * blk.O[:, hit[0]]
            p = float(w.sum())
            if p > ZERO and (best is None or p > best[0]):
                best = (p, blk.x2, w)
        if best is None:
            raise OutsidePlan(f"observation {o} after action {a} has probability 0 at the current belief")
        self.x, self.b = best[1], best[2] / best[0]


@dataclass(frozen=True)
class PolicySimulation:
    """The discounted reward of an alpha policy in simulated episodes.

    Attributes
    ----------
    mean, stderr : float
        Mean discounted reward and its standard error.
    ci95 : tuple of float
    episodes, steps : int
        Episodes run and their length (the tail beyond ``steps`` is bounded by ``tail``).
    tail : float
        Largest reward the steps after ``steps`` could add or take away.
    seconds : float
    rewards : ndarray
    """

    mean: float
    stderr: float
    ci95: tuple[float, float]
    episodes: int
    steps: int
    tail: float
    seconds: float
    rewards: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return jsonable(
            {
                "mean": self.mean,
                "stderr": self.stderr,
                "ci95": list(self.ci95),
                "episodes": self.episodes,
                "steps": self.steps,
                "tail": self.tail,
                "seconds": self.seconds,
            }
        )


class _RowSampler:
    """Draws a column of each given row of a CSR matrix by the row's probabilities, many rows at once."""

    def __init__(self, m: Any) -> None:
        m = m.tocsr()
        self.indptr, self.indices = m.indptr, m.indices
        self.cum = np.cumsum(m.data)

    def draw(self, rows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        lo, hi = self.indptr[rows], self.indptr[rows + 1]
        if np.any(hi <= lo):
            raise OutsidePlan(f"row {int(rows[np.argmax(hi <= lo)])} has no probability mass to draw from")
        base = np.where(lo > 0, self.cum[np.maximum(lo - 1, 0)], 0.0)
        top = self.cum[hi - 1]
        u = base + rng.random(len(rows)) * (top - base)
        k = np.clip(np.searchsorted(self.cum, u, side="right"), lo, hi - 1)
        return self.indices[k]


def simulate_policy(
    policy: AlphaPolicy,
    *,
    episodes: int,
    seed: Any = None,
    steps: int | None = None,
    tol: float = 1e-3,
    world: Any = None,
) -> PolicySimulation:
    """Run ``policy`` in ``episodes`` worlds drawn from the model's start belief.

    Each episode samples the true state from the start belief, then
    :math:`s' \\sim T_a(s, \\cdot)` and :math:`o \\sim O_a(s', \\cdot)`, and the
    agent tracks its belief (:class:`BeliefTracker`).  Episodes stop after a
    decision or ``steps`` steps, chosen so that what later steps could add is
    at most ``tol`` (``tail``).  ``world`` (a
    :class:`~beliefplan.pomdp.arrays.SparseArrays` of the same sizes) is what
    the worlds follow, when it differs from the policy's own model.
    """
    if not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise InvalidProblem(f"episodes must be a positive integer, got {episodes!r}")
    t0 = time.perf_counter()
    arr = policy.model.arrays if world is None else world
    g = float(arr.discount)
    rmax = float(np.abs(np.asarray(arr.C, dtype=float)).max(initial=0.0))
    if steps is None:
        steps = 1 if rmax == 0 else max(1, int(math.ceil(math.log(tol * (1 - g) / rmax) / math.log(g))))
    run = _Episodes(policy, arr, int(episodes), np.random.default_rng(seed))
    for _ in range(steps):
        if not run.alive.any():
            break
        run.step()
    out = run.total
    n = len(out)
    mean = float(out.mean())
    se = float(out.std(ddof=1) / math.sqrt(n)) if n > 1 else math.inf
    return PolicySimulation(mean, se, (mean - 1.96 * se, mean + 1.96 * se), n, int(steps),
                            float(g**steps * rmax / (1 - g)), time.perf_counter() - t0, out)


class _Episodes:
    """Episodes of :func:`simulate_policy` run side by side: each one's state, belief (a row of
    its group's belief matrix), reward so far and whether it goes on."""

    def __init__(self, policy: AlphaPolicy, arr: Any, E: int, rng: np.random.Generator) -> None:
        fm = policy.model
        self.policy, self.fm, self.rng, self.g = policy, fm, rng, float(arr.discount)
        self.R = -np.asarray(arr.C, dtype=float)
        self.Ts = [_RowSampler(t) for t in arr.T]
        self.Os = [_RowSampler(o) for o in arr.O]
        start = np.asarray(arr.start, dtype=float)
        self.D = None if arr.D is None or not np.size(arr.D) else -np.asarray(arr.D, dtype=float)
        self.s = _RowSampler(sp.csr_matrix(start[None, :])).draw(np.zeros(E, dtype=np.int64), rng)
        parts = {x: b for x, _, b in fm.split(start)}
        x_of = fm.group_of[self.s].copy()
        if len(parts) == 1:
            x_of[:] = next(iter(parts))
        self.rows = {x: np.flatnonzero(x_of == x) for x in np.unique(x_of)}
        self.B = {x: np.tile(parts[x], (len(r), 1)) for x, r in self.rows.items()}
        self.total = np.zeros(E)
        self.disc = 1.0
        self.alive = np.ones(E, dtype=bool)
        # states that no action leaves or rewards, and no decision rewards: an episode there has
        # earned all it will
        self.stay = np.ones(arr.n_states, dtype=bool)
        for a in range(arr.n_actions):
            self.stay &= (np.abs(arr.T[a].diagonal() - 1.0) <= 1e-12) & (self.R[a] == 0.0)
        if self.D is not None:
            self.stay &= np.all(self.D == 0.0, axis=0)
        self._cols: dict[int, np.ndarray] = {}

    def cols(self, blk: Any) -> np.ndarray:
        """The column of each observation in ``blk``'s observation block (-1: not there)."""
        c = self._cols.get(id(blk))
        if c is None:
            c = np.full(self.fm.n_observations, -1)
            c[blk.obs] = np.arange(len(blk.obs))
            self._cols[id(blk)] = c
        return c

    def step(self) -> None:
        """Every live episode's greedy action, its reward, the world's move and the belief update."""
        self.alive &= ~self.stay[self.s]
        newB: dict[int, list[np.ndarray]] = {}
        newR: dict[int, list[np.ndarray]] = {}
        for x in list(self.B):
            ep, bx = self.rows[x], self.B[x]
            live = self.alive[ep]
            ep, bx = ep[live], bx[live]
            if not len(ep):
                continue
            act = self.policy.actions[x][np.argmax(bx @ self.policy.vectors[x], axis=1)]
            for a in np.unique(act):
                sel = act == a
                self.act(x, int(a), ep[sel], bx[sel], newB, newR)
        self.B = {x: np.vstack(v) for x, v in newB.items()}
        self.rows = {x: np.concatenate(newR[x]) for x in newB}
        self.disc *= self.g

    def act(self, x: int, a: int, e_a: np.ndarray, b_a: np.ndarray,
            newB: dict[int, list[np.ndarray]], newR: dict[int, list[np.ndarray]]) -> None:
        """Episodes ``e_a`` (beliefs ``b_a`` in group ``x``) take action ``a``."""
        fm, s = self.fm, self.s
        if a >= fm.n_actions:  # a decision: the episode ends
            assert self.D is not None
            self.total[e_a] += self.disc * self.D[a - fm.n_actions, s[e_a]]
            self.alive[e_a] = False
            return
        self.total[e_a] += self.disc * self.R[a, s[e_a]]
        s2 = self.Ts[a].draw(s[e_a], self.rng)
        o = self.Os[a].draw(s2, self.rng)
        s[e_a] = s2
        x2_of = fm.group_of[s2]
        for blk in fm.blocks(x, a):
            m2 = x2_of == blk.x2 if fm.n_groups > 1 else np.ones(len(e_a), dtype=bool)
            if not m2.any():
                continue
            c = self.cols(blk)[o[m2]]
            if np.any(c < 0):
                raise OutsidePlan(f"observation {int(o[m2][np.argmax(c < 0)])} after action {a} "
                                  "has probability 0 in the policy's model")
            w = (blk.Tt @ b_a[m2].T).T * blk.O[:, c].T
            w /= w.sum(axis=1, keepdims=True)
            newB.setdefault(blk.x2, []).append(w)
            newR.setdefault(blk.x2, []).append(e_a[m2])
