"""Compatibility: the names of the former ``geometry`` module, now in modules of their own.

Import from the package (``from sensors.stereo import StereoRig``) or from
the module that defines a name:

* :mod:`.rig` -- :class:`StereoRig`, :func:`point_covariances`,
  :func:`rotation`, :func:`heading_towards`, :func:`world_to_local`;
* :mod:`.covariance` -- :func:`local_covariance`, :func:`fuse_views`,
  :func:`fused_covariance`, :func:`inverse_2x2`;
* :mod:`.distance` -- eq. 4: :func:`distance_distribution_linear`,
  :func:`distance_distribution_grid`, :func:`distance_support_width`,
  :func:`prob_distance_at_least`;
* :mod:`.viewpoint_map` -- Fig. 4: :class:`UncertaintyMap`, :func:`uncertainty_map`.

This module will go once no caller imports it.
"""

from __future__ import annotations

# GaussianBelief and GaussianMixtureBelief were importable from here too; they belong to the core.
from beliefplan.beliefs import GaussianBelief, GaussianMixtureBelief

from .covariance import fuse_views, local_covariance
from .distance import (
    distance_distribution_grid,
    distance_distribution_linear,
    distance_support_width,
    prob_distance_at_least,
)
from .rig import StereoRig, heading_towards, point_covariances, world_to_local
from .viewpoint_map import UncertaintyMap, uncertainty_map

__all__ = [
    "GaussianBelief",
    "GaussianMixtureBelief",
    "StereoRig",
    "UncertaintyMap",
    "distance_distribution_grid",
    "distance_distribution_linear",
    "distance_support_width",
    "fuse_views",
    "heading_towards",
    "local_covariance",
    "point_covariances",
    "prob_distance_at_least",
    "uncertainty_map",
    "world_to_local",
]
