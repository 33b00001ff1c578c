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

import operator
import os
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import cv2
import numpy as np

from beliefplan.errors import InvalidProblem

from . import limits
from .disparity_histogram import EdgeMap, candidate_pairs, check_pair, edge_map, pair_histograms
from .hypotheses import Feature, accepted_hypotheses, feature_clusters
from .match_options import MatchOptions

__all__ = ["MatchResult", "match", "feature_hypotheses"]

#: A progress callback: ``progress(rows_done, rows_total)``, called after each band of rows.
Progress = Callable[[int, int], None]

#: Candidate cells (rows x columns x disparities) from which :func:`match` uses threads by default.
PARALLEL_CELLS = 2**22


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
    threads : int
        Threads the match ran in (see :func:`match`).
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
    threads: int = 1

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

    def iter_json(self, chunk: int = 4096) -> Iterator[dict[str, Any]]:
        """The items of :meth:`to_json` one at a time (for writing a large result as it goes).

        The numbers are converted ``chunk`` features at a time, so a large
        result is never held twice as Python objects.
        """
        for s in range(0, len(self), chunk):
            e = min(len(self), s + chunk)
            offsets = self.offsets[s:e + 1].tolist()
            a0, b0 = offsets[0], offsets[-1]
            disparity = [round(d, 3) for d in self.hyp_disparity[a0:b0].tolist()]
            weight = [round(w, 4) for w in self.hyp_weight[a0:b0].tolist()]
            rows, cols = self.rows[s:e].tolist(), self.cols[s:e].tolist()
            for i in range(e - s):
                a, b = offsets[i] - a0, offsets[i + 1] - a0
                yield {
                    "row": rows[i],
                    "col": cols[i],
                    "hypotheses": [[d, w] for d, w in zip(disparity[a:b], weight[a:b], strict=True)],
                }

    def to_json(self) -> list[dict[str, Any]]:
        """``[{"row", "col", "hypotheses": [[disparity, weight], ...]}, ...]``.

        Disparities are rounded to 3 decimals, weights to 4; every number is
        finite, so the list is strict JSON.
        """
        return list(self.iter_json())


def _options(options: MatchOptions | None, kwargs: dict[str, Any]) -> MatchOptions:
    if options is None:
        return MatchOptions(**kwargs)
    if kwargs:
        from dataclasses import replace

        return replace(options, **kwargs)
    return options


def _hypotheses(
    hist: np.ndarray,
    own: np.ndarray,
    opt: MatchOptions,
    top: np.ndarray | None = None,
    own_cells: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`accepted_hypotheses` in chunks of features: ``(feature, chosen, weight)``.

    Each feature's clusters depend on its own histogram only, so chunks give
    the same hypotheses in the same order, with a working set of about
    :data:`~.limits.HYPOTHESIS_CELLS` histogram cells (small chunks are also
    faster: they stay in the processor's cache).  ``own_cells`` is
    ``np.flatnonzero(own)`` if already known.
    """
    nd = hist.shape[1]
    n = max(1, limits.HYPOTHESIS_CELLS // max(1, nd))
    parts = []
    for s in range(0, max(1, hist.shape[0]), n):
        cells = None
        if own_cells is not None:
            a, b = np.searchsorted(own_cells, (s * nd, (s + n) * nd))
            cells = own_cells[a:b] - s * nd
        feat, chosen, weight, _ = accepted_hypotheses(
            hist[s:s + n], own[s:s + n], opt, top=None if top is None else top[s:s + n],
            cand_cells=cells,
        )
        parts.append((feat + s, chosen, weight))
    feat, chosen, weight = (_stack(list(p)) for p in zip(*parts, strict=True))
    return feat, chosen, weight


def _stack(parts: list[np.ndarray]) -> np.ndarray:
    """``np.concatenate(parts)``, freeing each part once copied (``parts`` is emptied).

    The pages of the result are written part by part, so the resident memory
    peaks at about one copy of the data, not two.
    """
    if len(parts) == 1:
        return parts.pop()
    out = np.empty((sum(len(p) for p in parts), *parts[0].shape[1:]), dtype=np.result_type(*parts))
    i = 0
    parts.reverse()
    while parts:
        p = parts.pop()
        out[i:i + len(p)] = p
        i += len(p)
    return out


class _Band(NamedTuple):
    """The features of a band of rows, their histograms and own candidates, and their hypotheses."""

    rows: np.ndarray
    cols: np.ndarray
    histograms: np.ndarray
    candidates: np.ndarray
    feature: np.ndarray  # the feature of each hypothesis (an index into rows)
    chosen: np.ndarray  # the disparity bin of each hypothesis
    weight: np.ndarray

    @classmethod
    def empty(cls, n_disp: int) -> _Band:
        e = np.zeros(0, dtype=int)
        return cls(e, e, np.zeros((0, n_disp), np.float32), np.zeros((0, n_disp), bool), e, e,
                   np.zeros(0))


def _match_band(
    el: EdgeMap,
    er: EdgeMap,
    opt: MatchOptions,
    r0: int,
    r1: int,
    positions: tuple[np.ndarray, np.ndarray] | None,
) -> _Band:
    """Match the features of rows ``r0:r1`` (or the ``positions`` in them), steps 1-4.

    The candidate pairs are found for the band and the rows its windows
    reach, which are those of the whole image in these rows: the result is
    the one of matching the whole image.
    """
    h, w = el.mask.shape
    wh = opt.window[0]
    a, b = max(0, r0 - wh // 2), min(h, r1 + wh - 1 - wh // 2)
    pairs = candidate_pairs(el.band(a, b), er.band(a, b), opt)
    nd = pairs.n_disparities
    key = pairs.rows * w + pairs.cols  # in row-major order
    if positions is None:
        lead = np.ones(key.size, dtype=bool)
        lead[1:] = key[1:] != key[:-1]
        mine = (pairs.rows >= r0 - a) & (pairs.rows < r1 - a)
        first = lead & mine  # the first pair of each feature of rows r0:r1
        at = np.flatnonzero(first)
        rows, cols = pairs.rows[at] + a, pairs.cols[at]
    else:
        rows, cols = positions
    hist, top = pair_histograms(pairs, rows - a, cols, opt, top=True)
    # own candidates: the pairs at each feature's pixel
    own = np.zeros((rows.size, nd), dtype=bool)
    own_cells = None
    if positions is None:  # the features are the pixels of the pairs, in the same order
        feature = np.cumsum(first) - 1
        own_cells = feature[mine] * nd + pairs.bins[mine]  # increasing: row-major, then bins
        own.ravel()[own_cells] = True
    else:
        fkey = (rows - a) * w + cols
        order = np.argsort(fkey, kind="stable")
        at = np.searchsorted(fkey[order], key)
        at_ok = at < fkey.size
        at = np.where(at_ok, at, 0)
        at_ok &= fkey[order][at] == key if fkey.size else False
        own[order[at[at_ok]], pairs.bins[at_ok]] = True
    return _Band(rows, cols, hist, own, *_hypotheses(hist, own, opt, top, own_cells))


def _threads(threads: int | None, shape: tuple[int, int], opt: MatchOptions) -> int:
    """The number of threads of a match: ``threads``, or by default OpenCV's for a large one.

    By default a match of fewer than :data:`PARALLEL_CELLS` candidate cells
    (rows x columns x disparities) runs in the calling thread, a larger one
    in as many threads as OpenCV uses (``cv2.getNumThreads()``).
    """
    if threads is None:
        lo, hi = opt.disparity_range
        if shape[0] * shape[1] * (hi - lo + 1) < PARALLEL_CELLS:
            return 1
        return max(1, min(cv2.getNumThreads(), os.cpu_count() or 1))
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise InvalidProblem(f"threads must be a whole number >= 1 or None, got {threads!r}")
    return int(threads)


def _in_order(
    pool: ThreadPoolExecutor,
    el: EdgeMap,
    er: EdgeMap,
    opt: MatchOptions,
    bands: list[tuple[int, int]],
    ahead: int,
) -> Iterator[_Band]:
    """The bands matched in ``pool``, in order, at most ``ahead`` of them submitted at a time."""
    queue: deque[Future[_Band]] = deque()
    todo = iter(bands)
    for r0, r1 in todo:
        queue.append(pool.submit(_match_band, el, er, opt, r0, r1, None))
        if len(queue) >= ahead:
            break
    while queue:
        band = queue.popleft().result()
        for r0, r1 in todo:
            queue.append(pool.submit(_match_band, el, er, opt, r0, r1, None))
            break
        yield band


def _run(
    left: Any,
    right: Any,
    opt: MatchOptions,
    positions: tuple[np.ndarray, np.ndarray] | None,
    t0: float,
    progress: Progress | None = None,
    threads: int | None = 1,
) -> MatchResult:
    lf, rf = check_pair(left, right)
    h = lf.shape[0]
    lo, hi = opt.disparity_range
    if positions is None:
        limits.check_match_size(lf.shape, opt)
        step = limits.band_rows(lf.shape, opt)
        n_threads = _threads(threads, lf.shape, opt)
        if n_threads > 1:
            # as many bands at a time as threads, of equal heights, together
            # about as large as one band of a single thread
            n_bands = -(-h // max(1, step // n_threads))
            n_bands = n_threads * -(-n_bands // n_threads)
            step = max(1, opt.window[0], -(-h // n_bands))
        bands = [(r0, min(h, r0 + step)) for r0 in range(0, h, step)]
    else:
        n_threads = 1
        bands = [(int(positions[0].min()), int(positions[0].max()) + 1)] if positions[0].size else []
        limits.check_match_size(lf.shape, opt, rows=sum(r1 - r0 for r0, r1 in bands))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in _Band._fields}
    n_features = n_hypotheses = 0
    with ThreadPoolExecutor(n_threads) if n_threads > 1 else nullcontext() as pool:
        if pool is None:
            el, er = edge_map(lf, opt), edge_map(rf, opt)
            done: Iterator[_Band] = (_match_band(el, er, opt, r0, r1, positions) for r0, r1 in bands)
        else:
            el, er = pool.map(edge_map, (lf, rf), (opt, opt))
            done = _in_order(pool, el, er, opt, bands, n_threads)
        for (_, r1), band in zip(bands, done, strict=True):
            n_hypotheses += band.feature.size
            if n_hypotheses > limits.MAX_HYPOTHESES:
                raise InvalidProblem(
                    f"the match found more than {limits.MAX_HYPOTHESES:,} hypotheses "
                    f"(MAX_HYPOTHESES, docs/stereo.md#limits) by row {r1} of {h}, a repetitive "
                    f"texture: use a narrower disparity_range than {opt.disparity_range!r} or set "
                    f"max_hypotheses"
                )
            for k, v in band._replace(feature=band.feature + n_features)._asdict().items():
                parts[k].append(v)
            n_features += band.rows.size
            del band
            if progress is not None:
                progress(r1, h)
    if not bands:
        for k, v in _Band.empty(hi - lo + 1)._asdict().items():
            parts[k].append(v)
    res = _Band(*(_stack(parts[k]) for k in _Band._fields))
    offsets = np.concatenate([[0], np.cumsum(np.bincount(res.feature, minlength=res.rows.size))])
    d_int = lo + res.chosen
    w = lf.shape[1]
    at = res.rows[res.feature].astype(np.intp) * w + res.cols[res.feature]  # flat: faster
    disp = d_int + el.subpix.ravel()[at] - er.subpix.ravel()[at - d_int]
    return MatchResult(
        rows=res.rows.astype(int),
        cols=res.cols.astype(int),
        offsets=offsets.astype(int),
        hyp_disparity=disp.astype(float),
        hyp_weight=res.weight.astype(float),
        histograms=res.histograms,
        candidates=res.candidates,
        contrast=el.mag[res.rows, res.cols].astype(float),
        disparities=np.arange(lo, hi + 1),
        seconds=time.perf_counter() - t0,
        options=opt,
        threads=n_threads,
    )


def match(
    left: Any,
    right: Any,
    *,
    options: MatchOptions | None = None,
    progress: Progress | None = None,
    threads: int | None = None,
    **kwargs: Any,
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
    progress : callable, optional
        Called as ``progress(rows_done, rows_total)`` after each band of rows
        (the matcher works on bands of about :data:`~.limits.BAND_CELLS`
        candidate cells); nothing is reported without it.
    threads : int, optional
        Bands of rows matched at a time, each in its own thread (the two edge
        maps too).  By default a pair of fewer than :data:`PARALLEL_CELLS`
        candidate cells is matched in the calling thread, a larger one with
        OpenCV's thread count (``cv2.getNumThreads()``).  The result does not
        depend on it.

    Returns
    -------
    MatchResult
        One entry per left edge feature that has at least one candidate.

    Raises
    ------
    ImageError
        For images of different sizes, empty, non-2-D, non-numeric or with NaN,
        or larger than :data:`~.limits.MAX_PIXELS`.
    InvalidProblem
        For bad options (:class:`MatchOptions`) or ``threads``, a disparity
        range that no pixel can reach, or a match larger than the limits of
        :func:`~.limits.check_match_size` (checked before any work).

    Notes
    -----
    The image is matched in bands of rows, each with the rows its windows
    reach, so the memory needed grows with the features found, not with the
    whole candidate volume (rows x cols x disparities).  With ``n`` threads
    the bands are ``n`` times smaller, so the bands in flight together hold
    no more cells than one band of a single thread.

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
    return _run(left, right, _options(options, kwargs), None, t0, progress, threads)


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
    try:
        row, col = operator.index(row), operator.index(col)
    except TypeError:
        raise InvalidProblem(f"pixel ({row!r}, {col!r}) must be two whole numbers") from None
    lf, rf = check_pair(left, right)
    h, w = lf.shape
    if not (0 <= row < h and 0 <= col < w):
        raise InvalidProblem(f"pixel ({row}, {col}) is outside the {h}x{w} image")
    limits.check_match_size(lf.shape, opt, rows=1)
    el, er = edge_map(lf, opt), edge_map(rf, opt)
    has = np.zeros(w, dtype=bool)
    has[candidate_pairs(el.band(row, row + 1), er.band(row, row + 1), opt).cols] = True
    c0, c1 = max(0, col - search_radius), min(w, col + search_radius + 1)
    near = np.nonzero(has[c0:c1])[0] + c0
    if near.size == 0:
        raise InvalidProblem(
            f"no edge feature with a candidate within {search_radius} px of ({row}, {col})"
        )
    c = int(near[np.argmin(np.abs(near - col))])
    res = _run(lf, rf, opt, (np.array([row]), np.array([c])), t0)
    return res.feature(0)
