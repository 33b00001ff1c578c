"""The costs of eq. 3 on a gap field: driving on the certain roadmap, looking, crossing, final motions."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from beliefplan import Action, Belief, CostModel, Decision, InvalidProblem, Pose

from .params import OWNER

if TYPE_CHECKING:  # pragma: no cover
    from .belief import FieldBelief
    from .problem import GapFieldProblem

__all__ = ["GapFieldCosts"]


class GapFieldCosts(CostModel):
    """:math:`C_m + C_v` of a look or a crossing, and the expected cost of the detour or a pass.

    Parameters
    ----------
    field : GapFieldProblem
        Its roadmap's distances, crossings and ``time_per_meter``.
    """

    def __init__(self, field: GapFieldProblem) -> None:
        self.field = field
        finite = field.dist[np.isfinite(field.dist)]
        span = float(finite.max()) if finite.size else 0.0
        longest = max((g.sketch.pass_length for g in field.gaps), default=0.0)
        self.action_cost_range = (0.0, (span + longest) * field.tpm + field.params.observation_time)
        self.decision_cost_range = (0.0, (2 * span + longest) * field.tpm)

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        """Drive to the viewpoint and look, or drive to the mouth and cross.

        A crossing's cost is its expectation: through (``pass_length``) with
        :math:`P(w \\ge W)`, to the gap and back (``blocked_length``) otherwise.
        """
        f = self.field
        kind, i, j = f.parse(action)
        if kind == "look":
            return f.travel(pose, action.target) + f.params.observation_time
        if kind == "cross":
            start, _, through, back = f.crossing(i, j)
            p = f.p_open(belief, i)  # type: ignore[arg-type]
            return f.travel(pose, start) + (p * through + (1.0 - p) * back)
        raise InvalidProblem(f"{OWNER}: {action.name!r} is not an action of this field")

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        """Detour: the certain roadmap to the goal.  Pass: the crossing, then the certain roadmap.

        Computed in the order the planner sums a crossing's outcomes, so that
        a pass and a crossing followed by the detour cost the same to the bit.
        """
        f = self.field
        b: FieldBelief = belief  # type: ignore[assignment]
        goal = f.sketch.goal
        if decision.name == f.detour.name:
            return f.travel(pose, goal)
        kind, i, j = f.parse(decision)
        if kind != "pass":
            raise InvalidProblem(f"{OWNER}: {decision.name!r} is not a decision of this field")
        start, end, _, _ = f.crossing(i, j)
        p = f.p_open(b, i)
        c = self.action_cost(b, pose, f.crossings(i)[j])
        total = 0.0
        if p > 0.0:
            total += p * f.travel(end, goal)
        if p < 1.0:
            total += (1.0 - p) * f.travel(start, goal)
        return c + total
