"""Running a plan: what a robot's control loop calls.

>>> import beliefplan
>>> tiger = beliefplan.make("tiger")
>>> ex = beliefplan.plan(tiger, horizon=3).executor()
>>> ex.action.name
'listen'
>>> ex.observe("hear-left").name
'listen'
>>> ex.observe("hear-left").name, ex.done
('open-right', True)

The executor starts at the plan's root; :attr:`Executor.action` is what to do
now (an :class:`~beliefplan.Action`, or the final
:class:`~beliefplan.Decision` once :attr:`Executor.done`).  After doing it,
the loop passes the real measurement to :meth:`Executor.observe`, which picks
the branch whose condition holds (:meth:`Condition.matches`) and returns the
next thing to do.  A measurement outside every branch raises
:class:`~beliefplan.errors.OutsidePlan` naming it and the branches.
:func:`beliefplan.simulate` runs plans through this class, so what is
simulated is what a robot runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..conditions import Reading, as_reading
from ..errors import OutsidePlan
from ..interfaces import Action, Decision
from .nodes import Branch, DecisionNode, LeafNode, PlanNode

__all__ = ["Executor", "ExecutedStep"]


@dataclass(frozen=True)
class ExecutedStep:
    """One step of a run: the action taken, the reading and the branch it selected."""

    action: Action
    reading: Reading
    branch: Branch


class Executor:
    """Follows a plan (or a policy graph) one measurement at a time.

    Parameters
    ----------
    plan : Plan or PolicyGraph
        Any plan: as searched, compressed, a policy graph, or read from JSON
        (:func:`beliefplan.load_plan`); only its ``root`` is read.
    problem : Problem, optional
        Turns raw measurements into readings through
        its sensor's :meth:`~beliefplan.SensorModel.reading` (a two-box look's stereo pair).

    Attributes
    ----------
    node : DecisionNode or LeafNode
        Where the run is in the plan.
    history : list of ExecutedStep
    """

    def __init__(self, plan: Any, problem: Any = None) -> None:
        self.plan = plan
        self.problem = problem
        self.node: PlanNode = plan.root
        self.history: list[ExecutedStep] = []

    @property
    def done(self) -> bool:
        """Whether the plan has ended (the final decision, if any, is :attr:`action`)."""
        return isinstance(self.node, LeafNode)

    @property
    def action(self) -> Action | Decision | None:
        """What to do now: the action to take, or at the end the final decision (``None``: stop)."""
        n = self.node
        return n.action if isinstance(n, DecisionNode) else n.decision

    def reset(self) -> None:
        """Back to the root, for the next run."""
        self.node = self.plan.root
        self.history = []

    def _current(self) -> DecisionNode:
        n = self.node
        if not isinstance(n, DecisionNode):
            what = "stop" if n.decision is None else n.decision.name
            raise OutsidePlan(f"the plan has ended ({what}); there is nothing to observe")
        return n

    def read(self, measurement: Any) -> Reading:
        """``measurement`` as a :class:`~beliefplan.Reading` (through the problem's hook, if any)."""
        n = self._current()
        if self.problem is not None:
            return self.problem.sensor.reading(n.belief, n.pose, n.action, measurement)
        return as_reading(measurement)

    def branch_for(self, measurement: Any) -> Branch:
        """The branch of the current node that ``measurement`` selects (the run does not move)."""
        return select(self._current(), self.read(measurement))

    def observe(self, measurement: Any) -> Action | Decision | None:
        """Take the real ``measurement`` of the current action; return what to do next.

        ``measurement`` is a :class:`~beliefplan.Reading`, an observation or
        hypothesis name, a number, a ``(name, value)`` pair, a mapping, or
        whatever the problem's sensor reads (:meth:`~beliefplan.SensorModel.reading`).
        """
        n = self._current()
        reading = self.read(measurement)
        b = select(n, reading)
        self.history.append(ExecutedStep(n.action, reading, b))
        self.node = b.node
        return self.action


def select(node: DecisionNode, reading: Reading) -> Branch:
    """The one branch of ``node`` whose condition ``reading`` satisfies.

    Structured conditions decide; when none holds and the reading carries an
    outcome label (a domain whose :meth:`Simulator.step` reports only labels),
    the branch carrying that label is taken.

    Raises
    ------
    OutsidePlan
        If no branch, or more than one, holds.
    """
    hits = [b for b in node.branches if b.when.matches(reading)]
    if not hits and reading.label is not None:
        hits = [b for b in node.branches if reading.label == b.label or reading.label in b.label.split("|")]
    if len(hits) == 1:
        return hits[0]
    listed = "; ".join(b.text for b in node.branches)
    needs = sorted({b.when.variable for b in node.branches if b.when.cuts and b.when.variable is not None})
    if not hits and reading.value is None and needs:
        raise OutsidePlan(f"measurement {str(reading)!r} after {node.action.name!r} has no value, and the "
                          f"plan's branches depend on {', '.join(needs)} ({listed}): give the measured value")
    if not hits:
        raise OutsidePlan(f"measurement {str(reading)!r} after {node.action.name!r} is outside every branch "
                          f"of the plan ({listed})")
    raise OutsidePlan(f"measurement {str(reading)!r} after {node.action.name!r} fits {len(hits)} branches "
                      f"({'; '.join(b.text for b in hits)}): give the measured value as well")
