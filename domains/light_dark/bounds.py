"""Admissible bounds of light-dark for branch-and-bound.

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
from typing import Any, Protocol

import numpy as np

from beliefplan import GaussianBelief

from .looks import CACHE_LIMIT, Look, PositionSensor

__all__ = ["LightDarkBounds", "LightDarkParameters", "Node"]


class LightDarkParameters(Protocol):
    """What the bounds read of the problem (a :class:`~domains.light_dark.problem.LightDark`)."""

    goal: tuple[float, float]
    move_cost: float
    look_cost: float
    miss_cost: float
    motion_noise: float
    decide_below: float

    @property
    def viewpoints(self) -> np.ndarray: ...

    def noise_sd(self, x: float) -> float: ...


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
        d = math.hypot(g[0] - pose[0] - m0, g[1] - pose[1] - m1)
        q = 2.0 * world.motion_noise**2 * d
        self.belief, self.pose = belief, pose
        self.go = world.move_cost * d + world.miss_cost * (trace + q)
        self.decided = trace <= world.decide_below
        self.bounds: dict[int, float] = {}


class LightDarkBounds:
    """Lower bounds on the optimal cost of light-dark nodes and actions, with their caches.

    Parameters
    ----------
    world : LightDarkParameters
        The problem's parameters (read at every call) and viewpoints.
    sensor : PositionSensor
        Its looks (for the standard bins' probabilities and means).
    """

    def __init__(self, world: LightDarkParameters, sensor: PositionSensor) -> None:
        self.world, self.sensor = world, sensor
        targets = world.viewpoints
        goal = world.goal
        self.c_max = float(np.max(np.abs(sensor.means)))  # the largest standard bin mean
        self.precision = np.array([world.noise_sd(x) ** -2.0 for x in targets[:, 0]])  # per viewpoint
        self.targets = targets
        self.to_goal = np.hypot(targets[:, 0] - goal[0], targets[:, 1] - goal[1])
        self._nodes: dict[int, Node] = {}
        self._lb_cache: dict[Any, float] = {}
        self._route_cache: dict[Any, tuple[np.ndarray, np.ndarray]] = {}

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

    def expected_child_bound(self, look: Look, horizon: int) -> float:
        """:math:`\\sum_s P(s)\\, \\underline{V}(D^s, h - 1)` over a look's outcomes (``horizon`` = h).

        :meth:`tail` with ``h - 1`` steps left, cached in ``look.tails[h]``.
        """
        tail = look.tails.get(horizon)
        if tail is None:
            tail = look.tails[horizon] = self.tail(look, horizon - 1)
        return tail

    def tail(self, look: Look, horizon: int) -> float:
        """:math:`\\sum_s P(s)\\, \\underline{V}(D^s, h)` over a look's outcomes, vectorized."""
        w = self.world
        t, m, c = look.target, look.means, look.cov
        d = np.hypot(w.goal[0] - t[0] - m[:, 0], w.goal[1] - t[1] - m[:, 1])
        trace = float(c[0, 0] + c[1, 1])
        go = w.move_cost * d + w.miss_cost * (trace + 2.0 * w.motion_noise**2 * d)
        if horizon > 0 and trace > w.decide_below:
            go = np.minimum(go, self.continuation(c, t, horizon))
        return float(self.sensor.bin_prob_array @ go)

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
