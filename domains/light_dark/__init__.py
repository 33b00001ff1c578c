"""Light-dark: move in order to sense better (Platt, Tedrake, Kaelbling & Lozano-Perez 2010).

The continuous belief-space benchmark of "Belief space planning assuming
maximum likelihood observations" (RSS 2010).  A robot in the plane does not
know exactly where it is: its belief over its position is a normal
distribution.  It observes its position with a noise whose standard deviation
grows with the squared distance from a light along the x axis,

.. math:: \\sigma(v) = \\sigma_{min} + k\\,(v_x - x_{light})^2,

and it must end at a goal.  Heading for the goal straight away is short but
blind; a detour into the light is long but ends with a sharp belief.  It is
the paper's idea (choose where to sense from, weighing the motion against the
information) in another setting.

The model, as a beliefplan :class:`~beliefplan.Problem`:

* the pose is the viewpoint the robot last commanded itself to (start, or a
  point of a regular grid of candidate viewpoints); the belief is a
  :class:`~beliefplan.GaussianBelief` over the robot's position *relative to
  that pose* (mean: the estimated offset, covariance: the uncertainty), so
  equal uncertainty at the same viewpoint is recognized as the same belief by
  the planner's memo;
* action "look@x,y" commands the motion from the estimated position to the
  grid point, charged as the paper's :math:`C_m(x_i, x_{i+1})`: ``move_cost``
  times the nominal distance between the two viewpoints, plus ``look_cost``
  (:math:`C_v`); then it measures
  the position ``z = x + v``, ``v ~ N(0, sigma(x,y)^2 I)``;
* the predicted innovation ``z - target ~ N(0, S)`` is discretized into
  ``n_outcomes`` equally probable bins along each principal axis of ``S``
  (:func:`beliefplan.beliefs.discretize_normal`); each bin's posterior is the Kalman
  posterior at the bin's conditional mean.  All bins share one posterior
  covariance, so a look is predicted by one vectorized Kalman update (the
  Joseph form filterpy uses) per prior covariance and target, shared by every
  belief that differs only by its mean offset;
* the final decision "go-to-goal" drives from the estimated position to the
  goal: ``move_cost * E|goal - estimate| + miss_cost * E|error|^2``, the
  expected squared error being the trace of the covariance: the cost grows
  with the remaining uncertainty.  It is taken at once (Fig. 2 a) when the
  trace falls under ``decide_below``.

In execution (:meth:`LightDarkWorld.step <domains.light_dark.problem.LightDarkWorld.step>`) the
robot knows its real measurement
and keeps the exact Kalman estimate; the plan's branch stands for it with the
representative of its bin.  The covariance after a measurement does not depend
on the measured value, so planned and realized uncertainty agree exactly.  The
final drive's length depends on where the estimate lies in its bin: each
outcome's belief is a :class:`~domains.light_dark.cells.CellBelief` that
carries the estimate's distribution within the bin, and "go-to-goal" charges
the exact expected distance over it (:mod:`.cells`; charging it at the bin's
mean, as before issue 23, was Jensen-optimistic: 6,749 planned against 13,606
realized at ``motion_noise=10, initial_std=100``).

Every covariance of the domain is a multiple of the identity, so a bin is a
rectangle of the estimated position after the look.  An outcome's condition
is that rectangle: ``x`` in its interval, and ``y`` in its interval as a
further range (:attr:`Condition.also`); a real measurement's reading holds
the estimate's ``x`` and ``y`` (the sensor's :meth:`~beliefplan.LinearGaussianSensor.reading`
reads a raw position).  :meth:`~beliefplan.LinearGaussianSensor.outcomes_cut` cuts the ``x``
intervals exactly, but not the ``y`` cells.

Motion noise (``motion_noise``, a standard deviation per square root of unit
distance) is optional; it grows with the nominal distance.

Branch-and-bound gets admissible bounds from the structure of the domain
(the search hints :class:`~domains.light_dark.bounds.LightDarkBounds`): every
plan ends by driving to the goal, so it either decides now or looks again,
and a plan that looks again pays a look, ends no sharper than its least
noisy viewpoint allows, and travels through that viewpoint to the goal.
Bounds that tight make the exhaustive search over every viewpoint, ordered
by the action bound, exact and faster than hill-climbing on this domain
(``docs/benchmarks.md``, section "light-dark").

The modules, one concept each, from the bottom up:

* :mod:`.cells` -- :class:`~.cells.CellBelief`, an outcome's posterior with its estimate's cell, and
  the exact expected distance over a cell;
* :mod:`.looks` -- :class:`~.looks.PositionSensor`, the core's linear-Gaussian sensor, one look per
  viewpoint, shared by the beliefs of one covariance;
* :mod:`.bounds` -- :class:`~.bounds.LightDarkBounds`, the search hints: the grid's graph, the
  admissible bounds and the per-belief nodes;
* :mod:`.problem` -- :class:`LightDark`: parameters, the grid, costs, Fig. 2, and the simulated world;
* :mod:`.plots` -- the plan's picture (imported when drawing).
"""

from __future__ import annotations

import inspect
from typing import Any

from .problem import GO, LightDark

__all__ = ["LightDark", "make_light_dark", "GO"]


def make_light_dark(**params: Any) -> LightDark:
    """Light-dark (Platt et al. 2010): detour into the light to localize before going to the goal."""
    return LightDark(**params)


make_light_dark.__signature__ = inspect.signature(LightDark)  # type: ignore[attr-defined]
