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
from typing import Any, NamedTuple

import cv2
import numpy as np

from .errors import ImageError
from .limits import check_pixels
from .match_options import MatchOptions

__all__ = [
    "check_pair",
    "EdgeMap",
    "edge_map",
    "Candidates",
    "candidate_pairs",
    "candidate_volume",
    "disparity_histograms",
    "pair_histograms",
]

#: Candidate pairs tested at a time by :func:`candidate_pairs` (bounds its temporaries).
PAIR_CHUNK = 2**20

#: 2 pi as float32, the divisor that ``np.mod(x, 2 * np.pi)`` uses for a float32 ``x``.
_TWO_PI_32 = np.float32(2 * np.pi)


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
    # in place where the arrays allow (each fresh image-sized array costs a
    # page fault per 4 kB); every value is computed by the same float32
    # operations as the plain expressions in the comments
    ax = np.abs(gx, out=gx)
    left = np.empty_like(ax)
    right = np.empty_like(ax)
    left[:, 0] = 0
    left[:, 1:] = ax[:, :-1]
    right[:, -1] = 0
    right[:, :-1] = ax[:, 1:]
    test = np.empty(ax.shape, dtype=bool)
    buf = np.empty_like(ax)
    mask = np.greater_equal(ax, left)  # (ax >= left) & (ax > right) & (mag >= min_contrast)
    mask &= np.greater(ax, right, out=test)
    mask &= np.greater_equal(mag, opt.min_contrast, out=test)
    # & (ax >= cos(max_slant) * mag)
    mask &= np.greater_equal(ax, np.multiply(mag, math.cos(opt.max_slant), out=buf), out=test)
    mask[:, 0] = False
    mask[:, -1] = False
    den = np.subtract(left, np.multiply(ax, 2, out=buf), out=buf)  # left - 2 * ax + right
    den += right
    # the parabola's vertex where it has one (den < 0), else 0; the quotient is
    # taken everywhere and the other pixels zeroed by a masked copy (a select
    # by np.where or divide(where=) is several times slower)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        vertex = np.subtract(left, right, out=left)
        vertex *= 0.5
        vertex /= den
    sub = cv2.copyTo(vertex, np.less(den, 0, out=test).view(np.uint8))
    np.clip(sub, -0.5, 0.5, out=sub)
    return EdgeMap(mask, mag, angle.astype(np.float32, copy=False), sub)


class Candidates(NamedTuple):
    """The candidate pairs of an image (or a band of rows), one entry per pair.

    Attributes
    ----------
    rows, cols : ndarray of int32, shape (n,)
        Left pixel of each pair; the pairs are in row-major order of these
        pixels (several pairs of one pixel in increasing disparity).
    bins : ndarray of int32, shape (n,)
        Disparity index of each pair (disparity ``opt.disparity_range[0] + bins``).
    shape : (int, int)
        Height and width of the image the pairs belong to.
    n_disparities : int
        Number of disparity bins.
    """

    rows: np.ndarray
    cols: np.ndarray
    bins: np.ndarray
    shape: tuple[int, int]
    n_disparities: int

    def volume(self) -> np.ndarray:
        """The pairs as a boolean volume (n_disp, H, W) (:func:`candidate_volume`)."""
        cand = np.zeros((self.n_disparities, *self.shape), dtype=bool)
        cand[self.bins, self.rows, self.cols] = True
        return cand


def candidate_pairs(el: EdgeMap, er: EdgeMap, opt: MatchOptions) -> Candidates:
    """Every candidate pair of the left and right edge features, as a list.

    Right pixel ``(r, c - d)`` is a candidate of left ``(r, c)`` when both
    are edge features, their contrasts differ by at most ``opt.contrast_tol``
    (relative) and their gradient directions by at most ``opt.angle_tol``;
    ``d`` runs over ``opt.disparity_range``.  Only the right edges on the same
    row within the range are tested: a prefix count of the right edge map
    gives, for each left edge, the slice of right edges between columns
    ``c - hi`` and ``c - lo`` (the pairs are tested :data:`PAIR_CHUNK` at a
    time).  Each row is matched on its own, so the pairs of a band of rows
    (:meth:`EdgeMap.band`) are those of the whole image in that band.
    """
    lo, hi = opt.disparity_range
    h, w = el.mask.shape
    lkey = np.flatnonzero(el.mask)
    rkey = np.flatnonzero(er.mask)
    ang_l, ang_r = el.angle.ravel()[lkey], er.angle.ravel()[rkey]
    # the right edges in groups that a left edge tests apart: the gradient's
    # sign along the row when no pair of opposite signs can pass the angle test
    if _split_by_sign(opt):
        group_l = (np.abs(ang_l) > np.pi / 2).astype(np.intp)
        group_r = np.abs(ang_r) > np.pi / 2
        order = np.argsort(group_r, kind="stable")
        rkey, ang_r = rkey[order], ang_r[order]
        masks = [er.mask.ravel().copy(), er.mask.ravel().copy()]
        masks[0][rkey[group_r[order]]] = False
        masks[1][rkey[~group_r[order]]] = False
    else:
        group_l = np.zeros(lkey.size, dtype=np.intp)
        masks = [er.mask.ravel()]
    rcol = rkey % w
    # first right edge of each group at or after each flat pixel index, the
    # groups one after the other (numbered as in rkey)
    size = h * w + 1
    before = np.zeros(len(masks) * size, dtype=np.int32 if len(masks) * size < 2**31 else np.intp)
    offset = 0
    for g, mask in enumerate(masks):
        np.cumsum(mask, out=before[g * size + 1:(g + 1) * size])
        before[g * size:(g + 1) * size] += offset
        offset = int(before[(g + 1) * size - 1])
    lrow, lcol = np.divmod(lkey, w)
    base = group_l * size
    start = before[base + lrow * w + np.maximum(0, lcol - min(hi, w - 1))]
    stop = before[base + np.where(lcol >= lo, lkey - lo + 1, lrow * w)]
    count = np.maximum(stop - start, 0)
    mag_l = el.mag.ravel()[lkey]
    mag_r = er.mag.ravel()[rkey]
    ends = np.cumsum(count)
    keys, bins = [], []
    a = 0
    while a < lkey.size:
        # left edges a:b, at most PAIR_CHUNK pairs (or one edge)
        b = max(a + 1, int(np.searchsorted(ends, (ends[a - 1] if a else 0) + PAIR_CHUNK, "right")))
        n = count[a:b]
        li = _repeat(np.arange(a, b), n)
        # each left edge's right edges from the last (the smallest disparity) back
        ri = _repeat(stop[a:b] - 1 + ends[a:b] - n, n)
        ri -= np.arange(ends[a - 1] if a else 0, ends[b - 1])
        x, y = mag_l[li], mag_r[ri]
        # |x - y| <= tol * max(x, y) and the angle test, in place (the same float32 operations)
        diff = np.subtract(x, y, out=x)
        np.abs(diff, out=diff)
        most = np.maximum(mag_l[li], y, out=y)
        most *= opt.contrast_tol
        keep = np.flatnonzero(diff <= most)
        li, ri = li[keep], ri[keep]
        dang = _angle_difference(ang_l[li], ang_r[ri])
        keep = np.flatnonzero(dang <= opt.angle_tol)
        li, ri = li[keep], ri[keep]
        keys.append(lkey[li])
        bins.append(lcol[li] - rcol[ri] - lo)
        a = b
    key = _stack(keys) if keys else np.zeros(0, np.intp)
    d = _stack(bins) if bins else np.zeros(0, np.intp)
    rows, cols = np.divmod(key, w)
    small = np.int32 if h * w < 2**31 else np.intp
    return Candidates(rows.astype(small), cols.astype(small), d.astype(small), (h, w), hi - lo + 1)


def _stack(parts: list[np.ndarray]) -> np.ndarray:
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _angle_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``|mod(a - b + pi, 2 pi) - pi|``, the angle between two directions, computed in place.

    The same float32 operations, except that ``np.mod`` runs only where it
    changes the value: it leaves ``x`` in ``[0, 2 pi)`` (float32's 2 pi, the
    divisor ``np.mod(x, 2 * np.pi)`` uses) as it is, and a float remainder
    costs about a hundred times more than an add.  ``a`` is overwritten.
    """
    d = np.subtract(a, b, out=a)
    d += np.pi
    wrap = np.flatnonzero((d < 0) | (d >= _TWO_PI_32))
    d[wrap] = np.mod(d[wrap], 2 * np.pi)
    d -= np.pi
    return np.abs(d, out=d)


def _repeat(values: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``np.repeat(values, counts)`` for integers, as a running sum of the steps between runs.

    Several times faster than ``np.repeat`` with per-element counts: one
    scatter of the differences at the runs' starts and one ``cumsum``.
    """
    keep = counts > 0
    values, counts = values[keep], counts[keep]
    out = np.zeros(int(counts.sum()), dtype=np.result_type(values.dtype, np.intp))
    if out.size:
        starts = np.cumsum(counts[:-1])
        out[0] = values[0]
        out[starts] = np.diff(values)
        np.cumsum(out, out=out)
    return out


def _split_by_sign(opt: MatchOptions) -> bool:
    """True when no two edges whose gradients point opposite ways along the row can be a pair.

    An edge's gradient is within ``max_slant`` of the row, so two of opposite
    signs differ by at least ``pi - 2 max_slant``; with ``angle_tol`` below
    that (by a margin far above the float32 error of the angles) such a pair
    always fails the angle test, and :func:`candidate_pairs` does not test it.
    """
    return opt.angle_tol < math.pi - 2.0 * opt.max_slant - 1e-3


def candidate_volume(el: EdgeMap, er: EdgeMap, opt: MatchOptions) -> np.ndarray:
    """Boolean volume (n_disp, H, W): right pixel (r, c - d) is a candidate of left (r, c).

    The pairs of :func:`candidate_pairs` as a volume: a candidate is a right
    edge feature on the same row whose contrast differs by at most
    ``opt.contrast_tol`` (relative) and whose gradient direction differs by
    at most ``opt.angle_tol``; disparity ``d`` runs over
    ``opt.disparity_range``.  Disparities of ``W`` or more have no partner in
    the image and stay empty.  Each row is matched on its own, so the volume
    of a band of rows (:meth:`EdgeMap.band`) is that band of the whole
    image's volume.
    """
    return candidate_pairs(el, er, opt).volume()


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


def pair_histograms(
    cand: Candidates, rows: np.ndarray, cols: np.ndarray, opt: MatchOptions, *, top: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """LDH (n_features, n_disp) of windows centered on the features, from the pairs.

    The same histograms as :func:`disparity_histograms` of ``cand.volume()``
    (bin ``k`` of feature ``i`` counts the candidates at disparity index ``k``
    in the ``opt.window`` around pixel ``(rows[i], cols[i])``), without the
    volume.  In row-major order, the features of one row whose window holds
    a given candidate are consecutive, so each candidate adds one to a run of
    features per window row: one ``+1`` at the run's start and one ``-1``
    after its end, summed up along the features.

    With ``top=True`` returns ``(hist, top)``, ``top`` each histogram's
    largest bin, ``hist.max(axis=1, keepdims=True)`` (found while the sums
    are still bin by bin, where it is cheaper).
    """
    wh, ww = opt.window
    h, w = cand.shape
    nd = cand.n_disparities
    rows, cols = np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)
    key = rows * w + cols
    uniq, inverse = np.unique(key, return_inverse=True)
    nf = uniq.size
    # a window (rows r - wh//2 .., cols c - ww//2 ..) holds the candidate
    # (cr, cc) when r is in cr - above .. cr + below and c in cc - right .. cc + left
    above, below = wh - 1 - wh // 2, wh // 2
    right, left = ww - 1 - ww // 2, ww // 2
    # first feature at or after each flat pixel index, with `above` rows of
    # no feature above the image and `below` rows below it
    pixels = (above + h + below) * w
    is_feature = np.zeros(pixels, dtype=bool)
    is_feature[uniq + above * w] = True
    before = np.zeros(pixels + 1, dtype=np.int32 if nf < 2**31 else np.intp)
    np.cumsum(is_feature, out=before[1:])
    # bin-major, so that the sum along the features runs over contiguous memory;
    # int32, whose running sum is about ten times faster than float32's (a
    # float add waits for the one before it); a count is at most the window's
    # wh * ww cells, far below 2**24, so its float32 histogram value is exact
    diff = np.zeros(nd * (nf + 1), dtype=np.int32)
    for s in range(0, cand.rows.size, PAIR_CHUNK):  # bounds the temporaries
        rows_s = cand.rows[s:s + PAIR_CHUNK].astype(np.intp)
        cols_s = cand.cols[s:s + PAIR_CHUNK].astype(np.intp)
        row0 = (rows_s + above) * w
        first = row0 + np.maximum(cols_s - right, 0)
        after = row0 + np.minimum(cols_s + left, w - 1) + 1
        base = cand.bins[s:s + PAIR_CHUNK].astype(np.intp) * (nf + 1)
        # the same buffers for every window row (fresh ones cost a page fault per 4 kB)
        pixel = np.empty_like(first)
        got = np.empty(first.size, dtype=before.dtype)
        at = np.empty_like(first)
        for dr in range(-above, below + 1):
            for ends, step in ((first, np.int32(1)), (after, np.int32(-1))):
                np.add(ends, dr * w, out=pixel)
                np.take(before, pixel, out=got)
                np.add(got, base, out=at)
                np.add.at(diff, at, step)
    counts = diff.reshape(nd, nf + 1)
    np.cumsum(counts, axis=1, out=counts)  # in place: no second array to page in
    counts = counts[:, :nf]
    most = np.zeros((nf, 1), dtype=np.float32)
    if nf and nd:
        if top:  # the largest bin, while the sums are still bin by bin (cheaper)
            most[:, 0] = counts.max(axis=0)
        # feature-major (cv2.transpose is about twice as fast as a strided
        # copy), then as float32 into the memory of diff, already paged in
        hist = diff.view(np.float32)[:nf * nd].reshape(nf, nd)
        np.copyto(hist, cv2.transpose(counts), casting="unsafe")
    else:
        hist = np.zeros((nf, nd), dtype=np.float32)
    if not (nf == key.size and np.all(key[1:] > key[:-1])):
        hist = hist[inverse.ravel()]
    if not top:
        return hist
    return hist, most[inverse.ravel()]
