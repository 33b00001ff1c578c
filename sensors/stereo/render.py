"""Synthetic stereo pairs of a plane world of textured boxes (the scene of Fig. 6).

Boxes are axis-aligned rectangles of the :math:`(x, z)` plane, extruded
vertically.  Each camera casts one ray per image column (``supersample`` rays
averaged, for anti-aliased edges); the first box hit gives the depth and a
texture coordinate along the box's perimeter, and rows are the same hit seen
at different heights, so a ``"random"`` texture varies vertically as well while
``"stripes"`` are vertical bars.  Stripes of period :math:`p` (world units) at
depth :math:`z` repeat every :math:`P = f p / z` pixels, which makes the LDH of
a feature on them show two or more peaks (Fig. 7).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from beliefplan.errors import InvalidProblem

from .rig import StereoRig

__all__ = ["Box", "StereoPair", "render_pair", "TEXTURES"]

TEXTURES = ("random", "stripes", "flat")


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[x_min, x_max] x [z_min, z_max]`` with a textured surface.

    Parameters
    ----------
    x_min, x_max, z_min, z_max : float
        Extent in world units (``x_min < x_max``, ``z_min < z_max``).
    texture : {"random", "stripes", "flat"}
        ``"random"``: square texels of side ``period`` with uniform random gray
        levels in ``levels``; ``"stripes"``: vertical bars alternating the two
        ``levels`` with period ``period``; ``"flat"``: the mean of ``levels``.
    period : float
        Texel size or stripe period in world units, > 0.
    seed : int
        Seed of the random texture.
    levels : (float, float)
        Gray levels (0-255).

    Examples
    --------
    >>> b = Box(-1.0, -0.2, 2.0, 2.5)
    >>> b.corners["right_front"]
    (-0.2, 2.0)
    """

    x_min: float
    x_max: float
    z_min: float
    z_max: float
    texture: str = "random"
    period: float = 0.02
    seed: int = 0
    levels: tuple[float, float] = (40.0, 215.0)

    def __post_init__(self) -> None:
        if not (self.x_min < self.x_max and self.z_min < self.z_max):
            raise InvalidProblem(
                f"box needs x_min < x_max and z_min < z_max, got "
                f"x=({self.x_min!r}, {self.x_max!r}), z=({self.z_min!r}, {self.z_max!r})"
            )
        if self.texture not in TEXTURES:
            raise InvalidProblem(f"texture must be one of {TEXTURES}, got {self.texture!r}")
        if not self.period > 0:
            raise InvalidProblem(f"period must be > 0, got {self.period!r}")

    @classmethod
    def with_stripes_px(
        cls, x_min: float, x_max: float, z_min: float, z_max: float, period_px: float,
        rig: StereoRig, **kwargs: Any,
    ) -> Box:
        """A striped box whose front shows stripes of ``period_px`` pixels from ``rig``.

        The world period is :math:`p = P z_{min} / f` (for a rig at ``z = 0``
        looking along +z).
        """
        depth = z_min - rig.pose[1]
        return cls(x_min, x_max, z_min, z_max, texture="stripes",
                   period=period_px * depth / rig.focal_px, **kwargs)

    @property
    def corners(self) -> dict[str, tuple[float, float]]:
        """World corners ``left_front`` (x_min, z_min), ``right_front``, ``left_rear``, ...

        Keys: ``left_front``, ``right_front``, ``left_rear``, ``right_rear``.

        The paper's "rightmost point of the left box" is ``right_front``.
        """
        return {
            "left_front": (self.x_min, self.z_min),
            "right_front": (self.x_max, self.z_min),
            "left_rear": (self.x_min, self.z_max),
            "right_rear": (self.x_max, self.z_max),
        }

    @property
    def perimeter(self) -> float:
        return 2 * ((self.x_max - self.x_min) + (self.z_max - self.z_min))


@dataclass(frozen=True, eq=False)
class StereoPair:
    """A rendered pair with its ground truth.

    Attributes
    ----------
    left, right : ndarray of uint8, shape (H, W)
    depth : ndarray, shape (H, W)
        Depth :math:`z'` (rig frame) of the surface seen by each left pixel, inf for background.
    disparity : ndarray, shape (H, W)
        True disparity :math:`f b / z'` of each left pixel, NaN for background.
    box_index : ndarray of int, shape (H, W)
        Index of the box seen by each left pixel, -1 for background.
    right_box_index : ndarray of int, shape (H, W)
        The same for the right image.
    rig : StereoRig
    boxes : tuple of Box
    """

    left: np.ndarray
    right: np.ndarray
    depth: np.ndarray
    disparity: np.ndarray
    box_index: np.ndarray
    right_box_index: np.ndarray
    rig: StereoRig
    boxes: tuple[Box, ...]

    def corner_pixel(self, point: Sequence[float]) -> tuple[int, float]:
        """Middle row and left-image column ``X_L`` of a world point (e.g. a box corner)."""
        xl, _ = self.rig.project(point)
        return self.rig.image_height // 2, float(xl)


def _cast(
    origin: np.ndarray, dirs: np.ndarray, boxes: Sequence[Box]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First hit of rays ``origin + t dirs`` (N, 2): (t, box index, perimeter coordinate)."""
    n = dirs.shape[0]
    best_t = np.full(n, np.inf)
    best_i = np.full(n, -1)
    best_s = np.zeros(n)
    dx = np.where(np.abs(dirs[:, 0]) < 1e-15, 1e-15, dirs[:, 0])
    dz = np.where(np.abs(dirs[:, 1]) < 1e-15, 1e-15, dirs[:, 1])
    for i, b in enumerate(boxes):
        tx1, tx2 = (b.x_min - origin[0]) / dx, (b.x_max - origin[0]) / dx
        tz1, tz2 = (b.z_min - origin[1]) / dz, (b.z_max - origin[1]) / dz
        nx, nz = np.minimum(tx1, tx2), np.minimum(tz1, tz2)
        tnear = np.maximum(nx, nz)
        tfar = np.minimum(np.maximum(tx1, tx2), np.maximum(tz1, tz2))
        hit = (tnear <= tfar) & (tnear > 0) & (tnear < best_t)
        if not hit.any():
            continue
        q = origin + tnear[:, None] * dirs
        w, h = b.x_max - b.x_min, b.z_max - b.z_min
        xface = nx > nz
        on_xmin = xface & (dx > 0)
        on_xmax = xface & ~(dx > 0)
        on_zmin = ~xface & (dz > 0)
        s = np.where(on_zmin, q[:, 0] - b.x_min, 0.0)
        s = np.where(on_xmax, w + (q[:, 1] - b.z_min), s)
        s = np.where(~xface & ~(dz > 0), w + h + (b.x_max - q[:, 0]), s)
        s = np.where(on_xmin, 2 * w + h + (b.z_max - q[:, 1]), s)
        best_t = np.where(hit, tnear, best_t)
        best_i = np.where(hit, i, best_i)
        best_s = np.where(hit, s, best_s)
    return best_t, best_i, best_s


def _texture(box: Box, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    lo, hi = box.levels
    if box.texture == "flat":
        return np.full(np.broadcast(s, y).shape, (lo + hi) / 2.0)
    if box.texture == "stripes":
        phase = np.floor(s / box.period * 2.0).astype(np.int64) % 2
        return np.broadcast_to(np.where(phase == 0, hi, lo), np.broadcast(s, y).shape)
    n_i = int(np.ceil(box.perimeter / box.period)) + 2
    n_j = 1024
    table = np.random.default_rng(box.seed).uniform(lo, hi, size=(n_i, n_j))
    i = np.clip(np.floor(s / box.period).astype(np.int64), 0, n_i - 1)
    j = np.floor(y / box.period).astype(np.int64) % n_j
    return table[i, j]


def _render_camera(
    rig: StereoRig, lens: np.ndarray, boxes: Sequence[Box], background: float, supersample: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w, h = rig.image_width, rig.image_height
    assert rig.cx is not None  # set by StereoRig.__post_init__
    ss = supersample
    cols = np.arange(w)[:, None] + (np.arange(ss)[None, :] + 0.5) / ss - 0.5  # (W, ss)
    u = (cols.ravel() - rig.cx) / rig.focal_px
    local = np.stack([u, np.ones_like(u)], -1)
    dirs = local @ rig.rotation.T
    t, idx, s = _cast(lens, dirs, boxes)
    rows = np.arange(h) - (h - 1) / 2.0
    img = np.full((h, t.size), float(background))
    for i, b in enumerate(boxes):
        m = idx == i
        if m.any():
            y = rows[:, None] * t[m][None, :] / rig.focal_px
            img[:, m] = _texture(b, s[m][None, :], y)
    img = img.reshape(h, w, ss).mean(axis=2)
    # ground truth at the pixel centers
    centre = ss // 2 if ss % 2 else None
    if centre is None:
        uc = (np.arange(w) - rig.cx) / rig.focal_px
        tc, ic, _ = _cast(lens, np.stack([uc, np.ones_like(uc)], -1) @ rig.rotation.T, boxes)
    else:
        tc, ic = t.reshape(w, ss)[:, centre], idx.reshape(w, ss)[:, centre]
    return img, tc, ic


def render_pair(
    rig: StereoRig,
    boxes: Sequence[Box],
    *,
    background: float = 128.0,
    noise_sigma: float = 1.0,
    supersample: int = 4,
    rng: Any = None,
) -> StereoPair:
    """Render the left and right images of ``boxes`` seen by ``rig``.

    Parameters
    ----------
    rig : StereoRig
    boxes : sequence of Box
    background : float
        Gray level where no box is hit.
    noise_sigma : float
        Standard deviation of Gaussian image noise (gray levels) before quantization to uint8.
    supersample : int
        Rays per column.
    rng : int or numpy.random.Generator, optional
        Source of the image noise (seed or generator).

    Returns
    -------
    StereoPair
        Images and ground truth (depth, disparity, box index per pixel).

    Examples
    --------
    >>> pair = render_pair(StereoRig(), [Box(-0.4, 0.4, 2.0, 2.3)], rng=0)
    >>> pair.left.shape, pair.left.dtype.name
    ((480, 640), 'uint8')
    >>> float(pair.disparity[240, 320])
    50.0
    """
    boxes = tuple(boxes)
    if not all(isinstance(b, Box) for b in boxes):
        raise InvalidProblem("boxes must be Box instances")
    if supersample < 1:
        raise InvalidProblem(f"supersample must be >= 1, got {supersample!r}")
    gen = np.random.default_rng(rng)
    lens_l, lens_r = rig.lens_centers()
    out = []
    for lens in (lens_l, lens_r):
        img, t, idx = _render_camera(rig, lens, boxes, background, supersample)
        if noise_sigma > 0:
            img = img + gen.normal(0.0, noise_sigma, img.shape)
        out.append((np.clip(np.rint(img), 0, 255).astype(np.uint8), t, idx))
    (left, tl, il), (right, _, ir) = out
    h = rig.image_height
    depth = np.broadcast_to(np.where(il >= 0, tl, np.inf), (h, rig.image_width)).copy()
    with np.errstate(divide="ignore"):
        disp = np.where(np.isfinite(depth), rig.focal_px * rig.baseline / depth, np.nan)
    return StereoPair(
        left=left,
        right=right,
        depth=depth,
        disparity=disp,
        box_index=np.broadcast_to(il, (h, rig.image_width)).copy(),
        right_box_index=np.broadcast_to(ir, (h, rig.image_width)).copy(),
        rig=rig,
        boxes=boxes,
    )
