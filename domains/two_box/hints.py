"""The two-box search hints: the viewpoint graph, hill-climbing starts and admissible bounds.

:class:`TwoBoxHints` is the problem's :class:`beliefplan.SearchHints`.
Hill-climbing moves over the 8-neighbour grid of allowed looks (and from a
pan to the next at one point); it starts from the look nearest the robot and
the one that best measures the heaviest gap hypothesis.  The bounds come from
the final-motion bound :math:`F(b, x)`
(:meth:`~domains.two_box.costs.TwoBoxCosts.final_motion_bound`) and the
martingale property of the sensor model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING, cast

import networkx as nx
import numpy as np

from beliefplan import Action, Belief, Pose, SearchHints

from .viewpoints import position

if TYPE_CHECKING:  # pragma: no cover
    from .problem import TwoBoxProblem

__all__ = ["TwoBoxHints"]

#: Subtracted from the admissible bounds: the martingale holds to rounding, not exactly.
BOUND_SLACK = 1e-9


class TwoBoxHints(SearchHints):
    """What makes the two-box search fast: the grid of looks and bounds from :math:`F(b, x)`.

    Parameters
    ----------
    problem : TwoBoxProblem
        The problem whose looks, sensor and costs the hints read.
    """

    def __init__(self, problem: TwoBoxProblem) -> None:
        self.problem = problem

    @cached_property
    def _graph(self) -> nx.Graph:
        p = self.problem
        g = nx.Graph()
        g.add_nodes_from(p.all_actions)
        step = p.scenario.search_spacing * 1.5
        turn = p.scenario.pan_step * (1.0 + 1e-9)
        pts, pans = p.viewpoints.points, p.viewpoints.pan_of
        for i, a in enumerate(p.all_actions):
            for j in range(i + 1, len(p.all_actions)):
                if math.dist(pts[i], pts[j]) <= step and abs(pans[i] - pans[j]) <= turn:
                    g.add_edge(a, p.all_actions[j])
        return g

    def viewpoint_graph(self) -> nx.Graph:
        """8-neighbour grid graph over the allowed looks; with pans, also the next pan at a point.

        Two looks are neighbours when their points are at most 1.5 grid
        spacings apart and their pans at most one ``pan_step``.
        """
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """The allowed point nearest the pose and the one that best measures the heaviest gap."""
        p = self.problem
        acts = p.actions(belief, pose)
        if not acts:
            return ()
        vp = p.viewpoints
        idx = np.array([vp.index[cast("tuple[float, ...]", a.target)] for a in acts])
        near = acts[int(np.argmin(np.linalg.norm(vp.points[idx] - np.asarray(pose), axis=1)))]
        hyps = belief.hypotheses  # type: ignore[attr-defined]
        k = max(range(len(hyps)), key=lambda k: hyps[k].weight)
        var = p.sensor.grid_stats(belief, pose)[k].var1[idx]  # type: ignore[arg-type]
        best = acts[int(np.argmin(var))]
        return (near, best)

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        """Admissible: decide now, or look and then at least :math:`F(b, x)`.

        Why a look cannot beat ``observation_time + F(b, x)``
        (:meth:`~domains.two_box.costs.TwoBoxCosts.final_motion_bound`): moving
        to ``y`` and then making a final motion from ``y`` costs at least the
        final motion from ``x`` (triangle inequality), :math:`F` is linear in
        :math:`p`, and the sensor model keeps :math:`p` a martingale (the
        expected posterior :math:`p` over a look's outcomes equals the prior
        :math:`p` exactly: :func:`beliefplan.discretize_fused_mean`, and a
        wrong report leaves the other hypotheses' normals unchanged).
        The costs are undiscounted times (the problem's discount is 1).
        """
        p = self.problem
        final = p.final_decision(belief, pose)
        if final is not None:
            return p.decision_cost(belief, pose, final)
        if horizon == 0:
            return p.horizon_cost(belief, pose)[0]
        decide = min(p.decision_cost(belief, pose, d) for d in p.decisions(belief, pose))
        look_ = p.scenario.observation_time + p.costs.final_motion_bound(belief, pose)
        return min(decide, look_) - BOUND_SLACK

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """Admissible without predicting the look: get there, look, then at least :math:`F(b, y)`.

        After the look at ``y`` every continuation costs at least
        :math:`F(b_o, y)`, and :math:`\\sum_o P(o) F(b_o, y) = F(b, y)` by the
        martingale property (see :meth:`lower_bound`).
        """
        costs = self.problem.costs
        cost = costs.action_cost(belief, pose, action)
        return cost + costs.final_motion_bound(belief, position(action.target)) - BOUND_SLACK
