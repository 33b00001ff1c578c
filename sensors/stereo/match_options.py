"""The parameters of the LDH matcher (section V.B), validated once.

One frozen value holds every threshold of the matcher's steps: the edge
features (``blur_sigma``, ``min_contrast``, ``max_slant``), their candidate
partners (``disparity_range``, ``contrast_tol``, ``angle_tol``), the local
disparity histogram (``window``) and its clustering into hypotheses
(``bin_fraction``, ``min_cluster_fraction``, ``min_cluster_votes``,
``max_gap``, ``candidate_tolerance``, ``max_hypotheses``).

Every value is checked once, here: ranges and sizes against the limits of
:mod:`.limits` (a range of more than :data:`~.limits.MAX_DISPARITIES`
disparities is refused before any image is read).

>>> MatchOptions(disparity_range=(30.0, 70)).disparity_range
(30, 70)
>>> MatchOptions(disparity_range=(0, 100000))  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
beliefplan.errors.InvalidProblem: disparity_range (0, 100000) spans 100,001 disparities, more than ...
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from beliefplan.errors import InvalidProblem

from . import limits

__all__ = ["MatchOptions", "MATCH_PRESETS"]

#: Named settings chosen on synthetic pairs by ``benchmarks/studies/stereo/select_match_options.py``
#: (the options each changes from the defaults).  They are not the defaults:
#: each changes the two-box first view.  ``"synthetic-rate"`` is rule 1's
#: choice, the highest within-1-px rate of the candidate test's grid (its
#: corner, reached by scoring fewer features: a left edge without a candidate
#: is not one); ``"synthetic-dominant"`` is rule 2's, the changes that raise
#: both the rate and the number of correct features.
MATCH_PRESETS: dict[str, dict[str, Any]] = {
    "synthetic-rate": {"contrast_tol": 0.15, "angle_tol": math.radians(10.0)},
    "synthetic-dominant": {
        "bin_fraction": 0.1, "max_gap": 0, "min_cluster_fraction": 0.2, "min_cluster_votes": 1,
        "window": (21, 31),
    },
}


@dataclass(frozen=True)
class MatchOptions:
    """Parameters of the LDH matcher (all keyword arguments of :func:`~sensors.stereo.ldh.match`).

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

    Raises
    ------
    InvalidProblem
        For a value of the wrong type or out of its range, naming the field,
        the value and the range: ``0 <= lo <= hi`` with at most
        :data:`~.limits.MAX_DISPARITIES` disparities, a window of
        1..:data:`~.limits.MAX_WINDOW` pixels, a blur of at most
        :data:`~.limits.MAX_BLUR_SIGMA`, a candidate tolerance of at most
        :data:`~.limits.MAX_CANDIDATE_TOLERANCE`, finite thresholds ``>= 0``,
        fractions in [0, 1], whole counts.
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
        lo, hi = _pair(self.disparity_range, "disparity_range")
        if lo < 0 or hi < lo:
            raise InvalidProblem(
                f"disparity_range must satisfy 0 <= lo <= hi, got {tuple(self.disparity_range)!r}"
            )
        if hi - lo + 1 > limits.MAX_DISPARITIES:
            raise InvalidProblem(
                f"disparity_range {(lo, hi)!r} spans {hi - lo + 1:,} disparities, more than the "
                f"limit {limits.MAX_DISPARITIES:,} (MAX_DISPARITIES, docs/stereo.md#limits)"
            )
        object.__setattr__(self, "disparity_range", (lo, hi))
        wh, ww = _pair(self.window, "window")
        side = limits.MAX_WINDOW
        if not (1 <= wh <= side and 1 <= ww <= side):
            raise InvalidProblem(
                f"window must be (height, width) in 1..{side} pixels, got {tuple(self.window)!r}"
            )
        object.__setattr__(self, "window", (wh, ww))
        for name, top in (("min_contrast", math.inf), ("contrast_tol", math.inf),
                          ("angle_tol", math.inf), ("max_slant", math.inf), ("bin_fraction", 1.0),
                          ("min_cluster_fraction", 1.0), ("blur_sigma", limits.MAX_BLUR_SIGMA)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise InvalidProblem(f"{name} must be a number, got {v!r}")
            if not 0 <= v <= top or (top == math.inf and not math.isfinite(v)):
                rng = "a finite number >= 0" if top == math.inf else f"in [0, {top}]"
                raise InvalidProblem(f"{name} must be {rng}, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name, most in (("min_cluster_votes", None), ("max_gap", limits.MAX_DISPARITIES),
                           ("candidate_tolerance", limits.MAX_CANDIDATE_TOLERANCE)):
            object.__setattr__(self, name, _whole(getattr(self, name), name, 0, most))
        if self.max_hypotheses is not None:
            object.__setattr__(
                self, "max_hypotheses", _whole(self.max_hypotheses, "max_hypotheses", 1, None)
            )


    @classmethod
    def preset(cls, name: str, **overrides: Any) -> MatchOptions:
        """The options of the named :data:`MATCH_PRESETS` entry, with ``overrides`` on top.

        Raises
        ------
        InvalidProblem
            For a name that is not a preset (the message lists them).

        Examples
        --------
        >>> MatchOptions.preset("synthetic-rate", disparity_range=(6, 61)).contrast_tol
        0.15
        """
        if name not in MATCH_PRESETS:
            raise InvalidProblem(f"unknown matcher preset {name!r}; presets: {', '.join(MATCH_PRESETS)}")
        return cls(**{**MATCH_PRESETS[name], **overrides})


def _whole(value: object, name: str, least: int, most: int | None) -> int:
    """``value`` as an int in ``least..most``; refuses bools, fractions, NaN and other types."""
    shown = repr(value) if len(repr(value)) <= 30 else f"a number of {len(repr(value))} digits"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidProblem(f"{name} must be a whole number, got {shown}")
    if isinstance(value, (int, np.integer)):
        v = int(value)
    elif float(value).is_integer():  # 30.0; NaN and infinities are not
        v = int(value)
    else:
        raise InvalidProblem(f"{name} must be a whole number, got {shown}")
    if v < least or (most is not None and v > most):
        span = f">= {least}" if most is None else f"in {least:,}..{most:,}"
        raise InvalidProblem(f"{name} must be {span}, got {shown}")
    return v


def _pair(value: object, name: str) -> tuple[int, int]:
    """``value`` as a pair of ints (``(30.0, 70)`` is ``(30, 70)``)."""
    try:
        a, b = cast("tuple[object, object]", value)
    except (TypeError, ValueError):
        raise InvalidProblem(f"{name} must be a pair of whole numbers, got {value!r}") from None
    return _whole(a, name, -(2**62), 2**62), _whole(b, name, -(2**62), 2**62)
