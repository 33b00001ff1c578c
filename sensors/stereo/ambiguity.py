"""Which viewpoints resolve an ambiguous correspondence (section V.C, Figs. 9-10)?

A first observation left two candidate positions of a feature, :math:`T`
(true) and :math:`F` (false).  If a second observation also matches the
feature wrongly, its false position :math:`F'` lies on the line through the
true point and one of the two lens centers.  The ambiguity is resolved when
:math:`F'` can never be integrated with :math:`F`, i.e. when the Mahalanobis
distance of eq. 5 between them exceeds the chi-square threshold for every
possible :math:`F'`.  With the observation direction toward :math:`T`, the
worst case is covered by four cases (Fig. 10): :math:`F'` on the line through
the true point and the left or the right lens center, with the front or the
rear hypothesis true (the roles of :math:`T` and :math:`F` swapped).

Both tests here are vectorized over a grid of viewpoints, as are the
occlusion test used to exclude views where one box hides a feature (Fig. 12).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from beliefplan.beliefs import GaussianBelief, chi2_gate, mahalanobis2
from beliefplan.errors import InvalidProblem

from .covariance import inverse_2x2, local_covariance
from .render import Box
from .rig import StereoRig, heading_towards, rotation, world_to_local

__all__ = [
    "mahalanobis_test",
    "AmbiguityResult",
    "worst_case_resolves",
    "false_positions",
    "occludes",
]


def mahalanobis_test(b1: GaussianBelief, b2: GaussianBelief, confidence: float = 0.99) -> bool:
    """True when ``b1`` and ``b2`` *can* be integrated: eq. 5 below the chi-square threshold.

    Notes
    -----
    :math:`d_m = (\\mu_1 - \\mu_2)^T (C_1 + C_2)^{-1} (\\mu_1 - \\mu_2)` is
    :math:`\\chi^2` with 2 degrees of freedom if both measure the same point;
    the test accepts when :math:`d_m \\le \\chi^2_{2}(\\text{confidence})`.

    Examples
    --------
    >>> a = GaussianBelief([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]])
    >>> mahalanobis_test(a, GaussianBelief([1.0, 0.0], [[1.0, 0.0], [0.0, 1.0]]))
    True
    >>> mahalanobis_test(a, GaussianBelief([9.0, 0.0], [[1.0, 0.0], [0.0, 1.0]]))
    False
    """
    d2 = mahalanobis2(b1.mean, b1.cov, b2.mean, b2.cov)
    return bool(d2 <= chi2_gate(confidence, b1.dim))


class AmbiguityResult(NamedTuple):
    """``resolves`` (bool array) and ``min_distance`` (the smallest eq.-5 value over the cases)."""

    resolves: np.ndarray
    min_distance: np.ndarray
    threshold: float


def _positions(viewpoints: Any) -> np.ndarray:
    v = np.asarray(viewpoints, dtype=float)
    if v.ndim == 0 or v.shape[-1] not in (2, 3):
        raise InvalidProblem(f"viewpoints must have shape (..., 2) or (..., 3), got {v.shape}")
    return v[..., :2]


def _headings(headings: Any, shape: tuple[int, ...], default: Any) -> np.ndarray:
    """``headings`` broadcast to the viewpoints' ``shape`` and flattened; ``default()`` when None."""
    if headings is None:
        return default()
    h = np.asarray(headings, dtype=float)
    try:
        return np.broadcast_to(h, shape).reshape(-1)
    except ValueError:
        raise InvalidProblem(f"headings of shape {h.shape} do not fit viewpoints of shape "
                             f"{shape}") from None


def false_positions(
    true_point: Any,
    poses: Any,
    rig: StereoRig,
    disparities: Any,
    lens: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Possible false positions :math:`F'` on the line through ``true_point`` and a lens center.

    Parameters
    ----------
    true_point : array_like (2,)
    poses : array_like (N, 3)
    rig : StereoRig
        Intrinsics.
    disparities : array_like (S,)
        Disparities of the wrong matches.
    lens : {"left", "right"}
        ``"left"``: :math:`F'` keeps the left column of the true point
        (:math:`X_R' = X_L - D`); ``"right"``: it keeps the right column.

    Returns
    -------
    points : ndarray (N, S, 2)
        World positions of :math:`F'`.
    covs : ndarray (N, S, 2, 2)
        Their quantization covariances (section V.A).
    valid : ndarray (N, S) of bool
        The true point is in front and inside both images, and the wrong
        partner column is inside the other image.
    """
    q = np.asarray(poses, dtype=float)
    dp = np.asarray(disparities, dtype=float)
    p = np.asarray(true_point, dtype=float)
    assert rig.cx is not None  # set by StereoRig.__post_init__
    f, b, cx = rig.focal_px, rig.baseline, float(rig.cx)
    xp, zp = world_to_local(p, q)
    xl, xr = rig.local_columns(xp, zp)
    seen = (zp > 0) & rig.in_image(xl) & rig.in_image(xr)
    if lens == "left":
        ul = (xl - cx)[:, None] + 0.0 * dp
        ur = ul - dp
        other = ur + cx
    elif lens == "right":
        ur = (xr - cx)[:, None] + 0.0 * dp
        ul = ur + dp
        other = ul + cx
    else:
        raise InvalidProblem(f"lens must be 'left' or 'right', got {lens!r}")
    valid = seen[:, None] & rig.in_image(other)
    zl = f * b / dp
    xloc = b * (ul + ur) / (2 * dp)
    zl = np.broadcast_to(zl, xloc.shape)
    rot = rotation(q[:, 2])[:, None]  # (N, 1, 2, 2)
    # R loc written out (as einsum("nsij,nsj->nsi") sums it, equal to the bit)
    turned = np.stack([rot[..., 0, 0] * xloc + rot[..., 0, 1] * zl,
                       rot[..., 1, 0] * xloc + rot[..., 1, 1] * zl], -1)
    pts = q[:, None, :2] + turned
    cov_l = local_covariance(
        xloc, zl, baseline=b, focal_px=f, sigma_l=rig.pixel_sigma, sigma_r=rig.pixel_sigma
    )
    covs = rot @ cov_l @ np.swapaxes(rot, -1, -2)
    return pts, covs, valid


def _min_d2(
    true_point: np.ndarray,
    other: np.ndarray,
    cov_other: np.ndarray,
    poses: np.ndarray,
    rig: StereoRig,
    dp: np.ndarray,
) -> np.ndarray:
    best = np.full(poses.shape[0], np.inf)
    for lens in ("left", "right"):
        pts, covs, valid = false_positions(true_point, poses, rig, dp, lens)
        diff = other - pts
        inv, _ = inverse_2x2(covs + cov_other)
        dx, dz = diff[..., 0], diff[..., 1]  # the quadratic form, in einsum's order of terms
        d2 = (dx * inv[..., 0, 0] * dx + dx * inv[..., 0, 1] * dz
              + dz * inv[..., 1, 0] * dx + dz * inv[..., 1, 1] * dz)
        d2 = np.where(valid, d2, np.inf)
        best = np.minimum(best, d2.min(axis=1))
    return best


def worst_case_resolves(
    T: Any,
    F: Any,
    cov_F: Any,
    viewpoints: Any,
    rig: StereoRig,
    *,
    cov_T: Any = None,
    confidence: float = 0.99,
    samples: int = 256,
    disparity_range: tuple[float, float] | None = None,
    headings: Any = None,
) -> AmbiguityResult:
    """Worst-case test of Figs. 9-10 at every viewpoint: does a view there resolve T vs F?

    Parameters
    ----------
    T, F : array_like (2,)
        The two candidate positions (front / rear hypotheses).
    cov_F : array_like (2, 2)
        Covariance of :math:`F` from the first observation.
    viewpoints : array_like (..., 2) or (..., 3)
        Rig positions; any heading in them is ignored (see ``headings``).
    rig : StereoRig
        Intrinsics.
    cov_T : array_like (2, 2), optional
        Covariance of :math:`T` for the cases where :math:`F` is true (default ``cov_F``).
    confidence : float
        Confidence of the chi-square test (2 degrees of freedom).
    samples : int
        Number of positions of :math:`F'` along each line, evenly spaced in disparity.
    disparity_range : (float, float), optional
        Disparities a wrong match can take (default ``(1, image_width / 4)``).
    headings : array_like, optional
        The rig's heading at each viewpoint (radians from +z toward +x,
        broadcast to ``viewpoints.shape[:-1]``); default: toward ``T``, the
        observation direction of section V.C.  The four cases hold for any
        heading (a wrong match keeps the true point's column in one image);
        the heading decides which wrong partners fall inside the images.

    Returns
    -------
    AmbiguityResult
        ``resolves`` (bool, shape ``viewpoints.shape[:-1]``) is true iff both
        points are visible and the minimum over the four cases and all
        :math:`F'` of eq. 5 exceeds the threshold; ``min_distance`` holds that
        minimum (inf when no wrong partner falls inside the image).

    Notes
    -----
    Case A/B: :math:`T` true, :math:`F'` on the line through :math:`T` and the
    left/right lens center, compared with :math:`(F, C_F)`.  Case C/D:
    :math:`F` true, :math:`F'` on the line through :math:`F` and a lens
    center, compared with :math:`(T, C_T)`.  Each :math:`F'` has its own
    quantization covariance, so eq. 5 uses :math:`C_F + C_{F'}`.
    """
    t = np.asarray(T, dtype=float)
    fpt = np.asarray(F, dtype=float)
    cf = np.asarray(cov_F, dtype=float)
    ct = cf if cov_T is None else np.asarray(cov_T, dtype=float)
    if samples < 1:
        raise InvalidProblem(f"samples must be >= 1, got {samples!r}")
    lo, hi = disparity_range if disparity_range is not None else (1.0, rig.image_width / 4.0)
    if not 0 < lo <= hi:
        raise InvalidProblem(f"disparity_range must satisfy 0 < lo <= hi, got {(lo, hi)!r}")
    pos = _positions(viewpoints)
    shape = pos.shape[:-1]
    flat = pos.reshape(-1, 2)
    heading = _headings(headings, shape, lambda: heading_towards(flat, t))
    poses = np.concatenate([flat, heading[:, None]], -1)
    dp = np.linspace(lo, hi, samples)
    dmin = np.minimum(
        _min_d2(t, fpt, cf, poses, rig, dp),
        _min_d2(fpt, t, ct, poses, rig, dp),
    )
    gate = chi2_gate(confidence, 2)
    vis = rig.visible_from(t, poses) & rig.visible_from(fpt, poses)
    resolves = vis & (dmin > gate)
    return AmbiguityResult(resolves.reshape(shape), dmin.reshape(shape), gate)


def occludes(
    viewpoints: Any,
    boxes: Sequence[Box],
    feature_point: Any,
    *,
    rig: StereoRig | None = None,
    eps: float = 1e-9,
    headings: Any = None,
) -> np.ndarray:
    """Whether a box hides ``feature_point`` from each viewpoint (vectorized).

    The sight line is the segment from the viewpoint (or, with ``rig``, from
    each of its two lens centers when looking at the feature) to the feature;
    it is blocked when it crosses the interior of a box.  A feature on a box's
    boundary is hidden by its own box when the segment enters that box first.
    ``headings`` (radians, broadcast to ``viewpoints.shape[:-1]``; only with
    ``rig``) turns the rig: default toward the feature.

    Returns
    -------
    ndarray of bool, shape ``viewpoints.shape[:-1]``
    """
    pos = _positions(viewpoints)
    shape = pos.shape[:-1]
    flat = pos.reshape(-1, 2)
    p = np.asarray(feature_point, dtype=float)
    if rig is None:
        origins = [flat]
    else:
        h = _headings(headings, shape, lambda: heading_towards(flat, p))
        right = np.stack([np.cos(h), -np.sin(h)], -1) * (rig.baseline / 2)
        origins = [flat - right, flat + right]
    if not boxes:
        return np.zeros(shape, dtype=bool)
    bx = np.array([[b.x_min, b.x_max, b.z_min, b.z_max] for b in boxes], dtype=float)
    bx = bx + np.array([eps, -eps, eps, -eps])
    out = np.zeros(flat.shape[0], dtype=bool)
    for o in origins:
        d = p - o  # (N, 2)
        dx = np.where(np.abs(d[:, 0]) < 1e-15, 1e-15, d[:, 0])[:, None]
        dz = np.where(np.abs(d[:, 1]) < 1e-15, 1e-15, d[:, 1])[:, None]
        tx1 = (bx[None, :, 0] - o[:, 0:1]) / dx
        tx2 = (bx[None, :, 1] - o[:, 0:1]) / dx
        tz1 = (bx[None, :, 2] - o[:, 1:2]) / dz
        tz2 = (bx[None, :, 3] - o[:, 1:2]) / dz
        tnear = np.maximum(np.maximum(np.minimum(tx1, tx2), np.minimum(tz1, tz2)), 0.0)
        tfar = np.minimum(np.minimum(np.maximum(tx1, tx2), np.maximum(tz1, tz2)), 1.0)
        out |= np.any(tnear < tfar, axis=1)
    return out.reshape(shape)
