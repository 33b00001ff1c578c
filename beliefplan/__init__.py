"""beliefplan: contingent planning of sensing and motion under uncertainty.

A generalization of Miura & Shirai, "Vision-Motion Planning with Uncertainty"
(ICRA 1992): find the plan of where to look from and what to do after each
possible result that minimizes the expected total cost (their eq. 3).

What a domain author writes against and what a user calls is importable from
here: the interfaces of the domain contract and the parts a domain is built
from (the belief types, the linear-Gaussian look, Fig. 2's rule), the errors
of bad input, ``plan``, ``simulate`` and ``evaluate``, and the registry.  The
rest (the discretization helpers, the plan's node types, the statistics, the
other errors, the sweeps, the conformance checks in ``beliefplan.testing``) is
imported from its module; ``docs/api.md`` lists both.
"""

from __future__ import annotations

from .beliefs import DiscreteBelief, GaussianBelief, GaussianLikelihood, GaussianMixtureBelief, GridBelief
from .conditions import Condition, Reading
from .errors import BeliefPlanError, InvalidBelief, InvalidProblem, ParseError
from .interfaces import (
    Action,
    Belief,
    CostModel,
    Decision,
    Outcome,
    Pose,
    Problem,
    SearchHints,
    SensorModel,
    Simulator,
    Step,
    Termination,
)
from .measurement import LinearGaussianMeasurement, LinearGaussianSensor
from .planner import plan
from .plans.evaluation import evaluate
from .plans.io import load_plan
from .plans.plan import Plan
from .pomdp.model import DiscretePOMDP
from .registry import make, register, registry
from .simulate import simulate
from .termination import ThresholdRule

__version__ = "0.1.0"

__all__ = [
    "Action",
    "Belief",
    "BeliefPlanError",
    "Condition",
    "CostModel",
    "Decision",
    "DiscreteBelief",
    "DiscretePOMDP",
    "GaussianBelief",
    "GaussianLikelihood",
    "GaussianMixtureBelief",
    "GridBelief",
    "InvalidBelief",
    "InvalidProblem",
    "LinearGaussianMeasurement",
    "LinearGaussianSensor",
    "Outcome",
    "ParseError",
    "Plan",
    "Pose",
    "Problem",
    "Reading",
    "SearchHints",
    "SensorModel",
    "Simulator",
    "Step",
    "Termination",
    "ThresholdRule",
    "evaluate",
    "load_plan",
    "make",
    "plan",
    "register",
    "registry",
    "simulate",
]
