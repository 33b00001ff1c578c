"""Fig. 2's termination rule: decide as soon as the probability of success is extreme enough.

Miura & Shirai end a branch of the plan when a final decision can be made
without observing again (their Fig. 2): with robot width :math:`W` and a
small :math:`\\delta`,

(a) :math:`P(gap \\ge W) \\ge 1 - \\delta`: take the pass;
(c) :math:`P(gap \\ge W) \\le \\delta`: take the detour;
(b) otherwise the detour is allowed, the pass is not, and observing again may pay.

:class:`ThresholdRule` is that rule for any probability of success, with the
decisions named by the domain.  A domain computes the probability and
delegates :meth:`~beliefplan.Problem.decisions` and
:meth:`~beliefplan.Problem.final_decision` to the rule.
"""

from __future__ import annotations

from dataclasses import dataclass

from .interfaces import Decision
from .validation import check_number

__all__ = ["ThresholdRule", "PASS", "DETOUR"]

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
