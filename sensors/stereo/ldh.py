"""Local disparity histogram (LDH) matching with multiple hypotheses (section V.B).

Miura and Shirai match edge features of the left image with those of the right
image by a local disparity histogram (their ref. [10]).  The matcher runs the
steps of the modules below it on a rectified grayscale pair:

1. every edge feature of the left image gets candidate partners in the right
   image on the same row, within the disparity range, whose contrast and
   direction are similar, and
2. around each feature a window collects the candidate disparities of all the
   features inside it into a histogram, the LDH (:mod:`.disparity_histogram`);
3. the histogram's clusters that are too small, or that contain none of the
   feature's own candidate disparities, are dropped (clusters A, B and D of
   Fig. 5), and
4. each remaining cluster is a possible disparity of the feature, weighted by
   its normalized number of votes (:mod:`.hypotheses`).

Each hypothesis's disparity is refined to sub-pixel precision by a parabola
through the gradient maxima in both images.  :func:`match` does this for
every feature of a pair and returns a :class:`MatchResult`;
:func:`feature_hypotheses` gives the one :class:`~sensors.stereo.hypotheses.Feature`
nearest a pixel.  The thresholds are a :class:`~sensors.stereo.match_options.MatchOptions`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from beliefplan.errors import InvalidProblem

from .disparity_histogram import candidate_volume, check_pair, disparity_histograms, edge_map
from .hypotheses import Feature, accepted_hypotheses, feature_clusters
from .match_options import MatchOptions

__all__ = ["MatchResult", "match", "feature_hypotheses"]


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
        return Feature(
            row=int(self.rows[i]),
            col=int(self.cols[i]),
            hypotheses=tuple(
                (float(d), float(w))
                for d, w in zip(self.hyp_disparity[a:b], self.hyp_weight[a:b], strict=True)
            ),
            disparities=tuple(int(d) for d in self.disparities),
            histogram=tuple(float(v) for v in hist),
            clusters=feature_clusters(hist, cand, self.disparities, self.options),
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
    el, er = edge_map(lf, opt), edge_map(rf, opt)
    cand = candidate_volume(el, er, opt)
    has = cand.any(axis=0)
    if positions is None:
        rows, cols = np.nonzero(has)
    else:
        rows, cols = positions
    hist = disparity_histograms(cand, rows, cols, opt)
    own = cand[:, rows, cols].T
    feat, chosen, weight, offsets = accepted_hypotheses(hist, own, opt)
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
    >>> from sensors.stereo.rig import StereoRig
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
    el, er = edge_map(lf, opt), edge_map(rf, opt)
    cand = candidate_volume(el, er, opt)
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
