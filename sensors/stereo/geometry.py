"""Geometry of a parallel stereo rig in the paper's 2-D world (section V.A).

The world is the plane of points :math:`(x, z)`: :math:`z` forward (depth),
:math:`x` to the right.  A rig pose is :math:`(x, z, \\theta)` where
:math:`\\theta` is the angle of the optical axis measured from :math:`+z`
toward :math:`+x`.  In the rig frame a point :math:`(x', z')` is seen by two
parallel pinhole cameras whose lens centers sit at :math:`x' = \\mp b/2`:

.. math::

    X_L = c_x + f \\frac{x' + b/2}{z'}, \\qquad
    X_R = c_x + f \\frac{x' - b/2}{z'}, \\qquad
    D = X_L - X_R = \\frac{f b}{z'}.

Miura and Shirai model the edge positions :math:`X_L, X_R` as independent
normals and linearize the triangulation (their ref. [6], Matthies & Shafer
1987), so a measured point is a 2-D normal.  Its covariance is
:math:`\\Sigma = R J \\operatorname{diag}(\\sigma_L^2, \\sigma_R^2) J^T R^T`
with :math:`J` the Jacobian of the triangulation with respect to
:math:`(X_L, X_R)` and :math:`R` the rig's rotation.  From two such normals the
distance between two features has the distribution of eq. 4, whose spread at
each viewpoint is the map of the paper's Fig. 4 (:func:`uncertainty_map`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from beliefplan.beliefs import GaussianBelief, GaussianMixtureBelief
from beliefplan.errors import InvalidProblem

__all__ = [
    "StereoRig",
    "point_covariances",
    "fuse_views",
    "distance_distribution_linear",
    "distance_distribution_grid",
    "distance_support_width",
    "prob_distance_at_least",
    "UncertaintyMap",
    "uncertainty_map",
    "heading_towards",
    "world_to_local",
    "local_covariance",
]


# ----------------------------------------------------------------- helpers
def _rotation(heading: Any) -> np.ndarray:
    """Rotation matrices (..., 2, 2) taking rig-frame vectors to world vectors."""
    h = np.asarray(heading, dtype=float)
    c, s = np.cos(h), np.sin(h)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


def heading_towards(positions: Any, target: Any) -> np.ndarray:
    """Heading (radians from +z toward +x) of rigs at ``positions`` looking at ``target``.

    Examples
    --------
    >>> float(heading_towards([0.0, 0.0], [1.0, 1.0])) == math.pi / 4
    True
    """
    p = np.asarray(positions, dtype=float)
    t = np.asarray(target, dtype=float)
    d = t - p
    return np.arctan2(d[..., 0], d[..., 1])


def world_to_local(point: Any, poses: Any) -> tuple[np.ndarray, np.ndarray]:
    """Rig-frame coordinates ``(x', z')`` of ``point`` seen from ``poses`` (..., 3), broadcast."""
    p = np.asarray(point, dtype=float)
    q = np.asarray(poses, dtype=float)
    dx = p[..., 0] - q[..., 0]
    dz = p[..., 1] - q[..., 1]
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    return c * dx - s * dz, s * dx + c * dz


def local_covariance(
    xl: Any, zl: Any, *, baseline: float, focal_px: float, sigma_l: float, sigma_r: float
) -> np.ndarray:
    """Covariance (..., 2, 2) of a triangulated point in the rig frame.

    Notes
    -----
    With :math:`u_L = f (x' + b/2)/z'`, :math:`u_R = f (x' - b/2)/z'` and
    :math:`D = u_L - u_R = f b / z'`, the triangulation
    :math:`z' = f b / D`, :math:`x' = b (u_L + u_R) / (2 D)` has the Jacobian

    .. math::

        J = \\frac{b}{D^2} \\begin{pmatrix} -u_R & u_L \\\\ -f & f \\end{pmatrix},

    and :math:`\\Sigma' = J \\operatorname{diag}(\\sigma_L^2, \\sigma_R^2) J^T`
    (section V.A; Matthies & Shafer 1987).  Points with :math:`z' \\le 0` give NaN.
    """
    xl = np.asarray(xl, dtype=float)
    zl = np.asarray(zl, dtype=float)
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
    s2 = np.array([sigma_l**2, sigma_r**2])
    return np.einsum("...ik,k,...jk->...ij", j, s2, j)


def _sym_inv2(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse and determinant of stacked 2x2 matrices (closed form, vectorized)."""
    a, b, c, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 0], s[..., 1, 1]
    det = a * d - b * c
    inv = np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2) / det[..., None, None]
    return inv, det


# ----------------------------------------------------------------- the rig
@dataclass(frozen=True)
class StereoRig:
    """A parallel stereo pair of pinhole cameras in the plane.

    Parameters
    ----------
    baseline : float
        Distance between the two lens centers (world units), > 0.
    focal_px : float
        Focal length in pixels, > 0.
    image_width, image_height : int
        Image size in pixels.
    cx : float, optional
        Principal point column (default ``image_width / 2``).  Pixel ``c`` has
        its center at column coordinate ``c``.
    pixel_sigma : float
        Standard deviation of :math:`X_L` and :math:`X_R` in pixels; the default
        :math:`\\sqrt{1/12}` is the uniform quantization of one pixel.
    pose : tuple of float
        ``(x, z, heading)`` of the rig center; heading from +z toward +x.

    Raises
    ------
    InvalidProblem
        For a non-positive baseline, focal length, image size or pixel sigma.

    Examples
    --------
    >>> rig = StereoRig()
    >>> xl, xr = rig.project((0.0, 2.0))
    >>> float(xl - xr)
    50.0
    >>> rig.triangulate(xl, xr).round(9).tolist()
    [0.0, 2.0]
    """

    baseline: float = 0.2
    focal_px: float = 500.0
    image_width: int = 640
    image_height: int = 480
    cx: float | None = None
    pixel_sigma: float = math.sqrt(1.0 / 12.0)
    pose: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        for name in ("baseline", "focal_px", "pixel_sigma"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidProblem(f"{name} must be a finite number > 0, got {v!r}")
        for name in ("image_width", "image_height"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v > 0):
                raise InvalidProblem(f"{name} must be a positive integer, got {v!r}")
        if self.cx is None:
            object.__setattr__(self, "cx", self.image_width / 2.0)
        elif not math.isfinite(float(self.cx)):
            raise InvalidProblem(f"cx must be finite, got {self.cx!r}")
        pose = tuple(float(v) for v in self.pose)
        if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
            raise InvalidProblem(
                f"pose must be three finite numbers (x, z, heading), got {self.pose!r}"
            )
        object.__setattr__(self, "pose", pose)

    # -- frames
    def with_pose(self, pose: Sequence[float]) -> StereoRig:
        """The same rig at another pose ``(x, z, heading)``."""
        return StereoRig(
            baseline=self.baseline,
            focal_px=self.focal_px,
            image_width=self.image_width,
            image_height=self.image_height,
            cx=self.cx,
            pixel_sigma=self.pixel_sigma,
            pose=tuple(pose),
        )

    def looking_at(self, position: Sequence[float], target: Sequence[float]) -> StereoRig:
        """The rig at ``position`` with its optical axis through ``target``."""
        h = float(heading_towards(position, target))
        return self.with_pose((float(position[0]), float(position[1]), h))

    @property
    def rotation(self) -> np.ndarray:
        """2x2 matrix taking rig-frame vectors to world vectors."""
        return _rotation(self.pose[2])

    def to_local(self, point: Any) -> np.ndarray:
        """World point(s) (..., 2) to rig-frame ``(x', z')``."""
        xl, zl = world_to_local(point, np.asarray(self.pose))
        return np.stack([xl, zl], -1)

    def to_world(self, local: Any) -> np.ndarray:
        """Rig-frame point(s) (..., 2) to world coordinates."""
        loc = np.asarray(local, dtype=float)
        return np.asarray(self.pose[:2]) + loc @ self.rotation.T

    def lens_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions of the left and right lens centers."""
        return self.to_world([-self.baseline / 2, 0.0]), self.to_world([self.baseline / 2, 0.0])

    # -- projection and triangulation
    def _local_checked(self, point: Any) -> np.ndarray:
        loc = self.to_local(point)
        if loc.shape[-1:] != (2,):
            raise InvalidProblem(f"points must have shape (..., 2), got {np.shape(point)}")
        if np.any(~(loc[..., 1] > 0)):
            bad = np.asarray(point, float).reshape(-1, 2)[np.argmin(loc.reshape(-1, 2)[:, 1])]
            raise InvalidProblem(
                f"point {bad.tolist()} is not in front of the rig at pose {list(self.pose)} "
                "(depth must be > 0)"
            )
        return loc

    def project(self, point: Any) -> tuple[Any, Any]:
        """Image columns ``(X_L, X_R)`` of world point(s) (..., 2).

        Raises
        ------
        InvalidProblem
            If a point is on or behind the plane of the lens centers.
        """
        loc = self._local_checked(point)
        f, b = self.focal_px, self.baseline
        xl = self.cx + f * (loc[..., 0] + b / 2) / loc[..., 1]
        xr = self.cx + f * (loc[..., 0] - b / 2) / loc[..., 1]
        if np.ndim(xl) == 0:
            return float(xl), float(xr)
        return xl, xr

    def disparity(self, point: Any) -> Any:
        """Disparity :math:`X_L - X_R = f b / z'` of world point(s)."""
        loc = self._local_checked(point)
        d = self.focal_px * self.baseline / loc[..., 1]
        return float(d) if np.ndim(d) == 0 else d

    def triangulate(self, X_L: Any, X_R: Any) -> np.ndarray:
        """World point(s) seen at columns ``X_L`` and ``X_R`` (broadcast).

        Raises
        ------
        InvalidProblem
            If a disparity ``X_L - X_R`` is not positive (the point would be at
            infinity or behind the rig).
        """
        xl = np.asarray(X_L, dtype=float)
        xr = np.asarray(X_R, dtype=float)
        d = xl - xr
        if np.any(~(d > 0)):
            raise InvalidProblem(
                f"disparity X_L - X_R must be > 0, got {np.asarray(d).ravel()[np.argmin(d)]!r}"
            )
        f, b = self.focal_px, self.baseline
        z = f * b / d
        x = b * ((xl - self.cx) + (xr - self.cx)) / (2 * d)
        return self.to_world(np.stack([x, z], -1))

    def point_covariance(self, point: Any) -> np.ndarray:
        """Linearized covariance (2, 2) in the world frame of the triangulated ``point``.

        Notes
        -----
        :math:`\\Sigma = R J \\operatorname{diag}(\\sigma^2, \\sigma^2) J^T R^T`,
        see :func:`local_covariance` (section V.A).

        Raises
        ------
        InvalidProblem
            If the point is not in front of the rig.
        """
        loc = self._local_checked(point)
        cov = local_covariance(
            loc[..., 0],
            loc[..., 1],
            baseline=self.baseline,
            focal_px=self.focal_px,
            sigma_l=self.pixel_sigma,
            sigma_r=self.pixel_sigma,
        )
        r = self.rotation
        return r @ cov @ r.T

    def measure(self, point: Any, rng: Any = None) -> GaussianBelief:
        """The normal belief of section V.A for an observation of ``point``.

        Without ``rng`` the mean is the point itself (the prediction); with a
        generator or seed, Gaussian pixel noise of ``pixel_sigma`` is added to
        :math:`X_L, X_R` and the noisy pair is triangulated (a simulated
        measurement; the covariance is linearized at the measured point).
        """
        p = np.asarray(point, dtype=float)
        if rng is not None:
            g = np.random.default_rng(rng)
            xl, xr = self.project(p)
            n = g.normal(0.0, self.pixel_sigma, 2)
            p = self.triangulate(xl + n[0], xr + n[1])
        return GaussianBelief(p, self.point_covariance(p))

    def in_image(self, X: Any) -> Any:
        """Whether column(s) ``X`` fall inside the image, ``-0.5 <= X < width - 0.5``."""
        x = np.asarray(X, dtype=float)
        return (x >= -0.5) & (x < self.image_width - 0.5)

    def visible(self, point: Any) -> Any:
        """Whether point(s) are in front of the rig and inside both images (vectorized)."""
        loc = self.to_local(point)
        f, b = self.focal_px, self.baseline
        with np.errstate(divide="ignore", invalid="ignore"):
            zs = np.where(loc[..., 1] > 0, loc[..., 1], np.nan)
            xl = self.cx + f * (loc[..., 0] + b / 2) / zs
            xr = self.cx + f * (loc[..., 0] - b / 2) / zs
        out = (loc[..., 1] > 0) & self.in_image(xl) & self.in_image(xr)
        return bool(out) if np.ndim(out) == 0 else out

    def visible_from(self, point: Any, poses: Any) -> np.ndarray:
        """Vectorized :meth:`visible` of one or many points from many poses (..., 3)."""
        xl_, zl_ = world_to_local(point, poses)
        f, b = self.focal_px, self.baseline
        with np.errstate(divide="ignore", invalid="ignore"):
            zs = np.where(zl_ > 0, zl_, np.nan)
            xl = self.cx + f * (xl_ + b / 2) / zs
            xr = self.cx + f * (xl_ - b / 2) / zs
        return (zl_ > 0) & self.in_image(xl) & self.in_image(xr)


def point_covariances(point: Any, poses: Any, rig: StereoRig | None = None) -> np.ndarray:
    """World covariances (..., 2, 2) of ``point`` triangulated from many ``poses`` (..., 3).

    Vectorized over the viewpoints (no Python loop); ``point`` may also be an
    array (..., 2) broadcast against ``poses``.  Entries for poses that have
    the point on or behind their lens plane are NaN.  ``rig`` gives the
    intrinsics (default :class:`StereoRig()`).

    Examples
    --------
    >>> rig = StereoRig()
    >>> covs = point_covariances((0.0, 2.0), [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], rig)
    >>> covs.shape
    (2, 2, 2)
    >>> bool(np.allclose(covs[0], rig.point_covariance((0.0, 2.0))))
    True
    """
    rig = StereoRig() if rig is None else rig
    q = np.asarray(poses, dtype=float)
    if q.shape[-1:] != (3,):
        raise InvalidProblem(f"poses must have shape (..., 3), got {q.shape}")
    xl, zl = world_to_local(point, q)
    cov = local_covariance(
        xl,
        zl,
        baseline=rig.baseline,
        focal_px=rig.focal_px,
        sigma_l=rig.pixel_sigma,
        sigma_r=rig.pixel_sigma,
    )
    r = _rotation(np.broadcast_to(q[..., 2], xl.shape))
    return r @ cov @ np.swapaxes(r, -1, -2)


def fuse_views(beliefs: Sequence[GaussianBelief]) -> GaussianBelief:
    """Gaussian product of the measurements of one point from several views (eq. 2).

    Fusion goes through the core :meth:`GaussianBelief.update` (a Kalman update).

    Raises
    ------
    InvalidProblem
        If ``beliefs`` is empty.
    """
    items = list(beliefs)
    if not items:
        raise InvalidProblem("fuse_views needs at least one belief, got none")
    out = items[0]
    for b in items[1:]:
        out = out.update(b)[0]
    return out


# ------------------------------------------------------ distance (eq. 4)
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
    """
    delta = np.asarray(b1.mean) - np.asarray(b2.mean)
    dist = float(np.linalg.norm(delta))
    if dist == 0.0:
        raise InvalidProblem("the two means coincide; linearization of the distance is undefined")
    g = delta / dist
    return dist, float(g @ (b1.cov + b2.cov) @ g)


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


def _support_width_from_covs(
    delta: np.ndarray, s1: np.ndarray, s2: np.ndarray, k_sigma: float, n_angles: int
) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest :math:`\\|x_1 - x_2\\|` over the k-sigma ellipses (vectorized).

    The set of differences is the Minkowski sum of the two ellipses shifted by
    ``delta``; its support function is
    :math:`h(u) = u \\cdot \\Delta + k (\\sqrt{u^T S_1 u} + \\sqrt{u^T S_2 u})`.
    The largest norm is :math:`\\max_u h(u)` and the distance of the origin to
    the set is :math:`\\max(0, \\max_u [u \\cdot \\Delta - k(\\ldots)])`.
    """
    a = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    u = np.stack([np.sin(a), np.cos(a)], -1)  # (A, 2)
    uu = np.stack([u[:, 0] ** 2, 2 * u[:, 0] * u[:, 1], u[:, 1] ** 2])  # (3, A)

    def quad(s: np.ndarray) -> np.ndarray:  # u^T S u for every direction, as one matmul
        coef = np.stack([s[..., 0, 0], s[..., 0, 1], s[..., 1, 1]], -1)
        return np.sqrt(np.maximum(coef @ uu, 0.0))

    proj = delta @ u.T
    q1, q2 = quad(np.asarray(s1)), quad(np.asarray(s2))
    spread = k_sigma * (q1 + q2)
    dmax = np.max(proj + spread, axis=-1)
    dmin = np.maximum(np.max(proj - spread, axis=-1), 0.0)
    return dmax, dmin


def distance_support_width(
    b1: GaussianBelief, b2: GaussianBelief, *, k_sigma: float = 3.0, n_angles: int = 720
) -> float:
    """Largest minus smallest distance over the ``k_sigma`` ellipses (the Fig. 4 measure)."""
    dmax, dmin = _support_width_from_covs(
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
    :func:`distance_distribution_grid` with ``grid_options``.
    """
    if method not in ("linear", "grid"):
        raise InvalidProblem(f"method must be 'linear' or 'grid', got {method!r}")
    m1, m2 = _as_mixture(b1), _as_mixture(b2)
    total = 0.0
    for w1, c1 in zip(m1.weights, m1.components, strict=True):
        for w2, c2 in zip(m2.weights, m2.components, strict=True):
            if method == "linear":
                mean, var = distance_distribution_linear(c1, c2)
                p = float(stats.norm.sf(W, loc=mean, scale=math.sqrt(var)))
            else:
                d, pr = distance_distribution_grid(c1, c2, **grid_options)
                p = float(pr[d >= W].sum())
            total += float(w1 * w2) * p
    return total


# ------------------------------------------------------ Fig. 4 map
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
        s1 = _posterior_cov(s1, prior[0].cov)
        s2 = _posterior_cov(s2, prior[1].cov)
    delta = np.broadcast_to(p1 - p2, gx.shape + (2,))
    dmax, dmin = _support_width_from_covs(delta, s1, s2, k_sigma, n_angles)
    g = (p1 - p2) / np.linalg.norm(p1 - p2)
    var = np.einsum("i,...ij,j->...", g, s1 + s2, g)
    width = np.where(vis, dmax - dmin, np.nan)
    width95 = np.where(vis, 2 * stats.norm.ppf(0.975) * np.sqrt(var), np.nan)
    return UncertaintyMap(
        xs=xs,
        zs=zs,
        width=width,
        width95=width95,
        visible=vis,
        k_sigma=float(k_sigma),
        features=(tuple(p1.tolist()), tuple(p2.tolist())),
    )


def _posterior_cov(obs: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """Covariance of the product of normals, :math:`(P^{-1} + R^{-1})^{-1}`, vectorized."""
    inv_o, _ = _sym_inv2(obs)
    inv_p = np.linalg.inv(np.asarray(prior, dtype=float))
    post, _ = _sym_inv2(inv_o + inv_p)
    return post
