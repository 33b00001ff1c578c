"""The costs of eq. 3 in the two-box world: time.

Motion takes ``time_per_meter`` along straight segments and every look a
constant ``observation_time`` (the paper's assumptions).  The final motions
run on the :class:`~domains.two_box.roadmap.Roadmap`: pass through the centre
of the gap, or detour through the passageway.  Choosing "pass" when the gap is
in fact too narrow means driving to the gap, finding it blocked and detouring
from there, so the expected time of a pass is
:math:`p P_x + (1 - p) B_x` with :math:`p = P(gap \\ge W)`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from beliefplan import Action, Belief, CostModel, Decision, Pose

from .roadmap import Roadmap
from .scenario import TwoBoxScenario

__all__ = ["TwoBoxCosts"]


class TwoBoxCosts(CostModel):
    """Motion time + constant observation time; expected times of the final motions.

    Parameters
    ----------
    s : TwoBoxScenario
    roadmap : Roadmap
    points : ndarray (n, 2)
        The allowed viewpoints: with the start they give
        ``action_cost_range`` and ``decision_cost_range``.
    """

    def __init__(self, s: TwoBoxScenario, roadmap: Roadmap, points: np.ndarray) -> None:
        self.s = s
        self.roadmap = roadmap
        start = np.array([[s.start_x, s.start_z]])
        allp = np.concatenate([start, points]) if points.size else start
        span = float(np.max(np.linalg.norm(allp[:, None] - allp[None], axis=-1)))
        self.action_cost_range = (s.observation_time, s.observation_time + span * s.time_per_meter)
        lows = [roadmap.pass_cost(p) for p in allp] + [roadmap.detour_cost(p) for p in allp]
        highs = [roadmap.blocked_cost(p) for p in allp] + [roadmap.detour_cost(p) for p in allp]
        self.decision_cost_range = (min(lows), max(highs))

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        """:math:`C_m + C_v`: the straight move to ``action.target`` and one look."""
        return math.dist(pose, action.target) * self.s.time_per_meter + self.s.observation_time

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        """Expected time of the final motion: detour, or pass (blocked with :math:`1 - p`)."""
        r = self.roadmap
        if decision.name == "pass":
            p = belief.p_pass(self.s.robot_width)  # type: ignore[attr-defined]
            return p * r.pass_cost(pose) + (1.0 - p) * r.blocked_cost(pose)
        if decision.name == "detour":
            return r.detour_cost(pose)
        raise ValueError(f"unknown decision {decision.name!r}")

    def final_motion_bound(self, belief: Belief, pose: Pose) -> float:
        """:math:`F(b, x) = p\\,\\min(P_x, D_x) + (1 - p)\\,D_x`, :math:`p = P(gap \\ge W)`.

        :math:`P_x, D_x`: pass and detour times from ``x``.  Every final motion
        from ``x`` costs at least :math:`F` in expectation: a pass through a gap
        that is too narrow ends in the detour from the gap, which is no shorter
        than :math:`D_x` (triangle inequality).  :math:`F` is linear in
        :math:`p`, which the planner's bounds rely on
        (:meth:`domains.two_box.problem.TwoBoxProblem.lower_bound`).
        """
        r = self.roadmap
        p = belief.p_pass(self.s.robot_width)  # type: ignore[attr-defined]
        d = r.detour_cost(pose)
        return d - p * (d - min(r.pass_cost(pose), d))

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Pass: through the gap if it is truly wide enough, else to the gap and then the detour."""
        r = self.roadmap
        if decision.name == "detour":
            return r.detour_cost(pose)
        gap = float(np.linalg.norm(np.subtract(world["right"], world["left"])))
        return r.pass_cost(pose) if gap >= self.s.robot_width else r.blocked_cost(pose)
