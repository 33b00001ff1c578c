"""The nodes of a contingent plan: leaves, decision nodes, their branches, and the search statistics.

A plan is a tree (a DAG once memoization shares subtrees) of
:class:`DecisionNode` -- the action chosen at a pose and belief, with one
:class:`Branch` per predicted outcome -- and :class:`LeafNode` -- where a final
decision is made or the horizon ends.  :class:`~beliefplan.Plan` (in
:mod:`beliefplan.plans.plan`) wraps the root; the algorithms on plans
(:mod:`beliefplan.plans.compress`, :mod:`beliefplan.plans.executor`,
:mod:`beliefplan.plans.policy_graph`) work on these nodes and need nothing above them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ..conditions import Condition
from ..interfaces import Action, Belief, Decision, Pose

__all__ = ["LeafNode", "Branch", "DecisionNode", "PlanNode", "PlanStats"]


@dataclass(frozen=True, eq=False)
class LeafNode:
    """Where a branch ends.

    Attributes
    ----------
    reason : str
        ``"decided"`` -- the termination test made a final decision (Fig. 2 a/c);
        ``"best-decision"`` -- deciding now was cheaper than observing again;
        ``"horizon"`` -- no steps left (the best decision, if any, is taken);
        ``"pruned"`` -- the outcome's probability was under the pruning threshold;
        ``"budget"`` -- the node or time budget ran out.
    bound : float
        Bound on ``|expected_cost - optimum|`` at this node.
    """

    belief: Belief | None  # None in a plan read from JSON
    pose: Pose
    horizon: int
    expected_cost: float
    decision: Decision | None
    reason: str
    bound: float = 0.0


@dataclass(frozen=True, eq=False)
class Branch:
    """One predicted outcome of an action: its probability, label, subplan and condition.

    ``condition`` is the outcome's :class:`~beliefplan.Condition` (``None``
    when the domain gave only a label); :attr:`when` always gives one.
    """

    probability: float
    label: str
    node: PlanNode
    condition: Condition | None = None

    @property
    def when(self) -> Condition:
        """The branch's condition: the outcome's, or the label's observation names."""
        if self.condition is not None:
            return self.condition
        c = self.__dict__.get("_from_label")
        if c is None:  # made once: executors and simulations ask at every step
            c = Condition.from_label(self.label)
            object.__setattr__(self, "_from_label", c)
        return c

    @property
    def text(self) -> str:
        """The condition as people read it (the label when the domain gave no structure)."""
        c = self.condition
        return self.label if c is None else c.text()


@dataclass(frozen=True, eq=False)
class DecisionNode:
    """The action chosen at a pose and belief, and what to do after each outcome."""

    belief: Belief | None  # None in a plan read from JSON
    pose: Pose
    horizon: int
    expected_cost: float
    action: Action
    action_cost: float
    branches: tuple[Branch, ...]
    bound: float = 0.0


PlanNode = LeafNode | DecisionNode


@dataclass
class PlanStats:
    """What a search did.

    Attributes
    ----------
    nodes_expanded : int
        Decision nodes whose options were evaluated.
    leaves : int
        Leaf nodes created.
    memo_hits : int
        Transposition-table hits.
    pruned : int
        Outcome branches not expanded because their probability was under the threshold.
    pruned_mass : float
        Sum over pruned branches of their path probability from the root.
    bb_cutoffs : int
        Actions abandoned by branch-and-bound.
    actions_evaluated : int
        Action evaluations (hill-climbing evaluates fewer than exhaustive search).
    seconds : float
        Wall-clock time of the search.
    budget_exhausted : bool
        Whether the node or time budget stopped the search early.
    hill_climbed : bool
        Whether hill-climbing restricted the actions tried (a viewpoint graph existed).
    """

    nodes_expanded: int = 0
    leaves: int = 0
    memo_hits: int = 0
    pruned: int = 0
    pruned_mass: float = 0.0
    bb_cutoffs: int = 0
    actions_evaluated: int = 0
    seconds: float = 0.0
    budget_exhausted: bool = False
    hill_climbed: bool = False

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
