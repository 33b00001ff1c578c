"""Stereo vision with quantization error and ambiguous correspondences (Miura & Shirai, section V).

One concept per module, each importing only the ones above it in this list:

* :mod:`.covariance` -- the quantization error of a measured point as a 2-D
  normal: the linearized covariance of triangulation in the rig frame, and
  the Gaussian product of several views (V.A, eq. 2);
* :mod:`.rig` -- the rig: frames, projection, triangulation, visibility and
  the world covariance of a triangulated point from one or many poses (V.A);
* :mod:`.distance` -- the distance between two features, eq. 4: its normal by
  linearization, its grid form, its support width, ``P(d >= W)``;
* :mod:`.viewpoint_map` -- the uncertainty map of Fig. 4 over a grid of viewpoints;
* :mod:`.render` -- synthetic pairs of textured boxes with ground truth;
* :mod:`.limits` -- the sizes the matcher accepts, checked before any work
  (measured by ``benchmarks/studies/stereo/measure_limits.py``);
* :mod:`.match_options` -- the parameters of the LDH matcher (V.B);
* :mod:`.disparity_histogram` -- edge features, their candidate partners and
  the local disparity histogram around each (V.B);
* :mod:`.hypotheses` -- the histogram's clusters as a feature's hypotheses,
  and their Gaussian mixture (V.B, Figs. 5-8);
* :mod:`.ldh` -- the matcher that runs these steps on a pair (V.B);
* :mod:`.ambiguity` -- the worst-case view test of Figs. 9-10 and occlusion (V.C);
* :mod:`.plots` -- the paper's figures; :mod:`.image_files` -- image files read
  header first, in our words; :mod:`.cli` -- ``beliefplan stereo-match``;
* :mod:`.synthetic` -- random rectified pairs of slanted textured planes with
  exact ground truth (held-out data for choosing matcher settings);
* :mod:`.errors` -- :class:`ImageError`, an image the matcher cannot use.

Every public name of these modules but :mod:`.limits`, :mod:`.plots`,
:mod:`.cli` and :mod:`.synthetic` is importable from this
package (``from sensors.stereo import StereoRig``; the accuracy report on the
Middlebury motorcycle pair is the study ``benchmarks/studies/stereo/validate.py``); the limits are read as
``sensors.stereo.limits.MAX_PIXELS`` (a caller may raise them).  Plotting is
imported lazily (``from sensors.stereo import plots``), the validation and the
synthetic pairs from their modules.
"""

from __future__ import annotations

from .ambiguity import (
    AmbiguityResult,
    false_positions,
    mahalanobis_test,
    occludes,
    worst_case_resolves,
)
from .covariance import QUANTIZATION_SIGMA, fuse_views, fused_covariance, inverse_2x2, local_covariance
from .disparity_histogram import (
    Candidates,
    EdgeMap,
    candidate_pairs,
    candidate_volume,
    check_pair,
    disparity_histograms,
    edge_map,
    pair_histograms,
)
from .distance import (
    distance_distribution_grid,
    distance_distribution_linear,
    distance_extremes,
    distance_sf,
    distance_support_width,
    prob_distance_at_least,
)
from .errors import ImageError
from .hypotheses import Cluster, Feature, accepted_hypotheses, feature_clusters, feature_mixture
from .ldh import MatchResult, feature_hypotheses, match
from .match_options import MATCH_PRESETS, MatchOptions
from .render import TEXTURES, Box, StereoPair, render_pair
from .rig import StereoRig, heading_towards, point_covariances, rotation, world_to_local
from .viewpoint_map import UncertaintyMap, uncertainty_map

__all__ = [
    "MATCH_PRESETS",
    "QUANTIZATION_SIGMA",
    "TEXTURES",
    "AmbiguityResult",
    "Box",
    "Candidates",
    "Cluster",
    "EdgeMap",
    "Feature",
    "ImageError",
    "MatchOptions",
    "MatchResult",
    "StereoPair",
    "StereoRig",
    "UncertaintyMap",
    "accepted_hypotheses",
    "candidate_pairs",
    "candidate_volume",
    "check_pair",
    "disparity_histograms",
    "distance_distribution_grid",
    "distance_distribution_linear",
    "distance_extremes",
    "distance_sf",
    "distance_support_width",
    "edge_map",
    "false_positions",
    "feature_clusters",
    "feature_hypotheses",
    "feature_mixture",
    "fuse_views",
    "fused_covariance",
    "heading_towards",
    "inverse_2x2",
    "local_covariance",
    "mahalanobis_test",
    "match",
    "occludes",
    "pair_histograms",
    "point_covariances",
    "prob_distance_at_least",
    "render_pair",
    "rotation",
    "uncertainty_map",
    "world_to_local",
    "worst_case_resolves",
]
