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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from beliefplan import (
    Action,
    Belief,
    GaussianBelief,
    GaussianLikelihood,
    Outcome,
    SensorModel,
    bin_index,
    discretize_normal,
    normal_bin_edges,
)

__all__ = ["CACHE_LIMIT", "Look", "PositionSensor"]

#: Entries a cache of the domain (looks, bounds, nodes, routes) holds before it is cleared.
CACHE_LIMIT = 200_000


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

    __slots__ = ("target", "cov", "means", "tails", "_sensor", "_decimals", "_outcomes")

    def __init__(self, sensor: PositionSensor, target: Any, cov: np.ndarray, means: np.ndarray,
                 decimals: int) -> None:
        self.target, self.cov, self.means = target, cov, means
        self.tails: dict[int, float] = {}
        self._sensor, self._decimals = sensor, decimals
        self._outcomes: list[Outcome] | None = None

    @property
    def outcomes(self) -> list[Outcome]:
        if self._outcomes is None:
            s = self._sensor
            cov = GaussianBelief(np.zeros(2), self.cov).cov  # validated once per look
            self._outcomes = [
                Outcome(p, GaussianBelief._trusted(m, cov, self._decimals), self.target, label)
                for p, m, label in zip(s.bin_probs, self.means, s.bin_labels)
            ]
        return self._outcomes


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
        return Look(self, target, post, means, belief.key_decimals)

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
