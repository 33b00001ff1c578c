"""A reusable sensor part: a linear-Gaussian measurement made into finitely many outcomes.

Eq. 3 of Miura & Shirai sums over the possible results of a look.  For a
Gaussian belief :math:`N(\\mu, \\Sigma)` and a measurement
:math:`z = H x + v`, :math:`v \\sim N(0, R)`, the results form a continuum;
:class:`LinearGaussianMeasurement` splits it into ``bins`` equally probable
outcomes along the quantity the decision depends on, :math:`y = c^T x`
(``direction`` :math:`c`; the state itself for a scalar).  Before the look the
posterior mean :math:`m` of :math:`y` is normal around :math:`c^T \\mu` with
the variance the look removes, :math:`c^T (\\Sigma - \\Sigma_1) c`
(:math:`\\Sigma_1` the posterior covariance); bin ``k`` is an interval of
:math:`m`, and its outcome is the Kalman posterior (eq. 2 for normals) of the
measurement :math:`z_k` whose :math:`m` is the bin's representative:

* ``threshold=None``: the bin's conditional mean
  (:func:`~beliefplan.discretize_normal`): the outcomes' posterior means
  average back to the prior mean;
* ``threshold=t``: the representative that keeps :math:`P(y \\ge t)` exact in
  every bin (:func:`~beliefplan.discretize_fused_mean`): the choice for a
  decision by Fig. 2's threshold rule (:class:`~beliefplan.ThresholdRule`),
  whose expected cost is then exact for the binned plan.

Each outcome carries its :class:`~beliefplan.Condition`: the variable
(``name``, in ``unit``) and the bin ``[lo, hi)`` of the posterior mean of
:math:`y` it stands for.  A real measurement :math:`z` gives the
:class:`~beliefplan.Reading` ``value_of(z)`` on the same scale
(:meth:`MeasurementBins.reading`), which a plan's executor matches against
those intervals; :meth:`LinearGaussianMeasurement.classify` maps it to the
outcome's index.  ``predict(belief, cuts=...)`` cuts the bins at further
points (where a plan made for other parameters changes branch,
:meth:`beliefplan.Problem.outcomes_cut`): every cell between the bins' edges
and the cuts gets its exact probability and the representative of the same
rule (:func:`~beliefplan.beliefs.discretize.normal_cells`,
:func:`~beliefplan.beliefs.discretize.fused_mean_cells`).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .beliefs import GaussianBelief, discretize_fused_mean, discretize_normal
from .beliefs._checks import as_array, check_covariance
from .beliefs.discretize import fused_mean_cells, normal_bin_edges, normal_cells
from .conditions import (
    Condition,
    Reading,
    same_point,  # the tolerance Condition.covers compares interval ends with
)
from .errors import InvalidBelief, InvalidProblem
from .interfaces import Outcome
from .validation import check_number

__all__ = ["LinearGaussianMeasurement", "MeasurementBins", "bin_index", "merge_cuts"]

_CACHE_LIMIT = 4096
#: A look whose variance reduction along ``direction`` is below this share is uninformative.
_INFORMATIVE = 1e-12


def bin_index(edges: Any, value: Any) -> Any:
    """The bin that ``value`` falls in, for bins ``(-inf, e_0), [e_0, e_1), ..., [e_last, inf)``.

    The one rule every sensor uses to map a real measurement to its outcome
    (the bins of :func:`~beliefplan.discretize_normal` and
    :func:`~beliefplan.discretize_fused_mean` are closed below).  ``value``
    may be an array; ``edges`` must be increasing.

    Examples
    --------
    >>> bin_index([0.0, 1.0], -3.0), bin_index([0.0, 1.0], 0.0), bin_index([0.0, 1.0], 7.0)
    (0, 1, 2)
    """
    idx = np.searchsorted(np.asarray(edges, dtype=float), value, side="right")
    return int(idx) if np.ndim(idx) == 0 else idx


def _default_label(name: str) -> Callable[[int, float], str]:
    return lambda k, y: f"bin{k} {name}~{y:.4f}"


@dataclass(frozen=True)
class MeasurementBins:
    """The outcomes of one look at one belief: what :meth:`LinearGaussianMeasurement.predict` returns.

    Attributes
    ----------
    probabilities : ndarray (n,)
        ``1/n`` each (one outcome of probability 1 when the look is
        uninformative); the exact probability of each cell when the bins were
        cut at further points.
    beliefs : tuple of GaussianBelief
        The posterior of each outcome.
    values : ndarray (n,)
        The representative of each bin on the scale of :math:`y = c^T x`: its
        posterior mean.
    edges : ndarray (n - 1,)
        Inner bin edges on the same scale: bin ``k`` is ``[edges[k-1], edges[k])``.
    measurements : ndarray (n, m)
        The measurement :math:`z_k` that gives each posterior.
    labels : tuple of str
    conditions : tuple of Condition
        Each outcome's :class:`~beliefplan.Condition`: the variable (the
        measurement's ``name``) in ``[edges[k-1], edges[k])``, in its unit.
    """

    probabilities: np.ndarray
    beliefs: tuple[GaussianBelief, ...]
    values: np.ndarray
    edges: np.ndarray
    measurements: np.ndarray
    labels: tuple[str, ...]
    conditions: tuple[Condition, ...]
    _gain: np.ndarray  # a = K^T c: y moves by a . (z - H mu)
    _offset: float  # c . mu - a . H mu

    def value_of(self, z: Any) -> Any:
        """:math:`y` of the posterior after the real measurement ``z``: :math:`c^T \\mu + a^T (z - H\\mu)`.

        ``z`` has shape ``(m,)`` (a float is returned) or ``(k, m)`` for ``k``
        measurements (an array).
        """
        zz = np.asarray(z, dtype=float)
        m = self._gain.size
        if zz.ndim == 0 and m == 1:
            zz = zz.reshape(1)
        if zz.shape[-1:] != (m,) or zz.ndim > 2 or not np.all(np.isfinite(zz)):
            raise InvalidBelief(f"measurement must be {m} finite numbers (or rows of them), got {z!r}")
        y = self._offset + zz @ self._gain
        return float(y) if zz.ndim == 1 else y

    def classify(self, z: Any) -> Any:
        """Index of the outcome that the real measurement ``z`` falls in (bins are ``[lo, hi)``).

        An int for one measurement, an array for rows of them (as :meth:`value_of`).
        """
        return bin_index(self.edges, self.value_of(z))

    def reading(self, z: Any) -> Reading:
        """The :class:`~beliefplan.Reading` of one real measurement ``z``: its value is ``value_of(z)``.

        Its ``label`` is that of the outcome ``z`` falls in, for executors
        that match labels.

        Examples
        --------
        >>> from beliefplan import GaussianBelief
        >>> bins = LinearGaussianMeasurement(0.04, bins=2, name="w").predict(GaussianBelief([1.0], [[0.04]]))
        >>> r = bins.reading([1.4])
        >>> r.value, bins.conditions[1].matches(r)
        (1.2, True)
        """
        value = self.value_of(z)
        if not isinstance(value, float):
            raise InvalidBelief(f"a reading is of one measurement, got {np.shape(z)} values: {z!r}")
        return Reading(value=value, label=self.labels[bin_index(self.edges, value)])

    def outcomes(self, pose: Hashable) -> list[Outcome]:
        """The planner's :class:`~beliefplan.Outcome` list, every outcome at ``pose``, with its condition."""
        return [Outcome(float(p), b, pose, lab, cond) for p, b, lab, cond
                in zip(self.probabilities.tolist(), self.beliefs, self.labels, self.conditions)]


@dataclass(frozen=True)
class _Geometry:
    """What a look does to one belief: the gain along ``c`` and the spread of the fused mean of ``y``."""

    H: np.ndarray
    S: np.ndarray  # covariance of the predicted measurement
    a: np.ndarray  # K^T c
    centre: float  # c . mu
    prior_var: float  # c Sigma c
    moved_var: float  # c (Sigma - Sigma_1) c: what the look removes along c

    @property
    def informative(self) -> bool:
        return self.moved_var > _INFORMATIVE * self.prior_var


def merge_cuts(edges: Any, cuts: Any) -> np.ndarray:
    """The sorted union of ``edges`` and ``cuts``, less cuts equal to a point already in (to round-off).

    "Equal" is the tolerance by which :meth:`beliefplan.Condition.covers`
    compares interval ends, so a cell between the result's points lies inside
    a branch whose ends are the cuts.  A cut that is not a finite number
    raises :class:`~beliefplan.errors.InvalidProblem` naming it.

    Examples
    --------
    >>> merge_cuts([0.0, 1.0], [0.5, 1.0 + 1e-15, 2.0]).tolist()
    [0.0, 0.5, 1.0, 2.0]
    """
    try:
        extra = np.asarray(cuts, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise InvalidProblem(f"cuts must be finite numbers, got {cuts!r}") from exc
    if not np.all(np.isfinite(extra)):
        raise InvalidProblem(f"cuts must be finite numbers, got {extra.tolist()!r}")
    points = sorted(float(e) for e in edges)
    for c in sorted(extra.tolist()):
        if not any(same_point(c, p) for p in points):
            points.append(c)
    return np.array(sorted(points), dtype=float)


class LinearGaussianMeasurement:
    """A measurement ``z = H x + v``, ``v ~ N(0, R)``, of a :class:`~beliefplan.GaussianBelief`, in bins.

    Parameters
    ----------
    R : array_like (m, m) or float
        Noise covariance (symmetric positive definite).
    H : array_like (m, d), optional
        Measurement matrix; the identity when ``None``.
    bins : int
        Number of equally probable outcomes, at least 1.
    threshold : float, optional
        :math:`t` of the decision :math:`y \\ge t`; when given, the bins keep
        :math:`P(y \\ge t)` exact (see the module docstring).
    direction : array_like (d,), optional
        :math:`c`; required for a vector state (``d > 1``), ``[1]`` for a scalar.
    name : str
        Name of :math:`y`: the variable of the outcomes' conditions and of the
        default labels (``"bin2 w~0.9731"``).
    label : callable, optional
        ``label(k, value) -> str`` for outcome ``k`` with representative ``value``.
    unit : str
        Unit of :math:`y`, for the conditions (``"m"``).

    Examples
    --------
    >>> from beliefplan import GaussianBelief
    >>> look = LinearGaussianMeasurement(0.04, bins=4, threshold=0.9, name="w", unit="m")
    >>> bins = look.predict(GaussianBelief([1.0], [[0.0225]]))
    >>> bins.probabilities.tolist(), len(bins.beliefs)
    ([0.25, 0.25, 0.25, 0.25], 4)
    >>> bins.classify([0.7]), bins.classify([1.3])
    (0, 3)
    >>> bins.conditions[0].text()
    'w < 0.9393 m'
    >>> cut = look.predict(GaussianBelief([1.0], [[0.0225]]), cuts=[0.9])
    >>> len(cut.labels), round(float(cut.probabilities.sum()), 12)
    (5, 1.0)
    """

    def __init__(
        self,
        R: Any,
        H: Any = None,
        *,
        bins: int,
        threshold: float | None = None,
        direction: Any = None,
        name: str = "y",
        label: Callable[[int, float], str] | None = None,
        unit: str = "",
    ) -> None:
        self.bins = check_number("bins", bins, ge=1, integer=True)
        self.threshold = None if threshold is None else check_number("threshold", threshold)
        # R is validated once here; H, whose width is the state's, at each prediction
        r = np.atleast_2d(as_array("R", R))
        self.R = check_covariance("R", r, r.shape[0])
        self.H = None if H is None else np.atleast_2d(as_array("H", H))
        self.direction = None if direction is None else np.atleast_1d(np.asarray(direction, dtype=float))
        if not isinstance(name, str) or not name:
            raise InvalidProblem(f"name must be a non-empty string, got {name!r}")
        if not isinstance(unit, str):
            raise InvalidProblem(f"unit must be a string, got {unit!r}")
        self.name = name
        self.unit = unit
        self.label = label if label is not None else _default_label(name)
        # standard bins: the representatives of a N(0, 1) (conditional means) and the edges
        self._cond = discretize_normal(0.0, 1.0, self.bins)[1]
        self._std_edges = normal_bin_edges(self.bins)[1:-1]
        self._cache: dict[Hashable, MeasurementBins] = {}

    def _direction(self, dim: int) -> np.ndarray:
        if self.direction is None:
            if dim != 1:
                raise InvalidBelief(f"a measurement of a {dim}-vector needs a direction c (y = c . x)")
            return np.ones(1)
        if self.direction.shape != (dim,) or not np.all(np.isfinite(self.direction)):
            raise InvalidBelief(f"direction must be {dim} finite numbers, got {self.direction.tolist()!r}")
        return self.direction

    def predict(self, belief: GaussianBelief, cuts: Any = None) -> MeasurementBins:
        """The outcomes of a look at ``belief``: probabilities, posteriors and bins.

        Parameters
        ----------
        belief : GaussianBelief
        cuts : sequence of float, optional
            Further points of :math:`y` (the posterior mean's scale, that of
            :attr:`MeasurementBins.edges`) to cut the bins at.  The outcomes
            are then the cells between the union of the bins' edges and the
            cuts (a cut equal to an edge to round-off adds nothing), each with
            its exact probability and the representative of the same rule as
            the bins: the conditional mean (``threshold=None``,
            :func:`~beliefplan.beliefs.discretize.normal_cells`) or the point
            that keeps :math:`P(y \\ge t \\mid \\text{cell})` exact
            (:func:`~beliefplan.beliefs.discretize.fused_mean_cells`), and the
            Kalman posterior of the measurement whose posterior mean it is.
            A cell that is a whole bin keeps the bin's label; the parts of a
            cut bin are labelled ``"<bin's label> part<i>"``.  An
            uninformative look has one outcome, whose condition becomes the
            cell that holds the prior mean.

        Returns
        -------
        MeasurementBins

        Raises
        ------
        InvalidBelief
            If ``belief`` is not a :class:`~beliefplan.GaussianBelief` or does not fit ``H`` or ``direction``.
        InvalidProblem
            If a cut is not a finite number.

        Notes
        -----
        Results without cuts are kept per belief (beliefs are immutable), so a
        simulator that classifies many measurements at one plan node predicts
        once.  Cut predictions are not kept.
        """
        if not isinstance(belief, GaussianBelief):
            raise InvalidBelief(
                f"LinearGaussianMeasurement needs a GaussianBelief, got {type(belief).__name__}")
        hit = self._cache.get(belief)
        if hit is None:
            if len(self._cache) >= _CACHE_LIMIT:
                self._cache.clear()
            hit = self._cache[belief] = self._predict(belief)
        if cuts is None:
            return hit
        return self._cut(belief, hit, cuts)

    def _geometry(self, belief: GaussianBelief) -> _Geometry:
        c = self._direction(belief.dim)
        R = self.R
        H = np.eye(belief.dim) if self.H is None else self.H
        if H.shape != (R.shape[0], belief.dim):
            raise InvalidBelief(f"H must have shape ({R.shape[0]}, {belief.dim}), got {H.shape}")
        S = H @ belief.cov @ H.T + R
        K = belief.cov @ H.T @ np.linalg.inv(S)
        a = K.T @ c
        return _Geometry(H=H, S=S, a=a, centre=float(c @ belief.mean), prior_var=float(c @ belief.cov @ c),
                         moved_var=float(a @ S @ a))

    def _posteriors(self, belief: GaussianBelief, g: _Geometry,
                    std: np.ndarray) -> tuple[list[GaussianBelief], np.ndarray]:
        """The Kalman posteriors whose mean of ``y`` is ``centre + spread * std``, and their ``z``."""
        H, S, a, mu = g.H, g.S, g.a, belief.mean
        spread = np.sqrt(g.moved_var)
        if H.shape[0] == 1:  # a scalar measurement: z_k = H mu +- sqrt(S) s_k (filterpy's arithmetic)
            zs = (H @ mu)[None, :] + np.sign(a[0]) * np.sqrt(S[0, 0]) * std[:, None]
        else:
            zs = (H @ mu)[None, :] + np.outer(std, S @ a / spread if spread > 0 else np.zeros_like(a))
        posts, _ = belief.update_batch(zs, self.R, H)
        return posts, zs

    def _predict(self, belief: GaussianBelief) -> MeasurementBins:
        g = self._geometry(belief)
        centre = g.centre
        if not g.informative:
            std = np.zeros(1)  # one outcome: the measurement that leaves y where it is
        elif self.threshold is None:
            std = self._cond
        else:
            post_sd = np.sqrt(max(g.prior_var - g.moved_var, 0.0))
            reps = discretize_fused_mean(centre, np.sqrt(g.prior_var), post_sd, self.bins,
                                         threshold=self.threshold)[1]
            std = (np.asarray(reps, dtype=float) - centre) / np.sqrt(g.moved_var)
        n = std.size
        spread = np.sqrt(g.moved_var)
        posts, zs = self._posteriors(belief, g, std)
        values = centre + spread * std
        edges = centre + spread * self._std_edges if n > 1 else np.zeros(0)
        return MeasurementBins(
            probabilities=np.full(n, 1.0 / n),
            beliefs=tuple(posts),
            values=values,
            edges=edges,
            measurements=zs,
            labels=tuple(self.label(k, float(v)) for k, v in enumerate(values)),
            conditions=self._conditions(edges),
            _gain=g.a,
            _offset=centre - float(g.a @ (g.H @ belief.mean)),
        )

    def _conditions(self, edges: np.ndarray) -> tuple[Condition, ...]:
        ends = (-np.inf, *edges.tolist(), np.inf)
        return tuple(Condition.interval(self.name, ends[k], ends[k + 1], unit=self.unit)
                     for k in range(len(ends) - 1))

    def _cut(self, belief: GaussianBelief, own: MeasurementBins, cuts: Any) -> MeasurementBins:
        points = merge_cuts(own.edges, cuts)
        g = self._geometry(belief)
        centre = g.centre
        if not g.informative:  # y stays at the prior mean: the one outcome lies in the cell that holds it
            ends = (-np.inf, *points.tolist(), np.inf)
            k = bin_index(points, centre)
            cond = Condition.interval(self.name, ends[k], ends[k + 1], unit=self.unit)
            return replace(own, conditions=(cond,))
        spread = float(np.sqrt(g.moved_var))
        if self.threshold is None:
            probs, reps = normal_cells(centre, spread, points)
        else:
            post_sd = float(np.sqrt(max(g.prior_var - g.moved_var, 0.0)))
            probs, reps = fused_mean_cells(centre, float(np.sqrt(g.prior_var)), post_sd, points,
                                           threshold=self.threshold)
        std = (np.asarray(reps, dtype=float) - centre) / spread
        posts, zs = self._posteriors(belief, g, std)
        values = centre + spread * std
        # the bin of each cell (by the cell's lower end) and, for a bin cut in parts, the part's number
        lows = np.concatenate([[-np.inf], points])
        home = bin_index(own.edges, lows) if own.edges.size else np.zeros(lows.size, dtype=int)
        home = np.atleast_1d(home).tolist()
        count = {k: home.count(k) for k in set(home)}
        labels, seen = [], dict.fromkeys(count, 0)
        for k, v in zip(home, values.tolist()):
            if count[k] == 1:
                labels.append(own.labels[k])
            else:
                labels.append(f"{self.label(k, v)} part{seen[k]}")
                seen[k] += 1
        return MeasurementBins(
            probabilities=np.asarray(probs, dtype=float),
            beliefs=tuple(posts),
            values=values,
            edges=points,
            measurements=zs,
            labels=tuple(labels),
            conditions=self._conditions(points),
            _gain=own._gain,
            _offset=own._offset,
        )

    def outcomes(self, belief: GaussianBelief, pose: Hashable, cuts: Any = None) -> Sequence[Outcome]:
        """:meth:`predict` (cut at ``cuts``, if given) as the planner's outcomes, every one at ``pose``."""
        return self.predict(belief, cuts).outcomes(pose)

    def classify(self, belief: GaussianBelief, z: Any) -> int:
        """Index of the outcome of a look at ``belief`` that the real measurement ``z`` falls in."""
        return self.predict(belief).classify(z)

    def reading(self, belief: GaussianBelief, z: Any) -> Reading:
        """The :class:`~beliefplan.Reading` of the real measurement ``z`` of a look at ``belief``.

        Its value is :math:`y` of the posterior (:meth:`MeasurementBins.value_of`),
        the scale of the outcomes' intervals.
        """
        return self.predict(belief).reading(z)
