"""What a rule set loses against the optimum, situation by situation: :class:`RegretRow` and
:class:`RegretSummary` (computed by :func:`beliefplan.sweeps.rules.regret.regret`, kept in a
rules file by :class:`~beliefplan.sweeps.rules.Rules`)."""

from __future__ import annotations

import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ...jsonsafe import jsonable, number

__all__ = ["RegretRow", "RegretSummary", "REGRET_TOL"]

#: A probability of an unoffered decision above this counts (below it is round-off).
_UNOFFERED_TOL = 1e-12
#: A regret above this counts as a loss (below it is round-off).
REGRET_TOL = 1e-9
#: Failed evaluations listed by name in a summary (all are counted).
_LISTED_FAILURES = 20

@dataclass(frozen=True)
class RegretRow:
    """What following the rule costs one situation.

    Attributes
    ----------
    id : str
    params : dict
    pattern : str
        The pattern of the situation's own optimal plan.
    predicted : str
        The rule's pattern.
    example_id : str
        The training situation whose plan the rule follows.
    optimal_cost : float
        The situation's own optimal expected cost (the row's ``expected_cost``).
    rule_cost : float or None
        The exact expected cost of the rule's plan there; ``None`` when the
        evaluation failed (``error`` says why).
    error : str or None
    unoffered : float
        Probability that the rule's plan makes a final decision the situation
        does not offer (:attr:`beliefplan.plans.evaluation.Evaluation.unoffered_mass`: it passes
        where Fig. 2's rule forbids it there).  Such a plan may cost less than
        the situation's optimum, which keeps the rule: its regret is then
        negative, and it is not a plan the situation's robot should follow.
    """

    id: str
    params: dict[str, Any]
    pattern: str
    predicted: str
    example_id: str
    optimal_cost: float
    rule_cost: float | None
    error: str | None = None
    unoffered: float = 0.0

    @property
    def regret(self) -> float | None:
        return None if self.rule_cost is None else self.rule_cost - self.optimal_cost

    def to_dict(self) -> dict[str, Any]:
        return jsonable({"id": self.id, "params": self.params, "pattern": self.pattern,
                         "predicted": self.predicted, "example": self.example_id,
                         "optimal_cost": self.optimal_cost, "rule_cost": self.rule_cost,
                         "regret": self.regret, "error": self.error, "unoffered": self.unoffered})


@dataclass(frozen=True)
class RegretSummary:
    """Regret over a set of situations (:func:`regret`).

    Attributes
    ----------
    situations : int
        Situations asked about.
    evaluated : int
        Those whose rule plan could be evaluated.
    failed : int
        Those whose evaluation raised (say :class:`~beliefplan.errors.OutsidePlan`:
        the rule's plan meets an outcome it has no branch for).
    mean, max, min : float or None
        Over the evaluated ones (``None`` when there are none).  A negative
        regret is possible where the situation's own plan was not exact
        (pruned, budgeted, hill-climbed).
    share_positive : float or None
        Share of the evaluated ones with regret above :data:`REGRET_TOL`.
    rows : tuple of RegretRow
    unoffered : int
        Evaluated situations whose rule plan makes, with some probability, a
        decision the situation does not offer (:attr:`RegretRow.unoffered`).
    """

    situations: int
    evaluated: int
    failed: int
    mean: float | None
    max: float | None
    min: float | None
    share_positive: float | None
    rows: tuple[RegretRow, ...] = ()
    unoffered: int = 0

    @classmethod
    def of(cls, rows: Sequence[RegretRow]) -> RegretSummary:
        vals = [r.regret for r in rows if r.regret is not None]
        return cls(
            situations=len(rows), evaluated=len(vals), failed=len(rows) - len(vals),
            mean=statistics.fmean(vals) if vals else None, max=max(vals) if vals else None,
            min=min(vals) if vals else None,
            share_positive=sum(v > REGRET_TOL for v in vals) / len(vals) if vals else None,
            rows=tuple(rows),
            unoffered=sum(1 for r in rows if r.regret is not None and r.unoffered > _UNOFFERED_TOL))

    def to_dict(self) -> dict[str, Any]:
        failures = [{"id": r.id, "error": r.error} for r in self.rows if r.error is not None]
        return jsonable({"situations": self.situations, "evaluated": self.evaluated, "failed": self.failed,
                         "mean": self.mean, "max": self.max, "min": self.min,
                         "share_positive": self.share_positive, "tolerance": REGRET_TOL,
                         "unoffered": self.unoffered,
                         "failures": failures[:_LISTED_FAILURES],
                         "rows": [r.to_dict() for r in self.rows]})

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RegretSummary:
        rows = tuple(RegretRow(str(r["id"]), dict(r["params"]), r["pattern"], r["predicted"],
                               str(r["example"]), _float(r["optimal_cost"]),
                               None if r.get("rule_cost") is None else _float(r["rule_cost"]),
                               r.get("error"), _float(r.get("unoffered", 0.0))) for r in d.get("rows", ()))
        return cls(int(d["situations"]), int(d["evaluated"]), int(d["failed"]), _opt(d.get("mean")),
                   _opt(d.get("max")), _opt(d.get("min")), _opt(d.get("share_positive")), rows,
                   int(d.get("unoffered", 0)))

    def text(self) -> str:
        if not self.situations:
            return "regret: no held-out situations"
        head = f"regret over {self.situations} situations"
        if not self.evaluated:
            return f"{head}: none could be evaluated ({self.failed} failed)"
        assert self.mean is not None and self.max is not None and self.share_positive is not None
        out = (f"{head}: mean {self.mean:.6g}, max {self.max:.6g}, "
               f"{100 * self.share_positive:.1f}% above {REGRET_TOL:g}")
        if self.min is not None and self.min < -REGRET_TOL:
            out += f", min {self.min:.6g}"
        if self.unoffered:
            out += (f"; in {self.unoffered} the rule's plan makes a decision the situation does not "
                    "offer there (Fig. 2: it passes where the risk rule forbids it), which is how it "
                    "can cost less than the optimum")
        if self.failed:
            first = next(r for r in self.rows if r.error is not None)
            out += (f"; {self.failed} could not be evaluated (the rule's plan does not fit them; "
                    f"first {first.id}: {first.error})")
        return out


def _float(x: Any) -> float:
    return number(x, "a number of the rules file")


def _opt(x: Any) -> float | None:
    return None if x is None else _float(x)


