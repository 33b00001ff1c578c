"""The exact expected cost of following a fixed plan on a problem.

:func:`evaluate` is eq. 3 with the minimum taken out: at every node the
plan's own action, not the best one, and at every outcome the plan's branch
that covers it.  The problem may differ from the one the plan was made for
(another robot width, another sensor noise, the calibrated instead of the
ideal sensor), so it measures how robust a plan is to model error; on its own
problem it equals :attr:`Plan.expected_cost` (a property test checks this over
random problems and every registered domain).

Outcomes are matched to branches by their conditions
(:meth:`Condition.covers`).  Where one of the problem's outcomes straddles
two branches (a plan that passes from another threshold), the problem is
asked to cut its outcomes at the plan's interval ends
(:meth:`SensorModel.outcomes_cut`); an outcome that no branch covers, or that the
problem cannot cut, stops the evaluation with :class:`~beliefplan.errors.OutsidePlan`
naming it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any

from ..beliefs import PROBABILITY_TOL
from ..conditions import Condition
from ..errors import InvalidProblem, OutsidePlan
from ..interfaces import Action, Belief, Decision, Outcome, Pose, Problem
from ..jsonsafe import jsonable
from .plan import Branch, DecisionNode, LeafNode, Plan, PlanNode

__all__ = ["Evaluation", "evaluate"]

#: Distinct (plan node, belief, pose) triples an evaluation may visit before it stops with an error.
MAX_NODES = 500_000


@dataclass(frozen=True)
class Evaluation:
    """What :func:`evaluate` found.

    Attributes
    ----------
    expected_cost : float
        The exact expected (discounted) cost of following the plan on the problem.
    planned_cost : float
        The plan's own :attr:`Plan.expected_cost` (on the problem it was made for).
    nodes : int
        Distinct (plan node, belief, pose) triples evaluated.
    cut_actions : int
        Nodes whose outcomes had to be cut at the plan's interval ends.
    incomplete_mass : float
        Probability of reaching a leaf that the search pruned or cut off by a
        budget without a decision (valued 0 here: the plan says nothing more).
    unoffered_mass : float
        Probability of making a final decision that the problem does not
        offer at that belief (its :meth:`~beliefplan.Problem.decisions` and
        :meth:`~beliefplan.Problem.final_decision` do not name it: Fig. 2 b
        forbids "pass" while the gap may be too narrow).  The decision is
        still valued by its cost, so a plan that takes forbidden decisions can
        cost less than the problem's own optimum, which keeps the rule.
    seconds : float
    rewards : bool
        The problem states rewards (``expected_reward`` is then ``-expected_cost``).
    problem_name : str
    """

    expected_cost: float
    planned_cost: float
    nodes: int
    cut_actions: int
    incomplete_mass: float
    seconds: float
    unoffered_mass: float = 0.0
    rewards: bool = False
    problem_name: str = ""

    @property
    def expected_reward(self) -> float | None:
        return -self.expected_cost if self.rewards else None

    @property
    def difference(self) -> float:
        """``expected_cost - planned_cost``: what the model change costs (or saves) this plan."""
        return self.expected_cost - self.planned_cost

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe fields."""
        return jsonable({
            "problem": self.problem_name,
            "expected_cost": self.expected_cost,
            "expected_reward": self.expected_reward,
            "planned_cost": self.planned_cost,
            "difference": self.difference,
            "nodes": self.nodes,
            "cut_actions": self.cut_actions,
            "incomplete_mass": self.incomplete_mass,
            "unoffered_mass": self.unoffered_mass,
            "seconds": self.seconds,
        })


def _same_target(a: Any, b: Any) -> bool:
    if a == b:
        return True
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)) and len(a) == len(b):
        return all(_same_target(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)
    return False


def _resolve_action(problem: Problem, belief: Belief, pose: Pose, planned: Action) -> Action:
    """The problem's own action object that the plan's ``planned`` names."""
    available = list(problem.actions(belief, pose))
    for a in available:
        if a.name == planned.name and _same_target(a.target, planned.target):
            return a
    names = [a.name for a in available]
    shown = ", ".join(names[:8]) + (f", ... ({len(names)} in all)" if len(names) > 8 else "")
    raise OutsidePlan(f"the plan's action {planned.name!r} is not available to {problem!r} at pose {pose!r} "
                      f"(available: {shown or 'none'})")


def _decision_cost(problem: Problem, belief: Belief, pose: Pose, planned: Decision) -> tuple[float, bool]:
    """The cost of the plan's final decision, by the problem's own object of that name, and if offered."""
    final = problem.final_decision(belief, pose)
    offered = [*problem.decisions(belief, pose), *([final] if final is not None else [])]
    for d in offered:
        if d.name == planned.name:
            return float(problem.decision_cost(belief, pose, d)), True
    # a decision the problem does not offer here (Fig. 2 b forbids "pass") still has a cost,
    # if the problem knows the decision at all
    try:
        return float(problem.decision_cost(belief, pose, planned)), False
    except Exception as exc:  # noqa: BLE001 - the domain does not know this decision
        names = ", ".join(d.name for d in offered) or "none"
        raise OutsidePlan(f"the plan's decision {planned.name!r} is not one {problem!r} knows at pose "
                          f"{pose!r} (it offers: {names}; its cost model said: {exc!s:.120})") from None


def _cuts(node: DecisionNode) -> dict[Hashable, tuple[float, ...]]:
    cuts: dict[Hashable, set[float]] = {}
    for b in node.branches:
        c = b.when
        if c.variable is not None:
            cuts.setdefault(c.discrete, set()).update(c.cuts)
    return {k: tuple(sorted(v)) for k, v in cuts.items() if v}


def _match(node: DecisionNode, outs: Sequence[Outcome]) -> tuple[list[Branch | None], Outcome | None]:
    """Per outcome its covering branch (``None`` for none); and the first outcome that straddles."""
    found: list[Branch | None] = []
    straddle: Outcome | None = None
    for o in outs:
        cond = o.condition if o.condition is not None else Condition.from_label(o.label)
        hits = [b for b in node.branches if b.when.covers(cond)]
        if len(hits) > 1:
            raise OutsidePlan(f"outcome {o.label!r} ({cond.text()}) of {node.action.name!r} is covered by "
                              f"{len(hits)} branches of the plan ({'; '.join(b.text for b in hits)})")
        found.append(hits[0] if hits else None)
        if not hits and straddle is None and o.probability > 0 and any(
                b.when.overlaps(cond) for b in node.branches):
            straddle = o
    return found, straddle


def _children(problem: Problem, node: DecisionNode, belief: Belief, pose: Pose,
              action: Action) -> tuple[list[tuple[float, PlanNode, Belief, Pose]], bool]:
    """The outcomes of ``action`` on the problem, each with the plan node it leads to; and whether cut."""
    outs = list(problem.outcomes(belief, pose, action))
    total = sum(float(o.probability) for o in outs)
    if not abs(total - 1.0) <= PROBABILITY_TOL:
        raise InvalidProblem(f"{problem!r}: the outcomes of {action.name!r} at pose {pose!r} have "
                             f"probabilities summing to {total!r}, expected 1")
    found, straddle = _match(node, outs)
    cut = False
    if straddle is not None:
        cut_outs = problem.sensor.outcomes_cut(belief, pose, action, _cuts(node))
        if cut_outs is None:
            cond = straddle.condition or Condition.from_label(straddle.label)
            raise OutsidePlan(
                f"outcome {straddle.label!r} ({cond.text()}) of {action.name!r} at pose {pose!r} straddles "
                f"branches of the plan ({'; '.join(b.text for b in node.branches)}), and {problem!r} cannot "
                "cut its outcomes there (SensorModel.outcomes_cut returned None)")
        outs, cut = list(cut_outs), True
        found, _ = _match(node, outs)
    out = []
    for o, b in zip(outs, found):
        if o.probability <= 0.0:
            continue
        if b is None:
            cond = o.condition if o.condition is not None else Condition.from_label(o.label)
            raise OutsidePlan(
                f"outcome {o.label!r} ({cond.text()}) of {action.name!r} at pose {pose!r} "
                f"(probability {o.probability:.4g}) is covered by no branch of the plan "
                f"({'; '.join(b.text for b in node.branches)})")
        out.append((float(o.probability), b.node, o.belief, o.pose))
    return out, cut


def evaluate(problem: Problem, plan: Plan, *, belief: Belief | None = None, pose: Pose = None,
             max_nodes: int = MAX_NODES, episodes: int = 1000, seed: Any = None) -> Evaluation:
    """The exact expected cost of following ``plan`` on ``problem`` (eq. 3 without the minimum).

    Parameters
    ----------
    problem : Problem
        Where the plan is run; it may differ from the problem the plan was made for.
    plan : Plan
        Any plan: as searched, compressed, a policy graph, or read from JSON
        (:func:`beliefplan.load_plan`).
    belief, pose : optional
        Where the run starts (default: the problem's initial belief and pose).
    max_nodes : int
        Stop with an error after this many distinct (plan node, belief, pose) triples.
    episodes, seed : optional
        For an alpha-vector plan (``plan(..., horizon=None)``), which is valued by
        simulation: :func:`~beliefplan.plans.alpha.evaluate_alpha` (its value with a
        95 % confidence interval).

    Returns
    -------
    Evaluation

    Raises
    ------
    OutsidePlan
        An outcome of the problem is covered by no branch of the plan (or
        straddles branches and the problem cannot cut it), or the plan's
        action is not available to the problem.

    Examples
    --------
    >>> import beliefplan
    >>> tiger = beliefplan.make("tiger")
    >>> p = beliefplan.plan(tiger, horizon=4)
    >>> abs(beliefplan.evaluate(tiger, p).expected_cost - p.expected_cost) < 1e-9
    True
    """
    from ..validation import check_plan, check_problem
    from .alpha import AlphaPlan, evaluate_alpha

    check_problem(problem, "evaluate")
    if isinstance(plan, AlphaPlan):  # an infinite-horizon policy: valued by simulation
        return evaluate_alpha(problem, plan, episodes=episodes, seed=seed)
    check_plan(plan, "evaluate")
    t0 = time.perf_counter()
    b0 = problem.initial_belief if belief is None else belief
    x0 = problem.initial_pose if pose is None else pose
    memo, cut_actions = _walk(problem, plan.root, b0, x0, max_nodes)
    cost, incomplete, unoffered = memo[(id(plan.root), b0, x0)]
    return Evaluation(
        expected_cost=cost,
        planned_cost=plan.expected_cost,
        nodes=len(memo),
        cut_actions=cut_actions,
        incomplete_mass=incomplete,
        unoffered_mass=unoffered,
        seconds=time.perf_counter() - t0,
        rewards=problem.rewards,
        problem_name=problem.name,
    )


#: Per (plan node, belief, pose): (expected cost, probability of reaching an incomplete leaf,
#: probability of making a decision the problem does not offer there).
_Memo = dict[tuple[int, Belief, Any], tuple[float, float, float]]


def _walk(problem: Problem, root: PlanNode, b0: Belief, x0: Pose, max_nodes: int) -> tuple[_Memo, int]:
    """Every (plan node, belief, pose) below ``root`` valued bottom-up, and the actions cut.

    An explicit stack, as plans may be thousands of levels deep; a frame is
    ``[node, belief, pose, key, children (None before expansion), next child, cost sum,
    action cost, incomplete mass sum, unoffered mass sum]``.
    """
    g = problem.discount
    memo: _Memo = {}
    cut_actions = 0
    stack: list[list[Any]] = [[root, b0, x0, (id(root), b0, x0), None, 0, 0.0, 0.0, 0.0, 0.0]]
    while stack:
        f = stack[-1]
        node, b, x, key, kids = f[0], f[1], f[2], f[3], f[4]
        if kids is None:
            if key in memo:
                stack.pop()
                continue
            if len(memo) >= max_nodes:
                raise InvalidProblem(f"evaluating the plan visited more than {max_nodes} distinct "
                                     "(node, belief, pose) triples (max_nodes)")
            if isinstance(node, LeafNode):
                memo[key] = _leaf_value(problem, node, b, x)
                stack.pop()
                continue
            assert isinstance(node, DecisionNode)
            a = _resolve_action(problem, b, x, node.action)
            f[7] = float(problem.action_cost(b, x, a))
            f[4], cut = _children(problem, node, b, x, a)
            cut_actions += cut
            continue
        while f[5] < len(kids):
            p, child, cb, cx = kids[f[5]]
            ck = (id(child), cb, cx)
            v = memo.get(ck)
            if v is None:
                stack.append([child, cb, cx, ck, None, 0, 0.0, 0.0, 0.0, 0.0])
                break
            f[6] += p * v[0]
            f[8] += p * v[1]
            f[9] += p * v[2]
            f[5] += 1
        else:
            memo[key] = (f[7] + g * f[6], f[8], f[9])
            stack.pop()
    return memo, cut_actions


def _leaf_value(problem: Problem, node: LeafNode, b: Belief, x: Pose) -> tuple[float, float, float]:
    """A leaf's (cost, incomplete mass, unoffered mass): its decision's cost where it has one."""
    if node.decision is None:
        return (0.0, 1.0 if node.reason in ("pruned", "budget") else 0.0, 0.0)
    c, offered = _decision_cost(problem, b, x, node.decision)
    return (c, 0.0, 0.0 if offered else 1.0)
