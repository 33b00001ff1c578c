"""The true world of a gap field: every gap's correspondence hypothesis and width, for simulation.

A world is a tuple with one ``(hypothesis index, width)`` per gap, drawn from
the gaps' priors.  It does not move: a look reads it through the sensor's
:meth:`~domains.gap_field.sensor.GapFieldSensor.sample_reading`; what the
field adds to a static world is the crossing, whose cost depends on the true
width (through, or to the gap and back).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from beliefplan import Action, Belief, Decision, InvalidProblem, Pose, Reading, Simulator, Step

from .params import OWNER

if TYPE_CHECKING:  # pragma: no cover
    from .problem import GapFieldProblem

__all__ = ["GapFieldWorld"]


class GapFieldWorld(Simulator):
    """The gap field's :class:`~beliefplan.Simulator` (module docstring).

    Parameters
    ----------
    problem : GapFieldProblem
    """

    problem: GapFieldProblem

    def sample_world(self, rng: np.random.Generator) -> tuple[tuple[int, float], ...]:
        """Per gap its true correspondence hypothesis and width, drawn from its prior."""
        world = []
        for g in self.problem.gaps:
            w = np.array([h.weight for h in g.hypotheses])
            k = int(rng.choice(w.size, p=w / w.sum()))
            h = g.hypotheses[k]
            world.append((k, float(rng.normal(h.mean, math.sqrt(h.var)))))
        return tuple(world)

    def is_open(self, world: Any, i: int) -> bool:
        """Whether gap ``i`` is truly wide enough in ``world``."""
        return bool(world[i][1] >= self.problem.W)

    def step(self, world: Any, belief: Belief | None, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        """A look: the sensor's reading at its expected cost.  A crossing: through, or turned back.

        The look's label names the true hypothesis and the fused width.
        """
        p = self.problem
        if belief is None:
            raise InvalidProblem(f"{OWNER}: simulating {action.name!r} needs the plan's belief at the node "
                                 "(a plan read from JSON has none)")
        kind, i, j = p.parse(action)
        if kind == "cross":
            start, _, through, back = p.crossing(i, j)
            ok = self.is_open(world, i)
            cost = p.travel(pose, start) + (through if ok else back)
            label = "open" if ok else "blocked"
            return Step(label, cost, world, (f"{p.gaps[i].name} {label}",), Reading(name=label))
        reading = p.sensor.sample_reading(world, belief, pose, action, rng)
        label = f"{reading.name or ''} d~{reading.value:.4f}".strip()
        return Step(label, p.action_cost(belief, pose, action), world, reading=reading)

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Detour: the certain roadmap.  Pass: through if truly wide enough, else back from the mouth."""
        p = self.problem
        goal = p.sketch.goal
        if decision.name == p.detour.name:
            return p.travel(pose, goal)
        _, i, j = p.parse(decision)
        start, end, through, back = p.crossing(i, j)
        if self.is_open(world, i):
            return p.travel(pose, start) + through + p.travel(end, goal)
        return p.travel(pose, start) + back + p.travel(start, goal)
