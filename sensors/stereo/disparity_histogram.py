"""The local disparity histogram (LDH) of edge features (section V.B, steps 1 and 2).

Miura and Shirai match edge features of the left image with those of the right
image by a local disparity histogram (their ref. [10]):

1. every edge feature of the left image gets candidate partners in the right
   image on the same row, within the disparity range, whose contrast and
   direction are similar (:func:`edge_map`, :func:`candidate_volume`);
2. around each feature a window collects the candidate disparities of all the
   features inside it into a histogram, the LDH (:func:`disparity_histograms`).

An edge feature is a horizontal maximum of the gradient's horizontal
component, steep enough (``min_contrast``) and not too close to the row
direction (``max_slant``: near-horizontal edges carry no horizontal
disparity); its position is refined to sub-pixel precision by a parabola
through the gradient maxima.  The window is centered on each feature (the
limit of overlapping windows at stride one).  How the histogram becomes
hypotheses is :mod:`.hypotheses`'s; the whole matcher is :mod:`.ldh`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from beliefplan.errors import ImageError

from .limits import check_pixels
from .match_options import MatchOptions

__all__ = ["check_pair", "EdgeMap", "edge_map", "candidate_volume", "disparity_histograms"]


# ------------------------------------------------------------ validation
def check_pair(left: Any, right: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate a grayscale pair and return float32 copies.

    Raises
    ------
    ImageError
        If an image is not a numeric 2-D array, is empty or larger than
        :data:`~.limits.MAX_PIXELS`, holds NaN or infinities, or the two
        differ in shape.
    """
    out = []
    for name, img in (("left", left), ("right", right)):
        if img is None:
            raise ImageError(f"{name} image is None (unreadable file?)")
        arr = np.asarray(img)
        if arr.dtype == bool or not (
            np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)
        ):
            raise ImageError(f"{name} image must be a numeric array, got dtype {arr.dtype}")
        if arr.ndim != 2:
            hint = " (convert colour images to grayscale)" if arr.ndim == 3 else ""
            raise ImageError(
                f"{name} image must be 2-D grayscale, got shape {arr.shape}{hint}"
            )
        if arr.size == 0:
            raise ImageError(f"{name} image is empty, shape {arr.shape}")
        check_pixels(arr.shape[0], arr.shape[1], what=f"{name} image")
        if np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
            raise ImageError(f"{name} image contains NaN or infinite values")
        out.append(arr.astype(np.float32))
    if out[0].shape != out[1].shape:
        raise ImageError(
            f"left and right images differ in size: {out[0].shape} vs {out[1].shape}"
        )
    return out[0], out[1]


# ------------------------------------------------------------ edges
@dataclass(frozen=True)
class EdgeMap:
    """The edge features of one image.

    Attributes
    ----------
    mask : ndarray of bool, shape (H, W)
        True at an edge feature.
    mag : ndarray of float32, shape (H, W)
        Gradient magnitude (the feature's contrast).
    angle : ndarray of float32, shape (H, W)
        Gradient direction (radians).
    subpix : ndarray of float32, shape (H, W)
        Sub-pixel offset of the edge along the row, in (-0.5, 0.5).
    """

    mask: np.ndarray
    mag: np.ndarray
    angle: np.ndarray
    subpix: np.ndarray

    def band(self, start: int, stop: int) -> EdgeMap:
        """The edge features of rows ``start:stop`` (views, no copy).

        Features are found along the rows, so a band of an image's edge map
        is the same as the edge map of that band.
        """
        return EdgeMap(
            self.mask[start:stop], self.mag[start:stop],
            self.angle[start:stop], self.subpix[start:stop],
        )


def edge_map(img: np.ndarray, opt: MatchOptions) -> EdgeMap:
    """The edge features of a float32 grayscale image (smoothed by ``opt.blur_sigma`` first)."""
    if opt.blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), opt.blur_sigma)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
    mag = cv2.magnitude(gx, gy)
    angle = np.arctan2(gy, gx)
    ax = np.abs(gx)
    left = np.zeros_like(ax)
    right = np.zeros_like(ax)
    left[:, 1:] = ax[:, :-1]
    right[:, :-1] = ax[:, 1:]
    mask = (
        (ax >= left)
        & (ax > right)
        & (mag >= opt.min_contrast)
        & (ax >= math.cos(opt.max_slant) * mag)
    )
    mask[:, 0] = False
    mask[:, -1] = False
    den = left - 2 * ax + right
    with np.errstate(divide="ignore", invalid="ignore"):
        sub = np.where(den < 0, 0.5 * (left - right) / den, 0.0)
    sub = np.clip(np.nan_to_num(sub), -0.5, 0.5).astype(np.float32)
    return EdgeMap(mask, mag, angle.astype(np.float32), sub)


def candidate_volume(el: EdgeMap, er: EdgeMap, opt: MatchOptions) -> np.ndarray:
    """Boolean volume (n_disp, H, W): right pixel (r, c - d) is a candidate of left (r, c).

    A candidate is a right edge feature on the same row whose contrast differs
    by at most ``opt.contrast_tol`` (relative) and whose gradient direction
    differs by at most ``opt.angle_tol``; disparity ``d`` runs over
    ``opt.disparity_range``.  Works on the list of left edge pixels, one
    vectorized pass per disparity; disparities of ``W`` or more have no
    partner in the image and stay empty.  Each row is matched on its own, so
    the volume of a band of rows (:meth:`EdgeMap.band`) is that band of the
    whole image's volume.
    """
    lo, hi = opt.disparity_range
    h, w = el.mask.shape
    cand = np.zeros((hi - lo + 1, h, w), dtype=bool)
    r, c = np.nonzero(el.mask)
    mag_l, ang_l = el.mag[r, c], el.angle[r, c]
    for k, d in enumerate(range(lo, min(hi, w - 1) + 1)):
        cr = c - d
        ok = cr >= 0
        rr, cc, crr = r[ok], c[ok], cr[ok]
        ok2 = er.mask[rr, crr]
        rr, cc, crr = rr[ok2], cc[ok2], crr[ok2]
        a = mag_l[ok][ok2]
        b = er.mag[rr, crr]
        good = np.abs(a - b) <= opt.contrast_tol * np.maximum(a, b)
        dang = np.abs(np.mod(ang_l[ok][ok2] - er.angle[rr, crr] + np.pi, 2 * np.pi) - np.pi)
        good &= dang <= opt.angle_tol
        cand[k, rr[good], cc[good]] = True
    return cand


def disparity_histograms(
    cand: np.ndarray, rows: np.ndarray, cols: np.ndarray, opt: MatchOptions
) -> np.ndarray:
    """LDH (n_features, n_disp) of windows centered on the features.

    Bin ``k`` of feature ``i`` counts the candidates at disparity index ``k``
    in the ``opt.window`` (height, width) around pixel ``(rows[i], cols[i])``
    of the :func:`candidate_volume` ``cand``; pixels outside ``cand`` count
    as empty.
    """
    wh, ww = opt.window
    out = np.zeros((rows.size, cand.shape[0]), dtype=np.float32)
    for k in range(cand.shape[0]):
        if rows.size == 0 or not cand[k].any():
            continue
        box = cv2.boxFilter(
            cand[k].astype(np.float32),
            -1,
            (ww, wh),
            normalize=False,
            borderType=cv2.BORDER_CONSTANT,
        )
        out[:, k] = box[rows, cols]
    return np.rint(out)
