"""Planning by decomposition, for problems whose belief is a product of independent factors (issue 22).

Miura & Shirai close with "to divide the problem into subproblems and to
apply our method to each subproblem" (section VII).  A problem whose world is
made of independent parts declares it (a :class:`Factors` among its
capabilities, asked for by ``problem.capability(Factors)``); ``beliefplan.plan(problem,
decompose=True)`` then solves one subproblem per factor with the planner we
have and composes them through a route-level search over the problem's
roadmap, re-planning after each observation (:func:`plan_decomposed`).  The
modules:

* :mod:`.factors` -- the declaration and its series check;
* :mod:`.compose` -- a factor's subproblem and the composed policy of a sequence of factors;
* :mod:`.planner` -- the route-level search, the re-planning, the bound;
* :mod:`.lazy` -- plans whose sub-plans are made when they are reached;
* :mod:`.bounds` -- the hindsight (perfect-information) value, a lower bound;
* :mod:`.baselines` -- the policies it is measured against: optimistic,
  pessimistic, hindsight, monolithic.

``docs/decomposition.md`` says what is exact, proves the bound, and gives the
measurements.
"""

from __future__ import annotations

from . import baselines as baselines  # the module: beliefplan.decompose.baselines.optimistic ...
from .baselines import BASELINES, baseline
from .bounds import HindsightBound, hindsight_bound, hindsight_costs
from .factors import Crossing, Factors, check_series, factors_of
from .lazy import REPLAN, LazyBranch, LazyPlan
from .planner import DecomposeOptions, DecomposeStats, plan_decomposed

__all__ = ["BASELINES", "Crossing", "DecomposeOptions", "DecomposeStats", "Factors", "HindsightBound",
           "LazyBranch", "LazyPlan", "REPLAN", "baseline", "check_series", "factors_of",
           "hindsight_bound", "hindsight_costs", "plan_decomposed"]
