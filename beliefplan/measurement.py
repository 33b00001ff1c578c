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
  (:func:`~beliefplan.beliefs.discretize_normal`): the outcomes' posterior means
  average back to the prior mean;
* ``threshold=t``: the representative that keeps :math:`P(y \\ge t)` exact in
  every bin (:func:`~beliefplan.beliefs.discretize_fused_mean`): the choice for a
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
:meth:`beliefplan.SensorModel.outcomes_cut`): every cell between the bins' edges
and the cuts gets its exact probability and the representative of the same
rule (:func:`~beliefplan.beliefs.discretize.normal_cells`,
:func:`~beliefplan.beliefs.discretize.fused_mean_cells`).

A scalar look of a scalar state (``H`` the identity) takes a fast path: the
same floating-point operations as filterpy's update
(:meth:`~beliefplan.GaussianBelief.update_batch`) on numbers instead of
matrices (:func:`scalar_posteriors`), so the outcomes are equal to the bit
and several times faster to make.  :class:`LinearGaussianSensor` makes a
:class:`~beliefplan.SensorModel` of one look per viewpoint, with the outcomes,
cuts and readings of the contract and the sampled readings of a static world.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field, replace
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
from .interfaces import Action, Belief, Outcome, Pose, SensorModel
from .validation import check_number

__all__ = ["AxesBins", "LinearGaussianMeasurement", "LinearGaussianSensor", "MeasurementBins", "bin_index",
           "merge_cuts", "scalar_posteriors"]

_CACHE_LIMIT = 4096
#: A look whose variance reduction along ``direction`` is below this share is uninformative.
_INFORMATIVE = 1e-12


def bin_index(edges: Any, value: Any) -> Any:
    """The bin that ``value`` falls in, for bins ``(-inf, e_0), [e_0, e_1), ..., [e_last, inf)``.

    The one rule every sensor uses to map a real measurement to its outcome
    (the bins of :func:`~beliefplan.beliefs.discretize_normal` and
    :func:`~beliefplan.beliefs.discretize_fused_mean` are closed below).  ``value``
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


def _axes_label(k: int, index: tuple[int, ...]) -> str:
    """``bin01``: the bin's index along each axis."""
    return "bin" + "".join(map(str, index))


def _frozen(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    for a in arrays:
        a.setflags(write=False)
    return arrays


@functools.lru_cache(maxsize=64)
def _standard_bins(n: int) -> tuple[np.ndarray, ...]:
    """A standard normal's ``n`` equally probable bins: their conditional means and inner edges (shared)."""
    return _frozen(discretize_normal(0.0, 1.0, n)[1], normal_bin_edges(n)[1:-1])


@functools.lru_cache(maxsize=64)
def _axes_grid(n: int, m: int) -> tuple[np.ndarray, ...]:
    """The standard bins of an ``m``-vector, ``n`` per axis, row-major: points (n**m, m), probabilities."""
    probs, means = discretize_normal(0.0, 1.0, n)
    idx = np.array(list(itertools.product(range(n), repeat=m)), dtype=int).reshape(-1, m)
    p = probs[idx[:, 0]]
    for a in range(1, m):
        p = p * probs[idx[:, a]]
    return _frozen(means[idx], p)


@dataclass(frozen=True)
class MeasurementBins:
    """The outcomes of one look at one belief: what :meth:`LinearGaussianMeasurement.predict` returns.

    Attributes
    ----------
    probabilities : ndarray (n,)
        ``1/n`` each (one outcome of probability 1 when the look is
        uninformative); the exact probability of each cell when the bins were
        cut at further points.
    means : ndarray (n, d)
        The posterior mean of each outcome.
    cov : ndarray (d, d)
        The posterior covariance, the same for every outcome.
    beliefs : tuple of GaussianBelief
        The posterior of each outcome, ``N(means[k], cov)`` (made on first use).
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
    means: np.ndarray
    cov: np.ndarray
    values: np.ndarray
    edges: np.ndarray
    measurements: np.ndarray
    labels: tuple[str, ...]
    conditions: tuple[Condition, ...]
    _gain: np.ndarray  # a = K^T c: y moves by a . (z - H mu)
    _offset: float  # c . mu - a . H mu
    _decimals: int = 9  # the beliefs' key_decimals
    # the posteriors, once made, then the outcome list of the last pose asked for
    _beliefs: list[Any] = field(default_factory=list, compare=False, repr=False)

    @property
    def beliefs(self) -> tuple[GaussianBelief, ...]:
        """The posterior of each outcome (built once, on first use)."""
        if not self._beliefs:
            cov, d = self.cov, self._decimals
            self._beliefs.append(tuple(GaussianBelief._trusted(m, cov, d) for m in self.means))
        return self._beliefs[0]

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
        """The planner's :class:`~beliefplan.Outcome` list, every outcome at ``pose``, with its condition.

        The list is kept for the last ``pose`` asked for (the planner asks
        again at every node the belief reaches); do not change it.
        """
        kept = self._beliefs[1] if len(self._beliefs) > 1 else None
        if kept is not None and kept[0] == pose:
            return kept[1]
        out = [Outcome(float(p), b, pose, lab, cond) for p, b, lab, cond
               in zip(self.probabilities.tolist(), self.beliefs, self.labels, self.conditions)]
        del self._beliefs[1:]
        self._beliefs.append((pose, out))
        return out


class AxesBins:
    """The outcomes of a look binned along its axes (``LinearGaussianMeasurement(axes=...)``) at one belief.

    Bin ``(i, j, ...)`` is the cell of the innovation's conditional means
    along the principal axes of ``S``, at row ``i n^(m-1) + j n^(m-2) + ...``.
    Where those axes are the coordinates' and the gain is diagonal (every
    covariance a multiple of the identity, or diagonal), a bin is a box of the
    estimate ``origin + posterior mean``: its condition is the first axis in
    its interval and, in :attr:`Condition.also`, the others in theirs.  Else
    the outcomes carry labels only.

    Attributes
    ----------
    probabilities : ndarray (n**m,)
    means : ndarray (n**m, m)
        The posterior means.
    cov : ndarray (m, m)
        The posterior covariance, the same for every bin.
    spread : ndarray (m,) or None
        How far the estimate moves per standard deviation of the innovation
        along each axis (``None`` when the bins are not boxes).
    """

    def __init__(self, *, look: LinearGaussianMeasurement, probabilities: np.ndarray, means: np.ndarray,
                 cov: np.ndarray, prior_mean: np.ndarray, gain: np.ndarray, axes_u: np.ndarray,
                 axes_sd: np.ndarray, spread: np.ndarray | None, decimals: int) -> None:
        self.look, self.probabilities, self.means, self.cov = look, probabilities, means, cov
        self.spread = spread
        self._mu, self._k, self._u, self._sd, self._decimals = prior_mean, gain, axes_u, axes_sd, decimals
        assert look.origin is not None and look.axes is not None
        self.origin, self.names = look.origin, look.axes
        self.n, self.m = look.bins, len(look.axes)
        self._edges: tuple[np.ndarray, ...] | None = None
        self._outcomes: tuple[Hashable, list[Outcome]] | None = None
        self._beliefs: tuple[GaussianBelief, ...] | None = None
        self._conditions: tuple[Condition | None, ...] | None = None
        self._labels: tuple[str, ...] | None = None

    def innovation_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(prior_mean, gain, axes_u, axes_sd)``: what the bins were cut from, read-only.

        The estimate after the look is ``origin + prior_mean + gain @ xi`` with the
        innovation ``xi = axes_u @ diag(axes_sd) @ w``, ``w`` standard normal along the
        principal axes that the bins cut (a domain that integrates over a bin needs it).
        """
        mu, k, u, sd = (np.array(a, dtype=float) for a in (self._mu, self._k, self._u, self._sd))
        for a in (mu, k, u, sd):
            a.setflags(write=False)
        return mu, k, u, sd

    @property
    def aligned(self) -> bool:
        """Whether the bins are boxes of the estimate (and carry conditions)."""
        return self.spread is not None

    @property
    def edges(self) -> tuple[np.ndarray, ...]:
        """Per axis, the inner edges of the bins on the estimate's scale (none when they are not boxes)."""
        if self._edges is None:
            spread, inner = self.spread, self.look._std_edges
            centre = self.origin + self._mu
            self._edges = () if spread is None else tuple(centre[a] + spread[a] * inner
                                                          for a in range(self.m))
        return self._edges

    @property
    def beliefs(self) -> tuple[GaussianBelief, ...]:
        """The posterior of each outcome, ``N(means[k], cov)`` (made on first use)."""
        if self._beliefs is None:
            cov = GaussianBelief(np.zeros(self.m), self.cov).cov  # validated once per look
            self._beliefs = tuple(GaussianBelief._trusted(mean, cov, self._decimals) for mean in self.means)
        return self._beliefs

    @property
    def labels(self) -> tuple[str, ...]:
        """``bin01``, ... (or the look's ``label(k, index)``), row-major."""
        if self._labels is None:
            idx = itertools.product(range(self.n), repeat=self.m)
            self._labels = tuple(self.look.label(k, ij) for k, ij in enumerate(idx))
        return self._labels

    def _cells(self, a: int, edges: Any) -> list[tuple[float, float]]:
        ends = (-math.inf, *np.asarray(edges, dtype=float).tolist(), math.inf)
        return [(ends[i], ends[i + 1]) for i in range(len(ends) - 1)]

    def _others(self) -> list[tuple[Condition, ...]]:
        """The cells of the axes after the first, row-major: each a tuple of one range per axis."""
        unit = self.look.unit
        per_axis = [[Condition.interval(self.names[a], lo, hi, unit=unit)
                     for lo, hi in self._cells(a, self.edges[a])] for a in range(1, self.m)]
        return [tuple(c) for c in itertools.product(*per_axis)]

    def _column(self, edges: Any, other: tuple[Condition, ...]) -> list[Condition]:
        """The first axis in each cell between ``edges``, the others in ``other``."""
        return [Condition(variable=self.names[0], intervals=(iv,), unit=self.look.unit, also=other)
                for iv in self._cells(0, edges)]

    @property
    def conditions(self) -> tuple[Condition | None, ...]:
        """Each outcome's box (``None`` each when the bins are not boxes)."""
        if self._conditions is None:
            if not self.aligned:
                self._conditions = (None,) * len(self.probabilities)
            else:
                cols = [self._column(self.edges[0], other) for other in self._others()]
                self._conditions = tuple(cols[j][i] for i in range(self.n) for j in range(len(cols)))
        return self._conditions

    def outcomes(self, pose: Hashable) -> list[Outcome]:
        """The planner's :class:`~beliefplan.Outcome` list, every outcome at ``pose``, with its condition.

        Kept for the last ``pose`` asked for (a look's is its viewpoint); do not change it.
        """
        if self._outcomes is not None and self._outcomes[0] == pose:
            return self._outcomes[1]
        out = [Outcome(p, b, pose, lab, cond) for p, b, lab, cond
               in zip(self.probabilities.tolist(), self.beliefs, self.labels, self.conditions)]
        self._outcomes = (pose, out)
        return out

    def value_of(self, z: Any) -> np.ndarray:
        """The estimate after the real measurement ``z``: ``origin`` plus the Kalman posterior mean."""
        zz = np.asarray(z, dtype=float)
        if zz.shape != (self.m,) or not np.all(np.isfinite(zz)):
            raise InvalidBelief(f"measurement must be {self.m} finite numbers, got {z!r}")
        return self.origin + (self._mu + self._k @ (zz - self.origin - self._mu))

    def classify(self, z: Any) -> int:
        """The bin of the real measurement ``z``: of its standardized innovation along the principal axes."""
        zz = np.asarray(z, dtype=float)
        if zz.shape != (self.m,) or not np.all(np.isfinite(zz)):
            raise InvalidBelief(f"measurement must be {self.m} finite numbers, got {z!r}")
        xi = (self._u.T @ (zz - self.origin - self._mu)) / np.where(self._sd > 0, self._sd, 1.0)
        k = 0
        for i in np.atleast_1d(bin_index(self.look._std_edges, xi)).tolist():
            k = k * self.n + int(i)
        return k

    def reading(self, z: Any) -> Reading:
        """The :class:`~beliefplan.Reading` of a real measurement ``z``: the estimate's coordinates.

        The first axis's as the value, the others' in the values; the label is
        that of the box the estimate falls in.  Where the bins are not boxes,
        the label alone (that of :meth:`classify`).
        """
        if not self.aligned:
            return Reading(label=self.labels[self.classify(z)])
        return self.reading_at(self.value_of(z))

    def reading_at(self, estimate: Any) -> Reading:
        """The :class:`~beliefplan.Reading` of an estimate already made (:meth:`reading` less the update)."""
        est = np.asarray(estimate, dtype=float)
        if not self.aligned or est.shape != (self.m,):
            raise InvalidBelief(f"an estimate is {self.m} numbers of a look whose bins are boxes, "
                                f"got {estimate!r}")
        k = 0
        for a in range(self.m):
            k = k * self.n + int(bin_index(self.edges[a], float(est[a])))
        others = tuple((self.names[a], float(est[a])) for a in range(1, self.m))
        return Reading(value=float(est[0]), values=others, label=self.labels[k])

    def cut(self, cuts: Mapping[Any, Sequence[float]], pose: Hashable) -> list[Outcome] | None:
        """The outcomes with each cell's first-axis bins also cut at ``cuts[condition.discrete]``.

        Every cell between the edges and the cuts gets its exact probability
        (that of its first-axis cell times the other axes' bins': the
        innovation's axes are independent), the conditional mean of the
        innovation in it (:func:`~beliefplan.beliefs.discretize.normal_cells`)
        and the Kalman posterior there, the rule of the look's own bins.  A
        whole bin keeps its label, the parts of a cut one are
        ``"<label> part<k>"``.  Keys that name no cell of this look are
        ignored.  ``None`` when the bins are not boxes.
        """
        if not self.aligned:
            return None
        assert self.spread is not None
        own = self.outcomes(pose)
        rest = len(own) // self.n
        first = self.beliefs[0]
        probs_1d = discretize_normal(0.0, 1.0, self.n)[0]
        x0 = float(self.origin[0] + self._mu[0])
        out: list[Outcome] = []
        for j, other in enumerate(self._others()):
            points = cuts.get(Condition(variable=self.names[0], also=other).discrete, ())
            if len(points) == 0:
                out.extend(own[i * rest + j] for i in range(self.n))
                continue
            edges = merge_cuts(self.edges[0], points)
            probs, reps = normal_cells(x0, float(self.spread[0]), edges)
            lows, highs = np.concatenate([[-np.inf], edges]), np.concatenate([edges, [np.inf]])
            home = np.atleast_1d(bin_index(self.edges[0], lows)).tolist() if self.n > 1 else [0] * lows.size
            conds = self._column(edges, other)
            part = dict.fromkeys(home, 0)
            p_other = 1.0
            for a, i_a in enumerate(np.unravel_index(j, (self.n,) * (self.m - 1)) if self.m > 1 else ()):
                p_other = p_other * float(probs_1d[i_a]) if a else float(probs_1d[i_a])
            for c, (p, x, i) in enumerate(zip(probs.tolist(), reps.tolist(), home)):
                o = own[i * rest + j]
                if home.count(i) == 1:
                    label = o.label
                else:
                    label, part[i] = f"{o.label} part{part[i]}", part[i] + 1
                m0 = _inside(x, float(self.origin[0]), float(lows[c]), float(highs[c]))
                mean = np.array([m0, *o.belief.mean[1:].tolist()])
                post = GaussianBelief._trusted(mean, first.cov, self._decimals)
                out.append(Outcome(p * p_other, post, pose, label, conds[c]))
        return out


def _inside(x: float, origin: float, lo: float, hi: float) -> float:
    """``x - origin``, moved by the last bits it needs so that ``origin + result`` lies in ``[lo, hi)``
    (a cell's conditional mean may round onto its upper end: a cell [1 - 1e-9, 1) had mean 1.0)."""
    est = min(max(x, lo), float(np.nextafter(hi, -np.inf)))
    for _ in range(8):
        v = origin + (est - origin)
        if v >= hi:
            est = float(np.nextafter(est, -np.inf))
        elif v < lo:
            est = float(np.nextafter(est, np.inf))
        else:
            break
    return est - origin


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


def scalar_posteriors(mu: Any, var: Any, r: Any, std: Any) -> tuple[np.ndarray, np.ndarray]:
    """Kalman posteriors of a scalar look ``z = w + v``, ``v ~ N(0, r)``, at standardized measurements.

    The measurement of bin ``k`` is ``z_k = mu + sqrt(var + r) std_k``; the
    posteriors are those of filterpy's update as
    :meth:`~beliefplan.GaussianBelief.update_batch` applies it (gain
    ``var (var + r)^-1``, Joseph-form variance, the other bins shifted by
    ``(z_k - z_0) var_+ / r``), in the same floating-point operations, so equal
    to the bit (eq. 2 for normals).  Arrays broadcast; ``std`` is the last
    axis of the means.

    Parameters
    ----------
    mu, var : float or ndarray
        The prior belief ``N(mu, var)`` (arrays of beliefs broadcast).
    r : float or ndarray
        The noise variance (an array of looks broadcasts).
    std : ndarray (n,)
        The standardized measurements (the bins' representatives).

    Returns
    -------
    means : ndarray (..., n)
    post_var : ndarray (...)
        The posterior variance, the same for every bin.

    Examples
    --------
    >>> means, post = scalar_posteriors(1.0, 0.04, 0.04, np.array([-1.0, 1.0]))
    >>> [round(m, 12) for m in means.tolist()], round(float(post), 12)
    ([0.858578643763, 1.141421356237], 0.02)
    """
    mu, var, r = np.asarray(mu, dtype=float), np.asarray(var, dtype=float), np.asarray(r, dtype=float)
    zs = mu[..., None] + np.sqrt(var + r)[..., None] * std
    gain = var * (1.0 / (var + r))
    z0 = zs[..., 0]
    first = mu + gain * (z0 - mu)
    post = ((1.0 - gain) * var) * (1.0 - gain) + (gain * r) * gain
    means = first[..., None] + (zs - z0[..., None]) * (post * (1.0 / r))[..., None]
    return means, post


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
    axes : sequence of str, optional
        Bin along every principal axis of the innovation's covariance instead:
        ``bins`` per axis, ``bins**m`` outcomes (:class:`AxesBins`), the names
        those of the state's coordinates.  For a direct measurement (``H`` the
        identity) of an ``m``-vector; ``threshold`` and ``direction`` do not apply.
    origin : array_like (m,), optional
        With ``axes``: the point the state is measured from (the look's
        viewpoint, for a belief over the offset from it); a measurement is
        ``z = origin + x + v``, and conditions and readings are on the scale
        of ``origin +`` the posterior mean.  Zero when not given.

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
        label: Callable[[int, Any], str] | None = None,
        unit: str = "",
        axes: Sequence[str] | None = None,
        origin: Any = None,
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
        self.axes = None if axes is None else self._check_axes(axes, threshold, direction)
        self.name = name if self.axes is None else self.axes[0]
        self.unit = unit
        self.origin = None
        if self.axes is not None:
            try:
                o = (np.zeros(self.R.shape[0]) if origin is None
                     else np.atleast_1d(np.asarray(origin, dtype=float)))
            except (TypeError, ValueError):
                o = np.full(1, np.nan)
            if o.shape != (self.R.shape[0],) or not np.all(np.isfinite(o)):
                raise InvalidProblem(f"origin must be {self.R.shape[0]} finite numbers, got {origin!r}")
            self.origin = o
        elif origin is not None:
            raise InvalidProblem("origin is for a look binned along its axes (axes=...)")
        self.label: Callable[[int, Any], str] = label if label is not None else (
            _default_label(name) if self.axes is None else _axes_label)
        # standard bins: the representatives of a N(0, 1) (conditional means) and the edges
        self._cond, self._std_edges = _standard_bins(self.bins)
        self._cache: dict[Hashable, MeasurementBins | AxesBins] = {}
        # along axes: the standard bins of the m-vector, row-major, and their probabilities
        self._grid = None if self.axes is None else _axes_grid(self.bins, len(self.axes))
        #: A scalar look of a scalar state: the fast path (:func:`scalar_posteriors`) applies.
        self.scalar = (self.R.shape == (1, 1) and self.H is None
                       and (self.direction is None or self.direction.tolist() == [1.0]))

    def _check_axes(self, axes: Any, threshold: Any, direction: Any) -> tuple[str, ...]:
        names = tuple(axes) if isinstance(axes, (list, tuple)) else None
        m = self.R.shape[0]
        if names is None or len(names) != m or not all(isinstance(n, str) and n for n in names) \
                or len(set(names)) != m:
            raise InvalidProblem(f"axes must be {m} distinct names, one per coordinate, got {axes!r}")
        if self.H is not None or threshold is not None or direction is not None:
            raise InvalidProblem("a look binned along its axes measures the state directly: "
                                 "no H, threshold or direction")
        return names

    def _direction(self, dim: int) -> np.ndarray:
        if self.direction is None:
            if dim != 1:
                raise InvalidBelief(f"a measurement of a {dim}-vector needs a direction c (y = c . x)")
            return np.ones(1)
        if self.direction.shape != (dim,) or not np.all(np.isfinite(self.direction)):
            raise InvalidBelief(f"direction must be {dim} finite numbers, got {self.direction.tolist()!r}")
        return self.direction

    def predict(self, belief: GaussianBelief, cuts: Any = None) -> MeasurementBins | AxesBins:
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
            hit = (self._predict(belief) if self.axes is None
                   else self._predict_axes(belief.mean, belief.cov, belief.key_decimals))
            self._cache[belief] = hit
        if cuts is None:
            return hit
        if isinstance(hit, AxesBins):
            raise InvalidProblem("a look binned along its axes is cut by outcomes_cut(belief, pose, cuts), "
                                 "per cell of its other axes")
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
                    std: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The Kalman posteriors whose mean of ``y`` is ``centre + spread * std``: means, covariance, z."""
        H, S, a, mu = g.H, g.S, g.a, belief.mean
        if self.scalar and belief.dim == 1:  # filterpy's arithmetic on numbers: the same bits
            means, post = scalar_posteriors(mu[0], belief.cov[0, 0], self.R[0, 0], std)
            zs = mu[0] + np.sqrt(belief.cov[0, 0] + self.R[0, 0]) * std
            return means[:, None], np.array([[float(post)]]), zs[:, None]
        spread = np.sqrt(g.moved_var)
        if H.shape[0] == 1:  # a scalar measurement: z_k = H mu +- sqrt(S) s_k (filterpy's arithmetic)
            zs = (H @ mu)[None, :] + np.sign(a[0]) * np.sqrt(S[0, 0]) * std[:, None]
        else:
            zs = (H @ mu)[None, :] + np.outer(std, S @ a / spread if spread > 0 else np.zeros_like(a))
        posts, _ = belief.update_batch(zs, self.R, H)
        return np.array([p.mean for p in posts]), posts[0].cov, zs

    def _predict(self, belief: GaussianBelief) -> MeasurementBins:
        if self.scalar and belief.dim == 1:
            return self._predict_scalar(belief)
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
        means, cov, zs = self._posteriors(belief, g, std)
        values = centre + spread * std
        edges = centre + spread * self._std_edges if n > 1 else np.zeros(0)
        return MeasurementBins(
            probabilities=np.full(n, 1.0 / n),
            means=means,
            cov=cov,
            values=values,
            edges=edges,
            measurements=zs,
            labels=tuple(self.label(k, float(v)) for k, v in enumerate(values)),
            conditions=self._conditions(edges),
            _gain=g.a,
            _offset=centre - float(g.a @ (g.H @ belief.mean)),
            _decimals=belief.key_decimals,
        )

    def _predict_scalar(self, belief: GaussianBelief) -> MeasurementBins:
        """:meth:`_predict` for a scalar look of a scalar state, on numbers: the same bits.

        Each number is computed by the operations that :meth:`_geometry`
        (``S = H P H^T + R``, ``K = P H^T S^-1``, ``a = K^T c``) and
        :meth:`_posteriors` apply to 1 x 1 matrices.
        """
        mu, var, r = float(belief.mean[0]), float(belief.cov[0, 0]), float(self.R[0, 0])
        s = var + r
        a = var * (1.0 / s)
        moved = (a * s) * a
        if not moved > _INFORMATIVE * var:
            std = np.zeros(1)
        elif self.threshold is None:
            std = self._cond
        else:
            post_sd = math.sqrt(max(var - moved, 0.0))
            reps = discretize_fused_mean(mu, math.sqrt(var), post_sd, self.bins, threshold=self.threshold)[1]
            std = (np.asarray(reps, dtype=float) - mu) / math.sqrt(moved)
        n = std.size
        spread = math.sqrt(moved)
        # scalar_posteriors on numbers (the same operations, so the same bits)
        zs = mu + math.sqrt(s) * std
        z0 = float(zs[0])
        first = mu + a * (z0 - mu)
        post = ((1.0 - a) * var) * (1.0 - a) + (a * r) * a
        means = first + (zs - z0) * (post * (1.0 / r))
        values = mu + spread * std
        edges = mu + spread * self._std_edges if n > 1 else np.zeros(0)
        return MeasurementBins(
            probabilities=np.full(n, 1.0 / n),
            means=means[:, None],
            cov=np.array([[post]]),
            values=values,
            edges=edges,
            measurements=zs[:, None],
            labels=tuple(self.label(k, v) for k, v in enumerate(values.tolist())),
            conditions=self._conditions(edges),
            _gain=np.array([a]),
            _offset=mu - a * mu,
            _decimals=belief.key_decimals,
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
        means, cov, zs = self._posteriors(belief, g, std)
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
            means=means,
            cov=cov,
            values=values,
            edges=points,
            measurements=zs,
            labels=tuple(labels),
            conditions=self._conditions(points),
            _gain=own._gain,
            _offset=own._offset,
            _decimals=belief.key_decimals,
        )

    def outcomes(self, belief: GaussianBelief, pose: Hashable, cuts: Any = None) -> Sequence[Outcome]:
        """:meth:`predict` (cut at ``cuts``, if given) as the planner's outcomes, every one at ``pose``."""
        return self.predict(belief, cuts).outcomes(pose)

    def outcomes_cut(self, belief: GaussianBelief, pose: Hashable,
                     cuts: Mapping[Any, Sequence[float]]) -> list[Outcome] | None:
        """The outcomes with their intervals also cut where ``cuts`` says (:meth:`SensorModel.outcomes_cut`).

        ``cuts`` maps an outcome's discrete part (:attr:`Condition.discrete`)
        to points of its main variable.  One variable: the points of
        ``Condition.interval(name).discrete`` (:meth:`predict` with ``cuts``);
        along axes: per cell of the other axes (:meth:`AxesBins.cut`).  Keys
        that name nothing of this look are ignored.
        """
        bins = self.predict(belief)
        if isinstance(bins, AxesBins):
            return bins.cut(cuts, pose)
        points = cuts.get(Condition.interval(self.name).discrete, ())
        return list(self.outcomes(belief, pose, cuts=points if len(points) else None))

    def predict_moments(self, mean: Any, cov: Any, *, key_decimals: int = 9) -> MeasurementBins | AxesBins:
        """:meth:`predict` at the prior ``N(mean, cov)``, given by its moments and not kept.

        For a sensor that keeps its predictions itself (light-dark's, shared
        by every belief with one covariance): no belief is built for the
        prior, and nothing is cached here.  ``mean`` and ``cov`` must be a
        valid normal's, as those of a :class:`~beliefplan.GaussianBelief`
        are; the outcomes' posterior covariance is validated when their
        beliefs are made.
        """
        mu, c = np.asarray(mean, dtype=float), np.asarray(cov, dtype=float)
        if self.axes is not None:
            return self._predict_axes(mu, c, key_decimals)
        return self._predict(GaussianBelief._trusted(mu, c, key_decimals))

    def _predict_axes(self, mean: np.ndarray, P: np.ndarray, decimals: int) -> AxesBins:
        """Every bin along every principal axis of ``S = P + R`` at once, by one vectorized Kalman update.

        With :math:`K = P S^{-1}` the posterior of bin ``(i, j, ...)`` is
        :math:`N(\\mu + K \\bar\\nu, (I - K) P (I - K)^T + K R K^T)` (the Joseph form
        that filterpy uses), :math:`\\bar\\nu` the innovation's conditional mean
        in the bin along the principal axes of ``S`` (eq. 2 for normals).
        """
        m = self.R.shape[0]
        if mean.shape != (m,) or P.shape != (m, m):
            raise InvalidBelief(f"the look measures {m} coordinates, the belief has {mean.size}")
        R = self.R
        lam, u = np.linalg.eigh(P + R)
        sq = np.sqrt(np.maximum(lam, 0.0))
        k = P @ np.linalg.inv(P + R)
        i_k = np.eye(m) - k
        post = i_k @ P @ i_k.T + k @ R @ k.T
        post = (post + post.T) / 2.0
        assert self._grid is not None
        grid, probs = self._grid
        means = ((grid * sq) @ u.T) @ k.T
        if mean.any():  # (a zero prior mean, a look from the believed pose, adds nothing)
            means = mean + means
        kl = k.tolist()
        aligned = np.array_equal(u, np.eye(m)) and all(kl[i][j] == 0.0 for i in range(m) for j in range(m)
                                                      if i != j)
        return AxesBins(look=self, probabilities=probs, means=means, cov=post, prior_mean=mean,
                        gain=k, axes_u=u, axes_sd=sq, spread=np.diag(k) * sq if aligned else None,
                        decimals=decimals)

    def classify(self, belief: GaussianBelief, z: Any) -> int:
        """Index of the outcome of a look at ``belief`` that the real measurement ``z`` falls in."""
        return self.predict(belief).classify(z)

    def reading(self, belief: GaussianBelief, z: Any) -> Reading:
        """The :class:`~beliefplan.Reading` of the real measurement ``z`` of a look at ``belief``.

        Its value is :math:`y` of the posterior (:meth:`MeasurementBins.value_of`),
        the scale of the outcomes' intervals.
        """
        return self.predict(belief).reading(z)


def _pose_after(pose: Pose, action: Action) -> Pose:
    """Where ``action`` leaves the agent: its target, or where it is for an action without one."""
    return pose if action.target is None else action.target


class LinearGaussianSensor(SensorModel):
    """A :class:`~beliefplan.SensorModel` whose look from each viewpoint is a linear-Gaussian measurement.

    The action's :attr:`~beliefplan.Action.target` names the viewpoint; the
    look's prior is :meth:`predicted_belief` (the belief itself in the
    paper's static world, where only the pose changes).  It gives every
    method of the sensor contract: the outcomes (eq. 1-2, in bins), their
    cuts at further points (:meth:`outcomes_cut`), the reading of a real
    measurement (:meth:`reading`) and, for a static world's simulation, a
    sampled one (:meth:`sample_reading`).

    Parameters
    ----------
    looks : mapping or callable
        The look from each viewpoint: a mapping ``target -> LinearGaussianMeasurement``,
        or a function of the target that makes it (called once per target).

    Examples
    --------
    >>> from beliefplan import Action, GaussianBelief
    >>> eye = LinearGaussianSensor(lambda d: LinearGaussianMeasurement((0.1 + 0.03 * d) ** 2, bins=3,
    ...                                                                name="w", unit="m"))
    >>> outs = eye.outcomes(GaussianBelief([0.95], [[0.0225]]), 4.0, Action("look@1", target=1.0))
    >>> len(outs), outs[0].pose, outs[0].condition.text()
    (3, 1.0, 'w < 0.9012 m')
    >>> eye.reading(None, 4.0, Action("look@1", target=1.0), 0.97)   # a value on the outcomes' scale
    Reading(name=None, value=0.97, label=None, values=())
    """

    def __init__(self, looks: Mapping[Hashable, LinearGaussianMeasurement]
                 | Callable[[Hashable], LinearGaussianMeasurement]) -> None:
        if isinstance(looks, Mapping):
            bad = [k for k, v in looks.items() if not isinstance(v, LinearGaussianMeasurement)]
            if bad:
                raise InvalidProblem(f"the look of viewpoint {bad[0]!r} must be a LinearGaussianMeasurement, "
                                     f"got {looks[bad[0]]!r}")
            self._looks: dict[Hashable, LinearGaussianMeasurement] = dict(looks)
            self._make: Callable[[Hashable], LinearGaussianMeasurement] | None = None
        elif callable(looks):
            self._looks, self._make = {}, looks
        else:
            raise InvalidProblem(f"looks must be a mapping or a function of the viewpoint, got {looks!r}")

    def look(self, target: Hashable) -> LinearGaussianMeasurement:
        """The look from viewpoint ``target``.

        Raises
        ------
        InvalidProblem
            If the sensor has no look from there.
        """
        found = self._looks.get(target)
        if found is None:
            if self._make is None:
                raise InvalidProblem(f"no look from viewpoint {target!r}; the sensor looks from "
                                     f"{sorted(map(repr, self._looks))[:8]}")
            found = self._make(target)
            if not isinstance(found, LinearGaussianMeasurement):
                raise InvalidProblem(f"the look of viewpoint {target!r} must be a LinearGaussianMeasurement, "
                                     f"got {found!r}")
            self._looks[target] = found
        return found

    def _prior(self, belief: Belief, pose: Pose, action: Action) -> GaussianBelief:
        prior = self.predicted_belief(belief, pose, action)
        if not isinstance(prior, GaussianBelief):
            raise InvalidBelief(f"{type(self).__name__} needs a GaussianBelief, got {type(prior).__name__}")
        return prior

    def predict(self, belief: Belief, pose: Pose, action: Action) -> MeasurementBins | AxesBins:
        """The bins of the look ``action`` makes: its measurement's prediction at :meth:`predicted_belief`.

        Every other method reads the look through this one, so a sensor that
        keeps its predictions otherwise (light-dark's, shared by all the beliefs
        with one covariance) overrides only it.
        """
        return self.look(action.target).predict(self._prior(belief, pose, action))

    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """The look's bins at its viewpoint (:meth:`LinearGaussianMeasurement.outcomes`)."""
        return self.predict(belief, pose, action).outcomes(_pose_after(pose, action))

    def outcomes_cut(self, belief: Belief, pose: Pose, action: Action,
                     cuts: dict[Any, tuple[float, ...]]) -> Sequence[Outcome] | None:
        """The look's bins also cut where ``cuts`` says (:meth:`LinearGaussianMeasurement.outcomes_cut`).

        One variable: the points of ``Condition.interval(look.name).discrete``;
        along axes, per cell of the other axes.  Keys of other variables are
        ignored, and without points for this look the outcomes are
        :meth:`outcomes` themselves.  Exact for every cut.
        """
        look = self.look(action.target)
        bins = self.predict(belief, pose, action)
        if isinstance(bins, AxesBins):
            return bins.cut(cuts, _pose_after(pose, action))
        return look.outcomes_cut(self._prior(belief, pose, action), _pose_after(pose, action), cuts)

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """A real measurement as a :class:`~beliefplan.Reading`.

        A sequence (or array) of the look's ``m`` numbers is a raw measurement
        ``z``, read at the plan's belief (:meth:`LinearGaussianMeasurement.reading`);
        anything else (a :class:`~beliefplan.Reading`, a number on the
        outcomes' scale, a name) is read by
        :func:`beliefplan.conditions.as_reading`.

        Raises
        ------
        InvalidProblem
            For a raw measurement at a node without a belief (a plan read from JSON).
        """
        look = self.look(action.target)
        m = measurement
        raw = (isinstance(m, (list, tuple, np.ndarray)) and np.ndim(m) == 1 and len(m) == look.R.shape[0]
               and all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool) for v in m))
        if not raw:
            return super().reading(belief, pose, action, m)
        z = np.asarray(m, dtype=float)
        if belief is None:
            raise InvalidProblem(f"the raw measurement {list(m)!r} of {action.name} needs the plan's belief "
                                 f"(a plan read from JSON has none); pass Reading(value=<{look.name}>) "
                                 "instead")
        if not np.all(np.isfinite(z)):
            raise InvalidProblem(f"a measurement of {action.name} must be {z.size} finite numbers, "
                                 f"got {list(m)!r}")
        return self.predict(belief, pose, action).reading(z)

    def sample_reading(self, world: Any, belief: Belief, pose: Pose, action: Action,
                       rng: np.random.Generator) -> Reading:
        """Measure the true state ``world`` (a vector) from the action's viewpoint: ``z = H world + v``.

        ``v`` is drawn from ``rng`` (``rng.normal`` with the noise's standard
        deviation for a scalar look), and ``z`` read as :meth:`reading` reads it.
        """
        look = self.look(action.target)
        x = np.atleast_1d(np.asarray(world, dtype=float))
        clean = x if look.H is None else look.H @ x
        if look.origin is not None:
            clean = look.origin + clean
        if look.R.shape == (1, 1):
            z = clean + rng.normal(0.0, math.sqrt(look.R[0, 0]))
        else:
            z = clean + rng.multivariate_normal(np.zeros(look.R.shape[0]), look.R)
        return self.predict(belief, pose, action).reading(z)
