"""What following a rule costs: the exact regret of the rule's plan on each held-out situation.

The regret of a situation is the expected cost of the plan the rule gives it
(:meth:`~beliefplan.sweeps.rules.Rules.plan_for`), evaluated exactly on the
situation's problem (:func:`beliefplan.evaluate`), less the situation's own
optimum; :func:`regret` computes it row by row (:class:`RegretRow`) and sums it
up (:class:`RegretSummary`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from ...errors import BeliefPlanError
from ...plans.io import plan_from_dict
from .situations import ok_rows, situation_problem
from .summary import REGRET_TOL, RegretRow, RegretSummary, _float

if TYPE_CHECKING:  # pragma: no cover
    from .ruleset import Rules

__all__ = ["RegretRow", "RegretSummary", "regret", "REGRET_TOL"]


def regret(rules: Rules, rows: Iterable[Mapping[str, Any]]) -> RegretSummary:
    """What following ``rules`` costs the situations of ``rows`` (ok rows only), exactly.

    Per situation: the expected cost of the rule's plan (:meth:`Rules.plan_for`)
    on the situation's problem (:func:`beliefplan.evaluate`) less the row's
    own optimal ``expected_cost``.  An evaluation that raises a
    :class:`~beliefplan.BeliefPlanError` (the rule's plan meets an outcome it
    has no branch for, :class:`~beliefplan.errors.OutsidePlan`) is counted as failed,
    with its message.
    """
    from ...plans.evaluation import evaluate

    out = []
    for r in ok_rows(rows):
        params = dict(r["params"])
        predicted = rules.predict(params)
        chosen = rules.nearest(params, predicted)
        try:
            problem = situation_problem(rules.domain, params, rules.scenario)
            ev = evaluate(problem, plan_from_dict(chosen["plan"]))
            cost, err, unoffered = float(ev.expected_cost), None, float(ev.unoffered_mass)
        except BeliefPlanError as exc:
            cost, err, unoffered = None, f"{type(exc).__name__}: {exc}", 0.0
        out.append(RegretRow(str(r["id"]), params, r["pattern"], predicted, str(chosen["id"]),
                             _float(r["expected_cost"]), cost, err, unoffered))
    return RegretSummary.of(out)
