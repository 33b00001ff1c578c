"""The light-dark problem: its parameters, the viewpoint grid, the costs and the hooks of eq. 3.

:class:`LightDark` ties the parts together: the grid of candidate viewpoints,
the position sensor (:class:`~domains.light_dark.looks.PositionSensor`), the
cost of a look and of "go-to-goal", the termination test, the search hints of
:mod:`domains.light_dark.bounds` (the grid's graph and the admissible bounds),
and the simulated world (the true and the estimated position,
:class:`LightDarkWorld`).  The model is described in :mod:`domains.light_dark`.
"""

from __future__ import annotations

import math
import reprlib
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
    Problem,
    Simulator,
    Step,
)
from beliefplan.errors import InvalidProblem
from beliefplan.validation import check_params

from .bounds import LightDarkBounds
from .looks import PositionSensor

__all__ = ["LightDark", "LightDarkWorld", "GO", "MAX_VIEWPOINTS", "MAX_VIEWPOINTS_MOVING", "MAX_N_OUTCOMES",
           "MAX_LOOK_OUTCOMES", "MAX_LOOK_OUTCOMES_MOVING", "MIN_LENGTH", "MAX_LENGTH", "MAX_COST"]

#: The final decision: drive from the estimated position to the goal.
GO = Decision("go-to-goal")

_OWNER = "light-dark"  # the prefix of the messages of bad parameters

# The sizes, refused before anything is allocated.  The time of the default plan (horizon 3) grows
# with the grid (every node bounds every viewpoint), with the outcomes per look (the branching) and
# with their product; motion noise makes the looks depend on the pose (no longer shared between
# beliefs), and the time then grows about as the grid's cube.  Measured at the limits with the other
# parameters at their defaults, on a 2-core machine shared with other jobs (load 2-4):
#   grid 500 (spacing 0.25, bounds (0, 6, -1, 3.75)), 3x3 outcomes (4500):  5 s, 100 MB
#       (grid 1107: 25 s; grid 2501: over 120 s)
#   grid 35, 12x12 outcomes (5040):  4 s, 140 MB  (16x16: 12 s; 20x20: 30 s)
#   grid 117, 7x7 (5733); grid 150, 6x6 (5400); grid 294, 5x5 (7350):  3-6 s, 110 MB
#   under motion noise (limits 40 viewpoints, 360 outcomes per belief):
#     grid 40, 3x3 (360): 2-3 s at motion noise 0.1, 13-16 s and 180 MB at 0.5, 12-14 s at 2.0
#     grid 10, 6x6 (360) at 0.5 and 2.0: 2-4 s; grid 20, 4x4 (320) at 0.5: 3-5 s, 100 MB
#     (at 0.1: grid 63: 5 s, grid 99: 17 s, grid 150: 80 s; grid 35, 12x12: 16-51 s, 460 MB;
#      grid 63, 9x9: 67 s; at 0.5: grid 63: 35 s; grid 40, 12x12: over 150 s)
#: Most viewpoints in the grid.
MAX_VIEWPOINTS = 500
#: Most viewpoints in the grid under motion noise.
MAX_VIEWPOINTS_MOVING = 40
#: Most bins per principal axis (``n_outcomes**2`` outcomes per look).
MAX_N_OUTCOMES = 12
#: Most viewpoints x outcomes per look: the outcomes of the looks from one belief.
MAX_LOOK_OUTCOMES = 6000
#: Most viewpoints x outcomes per look under motion noise.
MAX_LOOK_OUTCOMES_MOVING = 360

# The ranges: physical, and every product of the model stays finite and meaningful in them.
#: Least length or standard deviation, metres (the grid and the memo keys round to 1e-9).
MIN_LENGTH = 1e-3
#: Largest coordinate (in absolute value), length or standard deviation, metres.
MAX_LENGTH = 1e6
#: Largest cost per metre, per look or per square metre of expected final error.
MAX_COST = 1e9


def _coordinates(name: str, value: Any, size: int, what: str) -> tuple[float, ...]:
    """``size`` numbers in ``[-MAX_LENGTH, MAX_LENGTH]`` (a sequence or an array), else an InvalidProblem."""
    message = (f"{_OWNER}: {name} must be {what} in [{-MAX_LENGTH:g}, {MAX_LENGTH:g}], "
               f"got {reprlib.repr(value)}")
    if isinstance(value, np.ndarray):
        if value.shape != (size,):
            raise InvalidProblem(message)
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != size:
        raise InvalidProblem(message)
    try:
        return tuple(check_params(_OWNER, {name: v}, ge=-MAX_LENGTH, le=MAX_LENGTH)[name] for v in value)
    except InvalidProblem:
        raise InvalidProblem(message) from None


def _grid_graph(xs: Sequence[float], ys: Sequence[float]) -> nx.Graph:
    """The looks from every grid point ``(x, y)``, x-major, each joined to its four neighbours."""
    grid = {(i, j): Action(f"look@{x:g},{y:g}", target=(x, y)) for i, x in enumerate(xs)
            for j, y in enumerate(ys)}
    graph = nx.Graph()
    graph.add_nodes_from(grid.values())
    for (i, j), a in grid.items():
        for nb in ((i + 1, j), (i, j + 1)):
            if nb in grid:
                graph.add_edge(a, grid[nb])
    return graph


class _Costs(CostModel):
    """The costs of eq. 3: a look's nominal motion and measurement, and "go-to-goal"."""

    def __init__(self, world: LightDark) -> None:
        self.w = world

    def action_cost(self, belief: Belief, pose: Any, action: Action) -> float:
        w = self.w
        return w.move_cost * w.hop(pose, action.target) + w.look_cost

    def decision_cost(self, belief: Belief, pose: Any, decision: Decision) -> float:
        return self.w.go_cost(belief, pose)


class LightDark(Problem):
    """The light-dark domain (the model is described in :mod:`domains.light_dark`).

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

    Raises
    ------
    InvalidProblem
        Naming the parameter, its value and its valid range, before any work.

    Notes
    -----
    The ranges are physical, and they keep every product of the model finite
    and meaningful (``noise_gain = 1e300`` once overflowed in the noise's
    square): coordinates (``start``, ``goal``, ``light_x``, ``bounds``) within
    ``+-MAX_LENGTH`` (1e6 m); ``sigma_min``, ``initial_std`` and ``spacing``
    from ``MIN_LENGTH`` (1 mm; the grid and the beliefs' memo keys round to
    1e-9) to ``MAX_LENGTH``; ``noise_gain`` (1/m) and ``motion_noise``
    (m^1/2) up to ``MAX_LENGTH``; ``decide_below`` (m^2) up to
    ``MAX_LENGTH**2``; costs up to ``MAX_COST`` (1e9).

    The sizes are refused before anything is allocated: the grid at most
    ``MAX_VIEWPOINTS`` (500) viewpoints, ``n_outcomes`` at most
    ``MAX_N_OUTCOMES`` (12, 144 outcomes per look), and the grid times
    ``n_outcomes**2`` (the outcomes of the looks from one belief) at most
    ``MAX_LOOK_OUTCOMES`` (6000).  Motion noise makes each look depend on the
    pose, so the planner's beliefs no longer share it: then at most
    ``MAX_VIEWPOINTS_MOVING`` (40) viewpoints and ``MAX_LOOK_OUTCOMES_MOVING``
    (360) outcomes per belief.  At these limits the default plan (horizon 3)
    takes at most 6 s and 140 MB without motion noise and 16 s and 180 MB with
    it, on a loaded 2-core machine (the measurements are by the constants).

    Examples
    --------
    >>> import beliefplan
    >>> p = beliefplan.make("light-dark")
    >>> plan = beliefplan.plan(p, horizon=1)
    >>> plan.first_action.target[0] > p.initial_pose[0]   # it heads for the light
    True
    >>> try:
    ...     LightDark(spacing=0.1)
    ... except InvalidProblem as e:
    ...     print(e)
    light-dark: spacing 0.1 over bounds (0.0, 6.0, -1.0, 3.0) gives 61 x 41 = 2501 viewpoints; at most 500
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
        x0, y0 = _coordinates("start", start, 2, "a pair of numbers")
        xg, yg = _coordinates("goal", goal, 2, "a pair of numbers")
        self.start, self.goal = (x0, y0), (xg, yg)
        xmin, xmax, ymin, ymax = self.bounds = _coordinates("bounds", bounds, 4, "(xmin, xmax, ymin, ymax)")
        if xmin > xmax or ymin > ymax:
            raise InvalidProblem(f"{_OWNER}: bounds must have xmin <= xmax, ymin <= ymax, got {bounds!r}")
        p = check_params(_OWNER, dict(light_x=light_x), ge=-MAX_LENGTH, le=MAX_LENGTH)
        p |= check_params(_OWNER, dict(sigma_min=sigma_min, initial_std=initial_std, spacing=spacing),
                    ge=MIN_LENGTH, le=MAX_LENGTH)
        p |= check_params(_OWNER, dict(noise_gain=noise_gain, motion_noise=motion_noise), ge=0, le=MAX_LENGTH)
        p |= check_params(_OWNER, dict(move_cost=move_cost, look_cost=look_cost, miss_cost=miss_cost),
                          ge=0, le=MAX_COST)
        p |= check_params(_OWNER, dict(decide_below=decide_below), ge=0, le=MAX_LENGTH**2)
        n_outcomes = check_params(_OWNER, dict(n_outcomes=n_outcomes), ge=1, le=MAX_N_OUTCOMES,
                                  integer=True)["n_outcomes"]
        spacing = p["spacing"]
        # at most 2e9 per axis in these ranges: the sizes are counted before anything is built
        nx_, ny_ = (int(math.floor((hi - lo) / spacing + 1e-9)) + 1
                    for lo, hi in ((xmin, xmax), (ymin, ymax)))
        moving = p["motion_noise"] > 0
        most, under = (MAX_VIEWPOINTS_MOVING, " under motion noise") if moving else (MAX_VIEWPOINTS, "")
        if nx_ * ny_ > most:
            raise InvalidProblem(f"{_OWNER}: spacing {spacing:g} over bounds {self.bounds} gives "
                                 f"{nx_} x {ny_} = {nx_ * ny_} viewpoints; at most {most}{under}")
        most = MAX_LOOK_OUTCOMES_MOVING if moving else MAX_LOOK_OUTCOMES
        if nx_ * ny_ * n_outcomes**2 > most:
            raise InvalidProblem(f"{_OWNER}: n_outcomes {n_outcomes} ({n_outcomes**2} outcomes per look) at "
                                 f"{nx_ * ny_} viewpoints (spacing {spacing:g}, bounds {self.bounds}) gives "
                                 f"{nx_ * ny_ * n_outcomes**2} outcomes per belief; at most {most}{under} "
                                 "(viewpoints x n_outcomes**2)")
        self.light_x = p["light_x"]
        self.sigma_min, self.noise_gain = p["sigma_min"], p["noise_gain"]
        self.initial_std = p["initial_std"]
        self.spacing = spacing
        self.move_cost, self.look_cost, self.miss_cost = p["move_cost"], p["look_cost"], p["miss_cost"]
        self.motion_noise = p["motion_noise"]
        self.n_outcomes = n_outcomes
        self.decide_below = p["decide_below"]

        xs = [round(xmin + i * spacing, 9) for i in range(nx_)]
        ys = [round(ymin + j * spacing, 9) for j in range(ny_)]
        graph = _grid_graph(xs, ys)
        #: The looks, one per grid point.
        self.looks = tuple(graph.nodes)
        self._targets = np.array([a.target for a in self.looks])
        #: The looks' outcomes, one vectorized Kalman update per look (also the problem's ``sensor``).
        self.position_sensor = PositionSensor(self.noise_sd, self.motion_noise, n_outcomes)
        #: The search hints: the grid's graph and the admissible bounds, the decision cost and the
        #: termination test, computed once per belief.
        self.branch_bounds = LightDarkBounds(self, self.position_sensor, graph)
        b0 = GaussianBelief([0.0, 0.0], np.eye(2) * self.initial_std**2)
        super().__init__(
            initial_belief=b0,
            initial_pose=self.start,
            sensor=self.position_sensor,
            costs=_Costs(self),
            capabilities=(self.branch_bounds, LightDarkWorld(self)),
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
        return self.branch_bounds.node(belief, pose).go

    # ------------------------------------------------------------------ hooks
    def actions(self, belief: Belief, pose: Any) -> Sequence[Action]:
        return self.looks

    def decisions(self, belief: Belief, pose: Any) -> Sequence[Decision]:
        """Going to the goal is always allowed (every plan ends by it)."""
        return (GO,)

    def final_decision(self, belief: Belief, pose: Any) -> Decision | None:
        """Go at once (Fig. 2 a) when the covariance's trace is under ``decide_below``."""
        assert isinstance(belief, GaussianBelief)
        return GO if self.branch_bounds.node(belief, pose).decided else None

    # ---------------------------------------------------------------- drawing
    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw the light, the viewpoints and the plan's most likely path with 2-sigma ellipses."""
        from .plots import plot_plan

        plot_plan(self, plan, path)



class LightDarkWorld(Simulator):
    """The true and the estimated position: the robot drives by its estimate, measures and updates it.

    A world is ``(true position, estimated position)``; the estimate is the
    exact Kalman mean of the real measurements, while the plan's branch stands
    for it with its bin's representative.
    """

    problem: LightDark

    def sample_world(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(true position, estimated position)``."""
        p = self.problem
        start = np.asarray(p.start)
        return start + p.initial_belief.sample(rng), start.copy()

    def step(self, world: Any, belief: Belief | None, pose: Any, action: Action,
             rng: np.random.Generator) -> Step:
        """Drive from the robot's own estimate to the target, measure, and Kalman-update.

        The robot's estimate is the exact Kalman update of its own prior
        (eq. 2 for normals).  The step's reading is the estimate's ``x`` and
        ``y`` in the look's boxes (:meth:`AxesBins.reading_at
        <beliefplan.measurement.AxesBins.reading_at>`), which the plan's
        executor matches against the branches' conditions; its label is the bin's.
        """
        assert isinstance(belief, GaussianBelief)
        p, sensor = self.problem, self.problem.position_sensor
        x, est = (np.asarray(w, float) for w in world)
        target = np.asarray(action.target, float)
        move = target - est
        x = x + move
        prior_cov = sensor.prior_cov(belief, pose, action.target)
        if p.motion_noise:
            x = x + rng.multivariate_normal(np.zeros(2), prior_cov - belief.cov)
        z = x + rng.normal(0.0, p.noise_sd(target[0]), size=2)
        post, _ = GaussianBelief(np.zeros(2), prior_cov).update(
            GaussianLikelihood(z - target, sensor.look(action.target).R))
        estimate = target + post.mean
        bins = sensor.predict(belief, pose, action)
        reading = bins.reading_at(estimate) if bins.aligned else bins.reading(z)
        cost = p.move_cost * p.hop(pose, action.target) + p.look_cost
        return Step(str(reading.label), cost, (x, estimate), reading=reading if bins.aligned else None)

    def realized_decision_cost(self, world: Any, pose: Any, decision: Decision) -> float:
        p = self.problem
        x, est = (np.asarray(w, float) for w in world)
        d = float(np.hypot(*(np.asarray(p.goal) - est)))
        miss = float(np.sum((x - est) ** 2))  # the drive carries the estimate's error to the goal
        # the final drive's own noise is charged at its expectation
        return p.move_cost * d + p.miss_cost * (miss + 2.0 * p.motion_noise**2 * d)
