"""Fig. 2's termination rule: decide as soon as the probability of success is extreme enough.

Miura & Shirai end a branch of the plan when a final decision can be made
without observing again (their Fig. 2): with robot width :math:`W` and a
small :math:`\\delta`,

(a) :math:`P(gap \\ge W) \\ge 1 - \\delta`: take the pass;
(c) :math:`P(gap \\ge W) \\le \\delta`: take the detour;
(b) otherwise the detour is allowed, the pass is not, and observing again may pay.

:class:`ThresholdRule` is that rule for any probability of success, with the
decisions named by the domain.  A domain gives the probability as a function
of the belief and pose, and passes the rule applied to it
(:meth:`ThresholdRule.on`) as the problem's ``termination``, which answers
:meth:`~beliefplan.Problem.decisions` and
:meth:`~beliefplan.Problem.final_decision`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .interfaces import Belief, Decision, Pose
from .validation import check_number

__all__ = ["ThresholdRule", "ThresholdTest", "PASS", "DETOUR"]

#: The paper's two final motions.
PASS = Decision("pass")
DETOUR = Decision("detour")


@dataclass(frozen=True)
class ThresholdRule:
    """Decide ``accept`` when :math:`p \\ge 1 - \\delta`, ``reject`` when :math:`p \\le \\delta` (Fig. 2).

    Parameters
    ----------
    delta : float
        In (0, 0.5).
    accept : Decision
        The risky decision that needs confidence ("pass").
    reject : Decision
        The safe one, always allowed ("detour").

    Examples
    --------
    >>> rule = ThresholdRule(0.05)
    >>> rule.final_decision(0.97), rule.final_decision(0.5), rule.final_decision(0.01)
    (Decision(name='pass', target=None), None, Decision(name='detour', target=None))
    >>> [d.name for d in rule.decisions(0.5)]
    ['detour']
    >>> on_belief = rule.on(lambda belief, pose: belief)   # a Termination (here a belief is a probability)
    >>> on_belief.final_decision(0.97, None).name, [d.name for d in on_belief.decisions(0.5, None)]
    ('pass', ['detour'])
    """

    delta: float
    accept: Decision = PASS
    reject: Decision = DETOUR

    def __post_init__(self) -> None:
        object.__setattr__(self, "delta", check_number("delta", self.delta, gt=0.0, lt=0.5))

    def decisions(self, p: float) -> tuple[Decision, ...]:
        """The final decisions allowed when the probability of success is ``p`` (case b: ``reject``)."""
        return (self.accept, self.reject) if p >= 1.0 - self.delta else (self.reject,)

    def final_decision(self, p: float) -> Decision | None:
        """``accept`` in case (a), ``reject`` in case (c), ``None`` in case (b) where observing may pay."""
        if p >= 1.0 - self.delta:
            return self.accept
        if p <= self.delta:
            return self.reject
        return None

    def on(self, probability: Callable[[Belief, Pose], float]) -> ThresholdTest:
        """This rule applied to ``probability(belief, pose)``: a problem's ``termination``.

        ``probability`` is the probability of success at a node (``P(gap >= W)``).
        """
        if not callable(probability):
            from .errors import InvalidProblem

            raise InvalidProblem(f"probability must be a function of (belief, pose), got {probability!r}")
        return ThresholdTest(self, probability)


@dataclass(frozen=True)
class ThresholdTest:
    """A :class:`ThresholdRule` applied to a probability of success: a :class:`~beliefplan.Termination`.

    Made by :meth:`ThresholdRule.on`.
    """

    rule: ThresholdRule
    probability: Callable[[Belief, Pose], Any]

    def decisions(self, belief: Belief, pose: Pose) -> tuple[Decision, ...]:
        """Fig. 2: ``accept`` only when the probability is at least ``1 - delta``; ``reject`` always."""
        return self.rule.decisions(self.probability(belief, pose))

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        """Fig. 2 a and c: ``accept`` or ``reject`` without observing again; ``None`` in case b."""
        return self.rule.final_decision(self.probability(belief, pose))
