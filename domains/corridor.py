"""The corridor: Fig. 1-2 of Miura & Shirai in one dimension.

A robot on its approach line at position ``x`` (metres from its start) must
pass a gap of uncertain width ``w`` that lies ``gap_position`` metres ahead, or
take a detour.  Its belief over ``w`` is Gaussian.  It may move forward to any
viewpoint of a grid and measure the width there, with a noise whose standard
deviation grows with the distance to the gap:
``sigma(x) = sigma0 + sigma_per_m * (gap_position - x)``.

Final decisions follow Fig. 2 of the paper (the core's :class:`beliefplan.ThresholdRule`,
:attr:`Corridor.rule`), with robot width ``W``:

(a) ``P(w >= W) >= 1 - delta``: the robot takes the pass;
(c) ``P(w >= W) <= delta``: it takes the detour;
(b) otherwise it observes again or takes the detour, whichever costs less in
    expectation.

The pass costs the drive through the gap and on to the goal; if the gap turns
out narrower than the robot, the robot finds it blocked and detours from the
gap, so the expected cost of "pass" is
``(gap - x) + P(w >= W) * after_gap + P(w < W) * (side + detour_rest)``
(times ``move_cost``).  The detour leaves the approach line straight for the
passageway entrance ``side`` metres to the side at the gap's depth, then runs
``detour_rest`` metres.  Measurements are discretized into ``bins`` equally
probable outcomes at their conditional means (:func:`beliefplan.discretize_normal`)
and fused by the Kalman update (eq. 2 for normals): the outcomes of the core's
:class:`beliefplan.LinearGaussianMeasurement` with ``threshold=None`` (conditional-mean
bins), computed here by one array update for the bounds' sake (:meth:`Corridor._posterior`).
In simulation a real measurement falls in its bin by :func:`beliefplan.bin_index`.

It is the smallest domain where both hill-climbing over viewpoints and
Gaussian fusion matter: looking from close by is precise but leaves less room
to choose the cheaper way round.

Branch-and-bound gets admissible bounds from the structure of the domain
(:meth:`Corridor.action_lower_bound`, :meth:`Corridor.lower_bound`): eq. 3 is
expanded one step further in numpy over every viewpoint, which makes the
bounds exact with up to two steps left, and beyond that a plan that looks
again is bounded by its least detour and a convex-order bound on its chance
of passing (:meth:`Corridor._continuation`).  A look's outcomes are predicted
by one array update with the arithmetic of filterpy's update.  The exhaustive
default is then exact and fast (``docs/benchmarks.md``, section "corridor").
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Sequence
from statistics import NormalDist
from typing import Any

import networkx as nx
import numpy as np
from scipy.special import erfc, erfcx

from beliefplan import (
    DETOUR,
    PASS,
    Action,
    Belief,
    CostModel,
    Decision,
    GaussianBelief,
    Outcome,
    Problem,
    SensorModel,
    Step,
    ThresholdRule,
    bin_index,
    check_number,
    check_params,
    discretize_normal,
    normal_bin_edges,
)
from beliefplan.errors import InvalidProblem

__all__ = ["Corridor", "make_corridor"]

# PASS and DETOUR, imported above, are the core's final motions (beliefplan.PASS, beliefplan.DETOUR)

_CACHE_LIMIT = 200_000
_DEPTH = 1
_P_MARGIN = 1e-12  # probability margin of the termination test inside the bounds


def _slack(value: float) -> float:
    """How much a bound is lowered so that summation order never puts it above the value."""
    return 1e-9 * (1.0 + abs(value)) if math.isfinite(value) else 0.0


@functools.lru_cache(maxsize=1)
def _hardy_littlewood_table() -> tuple[np.ndarray, np.ndarray]:
    """``(E[Z | Z >= a], P(Z >= a))`` for a standard normal ``Z`` on a grid of ``a``."""
    a = np.arange(-12.0, 40.0, 1e-3)
    barycentre = math.sqrt(2.0 / math.pi) / erfcx(a / math.sqrt(2.0))  # phi(a) / P(Z >= a)
    tail = 0.5 * erfc(a / math.sqrt(2.0))
    return np.maximum.accumulate(barycentre), tail


def _pass_probability_bound(t: np.ndarray) -> np.ndarray:
    """Upper bound on ``P(Y >= mu + t sqrt(V))`` over every ``Y`` dominated in convex order by ``N(mu, V)``.

    The sharp bound is ``P(Z >= a)`` with ``E[Z | Z >= a] = t``: ``Y`` may
    gather the upper tail of the normal into its barycentre, and no more.
    From the table, the grid point at or below ``a`` (a larger probability);
    ``1`` for ``t <= 0``.
    """
    bary, tail = _hardy_littlewood_table()
    i = np.searchsorted(bary, t, side="right") - 1
    return np.where(i < 0, 1.0, tail[np.maximum(i, 0)])


class _Sensor(SensorModel):
    """Discretized width measurement and Kalman fusion, one vectorized update per look.

    The outcomes are those of ``LinearGaussianMeasurement(noise_sd(x)**2, bins=bins)``
    (conditional-mean bins), equal to the bit; computing them by :meth:`Corridor._posterior`
    instead is 5x faster per look and does not import filterpy, and the bounds need
    the same arithmetic over arrays of beliefs and viewpoints anyway.
    """

    def __init__(self, c: Corridor) -> None:
        self.c = c

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> Sequence[Outcome]:
        c = self.c
        assert isinstance(belief, GaussianBelief)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        i = c._index.get(action.target)
        r = c.noise_sd(float(action.target)) ** 2 if i is None else float(c._r[i])
        means, post_var = c._posterior(np.float64(mu), np.float64(var), np.float64(r))
        cov = np.array([[float(post_var)]])
        decimals = belief.key_decimals
        return [
            Outcome(p, GaussianBelief._trusted(m, cov, decimals), action.target, f"bin{k} w~{m:.4f}")
            for k, (p, m) in enumerate(zip(c._bin_probs.tolist(), means.tolist()))
        ]


class _Costs(CostModel):
    def __init__(self, c: Corridor) -> None:
        self.c = c
        self.action_cost_range = (c.observe_cost, c.observe_cost + c.move_cost * c.gap_position)
        # the pass and the detour are cheapest from the farthest viewpoint, dearest from the start
        last = c.viewpoints[-1]
        cheapest = c.move_cost * ((c.gap_position - last) + min(c.after_gap, c.side + c.detour_rest))
        lo = min(cheapest, c.detour_time(last))
        hi = max(c.pass_time(0.0, 0.0), c.pass_time(0.0, 1.0), c.detour_time(0.0))
        self.decision_cost_range = (lo, hi)

    def action_cost(self, belief: Belief, pose: Any, action: Action) -> float:
        return self.c.move_cost * abs(float(action.target) - float(pose)) + self.c.observe_cost

    def decision_cost(self, belief: Belief, pose: Any, decision: Decision) -> float:
        c = self.c
        if decision == PASS:
            return c.pass_time(float(pose), c.p_wide(belief))
        return c.detour_time(float(pose))


class Corridor(Problem):
    """The corridor problem (see the module docstring for the model)."""

    def __init__(
        self,
        *,
        gap_position: float = 10.0,
        gap_mean: float = 1.0,
        gap_std: float = 0.15,
        robot_width: float = 0.9,
        delta: float = 0.05,
        sigma0: float = 0.02,
        sigma_per_m: float = 0.03,
        spacing: float = 0.5,
        move_cost: float = 1.0,
        observe_cost: float = 0.5,
        after_gap: float = 5.0,
        side: float = 6.0,
        detour_rest: float = 8.0,
        bins: int = 5,
    ) -> None:
        owner = "corridor"
        check_params(owner, dict(gap_position=gap_position, gap_std=gap_std, robot_width=robot_width,
                                 sigma0=sigma0, spacing=spacing, move_cost=move_cost, side=side), gt=0)
        check_params(owner, dict(sigma_per_m=sigma_per_m, observe_cost=observe_cost,
                                 after_gap=after_gap, detour_rest=detour_rest), ge=0)
        check_number("gap_mean", gap_mean, owner=owner)
        check_number("delta", delta, gt=0, lt=0.5, owner=owner)
        bins = check_number("bins", bins, ge=1, integer=True, owner=owner)
        if spacing >= gap_position:
            raise InvalidProblem(
                f"{owner}: spacing {spacing!r} must be smaller than gap_position {gap_position!r}")
        self.gap_position = float(gap_position)
        self.robot_width = float(robot_width)
        self.delta = float(delta)
        #: Fig. 2's termination rule on ``P(w >= W)``; :meth:`decisions` and :meth:`final_decision` apply it.
        self.rule = ThresholdRule(self.delta, accept=PASS, reject=DETOUR)
        self.sigma0, self.sigma_per_m = float(sigma0), float(sigma_per_m)
        self.spacing = float(spacing)
        self.move_cost, self.observe_cost = float(move_cost), float(observe_cost)
        self.after_gap, self.side, self.detour_rest = float(after_gap), float(side), float(detour_rest)
        self.bins = bins
        n = int(math.floor((gap_position - 1e-9) / spacing))
        self.viewpoints = tuple(round(i * spacing, 9) for i in range(n + 1))
        self._actions = tuple(Action(f"look@{v:g}", target=v) for v in self.viewpoints)
        self._graph = nx.path_graph(self._actions)
        # what outcome prediction and the bounds share (see _posterior, _values)
        self._index = {v: i for i, v in enumerate(self.viewpoints)}
        self._vp = np.array(self.viewpoints, dtype=float)
        self._r = np.array([self.noise_sd(v) ** 2 for v in self.viewpoints])
        self._r_min = float(self._r.min())  # the least noisy look: from the farthest viewpoint
        self._bin_probs, self._cond = discretize_normal(0.0, 1.0, bins)  # standard bins
        self._edges = normal_bin_edges(bins)[1:-1]  # their inner edges, for bin_index in step()
        self._c_pass = NormalDist().inv_cdf(1.0 - self.delta)  # P(w >= W) >= 1 - delta <=> mean >= W + c sd
        self._bound_cache: dict[tuple[float, float, float, int], np.ndarray] = {}
        super().__init__(
            initial_belief=GaussianBelief([gap_mean], [[gap_std**2]]),
            initial_pose=0.0,
            sensor=_Sensor(self),
            costs=_Costs(self),
            name="corridor",
        )

    # -------------------------------------------------------------- model
    def noise_sd(self, x: float) -> float:
        """Standard deviation of a width measurement taken at ``x``."""
        return self.sigma0 + self.sigma_per_m * (self.gap_position - x)

    def p_wide(self, belief: Belief) -> float:
        """:math:`P(w \\ge W)` under a Gaussian belief."""
        assert isinstance(belief, GaussianBelief)
        t = (self.robot_width - float(belief.mean[0])) / math.sqrt(float(belief.cov[0, 0]))
        return 0.5 * math.erfc(t / math.sqrt(2.0))

    def pass_time(self, x: float, p_wide: float) -> float:
        """Expected cost of heading for the gap from ``x`` when it is wide enough with ``p_wide``."""
        blocked = self.side + self.detour_rest
        return self.move_cost * ((self.gap_position - x) + p_wide * self.after_gap + (1 - p_wide) * blocked)

    def detour_time(self, x: float) -> float:
        return self.move_cost * (math.hypot(self.gap_position - x, self.side) + self.detour_rest)

    # -------------------------------------------------------------- hooks
    def actions(self, belief: Belief, pose: Any) -> Sequence[Action]:
        return tuple(a for a in self._actions if a.target >= float(pose) - 1e-9)

    def decisions(self, belief: Belief, pose: Any) -> Sequence[Decision]:
        """Fig. 2 by :attr:`rule`: the pass needs ``P(w >= W) >= 1 - delta``; the detour is always allowed."""
        return self.rule.decisions(self.p_wide(belief))

    def final_decision(self, belief: Belief, pose: Any) -> Decision | None:
        """Fig. 2 (a) and (c) by :attr:`rule`; ``None`` in case (b), where looking again may pay."""
        return self.rule.final_decision(self.p_wide(belief))

    def viewpoint_graph(self) -> nx.Graph:
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Any) -> Sequence[Action]:
        """Climb from the nearest viewpoint (cheapest) and the farthest one (most precise)."""
        acts = self.actions(belief, pose)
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
        mu, var, x = float(belief.mean[0]), float(belief.cov[0, 0]), float(pose)
        q = self.p_wide(belief)
        final = self.rule.final_decision(q)
        if final == PASS:
            return self.pass_time(x, q)
        if final == DETOUR or horizon <= 0:
            return self.detour_time(x)
        qs = self._action_bounds(mu, var, x, horizon)
        best = float(qs.min()) if qs.size else math.inf
        return min(self.detour_time(x), best - _slack(best))

    def action_lower_bound(self, belief: Belief, pose: Any, action: Action, horizon: int) -> float:
        """Admissible bound on the value of ``action`` with ``horizon`` steps left, eq. 3 relaxed.

        :math:`C_m + C_v + \\sum_s P(s)\\, \\underline{V}(v, D^s, h - 1)` over
        the action's own outcomes :math:`D^s` (the same bins and Kalman
        posteriors that :meth:`outcomes` gives, computed as arrays without
        building beliefs), where :math:`\\underline{V}` is

        * with no step left, or at a decided outcome: its exact value;
        * otherwise one more step of eq. 3, exact in the action costs and the
          outcomes, over every viewpoint ``v' >= v`` and "detour now", whose
          outcomes are valued exactly where decided or out of steps and by
          :meth:`_continuation` elsewhere.

        With ``horizon <= 2`` every leaf of that expansion is decided or out
        of steps, so the bound is the exact value of the action.  Bounds are
        lowered by a relative ``1e-9`` so that the arithmetic of the planner
        (which may sum in another order) never ends above them.  All viewpoints
        of a node are bounded in one numpy expression and cached per
        ``(mean, variance, pose, horizon)``.
        """
        assert isinstance(belief, GaussianBelief)
        i = self._index.get(action.target)
        if i is None:
            return -math.inf
        qs = self._action_bounds(float(belief.mean[0]), float(belief.cov[0, 0]), float(pose), horizon)
        v = float(qs[i])
        return v - _slack(v)

    def _action_bounds(self, mu: float, var: float, x: float, horizon: int) -> np.ndarray:
        """:meth:`action_lower_bound` of every viewpoint (``inf`` behind the robot), cached."""
        key = (mu, var, x, horizon)
        qs = self._bound_cache.get(key)
        if qs is None:
            if len(self._bound_cache) > _CACHE_LIMIT:
                self._bound_cache.clear()
            depth = min(horizon, _DEPTH)  # expansions of eq. 3 before the analytic bound
            qs = self._expand(np.array(mu), np.array(var), np.array(x), horizon, depth)
            qs.setflags(write=False)
            self._bound_cache[key] = qs
        return qs

    # ------------------------------------------------- vectorized model
    def _posterior(self, mu: Any, var: Any, r: Any) -> tuple[np.ndarray, np.ndarray]:
        """Bin means and variance of the Kalman posteriors of a look with noise variance ``r``.

        Arrays broadcast; the bins are the last axis of the means.  The
        operations are those of :func:`beliefplan.discretize_normal` and of
        filterpy's update as :meth:`GaussianBelief.update_batch` applies it
        (gain ``P (P + R)^-1``, Joseph-form covariance, the other bins shifted
        by ``(z - z_0) P+ R^-1``), so the values are the same to the last bit
        as those of :meth:`beliefplan.LinearGaussianMeasurement.predict` with
        ``threshold=None``.
        """
        zs = mu[..., None] + np.sqrt(var + r)[..., None] * self._cond
        gain = var * (1.0 / (var + r))
        z0 = zs[..., 0]
        first = mu + gain * (z0 - mu)
        post = ((1.0 - gain) * var) * (1.0 - gain) + (gain * r) * gain
        means = first[..., None] + (zs - z0[..., None]) * (post * (1.0 / r))[..., None]
        return means, post

    def _p_wide_array(self, mu: np.ndarray, var: np.ndarray) -> np.ndarray:
        return 0.5 * erfc(((self.robot_width - mu) / np.sqrt(var)) / math.sqrt(2.0))

    def _values(self, mu: np.ndarray, var: np.ndarray, x: np.ndarray, horizon: int, depth: int) -> np.ndarray:
        """Lower bounds on the optimal cost of the nodes ``(x, N(mu, var), horizon)`` (arrays).

        Exact at decided nodes and with no step left.  An undecided node with
        steps left takes the lesser of the detour from ``x`` and, if ``depth >
        0``, :meth:`_expand` (``depth - 1`` further expansions), else
        :meth:`_continuation`.  The termination test is applied with a margin
        of ``1e-12`` in probability: a node that close to a threshold takes the
        least of the values it might have, so rounding cannot make the bound
        inadmissible.
        """
        q = self._p_wide_array(mu, var)
        lo, hi = self.delta, 1.0 - self.delta
        detour = self.move_cost * (np.hypot(self.gap_position - x, self.side) + self.detour_rest)
        blocked = self.side + self.detour_rest
        passed = self.move_cost * ((self.gap_position - x) + q * self.after_gap + (1 - q) * blocked)
        value = np.where(q <= lo + _P_MARGIN, detour, np.inf)
        value = np.where(q >= hi - _P_MARGIN, np.minimum(value, passed), value)
        open_ = (q > lo - _P_MARGIN) & (q < hi + _P_MARGIN)
        if horizon > 0 and open_.any():
            if depth > 0:
                cont = np.minimum(detour, self._expand(mu, var, x, horizon, depth - 1).min(axis=-1))
            else:
                cont = self._continuation(mu, var, x, horizon)
            und = np.minimum(detour, cont)
        else:
            und = detour
        return np.where(open_, np.minimum(value, und), value)

    def _expand(self, mu: np.ndarray, var: np.ndarray, x: np.ndarray, horizon: int, depth: int) -> np.ndarray:
        """Eq. 3 one step deep: the bound of looking from each viewpoint (last axis); see :meth:`_values`."""
        vp, r = self._vp, self._r
        mu_b, var_b = np.broadcast_arrays(mu, var)
        means, post = self._posterior(mu_b[..., None], var_b[..., None], r)  # (..., V, bins), (..., V)
        x_b = np.broadcast_to(x, mu_b.shape)[..., None]
        at = np.broadcast_to(vp[:, None], means.shape)
        child = self._values(means, post[..., None], at, horizon - 1, depth)
        q = self.move_cost * np.abs(vp - x_b) + self.observe_cost + child @ self._bin_probs
        return np.where(vp >= x_b - 1e-9, q, np.inf)

    def _continuation(self, mu: np.ndarray, var: np.ndarray, x: np.ndarray, horizon: int) -> np.ndarray:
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
        bound of :meth:`_pass_probability` on the probability of ending by the
        pass.
        """
        detour = self.move_cost * (np.hypot(self.gap_position - x, self.side) + self.detour_rest)
        blocked = self.side + self.detour_rest
        p0 = self.move_cost * ((self.gap_position - x) + self.after_gap
                               + self.delta * min(0.0, blocked - self.after_gap))
        pi = self._pass_probability(mu, var, horizon)
        return self.observe_cost + detour - pi * np.maximum(detour - p0, 0.0)

    def _pass_probability(self, mu: np.ndarray, var: np.ndarray, horizon: int) -> np.ndarray:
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
        where ``E[Z | Z >= a] = t`` (:func:`_pass_probability_bound`).
        """
        sharpest = 1.0 / (1.0 / var + horizon / self._r_min)
        spread = np.sqrt(np.maximum(var - sharpest, 0.0))
        need = self.robot_width + self._c_pass * np.sqrt(sharpest) - mu
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(need <= 0, -np.inf, need / spread)
        return _pass_probability_bound(np.nan_to_num(t, nan=-np.inf) - 1e-7)

    # --------------------------------------------------------- simulation
    def sample_world(self, rng: np.random.Generator) -> float:
        return float(self.initial_belief.sample(rng)[0])

    def step(self, world: Any, belief: Belief, pose: Any, action: Action, rng: np.random.Generator) -> Step:
        assert isinstance(belief, GaussianBelief)
        x = float(action.target)
        z = float(world) + rng.normal(0.0, self.noise_sd(x))
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        sd = math.sqrt(var + self.noise_sd(x) ** 2)
        k = bin_index(self._edges, (z - mu) / sd)  # the bin of the standardized predicted measurement
        label = self.sensor.outcomes(belief, pose, action)[k].label
        cost = self.move_cost * abs(x - float(pose)) + self.observe_cost
        return Step(label, cost, world)

    def realized_decision_cost(self, world: Any, pose: Any, decision: Decision) -> float:
        if decision == PASS:
            return self.pass_time(float(pose), 1.0 if float(world) >= self.robot_width else 0.0)
        return self.detour_time(float(pose))


def make_corridor(**params: Any) -> Corridor:
    """Fig. 1-2 in 1-D: a gap of Gaussian width ahead; look closer, pass or detour."""
    return Corridor(**params)


make_corridor.__signature__ = inspect.signature(Corridor)  # type: ignore[attr-defined]
