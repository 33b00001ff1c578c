"""Plans: what :func:`beliefplan.plan` returns and everything done with one.

* :mod:`.nodes` -- the plan's nodes and the search statistics;
* :mod:`.plan` -- :class:`Plan`, the contingent plan with its renderings;
* :mod:`.io` -- JSON in and out;
* :mod:`.compress` -- sibling outcomes that lead to the same motion merged;
* :mod:`.policy_graph` -- the plan as a controller (a DAG);
* :mod:`.executor` -- the plan run in a robot's control loop;
* :mod:`.evaluation` -- a plan's exact value under another problem.
"""

from .nodes import Branch, DecisionNode, LeafNode, PlanNode, PlanStats
from .plan import Plan

__all__ = ["Branch", "DecisionNode", "LeafNode", "Plan", "PlanNode", "PlanStats"]
