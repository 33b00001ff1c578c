"""Conformance checks for domains, in the spirit of scikit-learn's ``check_estimator``.

:func:`check_domain` runs named checks through the same hooks the planner and
the simulator call, and returns a :class:`ConformanceReport` saying which
passed, which failed and why, and which were skipped and why:

``belief``
    The initial belief is a :class:`~beliefplan.Belief`, it and the pose are
    hashable, the discount is in (0, 1].
``outcomes``
    Over a few levels of the tree: every action has outcomes whose
    probabilities are finite, non-negative and sum to one, with distinct
    string labels and :class:`~beliefplan.Belief` posteriors, and conditions
    (:class:`~beliefplan.Condition`) no two of which overlap, so that a real
    measurement selects one outcome; for the core's
    belief types the posteriors average back to the prior
    (:meth:`~beliefplan.SensorModel.predicted_belief`; Bayes' rule, eq. 1-2):
    exactly for discrete and grid beliefs, to a tenth of a prior standard
    deviation in the mean for Gaussians, whose binned posteriors keep either
    the mean or a threshold probability.
``costs``
    Action and decision costs are finite and inside the declared
    ``action_cost_range`` / ``decision_cost_range``; decisions that exist have
    a ``decision_cost``.
``plan``
    A plan can be made; its cost lies in :meth:`~beliefplan.Problem.value_bounds`;
    following it (compressed) on the problem (:func:`beliefplan.evaluate`)
    costs what the search said.
``simulation``
    The plan against execution: over ``episodes`` episodes of the domain's
    generative model (its :class:`~beliefplan.Simulator`), run through the
    plan's executor as a robot would run it, the mean realized
    cost lies within ``z_max`` (4) standard errors of the planned expected
    cost.  This is the check that catches a wrong model: a sensor whose
    predicted outcomes are not what the domain's own simulation produces,
    or a discretization whose binned plan misstates its cost.  Skipped, and
    reported as skipped, when the domain declares no simulator.

Exceptions that a domain's hooks raise are caught and reported as failures
of the check that called them, never escaping raw.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .beliefs import DiscreteBelief, GaussianBelief, GridBelief
from .errors import BeliefPlanError
from .interfaces import Action, Belief, Decision, Outcome, Pose, Problem, SearchHints, Simulator
from .planner import plan as run_plan
from .plans.plan import Plan
from .registry import make
from .simulate import simulate

__all__ = ["CheckResult", "ConformanceError", "ConformanceReport", "check_domain", "CHECKS"]

#: The checks :func:`check_domain` runs, in order.
CHECKS = ("belief", "outcomes", "costs", "plan", "simulation")
_MAX_MESSAGES = 20


@dataclass
class CheckResult:
    """One named check: ``status`` is ``"pass"``, ``"fail"`` or ``"skip"``; ``details`` say why."""

    name: str
    status: str = "pass"
    details: list[str] = field(default_factory=list)

    def fail(self, message: str) -> None:
        self.status = "fail"
        if len(self.details) < _MAX_MESSAGES:
            self.details.append(message)

    def skip(self, reason: str) -> None:
        if self.status != "fail":
            self.status = "skip"
            self.details.append(reason)

    def __str__(self) -> str:
        head = f"{self.status.upper():4}  {self.name}"
        return head + "".join(f"\n      {d}" for d in self.details)


@dataclass
class ConformanceReport:
    """What :func:`check_domain` found: one :class:`CheckResult` per check, in :data:`CHECKS` order."""

    problem: str
    results: list[CheckResult]
    #: Figures of the simulation check (planned and simulated cost, standard error, z).
    simulation: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """No check failed (skipped checks are listed in :attr:`skipped`)."""
        return not self.failures

    @property
    def failures(self) -> list[CheckResult]:
        return [r for r in self.results if r.status == "fail"]

    @property
    def skipped(self) -> list[CheckResult]:
        return [r for r in self.results if r.status == "skip"]

    def __getitem__(self, name: str) -> CheckResult:
        for r in self.results:
            if r.name == name:
                return r
        raise KeyError(f"no check named {name!r}; the checks are {list(CHECKS)}")

    def __str__(self) -> str:
        verdict = "passes" if self.passed else "fails"
        return f"{self.problem} {verdict} the conformance checks:\n" + "\n".join(map(str, self.results))


class ConformanceError(BeliefPlanError, AssertionError):
    """A domain breaks the contract of the interfaces; the message names the failed checks and why."""

    def __init__(self, report: ConformanceReport) -> None:
        super().__init__(str(report))
        self.report = report


def _describe(problem: Problem) -> str:
    return problem.name or type(problem).__name__


def _guard(result: CheckResult, what: str, call: Callable[[], Any]) -> Any:
    """``call()``, with any exception from domain code recorded as a failure of ``result``."""
    try:
        return call()
    except NotImplementedError as exc:
        result.fail(f"{what} raised NotImplementedError: {exc}")
    except Exception as exc:  # a domain's bug, reported rather than raised
        result.fail(f"{what} raised {type(exc).__name__}: {exc}")
    return None


# ------------------------------------------------------------------ belief
def _check_belief(problem: Problem, result: CheckResult) -> bool:
    b0, x0 = problem.initial_belief, problem.initial_pose
    if not isinstance(b0, Belief):
        result.fail(f"initial_belief must be a Belief, got {type(b0).__name__}")
        return False
    try:
        hash(b0)
        hash(x0)
    except TypeError as exc:
        result.fail(f"initial belief and pose must be hashable: {exc}")
    key = _guard(result, "belief.key", lambda: b0.key)
    if key is not None and (not isinstance(key, Hashable) or b0 != b0):
        result.fail("belief.key must be hashable and a belief equal to itself")
    if not 0.0 < problem.discount <= 1.0:
        result.fail(f"discount must be in (0, 1], got {problem.discount!r}")
    return result.status != "fail"


# ----------------------------------------------------- outcomes and costs
def _prior_average(prior: Belief, outs: list[Outcome]) -> str | None:
    """Why the posteriors do not average back to the prior, or ``None`` (also when the type is unknown)."""
    probs = np.array([o.probability for o in outs], dtype=float)
    posts: list[Any] = [o.belief for o in outs]
    if isinstance(prior, (DiscreteBelief, GridBelief)) and all(type(p) is type(prior) for p in posts):
        if any(p.probs.shape != prior.probs.shape for p in posts):
            return "posteriors differ in shape from the prior"
        avg = np.tensordot(probs, np.array([p.probs for p in posts]), axes=1)
        err = float(np.abs(avg - prior.probs).max())
        if err <= 1e-6:
            return None
        return (f"the posteriors average to {avg.ravel()[:6].round(6).tolist()}, not the prior "
                f"{prior.probs.ravel()[:6].round(6).tolist()} (max error {err:.3g})")
    if isinstance(prior, GaussianBelief) and all(isinstance(p, GaussianBelief) for p in posts):
        avg = probs @ np.array([p.mean for p in posts])
        d = avg - prior.mean
        shift = float(np.sqrt(d @ np.linalg.solve(prior.cov, d)))
        if shift > 0.1:
            return (f"the posterior means average to {avg.round(6).tolist()}, {shift:.3g} prior standard "
                    f"deviations from the prior mean {prior.mean.round(6).tolist()}")
    return None


@dataclass
class _NodeChecker:
    """Walks the most probable branch of the tree, checking outcomes and costs at each node."""

    problem: Problem
    outcomes: CheckResult
    costs: CheckResult
    depth: int
    max_actions: int
    tol: float

    def cost(self, where: str, what: str, call: Callable[[], float], range_name: str, rng: Any) -> None:
        c = _guard(self.costs, f"{where}: {what}", call)
        if c is None:
            return
        if not math.isfinite(c):
            self.costs.fail(f"{where}: {what} is not finite: {c!r}")
        elif rng is not None and not rng[0] - self.tol <= c <= rng[1] + self.tol:
            self.costs.fail(f"{where}: {what} = {c} outside {range_name} {rng}")

    def decisions(self, where: str, b: Belief, x: Pose) -> tuple[list[Decision], Decision | None]:
        p = self.problem
        decisions = list(_guard(self.outcomes, f"{where}: decisions()", lambda: p.decisions(b, x)) or ())
        for d in decisions:
            if not isinstance(d, Decision):
                self.outcomes.fail(f"{where}: decisions() must yield Decision, got {d!r}")
                continue
            self.cost(where, f"decision_cost({d.name})", functools.partial(p.decision_cost, b, x, d),
                      "decision_cost_range", p.costs.decision_cost_range)
        final = _guard(self.outcomes, f"{where}: final_decision()", lambda: p.final_decision(b, x))
        if final is not None and not isinstance(final, Decision):
            self.outcomes.fail(f"{where}: final_decision must return a Decision or None, got {final!r}")
            final = None
        return decisions, final

    def action(self, where: str, b: Belief, x: Pose, a: Any) -> list[Outcome] | None:
        p = self.problem
        if not isinstance(a, Action) or isinstance(a, Decision):
            self.outcomes.fail(f"{where}: actions() must yield non-terminal Actions, got {a!r}")
            return None
        self.cost(where, f"action_cost({a.name})", lambda: p.action_cost(b, x, a),
                  "action_cost_range", p.costs.action_cost_range)
        outs = _guard(self.outcomes, f"{where}: outcomes of {a.name}", lambda: list(p.outcomes(b, x, a)))
        if outs is None:
            return None
        if not outs:
            self.outcomes.fail(f"{where}: {a.name} has no outcomes")
            return None
        if not all(isinstance(o, Outcome) for o in outs):
            self.outcomes.fail(f"{where}: outcomes of {a.name} must be Outcome tuples")
            return None
        probs = np.array([o.probability for o in outs], dtype=float)
        if np.any(~np.isfinite(probs)) or np.any(probs < 0) or abs(probs.sum() - 1) > self.tol:
            self.outcomes.fail(f"{where}: outcome probabilities of {a.name} must be >= 0 and sum to 1, "
                               f"got sum {probs.sum()!r}")
        labels = [o.label for o in outs]
        if not all(isinstance(lbl, str) for lbl in labels) or len(set(labels)) != len(labels):
            self.outcomes.fail(f"{where}: outcome labels of {a.name} must be distinct strings, got {labels}")
        if not all(isinstance(o.belief, Belief) for o in outs):
            self.outcomes.fail(f"{where}: a posterior of {a.name} is not a Belief")
            return None
        why = _conditions_problem(outs)
        if why is not None:
            self.outcomes.fail(f"{where}: {a.name}: {why}")
        prior = _guard(self.outcomes, f"{where}: predicted_belief({a.name})",
                       lambda: p.sensor.predicted_belief(b, x, a))
        why = None if prior is None else _prior_average(prior, outs)
        if why is not None:
            self.outcomes.fail(f"{where}: {a.name}: {why}")
        return outs

    def node(self, b: Belief, x: Pose, level: int) -> None:
        where = f"at depth {self.depth - level}"
        p = self.problem
        decisions, final = self.decisions(where, b, x)
        actions = list(_guard(self.outcomes, f"{where}: actions()", lambda: p.actions(b, x)) or ())
        if not actions and not decisions and final is None:
            self.outcomes.fail(f"{where}: no action, no decision and no final decision")
        if final is not None or level == 0:
            return
        step = max(1, len(actions) // self.max_actions)
        for a in actions[::step][: self.max_actions]:
            outs = self.action(where, b, x, a)
            if outs:  # explore the most probable outcome further
                top = outs[int(np.argmax([o.probability for o in outs]))]
                self.node(top.belief, top.pose, level - 1)


def _conditions_problem(outs: list[Outcome]) -> str | None:
    """Why an executor could not tell the outcomes apart by their conditions (``None``: it can)."""
    from .conditions import Condition

    conds = []
    for o in outs:
        c = o.condition
        if c is not None and not isinstance(c, Condition):
            return f"outcome {o.label!r} has condition {c!r}, expected a beliefplan.Condition or None"
        conds.append(c if c is not None else Condition.from_label(o.label))
    for i, c in enumerate(conds):
        for j in range(i):
            if c.overlaps(conds[j]) or conds[j].overlaps(c):
                return (f"the conditions of outcomes {outs[j].label!r} ({conds[j].text()}) and "
                        f"{outs[i].label!r} ({c.text()}) overlap, so a measurement could select both")
    return None


def _check_graph(problem: Problem, result: CheckResult) -> None:
    hints = problem.capability(SearchHints)
    if hints is None:
        return
    graph = _guard(result, "viewpoint_graph()", hints.viewpoint_graph)
    if graph is not None:
        stray = [n for n in graph.nodes if not isinstance(n, Action)]
        if stray:
            result.fail(f"viewpoint_graph nodes must be Actions, got {stray[0]!r}")


# -------------------------------------------------------------------- plan
def _check_plan(problem: Problem, result: CheckResult, horizon: int, tol: float) -> Plan | None:
    b0, x0 = problem.initial_belief, problem.initial_pose
    bounds = None
    for h in range(horizon + 1):
        bounds = _guard(result, f"value_bounds(h={h})", functools.partial(problem.value_bounds, b0, x0, h))
        if bounds is not None and bounds[0] > bounds[1]:
            result.fail(f"value_bounds at horizon {h} is empty: {bounds}")
    made = _guard(result, f"plan(horizon={horizon})", lambda: run_plan(problem, horizon=horizon))
    if made is None:
        return None
    lo, hi = bounds if bounds is not None else (-math.inf, math.inf)  # those of h = horizon
    if not math.isfinite(made.expected_cost):
        result.fail(f"the planned cost is not finite: {made.expected_cost!r}")
    elif not lo - tol <= made.expected_cost <= hi + tol:
        result.fail(f"planned cost {made.expected_cost} outside value_bounds ({lo}, {hi})")
    from .plans.evaluation import evaluate

    # following the plan on its own problem must cost what the search said (the outcomes are a
    # function of belief, pose and action, and the branches' conditions find them again)
    ev = _guard(result, "evaluate(problem, plan.compress())", lambda: evaluate(problem, made.compress()))
    scale = max(1.0, abs(made.expected_cost))
    if ev is not None and not abs(ev.expected_cost - made.expected_cost) <= tol * scale:
        result.fail(f"following the compressed plan costs {ev.expected_cost!r}, the search said "
                    f"{made.expected_cost!r}: outcomes differ between calls, or their conditions do not "
                    "find the plan's branches again")
    return made


# -------------------------------------------------------------- simulation
def _check_simulation(
    problem: Problem, made: Plan | None, result: CheckResult, *, episodes: int, seed: Any, z_max: float,
    figures: dict[str, float],
) -> None:
    if made is None:
        result.skip("no plan to simulate (the plan check failed)")
        return
    if episodes <= 0:
        result.skip("episodes=0: plan against simulation not checked")
        return
    if problem.capability(Simulator) is None:
        result.skip("no simulation hooks (the problem declares no Simulator): the model is not checked "
                    "against execution")
        return
    res = _guard(result, "simulate", lambda: simulate(problem, made, episodes=episodes, seed=seed))
    if res is None:
        return
    # the plan's own error bound, and round-off for a domain whose cost never varies
    slack = (made.bound if math.isfinite(made.bound) else math.inf) + 1e-9 * (1.0 + abs(made.expected_cost))
    gap = abs(res.mean_cost - made.expected_cost)
    allowed = z_max * res.stderr + slack
    figures.update(planned=made.expected_cost, simulated=res.mean_cost, stderr=res.stderr,
                   z=res.z_score, episodes=float(episodes))
    if not gap <= allowed:
        result.fail(
            f"plan against simulation: the plan expects {made.expected_cost:.6g} but {episodes} simulated "
            f"episodes cost {res.mean_cost:.6g} +- {res.stderr:.3g} (z = {res.z_score:.2f}, allowed "
            f"{z_max:g} standard errors): the sensor model's predicted outcomes are not what the domain's "
            f"simulation produces, or its discretization misstates the plan's cost"
        )


def check_domain(
    problem: Problem | str,
    *,
    depth: int = 2,
    max_actions: int = 6,
    horizon: int = 2,
    episodes: int = 2000,
    seed: Any = 0,
    z_max: float = 4.0,
    tol: float = 1e-6,
    raise_on_failure: bool = True,
) -> ConformanceReport:
    """Run the conformance checks (:data:`CHECKS`) on ``problem`` or the registered domain of that name.

    Parameters
    ----------
    problem : Problem or str
    depth : int
        How many steps of outcomes the ``outcomes`` and ``costs`` checks explore.
    max_actions : int
        Actions tried per node (spread over the action list).
    horizon : int
        Horizon of the plan that the ``plan`` and ``simulation`` checks make.
    episodes : int
        Episodes of the ``simulation`` check (0 skips it).  Its power grows
        with the square root: a model error of ``e`` in expected cost is
        found when ``e`` is several times ``sd / sqrt(episodes)``.
    seed : int, optional
        Seed of the simulation.
    z_max : float
        Standard errors allowed between the simulated and the planned cost
        (plus ``plan.bound`` when the plan is not exact).
    tol : float
        Tolerance on probability sums and declared cost ranges.
    raise_on_failure : bool
        Raise :class:`ConformanceError` when a check fails (default);
        otherwise only return the report.

    Returns
    -------
    ConformanceReport
        Every check with ``pass``, ``fail`` or ``skip`` and its reasons.

    Raises
    ------
    ConformanceError
        If a check fails and ``raise_on_failure``; its message is the report.

    Examples
    --------
    >>> report = check_domain("tiger", horizon=2, episodes=500)
    >>> report.passed, [r.status for r in report.results]
    (True, ['pass', 'pass', 'pass', 'pass', 'pass'])
    """
    if isinstance(problem, str):
        problem = make(problem)
    results = {name: CheckResult(name) for name in CHECKS}
    report = ConformanceReport(_describe(problem), list(results.values()))
    if _check_belief(problem, results["belief"]):
        nodes = _NodeChecker(problem, results["outcomes"], results["costs"], depth, max_actions, tol)
        nodes.node(problem.initial_belief, problem.initial_pose, depth)
        _check_graph(problem, results["outcomes"])
        made = _check_plan(problem, results["plan"], horizon, tol)
        _check_simulation(problem, made, results["simulation"], episodes=episodes, seed=seed, z_max=z_max,
                          figures=report.simulation)
    else:
        for name in CHECKS[1:]:
            results[name].skip("not run: the belief check failed")
    if raise_on_failure and not report.passed:
        raise ConformanceError(report)
    return report
