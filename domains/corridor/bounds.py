"""The corridor's search hints: its viewpoint line, and admissible bounds for branch-and-bound.

:class:`CorridorBounds` is the corridor's :class:`~beliefplan.SearchHints`:
hill-climbing walks the line of viewpoints, and the bounds are eq. 3 one step
deeper, then convex order.  Eq. 3 is expanded one step further in numpy over
every viewpoint (:meth:`CorridorBounds.expand`), which makes the bounds exact
with up to two steps left; beyond that a plan that looks again is bounded by
its least detour and a convex-order bound on its chance of passing
(:meth:`CorridorBounds.continuation`, :func:`pass_probability_bound`).  A
look's outcomes come from the core's array Kalman update
(:func:`beliefplan.measurement.scalar_posteriors`), the arithmetic that
predicts them for the planner.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Hashable, Sequence
from statistics import NormalDist
from typing import Any, Protocol

import networkx as nx
import numpy as np
from scipy.special import erfc, erfcx

from beliefplan import Action, Belief, GaussianBelief, SearchHints, ThresholdRule
from beliefplan.beliefs import discretize_normal
from beliefplan.measurement import scalar_posteriors
from beliefplan.termination import DETOUR, PASS

__all__ = ["CorridorBounds", "CorridorParameters", "pass_probability_bound", "slack"]

_CACHE_LIMIT = 200_000
_DEPTH = 1
_P_MARGIN = 1e-12  # probability margin of the termination test inside the bounds


def slack(value: float) -> float:
    """How much a bound is lowered so that summation order never puts it above the value.

    A relative ``1e-9`` of ``value`` (``0`` for an infinite one): the planner
    may sum the same terms in another order.
    """
    return 1e-9 * (1.0 + abs(value)) if math.isfinite(value) else 0.0


@functools.lru_cache(maxsize=1)
def _hardy_littlewood_table() -> tuple[np.ndarray, np.ndarray]:
    """``(E[Z | Z >= a], P(Z >= a))`` for a standard normal ``Z`` on a grid of ``a``."""
    a = np.arange(-12.0, 40.0, 1e-3)
    barycentre = math.sqrt(2.0 / math.pi) / erfcx(a / math.sqrt(2.0))  # phi(a) / P(Z >= a)
    tail = 0.5 * erfc(a / math.sqrt(2.0))
    return np.maximum.accumulate(barycentre), tail


def pass_probability_bound(t: np.ndarray) -> np.ndarray:
    """Upper bound on ``P(Y >= mu + t sqrt(V))`` over every ``Y`` dominated in convex order by ``N(mu, V)``.

    The sharp bound is ``P(Z >= a)`` with ``E[Z | Z >= a] = t``: ``Y`` may
    gather the upper tail of the normal into its barycentre, and no more.
    From the table, the grid point at or below ``a`` (a larger probability);
    ``1`` for ``t <= 0``.

    Examples
    --------
    >>> pass_probability_bound(np.array([-1.0, 0.0])).tolist()
    [1.0, 1.0]
    """
    bary, tail = _hardy_littlewood_table()
    i = np.searchsorted(bary, t, side="right") - 1
    return np.where(i < 0, 1.0, tail[np.maximum(i, 0)])


class CorridorParameters(Protocol):
    """What the bounds read of the problem (a :class:`~domains.corridor.problem.Corridor`)."""

    gap_position: float
    robot_width: float
    delta: float
    move_cost: float
    observe_cost: float
    after_gap: float
    side: float
    detour_rest: float
    bins: int
    viewpoints: tuple[float, ...]
    looks: tuple[Action, ...]
    rule: ThresholdRule

    def noise_sd(self, x: float) -> float: ...

    def p_wide(self, belief: Belief, pose: Any = None) -> float: ...

    def pass_time(self, x: float, p_wide: float) -> float: ...

    def detour_time(self, x: float) -> float: ...

    def actions(self, belief: Belief, pose: Any) -> Sequence[Action]: ...


class CorridorBounds(SearchHints):
    """The corridor's search hints: its line of viewpoints and lower bounds over arrays of beliefs.

    Parameters
    ----------
    corridor : CorridorParameters
        The problem's parameters (read at every call).

    Attributes
    ----------
    noise_var : ndarray (V,)
        The noise variance ``noise_sd(v)**2`` of each viewpoint (that of its look).
    bin_probs, bin_means : ndarray (bins,)
        The standard normal's bins: their probabilities and conditional means.
    """

    def __init__(self, corridor: CorridorParameters) -> None:
        self.corridor = corridor
        self.viewpoints = np.array(corridor.viewpoints, dtype=float)
        self.index: dict[Hashable, int] = {v: i for i, v in enumerate(corridor.viewpoints)}
        self.noise_var = np.array([corridor.noise_sd(v) ** 2 for v in corridor.viewpoints])
        self.bin_probs, self.bin_means = discretize_normal(0.0, 1.0, corridor.bins)
        self.r_min = float(self.noise_var.min())  # the least noisy look: from the farthest viewpoint
        # P(w >= W) >= 1 - delta <=> mean >= W + c_pass sd
        self.c_pass = NormalDist().inv_cdf(1.0 - corridor.delta)
        self._cache: dict[tuple[float, float, float, int], np.ndarray] = {}
        self._graph = nx.path_graph(corridor.looks)

    # ------------------------------------------------------------------ the hints
    def viewpoint_graph(self) -> nx.Graph:
        """The viewpoints' line: each look's neighbours are the next one nearer and farther."""
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Any) -> Sequence[Action]:
        """Climb from the nearest viewpoint (cheapest) and the farthest one (most precise)."""
        acts = self.corridor.actions(belief, pose)
        return (acts[0], acts[-1]) if acts else ()

    def lower_bound(self, belief: Belief, pose: Any, horizon: int) -> float:
        """Admissible bound on the optimal cost with ``horizon`` steps left.

        A decided node (Fig. 2 a/c) and a node with no step left are valued
        exactly.  Otherwise every plan detours now or looks first, so the
        optimum is at least ``min(detour now, min over viewpoints v of
        action_lower_bound(v))``, which is what this returns: it is the exact
        optimum with one or two steps left (see :meth:`action_lower_bound`).
        """
        assert isinstance(belief, GaussianBelief)
        c = self.corridor
        mu, var, x = float(belief.mean[0]), float(belief.cov[0, 0]), float(pose)
        q = c.p_wide(belief)
        final = c.rule.final_decision(q)
        if final == PASS:
            return c.pass_time(x, q)
        if final == DETOUR or horizon <= 0:
            return c.detour_time(x)
        qs = self.action_bounds(mu, var, x, horizon)
        best = float(qs.min()) if qs.size else math.inf
        return min(c.detour_time(x), best - slack(best))

    def action_lower_bound(self, belief: Belief, pose: Any, action: Action, horizon: int) -> float:
        """Admissible bound on the value of ``action`` with ``horizon`` steps left, eq. 3 relaxed.

        :math:`C_m + C_v + \\sum_s P(s)\\, \\underline{V}(v, D^s, h - 1)` over
        the action's own outcomes :math:`D^s` (the same bins and Kalman
        posteriors that the sensor gives, computed as arrays without
        building beliefs), where :math:`\\underline{V}` is

        * with no step left, or at a decided outcome: its exact value;
        * otherwise one more step of eq. 3, exact in the action costs and the
          outcomes, over every viewpoint ``v' >= v`` and "detour now", whose
          outcomes are valued exactly where decided or out of steps and by
          :meth:`continuation` elsewhere.

        With ``horizon <= 2`` every leaf of that expansion is decided or out
        of steps, so the bound is the exact value of the action.  Bounds are
        lowered by a relative ``1e-9`` so that the arithmetic of the planner
        (which may sum in another order) never ends above them.  All viewpoints
        of a node are bounded in one numpy expression and cached per
        ``(mean, variance, pose, horizon)``.  ``-inf`` for a viewpoint off the grid.
        """
        assert isinstance(belief, GaussianBelief)
        i = self.index.get(action.target)
        if i is None:
            return -math.inf
        qs = self.action_bounds(float(belief.mean[0]), float(belief.cov[0, 0]), float(pose), horizon)
        v = float(qs[i])
        return v - slack(v)

    # --------------------------------------------------------- over arrays

    def action_bounds(self, mu: float, var: float, x: float, horizon: int) -> np.ndarray:
        """The bound of looking from every viewpoint (``inf`` behind the robot), cached.

        What :meth:`action_lower_bound` returns, before
        :func:`slack`, for the node ``(x, N(mu, var), horizon)``; cached per
        ``(mu, var, x, horizon)``.
        """
        key = (mu, var, x, horizon)
        qs = self._cache.get(key)
        if qs is None:
            if len(self._cache) > _CACHE_LIMIT:
                self._cache.clear()
            depth = min(horizon, _DEPTH)  # expansions of eq. 3 before the analytic bound
            qs = self.expand(np.array(mu), np.array(var), np.array(x), horizon, depth)
            qs.setflags(write=False)
            self._cache[key] = qs
        return qs

    def p_wide(self, mu: np.ndarray, var: np.ndarray) -> np.ndarray:
        """:math:`P(w \\ge W)` under the beliefs ``N(mu, var)`` (arrays)."""
        return 0.5 * erfc(((self.corridor.robot_width - mu) / np.sqrt(var)) / math.sqrt(2.0))

    def values(self, mu: np.ndarray, var: np.ndarray, x: np.ndarray, horizon: int, depth: int) -> np.ndarray:
        """Lower bounds on the optimal cost of the nodes ``(x, N(mu, var), horizon)`` (arrays).

        Exact at decided nodes and with no step left.  An undecided node with
        steps left takes the lesser of the detour from ``x`` and, if ``depth >
        0``, :meth:`expand` (``depth - 1`` further expansions), else
        :meth:`continuation`.  The termination test is applied with a margin
        of ``1e-12`` in probability: a node that close to a threshold takes the
        least of the values it might have, so rounding cannot make the bound
        inadmissible.
        """
        c = self.corridor
        q = self.p_wide(mu, var)
        lo, hi = c.delta, 1.0 - c.delta
        detour = c.move_cost * (np.hypot(c.gap_position - x, c.side) + c.detour_rest)
        blocked = c.side + c.detour_rest
        passed = c.move_cost * ((c.gap_position - x) + q * c.after_gap + (1 - q) * blocked)
        value = np.where(q <= lo + _P_MARGIN, detour, np.inf)
        value = np.where(q >= hi - _P_MARGIN, np.minimum(value, passed), value)
        open_ = (q > lo - _P_MARGIN) & (q < hi + _P_MARGIN)
        if horizon > 0 and open_.any():
            if depth > 0:
                cont = np.minimum(detour, self.expand(mu, var, x, horizon, depth - 1).min(axis=-1))
            else:
                cont = self.continuation(mu, var, x, horizon)
            und = np.minimum(detour, cont)
        else:
            und = detour
        return np.where(open_, np.minimum(value, und), value)

    def expand(self, mu: np.ndarray, var: np.ndarray, x: np.ndarray, horizon: int, depth: int) -> np.ndarray:
        """Eq. 3 one step deep: the bound of looking from each viewpoint (last axis); see :meth:`values`."""
        c, vp, r = self.corridor, self.viewpoints, self.noise_var
        mu_b, var_b = np.broadcast_arrays(mu, var)
        # means (..., V, bins), variances (..., V)
        means, post = scalar_posteriors(mu_b[..., None], var_b[..., None], r, self.bin_means)
        x_b = np.broadcast_to(x, mu_b.shape)[..., None]
        at = np.broadcast_to(vp[:, None], means.shape)
        child = self.values(means, post[..., None], at, horizon - 1, depth)
        q = c.move_cost * np.abs(vp - x_b) + c.observe_cost + child @ self.bin_probs
        return np.where(vp >= x_b - 1e-9, q, np.inf)

    def continuation(self, mu: np.ndarray, var: np.ndarray, x: np.ndarray, horizon: int) -> np.ndarray:
        """Analytic lower bound on the plans that look again from ``(x, N(mu, var))``, ``horizon >= 1``.

        Such a plan pays ``observe_cost`` at least once and ends either by a
        detour or by the pass.  A detour from any viewpoint ``y >= x`` costs at
        least the detour ``D`` from ``x`` (triangle inequality: the robot only
        moves forward along the approach line).  The pass costs ``move_cost *
        ((gap - x) + after_gap + (1 - p)(side + detour_rest - after_gap))``
        with ``p >= 1 - delta`` (Fig. 2 a), so at least ``P0 = move_cost *
        (gap - x + after_gap + delta * min(0, side + detour_rest -
        after_gap))``.  Hence the cost is at least ``observe_cost + D - pi (D -
        P0)`` (if ``P0 < D``; ``observe_cost + D`` otherwise), with ``pi`` the
        bound of :meth:`pass_probability` on the probability of ending by the
        pass.
        """
        c = self.corridor
        detour = c.move_cost * (np.hypot(c.gap_position - x, c.side) + c.detour_rest)
        blocked = c.side + c.detour_rest
        p0 = c.move_cost * ((c.gap_position - x) + c.after_gap
                            + c.delta * min(0.0, blocked - c.after_gap))
        pi = self.pass_probability(mu, var, horizon)
        return c.observe_cost + detour - pi * np.maximum(detour - p0, 0.0)

    def pass_probability(self, mu: np.ndarray, var: np.ndarray, horizon: int) -> np.ndarray:
        """Upper bound on the probability that a plan of ``horizon`` looks from ``N(mu, var)`` passes.

        The pass needs ``mean >= W + c sd`` at the end (``c`` the standard
        normal ``1 - delta`` quantile), with ``sd^2 >= s^2 = (1/var + horizon /
        r_min)^-1``, ``r_min`` the noise variance of the farthest viewpoint:
        precisions add up, and no look is sharper.  The posterior mean is a
        martingale (the bins' conditional means average to the predicted
        measurement, and the Kalman mean is linear in it), and its final value
        is dominated in convex order by ``N(mu, var - s^2)``.  By induction
        over the steps: a look with noise ``r`` moves the mean of the
        continuous model by ``N(0, var - var')``, and each bin's mean is the
        conditional mean of that move over the bin, so for a convex ``f``
        (by Jensen's inequality, and as a normal's convex expectations grow
        with its variance) ``E f(final mean) <= E f(N(mu, var - var' + var' -
        s'^2))`` with ``s'^2 = (1/var' + (horizon - 1)/r_min)^-1 >= s^2``.
        For any distribution dominated in convex order by ``N(mu, V)``, the
        probability of reaching ``mu + t sqrt(V)`` is at most ``P(Z >= a)``
        where ``E[Z | Z >= a] = t`` (:func:`pass_probability_bound`).
        """
        sharpest = 1.0 / (1.0 / var + horizon / self.r_min)
        spread = np.sqrt(np.maximum(var - sharpest, 0.0))
        need = self.corridor.robot_width + self.c_pass * np.sqrt(sharpest) - mu
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(need <= 0, -np.inf, need / spread)
        return pass_probability_bound(np.nan_to_num(t, nan=-np.inf) - 1e-7)
