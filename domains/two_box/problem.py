"""The two-box Problem (section VI): the pieces tied together and Fig. 2's decisions.

:meth:`TwoBoxProblem.from_scenario` does the work: it renders and matches the
first stereo pair (:func:`domains.two_box.vision.first_view`), lays out the
viewpoints and their excluded areas (:class:`~domains.two_box.viewpoints.Viewpoints`)
and loads the calibration of the second look (:mod:`domains.two_box.calibrate`).
The constructor only ties those pieces to the belief, sensor, cost and roadmap
models, so tests can build a problem from pieces they already have.

Decisions (Fig. 2)
    Pass when :math:`P(gap \\ge W) \\ge 1 - \\delta`, detour when it is
    :math:`\\le \\delta` (:class:`beliefplan.ThresholdRule` on
    :meth:`~domains.two_box.costs.TwoBoxCosts.p_pass`, the problem's
    ``termination``); in between, observe again or detour, whichever costs
    less in expectation (the planner decides).
Capabilities
    The search hints (the viewpoint graph and admissible bounds,
    :class:`~domains.two_box.hints.TwoBoxHints`) and the simulated world
    (:class:`~domains.two_box.world.TwoBoxWorld`).  The sensor
    (:class:`~domains.two_box.sensor.TwoBoxSensor`) predicts a look, cuts its
    bins and reads a real one.
Motion noise
    With ``motion_noise`` > 0 the pass probability is that of
    :math:`gap - W \\ge 2|e_{lat}|` from the decision's pose
    (:meth:`~domains.two_box.costs.TwoBoxCosts.p_pass`), a look's P2 carries
    the pose error (:mod:`domains.two_box.sensor`) and the simulation samples
    it (:meth:`TwoBoxWorld.step <domains.two_box.world.TwoBoxWorld.step>`); ``docs/motion.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

from beliefplan import Action, Belief, InvalidProblem, Pose, Problem, ThresholdRule

from .belief import TwoBoxBelief, belief_from_mixtures
from .calibrate import load_calibration
from .calibration import Calibration
from .costs import TwoBoxCosts
from .hints import TwoBoxHints
from .roadmap import Roadmap
from .scenario import TwoBoxScenario
from .sensor import TwoBoxSensor
from .viewpoints import Viewpoints, position
from .vision import FirstView, first_view
from .world import TwoBoxWorld

__all__ = ["TwoBoxProblem"]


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
        costs = TwoBoxCosts(s, self.roadmap, viewpoints.points)
        super().__init__(
            initial_belief=belief_from_mixtures(view.left_mixture, view.right_mixture,
                                                exact_gap=bool(s.exact_gap)),
            initial_pose=(round(s.start_x, 6), round(s.start_z, 6)),
            sensor=TwoBoxSensor(s, viewpoints, view, calibration),
            costs=costs,
            termination=self.rule.on(costs.p_pass),
            capabilities=(TwoBoxHints(self), TwoBoxWorld(self)),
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
        z0 = cast("tuple[float, float]", pose)[1] - 1e-9  # poses are (x, z), targets (x, z) or (x, z, pan)
        return [a for a in self.all_actions
                if cast("tuple[float, ...]", a.target)[1] >= z0 and position(a.target) != pose]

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

    # ------------------------------------------------------------ pictures
    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw the plan as the paper's Fig. 12 (boxes, areas, observation point, paths)."""
        from .plots import plot_plan

        plot_plan(self, plan, path)


def _look_name(target: tuple[float, ...]) -> str:
    """``look@(x,z)``, and ``look@(x,z,pan+10)`` for a look turned ``pan`` degrees from the gap."""
    x, z = target[0], target[1]
    return f"look@({x:.2f},{z:.2f})" if len(target) == 2 else f"look@({x:.2f},{z:.2f},pan{target[2]:+g})"
