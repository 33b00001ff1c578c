"""A parallel stereo rig in the paper's 2-D world: frames, projection, triangulation (section V.A).

The world is the plane of points :math:`(x, z)`: :math:`z` forward (depth),
:math:`x` to the right.  A rig pose is :math:`(x, z, \\theta)` where
:math:`\\theta` is the angle of the optical axis measured from :math:`+z`
toward :math:`+x`.  In the rig frame a point :math:`(x', z')` is seen by two
parallel pinhole cameras whose lens centers sit at :math:`x' = \\mp b/2`:

.. math::

    X_L = c_x + f \\frac{x' + b/2}{z'}, \\qquad
    X_R = c_x + f \\frac{x' - b/2}{z'}, \\qquad
    D = X_L - X_R = \\frac{f b}{z'}.

Triangulation inverts these equations.  Its linearized error, the 2-D normal
of a measured point, is computed in the rig frame by
:func:`~sensors.stereo.covariance.local_covariance` and rotated into the world
here: :math:`\\Sigma = R \\Sigma' R^T` with :math:`R` the rig's
:func:`rotation` (:meth:`StereoRig.point_covariance` for one pose,
:func:`point_covariances` for many at once).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np

from beliefplan.beliefs import GaussianBelief
from beliefplan.errors import InvalidProblem

from .covariance import QUANTIZATION_SIGMA, local_covariance

__all__ = [
    "StereoRig",
    "point_covariances",
    "rotation",
    "heading_towards",
    "world_to_local",
]


# ----------------------------------------------------------------- frames
def rotation(heading: Any) -> np.ndarray:
    """Rotation matrices (..., 2, 2) taking rig-frame vectors to world vectors.

    Parameters
    ----------
    heading : array_like
        Angle(s) of the optical axis, radians from +z toward +x.

    Examples
    --------
    The optical axis :math:`(0, 1)` of a rig with heading :math:`\\pi/2` points along +x:

    >>> (rotation(math.pi / 2) @ [0.0, 1.0]).round(12).tolist()
    [1.0, 0.0]
    """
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
    """Rig-frame coordinates ``(x', z')`` of ``point`` seen from ``poses`` (..., 3), broadcast.

    Examples
    --------
    >>> xl, zl = world_to_local([1.0, 1.0], [0.0, 0.0, math.pi / 2])
    >>> round(float(xl), 12), round(float(zl), 12)
    (-1.0, 1.0)
    """
    p = np.asarray(point, dtype=float)
    q = np.asarray(poses, dtype=float)
    dx = p[..., 0] - q[..., 0]
    dz = p[..., 1] - q[..., 1]
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    return c * dx - s * dz, s * dx + c * dz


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
        :data:`~sensors.stereo.covariance.QUANTIZATION_SIGMA` (:math:`\\sqrt{1/12}`)
        is the uniform quantization of one pixel.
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
    pixel_sigma: float = QUANTIZATION_SIGMA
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
        # three numbers: checked by __post_init__
        return replace(self, pose=cast("tuple[float, float, float]", tuple(pose)))

    def looking_at(self, position: Sequence[float], target: Sequence[float]) -> StereoRig:
        """The rig at ``position`` with its optical axis through ``target``."""
        h = float(heading_towards(position, target))
        return self.with_pose((float(position[0]), float(position[1]), h))

    @property
    def rotation(self) -> np.ndarray:
        """2x2 matrix taking rig-frame vectors to world vectors (:func:`rotation` of the heading)."""
        return rotation(self.pose[2])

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

    def local_columns(self, xl: Any, zl: Any) -> tuple[np.ndarray, np.ndarray]:
        """Image columns ``(X_L, X_R)`` of rig-frame point(s) ``(x', z')``, vectorized, unchecked.

        Points on or behind the lens plane (:math:`z' \\le 0`) give NaN instead
        of an error, so a whole grid of viewpoints can be projected at once.

        Examples
        --------
        >>> [float(v) for v in StereoRig().local_columns(0.0, 2.0)]
        [345.0, 295.0]
        """
        x = np.asarray(xl, dtype=float)
        z = np.asarray(zl, dtype=float)
        f, b = self.focal_px, self.baseline
        with np.errstate(divide="ignore", invalid="ignore"):
            zs = np.where(z > 0, z, np.nan)
            return self.cx + f * (x + b / 2) / zs, self.cx + f * (x - b / 2) / zs

    def project(self, point: Any) -> tuple[Any, Any]:
        """Image columns ``(X_L, X_R)`` of world point(s) (..., 2).

        Raises
        ------
        InvalidProblem
            If a point is on or behind the plane of the lens centers.
        """
        loc = self._local_checked(point)
        xl, xr = self.local_columns(loc[..., 0], loc[..., 1])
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

    # -- the measured point as a 2-D normal
    def point_covariance(self, point: Any) -> np.ndarray:
        """Linearized covariance (2, 2) in the world frame of the triangulated ``point``.

        Notes
        -----
        :math:`\\Sigma = R J \\operatorname{diag}(\\sigma^2, \\sigma^2) J^T R^T`,
        see :func:`~sensors.stereo.covariance.local_covariance` (section V.A).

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

    # -- visibility
    def in_image(self, X: Any) -> Any:
        """Whether column(s) ``X`` fall inside the image, ``-0.5 <= X < width - 0.5``."""
        x = np.asarray(X, dtype=float)
        return (x >= -0.5) & (x < self.image_width - 0.5)

    def visible(self, point: Any) -> Any:
        """Whether point(s) are in front of the rig and inside both images (vectorized)."""
        loc = self.to_local(point)
        xl, xr = self.local_columns(loc[..., 0], loc[..., 1])
        out = (loc[..., 1] > 0) & self.in_image(xl) & self.in_image(xr)
        return bool(out) if np.ndim(out) == 0 else out

    def visible_from(self, point: Any, poses: Any) -> np.ndarray:
        """Vectorized :meth:`visible` of one or many points from many poses (..., 3)."""
        x, z = world_to_local(point, poses)
        xl, xr = self.local_columns(x, z)
        return (z > 0) & self.in_image(xl) & self.in_image(xr)


def point_covariances(point: Any, poses: Any, rig: StereoRig | None = None) -> np.ndarray:
    """World covariances (..., 2, 2) of ``point`` triangulated from many ``poses`` (..., 3).

    Vectorized over the viewpoints (no Python loop); ``point`` may also be an
    array (..., 2) broadcast against ``poses``.  Entries for poses that have
    the point on or behind their lens plane are NaN.  ``rig`` gives the
    intrinsics (default :class:`StereoRig()`).

    Raises
    ------
    InvalidProblem
        If ``poses`` does not have shape (..., 3).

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
    r = rotation(np.broadcast_to(q[..., 2], xl.shape))
    return r @ cov @ np.swapaxes(r, -1, -2)
