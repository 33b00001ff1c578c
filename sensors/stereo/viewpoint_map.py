"""The uncertainty map of Fig. 4: how well each viewpoint measures the distance of two features.

From every viewpoint of a grid the rig looks at the midpoint of two
features; each feature is measured as the 2-D normal of section V.A
(:func:`~sensors.stereo.rig.point_covariances`), fused with the current belief
when there is one (eq. 2, :func:`~sensors.stereo.covariance.fused_covariance`),
and the distance between them (eq. 4) is summarized by its spread
(:func:`~sensors.stereo.distance.distance_extremes`).  Bright cells of the
paper's Fig. 4 are the viewpoints with the smallest spread.  The whole grid is
computed at once, without a Python loop over viewpoints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from beliefplan.beliefs import GaussianBelief
from beliefplan.errors import InvalidProblem

from .covariance import fused_covariance
from .distance import distance_extremes
from .rig import StereoRig, heading_towards, point_covariances, world_to_local

__all__ = ["UncertaintyMap", "uncertainty_map"]


@dataclass(frozen=True)
class UncertaintyMap:
    """Uncertainty of the distance between two features at every viewpoint (Fig. 4).

    Arrays have shape ``(len(zs), len(xs))``: row ``i`` is ``zs[i]``, column
    ``j`` is ``xs[j]`` (plot with ``origin="lower"``).  Viewpoints from which a
    feature is not visible hold NaN.

    Attributes
    ----------
    width : ndarray
        Largest minus smallest distance over the ``k_sigma`` support ellipses
        of the two (fused) feature distributions: the paper's Fig. 4 measure.
    width95 : ndarray
        Width of the central 95 % interval of the linearized distance
        (:math:`2 \\cdot 1.96 \\sqrt{\\operatorname{Var} d}`).
    visible : ndarray of bool
        Both features in front of the rig and inside both images.
    """

    xs: np.ndarray
    zs: np.ndarray
    width: np.ndarray
    width95: np.ndarray
    visible: np.ndarray
    k_sigma: float
    features: tuple[tuple[float, float], tuple[float, float]]

    def as_dict(self) -> dict[str, Any]:
        """The arrays and ``k_sigma`` by name (for ``numpy.savez`` or JSON)."""
        return {
            "xs": self.xs,
            "zs": self.zs,
            "width": self.width,
            "width95": self.width95,
            "visible": self.visible,
            "k_sigma": self.k_sigma,
        }


def uncertainty_map(
    f1: Any,
    f2: Any,
    xs: Any,
    zs: Any,
    rig: StereoRig,
    *,
    prior: tuple[GaussianBelief, GaussianBelief] | None = None,
    k_sigma: float = 3.0,
    n_angles: int = 360,
    require_visible: bool = True,
) -> UncertaintyMap:
    """Uncertainty of the distance between features ``f1`` and ``f2`` from a grid of viewpoints.

    At each viewpoint ``(x, z)`` the rig looks at the midpoint of the two
    features; each feature is measured with the covariance of section V.A
    (fused with ``prior`` when given, eq. 2), and the distance distribution of
    eq. 4 is summarized by its support width (largest minus smallest distance
    over the ``k_sigma`` ellipses, the paper's Fig. 4) and by its linearized
    95 % interval.  Fully vectorized over the grid.

    Parameters
    ----------
    f1, f2 : array_like, shape (2,)
        True feature positions (the predicted measurements are centered there).
    xs, zs : array_like
        1-D coordinates of the viewpoint grid.
    rig : StereoRig
        Intrinsics (its pose is ignored).
    prior : (GaussianBelief, GaussianBelief), optional
        Current beliefs about the two features, fused with each predicted view.
    k_sigma : float
        Support cut of each feature distribution, in standard deviations.
    n_angles : int
        Directions used to evaluate the support width.
    require_visible : bool
        Put NaN where a feature is outside an image (else only behind-the-rig is NaN).

    Returns
    -------
    UncertaintyMap

    Raises
    ------
    InvalidProblem
        If ``xs`` or ``zs`` is not a non-empty 1-D array.

    Examples
    --------
    >>> um = uncertainty_map((-0.5, 3.0), (0.5, 3.0), [0.0], [-1.0, 0.0, 1.0], StereoRig())
    >>> um.width.shape
    (3, 1)
    >>> bool(um.width[2, 0] < um.width[0, 0])  # nearer the features, less uncertain
    True
    """
    p1 = np.asarray(f1, dtype=float)
    p2 = np.asarray(f2, dtype=float)
    xs = np.asarray(xs, dtype=float)
    zs = np.asarray(zs, dtype=float)
    if xs.ndim != 1 or zs.ndim != 1 or xs.size == 0 or zs.size == 0:
        raise InvalidProblem("xs and zs must be non-empty 1-D arrays")
    gx, gz = np.meshgrid(xs, zs)
    pos = np.stack([gx, gz], -1)
    heading = heading_towards(pos, (p1 + p2) / 2)
    poses = np.concatenate([pos, heading[..., None]], -1)
    s1, s2, vis = _grid_covariances(p1, p2, poses, rig, prior, require_visible)
    delta = np.broadcast_to(p1 - p2, gx.shape + (2,))
    dmax, dmin = distance_extremes(delta, s1, s2, k_sigma, n_angles)
    g = (p1 - p2) / np.linalg.norm(p1 - p2)
    var = np.einsum("i,...ij,j->...", g, s1 + s2, g)
    width = np.where(vis, dmax - dmin, np.nan)
    width95 = np.where(vis, 2 * stats.norm.ppf(0.975) * np.sqrt(var), np.nan)
    return UncertaintyMap(xs=xs, zs=zs, width=width, width95=width95, visible=vis, k_sigma=float(k_sigma),
                          features=(tuple(p1.tolist()), tuple(p2.tolist())))


def _grid_covariances(p1: np.ndarray, p2: np.ndarray, poses: np.ndarray, rig: StereoRig,
                      prior: tuple[GaussianBelief, GaussianBelief] | None,
                      require_visible: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each feature's covariance from every pose (section V.A, fused with ``prior`` by eq. 2; the
    identity where not visible) and where both are visible."""
    s1 = point_covariances(p1, poses, rig)
    s2 = point_covariances(p2, poses, rig)
    if require_visible:
        vis = rig.visible_from(p1, poses) & rig.visible_from(p2, poses)
    else:
        vis = (world_to_local(p1, poses)[1] > 0) & (world_to_local(p2, poses)[1] > 0)
    eye = np.eye(2)
    s1 = np.where(vis[..., None, None], s1, eye)
    s2 = np.where(vis[..., None, None], s2, eye)
    if prior is not None:
        s1 = fused_covariance(s1, prior[0].cov)
        s2 = fused_covariance(s2, prior[1].cov)
    return s1, s2, vis
