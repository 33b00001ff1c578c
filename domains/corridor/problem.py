"""The corridor problem: its parameters, costs, Fig. 2's decisions and the hooks of eq. 3.

:class:`Corridor` ties the parts together: the viewpoint grid on the approach
line, the width sensor (the core's :class:`beliefplan.LinearGaussianSensor`,
one look per viewpoint), the costs of the pass and the detour, Fig. 2's
termination rule, the search hints of :mod:`domains.corridor.bounds`, and the
simulated world (a true width drawn from the initial belief, measured by the
sensor).  The model is described in :mod:`domains.corridor`.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from typing import Any, cast

from beliefplan import (
    Action,
    Belief,
    CostModel,
    Decision,
    GaussianBelief,
    LinearGaussianMeasurement,
    LinearGaussianSensor,
    Problem,
    Simulator,
    ThresholdRule,
)
from beliefplan.errors import InvalidProblem
from beliefplan.termination import DETOUR, PASS
from beliefplan.validation import check_params

from .bounds import CorridorBounds

__all__ = ["Corridor", "WIDTH", "UNIT", "MAX_BINS", "MAX_VIEWPOINTS", "MAX_LOOK_OUTCOMES", "MIN_LENGTH",
           "MAX_LENGTH", "MAX_COST", "MIN_DELTA"]

# PASS and DETOUR, imported above, are the core's final motions (beliefplan.termination)

#: The measured variable of a look's outcomes: the gap's width (its posterior mean after the look).
WIDTH = "w"
#: Its unit.
UNIT = "m"

_OWNER = "corridor"  # the prefix of the messages of bad parameters

# The sizes, refused before anything is allocated.  The time of the default plan (horizon 3) grows
# with the bins (the tree's branching) and with viewpoints x bins (every node's bounds hold a
# (viewpoints x bins)^2 table); measured at the limits with the other parameters at their defaults
# on a 2-core machine shared with other jobs (load 2-4), so somewhat pessimistic:
#   bins 25, 20 viewpoints (500):     6-18 s, 120 MB   (bins 50: 52 s; bins 100 at 5 viewpoints: 33 s, 1 GB)
#   bins 5, 100 viewpoints (500):     4-7 s, 100 MB    (bins 5, 200 viewpoints: 40 s)
#   bins 2, 200 viewpoints (400):     3-6 s, 90 MB     (250 viewpoints: 7-10 s; 500: 52 s)
#   bins 1, 200 viewpoints, sigma0 0.1, sigma_per_m 0 (every viewpoint alike): 2-4 s (500: 34 s)
#: Most outcomes per look.
MAX_BINS = 25
#: Most viewpoints on the approach line (``floor(gap_position / spacing) + 1``).
MAX_VIEWPOINTS = 200
#: Most viewpoints x bins: the outcomes of the looks from one belief.
MAX_LOOK_OUTCOMES = 500

# The ranges: physical, and every product of the model stays finite and meaningful in them.
#: Least length or standard deviation, metres (the grid and the memo keys round to 1e-9).
MIN_LENGTH = 1e-3
#: Largest length or standard deviation, metres (``gap_std = 1e300`` overflowed in ``gap_std**2``).
MAX_LENGTH = 1e6
#: Largest cost per metre or per look.
MAX_COST = 1e9
#: Least ``delta``: below it ``1 - delta`` rounds towards 1 and the normal quantile loses its meaning.
MIN_DELTA = 1e-9


class _Costs(CostModel):
    """The costs of eq. 3: a look's motion and observation, and the expected cost of each final motion."""

    def __init__(self, c: Corridor) -> None:
        self.c = c
        self.action_cost_range = (c.observe_cost, c.observe_cost + c.move_cost * c.gap_position)
        # the pass and the detour are cheapest from the farthest viewpoint, dearest from the start
        last = c.viewpoints[-1]
        cheapest = c.move_cost * ((c.gap_position - last) + min(c.after_gap, c.side + c.detour_rest))
        lo = min(cheapest, c.detour_time(last))
        hi = max(c.pass_time(0.0, 0.0), c.pass_time(0.0, 1.0), c.detour_time(0.0))
        self.decision_cost_range = (lo, hi)

    def action_cost(self, belief: Belief, pose: Any, action: Action) -> float:
        return self.c.move_cost * abs(float(cast(float, action.target)) - float(pose)) + self.c.observe_cost

    def decision_cost(self, belief: Belief, pose: Any, decision: Decision) -> float:
        c = self.c
        if decision == PASS:
            return c.pass_time(float(pose), c.p_wide(belief))
        return c.detour_time(float(pose))


class Corridor(Problem):
    """The corridor problem (the model is described in :mod:`domains.corridor`).

    Parameters
    ----------
    gap_position : float
        Distance from the start to the gap, metres.
    gap_mean, gap_std : float
        The initial normal belief over the gap's width ``w``.
    robot_width : float
        ``W``: the gap is passable when ``w >= W``.
    delta : float
        Fig. 2's risk: pass when ``P(w >= W) >= 1 - delta``, detour when it is at most ``delta``.
    sigma0, sigma_per_m : float
        The noise of a look from ``x``: ``sigma0 + sigma_per_m * (gap_position - x)``.
    spacing : float
        Spacing of the viewpoint grid ``0, spacing, 2 spacing, ...`` short of the gap.
    move_cost, observe_cost : float
        Cost per metre driven and per look.
    after_gap, side, detour_rest : float
        The pass's way on from the gap; the detour's way to the passageway
        entrance beside the gap and on from there.
    bins : int
        Outcomes per look.

    Raises
    ------
    InvalidProblem
        Naming the parameter, its value and its valid range, before any work.

    Notes
    -----
    The ranges are physical, and they keep every product of the model finite
    and meaningful (``gap_std = 1e300`` once overflowed in ``gap_std**2``):
    lengths and standard deviations from ``MIN_LENGTH`` (1 mm; the grid and the
    beliefs' memo keys round to 1e-9) to ``MAX_LENGTH`` (1e6 m, 1000 km),
    ``gap_mean`` within ``+-MAX_LENGTH``, ``sigma_per_m`` (m/m) up to
    ``MAX_LENGTH`` too, costs up to ``MAX_COST`` (1e9), ``delta`` in
    ``[MIN_DELTA, 0.5)`` (1e-9: below it ``1 - delta`` rounds towards 1 and
    its normal quantile loses its meaning).

    The sizes are refused before anything is allocated: ``bins`` at most
    ``MAX_BINS`` (25), the viewpoints ``floor(gap_position / spacing)`` (plus
    the start) at most ``MAX_VIEWPOINTS`` (200), and viewpoints times bins
    (the outcomes of one belief's looks; the bounds hold its square per node)
    at most ``MAX_LOOK_OUTCOMES`` (500).  At each limit the default plan
    (horizon 3) takes under 20 s and 200 MB on a loaded 2-core machine
    (the measurements are by the constants).

    Examples
    --------
    >>> Corridor(bins=26)
    Traceback (most recent call last):
    ...
    beliefplan.errors.InvalidProblem: corridor: bins must be a whole number in [1, 25], got 26
    >>> try:
    ...     Corridor(spacing=0.01)
    ... except InvalidProblem as e:
    ...     print(e)
    corridor: spacing 0.01 and gap_position 10 give 1000 viewpoints; at most 200
    """

    def __init__(
        self,
        *,
        gap_position: float = 10.0,
        gap_mean: float = 1.0,
        gap_std: float = 0.15,
        robot_width: float = 0.9,
        delta: float = 0.05,
        sigma0: float = 0.02,
        sigma_per_m: float = 0.03,
        spacing: float = 0.5,
        move_cost: float = 1.0,
        observe_cost: float = 0.5,
        after_gap: float = 5.0,
        side: float = 6.0,
        detour_rest: float = 8.0,
        bins: int = 5,
    ) -> None:
        lengths = dict(gap_position=gap_position, gap_std=gap_std, robot_width=robot_width, sigma0=sigma0,
                       spacing=spacing, side=side)
        p = check_params(_OWNER, lengths, ge=MIN_LENGTH, le=MAX_LENGTH)
        p |= check_params(_OWNER, dict(sigma_per_m=sigma_per_m, after_gap=after_gap, detour_rest=detour_rest),
                    ge=0, le=MAX_LENGTH)
        p |= check_params(_OWNER, dict(gap_mean=gap_mean), ge=-MAX_LENGTH, le=MAX_LENGTH)
        p |= check_params(_OWNER, dict(move_cost=move_cost), gt=0, le=MAX_COST)
        p |= check_params(_OWNER, dict(observe_cost=observe_cost), ge=0, le=MAX_COST)
        p |= check_params(_OWNER, dict(delta=delta), ge=MIN_DELTA, lt=0.5)
        bins = check_params(_OWNER, dict(bins=bins), ge=1, le=MAX_BINS, integer=True)["bins"]
        gap_position, spacing = p["gap_position"], p["spacing"]
        if spacing >= gap_position:
            raise InvalidProblem(
                f"{_OWNER}: spacing {spacing!r} must be smaller than gap_position {gap_position!r}")
        n = int(math.floor((gap_position - 1e-9) / spacing))  # at most 1e9 in these ranges
        if n + 1 > MAX_VIEWPOINTS:
            raise InvalidProblem(f"{_OWNER}: spacing {spacing:g} and gap_position {gap_position:g} give "
                                 f"{n + 1} viewpoints; at most {MAX_VIEWPOINTS}")
        if (n + 1) * bins > MAX_LOOK_OUTCOMES:
            raise InvalidProblem(f"{_OWNER}: bins {bins} at {n + 1} viewpoints (spacing {spacing:g}, "
                                 f"gap_position {gap_position:g}) give {(n + 1) * bins} outcomes per belief; "
                                 f"at most {MAX_LOOK_OUTCOMES} (viewpoints x bins)")
        self.gap_position, self.robot_width, self.delta = gap_position, p["robot_width"], p["delta"]
        #: Fig. 2's termination rule on ``P(w >= W)`` (the problem's ``termination``: :meth:`p_wide`).
        self.rule = ThresholdRule(self.delta, accept=PASS, reject=DETOUR)
        self.sigma0, self.sigma_per_m = p["sigma0"], p["sigma_per_m"]
        self.spacing = spacing
        self.move_cost, self.observe_cost = p["move_cost"], p["observe_cost"]
        self.after_gap, self.side, self.detour_rest = p["after_gap"], p["side"], p["detour_rest"]
        self.bins = bins
        self.viewpoints = tuple(round(i * spacing, 9) for i in range(n + 1))
        #: The looks, one per viewpoint, nearest first.
        self.looks = tuple(Action(f"look@{v:g}", target=v) for v in self.viewpoints)
        #: The search hints: the viewpoints' line and the admissible bounds (:mod:`domains.corridor.bounds`).
        self.branch_bounds = CorridorBounds(self)
        super().__init__(
            initial_belief=GaussianBelief([p["gap_mean"]], [[p["gap_std"] ** 2]]),
            initial_pose=0.0,
            sensor=LinearGaussianSensor(self._look),
            costs=_Costs(self),
            termination=self.rule.on(self.p_wide),
            capabilities=(self.branch_bounds, _World(self)),
            name=_OWNER,
        )

    # -------------------------------------------------------------- model
    def noise_sd(self, x: float) -> float:
        """Standard deviation of a width measurement taken at ``x``."""
        return self.sigma0 + self.sigma_per_m * (self.gap_position - x)

    def _look(self, x: Hashable) -> LinearGaussianMeasurement:
        """The width measurement from ``x``: conditional-mean bins of the posterior mean of ``w`` (m)."""
        var = self.noise_sd(cast(float, x)) ** 2  # the looks' targets are the viewpoints' x
        return LinearGaussianMeasurement(var, bins=self.bins, name=WIDTH, unit=UNIT)

    def p_wide(self, belief: Belief, pose: Any = None) -> float:
        """:math:`P(w \\ge W)` under a Gaussian belief (the same from every pose)."""
        assert isinstance(belief, GaussianBelief)
        t = (self.robot_width - float(belief.mean[0])) / math.sqrt(float(belief.cov[0, 0]))
        return 0.5 * math.erfc(t / math.sqrt(2.0))

    def pass_time(self, x: float, p_wide: float) -> float:
        """Expected cost of heading for the gap from ``x`` when it is wide enough with ``p_wide``."""
        blocked = self.side + self.detour_rest
        return self.move_cost * ((self.gap_position - x) + p_wide * self.after_gap + (1 - p_wide) * blocked)

    def detour_time(self, x: float) -> float:
        return self.move_cost * (math.hypot(self.gap_position - x, self.side) + self.detour_rest)

    # -------------------------------------------------------------- hooks
    def actions(self, belief: Belief, pose: Any) -> Sequence[Action]:
        return tuple(a for a in self.looks if cast(float, a.target) >= float(pose) - 1e-9)


class _World(Simulator):
    """The true width, drawn from the initial belief; the looks are the sensor's (a static world)."""

    problem: Corridor

    def realized_decision_cost(self, world: Any, pose: Any, decision: Decision) -> float:
        c = self.problem
        if decision == PASS:
            return c.pass_time(float(pose), 1.0 if float(world[0]) >= c.robot_width else 0.0)
        return c.detour_time(float(pose))
