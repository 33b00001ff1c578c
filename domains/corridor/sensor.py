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
arithmetic over arrays of beliefs and viewpoints anyway.

Each outcome's :class:`~beliefplan.Condition` is its bin of the posterior mean
of the width, ``w`` in metres (:meth:`WidthSensor.conditions`): the scale of
the core sensor part's conditions, and the one a real measurement is read on
(:meth:`WidthSensor.reading`, the Kalman mean after it), which is what a
plan's executor matches.  :meth:`WidthSensor.look` is the core's
:class:`beliefplan.LinearGaussianMeasurement` of one viewpoint, which
:meth:`Corridor.outcomes_cut <domains.corridor.problem.Corridor.outcomes_cut>`
uses to cut the bins at further points.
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
    LinearGaussianMeasurement,
    Outcome,
    Reading,
    SensorModel,
    bin_index,
    discretize_normal,
    normal_bin_edges,
)

__all__ = ["WidthSensor", "WIDTH", "UNIT"]

#: The measured variable of a look's outcomes: the gap's width (its posterior mean after the look).
WIDTH = "w"
#: Its unit.
UNIT = "m"


def _label(k: int, mean: float) -> str:
    return f"bin{k} w~{mean:.4f}"  # that of beliefplan.LinearGaussianMeasurement(name="w")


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
        self.bins = bins
        self.bin_probs, self.bin_means = discretize_normal(0.0, 1.0, bins)  # standard bins
        self.inner_edges = normal_bin_edges(bins)[1:-1]
        self._looks: dict[float, LinearGaussianMeasurement] = {}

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

    def noise_variance(self, x: float) -> float:
        """The noise variance of a look from ``x`` (the grid's, computed once, or ``noise_sd(x)**2``)."""
        i = self.index.get(x)
        return self.noise_sd(float(x)) ** 2 if i is None else float(self.noise_var[i])

    @staticmethod
    def gain(var: float, r: float) -> float:
        """How far the posterior mean moves per unit of innovation: ``var / (var + r)``."""
        return var * (1.0 / (var + r))

    def edges(self, mu: float, var: float, r: float) -> np.ndarray:
        """Inner bin edges on the scale of the posterior mean of ``w`` (metres).

        The posterior mean is ``mu + gain (z - mu)`` with ``z ~ N(mu, var + r)``,
        so the bins of the standardized ``z`` map to ``mu + spread * e`` with
        ``spread = gain sqrt(var + r)``, computed as
        :class:`beliefplan.LinearGaussianMeasurement` does.
        """
        a = self.gain(var, r)
        return mu + math.sqrt(a * (var + r) * a) * self.inner_edges

    def conditions(self, mu: float, var: float, r: float) -> list[Condition]:
        """Each bin's condition: ``lo <= w < hi`` (metres) on the posterior mean of the width."""
        ends = (-math.inf, *self.edges(mu, var, r).tolist(), math.inf)
        return [Condition.interval(WIDTH, ends[k], ends[k + 1], unit=UNIT) for k in range(len(ends) - 1)]

    def outcomes(self, belief: Belief, pose: Any, action: Action) -> Sequence[Outcome]:
        """The look's ``bins`` outcomes at its viewpoint, each with its bin of ``w`` as condition."""
        assert isinstance(belief, GaussianBelief)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        x = action.target
        assert isinstance(x, (int, float))
        r = self.noise_variance(x)
        means, post_var = self.posterior(np.float64(mu), np.float64(var), np.float64(r))
        cov = np.array([[float(post_var)]])
        decimals = belief.key_decimals
        return [
            Outcome(p, GaussianBelief._trusted(m, cov, decimals), action.target, _label(k, m), cond)
            for k, (p, m, cond) in enumerate(zip(self.bin_probs.tolist(), means.tolist(),
                                                 self.conditions(mu, var, r)))
        ]

    def classify(self, belief: Belief, x: float, z: float) -> int:
        """The bin of a real measurement ``z`` taken at ``x``: that of the standardized predictive."""
        assert isinstance(belief, GaussianBelief)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        sd = math.sqrt(var + self.noise_sd(x) ** 2)
        return int(bin_index(self.inner_edges, (z - mu) / sd))

    def reading(self, belief: Belief, x: float, z: float) -> Reading:
        """The :class:`~beliefplan.Reading` of a real measurement ``z`` taken at ``x``.

        Its value is the Kalman posterior mean of ``w`` after ``z`` (metres),
        the scale of the outcomes' conditions; its label is that of the bin
        the value falls in.
        """
        assert isinstance(belief, GaussianBelief)
        mu, var = float(belief.mean[0]), float(belief.cov[0, 0])
        r = self.noise_variance(x)
        value = mu + self.gain(var, r) * (float(z) - mu)
        k = int(bin_index(self.edges(mu, var, r), value))
        means, _ = self.posterior(np.float64(mu), np.float64(var), np.float64(r))
        return Reading(value=value, label=_label(k, float(means[k])))

    def look(self, x: float) -> LinearGaussianMeasurement:
        """The core's sensor part for a look from ``x``: conditional-mean bins of ``w`` (m), one per ``x``."""
        look = self._looks.get(x)
        if look is None:
            look = self._looks[x] = LinearGaussianMeasurement(self.noise_variance(x), bins=self.bins,
                                                              name=WIDTH, unit=UNIT)
        return look
