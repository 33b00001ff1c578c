"""How much a plan made for one robot width loses on robots of other widths.

A plan is made once, for the width the planner was told (0.61 m by default),
and then followed unchanged by robots whose true width differs: its branch
points on the fused gap ``d`` stay where they were (``d < 0.6155 m ->
detour``), while each width's own optimal plan would move them or not look at
all.  :func:`robustness` evaluates the fixed plan exactly on every width's
problem (:func:`beliefplan.evaluate`, which cuts that problem's gap bins at
the plan's branch points through
:meth:`~domains.two_box.sensor.TwoBoxSensor.outcomes_cut`) and compares it
with the width's own optimum: the *regret* is what following the wrong plan
costs in expected time.

>>> rows = robustness(0.61, [0.60, 0.61])
>>> [round(r.regret, 3) for r in rows]
[1.609, 0.0]
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import beliefplan
from beliefplan import BeliefPlanError, InvalidProblem

__all__ = ["RobustnessRow", "robustness", "robustness_table", "DEFAULT_WIDTHS"]

#: The widths of the study in docs/two-box.md: 0.55, 0.56, ..., 0.65 m.
DEFAULT_WIDTHS: tuple[float, ...] = tuple(round(0.55 + 0.01 * k, 2) for k in range(11))


@dataclass(frozen=True)
class RobustnessRow:
    """One robot width of :func:`robustness`.

    Attributes
    ----------
    width : float
        The robot's true width (m).
    own_cost : float
        Expected time of the width's own plan (its optimum when ``own_exact``).
    own_exact : bool
        Whether the own plan is exact (no hill-climbing, pruning or budget).
    own_first_action : str
        What the own plan does first (``"pass"`` or a look).
    evaluated_cost : float or None
        Exact expected time of the fixed plan on this width (``None`` if the
        evaluation failed: see ``error``).
    cut_actions : int
        Looks whose gap bins had to be cut at the plan's branch points.
    error : str or None
        Why the fixed plan could not be evaluated on this width.
    """

    width: float
    own_cost: float
    own_exact: bool
    own_first_action: str
    evaluated_cost: float | None
    cut_actions: int = 0
    error: str | None = None

    @property
    def regret(self) -> float | None:
        """``evaluated_cost - own_cost``: what following the fixed plan costs this robot."""
        return None if self.evaluated_cost is None else self.evaluated_cost - self.own_cost


def _width(w: Any) -> float:
    if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w <= 0:
        raise InvalidProblem(f"a robot width must be a positive number of metres, got {w!r}")
    return float(w)


def robustness(plan_width: float = 0.61, widths: Iterable[float] = DEFAULT_WIDTHS, *,
               scenario: str | None = None, **overrides: Any) -> list[RobustnessRow]:
    """Evaluate the plan made for ``plan_width`` on every width in ``widths``.

    The plan is the planner's for ``plan_width`` with the scenario's horizon,
    compressed (what a robot's executor runs; compression leaves its expected
    cost unchanged).  Each width's own plan is made the same way.

    Parameters
    ----------
    plan_width : float
        The robot width (m) the fixed plan is made for.
    widths : iterable of float
        The true widths (m) to evaluate it on.
    scenario : str, optional
        Scenario TOML file (default: the packaged one).
    **overrides
        Other :class:`~domains.two_box.scenario.TwoBoxScenario` fields, the
        same for every width.

    Returns
    -------
    list of RobustnessRow
        One per width, in order.  A width on which the evaluation raises a
        :class:`~beliefplan.BeliefPlanError` (say the plan's viewpoint is not
        allowed there) gets a row with ``evaluated_cost=None`` and the error's
        message, so that a study over many widths shows it instead of stopping.

    Raises
    ------
    InvalidProblem
        For a width that is not a positive number, or a scenario field given
        as ``robot_width`` in ``overrides``.
    """
    from domains.two_box import make_two_box

    if "robot_width" in overrides:
        raise InvalidProblem("give the widths as plan_width and widths, not robot_width="
                             f"{overrides['robot_width']!r}")
    pw = _width(plan_width)
    ws: Sequence[float] = [_width(w) for w in widths]
    made_for = make_two_box(scenario=scenario, robot_width=pw, **overrides)
    made_plan = beliefplan.plan(made_for, horizon=made_for.default_horizon)
    fixed = made_plan.compress()
    rows = []
    for w in ws:
        if w == pw:  # its own plan is the one just made (planning is deterministic)
            problem, own = made_for, made_plan
        else:
            problem = make_two_box(scenario=scenario, robot_width=w, **overrides)
            own = beliefplan.plan(problem, horizon=problem.default_horizon)
        first = "stop" if own.first_action is None else own.first_action.name
        try:
            ev = beliefplan.evaluate(problem, fixed)
        except BeliefPlanError as exc:
            rows.append(RobustnessRow(w, own.expected_cost, own.exact, first, None,
                                      error=f"{type(exc).__name__}: {exc}"))
            continue
        rows.append(RobustnessRow(w, own.expected_cost, own.exact, first, ev.expected_cost,
                                  cut_actions=ev.cut_actions))
    return rows


def robustness_table(rows: Sequence[RobustnessRow]) -> str:
    """The rows as a Markdown table (times in seconds, as the scenario's costs)."""
    out = ["| width (m) | own plan | own cost | exact | fixed plan's cost | regret | cut looks |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        own = f"{r.own_cost:.5f}"
        if r.evaluated_cost is None:
            tail = f"error: {r.error} | | |"
        else:
            tail = f"{r.evaluated_cost:.5f} | {r.regret:+.5f} | {r.cut_actions} |"
        out.append(f"| {r.width:.2f} | {r.own_first_action} | {own} | {'yes' if r.own_exact else 'no'} | "
                   + tail)
    return "\n".join(out)
