"""The corridor: Fig. 1-2 of Miura & Shirai in one dimension.

A robot on its approach line at position ``x`` (metres from its start) must
pass a gap of uncertain width ``w`` that lies ``gap_position`` metres ahead, or
take a detour.  Its belief over ``w`` is Gaussian.  It may move forward to any
viewpoint of a grid and measure the width there, with a noise whose standard
deviation grows with the distance to the gap:
``sigma(x) = sigma0 + sigma_per_m * (gap_position - x)``.

Final decisions follow Fig. 2 of the paper (the core's :class:`beliefplan.ThresholdRule`,
:attr:`Corridor.rule`), with robot width ``W``:

(a) ``P(w >= W) >= 1 - delta``: the robot takes the pass;
(c) ``P(w >= W) <= delta``: it takes the detour;
(b) otherwise it observes again or takes the detour, whichever costs less in
    expectation.

The pass costs the drive through the gap and on to the goal; if the gap turns
out narrower than the robot, the robot finds it blocked and detours from the
gap, so the expected cost of "pass" is
``(gap - x) + P(w >= W) * after_gap + P(w < W) * (side + detour_rest)``
(times ``move_cost``).  The detour leaves the approach line straight for the
passageway entrance ``side`` metres to the side at the gap's depth, then runs
``detour_rest`` metres.  Measurements are discretized into ``bins`` equally
probable outcomes at their conditional means (:func:`beliefplan.discretize_normal`)
and fused by the Kalman update (eq. 2 for normals): the core's
:class:`beliefplan.LinearGaussianSensor`, one
:class:`beliefplan.LinearGaussianMeasurement` with ``threshold=None``
(conditional-mean bins) per viewpoint, on its scalar fast path; the bounds use
the same arithmetic over arrays (:func:`beliefplan.measurement.scalar_posteriors`).
Each outcome's condition is its bin of the posterior mean of the width,
``lo <= w < hi`` in metres; a real measurement's reading is the Kalman mean
of ``w`` after it (:attr:`beliefplan.Step.reading`), which a plan's executor
matches against those intervals, also in a compressed plan
(:meth:`beliefplan.Plan.compress`).  The sensor cuts the bins at further
points exactly (:meth:`beliefplan.LinearGaussianSensor.outcomes_cut`).

It is the smallest domain where both hill-climbing over viewpoints and
Gaussian fusion matter: looking from close by is precise but leaves less room
to choose the cheaper way round.

Branch-and-bound gets admissible bounds from the structure of the domain
(the search hints :class:`~.bounds.CorridorBounds`): eq. 3 is
expanded one step further in numpy over every viewpoint, which makes the
bounds exact with up to two steps left, and beyond that a plan that looks
again is bounded by its least detour and a convex-order bound on its chance
of passing.  The exhaustive default is then exact and fast
(``docs/benchmarks.md``, section "corridor").

>>> import beliefplan
>>> plan = beliefplan.plan(beliefplan.make("corridor"), horizon=1, hill_climb=False)
>>> plan.first_action.name.startswith("look@")
True

The modules, one concept each, from the bottom up:

* :mod:`.bounds` -- :class:`~.bounds.CorridorBounds`, the search hints: the viewpoints' line, eq. 3
  one step deeper and the convex-order bound;
* :mod:`.problem` -- :class:`Corridor`: parameters, the sensor, costs, Fig. 2 and the simulated world.
"""

from __future__ import annotations

import inspect
from typing import Any

from beliefplan.termination import DETOUR, PASS

from .problem import Corridor

__all__ = ["Corridor", "make_corridor", "PASS", "DETOUR"]


def make_corridor(**params: Any) -> Corridor:
    """Fig. 1-2 in 1-D: a gap of Gaussian width ahead; look closer, pass or detour."""
    return Corridor(**params)


make_corridor.__signature__ = inspect.signature(Corridor)  # type: ignore[attr-defined]
