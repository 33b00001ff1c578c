"""The two-box world for simulation: true corners, a rendered and matched look, the realized costs.

:class:`TwoBoxWorld` is the problem's :class:`beliefplan.Simulator`.  A world
is which combination is true and the true corners, drawn from the initial
belief; a look renders the stereo pair in it and matches it
(:func:`~domains.two_box.simulation.look`), and the reading is what the
sensor makes of that look (:meth:`TwoBoxSensor.look_reading
<domains.two_box.sensor.TwoBoxSensor.look_reading>`), as on a robot.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from beliefplan import Action, Belief, Decision, Pose, Simulator, Step
from beliefplan.simulate import as_generator
from sensors.stereo import StereoPair

from .belief import TwoBoxBelief
from .simulation import look, look_from, render_look
from .viewpoints import position

if TYPE_CHECKING:  # pragma: no cover
    from .problem import TwoBoxProblem

__all__ = ["TwoBoxWorld"]


class TwoBoxWorld(Simulator):
    """Render, match and fuse a real look in a true world drawn from the initial belief.

    Parameters
    ----------
    problem : TwoBoxProblem
    """

    problem: TwoBoxProblem

    def sample_world(self, rng: np.random.Generator) -> dict[str, Any]:
        """Which combination is true and the true corners, drawn from the initial belief.

        With motion noise also the robot's position error (``pose_error``,
        zero at the start) and the standard normal ``final_leg`` that scales
        the error of the final leg to the gap
        (:meth:`~domains.two_box.costs.TwoBoxCosts.realized_decision_cost`);
        without, the draws are the paper's, unchanged.
        """
        p = self.problem
        world = p.initial_belief.sample(rng)
        if p.scenario.motion_noise > 0:
            world["pose_error"] = np.zeros(2)
            world["final_leg"] = rng.standard_normal(2)
        return world

    def step(self, world: Any, belief: Belief | None, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        """Look for real (:func:`~domains.two_box.simulation.look`): the reading and the planned outcome.

        The step's :attr:`~beliefplan.Step.reading` is the reported combination
        and the fused gap ``d`` (what the sensor's
        :meth:`~domains.two_box.sensor.TwoBoxSensor.reading` makes of the same
        look, so the executor picks the branch a robot would); its label is
        that of the predicted bin the reading falls in.  The events are the
        look's (:meth:`~domains.two_box.simulation.Look.events`), and
        ``"fallback"`` when the model gave the report no probability.

        With motion noise the move to the viewpoint adds
        :math:`N(0, k^2 |x - y| I)` to the world's ``pose_error``; the pair is
        rendered from the true pose and matched at the believed one
        (:func:`~domains.two_box.simulation.look_from`); the returned world
        carries the new error.
        """
        assert isinstance(belief, TwoBoxBelief)  # the looks are fused into the two-box belief
        p = self.problem
        sensor = p.sensor
        k = p.scenario.motion_noise
        if k > 0:
            dist = math.dist(pose, position(action.target))  # type: ignore[arg-type]
            err = np.asarray(world["pose_error"]) + rng.normal(0.0, k * math.sqrt(dist), 2)
            world = {**world, "pose_error": err}
            seen = look_from(p.scenario, sensor.rig(action), world, belief, rng,
                             err, sensor.pose_var(belief, pose, action))
        else:
            seen = look(p.scenario, sensor.rig(action), world, belief, rng)
        reading, pr = sensor.look_reading(belief, action, seen, pose)
        events = seen.events(world)
        if pr.label != seen.combination:
            events += ("fallback",)
        cost = p.action_cost(belief, pose, action)
        return Step(pr.labels[pr.classify(seen.distance)], cost, world, events, reading)

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Pass: through the gap if it is truly wide enough, else to the gap and then the detour."""
        return self.problem.costs.realized_decision_cost(world, pose, decision)

    def render_pair(self, world: Any, action: Action, rng: Any = None) -> StereoPair:
        """The stereo pair a look by ``action`` takes in the true ``world`` (rendered, with image noise).

        What a robot's cameras would give at the viewpoint; pass it to the
        plan's executor (the sensor's :meth:`~domains.two_box.sensor.TwoBoxSensor.reading`).
        ``rng``: seed or Generator of the image noise.
        """
        p = self.problem
        return render_look(p.scenario, p.sensor.rig(action), world, as_generator(rng))
