"""Validation of the LDH matcher on a real pair: Middlebury's motorcycle (via scikit-image).

``skimage.data.stereo_motorcycle()`` returns the left and right RGB images and
the ground-truth disparity ``D`` (left ``(r, c)`` matches right
``(r, c - D[r, c])``; ``D`` is ``+inf`` where unknown).  :func:`motorcycle_report`
runs :func:`~sensors.stereo.ldh.match` on the grayscale pair with the
disparity range of the finite ``D`` and compares it, at the same feature
pixels, with OpenCV's dense semi-global matcher ``cv2.StereoSGBM``.

The mirror image of the pair (``mirror=True``, :func:`motorcycle_pair`) is
again a stereo pair: both images flipped left-right, the flipped right image
as the left one.  Its truth is the disparity of the right view, obtained by
moving each known left disparity to its right pixel (rounded to the nearest
column; where two land on one pixel the larger, nearer one wins; pixels that
get none are unknown), flipped.

Run ``python -m benchmarks.studies.stereo.validate`` to print the report.
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

import cv2
import numpy as np

from sensors.stereo.ldh import MatchResult, match
from sensors.stereo.match_options import MatchOptions

__all__ = [
    "miss_breakdown",
    "motorcycle_pair",
    "motorcycle_report",
    "right_view_disparity",
    "sgbm_disparity",
]


def right_view_disparity(truth: np.ndarray) -> np.ndarray:
    """The disparity map of the right view from that of the left one (``+inf`` where unknown).

    Left pixel ``(r, c)`` of finite disparity ``D`` is right pixel
    ``(r, round(c - D))``; of several landing on one right pixel the largest
    disparity (the nearest surface, which hides the others) is kept.
    """
    truth = np.asarray(truth, dtype=float)
    h, w = truth.shape
    rows, cols = np.nonzero(np.isfinite(truth))
    d = truth[rows, cols]
    cr = np.rint(cols - d).astype(int)
    ok = (cr >= 0) & (cr < w)
    out = np.full(h * w, -np.inf)
    np.maximum.at(out, rows[ok] * w + cr[ok], d[ok])
    out[np.isneginf(out)] = np.inf
    return out.reshape(h, w)


def motorcycle_pair(*, mirror: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The motorcycle pair as grayscale ``(left, right, truth)``, or its mirror image.

    With ``mirror=True`` the left image is the flipped right one, the right
    image the flipped left one, and the truth the flipped
    :func:`right_view_disparity`: left pixel ``(r, c)`` still matches right
    pixel ``(r, c - truth[r, c])``.
    """
    from skimage import data

    left_rgb, right_rgb, truth = data.stereo_motorcycle()
    left = cv2.cvtColor(np.ascontiguousarray(left_rgb), cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(np.ascontiguousarray(right_rgb), cv2.COLOR_RGB2GRAY)
    if not mirror:
        return left, right, np.asarray(truth, dtype=float)
    return (
        np.ascontiguousarray(right[:, ::-1]),
        np.ascontiguousarray(left[:, ::-1]),
        np.ascontiguousarray(right_view_disparity(truth)[:, ::-1]),
    )


def sgbm_disparity(
    left: np.ndarray, right: np.ndarray, disparity_range: tuple[int, int], *, block_size: int = 5
) -> tuple[np.ndarray, float]:
    """Dense disparity of OpenCV's StereoSGBM (NaN where invalid) and its wall time in seconds."""
    lo, hi = disparity_range
    num = int(math.ceil((hi - lo + 1) / 16.0) * 16)
    sgbm = cv2.StereoSGBM_create(  # type: ignore[attr-defined]  # in OpenCV, missing from its stubs
        minDisparity=int(lo),
        numDisparities=num,
        blockSize=block_size,
        P1=8 * block_size**2,
        P2=32 * block_size**2,
        uniquenessRatio=10,
        speckleWindowSize=100,
        speckleRange=2,
        mode=cv2.STEREO_SGBM_MODE_SGBM,
    )
    t0 = time.perf_counter()
    raw = sgbm.compute(left, right)
    seconds = time.perf_counter() - t0
    disp = raw.astype(np.float64) / 16.0
    disp[raw < lo * 16] = np.nan
    return disp, seconds


def miss_breakdown(res: MatchResult, truth: np.ndarray) -> dict[str, float]:
    """Why the scored features of a match miss: fractions of those with finite truth.

    A feature without a hypothesis lost every cluster: ``miss_no_cluster_with_candidate``
    (no cluster holds one of its own candidates within ``candidate_tolerance``),
    ``miss_few_votes`` (those that do have fewer than ``min_cluster_votes``) or
    ``miss_small_fraction`` (they have enough votes but less than
    ``min_cluster_fraction`` of the largest cluster; a feature with clusters of
    both kinds counts here).  ``miss_none_truth_near_candidate`` is the share of
    these whose truth is within 1 px of an own candidate (the most a rule on the
    clusters could recover).  A wrong top hypothesis: ``miss_wrong_top``,
    ``miss_wrong_top_truth_in_other`` (the truth within 1 px of another of its
    hypotheses), ``miss_wrong_top_within_2px`` (off by 1 to 2 px, a matter of
    sub-pixel refinement) and ``miss_wrong_top_truth_near_candidate`` (the truth
    within 1 px of an own candidate).
    """
    from dataclasses import replace

    from sensors.stereo.hypotheses import accepted_hypotheses

    opt = res.options
    n = len(res)
    t = truth[res.rows, res.cols]
    scored = np.isfinite(t)
    n_scored = max(1, int(scored.sum()))
    nh = res.n_hypotheses

    def kept(**rules: Any) -> np.ndarray:
        """Features with a hypothesis when the cluster rules are relaxed to ``rules``."""
        offsets = accepted_hypotheses(res.histograms, res.candidates, replace(opt, **rules))[3]
        return np.diff(offsets) > 0

    with_candidate = kept(min_cluster_votes=0, min_cluster_fraction=0.0)
    enough_votes = kept(min_cluster_fraction=0.0)
    none = scored & (nh == 0)
    # the truth near an own candidate (disparity of each candidate bin, integer)
    near = np.zeros(n, dtype=bool)
    fi, bi = np.nonzero(res.candidates)
    with np.errstate(invalid="ignore"):
        hit = np.abs(res.disparities[bi] - t[fi]) <= 1.0
    near[fi[hit]] = True
    top = res.top_disparity
    with np.errstate(invalid="ignore"):
        err = np.abs(top - t)
    wrong = scored & (nh > 0) & ~(err <= 1.0)
    other = np.zeros(n, dtype=bool)
    hf = np.repeat(np.arange(n), nh)
    with np.errstate(invalid="ignore"):
        hh = np.abs(res.hyp_disparity - t[hf]) <= 1.0
    other[hf[hh]] = True

    def share(m: np.ndarray) -> float:
        return float(m.sum()) / n_scored

    return {
        "miss_no_hypothesis": share(none),
        "miss_no_cluster_with_candidate": share(none & ~with_candidate),
        "miss_few_votes": share(none & with_candidate & ~enough_votes),
        "miss_small_fraction": share(none & with_candidate & enough_votes),
        "miss_none_truth_near_candidate": share(none & near),
        "miss_wrong_top": share(wrong),
        "miss_wrong_top_truth_in_other": share(wrong & other),
        "miss_wrong_top_within_2px": share(wrong & (err <= 2.0)),
        "miss_wrong_top_truth_near_candidate": share(wrong & near),
    }


def motorcycle_report(
    *,
    repeats: int = 3,
    mirror: bool = False,
    threads: int | None = None,
    options: MatchOptions | None = None,
    **kwargs: Any,
) -> dict[str, Any]:
    """Accuracy and speed of the LDH matcher and of StereoSGBM on the motorcycle pair.

    Parameters
    ----------
    repeats : int
        Timings are the median of this many runs of each matcher, run in
        turn (LDH, SGBM, LDH, SGBM, ...) so that both see the same load.
    mirror : bool
        Use the mirror image of the pair (:func:`motorcycle_pair`).
    threads : int, optional
        Passed to :func:`~sensors.stereo.ldh.match` (by default as many as
        OpenCV uses for this pair).
    options, **kwargs
        Passed to :func:`~sensors.stereo.ldh.match` (the disparity range is
        set from the data unless given).

    Returns
    -------
    dict
        ``features`` (count), ``frac_one_hypothesis``, ``frac_top_within_1px``
        (over features with finite truth, counted as a miss when without a
        hypothesis), ``frac_top_within_1px_matched`` (over those with at least
        one hypothesis), ``frac_truth_among_hypotheses``, ``ms_per_pair``,
        ``sgbm_frac_within_1px`` (same pixels; invalid SGBM pixels count as
        misses), ``sgbm_valid_fraction``, ``sgbm_ms``, ``time_ratio``
        (``ms_per_pair / sgbm_ms``), ``threads`` (of the LDH match),
        ``cv2_threads`` (``cv2.getNumThreads()``, those of SGBM),
        ``disparity_lo``, ``disparity_hi``, ``image_shape``, ``pair``
        (``"motorcycle"`` or ``"motorcycle-mirror"``), and the ``miss_*``
        shares of :func:`miss_breakdown`.
    """
    left, right, truth = motorcycle_pair(mirror=mirror)
    finite = np.isfinite(truth)
    lo = max(0, int(math.floor(float(truth[finite].min()))) - 1)
    hi = int(math.ceil(float(truth[finite].max()))) + 1
    kwargs.setdefault("disparity_range", (lo, hi))
    times, sg_times, res, sg = [], [], None, None
    for _ in range(max(1, repeats)):
        res = match(left, right, options=options, threads=threads, **kwargs)
        times.append(res.seconds)
        sg, s = sgbm_disparity(left, right, kwargs["disparity_range"])
        sg_times.append(s)
    assert res is not None and sg is not None
    t = truth[res.rows, res.cols]
    has_t = np.isfinite(t)
    nh = res.n_hypotheses
    top = res.top_disparity
    with np.errstate(invalid="ignore"):
        top_ok = np.abs(top - t) <= 1.0
    among = np.zeros(len(res), dtype=bool)
    fi = np.repeat(np.arange(len(res)), nh)
    hit = np.abs(res.hyp_disparity - t[fi]) <= 1.0
    among[fi[hit]] = True
    sgv = sg[res.rows, res.cols]
    with np.errstate(invalid="ignore"):
        sg_ok = np.abs(sgv - t) <= 1.0
    m = has_t
    ms, sgbm_ms = 1000.0 * float(np.median(times)), 1000.0 * float(np.median(sg_times))
    return {
        "pair": "motorcycle-mirror" if mirror else "motorcycle",
        "features": int(len(res)),
        "features_with_truth": int(m.sum()),
        "frac_one_hypothesis": float(np.mean(nh == 1)),
        "frac_no_hypothesis": float(np.mean(nh == 0)),
        "frac_top_within_1px": float(np.mean(top_ok[m])),
        "frac_top_within_1px_matched": float(np.mean(top_ok[m & (nh > 0)])),
        "frac_truth_among_hypotheses": float(np.mean(among[m])),
        "frac_unique_and_correct": float(np.mean(((nh == 1) & top_ok)[m])),
        "ms_per_pair": ms,
        "sgbm_frac_within_1px": float(np.mean(sg_ok[m])),
        "sgbm_valid_fraction": float(np.mean(np.isfinite(sgv[m]))),
        "sgbm_ms": sgbm_ms,
        "time_ratio": ms / sgbm_ms,
        "threads": res.threads,
        "cv2_threads": int(cv2.getNumThreads()),
        "disparity_lo": float(kwargs["disparity_range"][0]),
        "disparity_hi": float(kwargs["disparity_range"][1]),
        "image_shape": f"{left.shape[0]}x{left.shape[1]}",
        **miss_breakdown(res, truth),
    }


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(motorcycle_report(), indent=2))
