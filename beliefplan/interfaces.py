"""Every interface of beliefplan, in one short module.

Miura & Shirai (1992) plan vision and motion by the recurrence of their eq. 3:
the optimal cost at pose :math:`x_i` with distribution information (belief)
:math:`D_i` is

.. math::

    C_o(x_i, D_i) = \\min_{x_{i+1}, o_{i+1}} \\Big[ C_m(x_i, x_{i+1}) + C_v(o_{i+1})
        + \\gamma \\sum_s P_{obsd}(s; D_i, x_{i+1}, o_{i+1})
          \\, C_o(x_{i+1}, \\mathrm{fuse}(D_i, s, x_{i+1}, o_{i+1})) \\Big]

and a branch ends when a final decision can be made (their Fig. 2 a and c).
The pieces of that formula are the interfaces below:

* :class:`Belief` -- the distribution information :math:`D` (immutable, hashable);
* :class:`Action` -- a non-terminal step ("move to viewpoint 3 and look"), and
  :class:`Decision` -- a final motion ("take the pass") that ends a branch;
* :class:`SensorModel` -- enumerates the predicted outcomes of an action, each
  with its probability :math:`P_{obsd}` and fused posterior (eq. 1-2);
* :class:`CostModel` -- :math:`C_m + C_v` of an action and the expected cost of a
  decision, both as functions of the belief;
* :class:`Problem` -- ties them to a pose, the candidate actions (viewpoints),
  the decisions and the termination test.

A general discrete POMDP fits without special cases: the pose is ``None``, an
action's outcomes are the observations with :math:`P(o \\mid b, a)` and the
posterior :math:`b_{ao}`, the action cost is the expected immediate cost
:math:`-r(b, a)`, and ``discount`` is :math:`\\gamma`.

A domain author subclasses :class:`Problem` (or passes a sensor and a cost
model to it) and overrides hooks; the planner only calls the helper methods
:meth:`Problem.outcomes`, :meth:`Problem.action_cost` and friends.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx
    import numpy as np

    from .conditions import Condition, Reading

__all__ = [
    "Pose",
    "Belief",
    "Action",
    "Decision",
    "Outcome",
    "Step",
    "SensorModel",
    "CostModel",
    "Problem",
]

#: A pose of the agent: any hashable value (``None`` where the pose never changes).
Pose = Hashable


class Belief(ABC):
    """Distribution information :math:`D`: what the agent believes about the world.

    Beliefs are immutable values.  Equality and hashing go through :attr:`key`,
    a canonical form rounded to a stated tolerance, so that the planner's
    transposition table finds beliefs that are equal up to round-off.
    """

    __slots__ = ()

    @property
    @abstractmethod
    def key(self) -> Hashable:
        """Canonical, hashable form of the belief (rounded to its tolerance)."""

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> Any:
        """Draw one true world from the belief (used by :func:`beliefplan.simulate`)."""

    def update(self, likelihood: Any) -> tuple[Belief, float]:
        """Bayes rule (eq. 1-2): the posterior after an observation, and the observation's probability.

        Every belief type has this signature and return; what ``likelihood``
        is depends on the type (a vector :math:`P(Y \\mid s)` for a
        :class:`~beliefplan.DiscreteBelief`, an array on the grid for a
        :class:`~beliefplan.GridBelief`, a
        :class:`~beliefplan.GaussianLikelihood` for the Gaussian types).  A
        type may take keyword options (the mixture's gate ``confidence``).

        Returns
        -------
        posterior : Belief
            Of the same type.
        evidence : float
            :math:`P(Y)` (a density for continuous measurements): the weight
            of this outcome in eq. 3.
        """
        raise NotImplementedError(f"{type(self).__name__} does not define update()")

    def fuse(self, likelihood: Any, **options: Any) -> tuple[Belief, float]:
        """The paper's name for :meth:`update`: the same arguments and the same ``(posterior, evidence)``."""
        return self.update(likelihood, **options)

    def __setattr__(self, name: str, value: Any) -> None:
        if hasattr(self, name):
            raise AttributeError(f"{type(self).__name__} is immutable: cannot set {name!r}")
        object.__setattr__(self, name, value)

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.key == other.key

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.key))


@dataclass(frozen=True)
class Action:
    """A non-terminal step: move to a viewpoint and observe, listen, open-and-reset, ...

    Parameters
    ----------
    name : str
        Readable name, also used in plan renderings and JSON.
    target : hashable, optional
        The viewpoint :math:`x_{i+1}` the action moves to (``None`` if the pose
        does not change).
    """

    name: str
    target: Hashable = None

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Decision(Action):
    """A final decision ("pass", "detour", "open-left") that ends the branch.

    Its expected cost depends on the belief (:meth:`CostModel.decision_cost`).
    """


class Outcome(NamedTuple):
    """One predicted result of an action (section III of the paper).

    Attributes
    ----------
    probability : float
        :math:`P_{obsd}(s; D_i, x_{i+1}, o_{i+1})`.
    belief : Belief
        The fused posterior :math:`\\mathrm{fuse}(D_i, s, x_{i+1}, o_{i+1})` (eq. 1-2).
    pose : hashable
        The pose after the action.
    label : str
        What was observed, for people.  An outcome that stands for several
        observations with the same posterior joins their labels with ``"|"``.
    condition : Condition, optional
        What was observed, for programs: the reported hypothesis or
        observation name and, for a continuous measurement, the variable's
        interval ``[lo, hi)`` (:class:`~beliefplan.Condition`).  Plans keep it
        on their branches; :meth:`Plan.compress` merges by it,
        :func:`beliefplan.evaluate` and the executor match by it.  ``None``:
        the label's observation names (``Condition.from_label``).
    """

    probability: float
    belief: Belief
    pose: Pose
    label: str
    condition: Condition | None = None


class Step(NamedTuple):
    """What executing an action in a true world returns (for simulation).

    Attributes
    ----------
    label : str
        The observation, as the label of one of the action's outcomes.
    cost : float
        The realized cost of the action.
    world : object
        The true world afterwards.
    events : tuple of str
        Named things that happened, for the domain's own statistics (e.g. the
        two-box look's ``"left wrong"``); :func:`beliefplan.simulate` counts
        them in :attr:`SimulationResult.events`.
    reading : Reading, optional
        The real measurement (reported hypothesis or observation name, and
        the measured value), which the plan's executor matches against its
        branches' conditions; ``None``: the ``label`` is matched instead.
    """

    label: str
    cost: float
    world: Any
    events: tuple[str, ...] = ()
    reading: Reading | None = None


class SensorModel(ABC):
    """Predicts sensor information: the outcome distribution of an action."""

    @abstractmethod
    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """Every predicted outcome of ``action`` with its probability and posterior.

        The probabilities must sum to one.  This is the paper's "recursive
        prediction of sensor information": for every possible true state and
        every possible observation, fuse by Bayes rule (eq. 1-2) and weigh by
        the probability of that combination.
        """


class CostModel(ABC):
    """The costs of eq. 3: motion, observation and final decisions."""

    @abstractmethod
    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        """Expected immediate cost :math:`C_m(x_i, x_{i+1}) + C_v(o_{i+1})` of ``action``."""

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        """Expected cost of the final ``decision`` under ``belief`` (default: none exist)."""
        raise NotImplementedError(
            f"{type(self).__name__} has no decision_cost: a problem with decisions needs a cost model "
            "that overrides CostModel.decision_cost"
        )

    #: ``(low, high)`` of every action cost, or ``None`` if unknown (used for the pruning bound).
    action_cost_range: tuple[float, float] | None = None
    #: ``(low, high)`` of every decision cost, or ``None`` if unknown.
    decision_cost_range: tuple[float, float] | None = None


class Problem:
    """A planning problem: the pieces of eq. 3 tied to a pose and a belief.

    Subclass it and override the hooks below, or pass a ``sensor`` and a
    ``costs`` object and override only :meth:`actions` (and :meth:`decisions`
    where final decisions exist).

    Parameters
    ----------
    initial_belief : Belief
        :math:`D_0`.
    initial_pose : hashable, optional
        :math:`x_0`.
    sensor : SensorModel
    costs : CostModel
    discount : float, optional
        :math:`\\gamma` in (0, 1]; 1 for the paper's undiscounted costs.
    rewards : bool, optional
        True when the domain states rewards; costs are then negated rewards and
        plans also report ``expected_reward``.
    name : str, optional
        Used in plans and messages; the class name when not given.
    """

    #: Horizon the CLI uses when none is given.
    default_horizon: int = 3
    #: Whether :func:`beliefplan.plan` hill-climbs when ``hill_climb`` is not given.
    #: Off (exhaustive with branch-and-bound: exact); a domain turns it on where
    #: it has measured that climbing is faster and still finds its optimum.
    default_hill_climb: bool = False

    def __init__(
        self,
        *,
        initial_belief: Belief,
        initial_pose: Pose = None,
        sensor: SensorModel,
        costs: CostModel,
        discount: float = 1.0,
        rewards: bool = False,
        name: str = "",
    ) -> None:
        from .errors import InvalidProblem

        if not (isinstance(discount, (int, float)) and 0.0 < discount <= 1.0):
            raise InvalidProblem(f"discount must be in (0, 1], got {discount!r}")
        self.initial_belief = initial_belief
        self.initial_pose = initial_pose
        self.sensor = sensor
        self.costs = costs
        self.discount = float(discount)
        self.rewards = bool(rewards)
        self.name = name or type(self).__name__

    # ----------------------------------------------------------- domain hooks
    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """The non-terminal actions :math:`(x_{i+1}, o_{i+1}) \\in \\mathcal{X} \\times \\mathcal{O}`."""
        raise NotImplementedError(f"{type(self).__name__} must define actions()")

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        """The final decisions allowed now (Fig. 2 b: "detour" but not "pass")."""
        return ()

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        """The termination test: the decision that can be made without observing.

        Return a decision in cases (a) and (c) of the paper's Fig. 2, where the
        branch ends; ``None`` (the default) where further sensing may pay.
        """
        return None

    def viewpoint_graph(self) -> nx.Graph | None:
        """Neighbour graph over actions for hill-climbing (``None``: no structure).

        Hill-climbing at a DP stage moves from an action to its best neighbour
        while that lowers the cost.  Actions not in the graph are always tried.
        """
        return None

    def hill_climb_starts(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """Actions to start hill-climbing from, besides the planner's spread restarts."""
        return ()

    def lower_bound(self, belief: Belief, pose: Pose, horizon: int) -> float:
        """An admissible lower bound on the optimal cost (for branch-and-bound)."""
        return -math.inf

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float:
        """An admissible lower bound on the value of ``action`` that needs no outcome enumeration.

        Branch-and-bound calls it before predicting the sensor information, so
        a cheap bound here (e.g. motion and observation cost plus the shortest
        final motion from the viewpoint) skips the expensive part of eq. 3 for
        viewpoints that cannot win.  Default: ``-inf`` (no bound).
        """
        return -math.inf

    def value_bounds(self, belief: Belief, pose: Pose, horizon: int) -> tuple[float, float]:
        """Range that contains the optimal cost of any node with ``horizon`` steps left.

        The default derives it from ``costs.action_cost_range`` and
        ``costs.decision_cost_range``; it is ``(-inf, inf)`` when they are
        unknown (a problem that overrides :meth:`decisions` or
        :meth:`final_decision` must state ``decision_cost_range``).
        Used for the rigorous bound on what probability pruning can cost.
        """
        a = self.costs.action_cost_range
        d = self.costs.decision_cost_range
        cls = type(self)
        may_decide = (
            cls.decisions is not Problem.decisions or cls.final_decision is not Problem.final_decision
        )
        if a is None or (d is None and may_decide):
            return (-math.inf, math.inf)
        has_decisions = d is not None
        end = d if d is not None else (0.0, 0.0)
        g = self.discount
        lo, hi = math.inf, -math.inf
        acc_lo = acc_hi = 0.0
        for k in range(horizon + 1):
            gk = g**k
            if has_decisions or k == horizon:
                lo = min(lo, acc_lo + gk * end[0])
                hi = max(hi, acc_hi + gk * end[1])
            acc_lo += gk * a[0]
            acc_hi += gk * a[1]
        return (lo, hi)

    def predicted_belief(self, belief: Belief, pose: Pose, action: Action) -> Belief | None:
        """The belief after ``action``'s motion and before its observation: the prior of eq. 1-2.

        Bayes' rule makes the outcomes' posteriors, weighted by their
        probabilities, average back to it; :func:`beliefplan.testing.check_domain`
        checks that.  Default: ``belief`` itself (the paper's static world,
        where only the pose changes).  A domain whose world or belief moves
        returns its prediction, or ``None`` when it has none to give (the
        check is then skipped for that action).
        """
        return belief

    def outcomes_cut(
        self, belief: Belief, pose: Pose, action: Action, cuts: dict[Any, tuple[float, ...]]
    ) -> Sequence[Outcome] | None:
        """The outcomes of ``action`` with their intervals also cut at ``cuts``.

        :func:`beliefplan.evaluate` calls it when one of this problem's
        outcomes straddles two branches of the plan it evaluates (a plan made
        for another robot width passes from another threshold).  ``cuts``
        maps an outcome's discrete part (:attr:`Condition.discrete`) to the
        points of its variable where the plan's branches change.  Return
        outcomes that each lie within one cell between cuts (their
        probabilities and posteriors exact for those cells, by eq. 1-2), or
        ``None`` (the default) when the domain cannot cut its outcomes; the
        evaluation then stops with an error naming the outcome.
        """
        return None

    def notes(self) -> Sequence[str]:
        """What the model leaves out or approximates that a reader of its plans should know.

        One sentence each; :func:`beliefplan.plan` copies them to
        :attr:`Plan.notes`, which :meth:`Plan.render` prints under the
        plan's first line and :meth:`Plan.to_dict` writes as ``"notes"``
        (e.g. two-box names the correspondence hypotheses a
        ``max_hypotheses`` cap dropped).  Default: none.
        """
        return ()

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """The :class:`~beliefplan.Reading` a real ``measurement`` made by ``action`` gives.

        The executor (:meth:`Plan.executor`) calls it with what the control
        loop passed.  Default: :func:`beliefplan.conditions.as_reading` (a
        reading, a name, a number, a ``(name, value)`` pair or a mapping); a
        domain whose sensor returns raw data (a stereo pair) overrides it.
        ``belief`` is the plan's belief at the node (``None`` for a plan read
        from JSON).
        """
        from .conditions import as_reading

        return as_reading(measurement)

    # ------------------------------------------------------- simulation hooks
    def sample_world(self, rng: np.random.Generator) -> Any:
        """Draw a true world from the initial belief."""
        return self.initial_belief.sample(rng)

    def step(
        self, world: Any, belief: Belief | None, pose: Pose, action: Action, rng: np.random.Generator
    ) -> Step:
        """Execute ``action`` in the true ``world``: what was measured, the realized cost, the next world.

        ``belief`` is the plan's belief at the node (``None`` when the plan was
        read from JSON, which keeps no beliefs).  Return the measurement as
        :attr:`Step.reading` where the outcomes carry conditions, so that the
        executor can pick the branch (:func:`beliefplan.simulate` runs the
        plan through it).
        """
        raise NotImplementedError(f"{type(self).__name__} does not support simulation")

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """The cost that ``decision`` actually incurs in the true ``world``."""
        raise NotImplementedError(f"{type(self).__name__} does not support simulation")

    # ------------------------------------------- helpers called by the search
    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """Predicted outcomes of ``action`` (delegates to the sensor model)."""
        return self.sensor.outcomes(belief, pose, action)

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        """:math:`C_m + C_v` of ``action`` (delegates to the cost model)."""
        return float(self.costs.action_cost(belief, pose, action))

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        """Expected cost of a final decision (delegates to the cost model)."""
        return float(self.costs.decision_cost(belief, pose, decision))

    def horizon_cost(self, belief: Belief, pose: Pose) -> tuple[float, Decision | None]:
        """Cost when no step is left: the best final decision, or 0 if there are none."""
        best: tuple[float, Decision | None] = (0.0, None)
        first = True
        for d in self.decisions(belief, pose):
            c = self.decision_cost(belief, pose, d)
            if first or c < best[0]:
                best, first = (c, d), False
        return best

    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw ``plan`` to ``path`` (domains override; the default draws the tree)."""
        from .plotting import plot_plan_tree

        plot_plan_tree(plan, path)

    def __repr__(self) -> str:
        cls = type(self).__name__
        return f"<{cls}>" if self.name == cls else f"<{cls} {self.name!r}>"
