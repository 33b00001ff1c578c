"""The quantization error of a stereo measurement as a 2-D normal (section V.A).

Miura and Shirai model the two edge columns :math:`X_L, X_R` of a feature as
independent normals -- by default the uniform quantization of one pixel,
:math:`\\sigma = \\sqrt{1/12}` px (:data:`QUANTIZATION_SIGMA`) -- and linearize
the triangulation (their ref. [6], Matthies & Shafer 1987), so that a measured
point is a 2-D normal.  In the rig frame its covariance is
:math:`\\Sigma' = J \\operatorname{diag}(\\sigma_L^2, \\sigma_R^2) J^T`, with
:math:`J` the Jacobian of the triangulation with respect to :math:`(X_L, X_R)`
(:func:`local_covariance`); the rig rotates it into the world frame
(:meth:`~sensors.stereo.rig.StereoRig.point_covariance`,
:func:`~sensors.stereo.rig.point_covariances`).  Several such normals of one
point combine by the Gaussian product of eq. 2 (:func:`fuse_views`, and
:func:`fused_covariance` for its covariance over a whole grid of views).

Everything here works on stacked 2 x 2 matrices ``(..., 2, 2)`` and is
vectorized; nothing depends on a rig's pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from beliefplan.beliefs import GaussianBelief
from beliefplan.errors import InvalidProblem

__all__ = [
    "QUANTIZATION_SIGMA",
    "local_covariance",
    "inverse_2x2",
    "fused_covariance",
    "fuse_views",
]

#: Standard deviation (px) of a column quantized to whole pixels: a uniform error on one pixel.
QUANTIZATION_SIGMA = math.sqrt(1.0 / 12.0)


def local_covariance(
    xl: Any, zl: Any, *, baseline: float, focal_px: float, sigma_l: float, sigma_r: float
) -> np.ndarray:
    """Covariance (..., 2, 2) of a triangulated point in the rig frame.

    Parameters
    ----------
    xl, zl : array_like
        Rig-frame coordinates :math:`(x', z')` of the point (broadcast).
    baseline, focal_px : float
        The rig's :math:`b` (world units) and :math:`f` (pixels).
    sigma_l, sigma_r : float
        Standard deviations of :math:`X_L` and :math:`X_R` in pixels.

    Returns
    -------
    ndarray, shape ``broadcast(xl, zl).shape + (2, 2)``
        NaN for points with :math:`z' \\le 0`.

    Notes
    -----
    With :math:`u_L = f (x' + b/2)/z'`, :math:`u_R = f (x' - b/2)/z'` and
    :math:`D = u_L - u_R = f b / z'`, the triangulation
    :math:`z' = f b / D`, :math:`x' = b (u_L + u_R) / (2 D)` has the Jacobian

    .. math::

        J = \\frac{b}{D^2} \\begin{pmatrix} -u_R & u_L \\\\ -f & f \\end{pmatrix},

    and :math:`\\Sigma' = J \\operatorname{diag}(\\sigma_L^2, \\sigma_R^2) J^T`
    (section V.A; Matthies & Shafer 1987).

    Examples
    --------
    On the optical axis the depth variance is :math:`2 \\sigma^2 z'^4 / (f b)^2`:

    >>> cov = local_covariance(0.0, 2.0, baseline=0.2, focal_px=500.0, sigma_l=1.0, sigma_r=1.0)
    >>> round(float(cov[1, 1]), 12) == round(2 * 2.0**4 / (500.0 * 0.2) ** 2, 12)
    True
    """
    xl = np.asarray(xl, dtype=float)
    zl = np.asarray(zl, dtype=float)
    xl, zl = np.broadcast_arrays(xl, zl)
    b, f = baseline, focal_px
    with np.errstate(divide="ignore", invalid="ignore"):
        zs = np.where(zl > 0, zl, np.nan)
        ul = f * (xl + b / 2) / zs
        ur = f * (xl - b / 2) / zs
        d = f * b / zs
        k = b / d**2
    j = np.empty(xl.shape + (2, 2))
    j[..., 0, 0] = -k * ur
    j[..., 0, 1] = k * ul
    j[..., 1, 0] = -k * f
    j[..., 1, 1] = k * f
    # J diag(s2) J^T written out: the same products and sums, in einsum's order, as
    # ``einsum("...ik,k,...jk->...ij", j, s2, j)`` (equal to the bit), at a third of its time
    js = j * np.array([sigma_l**2, sigma_r**2])
    out = np.empty_like(j)
    for a in (0, 1):
        for c in (0, 1):
            out[..., a, c] = js[..., a, 0] * j[..., c, 0] + js[..., a, 1] * j[..., c, 1]
    return out


def inverse_2x2(s: Any) -> tuple[np.ndarray, np.ndarray]:
    """Inverse and determinant of stacked 2 x 2 matrices (closed form, vectorized).

    Parameters
    ----------
    s : array_like, shape (..., 2, 2)

    Returns
    -------
    inverse : ndarray, shape (..., 2, 2)
    determinant : ndarray, shape (...)
        A zero determinant gives an infinite or NaN inverse (no error is raised).

    Examples
    --------
    >>> inv, det = inverse_2x2([[2.0, 1.0], [1.0, 1.0]])
    >>> inv.tolist(), float(det)
    ([[1.0, -1.0], [-1.0, 2.0]], 1.0)
    """
    s = np.asarray(s, dtype=float)
    a, b, c, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 0], s[..., 1, 1]
    det = a * d - b * c
    inv = np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2) / det[..., None, None]
    return inv, det


def fused_covariance(obs: Any, prior: Any) -> np.ndarray:
    """Covariance of the product of two normals, :math:`(P^{-1} + R^{-1})^{-1}`, vectorized.

    Parameters
    ----------
    obs : array_like, shape (..., 2, 2)
        Covariances :math:`R` of the observations (one per view, say).
    prior : array_like, shape (2, 2)
        The prior covariance :math:`P`, shared by all of them.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        The posterior covariance of eq. 2 for normals; it does not depend on
        the measured values, so a whole grid of views needs no measurement.

    Examples
    --------
    Two equal variances halve:

    >>> fused_covariance([[2.0, 0.0], [0.0, 4.0]], [[2.0, 0.0], [0.0, 4.0]]).diagonal().tolist()
    [1.0, 2.0]
    """
    inv_o, _ = inverse_2x2(obs)
    inv_p = np.linalg.inv(np.asarray(prior, dtype=float))
    post, _ = inverse_2x2(inv_o + inv_p)
    return post


def fuse_views(beliefs: Sequence[GaussianBelief]) -> GaussianBelief:
    """Gaussian product of the measurements of one point from several views (eq. 2).

    Fusion goes through the core belief contract: each view is a direct
    measurement :math:`N(z, R)` passed to :meth:`GaussianBelief.update`, which
    returns ``(posterior, evidence)`` (a Kalman update); the evidence is not needed here.

    Parameters
    ----------
    beliefs : sequence of GaussianBelief
        The measured normals, in any order (the product commutes).

    Returns
    -------
    GaussianBelief

    Raises
    ------
    InvalidProblem
        If ``beliefs`` is empty.

    Examples
    --------
    >>> a = GaussianBelief([0.0, 0.0], [[2.0, 0.0], [0.0, 2.0]])
    >>> b = GaussianBelief([2.0, 0.0], [[2.0, 0.0], [0.0, 2.0]])
    >>> fused = fuse_views([a, b])
    >>> fused.mean.round(12).tolist(), fused.cov.round(12).tolist()
    ([1.0, 0.0], [[1.0, 0.0], [0.0, 1.0]])
    """
    items = list(beliefs)
    if not items:
        raise InvalidProblem("fuse_views needs at least one belief, got none")
    out = items[0]
    for b in items[1:]:
        out, _ = out.update(b)
    return out
