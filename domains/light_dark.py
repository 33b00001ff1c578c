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
  the position ``z = x + v``, ``v ~ N(0, sigma(x,y)^2 I)``; the Kalman update
  goes through :meth:`GaussianBelief.update` (filterpy);
* the predicted innovation ``z - target ~ N(0, S)`` is discretized into
  ``n_outcomes`` equally probable bins along each principal axis of ``S``
  (:func:`beliefplan.discretize_normal`); each bin's posterior is the Kalman
  posterior at the bin's conditional mean;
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

__all__ = ["LightDark", "make_light_dark", "GO"]

#: The final decision: drive from the estimated position to the goal.
GO = Decision("go-to-goal")

_CACHE_LIMIT = 200_000


def _point(name: str, value: Any) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidProblem(f"{name} must be a pair of numbers, got {value!r}") from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise InvalidProblem(f"{name} must be a pair of finite numbers, got {value!r}")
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
        for k, v in dict(light_x=light_x, sigma_min=sigma_min, noise_gain=noise_gain,
                         initial_std=initial_std, spacing=spacing, move_cost=move_cost,
                         look_cost=look_cost, miss_cost=miss_cost, motion_noise=motion_noise,
                         decide_below=decide_below).items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidProblem(f"{k} must be a finite number, got {v!r}")
        for k, v in dict(sigma_min=sigma_min, initial_std=initial_std, spacing=spacing).items():
            if v <= 0:
                raise InvalidProblem(f"{k} must be > 0, got {v!r}")
        for k, v in dict(noise_gain=noise_gain, move_cost=move_cost, look_cost=look_cost,
                         miss_cost=miss_cost, motion_noise=motion_noise,
                         decide_below=decide_below).items():
            if v < 0:
                raise InvalidProblem(f"{k} must be >= 0, got {v!r}")
        if isinstance(n_outcomes, bool) or not isinstance(n_outcomes, int) or n_outcomes < 1:
            raise InvalidProblem(f"n_outcomes must be a whole number >= 1, got {n_outcomes!r}")
        try:
            xmin, xmax, ymin, ymax = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise InvalidProblem(f"bounds must be (xmin, xmax, ymin, ymax), got {bounds!r}") from None
        if not all(map(math.isfinite, (xmin, xmax, ymin, ymax))) or xmin > xmax or ymin > ymax:
            raise InvalidProblem(f"bounds must be finite with xmin <= xmax, ymin <= ymax, got {bounds!r}")
        nx_, ny_ = (int(math.floor((hi - lo) / spacing + 1e-9)) + 1
                    for lo, hi in ((xmin, xmax), (ymin, ymax)))
        if nx_ * ny_ > 20_000:
            raise InvalidProblem(f"spacing {spacing!r} gives {nx_ * ny_} viewpoints; at most 20000")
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
        self._edges = stats.norm.ppf(np.linspace(0.0, 1.0, n_outcomes + 1))[1:-1]
        self._cache: dict[Any, list[Outcome]] = {}
        self._lb_cache: dict[Any, float] = {}
        b0 = GaussianBelief([0.0, 0.0], np.eye(2) * self.initial_std**2)
        super().__init__(
            initial_belief=b0,
            initial_pose=self.start,
            sensor=_Sensor(self),
            costs=_Costs(self),
            name="light-dark",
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
        d = self.command_distance(belief, pose, self.goal)
        c = belief.cov
        q = 2.0 * self.motion_noise**2 * d
        return self.move_cost * d + self.miss_cost * (float(c[0, 0] + c[1, 1]) + q)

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
        target = action.target
        key = (belief.key[1], target, None if self.motion_noise == 0 else pose)
        cached = self._cache.get(key)
        if cached is None:
            if len(self._cache) > _CACHE_LIMIT:
                self._cache.clear()
            cached = self._cache[key] = self._compute_outcomes(belief, pose, target)
        return cached

    def _prior_cov(self, belief: GaussianBelief, pose: Any, target: Any) -> np.ndarray:
        if not self.motion_noise:
            return belief.cov
        return belief.cov + self._motion_cov(pose, target)

    def _compute_outcomes(self, belief: GaussianBelief, pose: Any, target: Any) -> list[Outcome]:
        # after the move the robot believes it is at the target: zero mean offset.
        # (GaussianBelief.predict(Q=...) would add the motion noise, but it fails in
        # filterpy when no control input is given, so the covariance is added here.)
        prior = GaussianBelief(np.zeros(2), self._prior_cov(belief, pose, target))
        r, u, sq = self._innovation(prior.cov, target)
        n = self.n_outcomes
        out = []
        for i in range(n):
            for j in range(n):
                z = u @ (np.array([self._means[i], self._means[j]]) * sq)  # E[innovation | bin]
                post = prior.update(z, r)  # filterpy's Kalman update at the bin's mean
                p = float(self._probs[i] * self._probs[j])
                out.append(Outcome(p, post, target, f"bin{i}{j}"))
        return out

    # ------------------------------------------------------------------ hooks
    def actions(self, belief: Belief, pose: Any) -> Sequence[Action]:
        return self._actions

    def decisions(self, belief: Belief, pose: Any) -> Sequence[Decision]:
        return (GO,)

    def final_decision(self, belief: Belief, pose: Any) -> Decision | None:
        c = belief.cov  # type: ignore[attr-defined]
        return GO if float(c[0, 0] + c[1, 1]) <= self.decide_below else None

    def viewpoint_graph(self) -> nx.Graph:
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Any) -> Sequence[Action]:
        est = self.estimate(belief, pose)
        here = int(np.argmin(np.hypot(*(self._targets - est).T)))
        light = int(np.argmin(np.hypot(self._targets[:, 0] - self.light_x, self._targets[:, 1] - est[1])))
        return (self._actions[here], self._actions[light])

    def _best_trace(self, belief: GaussianBelief, looks: int) -> float:
        info = np.linalg.inv(belief.cov) + np.eye(2) * looks / self.sigma_min**2
        return float(np.trace(np.linalg.inv(info)))

    def lower_bound(self, belief: Belief, pose: Any, horizon: int) -> float:
        """Deciding now, or at least one look and the sharpest belief ``horizon`` looks can give."""
        assert isinstance(belief, GaussianBelief)
        now = self.go_cost(belief, pose)
        if horizon <= 0 or self.final_decision(belief, pose) is not None:
            return now
        key = (belief.key[1], horizon)
        best = self._lb_cache.get(key)
        if best is None:
            if len(self._lb_cache) > _CACHE_LIMIT:
                self._lb_cache.clear()
            best = self._lb_cache[key] = self.look_cost + self.miss_cost * self._best_trace(belief, horizon)
        return min(now, best)

    def value_bounds(self, belief: Belief, pose: Any, horizon: int) -> tuple[float, float]:
        """Deciding now is always allowed, so its cost bounds the optimum from above."""
        return (self.lower_bound(belief, pose, horizon), self.go_cost(belief, pose))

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
        i, j = (int(np.searchsorted(self._edges, v)) for v in xi)
        post = GaussianBelief(np.zeros(2), prior_cov).update(z - target, r)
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
