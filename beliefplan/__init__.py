"""beliefplan: contingent planning of sensing and motion under uncertainty.

A generalization of Miura & Shirai, "Vision-Motion Planning with Uncertainty"
(ICRA 1992): find the plan of where to look from and what to do after each
possible result that minimizes the expected total cost (their eq. 3).
"""

from __future__ import annotations

from .beliefs import (
    DiscreteBelief,
    GaussianBelief,
    GaussianMixtureBelief,
    GridBelief,
    chi2_gate,
    discretize_normal,
    mahalanobis2,
)
from .errors import (
    BeliefPlanError,
    FusionError,
    ImageError,
    InvalidBelief,
    InvalidProblem,
    ParseError,
    SimulationError,
    UnknownDomain,
)
from .interfaces import (
    Action,
    Belief,
    CostModel,
    Decision,
    Outcome,
    Problem,
    SensorModel,
    Step,
)
from .plan import Branch, DecisionNode, LeafNode, Plan, PlanStats
from .planner import PlannerOptions, plan
from .pomdp import DiscretePOMDP
from .registry import domain_names, make, register, registry
from .simulate import SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    "Action",
    "Branch",
    "DecisionNode",
    "DiscretePOMDP",
    "LeafNode",
    "Plan",
    "PlanStats",
    "PlannerOptions",
    "SimulationResult",
    "domain_names",
    "make",
    "plan",
    "register",
    "registry",
    "simulate",
    "Belief",
    "BeliefPlanError",
    "CostModel",
    "Decision",
    "DiscreteBelief",
    "FusionError",
    "GaussianBelief",
    "GaussianMixtureBelief",
    "GridBelief",
    "ImageError",
    "InvalidBelief",
    "InvalidProblem",
    "Outcome",
    "ParseError",
    "Problem",
    "SensorModel",
    "SimulationError",
    "Step",
    "UnknownDomain",
    "chi2_gate",
    "discretize_normal",
    "mahalanobis2",
]
