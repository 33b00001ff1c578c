"""A plain memoized belief-tree DP for finite-horizon discrete POMDPs.

This module is the reference the ``dp`` and ``peers`` benchmark suites measure
``beliefplan.plan`` and pomdp-py against.  It shares no code with beliefplan or
with ``domains/pomdp_file/``: the solver is written from the finite-horizon
Bellman equation

    V_0(b) = 0
    V_h(b) = opt_a [ r(b, a) + gamma * sum_o P(o | b, a) V_{h-1}(b_ao) ]

with ``opt`` = max for ``values: reward`` and min for ``values: cost``, and its
problems come from :mod:`benchmarks.plain_reader`, its own reader of Tony
Cassandra's ``.pomdp`` files.  The solver is deliberately plain: per decision
node a Python loop over actions and observations, each posterior computed with
numpy, the memo keyed by the steps left and the bytes of the belief rounded to
12 decimals, and nodes with one step left valued without building any
posterior (``V_0 = 0``).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

__all__ = ["PlainPOMDP", "DPResult", "solve", "solve_horizons"]


@dataclass(frozen=True)
class PlainPOMDP:
    """A finite POMDP as dense arrays, in cost form.

    Attributes
    ----------
    T : numpy.ndarray, shape (A, S, S)
        ``T[a, s, s']`` transition probabilities.
    O : numpy.ndarray, shape (A, S, Z)
        ``O[a, s', o]`` observation probabilities after arriving in ``s'``.
    C : numpy.ndarray, shape (A, S)
        Expected immediate cost of ``a`` in ``s`` (the negated reward for a reward problem).
    start : numpy.ndarray, shape (S,)
        Initial belief.
    discount : float
    rewards : bool
        Whether the problem was stated in rewards (values are then reported as rewards).
    name : str
    """

    T: np.ndarray
    O: np.ndarray  # noqa: E741 - the standard name
    C: np.ndarray
    start: np.ndarray
    discount: float
    rewards: bool = False
    name: str = "pomdp"

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(S, A, Z)``: the numbers of states, actions and observations."""
        return self.T.shape[1], self.T.shape[0], self.O.shape[2]


@dataclass(frozen=True)
class DPResult:
    """What :func:`solve` returns.

    Attributes
    ----------
    cost : float
        Optimal expected discounted cost from the start belief.
    value : float
        ``-cost`` for a reward problem, else ``cost``: the figure in the file's own terms.
    nodes : int
        Distinct (belief, steps-left) decision nodes expanded (the memo size).
    seconds : float
    """

    cost: float
    value: float
    nodes: int
    seconds: float


def _bellman(problem: PlainPOMDP, memo: dict[tuple[int, bytes], float],
             factors: Sequence[float]) -> Callable[[np.ndarray, int], float]:
    """The memoized ``V_h(b)`` in cost form.

    ``factors[h]`` discounts the future of a node with ``h`` steps left; ``memo``
    maps ``(h, rounded belief bytes)`` to the value.
    """
    T, O, C = problem.T, problem.O, problem.C  # noqa: E741
    n_a = T.shape[0]
    n_z = O.shape[2]
    obs_cols = [[np.ascontiguousarray(O[a][:, o]) for o in range(n_z)] for a in range(n_a)]

    def value(b: np.ndarray, h: int) -> float:
        key = (h, (np.round(b, 12) + 0.0).tobytes())
        hit = memo.get(key)
        if hit is not None:
            return hit
        best = math.inf
        g = factors[h]
        for a in range(n_a):
            q = float(C[a] @ b)
            if h > 1:  # with one step left the future is V_0 = 0: no posteriors are built
                pred = b @ T[a]
                future = 0.0
                for col in obs_cols[a]:
                    joint = pred * col
                    p = float(joint.sum())
                    if p > 0.0:
                        future += p * value(joint / p, h - 1)
                q += g * future
            if q < best:
                best = q
        memo[key] = best
        return best

    return value


@contextmanager
def _deep_enough(horizon: int) -> Iterator[None]:
    """Raise the recursion limit for the duration of a ``horizon``-deep recursion."""
    limit = sys.getrecursionlimit()
    if horizon + 100 > limit:
        sys.setrecursionlimit(horizon + 100)
    try:
        yield
    finally:
        sys.setrecursionlimit(limit)


def solve(problem: PlainPOMDP, horizon: int, belief: np.ndarray | None = None, *,
          discounts: Sequence[float] | None = None) -> DPResult:
    """Exact finite-horizon optimum by memoized expectimin over the belief tree.

    Parameters
    ----------
    problem : PlainPOMDP
    horizon : int
        Decision steps; ``V_0 = 0``.
    belief : numpy.ndarray, optional
        Start here instead of ``problem.start``.
    discounts : sequence of float, optional
        ``discounts[d - 1]`` discounts the future of the decision at depth ``d``
        (the root is depth 1) instead of ``problem.discount``; ``horizon`` of them.

    Returns
    -------
    DPResult
    """
    t0 = time.perf_counter()
    if discounts is not None and len(discounts) != horizon:
        raise ValueError(f"discounts: expected {horizon} factors, got {len(discounts)}")

    # a node with h steps left is at depth horizon - h + 1
    factors = [problem.discount] * (horizon + 1) if discounts is None else [0.0, *reversed(discounts)]
    memo: dict[tuple[int, bytes], float] = {}
    value = _bellman(problem, memo, factors)
    b0 = problem.start if belief is None else np.asarray(belief, dtype=float)
    with _deep_enough(horizon):
        cost = value(b0, horizon) if horizon > 0 else 0.0
    return DPResult(cost=cost, value=-cost if problem.rewards else cost, nodes=len(memo),
                    seconds=time.perf_counter() - t0)


def solve_horizons(problem: PlainPOMDP, horizon: int) -> list[float]:
    """The optimal values from ``problem.start`` for every horizon ``0..horizon``, in the file's terms.

    One memo serves every horizon (a node's value depends only on its belief and
    the steps left), so this costs about one :func:`solve` at ``horizon``.

    Parameters
    ----------
    problem : PlainPOMDP
    horizon : int

    Returns
    -------
    list of float
        ``horizon + 1`` values, ``V_0 = 0`` first; rewards for a reward problem, like
        :attr:`DPResult.value`.
    """
    value = _bellman(problem, {}, [problem.discount] * (horizon + 1))
    sign = -1.0 if problem.rewards else 1.0
    with _deep_enough(horizon):
        return [0.0, *(sign * value(problem.start, h) for h in range(1, horizon + 1))]
