"""The gap between the two corners as a normal that keeps Fig. 2's question exact (eq. 4).

Eq. 4 gives the distance :math:`d = \\|x_R - x_L\\|` between two normal corners.
Linearized at the means (:func:`sensors.stereo.distance_distribution_linear`),
:math:`d` is normal with mean :math:`\\|\\mu_R - \\mu_L\\|`.  The norm is convex,
though: the spread of :math:`x_R - x_L` across the line between the corners
only lengthens it, so the true :math:`d` is skewed to the right and
:math:`P(d \\ge W)` is larger than the linearized normal says.  For the
default first look's L1-R1 (the combination whose gap is about the robot's
width) the linearized :math:`P(d \\ge W)` is 0.486, while worlds sampled from
the same corner normals pass with probability 0.498.

The planner's machinery (the bins that keep :math:`P(d \\ge W)` a martingale,
:func:`beliefplan.discretize_fused_mean`, and the bounds) needs a normal
:math:`d`, and Fig. 2 needs only :math:`P(d \\ge W)`.  So the gap is given
the linearized standard deviation and the mean that makes the normal's tail
at :math:`W` the exact one (:func:`sensors.stereo.distance_sf`, no
linearization): *P-matched*, the same device the bins use for their
representatives.  That is done only where :math:`W` lies within
:data:`MATCH_SIGMAS` linearized deviations of the mean, where the tail can
reach Fig. 2's thresholds; farther out :math:`P(d \\ge W)` is within
:math:`3 \\cdot 10^{-7}` of 0 or 1 either way, and moving the mean of a gap
far from :math:`W` to match a tail of :math:`10^{-50}` would misplace the
readings a look predicts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

from sensors.stereo import distance_sf

__all__ = ["MATCH_SIGMAS", "gap_normal"]

#: P-match the gap's mean only where W is within this many linearized deviations of it.
MATCH_SIGMAS = 5.0


def gap_normal(left_mean: Any, left_cov: Any, right_mean: Any, right_cov: Any,
               width: float | None = None) -> tuple[float, float]:
    """Mean and variance of the gap between two independent normal corners.

    Parameters
    ----------
    left_mean, right_mean : array_like (2,)
    left_cov, right_cov : array_like (2, 2)
    width : float, optional
        The robot width :math:`W` whose :math:`P(d \\ge W)` the normal keeps
        exact (see the module docstring); ``None``: eq. 4 linearized.

    Returns
    -------
    mean, var : float
        ``var`` is always the linearized :math:`g^T (C_L + C_R) g`; ``mean``
        is :math:`\\|\\mu_R - \\mu_L\\|`, or with ``width`` within
        :data:`MATCH_SIGMAS` deviations, :math:`W + \\sigma \\Phi^{-1}(P(d \\ge W))`.

    Examples
    --------
    >>> c = 1e-4 * np.diag([1.0, 9.0])          # 1 cm along the gap, 3 cm across
    >>> lin = gap_normal([0.0, 0.0], c, [0.6, 0.0], c)
    >>> exact = gap_normal([0.0, 0.0], c, [0.6, 0.0], c, width=0.6)
    >>> round(lin[0], 6), round(exact[0], 6), exact[1] == lin[1]   # wider: the norm's curvature
    (0.6, 0.601469, True)
    """
    lm, rm = np.asarray(left_mean, dtype=float), np.asarray(right_mean, dtype=float)
    cov = np.asarray(left_cov, dtype=float) + np.asarray(right_cov, dtype=float)
    delta = rm - lm
    dist = float(np.linalg.norm(delta))
    g = delta / dist
    var = float(g @ cov @ g)
    if width is None:
        return dist, var
    sd = math.sqrt(var)
    if abs(width - dist) > MATCH_SIGMAS * sd:
        return dist, var
    sf, cdf = distance_sf(delta, cov, width)
    if 0.0 < sf <= 0.5:  # each tail from its own side keeps its relative precision
        return float(width - sd * stats.norm.isf(sf)), var
    if 0.0 < cdf < 0.5:
        return float(width + sd * stats.norm.isf(cdf)), var
    return dist, var
