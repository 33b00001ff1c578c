"""The corridor: Fig. 1-2 of Miura & Shirai in one dimension.

A robot on its approach line at position ``x`` (metres from its start) must
pass a gap of uncertain width ``w`` that lies ``gap_position`` metres ahead, or
take a detour.  Its belief over ``w`` is Gaussian.  It may move forward to any
viewpoint of a grid and measure the width there, with a noise whose standard
deviation grows with the distance to the gap:
``sigma(x) = sigma0 + sigma_per_m * (gap_position - x)``.

Final decisions follow Fig. 2 of the paper, with robot width ``W``:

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
and fused by the Kalman update (eq. 2 for normals).

It is the smallest domain where both hill-climbing over viewpoints and
Gaussian fusion matter: looking from close by is precise but leaves less room
to choose the cheaper way round.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from typing import Any

import networkx as nx
import numpy as np
from scipy import stats

from beliefplan import (
    Action,
    Belief,
    CostModel,
    Decision,
    GaussianBelief,
    Outcome,
    Problem,
    SensorModel,
    Step,
    discretize_normal,
)
from beliefplan.errors import InvalidProblem

__all__ = ["Corridor", "make_corridor"]

PASS = Decision("pass")
DETOUR = Decision("detour")


class _Sensor(SensorModel):
    def __init__(self, c: Corridor) -> None:
        self.c = c

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> Sequence[Outcome]:
        c = self.c
        assert isinstance(belief, GaussianBelief)
        x = float(action.target)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        r = c.noise_sd(x) ** 2
        probs, zs = discretize_normal(mu, math.sqrt(var + r), c.bins)
        posts = belief.update_batch(zs, [[r]])
        return [
            Outcome(float(p), post, action.target, f"bin{k} w~{post.mean[0]:.4f}")
            for k, (p, post) in enumerate(zip(probs, posts))
        ]


class _Costs(CostModel):
    def __init__(self, c: Corridor) -> None:
        self.c = c
        self.action_cost_range = (c.observe_cost, c.observe_cost + c.move_cost * c.gap_position)
        lo = min(c.pass_time(c.gap_position - c.spacing, 1.0), c.detour_time(c.gap_position))
        hi = max(c.pass_time(0.0, 0.0), c.detour_time(0.0))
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
        positive = dict(gap_position=gap_position, gap_std=gap_std, robot_width=robot_width,
                        spacing=spacing, move_cost=move_cost, side=side)
        for k, v in positive.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidProblem(f"{k} must be a finite number > 0, got {v!r}")
        nonneg = dict(sigma0=sigma0, sigma_per_m=sigma_per_m, observe_cost=observe_cost,
                      after_gap=after_gap, detour_rest=detour_rest)
        for k, v in nonneg.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidProblem(f"{k} must be a finite number >= 0, got {v!r}")
        if sigma0 + sigma_per_m * gap_position <= 0 or sigma0 <= 0:
            raise InvalidProblem(f"sigma0 must be > 0, got {sigma0!r}")
        if not 0.0 < delta < 0.5:
            raise InvalidProblem(f"delta must be in (0, 0.5), got {delta!r}")
        if not isinstance(bins, int) or bins < 1:
            raise InvalidProblem(f"bins must be a whole number >= 1, got {bins!r}")
        if spacing >= gap_position:
            raise InvalidProblem(f"spacing {spacing!r} must be smaller than gap_position {gap_position!r}")
        self.gap_position = float(gap_position)
        self.robot_width = float(robot_width)
        self.delta = float(delta)
        self.sigma0, self.sigma_per_m = float(sigma0), float(sigma_per_m)
        self.spacing = float(spacing)
        self.move_cost, self.observe_cost = float(move_cost), float(observe_cost)
        self.after_gap, self.side, self.detour_rest = float(after_gap), float(side), float(detour_rest)
        self.bins = bins
        n = int(math.floor((gap_position - 1e-9) / spacing))
        self.viewpoints = tuple(round(i * spacing, 9) for i in range(n + 1))
        self._actions = tuple(Action(f"look@{v:g}", target=v) for v in self.viewpoints)
        self._graph = nx.path_graph(self._actions)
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
        return (PASS, DETOUR) if self.p_wide(belief) >= 1 - self.delta else (DETOUR,)

    def final_decision(self, belief: Belief, pose: Any) -> Decision | None:
        p = self.p_wide(belief)
        if p >= 1 - self.delta:
            return PASS
        if p <= self.delta:
            return DETOUR
        return None

    def viewpoint_graph(self) -> nx.Graph:
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Any) -> Sequence[Action]:
        """Climb from the nearest viewpoint (cheapest) and the farthest one (most precise)."""
        acts = self.actions(belief, pose)
        return (acts[0], acts[-1]) if acts else ()

    def lower_bound(self, belief: Belief, pose: Any, horizon: int) -> float:
        # Any plan ends by passing (>= the unobstructed pass from here) or by a
        # detour from further on (>= the detour from here: triangle inequality).
        x = float(pose)
        return min(self.pass_time(x, 1.0), self.detour_time(x))

    def action_lower_bound(self, belief: Belief, pose: Any, action: Action, horizon: int) -> float:
        # get to the viewpoint and look, then at least the bound from there
        return self.costs.action_cost(belief, pose, action) + self.lower_bound(belief, action.target, 0)

    # --------------------------------------------------------- simulation
    def sample_world(self, rng: np.random.Generator) -> float:
        return float(self.initial_belief.sample(rng)[0])

    def step(self, world: Any, belief: Belief, pose: Any, action: Action, rng: np.random.Generator) -> Step:
        assert isinstance(belief, GaussianBelief)
        x = float(action.target)
        z = float(world) + rng.normal(0.0, self.noise_sd(x))
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        sd = math.sqrt(var + self.noise_sd(x) ** 2)
        k = min(int(stats.norm.cdf(z, mu, sd) * self.bins), self.bins - 1)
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
