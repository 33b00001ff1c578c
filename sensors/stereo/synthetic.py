"""Random rectified stereo pairs with exact ground-truth disparity (held-out data for the matcher).

A scene is a stack of planar layers seen by a rectified pair.  Layer ``i``
has the disparity plane :math:`d_i(x, y) = a_i + b_i x + c_i y` in left-image
coordinates (``x`` the column, ``y`` the row, both at pixel centres), a
support (the whole plane for the background, an ellipse or a rotated
rectangle for the others) and a texture :math:`T_i(x, y)` painted on the
surface in those same coordinates.  A left sample ``(x, y)`` shows, of the
layers whose support holds it, the one of largest disparity (the nearest).  A
right sample ``(x', y)`` sees on layer ``i`` the point whose left column
solves :math:`x - d_i(x, y) = x'`, that is :math:`x = (x' + a_i + c_i y) / (1 -
b_i)`; of the layers whose support holds that point it shows the nearest, with
the intensity :math:`T_i(x, y)`.  The left disparity is therefore exact,
:math:`d_{top}(x, y)`, with occlusions and slants (a slanted layer is
foreshortened by :math:`1 / (1 - b_i)` in the right view); like Middlebury's
ground truth it is also given where the right view does not see the point.

Each image is rendered ``supersample`` x ``supersample`` samples per pixel and
averaged, blurred by a Gaussian (the camera's spread), given its camera's gain,
offset and noise, and rounded to uint8.  The textures mix smooth value noise at
two scales with sharp-edged blobs (thresholded noise), so edges run in every
direction.  :func:`synthetic_pair` draws one scene from a seed;
:func:`synthetic_set` draws many.

This data is independent of the Middlebury motorcycle pair that
:mod:`.validate` scores on, so matcher settings chosen on it are not fitted to
that pair (``benchmarks/studies/stereo/select_match_options.py``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from beliefplan.errors import InvalidProblem

__all__ = ["Layer", "SyntheticPair", "render_layers", "synthetic_pair", "synthetic_set", "texture"]


@dataclass(frozen=True)
class Layer:
    """A planar textured surface: disparity ``a + b x + c y`` over a support, in left-image pixels.

    Attributes
    ----------
    a, b, c : float
        The disparity plane (``|b| < 1``: the surface is seen by both cameras).
    shape : {"all", "ellipse", "rectangle"}
        The support: everywhere, or an ellipse / rectangle of centre ``(cx, cy)``,
        half-axes ``(rx, ry)`` and rotation ``angle`` (radians).
    cx, cy, rx, ry, angle : float
    texture_seed : int
        Seed of the texture (its noise grids and amplitudes).
    """

    a: float
    b: float = 0.0
    c: float = 0.0
    shape: str = "all"
    cx: float = 0.0
    cy: float = 0.0
    rx: float = 1.0
    ry: float = 1.0
    angle: float = 0.0
    texture_seed: int = 0

    def __post_init__(self) -> None:
        if not abs(self.b) < 1.0:
            raise InvalidProblem(f"layer slant b must satisfy |b| < 1, got {self.b!r}")
        if self.shape not in ("all", "ellipse", "rectangle"):
            raise InvalidProblem(f"layer shape must be all, ellipse or rectangle, got {self.shape!r}")

    def disparity(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The disparity plane at left-image points ``(x, y)``."""
        return self.a + self.b * x + self.c * y

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where left-image point ``(x, y)`` lies in the support."""
        if self.shape == "all":
            return np.ones(np.broadcast(x, y).shape, dtype=bool)
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        u = ((x - self.cx) * cos + (y - self.cy) * sin) / self.rx
        v = (-(x - self.cx) * sin + (y - self.cy) * cos) / self.ry
        if self.shape == "ellipse":
            return u * u + v * v <= 1.0
        return (np.abs(u) <= 1.0) & (np.abs(v) <= 1.0)

    def left_column(self, x_right: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The left column ``x`` of the point seen at right column ``x_right`` (``x - d = x_right``)."""
        return (x_right + self.a + self.c * y) / (1.0 - self.b)


@dataclass(frozen=True, eq=False)
class SyntheticPair:
    """A rendered pair and its truth: left pixel ``(r, c)`` matches right ``(r, c - disparity[r, c])``.

    Attributes
    ----------
    left, right : ndarray of uint8, shape (H, W)
    disparity : ndarray of float, shape (H, W)
        Exact disparity of the surface seen at each left pixel centre.
    disparity_range : (int, int)
        ``floor(min) - 1 .. ceil(max) + 1`` of ``disparity`` (as :mod:`.validate` sets it).
    layers : tuple of Layer
    seed : int or None
    """

    left: np.ndarray
    right: np.ndarray
    disparity: np.ndarray
    disparity_range: tuple[int, int]
    layers: tuple[Layer, ...]
    seed: int | None = None


def _value_noise(rng: np.random.Generator, x: np.ndarray, y: np.ndarray, scale: float) -> np.ndarray:
    """Smooth noise in [0, 1] of feature size ``scale`` px: a random grid, smoothstep-interpolated."""
    n = 64
    grid = rng.random((n, n))
    ox, oy = rng.uniform(0, n, 2)
    u, v = x / scale + ox, y / scale + oy
    i, j = np.floor(u), np.floor(v)
    fu, fv = u - i, v - j
    fu, fv = fu * fu * (3 - 2 * fu), fv * fv * (3 - 2 * fv)
    i0, j0 = i.astype(np.int64) % n, j.astype(np.int64) % n
    i1, j1 = (i0 + 1) % n, (j0 + 1) % n
    top = grid[j0, i0] * (1 - fu) + grid[j0, i1] * fu
    bottom = grid[j1, i0] * (1 - fu) + grid[j1, i1] * fu
    return top * (1 - fv) + bottom * fv


def texture(seed: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The gray level of texture ``seed`` at surface points ``(x, y)`` (left-image pixels).

    A base level, smooth noise at a coarse and a fine scale, and sharp-edged
    blobs (value noise thresholded at one half), each with its amplitude and
    scale drawn from ``seed``: the same ``seed`` and points give the same levels.
    """
    rng = np.random.default_rng(seed)
    base = rng.uniform(70.0, 180.0)
    coarse_amp, coarse_scale = rng.uniform(15.0, 45.0), rng.uniform(10.0, 30.0)
    fine_amp, fine_scale = rng.uniform(5.0, 20.0), rng.uniform(2.0, 5.0)
    blob_amp, blob_scale = rng.uniform(25.0, 80.0) * rng.choice([-1.0, 1.0]), rng.uniform(5.0, 25.0)
    out = base + coarse_amp * (_value_noise(rng, x, y, coarse_scale) - 0.5)
    out += fine_amp * (_value_noise(rng, x, y, fine_scale) - 0.5)
    out += blob_amp * (_value_noise(rng, x, y, blob_scale) > 0.5)
    return out


def _view(
    layers: tuple[Layer, ...], xs: np.ndarray, ys: np.ndarray, right: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Intensity and disparity of the nearest layer at samples ``(xs, ys)`` of one view."""
    best_d = np.full(xs.shape, -np.inf)
    level = np.zeros(xs.shape)
    for layer in layers:
        x = layer.left_column(xs, ys) if right else xs
        on = layer.covers(x, ys)
        d = layer.disparity(x, ys)
        near = on & (d > best_d)
        if not near.any():
            continue
        best_d[near] = d[near]
        level[near] = texture(layer.texture_seed, x[near], ys[near])
    return level, best_d


def render_layers(
    layers: tuple[Layer, ...] | list[Layer],
    shape: tuple[int, int],
    *,
    supersample: int = 3,
    blur_sigma: float = 0.7,
    gain: tuple[float, float] = (1.0, 1.0),
    offset: tuple[float, float] = (0.0, 0.0),
    noise_sigma: float = 1.5,
    rng: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render ``(left, right, disparity)`` of a stack of layers (see the module docstring).

    ``gain`` and ``offset`` are those of the left and the right camera,
    ``noise_sigma`` the Gaussian noise of each (gray levels, before rounding);
    ``blur_sigma`` 0 renders without blur, ``noise_sigma`` 0 without noise.
    Raises :class:`InvalidProblem` if no layer covers every left pixel centre
    (the truth would have holes).
    """
    layers = tuple(layers)
    h, w = shape
    if supersample < 1:
        raise InvalidProblem(f"supersample must be >= 1, got {supersample!r}")
    gen = np.random.default_rng(rng)
    ss = supersample
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    ys = (np.arange(h)[:, None] + sub[None, :]).reshape(-1, 1)  # (h ss, 1)
    xs = (np.arange(w)[:, None] + sub[None, :]).reshape(1, -1)  # (1, w ss)
    xs, ys = np.broadcast_arrays(xs, ys)
    images = []
    for cam, right in enumerate((False, True)):
        level, _ = _view(layers, xs, ys, right)
        img = level.reshape(h, ss, w, ss).mean(axis=(1, 3))
        if blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
        img = gain[cam] * img + offset[cam]
        if noise_sigma > 0:
            img = img + gen.normal(0.0, noise_sigma, img.shape)
        images.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    yc, xc = np.mgrid[0:h, 0:w].astype(float)
    _, disparity = _view(layers, xc, yc, False)
    if not np.all(np.isfinite(disparity)):
        raise InvalidProblem("no layer covers every left pixel: give a layer of shape 'all'")
    return images[0], images[1], disparity


def synthetic_pair(
    seed: int,
    *,
    shape: tuple[int, int] = (240, 360),
    disparity_limits: tuple[float, float] = (4.0, 48.0),
    n_layers: tuple[int, int] = (2, 5),
) -> SyntheticPair:
    """A random scene from ``seed``: a slanted background and 2-5 slanted patches in front of it.

    The background's disparity lies in the lower part of ``disparity_limits``,
    each patch (an ellipse or a rotated rectangle of 25-150 px half-axes) has a
    larger mean disparity, and every plane stays within the limits over the
    image (slopes up to 0.12 px/px across the rows, 0.08 down the columns).
    The cameras differ by a gain of 0.92-1.08 and an offset of up to 6 gray
    levels, and each has noise of 1-3 gray levels and a blur of 0.5-1.0 px.
    """
    rng = np.random.default_rng(seed)
    h, w = shape
    lo, hi = disparity_limits
    corners_x, corners_y = np.array([0.0, w - 1, 0.0, w - 1]), np.array([0.0, 0.0, h - 1, h - 1])

    def plane(centre: float, bmax: float, cmax: float, x0: float, y0: float) -> tuple[float, float, float]:
        b, c = rng.uniform(-bmax, bmax), rng.uniform(-cmax, cmax)
        d = centre + b * (corners_x - x0) + c * (corners_y - y0)
        # shrink the slopes until the plane stays in the limits over the image
        excess = max(0.0, float(d.max()) - hi, lo - float(d.min()))
        if excess > 0:
            span = float(np.abs(d - centre).max())
            k = max(0.0, 1.0 - excess / span) if span > 0 else 0.0
            b, c = b * k, c * k
        return centre - b * x0 - c * y0, b, c

    a, b, c = plane(rng.uniform(lo + 1.0, lo + 0.35 * (hi - lo)), 0.06, 0.04, w / 2, h / 2)
    layers = [Layer(a, b, c, texture_seed=int(rng.integers(0, 2**31)))]
    for _ in range(int(rng.integers(n_layers[0], n_layers[1] + 1))):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        bg = layers[0].disparity(np.array(cx), np.array(cy))
        centre = rng.uniform(min(float(bg) + 3.0, hi - 1.0), hi - 1.0)
        a, b, c = plane(centre, 0.12, 0.08, cx, cy)
        layers.append(Layer(
            a, b, c, shape=str(rng.choice(["ellipse", "rectangle"])), cx=cx, cy=cy,
            rx=rng.uniform(25.0, 150.0), ry=rng.uniform(25.0, 150.0),
            angle=rng.uniform(0.0, math.pi), texture_seed=int(rng.integers(0, 2**31)),
        ))
    gain = (1.0, rng.uniform(0.92, 1.08))
    offset = (0.0, rng.uniform(-6.0, 6.0))
    left, right, disparity = render_layers(
        tuple(layers), shape, blur_sigma=rng.uniform(0.5, 1.0), gain=gain, offset=offset,
        noise_sigma=rng.uniform(1.0, 3.0), rng=rng,
    )
    d_lo = max(0, int(math.floor(float(disparity.min()))) - 1)
    d_hi = int(math.ceil(float(disparity.max()))) + 1
    return SyntheticPair(left, right, disparity, (d_lo, d_hi), tuple(layers), seed)


def synthetic_set(seeds: range | list[int], **kwargs: Any) -> Iterator[SyntheticPair]:
    """:func:`synthetic_pair` of each seed, one at a time."""
    for s in seeds:
        yield synthetic_pair(int(s), **kwargs)
