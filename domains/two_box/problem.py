"""The two-box Problem (section VI): the pieces tied together, Fig. 2's decisions and the bounds.

:meth:`TwoBoxProblem.from_scenario` does the work: it renders and matches the
first stereo pair (:func:`domains.two_box.vision.first_view`), lays out the
viewpoints and their excluded areas (:class:`~domains.two_box.viewpoints.Viewpoints`)
and loads the calibration of the second look (:mod:`domains.two_box.calibrate`).
The constructor only ties those pieces to the belief, sensor, cost and roadmap
models, so tests can build a problem from pieces they already have.

Decisions (Fig. 2)
    Pass when :math:`P(gap \\ge W) \\ge 1 - \\delta`, detour when it is
    :math:`\\le \\delta` (:class:`beliefplan.ThresholdRule`); in between,
    observe again or detour, whichever costs less in expectation (the planner
    decides).
Bounds
    Admissible lower bounds for branch-and-bound, from the final-motion bound
    :math:`F(b, x)` (:meth:`~domains.two_box.costs.TwoBoxCosts.final_motion_bound`)
    and the martingale property of the sensor model.
Motion noise
    With ``motion_noise`` > 0 the pass probability is that of
    :math:`gap - W \\ge 2|e_{lat}|` from the decision's pose
    (:meth:`~domains.two_box.costs.TwoBoxCosts.p_pass`), a look's P2 carries
    the pose error (:mod:`domains.two_box.sensor`) and the simulation samples
    it (:meth:`TwoBoxProblem.step`); ``docs/motion.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np

from beliefplan import (
    Action,
    Belief,
    Decision,
    InvalidProblem,
    Outcome,
    Pose,
    Problem,
    Reading,
    Step,
    ThresholdRule,
)
from beliefplan.conditions import as_reading
from sensors.stereo import StereoPair, StereoRig

from .belief import TwoBoxBelief, belief_from_mixtures
from .calibrate import load_calibration
from .calibration import Calibration
from .costs import TwoBoxCosts
from .roadmap import Roadmap
from .scenario import TwoBoxScenario
from .sensor import Prediction, TwoBoxSensor
from .simulation import Look, look, look_at_pair, look_at_uncertain_pose, look_from, render_look
from .viewpoints import Viewpoints, position
from .vision import FirstView, first_view

__all__ = ["TwoBoxProblem"]

#: Subtracted from the admissible bounds: the martingale holds to rounding, not exactly.
_BOUND_SLACK = 1e-9


class TwoBoxProblem(Problem):
    """Section VI of Miura & Shirai: where, if anywhere, to look again before passing or detouring.

    Build it with :meth:`from_scenario`; the constructor takes pieces already computed.

    Parameters
    ----------
    scenario : TwoBoxScenario
    view : FirstView
        The first stereo pair and its matches: the initial belief.
    viewpoints : Viewpoints
        The allowed observation points (``Viewpoints.from_view(scenario, view)``).
    calibration : Calibration, optional
        What a second look reports against the truth; ``None`` (the default)
        is the paper's ideal sensor.

    Examples
    --------
    >>> from domains.two_box.scenario import load_scenario
    >>> p = TwoBoxProblem.from_scenario(load_scenario(search_spacing=0.5), calibration=False)
    >>> p.calibration is None, len(p.all_actions) == len(p.viewpoints.points)
    (True, True)
    """

    initial_belief: TwoBoxBelief
    sensor: TwoBoxSensor
    costs: TwoBoxCosts

    def __init__(self, scenario: TwoBoxScenario, view: FirstView, viewpoints: Viewpoints, *,
                 calibration: Calibration | None = None) -> None:
        s = scenario
        self.scenario = s
        self.view = view
        self.viewpoints = viewpoints
        #: The calibrated reports of a second look (None: the ideal sensor).
        self.calibration = calibration
        self.roadmap = Roadmap(s)
        #: Fig. 2's termination rule with the scenario's delta.
        self.rule = ThresholdRule(s.delta)
        self.all_actions = [Action(name=_look_name(t), target=t) for t in viewpoints.targets]
        super().__init__(
            initial_belief=belief_from_mixtures(view.left_mixture, view.right_mixture,
                                                exact_gap=bool(s.exact_gap)),
            initial_pose=(round(s.start_x, 6), round(s.start_z, 6)),
            sensor=TwoBoxSensor(s, viewpoints, view, calibration),
            costs=TwoBoxCosts(s, self.roadmap, viewpoints.points),
            name="two-box",
        )
        #: Planning horizon the CLI uses by default (the scenario's ``horizon``).
        self.default_horizon = s.horizon

    @classmethod
    def from_scenario(cls, scenario: TwoBoxScenario, *, view: FirstView | None = None,
                      calibration: Calibration | bool = True,
                      progress: Callable[[int, int], None] | None = None) -> TwoBoxProblem:
        """Render and match the first look, exclude viewpoints, load the calibration: the problem.

        Parameters
        ----------
        scenario : TwoBoxScenario
        view : FirstView, optional
            The first stereo pair and its matches (default: rendered and matched now).
        calibration : Calibration or bool
            ``True`` (the default): the scenario's (``calibration_worlds`` > 0:
            the shipped or cached one, computed now for the viewpoints it does
            not cover; 0: the ideal sensor).  ``False``: the ideal sensor.  A
            :class:`Calibration`: that one.
        progress : callable, optional
            ``progress(done, total)`` while a calibration is computed.

        Raises
        ------
        InvalidProblem
            If the matcher finds no hypothesis for a feature, or ``calibration``
            is of another type.
        """
        s = scenario
        if not isinstance(calibration, (Calibration, bool)):
            raise InvalidProblem(f"calibration must be a Calibration, True or False, "
                                 f"got {calibration!r}")
        view = first_view(s) if view is None else view
        viewpoints = Viewpoints.from_view(s, view)
        cal = calibration if isinstance(calibration, Calibration) else None
        if calibration is True and s.calibration_worlds > 0 and len(viewpoints.points):
            belief = belief_from_mixtures(view.left_mixture, view.right_mixture)
            cal = load_calibration(s, belief, viewpoints, progress=progress)
        return cls(s, view, viewpoints, calibration=cal)

    # ------------------------------------------------------------ hooks
    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """Allowed looks from points not behind the current pose and not at it (at any heading)."""
        z0 = pose[1] - 1e-9
        return [a for a in self.all_actions if a.target[1] >= z0 and position(a.target) != pose]

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        """Fig. 2: "pass" only when :math:`P(gap \\ge W) \\ge 1 - \\delta`; "detour" always.

        With motion noise :math:`P(gap - 2|e_{lat}| \\ge W)` from ``pose``
        (:meth:`~domains.two_box.costs.TwoBoxCosts.p_pass`).
        """
        return self.rule.decisions(self.costs.p_pass(belief, pose))

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        """Fig. 2 a/c: pass or detour without looking again; ``None`` in case b."""
        return self.rule.final_decision(self.costs.p_pass(belief, pose))

    def notes(self) -> Sequence[str]:
        """What the model leaves out: dropped hypotheses (Fig. 7); with motion noise, its approximations."""
        text = self.view.dropped_text()
        out = [] if text is None else [text]
        k = self.scenario.motion_noise
        if k > 0:
            out.append(
                f"motion noise {k:g} m/sqrt(m): a look's two corners are fused jointly with the "
                "pose error they share (exact for one look); a later look treats its pose error "
                "as independent of the corners fused before (it is not), the look's quantization "
                "is that of the nominal pose and its calibrated reports those of a look reached "
                "straight from the start, and the pass test uses the dead-reckoned error with no "
                "re-localization against the boxes, independent of the fused gap (docs/motion.md); "
                "no heading error")
        return tuple(out)

    @cached_property
    def _graph(self) -> nx.Graph:
        g = nx.Graph()
        g.add_nodes_from(self.all_actions)
        step = self.scenario.search_spacing * 1.5
        turn = self.scenario.pan_step * (1.0 + 1e-9)
        pts, pans = self.viewpoints.points, self.viewpoints.pan_of
        for i, a in enumerate(self.all_actions):
            for j in range(i + 1, len(self.all_actions)):
                if math.dist(pts[i], pts[j]) <= step and abs(pans[i] - pans[j]) <= turn:
                    g.add_edge(a, self.all_actions[j])
        return g

    def viewpoint_graph(self) -> nx.Graph:
        """8-neighbour grid graph over the allowed looks; with pans, also the next pan at a point.

        Two looks are neighbours when their points are at most 1.5 grid
        spacings apart and their pans at most one ``pan_step``.
        """
        return self._graph

    def hill_climb_starts(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """The allowed point nearest the pose and the one that best measures the heaviest gap."""
        acts = self.actions(belief, pose)
        if not acts:
            return ()
        vp = self.viewpoints
        idx = np.array([vp.index[a.target] for a in acts])
        near = acts[int(np.argmin(np.linalg.norm(vp.points[idx] - np.asarray(pose), axis=1)))]
        hyps = belief.hypotheses  # type: ignore[attr-defined]
        k = max(range(len(hyps)), key=lambda k: hyps[k].weight)
        var = self.sensor.grid_stats(belief, pose)[k].var1[idx]  # type: ignore[arg-type]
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
        final = self.final_decision(belief, pose)
        if final is not None:
            return self.decision_cost(belief, pose, final)
        if horizon == 0:
            return self.horizon_cost(belief, pose)[0]
        decide = min(self.decision_cost(belief, pose, d) for d in self.decisions(belief, pose))
        look_ = self.scenario.observation_time + self.costs.final_motion_bound(belief, pose)
        return min(decide, look_) - _BOUND_SLACK

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """Admissible without predicting the look: get there, look, then at least :math:`F(b, y)`.

        After the look at ``y`` every continuation costs at least
        :math:`F(b_o, y)`, and :math:`\\sum_o P(o) F(b_o, y) = F(b, y)` by the
        martingale property (see :meth:`lower_bound`).
        """
        cost = self.costs.action_cost(belief, pose, action)
        return cost + self.costs.final_motion_bound(belief, position(action.target)) - _BOUND_SLACK

    # ------------------------------------------------------------ simulation
    def sample_world(self, rng: np.random.Generator) -> dict[str, Any]:
        """Which combination is true and the true corners, drawn from the initial belief.

        With motion noise also the robot's position error (``pose_error``,
        zero at the start) and the standard normal ``final_leg`` that scales
        the error of the final leg to the gap
        (:meth:`~domains.two_box.costs.TwoBoxCosts.realized_decision_cost`);
        without, the draws are the paper's, unchanged.
        """
        world = self.initial_belief.sample(rng)
        if self.scenario.motion_noise > 0:
            world["pose_error"] = np.zeros(2)
            world["final_leg"] = rng.standard_normal(2)
        return world

    def step(self, world: Any, belief: Belief, pose: Pose, action: Action,
             rng: np.random.Generator) -> Step:
        """Look for real (:func:`~domains.two_box.simulation.look`): the reading and the planned outcome.

        The step's :attr:`~beliefplan.Step.reading` is the reported combination
        and the fused gap ``d`` (what :meth:`reading` makes of the same look, so
        the executor picks the branch a robot would); its label is that of the
        predicted bin the reading falls in.  The events are the look's
        (:meth:`~domains.two_box.simulation.Look.events`), and ``"fallback"``
        when the model gave the report no probability.

        With motion noise the move to the viewpoint adds
        :math:`N(0, k^2 |x - y| I)` to the world's ``pose_error``; the pair is
        rendered from the true pose and matched at the believed one
        (:func:`~domains.two_box.simulation.look_from`); the returned world
        carries the new error.
        """
        k = self.scenario.motion_noise
        if k > 0:
            dist = math.dist(pose, position(action.target))  # type: ignore[arg-type]
            err = np.asarray(world["pose_error"]) + rng.normal(0.0, k * math.sqrt(dist), 2)
            world = {**world, "pose_error": err}
            seen = look_from(self.scenario, self._rig(action), world, belief, rng,  # type: ignore
                             err, self._pose_var(belief, pose, action))
        else:
            seen = look(self.scenario, self._rig(action), world, belief, rng)  # type: ignore[arg-type]
        reading, pr = self._look_reading(belief, action, seen, pose)  # type: ignore[arg-type]
        events = seen.events(world)
        if pr.label != seen.combination:
            events += ("fallback",)
        cost = self.action_cost(belief, pose, action)
        return Step(pr.labels[pr.classify(seen.distance)], cost, world, events, reading)

    # ------------------------------------------------------------ execution
    def _rig(self, action: Action) -> StereoRig:
        vp = self.viewpoints
        return vp.rig_at(vp.index_of(action.target))

    def _pose_var(self, belief: Belief, pose: Pose, action: Action) -> float:
        """Position-error variance per axis at the action's viewpoint after the move from ``pose``."""
        return self.scenario.pose_var_after(belief.pose_var, pose,  # type: ignore[attr-defined]
                                            position(action.target))

    def _look_reading(self, belief: TwoBoxBelief, action: Action, seen: Look,
                      pose: Pose = None) -> tuple[Reading, Prediction]:
        """The reading of a look and the predicted outcomes it falls in.

        A report the model gives no probability (the ideal sensor, when the
        real look errs) reads as the likeliest reported combination
        (:meth:`TwoBoxSensor.prediction_for`), in the simulation as on a robot.
        """
        pr = self.sensor.prediction_for(belief, action, seen.combination, pose=pose)
        return Reading(name=pr.label, value=seen.distance), pr

    def render_pair(self, world: Any, action: Action, rng: Any = None) -> StereoPair:
        """The stereo pair a look by ``action`` takes in the true ``world`` (rendered, with image noise).

        What a robot's cameras would give at the viewpoint; pass it to the
        plan's executor (:meth:`reading`).  ``rng``: seed or Generator of the
        image noise.
        """
        from beliefplan.simulate import as_generator

        return render_look(self.scenario, self._rig(action), world, as_generator(rng))

    def look_at(self, pair: StereoPair, action: Action, belief: Belief) -> Look:
        """Match and fuse the stereo ``pair`` taken by ``action``: what the look reports.

        :func:`~domains.two_box.simulation.look_at_pair` with the rig at the
        action's viewpoint; ``belief`` is where the matcher searches (the
        plan's belief at the node).

        Raises
        ------
        InvalidProblem
            If the pair was not taken from the action's viewpoint.
        """
        return look_at_pair(self.scenario, self._pair_rig(pair, action), pair, belief)  # type: ignore[arg-type]

    def _pair_rig(self, pair: StereoPair, action: Action) -> StereoRig:
        """The rig at the action's viewpoint, checking that ``pair`` was taken there."""
        rig = self._rig(action)
        if not np.allclose(pair.rig.pose, rig.pose, rtol=0.0, atol=1e-6):
            raise InvalidProblem(f"the stereo pair was taken at pose {tuple(pair.rig.pose)!r}, "
                                 f"not at the viewpoint of {action.name!r} ({tuple(rig.pose)!r})")
        return rig

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """The reading of a look: the reported combination and the fused gap ``d`` (m).

        ``measurement`` is what the robot has after the look:

        * a :class:`~sensors.stereo.StereoPair` taken at the action's
          viewpoint: matched and fused here (:meth:`look_at`), as the
          simulation does (needs the plan's ``belief``, which a plan read
          from JSON lacks);
        * a :class:`~domains.two_box.simulation.Look` (a pair already matched);
        * a :class:`~beliefplan.Reading`, a combination name, a
          ``(name, d)`` pair or a mapping
          (:func:`beliefplan.conditions.as_reading`).

        A pair or look whose report the model gives no probability reads as
        the likeliest report, as in :meth:`step` (only with a ``belief``).

        Raises
        ------
        InvalidProblem
            For anything else, naming it; for a pair taken elsewhere or
            without a belief.
        """
        if isinstance(measurement, StereoPair):
            if belief is None:
                raise InvalidProblem(
                    f"cannot match a stereo pair for {action.name!r} without the plan's belief at the node "
                    "(a plan read from JSON has none): pass the matched Look or a Reading instead")
            if self.scenario.motion_noise > 0:  # matched and fused allowing for the pose error
                measurement = look_at_uncertain_pose(self.scenario, self._pair_rig(measurement, action),
                                                     measurement,
                                                     belief, self._pose_var(belief, pose, action))  # type: ignore
            else:
                measurement = self.look_at(measurement, action, belief)
        if isinstance(measurement, Look):
            if belief is None:
                return Reading(name=measurement.combination, value=measurement.distance)
            return self._look_reading(belief, action, measurement, pose)[0]  # type: ignore[arg-type]
        try:
            return as_reading(measurement)
        except InvalidProblem:
            raise InvalidProblem(
                f"cannot read the measurement {measurement!r} of {action.name!r}: expected a StereoPair "
                "taken at its viewpoint, a Look, a Reading, a combination name such as 'L1-R1', "
                "a (name, d) pair or a mapping with 'name' and 'value'") from None

    def outcomes_cut(self, belief: Belief, pose: Pose, action: Action,
                     cuts: dict[Any, tuple[float, ...]]) -> Sequence[Outcome] | None:
        """The outcomes with the named reports' gap bins also cut at ``cuts``.

        :meth:`TwoBoxSensor.outcomes_cut`; used by :func:`beliefplan.evaluate`
        for a plan made for another robot width, whose branches change at
        other values of ``d``.
        """
        return self.sensor.outcomes_cut(belief, pose, action, cuts)

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """Pass: through the gap if it is truly wide enough, else to the gap and then the detour."""
        return self.costs.realized_decision_cost(world, pose, decision)

    # ------------------------------------------------------------ pictures
    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw the plan as the paper's Fig. 12 (boxes, areas, observation point, paths)."""
        from .plots import plot_plan

        plot_plan(self, plan, path)


def _look_name(target: tuple[float, ...]) -> str:
    """``look@(x,z)``, and ``look@(x,z,pan+10)`` for a look turned ``pan`` degrees from the gap."""
    x, z = target[0], target[1]
    return f"look@({x:.2f},{z:.2f})" if len(target) == 2 else f"look@({x:.2f},{z:.2f},pan{target[2]:+g})"
