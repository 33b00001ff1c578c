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
  with its probability :math:`P_{obsd}` and fused posterior (eq. 1-2), and
  reads real measurements;
* :class:`CostModel` -- :math:`C_m + C_v` of an action and the expected cost of a
  decision, both as functions of the belief;
* :class:`Termination` -- Fig. 2: the decisions allowed and the one that ends a branch;
* :class:`Problem` -- ties them to a pose and the candidate actions (viewpoints).

Two optional capabilities, which a problem declares by passing objects to
its constructor (``capabilities=``) and a component asks for by type
(:meth:`Problem.capability`):

* :class:`SearchHints` -- the viewpoint graph, hill-climbing starts and
  admissible bounds, which make :func:`beliefplan.plan` faster;
* :class:`Simulator` -- the true world, for :func:`beliefplan.simulate` and the
  conformance checks (a static world whose sensor samples readings needs no ``step``).

A general discrete POMDP fits without special cases: the pose is ``None``, an
action's outcomes are the observations with :math:`P(o \\mid b, a)` and the
posterior :math:`b_{ao}`, the action cost is the expected immediate cost
:math:`-r(b, a)`, and ``discount`` is :math:`\\gamma`.  ``docs/contract.md`` is
the one page on all of it: each method, its default and who calls it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, TypeVar, runtime_checkable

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
    "Termination",
    "SearchHints",
    "Simulator",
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
    """What a look predicts and what it reads: the outcome distribution of an action (eq. 1-2).

    A domain writes :meth:`outcomes`; the other methods have defaults, which
    fit the paper's static world where only the pose changes.
    """

    @abstractmethod
    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """Every predicted outcome of ``action`` with its probability and posterior.

        The probabilities must sum to one.  This is the paper's "recursive
        prediction of sensor information": for every possible true state and
        every possible observation, fuse by Bayes rule (eq. 1-2) and weigh by
        the probability of that combination.  The planner calls it through
        :meth:`Problem.outcomes`.
        """

    def predicted_belief(self, belief: Belief, pose: Pose, action: Action) -> Belief | None:
        """The belief after ``action``'s motion and before its observation: the prior of eq. 1-2.

        Bayes' rule makes the outcomes' posteriors, weighted by their
        probabilities, average back to it; :func:`beliefplan.testing.check_domain`
        checks that.  Default: ``belief`` itself (the paper's static world,
        where only the pose changes).  A sensor whose world or belief moves
        returns its prediction, or ``None`` when it has none to give (the
        check is then skipped for that action).
        """
        return belief

    def outcomes_cut(
        self, belief: Belief, pose: Pose, action: Action, cuts: dict[Any, tuple[float, ...]]
    ) -> Sequence[Outcome] | None:
        """The outcomes of ``action`` with their intervals also cut at ``cuts``.

        :func:`beliefplan.evaluate` calls it when one of the outcomes
        straddles two branches of the plan it evaluates (a plan made for
        another robot width passes from another threshold).  ``cuts`` maps an
        outcome's discrete part (:attr:`Condition.discrete`) to the points of
        its variable where the plan's branches change.  Return outcomes that
        each lie within one cell between cuts (their probabilities and
        posteriors exact for those cells, by eq. 1-2), or ``None`` (the
        default) when the sensor cannot cut its outcomes; the evaluation then
        stops with an error naming the outcome.
        """
        return None

    def reading(self, belief: Belief | None, pose: Pose, action: Action, measurement: Any) -> Reading:
        """The :class:`~beliefplan.Reading` a real ``measurement`` made by ``action`` gives.

        The plan's executor (:meth:`Plan.executor`) calls it with what the
        control loop passed.  Default: :func:`beliefplan.conditions.as_reading`
        (a reading, a name, a number, a ``(name, value)`` pair or a mapping);
        a sensor that returns raw data (a stereo pair, a measured vector)
        overrides it.  ``belief`` is the plan's belief at the node (``None``
        for a plan read from JSON).
        """
        from .conditions import as_reading

        return as_reading(measurement)

    def sample_reading(
        self, world: Any, belief: Belief, pose: Pose, action: Action, rng: np.random.Generator
    ) -> Reading:
        """Look for real in the true ``world``: the :class:`~beliefplan.Reading` the look gives.

        What the default :meth:`Simulator.step` of a static world calls
        (:func:`beliefplan.simulate` and the conformance check's simulation).
        Draw the measurement from ``rng`` and read it as :meth:`reading` would.
        Default: none (``NotImplementedError``).
        """
        raise NotImplementedError(
            f"{type(self).__name__} cannot sample a reading: define SensorModel.sample_reading, or give "
            "the problem a Simulator whose step makes the measurement")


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
    #: ``(low, high)`` of every decision cost, or ``None`` if unknown (or there are no decisions).
    decision_cost_range: tuple[float, float] | None = None

    def value_range(self, horizon: int, discount: float = 1.0) -> tuple[float, float]:
        """A range that holds the optimal cost of eq. 3 at any node with ``horizon`` steps left.

        From the declared ranges: a plan takes ``k <= horizon`` actions and
        then a decision, so its cost lies in
        :math:`[\\min_k \\sum_{j<k} \\gamma^j a_{lo} + \\gamma^k d_{lo},\\;
        \\max_k \\sum_{j<k} \\gamma^j a_{hi} + \\gamma^k d_{hi}]`.
        ``(-inf, inf)`` when either range is not declared.  What
        :meth:`Problem.value_bounds` returns when the problem's
        :class:`SearchHints` give no bounds; the planner clips pruned leaves
        into it and bounds what pruning may cost by it.
        """
        a, d = self.action_cost_range, self.decision_cost_range
        if a is None or d is None:
            return (-math.inf, math.inf)
        lo, hi = math.inf, -math.inf
        acc_lo = acc_hi = 0.0
        for k in range(horizon + 1):
            gk = discount**k
            lo = min(lo, acc_lo + gk * d[0])
            hi = max(hi, acc_hi + gk * d[1])
            acc_lo += gk * a[0]
            acc_hi += gk * a[1]
        return (lo, hi)


@runtime_checkable
class Termination(Protocol):
    """Fig. 2 of the paper: which final decisions are allowed, and when one ends the branch.

    :meth:`beliefplan.ThresholdRule.on` makes one from a probability of
    success; a problem given one (``termination=``) answers
    :meth:`Problem.decisions` and :meth:`Problem.final_decision` by it.
    """

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        """The final decisions allowed now (Fig. 2 b: "detour" but not "pass")."""
        ...

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        """The decision made without observing again (Fig. 2 a and c), or ``None`` (case b)."""
        ...


class SearchHints:
    """Optional capability: what lets :func:`beliefplan.plan` search faster.

    A problem declares it by passing an instance in ``capabilities``; the
    planner asks for it once per plan (``problem.capability(SearchHints)``).
    Each method's default gives no hint, so a subclass writes only what it
    knows.  The bounds must be admissible; then branch-and-bound and pruning
    never change the result, and hill-climbing's misses are stated
    (:func:`beliefplan.plan`).
    """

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
        """An admissible lower bound on the optimal cost with ``horizon`` steps left (``-inf``: none)."""
        return -math.inf

    def action_lower_bound(self, belief: Belief, pose: Pose, action: Action, horizon: int) -> float | None:
        """An admissible lower bound on the value of ``action`` that needs no outcome enumeration.

        Branch-and-bound calls it before predicting the sensor information, so
        a cheap bound here (e.g. motion and observation cost plus the shortest
        final motion from the viewpoint) skips the expensive part of eq. 3 for
        viewpoints that cannot win; the least of them is also the first
        hill-climbing start.  ``None`` (the default): no cheap bound for this
        action, which the search then bounds from its outcomes.
        """
        return None

    def value_bounds(self, belief: Belief, pose: Pose, horizon: int) -> tuple[float, float] | None:
        """A range that contains the optimal cost at ``belief`` with ``horizon`` steps left.

        Used for the rigorous bound on what probability pruning and budgets
        can cost.  ``None`` (the default): the cost model's
        :meth:`CostModel.value_range`.
        """
        return None


class Simulator:
    """Optional capability: the true world's behaviour, for :func:`beliefplan.simulate`.

    A problem declares it by passing an instance in ``capabilities``;
    :func:`beliefplan.simulate` and :func:`beliefplan.testing.check_domain`
    ask for it (``problem.capability(Simulator)``), and a problem without one
    is not simulated.  The defaults are those of a static world: the world is
    drawn from the initial belief and never changes, a look's reading is
    the sensor's :meth:`SensorModel.sample_reading` and its cost the
    expected one.  A domain writes :meth:`realized_decision_cost`, and
    :meth:`step` and :meth:`sample_world` only where its world moves.

    Parameters
    ----------
    problem : Problem
        The problem simulated (its initial belief, sensor and costs).
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem

    def sample_world(self, rng: np.random.Generator) -> Any:
        """Draw a true world from the initial belief (default: ``initial_belief.sample(rng)``)."""
        return self.problem.initial_belief.sample(rng)

    def step(
        self, world: Any, belief: Belief | None, pose: Pose, action: Action, rng: np.random.Generator
    ) -> Step:
        """Execute ``action`` in the true ``world``: what was measured, the realized cost, the next world.

        ``belief`` is the plan's belief at the node (``None`` when the plan was
        read from JSON, which keeps no beliefs).  Return the measurement as
        :attr:`Step.reading` where the outcomes carry conditions, so that the
        executor can pick the branch.  Default (a static world): the
        sensor's :meth:`~SensorModel.sample_reading`, the action's expected
        cost, the same world.
        """
        if belief is None:
            raise NotImplementedError(
                f"{type(self).__name__}: a static world's look needs the plan's belief at the node "
                "(a plan read from JSON has none); define Simulator.step")
        p = self.problem
        reading = p.sensor.sample_reading(world, belief, pose, action, rng)
        label = reading.label if reading.label is not None else str(reading)
        return Step(label, p.action_cost(belief, pose, action), world, reading=reading)

    def realized_decision_cost(self, world: Any, pose: Pose, decision: Decision) -> float:
        """The cost that ``decision`` really incurs in the true ``world`` (required where decisions exist)."""
        raise NotImplementedError(f"{type(self).__name__} must define realized_decision_cost: what a final "
                                  "decision really costs in a true world")


C = TypeVar("C")


class Problem:
    """A planning problem: the pieces of eq. 3 tied to a pose and a belief.

    Pass a ``sensor`` and a ``costs`` object, subclass it and write
    :meth:`actions`; give a ``termination`` (Fig. 2) or write
    :meth:`decisions` and :meth:`final_decision` where final decisions exist.
    Optional capabilities (:class:`SearchHints`, :class:`Simulator`, or any
    other type a component asks for) go in ``capabilities``.

    Parameters
    ----------
    initial_belief : Belief
        :math:`D_0`.
    initial_pose : hashable, optional
        :math:`x_0`.
    sensor : SensorModel
    costs : CostModel
    termination : Termination, optional
        Fig. 2's test (e.g. ``ThresholdRule(delta).on(p_success)``); without it
        the problem has no decisions unless it writes :meth:`decisions`.
    capabilities : sequence, optional
        The optional capabilities this problem declares, one object each
        (:meth:`capability`).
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
        termination: Termination | None = None,
        capabilities: Sequence[Any] = (),
        discount: float = 1.0,
        rewards: bool = False,
        name: str = "",
    ) -> None:
        from .errors import InvalidProblem

        if not (isinstance(discount, (int, float)) and 0.0 < discount <= 1.0):
            raise InvalidProblem(f"discount must be in (0, 1], got {discount!r}")
        if termination is not None and not isinstance(termination, Termination):
            raise InvalidProblem(f"termination must have decisions(belief, pose) and final_decision(belief, "
                                 f"pose), got {termination!r}")
        if isinstance(capabilities, (str, bytes)) or not isinstance(capabilities, Sequence):
            raise InvalidProblem(f"capabilities must be a sequence of objects, got {capabilities!r}")
        self.initial_belief = initial_belief
        self.initial_pose = initial_pose
        self.sensor = sensor
        self.costs = costs
        self.termination = termination
        #: The declared optional capabilities (:meth:`capability` finds them by type).
        self.capabilities = tuple(capabilities)
        self.discount = float(discount)
        self.rewards = bool(rewards)
        self.name = name or type(self).__name__

    # ----------------------------------------------------------- domain hooks
    def actions(self, belief: Belief, pose: Pose) -> Sequence[Action]:
        """The non-terminal actions :math:`(x_{i+1}, o_{i+1}) \\in \\mathcal{X} \\times \\mathcal{O}`."""
        raise NotImplementedError(f"{type(self).__name__} must define actions()")

    def decisions(self, belief: Belief, pose: Pose) -> Sequence[Decision]:
        """The final decisions allowed now (Fig. 2 b: "detour" but not "pass").

        Default: the ``termination``'s, or none.
        """
        return () if self.termination is None else self.termination.decisions(belief, pose)

    def final_decision(self, belief: Belief, pose: Pose) -> Decision | None:
        """The termination test: the decision that can be made without observing.

        Return a decision in cases (a) and (c) of the paper's Fig. 2, where the
        branch ends; ``None`` where further sensing may pay.  Default: the
        ``termination``'s, or ``None``.
        """
        return None if self.termination is None else self.termination.final_decision(belief, pose)

    def notes(self) -> Sequence[str]:
        """What the model leaves out or approximates that a reader of its plans should know.

        One sentence each; :func:`beliefplan.plan` copies them to
        :attr:`Plan.notes`, which :meth:`Plan.render` prints under the
        plan's first line and :meth:`Plan.to_dict` writes as ``"notes"``
        (e.g. two-box names the correspondence hypotheses a
        ``max_hypotheses`` cap dropped).  Default: none.
        """
        return ()

    def plot_plan(self, plan: Any, path: str) -> None:
        """Draw ``plan`` to ``path`` (domains override; the default draws the tree)."""
        from .plotting import plot_plan_tree

        plot_plan_tree(plan, path)

    def capability(self, kind: type[C]) -> C | None:
        """The declared capability of type ``kind`` (the first in ``capabilities``), or ``None``.

        How a component asks for an optional capability: the planner for
        :class:`SearchHints`, :func:`beliefplan.simulate` for
        :class:`Simulator`; a capability defined outside the core (a
        decomposed planner's) is asked for the same way.

        Examples
        --------
        >>> import beliefplan
        >>> tiger = beliefplan.make("tiger")
        >>> tiger.capability(beliefplan.Simulator) is not None
        True
        """
        for c in self.capabilities:
            if isinstance(c, kind):
                return c
        return None

    # ------------------------------------------- helpers called by the search
    def outcomes(self, belief: Belief, pose: Pose, action: Action) -> Sequence[Outcome]:
        """Predicted outcomes of ``action`` (the sensor model's)."""
        return self.sensor.outcomes(belief, pose, action)

    def action_cost(self, belief: Belief, pose: Pose, action: Action) -> float:
        """:math:`C_m + C_v` of ``action`` (the cost model's)."""
        return float(self.costs.action_cost(belief, pose, action))

    def decision_cost(self, belief: Belief, pose: Pose, decision: Decision) -> float:
        """Expected cost of a final decision (the cost model's)."""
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

    def value_bounds(self, belief: Belief, pose: Pose, horizon: int) -> tuple[float, float]:
        """Range that contains the optimal cost of any node with ``horizon`` steps left.

        The :class:`SearchHints`' :meth:`~SearchHints.value_bounds` where they
        give one, else the cost model's :meth:`CostModel.value_range`
        (``(-inf, inf)`` when its ranges are not declared).  Used for the
        rigorous bound on what probability pruning can cost, and checked by
        :func:`beliefplan.testing.check_domain`.
        """
        hints = self.capability(SearchHints)
        vb = None if hints is None else hints.value_bounds(belief, pose, horizon)
        return self.costs.value_range(horizon, self.discount) if vb is None else vb

    def __repr__(self) -> str:
        cls = type(self).__name__
        return f"<{cls}>" if self.name == cls else f"<{cls} {self.name!r}>"
