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

:meth:`LinearGaussianMeasurement.classify` maps a real measurement to the
outcome it falls in, which is what a simulator or a robot needs to follow a
plan.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .beliefs import GaussianBelief, discretize_fused_mean, discretize_normal
from .beliefs._checks import as_array, check_covariance
from .beliefs.discretize import normal_bin_edges
from .errors import InvalidBelief
from .interfaces import Outcome
from .validation import check_number

__all__ = ["LinearGaussianMeasurement", "MeasurementBins", "bin_index"]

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
        ``1/n`` each (one outcome of probability 1 when the look is uninformative).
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
    """

    probabilities: np.ndarray
    beliefs: tuple[GaussianBelief, ...]
    values: np.ndarray
    edges: np.ndarray
    measurements: np.ndarray
    labels: tuple[str, ...]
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

    def outcomes(self, pose: Hashable) -> list[Outcome]:
        """The planner's :class:`~beliefplan.Outcome` list, every outcome at ``pose``."""
        return [Outcome(float(p), b, pose, lab)
                for p, b, lab in zip(self.probabilities.tolist(), self.beliefs, self.labels)]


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
        Name of :math:`y` in the default labels (``"bin2 w~0.9731"``).
    label : callable, optional
        ``label(k, value) -> str`` for outcome ``k`` with representative ``value``.

    Examples
    --------
    >>> from beliefplan import GaussianBelief
    >>> look = LinearGaussianMeasurement(0.04, bins=4, threshold=0.9, name="w")
    >>> bins = look.predict(GaussianBelief([1.0], [[0.0225]]))
    >>> bins.probabilities.tolist(), len(bins.beliefs)
    ([0.25, 0.25, 0.25, 0.25], 4)
    >>> bins.classify([0.7]), bins.classify([1.3])
    (0, 3)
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
    ) -> None:
        self.bins = check_number("bins", bins, ge=1, integer=True)
        self.threshold = None if threshold is None else check_number("threshold", threshold)
        # R is validated once here; H, whose width is the state's, at each prediction
        r = np.atleast_2d(as_array("R", R))
        self.R = check_covariance("R", r, r.shape[0])
        self.H = None if H is None else np.atleast_2d(as_array("H", H))
        self.direction = None if direction is None else np.atleast_1d(np.asarray(direction, dtype=float))
        self.name = name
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

    def predict(self, belief: GaussianBelief) -> MeasurementBins:
        """The outcomes of a look at ``belief``: probabilities, posteriors and bins.

        Results are kept per belief (beliefs are immutable), so a simulator
        that classifies many measurements at one plan node predicts once.
        """
        if not isinstance(belief, GaussianBelief):
            raise InvalidBelief(
                f"LinearGaussianMeasurement needs a GaussianBelief, got {type(belief).__name__}")
        hit = self._cache.get(belief)
        if hit is None:
            if len(self._cache) >= _CACHE_LIMIT:
                self._cache.clear()
            hit = self._cache[belief] = self._predict(belief)
        return hit

    def _predict(self, belief: GaussianBelief) -> MeasurementBins:
        c = self._direction(belief.dim)
        mu = belief.mean
        R = self.R
        H = np.eye(belief.dim) if self.H is None else self.H
        if H.shape != (R.shape[0], belief.dim):
            raise InvalidBelief(f"H must have shape ({R.shape[0]}, {belief.dim}), got {H.shape}")
        S = H @ belief.cov @ H.T + R  # covariance of the predicted measurement
        K = belief.cov @ H.T @ np.linalg.inv(S)
        a = K.T @ c  # y of the posterior moves by a . (z - H mu)
        prior_var = float(c @ belief.cov @ c)
        moved_var = float(a @ S @ a)  # c (Sigma - Sigma_1) c: what the look removes along c
        centre = float(c @ mu)
        if moved_var <= _INFORMATIVE * prior_var:
            std = np.zeros(1)  # one outcome: the measurement that leaves y where it is
        elif self.threshold is None:
            std = self._cond
        else:
            post_sd = np.sqrt(max(prior_var - moved_var, 0.0))
            reps = discretize_fused_mean(centre, np.sqrt(prior_var), post_sd, self.bins,
                                         threshold=self.threshold)[1]
            std = (np.asarray(reps, dtype=float) - centre) / np.sqrt(moved_var)
        n = std.size
        spread = np.sqrt(moved_var)
        if H.shape[0] == 1:  # a scalar measurement: z_k = H mu +- sqrt(S) s_k (filterpy's arithmetic)
            zs = (H @ mu)[None, :] + np.sign(a[0]) * np.sqrt(S[0, 0]) * std[:, None]
        else:
            zs = (H @ mu)[None, :] + np.outer(std, S @ a / spread if spread > 0 else np.zeros_like(a))
        posts, _ = belief.update_batch(zs, R, H)
        values = centre + spread * std
        edges = centre + spread * self._std_edges if n > 1 else np.zeros(0)
        return MeasurementBins(
            probabilities=np.full(n, 1.0 / n),
            beliefs=tuple(posts),
            values=values,
            edges=edges,
            measurements=zs,
            labels=tuple(self.label(k, float(v)) for k, v in enumerate(values)),
            _gain=a,
            _offset=centre - float(a @ (H @ mu)),
        )

    def outcomes(self, belief: GaussianBelief, pose: Hashable) -> Sequence[Outcome]:
        """:meth:`predict` as the planner's outcomes, every one at ``pose``."""
        return self.predict(belief).outcomes(pose)

    def classify(self, belief: GaussianBelief, z: Any) -> int:
        """Index of the outcome of a look at ``belief`` that the real measurement ``z`` falls in."""
        return self.predict(belief).classify(z)
