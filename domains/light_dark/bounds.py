"""The light-dark search hints: the grid of viewpoints, and admissible bounds for branch-and-bound.

:class:`LightDarkBounds` is the problem's :class:`~beliefplan.SearchHints`:
hill-climbing moves over the 4-neighbour grid of viewpoints from the one
nearest the estimate and the one nearest the light.

Every plan ends by driving to the goal, so it either decides now or looks
again, and a plan that looks again pays a look, ends no sharper than its least
noisy viewpoint allows, and travels through that viewpoint to the goal
(:meth:`LightDarkBounds.continuation`).  A node's bound is the cheaper of
deciding now (exact) and that continuation (:meth:`LightDarkBounds.lower`); an
action's is its cost plus its outcomes' bounds, read from the look's posterior
covariance and mean offsets without building the outcomes' beliefs
(:meth:`LightDarkBounds.expected_child_bound`).  :class:`Node` computes once
per belief what the bounds, the decision cost and the termination test need.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import networkx as nx
import numpy as np

from beliefplan import Action, Belief, GaussianBelief, SearchHints
from beliefplan.beliefs import discretize_normal
from beliefplan.measurement import AxesBins

from .cells import CellBelief
from .looks import CACHE_LIMIT, PositionSensor

__all__ = ["LightDarkBounds", "LightDarkParameters", "Node"]


class LightDarkParameters(Protocol):
    """What the bounds read of the problem (a :class:`~domains.light_dark.problem.LightDark`)."""

    goal: tuple[float, float]
    move_cost: float
    look_cost: float
    miss_cost: float
    motion_noise: float
    decide_below: float
    light_x: float
    looks: tuple[Action, ...]

    @property
    def viewpoints(self) -> np.ndarray: ...

    def noise_sd(self, x: float) -> float: ...

    def estimate(self, belief: Belief, pose: Any) -> np.ndarray: ...

    def hop(self, pose: Any, target: Any) -> float: ...


class Node:
    """What the bounds need of a belief at a pose, computed once.

    ``go`` is the cost of "go-to-goal" now, ``decided`` the termination test,
    ``bounds[h]`` :meth:`LightDarkBounds.lower` with ``h`` steps left.  The
    problem's decision cost and termination test read ``go`` and ``decided``.
    """

    __slots__ = ("belief", "pose", "go", "decided", "bounds")

    def __init__(self, world: LightDarkParameters, belief: GaussianBelief, pose: Any) -> None:
        m0, m1 = belief.mean.tolist()
        c = belief.cov
        trace = float(c[0, 0] + c[1, 1])
        g = world.goal
        if isinstance(belief, CellBelief):  # the estimate lies anywhere in its cell: E|goal - estimate|
            d = belief.mean_distance((g[0] - pose[0], g[1] - pose[1]))
        else:  # the estimate is the mean
            d = math.hypot(g[0] - pose[0] - m0, g[1] - pose[1] - m1)
        q = 2.0 * world.motion_noise**2 * d
        self.belief, self.pose = belief, pose
        self.go = world.move_cost * d + world.miss_cost * (trace + q)
        self.decided = trace <= world.decide_below
        self.bounds: dict[int, float] = {}


class LightDarkBounds(SearchHints):
    """The light-dark search hints: the viewpoint grid and lower bounds on nodes and actions, with caches.

    Parameters
    ----------
    world : LightDarkParameters
        The problem's parameters (read at every call), viewpoints and looks.
    sensor : PositionSensor
        Its looks.
    graph : networkx.Graph
        The neighbour graph over the looks.
    """

    def __init__(self, world: LightDarkParameters, sensor: PositionSensor, graph: nx.Graph) -> None:
        self.world, self.sensor, self.graph = world, sensor, graph
        targets = world.viewpoints
        goal = world.goal
        # the largest standard bin mean
        self.c_max = float(np.max(np.abs(discretize_normal(0.0, 1.0, sensor.n_outcomes)[1])))
        self.precision = np.array([world.noise_sd(x) ** -2.0 for x in targets[:, 0]])  # per viewpoint
        self.targets = targets
        self.to_goal = np.hypot(targets[:, 0] - goal[0], targets[:, 1] - goal[1])
        self._nodes: dict[int, Node] = {}
        self._lb_cache: dict[Any, float] = {}
        self._route_cache: dict[Any, tuple[np.ndarray, np.ndarray]] = {}
        self._tails: dict[tuple[int, int], tuple[AxesBins, float]] = {}

    # ------------------------------------------------------------------ the hints
    def viewpoint_graph(self) -> nx.Graph:
        """The grid of viewpoints, each joined to its four neighbours."""
        return self.graph

    def hill_climb_starts(self, belief: Belief, pose: Any) -> Sequence[Action]:
        """The viewpoint nearest the estimate, and the one nearest the light at the estimate's ``y``."""
        w = self.world
        est = w.estimate(belief, pose)
        here = int(np.argmin(np.hypot(*(self.targets - est).T)))
        light = int(np.argmin(np.hypot(self.targets[:, 0] - w.light_x, self.targets[:, 1] - est[1])))
        return (w.looks[here], w.looks[light])

    def lower_bound(self, belief: Belief, pose: Any, horizon: int) -> float:
        """Admissible bound on the optimal cost with ``horizon`` steps left.

        The cheaper of deciding now (exact) and looking again
        (:meth:`continuation`); the light-dark domain of Platt et al. (2010)
        only ever ends by driving to the goal, so every plan is one of the two.
        """
        assert isinstance(belief, GaussianBelief)
        return self.lower(self.node(belief, pose), horizon)

    def action_lower_bound(self, belief: Belief, pose: Any, action: Action, horizon: int) -> float:
        """Admissible bound on the value of ``action``: its cost plus its outcomes' :meth:`lower_bound`.

        :math:`C_m + C_v + \\sum_s P(s)\\, \\underline{V}(D^s, h - 1)`, eq. 3 of Miura
        & Shirai with every child's value replaced by its lower bound.  It is
        computed from the look's posterior covariance and mean offsets, shared
        by every belief with the same covariance (:meth:`PositionSensor.predict
        <domains.light_dark.looks.PositionSensor.predict>`), without building
        the outcomes' beliefs.
        """
        assert isinstance(belief, GaussianBelief)
        w = self.world
        look = self.sensor.predict(belief, pose, action)
        tail = self.expected_child_bound(look, horizon)
        return w.move_cost * w.hop(pose, action.target) + w.look_cost + tail

    def value_bounds(self, belief: Belief, pose: Any, horizon: int) -> tuple[float, float]:
        """Deciding now is always allowed, so its cost bounds the optimum from above."""
        assert isinstance(belief, GaussianBelief)
        node = self.node(belief, pose)
        return (self.lower(node, horizon), node.go)

    # ------------------------------------------------------------------ nodes
    def node(self, belief: GaussianBelief, pose: Any) -> Node:
        """The cached :class:`Node` of a belief at a pose (by identity: beliefs are immutable)."""
        node = self._nodes.get(id(belief))
        if node is None or node.belief is not belief or (node.pose is not pose and node.pose != pose):
            if len(self._nodes) > CACHE_LIMIT:
                self._nodes.clear()
            node = self._nodes[id(belief)] = Node(self.world, belief, pose)
        return node

    def lower(self, node: Node, horizon: int) -> float:
        """Admissible bound on the optimal cost of ``node`` with ``horizon`` steps left, cached.

        Exact when decided or out of steps; otherwise the cheaper of deciding
        now and :meth:`continuation`.
        """
        if horizon <= 0 or node.decided:
            return node.go
        lb = node.bounds.get(horizon)
        if lb is None:
            key = (node.belief.key[1], node.pose, horizon)
            cont = self._lb_cache.get(key)
            if cont is None:
                if len(self._lb_cache) > CACHE_LIMIT:
                    self._lb_cache.clear()
                cont = self._lb_cache[key] = self.continuation(node.belief.cov, node.pose, horizon)
            lb = node.bounds[horizon] = min(node.go, cont)
        return lb

    def expected_child_bound(self, look: AxesBins, horizon: int) -> float:
        """:math:`\\sum_s P(s)\\, \\underline{V}(D^s, h - 1)` over a look's outcomes (``horizon`` = h).

        :meth:`tail` with ``h - 1`` steps left, cached per look and ``h``.
        """
        hit = self._tails.get((id(look), horizon))
        if hit is not None and hit[0] is look:
            return hit[1]
        if len(self._tails) > CACHE_LIMIT:
            self._tails.clear()
        tail = self.tail(look, horizon - 1)
        self._tails[(id(look), horizon)] = (look, tail)
        return tail

    def tail(self, look: AxesBins, horizon: int) -> float:
        """:math:`\\sum_s P(s)\\, \\underline{V}(D^s, h)` over a look's outcomes, vectorized."""
        w = self.world
        t, m, c = tuple(look.origin.tolist()), look.means, look.cov  # t: the viewpoint, as a pose
        d = np.hypot(w.goal[0] - t[0] - m[:, 0], w.goal[1] - t[1] - m[:, 1])
        trace = float(c[0, 0] + c[1, 1])
        go = w.move_cost * d + w.miss_cost * (trace + 2.0 * w.motion_noise**2 * d)
        if horizon > 0 and trace > w.decide_below:
            go = np.minimum(go, self.continuation(c, t, horizon))
        return float(look.probabilities @ go)

    def continuation(self, cov: np.ndarray, pose: Any, horizon: int) -> float:
        """Lower bound on any plan from ``pose`` and covariance ``cov`` that looks again.

        The least, over the viewpoints ``v``, of what such a plan costs if
        ``v`` is the least noisy viewpoint it looks from.  It pays
        ``look_cost`` at least once; it ends no sharper than ``horizon`` looks
        at ``v`` leave it, :math:`\\mathrm{tr}\\,(P^{-1} + h\\,\\sigma(v)^{-2} I)^{-1}`
        (each look adds at most :math:`\\sigma(v)^{-2} I` of information and
        motion noise only removes some); and its motion, the nominal hops from
        ``pose`` through ``v`` to the last viewpoint ``t`` and the final drive
        from ``t`` plus the last mean offset ``m`` to the goal, is by the
        triangle inequality at least ``|v - pose|`` and at least
        ``|v - pose| + |goal - v| - |m|``, ``|m|`` bounded by :meth:`max_offset`.
        With one step left the look's outcomes all decide and their offsets
        average to zero, so by Jensen's inequality the expected final drive is
        at least ``|goal - v|``: no offset to subtract.
        """
        w = self.world
        lam = np.maximum(np.linalg.eigvalsh(cov), 0.0)
        rate = horizon * self.precision
        trace = lam[0] / (1.0 + rate * lam[0]) + lam[1] / (1.0 + rate * lam[1])
        there, via = self.routes(pose)
        reach = 0.0 if horizon == 1 else self.max_offset(float(lam[1]))
        motion = np.maximum(there, via - reach) if reach < math.inf else there
        return w.look_cost + float(np.min(w.miss_cost * trace + w.move_cost * motion))

    def max_offset(self, lam_max: float) -> float:
        """Largest mean offset a look can leave from a prior whose largest eigenvalue is ``lam_max``.

        ``inf`` under motion noise.  A bin's posterior offset is
        :math:`K \\bar z = P S^{-1/2} w` with :math:`|w| \\le \\sqrt 2\\, c`, ``c`` the
        largest standard bin mean, and :math:`\\|P S^{-1/2}\\|^2 = \\lambda_{max}(P
        S^{-1} P) \\le \\lambda_{max}(P)` because :math:`S \\succeq P`.  Without
        motion noise the covariance never grows along a branch, so the current
        one bounds every later look's.
        """
        if self.world.motion_noise:
            return math.inf
        return math.sqrt(2.0 * lam_max) * self.c_max

    def routes(self, pose: Any) -> tuple[np.ndarray, np.ndarray]:
        """Per viewpoint ``v``: ``|v - pose|`` and ``|v - pose| + |goal - v|`` (cached per pose)."""
        routes = self._route_cache.get(pose)
        if routes is None:
            if len(self._route_cache) > CACHE_LIMIT:
                self._route_cache.clear()
            there = np.hypot(self.targets[:, 0] - pose[0], self.targets[:, 1] - pose[1])
            routes = self._route_cache[pose] = (there, there + self.to_goal)
        return routes
