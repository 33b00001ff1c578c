"""The corridor's width sensor: a look's outcomes by one array Kalman update.

A look from ``x`` measures the gap's width ``w`` with a noise of standard
deviation ``noise_sd(x)``.  The predicted measurement ``N(mu, var + r)`` is
discretized into ``bins`` equally probable outcomes at their conditional means
(:func:`beliefplan.discretize_normal`), and each is fused by the Kalman update
(eq. 2 for normals).  These are the outcomes of the core's
:class:`beliefplan.LinearGaussianMeasurement` with ``threshold=None``
(conditional-mean bins), equal to the bit, but computed here by one array
update (:meth:`WidthSensor.posterior`): that is 5x faster per look, does not
import filterpy, and the bounds (:mod:`domains.corridor.bounds`) need the same
arithmetic over arrays of beliefs and viewpoints anyway.  In simulation a real
measurement falls in its bin by :func:`beliefplan.bin_index`
(:meth:`WidthSensor.classify`).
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
    Outcome,
    SensorModel,
    bin_index,
    discretize_normal,
    normal_bin_edges,
)

__all__ = ["WidthSensor"]


class WidthSensor(SensorModel):
    """Discretized width measurement and Kalman fusion, one vectorized update per look.

    Parameters
    ----------
    viewpoints : sequence of float
        The grid of viewpoints; their noise variances are computed once.
    noise_sd : callable
        ``noise_sd(x)``, the standard deviation of a measurement taken at ``x``.
    bins : int
        Outcomes per look.

    Attributes
    ----------
    index : dict
        The position of each viewpoint in the grid.
    noise_var : ndarray, shape (V,)
        The noise variance ``noise_sd(v)**2`` of each viewpoint.
    bin_probs, bin_means : ndarray, shape (bins,)
        The standard normal's bins: their probabilities and conditional means.
    inner_edges : ndarray, shape (bins - 1,)
        The inner edges of those bins, for :meth:`classify`.
    """

    def __init__(self, viewpoints: Sequence[float], noise_sd: Callable[[float], float], bins: int) -> None:
        self.noise_sd = noise_sd
        self.index = {v: i for i, v in enumerate(viewpoints)}
        self.noise_var = np.array([noise_sd(v) ** 2 for v in viewpoints])
        self.bin_probs, self.bin_means = discretize_normal(0.0, 1.0, bins)  # standard bins
        self.inner_edges = normal_bin_edges(bins)[1:-1]

    def posterior(self, mu: Any, var: Any, r: Any) -> tuple[np.ndarray, np.ndarray]:
        """Bin means and variance of the Kalman posteriors of a look with noise variance ``r``.

        Arrays broadcast; the bins are the last axis of the means.  The
        operations are those of :func:`beliefplan.discretize_normal` and of
        filterpy's update as :meth:`GaussianBelief.update_batch` applies it
        (gain ``P (P + R)^-1``, Joseph-form covariance, the other bins shifted
        by ``(z - z_0) P+ R^-1``), so the values are the same to the last bit
        as those of :meth:`beliefplan.LinearGaussianMeasurement.predict` with
        ``threshold=None``.
        """
        zs = mu[..., None] + np.sqrt(var + r)[..., None] * self.bin_means
        gain = var * (1.0 / (var + r))
        z0 = zs[..., 0]
        first = mu + gain * (z0 - mu)
        post = ((1.0 - gain) * var) * (1.0 - gain) + (gain * r) * gain
        means = first[..., None] + (zs - z0[..., None]) * (post * (1.0 / r))[..., None]
        return means, post

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> Sequence[Outcome]:
        assert isinstance(belief, GaussianBelief)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        i = self.index.get(action.target)
        r = self.noise_sd(float(action.target)) ** 2 if i is None else float(self.noise_var[i])
        means, post_var = self.posterior(np.float64(mu), np.float64(var), np.float64(r))
        cov = np.array([[float(post_var)]])
        decimals = belief.key_decimals
        return [
            Outcome(p, GaussianBelief._trusted(m, cov, decimals), action.target, f"bin{k} w~{m:.4f}")
            for k, (p, m) in enumerate(zip(self.bin_probs.tolist(), means.tolist()))
        ]

    def classify(self, belief: Belief, x: float, z: float) -> int:
        """The bin of a real measurement ``z`` taken at ``x``: that of the standardized predictive."""
        assert isinstance(belief, GaussianBelief)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        sd = math.sqrt(var + self.noise_sd(x) ** 2)
        return int(bin_index(self.inner_edges, (z - mu) / sd))
