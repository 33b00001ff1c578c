"""Light-dark's position sensor: a look's outcomes by one vectorized Kalman update.

The robot drives to a viewpoint and measures its position, ``z = x + v`` with
``v ~ N(0, sigma(x, y)^2 I)``.  After the move it believes it is at the target
(zero mean offset) with the prior covariance :math:`P`, grown by the motion
noise if there is any.  The predicted innovation ``z - target ~ N(0, S)``,
:math:`S = P + R`, is discretized into ``n_outcomes`` equally probable bins
along each principal axis of ``S`` (:func:`beliefplan.discretize_normal`), and
each bin's posterior is the Kalman posterior at the bin's conditional mean.
All bins share one posterior covariance, so a look is predicted by one
vectorized Kalman update (the Joseph form filterpy uses) per prior covariance
and target, shared by every belief that differs only by its mean offset: a
:class:`Look`, cached by :meth:`PositionSensor.look`.

The domain's covariances are all multiples of the identity (an isotropic
initial belief, measurement noise and motion noise), so the principal axes of
``S`` are the x and y axes, and bin ``(i, j)`` is the rectangle of estimated
positions (target plus posterior mean offset, metres) ``x`` in bin ``i`` and
``y`` in bin ``j`` (:class:`Cells`).  An outcome's
:class:`~beliefplan.Condition` is that rectangle: the variable ``x`` in its
``x`` bin and, in :attr:`Condition.also`, ``y`` in its ``y`` bin.  Siblings in
the same ``y`` cell merge along ``x`` (:meth:`beliefplan.Plan.compress`), and a
real measurement's :class:`~beliefplan.Reading` holds both coordinates of the
estimate (``value`` is ``x``, ``values`` has ``y``: :meth:`Cells.reading`).  A look whose
axes are not x and y (a belief given from outside with an anisotropic
covariance) has no conditions: its outcomes carry labels only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from beliefplan import (
    Action,
    Belief,
    Condition,
    GaussianBelief,
    GaussianLikelihood,
    Outcome,
    Reading,
    SensorModel,
    bin_index,
    discretize_normal,
    normal_bin_edges,
)
from beliefplan.beliefs.discretize import normal_cells
from beliefplan.measurement import merge_cuts

__all__ = ["CACHE_LIMIT", "Cells", "Look", "PositionSensor", "X", "Y", "UNIT"]

#: Entries a cache of the domain (looks, bounds, nodes, routes) holds before it is cleared.
CACHE_LIMIT = 200_000
#: The variable of an outcome's condition: the estimated abscissa after the look.
X = "x"
#: The estimated ordinate, the second range of an outcome's condition.
Y = "y"
#: Their unit.
UNIT = "m"


class Cells:
    """A look's bins as rectangles of the estimated position (target plus posterior mean offset, metres).

    Parameters
    ----------
    target : pair of float
        The viewpoint: the estimate when the innovation is zero.
    spread : ndarray (2,)
        How far the estimate moves per standard deviation of the innovation,
        along x and along y (the gain times the innovation's deviation).
    inner_edges : ndarray (n - 1,)
        The inner edges of the standard bins.

    Attributes
    ----------
    x_edges, y_edges : ndarray (n - 1,)
        Inner bin edges of the estimated ``x`` and ``y``.
    y_cells : tuple of Condition
        Each ``y`` cell as a range of ``y``.
    conditions : list of Condition
        The condition of bin ``(i, j)`` at row ``i * n + j``.
    """

    def __init__(self, target: Any, spread: np.ndarray, inner_edges: np.ndarray) -> None:
        self.target = (float(target[0]), float(target[1]))
        self.spread = spread
        self.x_edges = self.target[0] + spread[0] * inner_edges
        self.y_edges = self.target[1] + spread[1] * inner_edges
        ys = (-math.inf, *self.y_edges.tolist(), math.inf)
        self.y_cells = tuple(Condition.interval(Y, ys[j], ys[j + 1], unit=UNIT) for j in range(len(ys) - 1))
        self.conditions = self.row(self.x_edges)

    def x_conditions(self, edges: np.ndarray, y_cell: Condition) -> list[Condition]:
        """``x`` in each cell between ``edges``, and ``y`` in ``y_cell``."""
        xs = (-math.inf, *np.asarray(edges, dtype=float).tolist(), math.inf)
        return [Condition(variable=X, intervals=((xs[i], xs[i + 1]),), unit=UNIT, also=(y_cell,))
                for i in range(len(xs) - 1)]

    def key(self, y_cell: Condition) -> Any:
        """The discrete part (:attr:`Condition.discrete`) of the outcomes in ``y_cell``: what cuts are keyed by."""
        return Condition(variable=X, also=(y_cell,)).discrete

    def row(self, x_edges: np.ndarray) -> list[Condition]:
        """The conditions of every bin ``(i, j)`` with ``x`` cut at ``x_edges``, at row ``i * n + j``."""
        cols = [self.x_conditions(x_edges, cell) for cell in self.y_cells]
        return [cols[j][i] for i in range(len(x_edges) + 1) for j in range(len(self.y_cells))]

    def bin_of(self, estimate: Any) -> tuple[int, int]:
        """The bin ``(i, j)`` that the estimated position falls in (bins are ``[lo, hi)``)."""
        x, y = float(estimate[0]), float(estimate[1])
        return int(bin_index(self.x_edges, x)), int(bin_index(self.y_edges, y))

    def reading(self, estimate: Any) -> Reading:
        """The :class:`~beliefplan.Reading` of an estimated position: ``x`` as its value, ``y`` in its values."""
        i, j = self.bin_of(estimate)
        return Reading(value=float(estimate[0]), values={Y: float(estimate[1])}, label=f"bin{i}{j}")


class Look:
    """One look's prediction, shared by every belief with the same covariance.

    ``cov`` is the posterior covariance (the same for every bin), ``means``
    the bins' posterior mean offsets (row ``i * n + j``: bin ``(i, j)``), and
    ``tails[h]`` caches :math:`\\sum_s P(s)\\, \\underline{V}(D^s, h - 1)`, the
    probability-weighted lower bound of the outcomes with ``h - 1`` steps
    left (:meth:`LightDarkBounds.expected_child_bound
    <domains.light_dark.bounds.LightDarkBounds.expected_child_bound>`).  The
    outcomes themselves (one belief per bin) are built only when the planner
    asks for them: the bounds need none.
    """

    __slots__ = ("target", "cov", "means", "tails", "spread", "_sensor", "_decimals", "_outcomes", "_cells")

    def __init__(self, sensor: PositionSensor, target: Any, cov: np.ndarray, means: np.ndarray,
                 decimals: int, spread: np.ndarray | None = None) -> None:
        self.target, self.cov, self.means = target, cov, means
        self.spread = spread  # per-axis movement of the estimate, when the axes are x and y
        self.tails: dict[int, float] = {}
        self._sensor, self._decimals = sensor, decimals
        self._outcomes: list[Outcome] | None = None
        self._cells: Cells | None = None

    @property
    def cells(self) -> Cells | None:
        """The bins as rectangles of the estimated position (``None`` when the axes are not x and y)."""
        if self._cells is None and self.spread is not None:
            self._cells = Cells(self.target, self.spread, self._sensor.inner_edges)
        return self._cells

    @property
    def outcomes(self) -> list[Outcome]:
        """One outcome per bin, row ``i * n + j``, with its condition (see the module docstring)."""
        if self._outcomes is None:
            s = self._sensor
            cov = GaussianBelief(np.zeros(2), self.cov).cov  # validated once per look
            cells = self.cells
            n = len(s.bin_probs)
            conds: Sequence[Condition | None] = [None] * n if cells is None else cells.conditions
            self._outcomes = [
                Outcome(p, GaussianBelief._trusted(m, cov, self._decimals), self.target, label, cond)
                for p, m, label, cond in zip(s.bin_probs, self.means, s.bin_labels, conds)
            ]
        return self._outcomes

    def cut(self, cuts: dict[Any, Any]) -> list[Outcome] | None:
        """The outcomes with each ``y`` cell's ``x`` bins also cut at ``cuts[condition.discrete]``.

        Every cell between the ``x`` edges and the cuts gets its exact
        probability (that of its ``x`` cell times its ``y`` bin's ``1/n``: the
        innovation's axes are independent), the conditional mean of the
        innovation in it (:func:`~beliefplan.beliefs.discretize.normal_cells`)
        and the Kalman posterior there, the rule of the look's own bins.  A
        whole bin keeps its label, the parts of a cut one are
        ``"bin<ij> part<k>"``.  Keys that name no ``y`` cell of this look are
        ignored.  ``None`` when the look has no conditions (axes other than x
        and y).
        """
        cells = self.cells
        if cells is None:
            return None
        own = self.outcomes
        n = len(cells.y_cells)
        first = own[0].belief
        assert isinstance(first, GaussianBelief)
        cov = first.cov
        x0 = cells.target[0]
        out: list[Outcome] = []
        for j, cell in enumerate(cells.y_cells):
            points = cuts.get(cells.key(cell), ())
            if len(points) == 0:
                out.extend(own[i * n + j] for i in range(n))
                continue
            edges = merge_cuts(cells.x_edges, points)
            probs, reps = normal_cells(x0, float(cells.spread[0]), edges)
            lows = np.concatenate([[-np.inf], edges])
            home = np.atleast_1d(bin_index(cells.x_edges, lows)).tolist() if n > 1 else [0] * lows.size
            conds = cells.x_conditions(edges, cell)
            part = dict.fromkeys(home, 0)
            for k, (p, x, i) in enumerate(zip(probs.tolist(), reps.tolist(), home)):
                o = own[i * n + j]
                if home.count(i) == 1:
                    label = o.label
                else:
                    label, part[i] = f"{o.label} part{part[i]}", part[i] + 1
                mean = np.array([x - x0, float(o.belief.mean[1])])
                post = GaussianBelief._trusted(mean, cov, self._decimals)
                out.append(Outcome(p * self._sensor.probs[j], post, self.target, label, conds[k]))
        return out


class PositionSensor(SensorModel):
    """The discretized position measurement of a look, predicted and real.

    Parameters
    ----------
    noise_sd : callable
        ``noise_sd(x)``, the standard deviation of a measurement taken at abscissa ``x``.
    motion_noise : float
        Motion noise standard deviation per square root of unit distance.
    n_outcomes : int
        Bins per principal axis (``n_outcomes**2`` outcomes).

    Attributes
    ----------
    probs, means : ndarray, shape (n_outcomes,)
        The standard normal's bins along one axis: probabilities and conditional means.
    inner_edges : ndarray, shape (n_outcomes - 1,)
        The inner edges of those bins, for :meth:`fuse`.
    bin_means : ndarray, shape (n_outcomes**2, 2)
        The standard bins of a measurement, row ``i * n + j``: bin ``(i, j)``.
    bin_probs, bin_labels : list
        Their probabilities and labels (``bin01`` ...); ``bin_prob_array`` as an array.
    """

    def __init__(self, noise_sd: Callable[[float], float], motion_noise: float, n_outcomes: int) -> None:
        self.noise_sd, self.motion_noise = noise_sd, motion_noise
        self.probs, self.means = discretize_normal(0.0, 1.0, n_outcomes)
        self.inner_edges = normal_bin_edges(n_outcomes)[1:-1]  # inner edges of the standard bins
        ii, jj = np.divmod(np.arange(n_outcomes**2), n_outcomes)
        self.bin_means = np.column_stack([self.means[ii], self.means[jj]])
        self.bin_probs = [float(self.probs[i] * self.probs[j]) for i, j in zip(ii, jj)]
        self.bin_labels = [f"bin{i}{j}" for i, j in zip(ii, jj)]
        self.bin_prob_array = np.array(self.bin_probs)
        self._cache: dict[Any, Look] = {}

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> Sequence[Outcome]:
        """The discretized measurement outcomes of ``action`` (see the module docstring)."""
        assert isinstance(belief, GaussianBelief)
        return self.look(belief, pose, action.target).outcomes

    def motion_cov(self, pose: Any, target: Any) -> np.ndarray:
        """The motion noise's covariance over the nominal hop from ``pose`` to ``target``."""
        d = math.hypot(target[0] - pose[0], target[1] - pose[1])
        return np.eye(2) * (self.motion_noise**2 * d)

    def prior_cov(self, belief: GaussianBelief, pose: Any, target: Any) -> np.ndarray:
        """The covariance after the move to ``target``, before the look: the prior of the update."""
        if not self.motion_noise:
            return belief.cov
        return belief.cov + self.motion_cov(pose, target)

    def innovation(self, prior_cov: np.ndarray, target: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, U, sqrt(lambda))``: measurement noise and principal axes of ``S = P + R``."""
        r = np.eye(2) * self.noise_sd(float(target[0])) ** 2
        lam, u = np.linalg.eigh(prior_cov + r)
        return r, u, np.sqrt(np.maximum(lam, 0.0))

    def look(self, belief: GaussianBelief, pose: Any, target: Any) -> Look:
        """The cached prediction of a look at ``target``.

        It depends on the belief only through its covariance (the move resets
        the mean offset to zero) and on the pose only through the motion noise,
        so the planner's many beliefs that differ by their offsets share it.
        """
        key = (belief.key[1], target, None if self.motion_noise == 0 else pose)
        look = self._cache.get(key)
        if look is None:
            if len(self._cache) > CACHE_LIMIT:
                self._cache.clear()
            look = self._cache[key] = self.predict(belief, pose, target)
        return look

    def predict(self, belief: GaussianBelief, pose: Any, target: Any) -> Look:
        """Every bin's posterior at once, by one vectorized Kalman update (``H = I``).

        After the move the robot believes it is at the target: zero mean offset
        and the prior covariance :math:`P` (plus the motion noise).  With
        :math:`S = P + R` and :math:`K = P S^{-1}` the posterior of bin ``(i, j)``
        is :math:`N(K \\bar z_{ij}, (I - K) P (I - K)^T + K R K^T)` (the Joseph form
        that filterpy uses), :math:`\\bar z_{ij}` the innovation's conditional
        mean in the bin along the principal axes of ``S``.
        """
        p_cov = self.prior_cov(belief, pose, target)
        r, u, sq = self.innovation(p_cov, target)
        k = p_cov @ np.linalg.inv(p_cov + r)
        i_k = np.eye(2) - k
        post = i_k @ p_cov @ i_k.T + k @ r @ k.T
        post = (post + post.T) / 2.0
        means = ((self.bin_means * sq) @ u.T) @ k.T
        aligned = np.array_equal(u, np.eye(2)) and k[0, 1] == 0.0 and k[1, 0] == 0.0
        spread = np.diag(k) * sq if aligned else None
        return Look(self, target, post, means, belief.key_decimals, spread)

    def fuse(self, prior_cov: np.ndarray, target: np.ndarray, z: np.ndarray) -> tuple[str, GaussianBelief]:
        """A real measurement ``z`` at ``target``: the label of its bin and the exact Kalman posterior.

        The bin is that of the innovation ``z - target`` along the principal
        axes of ``S``, standardized; the posterior is over the offset from
        ``target``.
        """
        r, u, sq = self.innovation(prior_cov, target)
        xi = (u.T @ (z - target)) / np.where(sq > 0, sq, 1.0)
        i, j = bin_index(self.inner_edges, xi).tolist()
        post, _ = GaussianBelief(np.zeros(2), prior_cov).update(GaussianLikelihood(z - target, r))
        return f"bin{i}{j}", post
