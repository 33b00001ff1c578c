"""Validation of the LDH matcher on a real pair: Middlebury's motorcycle (via scikit-image).

``skimage.data.stereo_motorcycle()`` returns the left and right RGB images and
the ground-truth disparity ``D`` (left ``(r, c)`` matches right
``(r, c - D[r, c])``; ``D`` is ``+inf`` where unknown).  :func:`motorcycle_report`
runs :func:`~sensors.stereo.ldh.match` on the grayscale pair with the
disparity range of the finite ``D`` and compares it, at the same feature
pixels, with OpenCV's dense semi-global matcher ``cv2.StereoSGBM``.

Run ``python -m sensors.stereo.validate`` to print the report.
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

import cv2
import numpy as np

from .ldh import match
from .match_options import MatchOptions

__all__ = ["motorcycle_report", "sgbm_disparity"]


def sgbm_disparity(
    left: np.ndarray, right: np.ndarray, disparity_range: tuple[int, int], *, block_size: int = 5
) -> tuple[np.ndarray, float]:
    """Dense disparity of OpenCV's StereoSGBM (NaN where invalid) and its wall time in seconds."""
    lo, hi = disparity_range
    num = int(math.ceil((hi - lo + 1) / 16.0) * 16)
    sgbm = cv2.StereoSGBM_create(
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


def motorcycle_report(
    *, repeats: int = 3, options: MatchOptions | None = None, **kwargs: Any
) -> dict[str, float]:
    """Accuracy and speed of the LDH matcher and of StereoSGBM on the motorcycle pair.

    Parameters
    ----------
    repeats : int
        Timings are the median of this many runs.
    options, **kwargs
        Passed to :func:`~sensors.stereo.ldh.match` (the disparity range is
        set from the data unless given).

    Returns
    -------
    dict
        ``features`` (count), ``frac_one_hypothesis``, ``frac_top_within_1px``
        (over features with finite truth and at least one hypothesis counted
        as a miss when none), ``frac_truth_among_hypotheses``, ``ms_per_pair``,
        ``sgbm_frac_within_1px`` (same pixels; invalid SGBM pixels count as
        misses), ``sgbm_valid_fraction``, ``sgbm_ms``, ``disparity_lo``,
        ``disparity_hi``, ``image_shape``.
    """
    from skimage import data

    left_rgb, right_rgb, truth = data.stereo_motorcycle()
    left = cv2.cvtColor(np.ascontiguousarray(left_rgb), cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(np.ascontiguousarray(right_rgb), cv2.COLOR_RGB2GRAY)
    finite = np.isfinite(truth)
    lo = max(0, int(math.floor(float(truth[finite].min()))) - 1)
    hi = int(math.ceil(float(truth[finite].max()))) + 1
    kwargs.setdefault("disparity_range", (lo, hi))
    times, res = [], None
    for _ in range(max(1, repeats)):
        res = match(left, right, options=options, **kwargs)
        times.append(res.seconds)
    assert res is not None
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
    sg_times, sg = [], None
    for _ in range(max(1, repeats)):
        sg, s = sgbm_disparity(left, right, kwargs["disparity_range"])
        sg_times.append(s)
    assert sg is not None
    sgv = sg[res.rows, res.cols]
    with np.errstate(invalid="ignore"):
        sg_ok = np.abs(sgv - t) <= 1.0
    m = has_t
    return {
        "features": int(len(res)),
        "features_with_truth": int(m.sum()),
        "frac_one_hypothesis": float(np.mean(nh == 1)),
        "frac_no_hypothesis": float(np.mean(nh == 0)),
        "frac_top_within_1px": float(np.mean(top_ok[m])),
        "frac_truth_among_hypotheses": float(np.mean(among[m])),
        "frac_unique_and_correct": float(np.mean(((nh == 1) & top_ok)[m])),
        "ms_per_pair": 1000.0 * float(np.median(times)),
        "sgbm_frac_within_1px": float(np.mean(sg_ok[m])),
        "sgbm_valid_fraction": float(np.mean(np.isfinite(sgv[m]))),
        "sgbm_ms": 1000.0 * float(np.median(sg_times)),
        "disparity_lo": float(kwargs["disparity_range"][0]),
        "disparity_hi": float(kwargs["disparity_range"][1]),
        "image_shape": f"{left.shape[0]}x{left.shape[1]}",
    }


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(motorcycle_report(), indent=2))
