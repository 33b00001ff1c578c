"""Belief types: the paper's "distribution information" D.

Four families cover the paper and the classic POMDP benchmarks, one module each:

* :class:`DiscreteBelief` (:mod:`.discrete`) -- a probability vector over
  finitely many hypotheses (Tiger, ``.pomdp`` files, which correspondence
  L1-R1 ... L2-R2 is true);
* :class:`GridBelief` (:mod:`.grid`) -- a distribution discretized on a regular
  grid, the form the paper computes with; Bayes fusion (eq. 2) is an array product;
* :class:`GaussianBelief` (:mod:`.gaussian`) -- a normal distribution, fused with
  a :class:`GaussianLikelihood` by the Kalman update (filterpy), which is eq. 2
  for normals;
* :class:`GaussianMixtureBelief` (:mod:`.mixture`) -- weighted normals, the
  paper's model of ambiguous stereo correspondences (section V.B); fusion pairs
  components and drops the pairs that fail the Mahalanobis test of eq. 5.

All four honour one contract: ``posterior, evidence = belief.update(likelihood)``
(``fuse`` is the same method under the paper's name).  All beliefs are
immutable: their arrays are read-only copies, and equality and hashing go
through a canonical :attr:`~beliefplan.Belief.key` rounded to ``key_decimals``
decimals, so that the planner's memo finds equal beliefs.  Invalid numbers
raise :class:`~beliefplan.errors.InvalidBelief` naming the value.

The numerics that turn a continuous measurement into finitely many outcomes
(:func:`discretize_normal`, :func:`discretize_fused_mean`,
:func:`bivariate_normal_cdf`) are in :mod:`.discretize`.
"""

from __future__ import annotations

from ._checks import PROBABILITY_TOL
from .discrete import DiscreteBelief
from .discretize import (
    bivariate_normal_cdf,
    discretize_fused_mean,
    discretize_normal,
    fused_mean_cells,
    normal_bin_edges,
    normal_cells,
)
from .gaussian import GaussianBelief, GaussianLikelihood, chi2_gate, mahalanobis2
from .grid import GridBelief
from .mixture import GaussianMixtureBelief

__all__ = [
    "PROBABILITY_TOL",
    "DiscreteBelief",
    "GaussianBelief",
    "GaussianLikelihood",
    "GaussianMixtureBelief",
    "GridBelief",
    "bivariate_normal_cdf",
    "chi2_gate",
    "discretize_fused_mean",
    "discretize_normal",
    "fused_mean_cells",
    "mahalanobis2",
    "normal_bin_edges",
    "normal_cells",
]
