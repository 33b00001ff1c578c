"""The costs of eq. 3 in the two-box world: time.

Motion takes ``time_per_meter`` along straight segments and every look a
constant ``observation_time`` (the paper's assumptions).  The final motions
run on the :class:`~domains.two_box.roadmap.Roadmap`: pass through the centre
of the gap, or detour through the passageway.  Choosing "pass" when the gap is
in fact too narrow means driving to the gap, finding it blocked and detouring
from there, so the expected time of a pass is
:math:`p P_x + (1 - p) B_x` with :math:`p = P(gap \\ge W)`.

With motion noise :math:`k` (``docs/motion.md``) the robot that decides at
``x`` reaches the gap ``g`` with a sideways error :math:`e_{lat} \\sim N(0,
v_b + k^2 |x - g|)` (``v_b``: the belief's ``pose_var``, the error it already
has) and fits only when :math:`gap - W \\ge 2|e_{lat}|`: :math:`p` is then
:meth:`TwoBoxCosts.p_pass` (:func:`~domains.two_box.belief.pass_probability`).
The variance never decreases along a path (triangle inequality), so a later
decision never has a larger :math:`p` for the same gap belief, which keeps the
bounds of :mod:`domains.two_box.problem` admissible.
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np

from beliefplan import Action, Belief, CostModel, Decision, Pose

from .roadmap import Roadmap
from .scenario import TwoBoxScenario
from .viewpoints import position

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
        self.gap_point = roadmap.pos["gap"]

    def lateral_var(self, belief: Belief, pose: Pose) -> float:
        """Variance of the sideways error at the gap when the robot passes from ``pose``.

        :math:`v_b + k^2 |x - g|` (0 without motion noise): the dead-reckoning
        error it has (the belief's ``pose_var``) and that of the leg to the gap.
        """
        k = self.s.motion_noise
        if k == 0:
            return 0.0
        return self.s.pose_var_after(belief.pose_var, pose, self.gap_point)  # type: ignore[attr-defined]

    def p_pass(self, belief: Belief, pose: Pose) -> float:
        """:math:`P(gap - 2|e_{lat}| \\ge W)` for a pass from ``pose``.

        At k = 0 it is Fig. 2's :math:`P(gap \\ge W)`, computed as before.
        """
        lv = self.lateral_var(belief, pose)
        if lv == 0:
            return belief.p_pass(self.s.robot_width)  # type: ignore[attr-defined]
        return belief.p_pass(self.s.robot_width, lv)  # type: ignore[attr-defined]

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        """:math:`C_m + C_v`: the straight move to the look's point and one look.

        Turning the rig to a pan (``pan_count`` > 1) takes no extra time: it
        turns while the robot drives.
        """
        return math.dist(cast("tuple[float, float]", pose), position(action.target)) * self.s.time_per_meter \
            + self.s.observation_time

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        """Expected time of the final motion: detour, or pass (blocked with :math:`1 - p`)."""
        r = self.roadmap
        if decision.name == "pass":
            p = self.p_pass(belief, pose)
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
        (:meth:`domains.two_box.hints.TwoBoxHints.lower_bound`); it
        decreases in :math:`p`, and with motion noise :math:`p` (:meth:`p_pass`)
        can only fall along a path, so :math:`F` at ``x`` still bounds every
        continuation from ``x``.
        """
        r = self.roadmap
        p = self.p_pass(belief, pose)
        d = r.detour_cost(pose)
        return d - p * (d - min(r.pass_cost(pose), d))

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Pass: through the gap if it is truly wide enough, else to the gap and then the detour.

        With motion noise "wide enough" is :math:`gap - W \\ge 2|e_{lat}|`:
        the world's accumulated ``pose_error`` plus the leg to the gap,
        :math:`k \\sqrt{|x - g|}` times its ``final_leg`` standard normal,
        projected on the true direction between the corners.
        """
        r = self.roadmap
        if decision.name == "detour":
            return r.detour_cost(pose)
        delta = np.subtract(world["right"], world["left"])
        gap = float(np.linalg.norm(delta))
        k = self.s.motion_noise
        if k == 0:
            return r.pass_cost(pose) if gap >= self.s.robot_width else r.blocked_cost(pose)
        xz = cast("tuple[float, float]", pose)  # the robot's (x, z)
        err = np.asarray(world["pose_error"]) + k * math.sqrt(math.dist(xz, self.gap_point)) \
            * np.asarray(world["final_leg"])
        lateral = float(err @ delta) / gap
        fits = gap - self.s.robot_width >= 2.0 * abs(lateral)
        return r.pass_cost(pose) if fits else r.blocked_cost(pose)
