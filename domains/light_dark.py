"""Light-dark: move in order to sense better (Platt, Tedrake, Kaelbling & Lozano-Perez 2010).

The continuous belief-space benchmark of "Belief space planning assuming
maximum likelihood observations" (RSS 2010).  A robot in the plane does not
know exactly where it is: its belief over its position is a normal
distribution.  It observes its position with a noise whose standard deviation
grows with the squared distance from a light along the x axis,

.. math:: \\sigma(v) = \\sigma_{min} + k\\,(v_x - x_{light})^2,

and it must end at a goal.  Heading for the goal straight away is short but
blind; a detour into the light is long but ends with a sharp belief.  It is
the paper's idea (choose where to sense from, weighing the motion against the
information) in another setting.

The model, as a beliefplan :class:`~beliefplan.Problem`:

* the pose is the viewpoint the robot last commanded itself to (start, or a
  point of a regular grid of candidate viewpoints); the belief is a
  :class:`~beliefplan.GaussianBelief` over the robot's position *relative to
  that pose* (mean: the estimated offset, covariance: the uncertainty), so
  equal uncertainty at the same viewpoint is recognized as the same belief by
  the planner's memo;
* action "look@x,y" commands the motion from the estimated position to the
  grid point, charged as the paper's :math:`C_m(x_i, x_{i+1})`: ``move_cost``
  times the nominal distance between the two viewpoints, plus ``look_cost``
  (:math:`C_v`); then it measures
  the position ``z = x + v``, ``v ~ N(0, sigma(x,y)^2 I)``;
* the predicted innovation ``z - target ~ N(0, S)`` is discretized into
  ``n_outcomes`` equally probable bins along each principal axis of ``S``
  (:func:`beliefplan.discretize_normal`); each bin's posterior is the Kalman
  posterior at the bin's conditional mean.  All bins share one posterior
  covariance, so a look is predicted by one vectorized Kalman update (the
  Joseph form filterpy uses) per prior covariance and target, shared by every
  belief that differs only by its mean offset;
* the final decision "go-to-goal" drives from the estimated position to the
  goal: ``move_cost * |goal - estimate| + miss_cost * E|error|^2``, the
  expected squared error being the trace of the covariance: the cost grows
  with the remaining uncertainty.  It is taken at once (Fig. 2 a) when the
  trace falls under ``decide_below``.

In execution (:meth:`LightDark.step`) the robot knows its real measurement
and keeps the exact Kalman estimate; the plan's branch stands for it with the
representative of its bin.  The covariance after a measurement does not depend
on the measured value, so planned and realized uncertainty agree exactly; only
the final drive's length differs, to second order in the spread within a bin
divided by the distance to the goal.

Motion noise (``motion_noise``, a standard deviation per square root of unit
distance) is optional; it grows with the nominal distance.

Branch-and-bound gets admissible bounds from the structure of the domain
(:meth:`LightDark.lower_bound`, :meth:`LightDark.action_lower_bound`): every
plan ends by driving to the goal, so it either decides now or looks again,
and a plan that looks again pays a look, ends no sharper than its least
noisy viewpoint allows, and travels through that viewpoint to the goal.
Bounds that tight make the exhaustive search over every viewpoint, ordered
by the action bound, exact and faster than hill-climbing on this domain
(``docs/benchmarks.md``, section "light-dark").
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from typing import Any

import networkx as nx
import numpy as np

from beliefplan import (
    Action,
    Belief,
    CostModel,
    Decision,
    GaussianBelief,
    GaussianLikelihood,
    Outcome,
    Problem,
    SensorModel,
    Step,
    bin_index,
    check_number,
    check_params,
    discretize_normal,
    normal_bin_edges,
)
from beliefplan.errors import InvalidProblem

__all__ = ["LightDark", "make_light_dark", "GO"]

#: The final decision: drive from the estimated position to the goal.
GO = Decision("go-to-goal")

_CACHE_LIMIT = 200_000
_OWNER = "light-dark"  # the prefix of the messages of bad parameters


def _point(name: str, value: Any) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidProblem(f"{_OWNER}: {name} must be a pair of numbers, got {value!r}") from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise InvalidProblem(f"{_OWNER}: {name} must be a pair of finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]))


class _Sensor(SensorModel):
    def __init__(self, world: LightDark) -> None:
        self.w = world

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> Sequence[Outcome]:
        return self.w.predict_outcomes(belief, pose, action)


class _Costs(CostModel):
    def __init__(self, world: LightDark) -> None:
        self.w = world

    def action_cost(self, belief: Belief, pose: Any, action: Action) -> float:
        w = self.w
        return w.move_cost * w.hop(pose, action.target) + w.look_cost

    def decision_cost(self, belief: Belief, pose: Any, decision: Decision) -> float:
        return self.w.go_cost(belief, pose)


class _Look:
    """One look's prediction, shared by every belief with the same covariance.

    ``cov`` is the posterior covariance (the same for every bin), ``means``
    the bins' posterior mean offsets (row ``i * n + j``: bin ``(i, j)``), and
    ``tails[h]`` caches :math:`\\sum_s P(s)\\, \\underline{V}(D^s, h - 1)`, the
    probability-weighted :meth:`LightDark.lower_bound` of the outcomes with
    ``h - 1`` steps left.  The outcomes themselves (one belief per bin) are
    built only when the planner asks for them: the bounds need none.
    """

    __slots__ = ("target", "cov", "means", "tails", "_world", "_decimals", "_outcomes")

    def __init__(self, world: LightDark, target: Any, cov: np.ndarray, means: np.ndarray,
                 decimals: int) -> None:
        self.target, self.cov, self.means = target, cov, means
        self.tails: dict[int, float] = {}
        self._world, self._decimals = world, decimals
        self._outcomes: list[Outcome] | None = None

    @property
    def outcomes(self) -> list[Outcome]:
        if self._outcomes is None:
            w = self._world
            cov = GaussianBelief(np.zeros(2), self.cov).cov  # validated once per look
            self._outcomes = [
                Outcome(p, GaussianBelief._trusted(m, cov, self._decimals), self.target, label)
                for p, m, label in zip(w._bin_probs, self.means, w._bin_labels)
            ]
        return self._outcomes


class _Node:
    """What the bounds need of a belief at a pose, computed once.

    ``go`` is the cost of "go-to-goal" now, ``decided`` the termination test,
    ``bounds[h]`` :meth:`LightDark.lower_bound` with ``h`` steps left.
    """

    __slots__ = ("belief", "pose", "go", "decided", "bounds")

    def __init__(self, world: LightDark, belief: GaussianBelief, pose: Any) -> None:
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


class LightDark(Problem):
    """The light-dark domain (see the module docstring for the model).

    Parameters
    ----------
    start, goal : pair of float
        The robot's nominal start and the goal.
    light_x : float
        Where the observation noise is least.
    sigma_min, noise_gain : float
        ``sigma(v) = sigma_min + noise_gain * (v_x - light_x)**2``.
    initial_std : float
        Standard deviation of the initial belief along each axis.
    spacing : float
        Grid spacing of the candidate viewpoints.
    bounds : (xmin, xmax, ymin, ymax)
        Region of the viewpoint grid.
    move_cost, look_cost, miss_cost : float
        Cost per unit of motion, per measurement, and per unit of expected
        squared final error.
    motion_noise : float
        Motion noise standard deviation per square root of unit distance.
    n_outcomes : int
        Bins per principal axis of a predicted measurement (``n_outcomes**2`` outcomes).
    decide_below : float
        Take the final decision at once when the covariance trace is under this.

    Examples
    --------
    >>> import beliefplan
    >>> p = beliefplan.make("light-dark")
    >>> plan = beliefplan.plan(p, horizon=1)
    >>> plan.first_action.target[0] > p.initial_pose[0]   # it heads for the light
    True
    """

    def __init__(
        self,
        *,
        start: Sequence[float] = (2.0, 2.0),
        goal: Sequence[float] = (0.0, 0.0),
        light_x: float = 5.0,
        sigma_min: float = 0.3,
        noise_gain: float = 0.5,
        initial_std: float = 1.0,
        spacing: float = 1.0,
        bounds: Sequence[float] = (0.0, 6.0, -1.0, 3.0),
        move_cost: float = 1.0,
        look_cost: float = 0.1,
        miss_cost: float = 10.0,
        motion_noise: float = 0.0,
        n_outcomes: int = 3,
        decide_below: float = 0.02,
    ) -> None:
        self.start = _point("start", start)
        self.goal = _point("goal", goal)
        check_number("light_x", light_x, owner=_OWNER)
        check_params(_OWNER, dict(sigma_min=sigma_min, initial_std=initial_std, spacing=spacing), gt=0)
        check_params(_OWNER, dict(noise_gain=noise_gain, move_cost=move_cost, look_cost=look_cost,
                                  miss_cost=miss_cost, motion_noise=motion_noise,
                                  decide_below=decide_below), ge=0)
        n_outcomes = check_number("n_outcomes", n_outcomes, ge=1, integer=True, owner=_OWNER)
        try:
            xmin, xmax, ymin, ymax = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise InvalidProblem(
                f"{_OWNER}: bounds must be (xmin, xmax, ymin, ymax), got {bounds!r}") from None
        if not all(map(math.isfinite, (xmin, xmax, ymin, ymax))) or xmin > xmax or ymin > ymax:
            raise InvalidProblem(
                f"{_OWNER}: bounds must be finite with xmin <= xmax, ymin <= ymax, got {bounds!r}")
        nx_, ny_ = (int(math.floor((hi - lo) / spacing + 1e-9)) + 1
                    for lo, hi in ((xmin, xmax), (ymin, ymax)))
        if nx_ * ny_ > 20_000:
            raise InvalidProblem(f"{_OWNER}: spacing {spacing!r} gives {nx_ * ny_} viewpoints; at most 20000")
        self.light_x = float(light_x)
        self.sigma_min, self.noise_gain = float(sigma_min), float(noise_gain)
        self.initial_std = float(initial_std)
        self.spacing = float(spacing)
        self.bounds = (xmin, xmax, ymin, ymax)
        self.move_cost, self.look_cost, self.miss_cost = float(move_cost), float(look_cost), float(miss_cost)
        self.motion_noise = float(motion_noise)
        self.n_outcomes = n_outcomes
        self.decide_below = float(decide_below)

        xs = [round(xmin + i * spacing, 9) for i in range(nx_)]
        ys = [round(ymin + j * spacing, 9) for j in range(ny_)]
        grid = {(i, j): Action(f"look@{x:g},{y:g}", target=(x, y)) for i, x in enumerate(xs)
                for j, y in enumerate(ys)}
        self._actions = tuple(grid.values())
        self._graph = nx.Graph()
        self._graph.add_nodes_from(self._actions)
        for (i, j), a in grid.items():
            for nb in ((i + 1, j), (i, j + 1)):
                if nb in grid:
                    self._graph.add_edge(a, grid[nb])
        self._targets = np.array([a.target for a in self._actions])
        self._probs, self._means = discretize_normal(0.0, 1.0, n_outcomes)
        self._edges = normal_bin_edges(n_outcomes)[1:-1]  # inner edges of the standard bins
        # the n_outcomes**2 bins of a measurement, row i * n + j: bin (i, j)
        ii, jj = np.divmod(np.arange(n_outcomes**2), n_outcomes)
        self._bin_means = np.column_stack([self._means[ii], self._means[jj]])
        self._bin_probs = [float(self._probs[i] * self._probs[j]) for i, j in zip(ii, jj)]
        self._bin_labels = [f"bin{i}{j}" for i, j in zip(ii, jj)]
        self._cache: dict[Any, _Look] = {}
        self._bin_prob_array = np.array(self._bin_probs)
        self._lb_cache: dict[Any, float] = {}
        self._nodes: dict[int, _Node] = {}
        self._c_max = float(np.max(np.abs(self._means)))
        self._precision = np.array([self.noise_sd(x) ** -2.0 for x in self._targets[:, 0]])
        self._to_goal = np.hypot(self._targets[:, 0] - self.goal[0], self._targets[:, 1] - self.goal[1])
        self._route_cache: dict[Any, tuple[np.ndarray, np.ndarray]] = {}
        b0 = GaussianBelief([0.0, 0.0], np.eye(2) * self.initial_std**2)
        super().__init__(
            initial_belief=b0,
            initial_pose=self.start,
            sensor=_Sensor(self),
            costs=_Costs(self),
            name=_OWNER,
        )

    # ------------------------------------------------------------------ model
    @property
    def viewpoints(self) -> np.ndarray:
        """The candidate viewpoints, shape ``(n, 2)``."""
        return self._targets.copy()

    def noise_sd(self, x: float) -> float:
        """Standard deviation of a position measurement taken at abscissa ``x``."""
        return self.sigma_min + self.noise_gain * (x - self.light_x) ** 2

    def estimate(self, belief: Belief, pose: Any) -> np.ndarray:
        """The estimated absolute position: the pose plus the belief's mean offset."""
        assert isinstance(belief, GaussianBelief)
        return np.asarray(pose, float) + belief.mean

    @staticmethod
    def hop(pose: Any, target: Any) -> float:
        """Nominal distance between two viewpoints: :math:`C_m(x_i, x_{i+1})` per unit cost."""
        return math.hypot(target[0] - pose[0], target[1] - pose[1])

    def command_distance(self, belief: Belief, pose: Any, target: Any) -> float:
        """Length of the motion commanded from the estimated position to ``target``."""
        m = belief.mean  # type: ignore[attr-defined]
        return math.hypot(target[0] - pose[0] - float(m[0]), target[1] - pose[1] - float(m[1]))

    def go_cost(self, belief: Belief, pose: Any) -> float:
        """Expected cost of "go-to-goal": the drive plus ``miss_cost`` times E|error|^2."""
        assert isinstance(belief, GaussianBelief)
        return self._node(belief, pose).go

    def _node(self, belief: GaussianBelief, pose: Any) -> _Node:
        """The cached :class:`_Node` of a belief at a pose (by identity: beliefs are immutable)."""
        node = self._nodes.get(id(belief))
        if node is None or node.belief is not belief or (node.pose is not pose and node.pose != pose):
            if len(self._nodes) > _CACHE_LIMIT:
                self._nodes.clear()
            node = self._nodes[id(belief)] = _Node(self, belief, pose)
        return node

    def _motion_cov(self, pose: Any, target: Any) -> np.ndarray:
        d = math.hypot(target[0] - pose[0], target[1] - pose[1])
        return np.eye(2) * (self.motion_noise**2 * d)

    def _innovation(self, prior_cov: np.ndarray, target: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, U, sqrt(lambda))``: measurement noise and principal axes of ``S = P + R``."""
        r = np.eye(2) * self.noise_sd(float(target[0])) ** 2
        lam, u = np.linalg.eigh(prior_cov + r)
        return r, u, np.sqrt(np.maximum(lam, 0.0))

    def predict_outcomes(self, belief: Belief, pose: Any, action: Action) -> list[Outcome]:
        """The discretized measurement outcomes of ``action`` (see the module docstring)."""
        assert isinstance(belief, GaussianBelief)
        return self._look(belief, pose, action.target).outcomes

    def _look(self, belief: GaussianBelief, pose: Any, target: Any) -> _Look:
        """The cached prediction of a look at ``target``.

        It depends on the belief only through its covariance (the move resets
        the mean offset to zero) and on the pose only through the motion noise,
        so the planner's many beliefs that differ by their offsets share it.
        """
        key = (belief.key[1], target, None if self.motion_noise == 0 else pose)
        look = self._cache.get(key)
        if look is None:
            if len(self._cache) > _CACHE_LIMIT:
                self._cache.clear()
            look = self._cache[key] = self._predict(belief, pose, target)
        return look

    def _prior_cov(self, belief: GaussianBelief, pose: Any, target: Any) -> np.ndarray:
        if not self.motion_noise:
            return belief.cov
        return belief.cov + self._motion_cov(pose, target)

    def _predict(self, belief: GaussianBelief, pose: Any, target: Any) -> _Look:
        """Every bin's posterior at once, by one vectorized Kalman update (``H = I``).

        After the move the robot believes it is at the target: zero mean offset
        and the prior covariance :math:`P` (plus the motion noise).  With
        :math:`S = P + R` and :math:`K = P S^{-1}` the posterior of bin ``(i, j)``
        is :math:`N(K \\bar z_{ij}, (I - K) P (I - K)^T + K R K^T)` (the Joseph form
        that filterpy uses), :math:`\\bar z_{ij}` the innovation's conditional
        mean in the bin along the principal axes of ``S``.
        """
        p_cov = self._prior_cov(belief, pose, target)
        r, u, sq = self._innovation(p_cov, target)
        k = p_cov @ np.linalg.inv(p_cov + r)
        i_k = np.eye(2) - k
        post = i_k @ p_cov @ i_k.T + k @ r @ k.T
        post = (post + post.T) / 2.0
        means = ((self._bin_means * sq) @ u.T) @ k.T
        return _Look(self, target, post, means, belief.key_decimals)

    # ------------------------------------------------------------------ hooks
    def actions(self, belief: Belief, pose: Any) -> Sequence[Action]:
        return self._actions

    def predicted_belief(self, belief: Belief, pose: Any, action: Action) -> Belief:
        """The belief after the move to ``action.target`` and before the look: the prior of the look.

        The robot drives from its estimate to the target, so the mean offset
        is zero; the covariance is the prior's plus the motion noise.  The
        outcomes' posterior means average back to it.
        """
        assert isinstance(belief, GaussianBelief)
        cov = self._prior_cov(belief, pose, action.target)
        return GaussianBelief(np.zeros(2), cov, key_decimals=belief.key_decimals)

    def decisions(self, belief: Belief, pose: Any) -> Sequence[Decision]:
        return (GO,)

    def final_decision(self, belief: Belief, pose: Any) -> Decision | None:
        assert isinstance(belief, GaussianBelief)
        return GO if self._node(belief, pose).decided else None

    def viewpoint_graph(self) -> nx.Graph:
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Any) -> Sequence[Action]:
        est = self.estimate(belief, pose)
        here = int(np.argmin(np.hypot(*(self._targets - est).T)))
        light = int(np.argmin(np.hypot(self._targets[:, 0] - self.light_x, self._targets[:, 1] - est[1])))
        return (self._actions[here], self._actions[light])

    def _continuation(self, cov: np.ndarray, pose: Any, horizon: int) -> float:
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
        ``|v - pose| + |goal - v| - |m|``, ``|m|`` bounded by :meth:`_max_offset`.
        With one step left the look's outcomes all decide and their offsets
        average to zero, so by Jensen's inequality the expected final drive is
        at least ``|goal - v|``: no offset to subtract.
        """
        lam = np.maximum(np.linalg.eigvalsh(cov), 0.0)
        rate = horizon * self._precision
        trace = lam[0] / (1.0 + rate * lam[0]) + lam[1] / (1.0 + rate * lam[1])
        there, via = self._routes(pose)
        reach = 0.0 if horizon == 1 else self._max_offset(float(lam[1]))
        motion = np.maximum(there, via - reach) if reach < math.inf else there
        return self.look_cost + float(np.min(self.miss_cost * trace + self.move_cost * motion))

    def _max_offset(self, lam_max: float) -> float:
        """Largest mean offset a look can leave from a prior whose largest eigenvalue is ``lam_max``.

        ``inf`` under motion noise.  A bin's posterior offset is
        :math:`K \\bar z = P S^{-1/2} w` with :math:`|w| \\le \\sqrt 2\\, c`, ``c`` the
        largest standard bin mean, and :math:`\\|P S^{-1/2}\\|^2 = \\lambda_{max}(P
        S^{-1} P) \\le \\lambda_{max}(P)` because :math:`S \\succeq P`.  Without
        motion noise the covariance never grows along a branch, so the current
        one bounds every later look's.
        """
        if self.motion_noise:
            return math.inf
        return math.sqrt(2.0 * lam_max) * self._c_max

    def _routes(self, pose: Any) -> tuple[np.ndarray, np.ndarray]:
        """Per viewpoint ``v``: ``|v - pose|`` and ``|v - pose| + |goal - v|`` (cached per pose)."""
        routes = self._route_cache.get(pose)
        if routes is None:
            if len(self._route_cache) > _CACHE_LIMIT:
                self._route_cache.clear()
            there = np.hypot(self._targets[:, 0] - pose[0], self._targets[:, 1] - pose[1])
            routes = self._route_cache[pose] = (there, there + self._to_goal)
        return routes

    def lower_bound(self, belief: Belief, pose: Any, horizon: int) -> float:
        """Admissible bound on the optimal cost with ``horizon`` steps left.

        The cheaper of deciding now (exact) and looking again
        (:meth:`_continuation`); the light-dark domain of Platt et al. (2010)
        only ever ends by driving to the goal, so every plan is one of the two.
        """
        assert isinstance(belief, GaussianBelief)
        return self._lower(self._node(belief, pose), horizon)

    def _lower(self, node: _Node, horizon: int) -> float:
        if horizon <= 0 or node.decided:
            return node.go
        lb = node.bounds.get(horizon)
        if lb is None:
            key = (node.belief.key[1], node.pose, horizon)
            cont = self._lb_cache.get(key)
            if cont is None:
                if len(self._lb_cache) > _CACHE_LIMIT:
                    self._lb_cache.clear()
                cont = self._lb_cache[key] = self._continuation(node.belief.cov, node.pose, horizon)
            lb = node.bounds[horizon] = min(node.go, cont)
        return lb

    def action_lower_bound(self, belief: Belief, pose: Any, action: Action, horizon: int) -> float:
        """Admissible bound on the value of ``action``: its cost plus its outcomes' :meth:`lower_bound`.

        :math:`C_m + C_v + \\sum_s P(s)\\, \\underline{V}(D^s, h - 1)`, eq. 3 of Miura
        & Shirai with every child's value replaced by its lower bound.  It is
        computed from the look's posterior covariance and mean offsets, shared
        by every belief with the same covariance (:class:`_Look`), without
        building the outcomes' beliefs.
        """
        assert isinstance(belief, GaussianBelief)
        look = self._look(belief, pose, action.target)
        tail = look.tails.get(horizon)
        if tail is None:
            tail = look.tails[horizon] = self._tail(look, horizon - 1)
        return self.move_cost * self.hop(pose, action.target) + self.look_cost + tail

    def _tail(self, look: _Look, horizon: int) -> float:
        """:math:`\\sum_s P(s)\\, \\underline{V}(D^s, h)` over a look's outcomes, vectorized."""
        t, m, c = look.target, look.means, look.cov
        d = np.hypot(self.goal[0] - t[0] - m[:, 0], self.goal[1] - t[1] - m[:, 1])
        trace = float(c[0, 0] + c[1, 1])
        go = self.move_cost * d + self.miss_cost * (trace + 2.0 * self.motion_noise**2 * d)
        if horizon > 0 and trace > self.decide_below:
            go = np.minimum(go, self._continuation(c, t, horizon))
        return float(self._bin_prob_array @ go)

    def value_bounds(self, belief: Belief, pose: Any, horizon: int) -> tuple[float, float]:
        """Deciding now is always allowed, so its cost bounds the optimum from above."""
        assert isinstance(belief, GaussianBelief)
        node = self._node(belief, pose)
        return (self._lower(node, horizon), node.go)

    # ------------------------------------------------------------- simulation
    def sample_world(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(true position, estimated position)``."""
        start = np.asarray(self.start)
        return start + self.initial_belief.sample(rng), start.copy()

    def step(self, world: Any, belief: Belief, pose: Any, action: Action, rng: np.random.Generator) -> Step:
        """Drive from the robot's own estimate to the target, measure, and Kalman-update.

        The world is ``(true position, estimated position)``; the estimate is the
        exact Kalman mean of the real measurement, while the plan's branch
        stands for it with its bin's representative.
        """
        assert isinstance(belief, GaussianBelief)
        x, est = (np.asarray(w, float) for w in world)
        target = np.asarray(action.target, float)
        move = target - est
        x = x + move
        prior_cov = self._prior_cov(belief, pose, action.target)
        if self.motion_noise:
            x = x + rng.multivariate_normal(np.zeros(2), prior_cov - belief.cov)
        r, u, sq = self._innovation(prior_cov, target)
        z = x + rng.normal(0.0, self.noise_sd(target[0]), size=2)
        xi = (u.T @ (z - target)) / np.where(sq > 0, sq, 1.0)
        i, j = bin_index(self._edges, xi).tolist()
        post, _ = GaussianBelief(np.zeros(2), prior_cov).update(GaussianLikelihood(z - target, r))
        cost = self.move_cost * self.hop(pose, action.target) + self.look_cost
        return Step(f"bin{i}{j}", cost, (x, target + post.mean))

    def realized_decision_cost(self, world: Any, pose: Any, decision: Decision) -> float:
        x, est = (np.asarray(w, float) for w in world)
        d = float(np.hypot(*(np.asarray(self.goal) - est)))
        miss = float(np.sum((x - est) ** 2))  # the drive carries the estimate's error to the goal
        # the final drive's own noise is charged at its expectation
        return self.move_cost * d + self.miss_cost * (miss + 2.0 * self.motion_noise**2 * d)

    # ---------------------------------------------------------------- drawing
    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw the light, the viewpoints and the plan's most likely path with 2-sigma ellipses."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Ellipse

        from beliefplan import DecisionNode

        xmin, xmax, ymin, ymax = self.bounds
        lo_x, hi_x = min(xmin, self.start[0], self.goal[0]) - 1, max(xmax, self.start[0], self.goal[0]) + 1
        lo_y, hi_y = min(ymin, self.start[1], self.goal[1]) - 1, max(ymax, self.start[1], self.goal[1]) + 1
        fig, ax = plt.subplots(figsize=(7, 5))
        gx = np.linspace(lo_x, hi_x, 200)
        sd = np.array([self.noise_sd(v) for v in gx])
        ax.imshow(np.log(np.tile(sd, (2, 1))), extent=(lo_x, hi_x, lo_y, hi_y), origin="lower",
                  aspect="auto", cmap="gray_r", alpha=0.6)
        ax.axvline(self.light_x, color="gold", lw=3, label="light")
        ax.plot(*self._targets.T, ".", color="0.5", ms=3, label="viewpoints")
        ax.plot(*self.start, "bs", label="start")
        ax.plot(*self.goal, "g*", ms=14, label="goal")

        def ellipse(center: np.ndarray, cov: np.ndarray, color: str) -> None:
            lam, vec = np.linalg.eigh(cov)
            ang = math.degrees(math.atan2(vec[1, 1], vec[0, 1]))
            w, h = 4.0 * np.sqrt(np.maximum(lam[::-1], 1e-12))
            ax.add_patch(Ellipse(tuple(center), w, h, angle=ang, fill=False, color=color, lw=1.5))

        node = plan.root
        est = self.estimate(node.belief, node.pose)
        ellipse(est, node.belief.cov, "b")
        while isinstance(node, DecisionNode):
            br = max(node.branches, key=lambda b: b.probability)
            nxt = np.asarray(node.action.target, float)
            ax.annotate("", nxt, est, arrowprops=dict(arrowstyle="->", color="r", lw=1.5))
            for b in node.branches:
                ellipse(self.estimate(b.node.belief, b.node.pose), b.node.belief.cov, "0.6")
            node = br.node
            est = self.estimate(node.belief, node.pose)
            ellipse(est, node.belief.cov, "r")
        ax.annotate("", np.asarray(self.goal), est, arrowprops=dict(arrowstyle="->", color="g", lw=1.5))
        ax.set_xlim(lo_x, hi_x)
        ax.set_ylim(lo_y, hi_y)
        ax.set_aspect("equal")
        ax.set_title(f"light-dark: expected cost {plan.expected_cost:.3f} (most likely path, 2-sigma)")
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def make_light_dark(**params: Any) -> LightDark:
    """Light-dark (Platt et al. 2010): detour into the light to localize before going to the goal."""
    return LightDark(**params)


make_light_dark.__signature__ = inspect.signature(LightDark)  # type: ignore[attr-defined]
