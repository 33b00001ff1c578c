"""beliefplan: contingent planning of sensing and motion under uncertainty.

A generalization of Miura & Shirai, "Vision-Motion Planning with Uncertainty"
(ICRA 1992): find the plan of where to look from and what to do after each
possible result that minimizes the expected total cost (their eq. 3).

Everything a domain author or a user needs is importable from here; the
modules behind the names are listed in ``docs/api.md``.  ``beliefplan.testing``
(the conformance checks) and ``beliefplan.sweep`` (plans for many situations,
:mod:`beliefplan.sweeps`) are imported on first use.
"""

from __future__ import annotations

from .beliefs import (
    DiscreteBelief,
    GaussianBelief,
    GaussianLikelihood,
    GaussianMixtureBelief,
    GridBelief,
    bivariate_normal_cdf,
    chi2_gate,
    discretize_fused_mean,
    discretize_normal,
    fused_mean_cells,
    mahalanobis2,
    normal_bin_edges,
    normal_cells,
)
from .conditions import Condition, Reading
from .errors import (
    BeliefPlanError,
    FusionError,
    ImageError,
    InvalidBelief,
    InvalidProblem,
    OutsidePlan,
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
    Pose,
    Problem,
    SearchHints,
    SensorModel,
    Simulator,
    Step,
    Termination,
)
from .measurement import LinearGaussianMeasurement, LinearGaussianSensor, MeasurementBins, bin_index
from .planner import PlannerOptions, plan
from .plans.evaluation import Evaluation, evaluate
from .plans.executor import Executor
from .plans.io import load_plan
from .plans.plan import Branch, DecisionNode, LeafNode, Plan, PlanStats
from .plans.policy_graph import PolicyGraph
from .pomdp.model import DiscretePOMDP
from .registry import domain_names, make, register, registry
from .simulate import SimulationResult, simulate
from .termination import DETOUR, PASS, ThresholdRule
from .validation import check_number, check_params

__version__ = "0.1.0"

__all__ = [
    "Action",
    "Belief",
    "BeliefPlanError",
    "Branch",
    "Condition",
    "CostModel",
    "DETOUR",
    "Decision",
    "DecisionNode",
    "DiscreteBelief",
    "DiscretePOMDP",
    "Evaluation",
    "Executor",
    "FusionError",
    "GaussianBelief",
    "GaussianLikelihood",
    "GaussianMixtureBelief",
    "GridBelief",
    "ImageError",
    "InvalidBelief",
    "InvalidProblem",
    "LeafNode",
    "LinearGaussianMeasurement",
    "LinearGaussianSensor",
    "MeasurementBins",
    "Outcome",
    "OutsidePlan",
    "PASS",
    "ParseError",
    "Plan",
    "PlanStats",
    "PlannerOptions",
    "PolicyGraph",
    "Pose",
    "Problem",
    "Reading",
    "SearchHints",
    "SensorModel",
    "SimulationError",
    "SimulationResult",
    "Simulator",
    "Step",
    "Termination",
    "ThresholdRule",
    "UnknownDomain",
    "bin_index",
    "bivariate_normal_cdf",
    "check_number",
    "check_params",
    "chi2_gate",
    "discretize_fused_mean",
    "discretize_normal",
    "domain_names",
    "evaluate",
    "fused_mean_cells",
    "load_plan",
    "mahalanobis2",
    "make",
    "normal_bin_edges",
    "normal_cells",
    "plan",
    "register",
    "registry",
    "simulate",
    "sweep",
    "testing",
]


def __getattr__(name: str) -> object:
    # beliefplan.testing imports the planner's whole conformance machinery; load it on first use
    if name == "testing":
        import importlib

        return importlib.import_module(".testing", __name__)
    if name == "sweep":  # the sweep extra's entry (dask is imported only when a sweep runs)
        from .sweeps.run import sweep

        return sweep
    raise AttributeError(f"module 'beliefplan' has no attribute {name!r}")
