"""Local disparity histogram (LDH) matching with multiple hypotheses (section V.B).

Miura and Shirai match edge features of the left image with those of the right
image by a local disparity histogram (their ref. [10]):

1. every edge feature of the left image gets candidate partners in the right
   image on the same row, within the disparity range, whose contrast and
   direction are similar;
2. around each feature a window collects the candidate disparities of all the
   features inside it into a histogram (the LDH);
3. the histogram's clusters (runs of non-empty bins) that are too small, or
   that contain none of the feature's own candidate disparities, are dropped
   (clusters A, B and D of their Fig. 5);
4. each remaining cluster is a possible disparity of the feature, weighted by
   its normalized number of votes.

A repetitive texture (stripes) thus yields two or more hypotheses, which
:func:`feature_mixture` turns into a :class:`~beliefplan.GaussianMixtureBelief`
(Fig. 8).  Here the window is centered on each feature (the limit of
overlapping windows at stride one), a bin counts as non-empty when it holds at
least ``bin_fraction`` of the histogram's largest bin (real images put a few
stray votes in nearly every bin), and each hypothesis's disparity is the
feature's own candidate in the cluster nearest the cluster peak, refined to
sub-pixel precision by a parabola through the gradient maxima in both images.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import cv2
import numpy as np

from beliefplan.beliefs import GaussianBelief, GaussianMixtureBelief
from beliefplan.errors import ImageError, InvalidProblem

from .rig import StereoRig

__all__ = [
    "MatchOptions",
    "Cluster",
    "Feature",
    "MatchResult",
    "match",
    "feature_hypotheses",
    "feature_mixture",
    "check_pair",
]


@dataclass(frozen=True)
class MatchOptions:
    """Parameters of the LDH matcher (all keyword arguments of :func:`match`).

    Attributes
    ----------
    disparity_range : (int, int)
        Smallest and largest disparity searched, inclusive, in pixels.
    window : (int, int)
        Height and width of the LDH window (odd numbers of pixels).
    min_contrast : float
        Smallest gradient magnitude of an edge feature (Sobel units on a 0-255 image).
    contrast_tol : float
        Largest relative contrast difference of a candidate pair.
    angle_tol : float
        Largest difference of gradient direction of a candidate pair (radians).
    max_slant : float
        Largest angle between the gradient and the image row (radians);
        near-horizontal edges carry no horizontal disparity.
    bin_fraction : float
        A histogram bin is non-empty when it holds at least this fraction of the largest bin.
    min_cluster_fraction : float
        Clusters with fewer votes than this fraction of the largest cluster are dropped.
    min_cluster_votes : int
        Clusters with fewer votes are dropped.
    max_gap : int
        Runs of non-empty bins separated by at most this many empty bins form one cluster.
    candidate_tolerance : int
        A cluster contains a candidate disparity within this many bins of it
        (edge positions are quantized to one pixel in each image).
    blur_sigma : float
        Gaussian pre-smoothing (pixels; 0 disables).
    max_hypotheses : int or None
        Keep at most this many hypotheses per feature (the heaviest).
    """

    disparity_range: tuple[int, int] = (0, 128)
    window: tuple[int, int] = (13, 21)
    min_contrast: float = 20.0
    contrast_tol: float = 0.35
    angle_tol: float = math.radians(20.0)
    max_slant: float = math.radians(60.0)
    bin_fraction: float = 0.2
    min_cluster_fraction: float = 0.3
    min_cluster_votes: int = 3
    max_gap: int = 1
    candidate_tolerance: int = 1
    blur_sigma: float = 0.8
    max_hypotheses: int | None = None

    def __post_init__(self) -> None:
        lo, hi = (int(v) for v in self.disparity_range)
        if lo < 0 or hi < lo:
            raise InvalidProblem(
                f"disparity_range must satisfy 0 <= lo <= hi, got {tuple(self.disparity_range)!r}"
            )
        object.__setattr__(self, "disparity_range", (lo, hi))
        wh, ww = (int(v) for v in self.window)
        if wh < 1 or ww < 1:
            raise InvalidProblem(f"window must be positive, got {tuple(self.window)!r}")
        object.__setattr__(self, "window", (wh, ww))
        for name in ("min_contrast", "contrast_tol", "angle_tol", "bin_fraction"):
            if not getattr(self, name) >= 0:
                raise InvalidProblem(f"{name} must be >= 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Cluster:
    """A run of non-empty LDH bins: disparities ``lo..hi``, ``votes``, peak and verdict."""

    lo: int
    hi: int
    votes: float
    peak: int
    has_candidate: bool
    accepted: bool


@dataclass(frozen=True)
class Feature:
    """An edge feature of the left image with its possible disparities.

    Attributes
    ----------
    row, col : int
        Pixel of the feature in the left image.
    hypotheses : tuple of (float, float)
        ``(disparity, weight)`` pairs, heaviest first; weights sum to one.
    disparities : tuple of int
        Disparity of each LDH bin.
    histogram : tuple of float
        Votes in each bin of the feature's LDH.
    clusters : tuple of Cluster
        All clusters of the LDH, accepted or not.
    candidates : tuple of int
        The feature's own candidate disparities.
    contrast : float
        Gradient magnitude at the feature.
    """

    row: int
    col: int
    hypotheses: tuple[tuple[float, float], ...]
    disparities: tuple[int, ...] = ()
    histogram: tuple[float, ...] = ()
    clusters: tuple[Cluster, ...] = ()
    candidates: tuple[int, ...] = ()
    contrast: float = 0.0

    @property
    def unique(self) -> bool:
        """True when exactly one hypothesis survived."""
        return len(self.hypotheses) == 1


@dataclass(frozen=True, eq=False)
class MatchResult:
    """All features of a pair and their hypotheses (flat arrays; :attr:`features` builds objects).

    Attributes
    ----------
    rows, cols : ndarray of int, shape (n,)
        Feature pixels.
    offsets : ndarray of int, shape (n + 1,)
        Hypotheses of feature ``i`` are ``hyp_disparity[offsets[i]:offsets[i+1]]``.
    hyp_disparity, hyp_weight : ndarray of float
    histograms : ndarray, shape (n, n_disparities)
    candidates : ndarray of bool, shape (n, n_disparities)
    contrast : ndarray of float, shape (n,)
    disparities : ndarray of int, shape (n_disparities,)
    seconds : float
        Wall time of the matching.
    options : MatchOptions
    """

    rows: np.ndarray
    cols: np.ndarray
    offsets: np.ndarray
    hyp_disparity: np.ndarray
    hyp_weight: np.ndarray
    histograms: np.ndarray
    candidates: np.ndarray
    contrast: np.ndarray
    disparities: np.ndarray
    seconds: float
    options: MatchOptions

    def __len__(self) -> int:
        return int(self.rows.size)

    @property
    def n_hypotheses(self) -> np.ndarray:
        """Number of hypotheses of each feature."""
        return np.diff(self.offsets)

    @property
    def top_disparity(self) -> np.ndarray:
        """Disparity of the heaviest hypothesis of each feature (NaN if none)."""
        out = np.full(self.rows.size, np.nan)
        has = self.n_hypotheses > 0
        out[has] = self.hyp_disparity[self.offsets[:-1][has]]
        return out

    def feature(self, i: int) -> Feature:
        """The :class:`Feature` object of feature ``i`` (with its histogram and clusters)."""
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        hist = self.histograms[i]
        cand = self.candidates[i]
        clusters = _clusters_of(hist, cand, self.options)
        return Feature(
            row=int(self.rows[i]),
            col=int(self.cols[i]),
            hypotheses=tuple(
                (float(d), float(w))
                for d, w in zip(self.hyp_disparity[a:b], self.hyp_weight[a:b], strict=True)
            ),
            disparities=tuple(int(d) for d in self.disparities),
            histogram=tuple(float(v) for v in hist),
            clusters=tuple(
                Cluster(
                    lo=int(self.disparities[c[0]]),
                    hi=int(self.disparities[c[1]]),
                    votes=float(c[2]),
                    peak=int(self.disparities[c[3]]),
                    has_candidate=bool(c[4]),
                    accepted=bool(c[5]),
                )
                for c in clusters
            ),
            candidates=tuple(int(d) for d in self.disparities[cand]),
            contrast=float(self.contrast[i]),
        )

    @cached_property
    def features(self) -> list[Feature]:
        """Every feature as a :class:`Feature` (built on first access)."""
        return [self.feature(i) for i in range(len(self))]

    def to_json(self) -> list[dict[str, Any]]:
        """``[{"row", "col", "hypotheses": [[disparity, weight], ...]}, ...]``."""
        out = []
        for i in range(len(self)):
            a, b = int(self.offsets[i]), int(self.offsets[i + 1])
            out.append(
                {
                    "row": int(self.rows[i]),
                    "col": int(self.cols[i]),
                    "hypotheses": [
                        [round(float(d), 3), round(float(w), 4)]
                        for d, w in zip(self.hyp_disparity[a:b], self.hyp_weight[a:b], strict=True)
                    ],
                }
            )
        return out


# ------------------------------------------------------------ validation
def check_pair(left: Any, right: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate a grayscale pair and return float32 copies.

    Raises
    ------
    ImageError
        If an image is not a numeric 2-D array, is empty, holds NaN or
        infinities, or the two differ in shape.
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
class _Edges:
    mask: np.ndarray  # bool (H, W)
    mag: np.ndarray  # float32
    angle: np.ndarray  # float32
    subpix: np.ndarray  # float32 offset in (-0.5, 0.5)


def _edges(img: np.ndarray, opt: MatchOptions) -> _Edges:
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
    return _Edges(mask, mag, angle.astype(np.float32), sub)


def _candidates(el: _Edges, er: _Edges, opt: MatchOptions) -> np.ndarray:
    """Boolean volume (n_disp, H, W): right pixel (r, c - d) is a candidate of left (r, c).

    Works on the list of left edge pixels, one vectorized pass per disparity.
    """
    lo, hi = opt.disparity_range
    h, w = el.mask.shape
    cand = np.zeros((hi - lo + 1, h, w), dtype=bool)
    r, c = np.nonzero(el.mask)
    mag_l, ang_l = el.mag[r, c], el.angle[r, c]
    for k, d in enumerate(range(lo, hi + 1)):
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


def _histograms(
    cand: np.ndarray, rows: np.ndarray, cols: np.ndarray, opt: MatchOptions
) -> np.ndarray:
    """LDH (n_features, n_disp) of windows centered on the features."""
    wh, ww = opt.window
    out = np.empty((rows.size, cand.shape[0]), dtype=np.float32)
    for k in range(cand.shape[0]):
        box = cv2.boxFilter(
            cand[k].astype(np.float32),
            -1,
            (ww, wh),
            normalize=False,
            borderType=cv2.BORDER_CONSTANT,
        )
        out[:, k] = box[rows, cols]
    return np.rint(out)


def _cluster_table(hist: np.ndarray, cand: np.ndarray, opt: MatchOptions) -> dict[str, np.ndarray]:
    """Vectorized cluster analysis of many histograms (n_features, n_disp).

    A bin is non-empty when it holds at least ``bin_fraction`` of the largest
    bin (and at least one vote); runs of non-empty bins separated by at most
    ``max_gap`` empty bins form one cluster.  A cluster "contains" a candidate
    of the feature if the candidate lies within ``candidate_tolerance`` bins of
    it.  Returns one entry per cluster: ``feature``, ``lo``, ``hi`` (bin
    indices), ``votes``, ``peak``, ``has_candidate``, ``accepted`` and
    ``chosen`` (the feature's candidate nearest the peak, -1 if none).
    """
    nf, nd = hist.shape
    if nf == 0 or nd == 0:
        e = np.zeros(0, dtype=int)
        return {k: e for k in ("feature", "lo", "hi", "votes", "peak", "has_candidate",
                               "accepted", "chosen")}
    top = hist.max(axis=1, keepdims=True)
    mask = hist >= np.maximum(1.0, opt.bin_fraction * top)
    if opt.max_gap > 0:  # close interior gaps of at most max_gap empty bins
        idx = np.arange(nd)
        last = np.maximum.accumulate(np.where(mask, idx, -1), axis=1)
        nxt = np.minimum.accumulate(np.where(mask, idx, nd)[:, ::-1], axis=1)[:, ::-1]
        mask = mask | ((last >= 0) & (nxt < nd) & (nxt - last - 1 <= opt.max_gap))
    prev = np.zeros_like(mask)
    prev[:, 1:] = mask[:, :-1]
    run = np.cumsum(mask & ~prev, axis=1) * mask  # 0 = no cluster, 1.. = cluster id
    stride = nd + 1
    keyfull = np.where(mask, np.arange(nf)[:, None] * stride + run, -1)
    sel = mask.ravel()
    key_m = keyfull.ravel()[sel]
    hist_m = hist.ravel()[sel]
    bins_m = np.tile(np.arange(nd), nf)[sel]
    size = nf * stride
    votes = np.bincount(key_m, weights=hist_m, minlength=size)
    lo = np.full(size, nd)
    np.minimum.at(lo, key_m, bins_m)
    hi = np.full(size, -1)
    np.maximum.at(hi, key_m, bins_m)
    order = np.lexsort((hist_m, key_m))  # peak: the last of each key by votes
    ks = key_m[order]
    last = np.ones(ks.size, dtype=bool)
    last[:-1] = ks[1:] != ks[:-1]
    peak = np.full(size, -1)
    peak[ks[last]] = bins_m[order][last]
    # assign each own candidate to the cluster it falls in, or one within tolerance
    assigned = keyfull.copy()
    for t in range(1, opt.candidate_tolerance + 1):
        from_left = np.full_like(keyfull, -1)
        from_left[:, t:] = keyfull[:, :-t] if t < nd else -1
        from_right = np.full_like(keyfull, -1)
        from_right[:, :-t] = keyfull[:, t:] if t < nd else -1
        near = np.where(from_left >= 0, from_left, from_right)
        assigned = np.where(assigned >= 0, assigned, near)
    cf, cbin = np.nonzero(cand & (assigned >= 0))
    ckey = assigned[cf, cbin]
    has_cand = np.bincount(ckey, minlength=size) > 0
    exists = votes > 0
    exists[np.arange(nf) * stride] = False
    biggest = np.zeros(nf)
    np.maximum.at(biggest, np.arange(size) // stride, np.where(exists, votes, 0.0))
    accepted = (
        exists
        & has_cand
        & (votes >= opt.min_cluster_votes)
        & (votes >= opt.min_cluster_fraction * np.repeat(biggest, stride))
    )
    chosen = np.full(size, -1)
    dist = np.abs(cbin - peak[ckey])
    order = np.lexsort((dist, ckey))
    ck, cb = ckey[order], cbin[order]
    first = np.ones(ck.size, dtype=bool)
    first[1:] = ck[1:] != ck[:-1]
    chosen[ck[first]] = cb[first]
    keys = np.nonzero(exists)[0]
    return {
        "feature": keys // stride,
        "lo": lo[keys],
        "hi": hi[keys],
        "votes": votes[keys],
        "peak": peak[keys],
        "has_candidate": has_cand[keys],
        "accepted": accepted[keys],
        "chosen": chosen[keys],
    }


def _clusters_of(hist: np.ndarray, cand: np.ndarray, opt: MatchOptions) -> list[tuple]:
    """Clusters of one histogram: (lo_idx, hi_idx, votes, peak_idx, has_cand, accepted)."""
    t = _cluster_table(hist[None, :], cand[None, :], opt)
    return list(
        zip(t["lo"], t["hi"], t["votes"], t["peak"], t["has_candidate"], t["accepted"],
            strict=True)
    )


def _hypotheses(
    hist: np.ndarray, cand: np.ndarray, opt: MatchOptions
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hypotheses of many features: ``(feature_index, disparity_index, weight, offsets)``.

    Accepted clusters are the hypotheses, heaviest first, weighted by their
    normalized votes; the disparity is the feature's own candidate nearest to
    the cluster's peak.
    """
    nf = hist.shape[0]
    t = _cluster_table(hist, cand, opt)
    acc = t["accepted"]
    feat, chosen, v = t["feature"][acc], t["chosen"][acc], t["votes"][acc]
    total = np.bincount(feat, weights=v, minlength=nf)
    weight = v / total[feat] if feat.size else v
    order = np.lexsort((-weight, feat))
    feat, chosen, weight = feat[order], chosen[order], weight[order]
    if opt.max_hypotheses is not None:
        rank = np.arange(feat.size) - np.searchsorted(feat, feat)
        keep = rank < opt.max_hypotheses
        feat, chosen, weight = feat[keep], chosen[keep], weight[keep]
        weight = weight / np.bincount(feat, weights=weight, minlength=nf)[feat]
    offsets = np.concatenate([[0], np.cumsum(np.bincount(feat, minlength=nf))])
    return feat, chosen, weight, offsets


def _options(options: MatchOptions | None, kwargs: dict[str, Any]) -> MatchOptions:
    if options is None:
        return MatchOptions(**kwargs)
    if kwargs:
        from dataclasses import replace

        return replace(options, **kwargs)
    return options


def _run(
    left: Any,
    right: Any,
    opt: MatchOptions,
    positions: tuple[np.ndarray, np.ndarray] | None,
    t0: float,
) -> MatchResult:
    lf, rf = check_pair(left, right)
    el, er = _edges(lf, opt), _edges(rf, opt)
    cand = _candidates(el, er, opt)
    has = cand.any(axis=0)
    if positions is None:
        rows, cols = np.nonzero(has)
    else:
        rows, cols = positions
    hist = _histograms(cand, rows, cols, opt)
    own = cand[:, rows, cols].T
    feat, chosen, weight, offsets = _hypotheses(hist, own, opt)
    lo = opt.disparity_range[0]
    d_int = lo + chosen
    r, c = rows[feat], cols[feat]
    disp = d_int + el.subpix[r, c] - er.subpix[r, c - d_int]
    return MatchResult(
        rows=rows.astype(int),
        cols=cols.astype(int),
        offsets=offsets.astype(int),
        hyp_disparity=disp.astype(float),
        hyp_weight=weight.astype(float),
        histograms=hist,
        candidates=own,
        contrast=el.mag[rows, cols].astype(float),
        disparities=np.arange(lo, lo + cand.shape[0]),
        seconds=time.perf_counter() - t0,
        options=opt,
    )


def match(
    left: Any, right: Any, *, options: MatchOptions | None = None, **kwargs: Any
) -> MatchResult:
    """Match all edge features of a rectified grayscale pair by LDH.

    Parameters
    ----------
    left, right : ndarray, shape (H, W)
        Grayscale images (uint8 or float); left pixel ``(r, c)`` matches right
        pixel ``(r, c - D)`` for disparity ``D >= 0``.
    options : MatchOptions, optional
        Matcher parameters; keyword arguments (``disparity_range=(lo, hi)``,
        ``window=(h, w)``, ...) override them.

    Returns
    -------
    MatchResult
        One entry per left edge feature that has at least one candidate.

    Raises
    ------
    ImageError
        For images of different sizes, empty, non-2-D, non-numeric or with NaN.

    Examples
    --------
    >>> from sensors.stereo.render import Box, render_pair
    >>> pair = render_pair(StereoRig(), [Box(-0.4, 0.4, 2.0, 2.3)], rng=0)
    >>> res = match(pair.left, pair.right, disparity_range=(30, 70))
    >>> top = res.top_disparity[~np.isnan(res.top_disparity)]
    >>> bool(np.median(np.abs(top - 50.0)) < 1.0)
    True
    """
    t0 = time.perf_counter()
    return _run(left, right, _options(options, kwargs), None, t0)


def feature_hypotheses(
    left: Any,
    right: Any,
    row: int,
    col: int,
    *,
    search_radius: int = 2,
    options: MatchOptions | None = None,
    **kwargs: Any,
) -> Feature:
    """The hypotheses of the one feature at (or nearest to) pixel ``(row, col)``.

    The feature is the left-image edge with candidates on ``row`` closest to
    ``col`` within ``search_radius`` columns (box corners rarely fall exactly
    on the detected edge pixel).

    Raises
    ------
    ImageError
        For bad images (see :func:`match`).
    InvalidProblem
        If the pixel is outside the image or no edge feature with a candidate
        lies within ``search_radius``.
    """
    t0 = time.perf_counter()
    opt = _options(options, kwargs)
    lf, rf = check_pair(left, right)
    h, w = lf.shape
    if not (0 <= row < h and 0 <= col < w):
        raise InvalidProblem(f"pixel ({row}, {col}) is outside the {h}x{w} image")
    el, er = _edges(lf, opt), _edges(rf, opt)
    cand = _candidates(el, er, opt)
    has = cand.any(axis=0)[row]
    c0, c1 = max(0, col - search_radius), min(w, col + search_radius + 1)
    near = np.nonzero(has[c0:c1])[0] + c0
    if near.size == 0:
        raise InvalidProblem(
            f"no edge feature with a candidate within {search_radius} px of ({row}, {col})"
        )
    c = int(near[np.argmin(np.abs(near - col))])
    res = _run(lf, rf, opt, (np.array([row]), np.array([c])), t0)
    return res.feature(0)


def feature_mixture(
    feature: Feature,
    rig: StereoRig,
    *,
    labels: Sequence[str] | None = None,
) -> GaussianMixtureBelief:
    """The feature's position as a mixture of normals, one per hypothesis (Fig. 8).

    Each hypothesis of disparity :math:`D` is triangulated from
    :math:`X_L = \\text{col}`, :math:`X_R = \\text{col} - D` with ``rig`` and
    gets the quantization covariance of section V.A at that point; weights
    are the hypotheses' normalized cluster sizes.  Labels default to
    ``"h0", "h1", ...`` in order of decreasing weight.

    Raises
    ------
    InvalidProblem
        If the feature has no hypothesis, a disparity is not positive, or the
        number of labels is wrong.
    """
    if not feature.hypotheses:
        raise InvalidProblem(f"feature at ({feature.row}, {feature.col}) has no hypothesis")
    hyps = sorted(feature.hypotheses, key=lambda h: -h[1])
    if labels is None:
        labels = tuple(f"h{i}" for i in range(len(hyps)))
    labels = tuple(labels)
    if len(labels) != len(hyps):
        raise InvalidProblem(f"{len(labels)} labels for {len(hyps)} hypotheses")
    comps = []
    for d, _ in hyps:
        p = rig.triangulate(float(feature.col), float(feature.col) - d)
        comps.append(GaussianBelief(p, rig.point_covariance(p)))
    w = np.array([h[1] for h in hyps], dtype=float)
    return GaussianMixtureBelief(w / w.sum(), comps, labels)
