"""The distance between two measured features, eq. 4: its distribution and its spread.

Two features measured as normals :math:`P_1, P_2` (section V.A) are
:math:`d = \\|x_1 - x_2\\|` apart, a distance with the distribution of eq. 4,

.. math::

    P(d) = \\iint_{\\|x_1 - x_2\\| = d} P_1(x_1) P_2(x_2) \\, dx_1 \\, dx_2 .

It is computed here by linearization (:func:`distance_distribution_linear`, a
normal :math:`d`), on discretized distributions
(:func:`distance_distribution_grid`), or, for the tail that Fig. 2 needs, to
quadrature precision (:func:`distance_sf`: no linearization, so it keeps the
triangulation bias that makes :math:`d` skewed); :func:`prob_distance_at_least`
answers Fig. 2's question "is the pass wide enough?", also for mixtures.  The spread
that the paper maps in Fig. 4 is the largest minus the smallest distance over
the ``k_sigma`` support ellipses (:func:`distance_support_width`), computed
exactly from the support function of their Minkowski sum
(:func:`distance_extremes`, vectorized over stacks of covariances).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

from beliefplan.beliefs import GaussianBelief, GaussianMixtureBelief
from beliefplan.errors import InvalidProblem

__all__ = [
    "distance_distribution_linear",
    "distance_distribution_grid",
    "distance_extremes",
    "distance_support_width",
    "distance_sf",
    "prob_distance_at_least",
]


def distance_distribution_linear(b1: GaussianBelief, b2: GaussianBelief) -> tuple[float, float]:
    """Mean and variance of :math:`d = \\|x_1 - x_2\\|` by linearization.

    Notes
    -----
    Eq. 4 integrates :math:`P_1(x_1) P_2(x_2)` over :math:`\\|x_1 - x_2\\| = d`.
    Linearizing the norm at the means, with :math:`g = (\\mu_1 - \\mu_2)/\\|\\mu_1 - \\mu_2\\|`,
    gives :math:`E[d] \\approx \\|\\mu_1 - \\mu_2\\|` and
    :math:`\\operatorname{Var}[d] \\approx g^T (C_1 + C_2) g`.

    Raises
    ------
    InvalidProblem
        If the means coincide (the norm is not differentiable there).

    Examples
    --------
    >>> b1 = GaussianBelief([0.0, 0.0], [[1.0, 0.0], [0.0, 4.0]])
    >>> b2 = GaussianBelief([3.0, 0.0], [[2.0, 0.0], [0.0, 1.0]])
    >>> distance_distribution_linear(b1, b2)
    (3.0, 3.0)
    """
    delta = np.asarray(b1.mean) - np.asarray(b2.mean)
    dist = float(np.linalg.norm(delta))
    if dist == 0.0:
        raise InvalidProblem("the two means coincide; linearization of the distance is undefined")
    g = delta / dist
    return dist, float(g @ (b1.cov + b2.cov) @ g)


def distance_sf(mean: Any, cov: Any, W: float) -> tuple[float, float]:
    """:math:`P(\\|v\\| \\ge W)` and :math:`P(\\|v\\| < W)` for a 2-D normal :math:`v \\sim N(\\mu, C)`.

    ``v`` is the difference of two features, :math:`x_1 - x_2`, with
    :math:`C = C_1 + C_2` (eq. 4 without linearization).  In the frame of
    :math:`u = \\mu / \\|\\mu\\|` and its normal, :math:`v = (a, b)` with
    :math:`b \\sim N(0, C_{bb})` and :math:`a \\mid b` normal, so

    .. math::

        P(\\|v\\| < W) = \\int_{-W}^{W} \\phi_b(b) \\,
            P\\bigl(|a| < \\sqrt{W^2 - b^2} \\mid b\\bigr) \\, db ,

    a one-dimensional integral (a 160-node Gauss-Legendre rule over 12 sd of
    :math:`b`, or over the circle when the spread across is not small against
    :math:`W`; about 1e-12 absolute, tested against the Rice distribution).
    Both tails are returned, each computed directly, so that the
    smaller one keeps its relative precision (a pass probability of
    :math:`1 - 10^{-9}` stays distinguishable from 1).

    Unlike :func:`distance_distribution_linear`, this keeps the curvature of
    the norm: the spread of :math:`v` across :math:`u` only lengthens it,
    so :math:`\\|v\\|` is skewed to the right (its mean exceeds
    :math:`\\|\\mu\\|` by about :math:`C_{bb} / 2\\|\\mu\\|`).  For an
    isotropic :math:`C = \\sigma^2 I`, :math:`\\|v\\|/\\sigma` is Rice
    distributed (:data:`scipy.stats.rice`; tested).

    Raises
    ------
    InvalidProblem
        If ``W`` is not positive and finite, or ``cov`` is not a symmetric
        positive definite 2 x 2 matrix.

    Examples
    --------
    >>> sf, cdf = distance_sf([3.0, 0.0], [[1.0, 0.0], [0.0, 1.0]], 3.0)
    >>> round(sf, 6), round(sf + cdf, 12)   # above 0.5: the norm's curvature
    (0.56748, 1.0)
    """
    from scipy.special import ndtr

    mu = np.asarray(mean, dtype=float).reshape(2)
    c = np.asarray(cov, dtype=float).reshape(2, 2)
    if not (isinstance(W, (int, float)) and math.isfinite(W) and W > 0):
        raise InvalidProblem(f"the width W must be a positive finite number, got {W!r}")
    if not (np.all(np.isfinite(c)) and np.allclose(c, c.T) and np.linalg.eigvalsh(c)[0] > 0):
        raise InvalidProblem(f"cov must be a symmetric positive definite 2 x 2 matrix, got {c.tolist()!r}")
    d = math.hypot(float(mu[0]), float(mu[1]))  # no underflow of the squares (|mu| ~ 1e-162)
    u = mu / d if d > 0 else np.array([1.0, 0.0])
    rot = np.array([u, [-u[1], u[0]]])
    cr = rot @ c @ rot.T
    caa, cab, cbb = float(cr[0, 0]), float(cr[0, 1]), float(cr[1, 1])
    sb = math.sqrt(cbb)
    slope, sa = cab / cbb, math.sqrt(max(caa - cab * cab / cbb, 1e-300))
    if _LIM_SIGMAS * sb < W:
        # the spread across is small against W: Gauss-Legendre over +-_LIM_SIGMAS sd of b
        # (beyond, the density of b is below 1e-31: counted as outside, where |b| >= W is)
        b = _LIM_SIGMAS * sb * _GL_X
        jac = _LIM_SIGMAS * sb * _GL_W
        r = np.sqrt(W * W - b * b)
        rest = 2.0 * float(ndtr(-_LIM_SIGMAS))
    else:
        # b = W sin(t): smooth at |b| = W, where the circle's chord shrinks to nothing
        t = 0.5 * math.pi * _GL_X
        b = W * np.sin(t)
        jac = 0.5 * math.pi * _GL_W * W * np.cos(t)
        r = W * np.cos(t)
        rest = 2.0 * float(ndtr(-W / sb))
    dens = np.exp(-0.5 * (b / sb) ** 2) / (sb * math.sqrt(2.0 * math.pi)) * jac
    m = d + slope * b
    inside = ndtr((r - m) / sa) - ndtr((-r - m) / sa)
    outside = ndtr((m - r) / sa) + ndtr((-r - m) / sa)
    cdf = float(dens @ np.maximum(inside, 0.0))
    sf = float(dens @ outside) + rest
    return min(max(sf, 0.0), 1.0), min(max(cdf, 0.0), 1.0)


#: Nodes of the Gauss-Legendre rule of :func:`distance_sf` on [-1, 1], and how far in b it reaches.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(160)
_LIM_SIGMAS = 12.0


def _support_points(b: GaussianBelief, n: int, k_sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Discretize a 2-D normal on a grid in its eigen-coordinates cut at ``k_sigma``."""
    evals, evecs = np.linalg.eigh(b.cov)
    u = np.linspace(-k_sigma, k_sigma, n)
    uu, vv = np.meshgrid(u, u, indexing="ij")
    inside = uu**2 + vv**2 <= k_sigma**2 + 1e-12
    std = np.stack([uu[inside], vv[inside]], -1)
    pts = b.mean + (std * np.sqrt(evals)) @ evecs.T
    w = np.exp(-0.5 * (std**2).sum(-1))
    return pts, w / w.sum()


def distance_distribution_grid(
    b1: GaussianBelief,
    b2: GaussianBelief,
    *,
    n: int = 41,
    k_sigma: float = 3.0,
    bins: int = 200,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4 on discretized distributions: support values of :math:`d` and their probabilities.

    Each normal is discretized on an ``n`` x ``n`` grid in its eigen-coordinates,
    truncated to the ellipse of ``k_sigma`` standard deviations (the support
    cut); all pairs of grid points are combined and their distances are
    histogrammed into ``bins`` equal bins between the smallest and largest
    pairwise distance.

    Returns
    -------
    d : ndarray, shape (bins,)
        Bin centers.
    p : ndarray, shape (bins,)
        Probabilities, summing to one.

    Raises
    ------
    InvalidProblem
        If ``n < 2`` or ``bins < 1``.
    """
    if n < 2 or bins < 1:
        raise InvalidProblem(f"need n >= 2 and bins >= 1, got n={n!r}, bins={bins!r}")
    p1, w1 = _support_points(b1, n, k_sigma)
    p2, w2 = _support_points(b2, n, k_sigma)
    d = np.linalg.norm(p1[:, None, :] - p2[None, :, :], axis=-1).ravel()
    w = (w1[:, None] * w2[None, :]).ravel()
    lo, hi = float(d.min()), float(d.max())
    if hi <= lo:
        hi = lo + 1e-12
    hist, edges = np.histogram(d, bins=bins, range=(lo, hi), weights=w)
    return (edges[:-1] + edges[1:]) / 2, hist / hist.sum()


def distance_extremes(
    delta: Any, s1: Any, s2: Any, k_sigma: float = 3.0, n_angles: int = 720
) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest :math:`\\|x_1 - x_2\\|` over two ``k_sigma`` ellipses (vectorized).

    Parameters
    ----------
    delta : array_like, shape (..., 2)
        Difference of the means, :math:`\\Delta = \\mu_1 - \\mu_2`.
    s1, s2 : array_like, shape (..., 2, 2)
        Covariances of the two features (broadcast against ``delta``).
    k_sigma : float
        Support cut of each distribution, in standard deviations.
    n_angles : int
        Directions :math:`u` at which the support function is evaluated.

    Returns
    -------
    dmax, dmin : ndarray, shape (...)

    Notes
    -----
    The set of differences is the Minkowski sum of the two ellipses shifted by
    :math:`\\Delta`; its support function is
    :math:`h(u) = u \\cdot \\Delta + k (\\sqrt{u^T S_1 u} + \\sqrt{u^T S_2 u})`.
    The largest norm is :math:`\\max_u h(u)` and the distance of the origin to
    the set is :math:`\\max(0, \\max_u [u \\cdot \\Delta - k(\\ldots)])`.

    Examples
    --------
    Two unit circles 5 apart at 1 sigma: from 5 - 2 to 5 + 2.

    >>> dmax, dmin = distance_extremes([5.0, 0.0], np.eye(2), np.eye(2), k_sigma=1.0)
    >>> float(dmax), float(dmin)
    (7.0, 3.0)
    """
    a = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    u = np.stack([np.sin(a), np.cos(a)], -1)  # (A, 2)
    uu = np.stack([u[:, 0] ** 2, 2 * u[:, 0] * u[:, 1], u[:, 1] ** 2])  # (3, A)

    def quad(s: np.ndarray) -> np.ndarray:  # u^T S u for every direction, as one matmul
        coef = np.stack([s[..., 0, 0], s[..., 0, 1], s[..., 1, 1]], -1)
        return np.sqrt(np.maximum(coef @ uu, 0.0))

    proj = np.asarray(delta, dtype=float) @ u.T
    q1, q2 = quad(np.asarray(s1, dtype=float)), quad(np.asarray(s2, dtype=float))
    spread = k_sigma * (q1 + q2)
    dmax = np.max(proj + spread, axis=-1)
    dmin = np.maximum(np.max(proj - spread, axis=-1), 0.0)
    return dmax, dmin


def distance_support_width(
    b1: GaussianBelief, b2: GaussianBelief, *, k_sigma: float = 3.0, n_angles: int = 720
) -> float:
    """Largest minus smallest distance over the ``k_sigma`` ellipses (the Fig. 4 measure).

    See :func:`distance_extremes` for the computation.
    """
    dmax, dmin = distance_extremes(
        np.asarray(b1.mean) - np.asarray(b2.mean), b1.cov, b2.cov, k_sigma, n_angles
    )
    return float(dmax - dmin)


def _as_mixture(b: Any) -> GaussianMixtureBelief:
    if isinstance(b, GaussianMixtureBelief):
        return b
    if isinstance(b, GaussianBelief):
        return GaussianMixtureBelief([1.0], [b])
    raise InvalidProblem(
        f"expected a GaussianBelief or GaussianMixtureBelief, got {type(b).__name__}"
    )


def prob_distance_at_least(
    b1: GaussianBelief | GaussianMixtureBelief,
    b2: GaussianBelief | GaussianMixtureBelief,
    W: float,
    method: str = "linear",
    **grid_options: Any,
) -> float:
    """Probability that :math:`\\|x_1 - x_2\\| \\ge W` (is the pass wide enough? Fig. 2).

    Mixtures are handled component pair by component pair, weighted by the
    product of the weights.  ``method="linear"`` uses
    :func:`distance_distribution_linear` (a normal :math:`d`), ``"grid"`` uses
    :func:`distance_distribution_grid` with ``grid_options``, ``"exact"``
    uses :func:`distance_sf` (no linearization; quadrature precision).

    Raises
    ------
    InvalidProblem
        For an unknown ``method`` or a belief that is neither a normal nor a mixture.
    """
    if method not in ("linear", "grid", "exact"):
        raise InvalidProblem(f"method must be 'linear', 'grid' or 'exact', got {method!r}")
    m1, m2 = _as_mixture(b1), _as_mixture(b2)
    total = 0.0
    for w1, c1 in zip(m1.weights, m1.components, strict=True):
        for w2, c2 in zip(m2.weights, m2.components, strict=True):
            if method == "linear":
                mean, var = distance_distribution_linear(c1, c2)
                p = float(stats.norm.sf(W, loc=mean, scale=math.sqrt(var)))
            elif method == "exact":
                p = distance_sf(np.asarray(c1.mean) - np.asarray(c2.mean), c1.cov + c2.cov, W)[0]
            else:
                d, pr = distance_distribution_grid(c1, c2, **grid_options)
                p = float(pr[d >= W].sum())
            total += float(w1 * w2) * p
    return total
