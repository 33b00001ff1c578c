"""Plans whose sub-plans are made when they are reached: how a re-planning policy is a plan.

A :class:`LazyBranch` holds the way to make its sub-plan instead of the
sub-plan; reading :attr:`LazyBranch.node` makes it once and keeps it.  A plan
of such branches is an ordinary :class:`~beliefplan.Plan` to everything
that walks it: the executor, :func:`beliefplan.simulate` and
:func:`beliefplan.evaluate` (which reach every node, so they make them all),
the policy graph.  :class:`LazyPlan` is such a plan; it renders and writes
the part above a depth (:meth:`LazyPlan.truncated`) without making the rest.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..conditions import Condition
from ..plans.nodes import Branch, DecisionNode, LeafNode, PlanNode
from ..plans.plan import Plan

__all__ = ["LazyBranch", "LazyPlan", "REPLAN"]

#: The reason of a leaf that stands for a sub-plan not made yet (:meth:`LazyPlan.truncated`).
REPLAN = "re-plan"


class LazyBranch(Branch):
    """A :class:`~beliefplan.Branch` whose sub-plan is made by ``make()`` the first time it is read.

    Parameters
    ----------
    probability : float
    label : str
    condition : Condition or None
    make : callable
        ``make() -> PlanNode``.
    value : float
        What the sub-plan is known to cost at most before it is made (shown by :meth:`LazyPlan.truncated`).
    pose : hashable
        Where the sub-plan starts.
    """

    value: float
    pose: Any

    def __init__(self, probability: float, label: str, condition: Condition | None,
                 make: Callable[[], PlanNode], value: float, pose: Any = None) -> None:
        object.__setattr__(self, "probability", probability)
        object.__setattr__(self, "label", label)
        object.__setattr__(self, "condition", condition)
        object.__setattr__(self, "_make", make)
        object.__setattr__(self, "_node", None)
        object.__setattr__(self, "value", value)
        object.__setattr__(self, "pose", pose)

    @property
    def node(self) -> PlanNode:
        """The sub-plan (made now if it was not yet)."""
        n = self.__dict__["_node"]
        if n is None:
            n = self.__dict__["_make"]()
            object.__setattr__(self, "_node", n)
            object.__setattr__(self, "_make", None)
        return n

    @property
    def made(self) -> bool:
        """Whether the sub-plan has been made."""
        return self.__dict__["_node"] is not None

    def __repr__(self) -> str:
        state = "made" if self.made else "not made"
        return f"LazyBranch({self.probability!r}, {self.label!r}, {state})"


@dataclass(frozen=True)
class LazyPlan(Plan):
    """A plan whose sub-plans are made when reached (see the module docstring).

    ``render`` shows the plan to ``max_depth`` decisions (default 2), making
    the nodes it shows; ``to_dict(max_depth=...)`` writes the plan to a depth,
    each sub-plan below it a leaf of reason :data:`REPLAN` valued at what it
    is known to cost at most.
    """

    def truncated(self, max_depth: int) -> Plan:
        """A plain :class:`~beliefplan.Plan` of this one's first ``max_depth`` decisions.

        Below them, each sub-plan not made yet is a leaf without a decision,
        of reason :data:`REPLAN`, whose cost is what the sub-plan is known to
        cost at most; a sub-plan already made is cut the same way.
        """
        seen: dict[int, PlanNode] = {}

        def cut(n: PlanNode, depth: int) -> PlanNode:
            if isinstance(n, LeafNode):
                return n
            key = id(n)
            if key in seen:
                return seen[key]
            kids = []
            for b in n.branches:
                if depth >= max_depth:
                    if isinstance(b, LazyBranch) and not b.made:
                        value, pose = b.value, b.pose
                    else:
                        value, pose = b.node.expected_cost, b.node.pose
                    child: PlanNode = LeafNode(None, pose, 0, value, None, REPLAN)
                else:
                    child = cut(b.node, depth + 1)
                kids.append(Branch(b.probability, b.label, child, b.condition))
            out = DecisionNode(n.belief, n.pose, n.horizon, n.expected_cost, n.action, n.action_cost,
                               tuple(kids), n.bound)
            seen[key] = out
            return out

        return Plan(root=cut(self.root, 1), expected_cost=self.expected_cost, bound=self.bound,
                    stats=self.stats, options=self.options, rewards=self.rewards,
                    problem_name=self.problem_name, discount=self.discount, notes=self.notes)

    def render(self, *, max_depth: int = 2, expand: bool = False) -> str:
        """The plan to ``max_depth`` decisions (compressed unless ``expand``); only those nodes are made."""
        return self.truncated(max_depth + 1).render(max_depth=max_depth, expand=expand)

    def to_dict(self, max_depth: int | None = None) -> dict[str, Any]:
        """As :meth:`Plan.to_dict`; with ``max_depth``, of :meth:`truncated` (with ``"truncated": depth``)."""
        if max_depth is None:
            return super().to_dict()
        out = self.truncated(max_depth).to_dict()
        out["truncated"] = max_depth
        return out

    def made(self) -> int:
        """Nodes made so far."""
        count, stack, seen = 0, [self.root], set()
        while stack:
            n = stack.pop()
            if id(n) in seen:
                continue
            seen.add(id(n))
            count += 1
            if isinstance(n, DecisionNode):
                for b in n.branches:
                    if not isinstance(b, LazyBranch) or b.made:
                        stack.append(b.node)
        return count
