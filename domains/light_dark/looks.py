"""Light-dark's position sensor: the core's linear-Gaussian look, binned along its axes, shared by beliefs.

The robot drives to a viewpoint and measures its position, ``z = x + v`` with
``v ~ N(0, sigma(x, y)^2 I)``.  After the move it believes it is at the target
(zero mean offset) with the prior covariance :math:`P`, grown by the motion
noise if there is any (:meth:`PositionSensor.predicted_belief`).  The look is
the core's :class:`beliefplan.LinearGaussianMeasurement` binned along its axes
(``axes=("x", "y")``, measured from the target): the predicted innovation
``z - target ~ N(0, S)``, :math:`S = P + R`, is discretized into
``n_outcomes`` equally probable bins along each principal axis of ``S``, and
each bin's posterior is the Kalman posterior at the bin's conditional mean,
all bins by one vectorized Kalman update (the Joseph form filterpy uses,
:class:`beliefplan.measurement.AxesBins`).  A look depends on the belief only
through its covariance, so every belief that differs only by its mean offset
shares it (:meth:`PositionSensor.predict`).

The domain's covariances are all multiples of the identity (an isotropic
initial belief, measurement noise and motion noise), so the principal axes of
``S`` are the x and y axes, and bin ``(i, j)`` is the rectangle of estimated
positions (target plus posterior mean offset, metres) ``x`` in bin ``i`` and
``y`` in bin ``j``.  An outcome's :class:`~beliefplan.Condition` is that
rectangle: the variable ``x`` in its ``x`` bin and, in
:attr:`Condition.also`, ``y`` in its ``y`` bin.  Siblings in the same ``y``
cell merge along ``x`` (:meth:`beliefplan.Plan.compress`), and a real
measurement's :class:`~beliefplan.Reading` holds both coordinates of the
estimate (``value`` is ``x``, ``values`` has ``y``).  A look whose axes are
not x and y (a belief given from outside with an anisotropic covariance) has
no conditions: its outcomes carry labels only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from beliefplan import (
    Action,
    Belief,
    GaussianBelief,
    LinearGaussianMeasurement,
    LinearGaussianSensor,
    Outcome,
)
from beliefplan.beliefs import normal_bin_edges
from beliefplan.measurement import AxesBins

from .cells import CellBelief, EstimateCells

__all__ = ["CACHE_LIMIT", "PositionSensor", "X", "Y", "UNIT"]

#: Entries a cache of the domain (looks, bounds, nodes, routes) holds before it is cleared.
CACHE_LIMIT = 200_000
#: The variable of an outcome's condition: the estimated abscissa after the look.
X = "x"
#: The estimated ordinate, the second range of an outcome's condition.
Y = "y"
#: Their unit.
UNIT = "m"


class PositionSensor(LinearGaussianSensor):
    """The discretized position measurement of a look: the core's sensor, one look per viewpoint.

    Parameters
    ----------
    noise_sd : callable
        ``noise_sd(x)``, the standard deviation of a measurement taken at abscissa ``x``.
    motion_noise : float
        Motion noise standard deviation per square root of unit distance.
    n_outcomes : int
        Bins per principal axis (``n_outcomes**2`` outcomes).
    """

    def __init__(self, noise_sd: Callable[[float], float], motion_noise: float, n_outcomes: int) -> None:
        self.noise_sd, self.motion_noise, self.n_outcomes = noise_sd, motion_noise, n_outcomes
        self._cache: dict[Any, AxesBins] = {}
        self._outcomes: dict[int, tuple[AxesBins, Any, list[Outcome]]] = {}
        super().__init__(self._make_look)

    def _make_look(self, target: Any) -> LinearGaussianMeasurement:
        """The look from ``target``: the position measured from there, ``n_outcomes`` bins per axis."""
        r = np.eye(2) * self.noise_sd(float(target[0])) ** 2
        return LinearGaussianMeasurement(r, bins=self.n_outcomes, axes=(X, Y), origin=target, unit=UNIT)

    def motion_cov(self, pose: Any, target: Any) -> np.ndarray:
        """The motion noise's covariance over the nominal hop from ``pose`` to ``target``."""
        d = math.hypot(target[0] - pose[0], target[1] - pose[1])
        return np.eye(2) * (self.motion_noise**2 * d)

    def prior_cov(self, belief: GaussianBelief, pose: Any, target: Any) -> np.ndarray:
        """The covariance after the move to ``target``, before the look: the prior of the update."""
        if not self.motion_noise:
            return belief.cov
        return belief.cov + self.motion_cov(pose, target)

    def predicted_belief(self, belief: Belief, pose: Any, action: Action) -> GaussianBelief:
        """The belief after the move to ``action.target`` and before the look: the prior of the look.

        The robot drives from its estimate to the target, so the mean offset
        is zero; the covariance is the prior's plus the motion noise.  The
        outcomes' posterior means average back to it.
        """
        assert isinstance(belief, GaussianBelief)
        cov = self.prior_cov(belief, pose, action.target)
        return GaussianBelief(np.zeros(2), cov, key_decimals=belief.key_decimals)

    def predict(self, belief: Belief, pose: Any, action: Action) -> AxesBins:
        """The cached prediction of the look ``action`` makes (:class:`~beliefplan.measurement.AxesBins`).

        It depends on the belief only through its covariance (the move resets
        the mean offset to zero) and on the pose only through the motion noise,
        so the planner's many beliefs that differ by their offsets share it.
        """
        assert isinstance(belief, GaussianBelief)
        key = (belief.key[1], action.target, None if self.motion_noise == 0 else pose)
        bins = self._cache.get(key)
        if bins is None:
            if len(self._cache) > CACHE_LIMIT:
                self._cache.clear()
            cov = self.prior_cov(belief, pose, action.target)
            look = self.look(action.target)
            found = look.predict_moments(np.zeros(2), cov, key_decimals=belief.key_decimals)
            assert isinstance(found, AxesBins)
            if self.n_outcomes > 1 and not _distinct(found):
                found = self._single(action.target).predict_moments(np.zeros(2), cov,
                                                                    key_decimals=belief.key_decimals)
                assert isinstance(found, AxesBins)
            bins = self._cache[key] = found
        return bins

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> list[Outcome]:
        """The look's outcomes, each belief a :class:`~domains.light_dark.cells.CellBelief`: the posterior
        with the estimate's distribution in its cell (cached per look and viewpoint)."""
        bins = self.predict(belief, pose, action)
        target = action.target
        hit = self._outcomes.get(id(bins))
        if hit is not None and hit[0] is bins and hit[1] == target:
            return hit[2]
        if len(self._outcomes) > CACHE_LIMIT:
            self._outcomes.clear()
        centre, axes, scale = _frame(bins)
        edges = normal_bin_edges(bins.n)
        cells = EstimateCells.of_grid(centre, axes, scale, (edges, edges))
        out = [_with_cell(o, cells, k) for k, o in enumerate(bins.outcomes(target))]
        self._outcomes[id(bins)] = (bins, target, out)
        return out

    def outcomes_cut(self, belief: Belief, pose: Any, action: Action,
                     cuts: dict[Any, tuple[float, ...]]) -> list[Outcome] | None:
        """The outcomes cut at further points (:meth:`AxesBins.cut <beliefplan.measurement.AxesBins.cut>`),
        each belief with its cell: the box of its condition."""
        bins = self.predict(belief, pose, action)
        found = bins.cut(cuts, action.target)
        if found is None:
            return None
        assert bins.spread is not None
        centre, axes, scale = _frame(bins)
        middle = bins.origin + centre
        lows, highs = [], []
        for o in found:
            assert o.condition is not None
            box = [o.condition.range_of(name)[0] for name in bins.names]
            lows.append([_standard(lo, middle[a], scale[a]) for a, (lo, _) in enumerate(box)])
            highs.append([_standard(hi, middle[a], scale[a]) for a, (_, hi) in enumerate(box)])
        cells = EstimateCells(centre, axes, scale, lows, highs)
        return [_with_cell(o, cells, k) for k, o in enumerate(found)]

    def _single(self, target: Any) -> LinearGaussianMeasurement:
        """The look from ``target`` with one bin: for a look whose bins the coordinates cannot tell apart."""
        r = np.eye(2) * self.noise_sd(float(target[0])) ** 2
        return LinearGaussianMeasurement(r, bins=1, axes=(X, Y), origin=target, unit=UNIT)


def _frame(bins: AxesBins) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The estimate's offset after the look as ``centre + axes @ (scale * w)``, ``w`` the standardized
    innovation along the principal axes of ``S`` (what the bins cut).

    The estimate is ``mu + K xi``, ``xi = U diag(sd) w``; the measurement noise is isotropic, so ``K``
    and ``S`` share their eigenvectors ``U`` and ``K U = U diag(u_i' K u_i)``.  The bins' prior mean
    ``mu``, gain ``K``, axes ``U`` and standard deviations ``sd`` are read from the prediction itself.
    """
    mu, k, u, sd = bins.innovation_frame()
    gain = np.einsum("ai,ab,bi->i", u, k, u)
    return mu, u, gain * sd


def _standard(end: float, middle: float, scale: float) -> float:
    """An end of a condition's interval, in standard deviations of the estimate from ``middle``."""
    if not math.isfinite(end) or scale <= 0:
        return end if not math.isfinite(end) else math.copysign(math.inf, end - middle)
    return (end - middle) / scale


def _with_cell(o: Outcome, cells: EstimateCells, k: int) -> Outcome:
    assert isinstance(o.belief, GaussianBelief)
    return Outcome(o.probability, CellBelief.of(o.belief, cells, k), o.pose, o.label, o.condition)


def _distinct(bins: AxesBins) -> bool:
    """Whether every bin of a look is an interval of estimates that floating point can represent.

    A look that barely moves the estimate (its spread below a few units in
    the last place of the viewpoint's coordinates, e.g. a prior of 1 mm seen
    from where the noise is 1e18 m) has edges that round to one number, and
    ``[2.0, 2.0)`` is no interval.  Such a look is predicted with one bin (its
    outcome the posterior at the prior mean, exact to the same precision).
    """
    if not bins.aligned:
        return True
    for edges in bins.edges:
        if not np.all(np.isfinite(edges)):
            return False
        if len(edges) > 1 and np.any(np.diff(edges) <= 64.0 * np.spacing(np.max(np.abs(edges)))):
            return False
    return True
