"""Executing a plan in sampled true worlds.

:func:`simulate` is the check that a plan's expected cost is what execution
delivers: it draws true worlds from the initial belief, follows the plan
through its :class:`~beliefplan.plans.executor.Executor` (what a robot runs, the
branch picked by its condition) with measurements produced by the problem's
own generative model (its :class:`~beliefplan.Simulator`), and reports the mean realized cost with a
confidence interval and how often each leaf was reached.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .conditions import Reading
from .errors import InvalidProblem
from .interfaces import Problem, Simulator, Step
from .jsonsafe import jsonable
from .plans.executor import Executor
from .plans.plan import DecisionNode, LeafNode, Plan
from .validation import check_number, check_plan, check_problem, check_seed

__all__ = ["SimulationResult", "simulate", "as_generator", "step_reading", "MAX_EPISODES"]


def as_generator(seed: Any) -> np.random.Generator:
    """Normalize ``seed`` (None, int, SeedSequence or Generator) to a ``Generator`` once."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of :func:`simulate`.

    Attributes
    ----------
    episodes : int
    planned_cost : float
        The plan's expected cost.
    mean_cost : float
        Mean realized (discounted) cost.
    stderr : float
        Standard error of the mean.
    ci95 : tuple of float
        Normal-approximation 95 % interval of the mean.
    leaf_counts : dict
        How often each leaf was reached, keyed by its path
        (``"action:label > ... > decision"``).
    costs : numpy.ndarray
        Every episode's realized cost.
    events : dict
        How often each of the domain's named events (:attr:`Step.events`) happened.
    requested : int
        The episodes asked for; ``episodes`` is fewer when a time budget ran out.
    partial : bool
        Whether the time budget ran out before ``requested`` episodes (the
        statistics are those of the ``episodes`` run).
    """

    episodes: int
    planned_cost: float
    mean_cost: float
    stderr: float
    ci95: tuple[float, float]
    leaf_counts: dict[str, int]
    costs: np.ndarray = field(repr=False)
    events: dict[str, int] = field(default_factory=dict)
    requested: int = 0
    partial: bool = False

    @property
    def z_score(self) -> float:
        """``(mean_cost - planned_cost) / stderr`` (0 when the spread is 0)."""
        if self.stderr == 0:
            return 0.0 if math.isclose(self.mean_cost, self.planned_cost, abs_tol=1e-9) else math.inf
        return (self.mean_cost - self.planned_cost) / self.stderr

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe fields (non-finite numbers by the convention of :mod:`beliefplan.jsonsafe`)."""
        return jsonable({
            "episodes": self.episodes,
            "planned_cost": self.planned_cost,
            "mean_cost": self.mean_cost,
            "stderr": self.stderr,
            "ci95": list(self.ci95),
            "z_score": self.z_score,
            "leaf_counts": dict(self.leaf_counts),
            "events": dict(self.events),
            "requested": self.requested or self.episodes,
            "partial": self.partial,
        })


def step_reading(step: Step) -> Reading:
    """The reading a :class:`~beliefplan.Step` gives the executor: its own, or its label."""
    return step.reading if step.reading is not None else Reading(name=step.label, label=step.label)


def _simulator(problem: Problem) -> Simulator:
    """The problem's declared :class:`~beliefplan.Simulator`, or an error saying it has none."""
    world_model = problem.capability(Simulator)
    if world_model is None:
        raise InvalidProblem(f"{problem.name} cannot be simulated: it declares no Simulator "
                             "(capabilities=[...]); see docs/contract.md")
    return world_model


#: The most episodes one :func:`simulate` call runs (docs/limits.md): their costs are kept
#: (8 bytes each), and at 0.1-1 ms an episode (Tiger at h = 3: 0.45 ms) a million take minutes;
#: beyond that the standard error shrinks too slowly to be worth it (tenfold more episodes make it
#: 3.2 times smaller).
MAX_EPISODES = 1_000_000


def _check_arguments(problem: Problem, plan: Plan, episodes: Any, seed: Any,
                     time_budget: Any) -> float | None:
    """Refuse what :func:`simulate` cannot run; return the time budget's end (``perf_counter``)."""
    check_problem(problem, "simulate")
    check_plan(plan, "simulate")
    check_seed(seed, "simulate")
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise InvalidProblem(f"episodes must be a positive integer, got {episodes!r}")
    if episodes > MAX_EPISODES:
        raise InvalidProblem(f"episodes must be at most {MAX_EPISODES:,}, got {episodes:,} (docs/limits.md; "
                             "give a time budget to run as many as fit in it)")
    if time_budget is None:
        return None
    return time.perf_counter() + check_number("time_budget", time_budget, gt=0.0)


def _episode(world_model: Simulator, run: Executor, g: float, rng: np.random.Generator,
             events: Counter[str]) -> tuple[float, str]:
    """One episode in a world drawn from the start: its discounted cost and its path's text."""
    world = world_model.sample_world(rng)
    run.reset()
    total, disc = 0.0, 1.0
    path: list[str] = []
    while not run.done:
        node = run.node
        assert isinstance(node, DecisionNode)
        st = world_model.step(world, node.belief, node.pose, node.action, rng)
        total += disc * st.cost
        disc *= g
        world = st.world
        events.update(st.events)
        run.observe(step_reading(st))
        path.append(f"{node.action.name}:{run.history[-1].branch.text}")
    leaf = run.node
    assert isinstance(leaf, LeafNode)
    if leaf.decision is not None:
        total += disc * world_model.realized_decision_cost(world, leaf.pose, leaf.decision)
        path.append(leaf.decision.name)
    else:
        path.append(f"<{leaf.reason}>")
    return total, " > ".join(path)


def simulate(
    problem: Problem, plan: Plan, *, episodes: int, seed: Any = None, progress: Any = None,
    time_budget: float | None = None,
) -> SimulationResult:
    """Execute ``plan`` in ``episodes`` true worlds drawn from the initial belief.

    Parameters
    ----------
    problem : Problem
        Must declare a :class:`~beliefplan.Simulator` (its true world).
    plan : Plan
    episodes : int
    seed : int, Generator or None
        Source of all randomness (normalized once to a ``numpy.random.Generator``).
    progress : callable, optional
        Called as ``progress(done, episodes)`` every few episodes.
    time_budget : float, optional
        Seconds: no episode starts after them (at least one is run); the
        result is then ``partial``, with the episodes that were run.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InvalidProblem
        If ``episodes`` is not a whole number in [1, :data:`MAX_EPISODES`], ``time_budget``
        not a number of seconds > 0, or the problem declares no simulator.

    Examples
    --------
    >>> import beliefplan
    >>> prob = beliefplan.make("tiger")
    >>> res = beliefplan.simulate(prob, beliefplan.plan(prob, horizon=3), episodes=2000, seed=1)
    >>> abs(res.z_score) < 4
    True
    """
    end = _check_arguments(problem, plan, episodes, seed, time_budget)
    world_model, rng = _simulator(problem), as_generator(seed)
    costs = np.empty(int(episodes))
    counts: Counter[str] = Counter()
    events: Counter[str] = Counter()
    step_every = max(1, episodes // 20)
    run = Executor(plan)  # the executor a robot would use: branches picked by their conditions
    done = int(episodes)
    for e in range(int(episodes)):
        if end is not None and e > 0 and time.perf_counter() >= end:
            done = e
            break
        costs[e], path = _episode(world_model, run, problem.discount, rng, events)
        counts[path] += 1
        if progress is not None and (e + 1) % step_every == 0:
            progress(e + 1, int(episodes))
    costs = costs[:done]
    mean = float(costs.mean())
    se = float(costs.std(ddof=1) / math.sqrt(done)) if done > 1 else math.inf
    return SimulationResult(
        episodes=done,
        planned_cost=plan.expected_cost,
        mean_cost=mean,
        stderr=se,
        ci95=(mean - 1.96 * se, mean + 1.96 * se),
        leaf_counts=dict(counts.most_common()),
        costs=costs,
        events=dict(sorted(events.items())),
        requested=int(episodes),
        partial=done < episodes,
    )
