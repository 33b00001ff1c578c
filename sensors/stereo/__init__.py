"""Stereo vision with quantization error and ambiguous correspondences (Miura & Shirai, section V).

* :mod:`.geometry` -- the rig, triangulation and its linearized covariance
  (V.A), fusion of views, the distance distribution of eq. 4 and the
  uncertainty map of Fig. 4;
* :mod:`.render` -- synthetic pairs of textured boxes with ground truth;
* :mod:`.ldh` -- the local-disparity-histogram matcher with multiple
  hypotheses and their Gaussian mixtures (V.B, Figs. 5-8);
* :mod:`.ambiguity` -- the worst-case view test of Figs. 9-10 and occlusion (V.C);
* :mod:`.plots` -- the paper's figures; :mod:`.cli` -- ``beliefplan stereo-match``;
* :mod:`.validate` -- accuracy on the Middlebury motorcycle pair.

Plotting is imported lazily (``from sensors.stereo import plots``).
"""

from __future__ import annotations

from .ambiguity import (
    AmbiguityResult,
    false_positions,
    mahalanobis_test,
    occludes,
    worst_case_resolves,
)
from .geometry import (
    StereoRig,
    UncertaintyMap,
    distance_distribution_grid,
    distance_distribution_linear,
    distance_support_width,
    fuse_views,
    heading_towards,
    point_covariances,
    prob_distance_at_least,
    uncertainty_map,
)
from .ldh import (
    Cluster,
    Feature,
    MatchOptions,
    MatchResult,
    feature_hypotheses,
    feature_mixture,
    match,
)
from .render import Box, StereoPair, render_pair

__all__ = [
    "AmbiguityResult",
    "Box",
    "Cluster",
    "Feature",
    "MatchOptions",
    "MatchResult",
    "StereoPair",
    "StereoRig",
    "UncertaintyMap",
    "distance_distribution_grid",
    "distance_distribution_linear",
    "distance_support_width",
    "false_positions",
    "feature_hypotheses",
    "feature_mixture",
    "fuse_views",
    "heading_towards",
    "mahalanobis_test",
    "match",
    "occludes",
    "point_covariances",
    "prob_distance_at_least",
    "render_pair",
    "uncertainty_map",
    "worst_case_resolves",
]
