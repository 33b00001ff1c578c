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
:func:`beliefplan.beliefs.discretize_fused_mean`, and the bounds) needs a normal
:math:`d`.  So the gap keeps the linearized standard deviation and takes as
its mean the **exact median** of :math:`d` (where
:func:`sensors.stereo.distance_sf`, no linearization, is 1/2).  That is
right where Fig. 2 is hardest, a gap about as wide as the robot, and it does
not depend on the robot's width, so problems for other widths describe the
same corners by the same normal (a plan evaluated across widths meets the
same predicted readings).  Away from the median the normal cannot follow the
skew: for L1-R1, at :math:`W` = 0.60 / 0.62 m the exact tail is 0.945 / 0.102,
the normal's 0.918 / 0.080 (the linearized one's 0.914 / 0.076).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sensors.stereo import distance_sf

__all__ = ["gap_normal"]


def gap_normal(left_mean: Any, left_cov: Any, right_mean: Any, right_cov: Any, *,
               exact: bool = True) -> tuple[float, float]:
    """Mean and variance of the gap between two independent normal corners.

    Parameters
    ----------
    left_mean, right_mean : array_like (2,)
    left_cov, right_cov : array_like (2, 2)
    exact : bool
        ``True``: the mean is the exact median of the distance (see the
        module docstring); ``False``: eq. 4 linearized, :math:`\\|\\mu_R - \\mu_L\\|`.

    Returns
    -------
    mean, var : float
        ``var`` is always the linearized :math:`g^T (C_L + C_R) g`.

    Examples
    --------
    >>> c = 1e-4 * np.diag([1.0, 9.0])          # 1 cm along the gap, 3 cm across
    >>> lin = gap_normal([0.0, 0.0], c, [0.6, 0.0], c, exact=False)
    >>> med = gap_normal([0.0, 0.0], c, [0.6, 0.0], c)
    >>> round(lin[0], 6), round(med[0], 6), med[1] == lin[1]   # longer: the norm's curvature
    (0.6, 0.601481, True)
    """
    from scipy import optimize

    lm, rm = np.asarray(left_mean, dtype=float), np.asarray(right_mean, dtype=float)
    cov = np.asarray(left_cov, dtype=float) + np.asarray(right_cov, dtype=float)
    delta = rm - lm
    dist = float(np.linalg.norm(delta))
    g = delta / dist
    var = float(g @ cov @ g)
    if not exact:
        return dist, var
    # the median lies between the linearized mean and the exact mean, dist + C_bb / (2 dist)
    across = float(np.trace(cov) - var)
    lo, hi = dist - 1e-9 * dist, dist + across / dist + 1e-9 * dist
    def half(m: float) -> float:
        return distance_sf(delta, cov, m)[0] - 0.5

    if half(lo) < 0 or half(hi) > 0:  # (cannot happen for a proper normal; keep eq. 4 then)
        return dist, var
    return float(optimize.brentq(half, lo, hi, xtol=1e-13, rtol=1e-13)), var
