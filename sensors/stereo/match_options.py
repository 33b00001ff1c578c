"""The parameters of the LDH matcher (section V.B), validated once.

One frozen value holds every threshold of the matcher's steps: the edge
features (``blur_sigma``, ``min_contrast``, ``max_slant``), their candidate
partners (``disparity_range``, ``contrast_tol``, ``angle_tol``), the local
disparity histogram (``window``) and its clustering into hypotheses
(``bin_fraction``, ``min_cluster_fraction``, ``min_cluster_votes``,
``max_gap``, ``candidate_tolerance``, ``max_hypotheses``).

>>> MatchOptions(disparity_range=(30.0, 70)).disparity_range
(30, 70)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from beliefplan.errors import InvalidProblem

__all__ = ["MatchOptions"]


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
