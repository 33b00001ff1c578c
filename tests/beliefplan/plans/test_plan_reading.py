"""Readable plans: compression, policy graphs, exact evaluation, the executor, JSON round trips.

The claims of :mod:`beliefplan.plans.compress`, :mod:`beliefplan.plans.policy_graph` and
:mod:`beliefplan.plans.evaluation` are checked against independent computations:
eq. 3 recomputed node by node, every root-to-leaf history replayed through
the executor of the compressed plan, and a one-look threshold problem whose
expected cost under a fixed plan is an integral done by quadrature.
"""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type,call-overload"
from __future__ import annotations

import json
import math
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, stats
from strategies import pomdp_specs, viewpoint_specs

import beliefplan
from beliefplan import (
    Action,
    Condition,
    CostModel,
    Decision,
    GaussianBelief,
    Outcome,
    Problem,
    Reading,
    SensorModel,
)
from beliefplan.beliefs import discretize_fused_mean, fused_mean_cells
from beliefplan.errors import OutsidePlan
from beliefplan.jsonsafe import dumps
from beliefplan.plans import DecisionNode, LeafNode
from beliefplan.plans.io import plan_from_dict
from beliefplan.registry import domain_names

# ---------------------------------------------------------------- helpers


def consistent(plan: beliefplan.Plan, tol: float = 1e-9) -> None:
    """Every decision node's expected cost is eq. 3 of its children; probabilities sum to one."""
    g = plan.discount
    for n in plan.nodes():
        if isinstance(n, DecisionNode):
            total = sum(b.probability for b in n.branches)
            assert total == pytest.approx(1.0, abs=1e-9)
            value = n.action_cost + g * sum(b.probability * b.node.expected_cost for b in n.branches)
            assert value == pytest.approx(n.expected_cost, rel=tol, abs=tol)


def reading_inside(c: Condition) -> Reading:
    """A reading that the condition ``c`` holds for (a point inside its first interval)."""
    name = c.hypothesis if c.hypothesis is not None else (c.observation[0] if c.observation else None)
    lo, hi = c.intervals[0]
    if c.variable is None or (math.isinf(lo) and math.isinf(hi)):
        value = 0.0 if c.variable is not None else None
    elif math.isinf(lo):
        value = hi - 1.0
    elif math.isinf(hi):
        value = lo + 1.0
    else:
        value = (lo + hi) / 2
    return Reading(name=name, value=value)


def histories(plan: beliefplan.Plan, limit: int = 3000) -> list[tuple[list[Reading], Any]]:
    """Every root-to-leaf path as the readings that select it, and its final decision."""
    out: list[tuple[list[Reading], Any]] = []
    stack: list[tuple[Any, list[Reading]]] = [(plan.root, [])]
    while stack and len(out) < limit:
        n, rs = stack.pop()
        if isinstance(n, LeafNode):
            out.append((rs, None if n.decision is None else n.decision.name))
            continue
        for b in n.branches:
            stack.append((b.node, [*rs, reading_inside(b.when)]))
    return out


def check_readable(problem: Problem, plan: beliefplan.Plan) -> None:
    """Compression, the policy graph and a JSON round trip keep the cost and the policy."""
    c = plan.compress()
    assert c.expected_cost == plan.expected_cost
    assert c.root.expected_cost == pytest.approx(plan.root.expected_cost, rel=1e-12, abs=1e-12)
    consistent(c)
    graph = plan.policy_graph()
    assert graph.graph_nodes <= sum(1 for _ in c.nodes())
    assert graph.tree_nodes == plan.tree_size() >= graph.graph_nodes
    cost = plan.expected_cost
    for version in (plan, c, graph, plan_from_dict(json.loads(dumps(graph.to_dict())))):
        ev = beliefplan.evaluate(problem, version)
        assert ev.expected_cost == pytest.approx(cost, rel=1e-9, abs=1e-9)
    # the policy is unchanged: every history of the searched plan ends in the same decision
    for rs, decision in histories(plan):
        for version in (c, graph):
            ex = version.executor()
            for r in rs:
                ex.observe(r)
            assert ex.done
            assert (None if ex.action is None else ex.action.name) == decision


# ------------------------------------------------------ random problems


@settings(deadline=None)
@given(pomdp_specs(), st.integers(0, 4))
def test_random_pomdps_compress_share_and_evaluate_to_the_plans_cost(spec, horizon):
    problem = spec.build()
    check_readable(problem, beliefplan.plan(problem, horizon=horizon))


@settings(deadline=None)
@given(viewpoint_specs(), st.integers(0, 3))
def test_random_viewpoint_problems_compress_share_and_evaluate_to_the_plans_cost(spec, horizon):
    problem = spec.build()
    check_readable(problem, beliefplan.plan(problem, horizon=horizon, hill_climb=False))


# ----------------------------------------- a continuous threshold problem


class _Look(SensorModel):
    def __init__(self, p: ThresholdProblem) -> None:
        self.p = p

    def outcomes(self, belief: Any, pose: Hashable, action: Action) -> Sequence[Outcome]:
        return self.p.bins(belief, action, None)

    def outcomes_cut(self, belief: Any, pose: Hashable, action: Action,
                     cuts: dict[Any, tuple[float, ...]]) -> Sequence[Outcome] | None:
        return self.p.bins(belief, action, cuts.get(Condition.interval("y").discrete, ()))


class _Costs(CostModel):
    def __init__(self, p: ThresholdProblem) -> None:
        self.p = p
        self.action_cost_range = (min(p.look_costs), max(p.look_costs))
        self.decision_cost_range = (min(p.detour, p.pass_cost), p.pass_cost + p.crash)

    def action_cost(self, belief: Any, pose: Hashable, action: Action) -> float:
        return self.p.look_costs[action.target]

    def decision_cost(self, belief: Any, pose: Hashable, decision: Decision) -> float:
        p = self.p
        if decision.name == "detour":
            return p.detour
        sd = math.sqrt(float(belief.cov[0, 0]))
        return p.pass_cost + p.crash * float(stats.norm.cdf((p.width - float(belief.mean[0])) / sd))


class ThresholdProblem(Problem):
    """A gap y ~ N(mean, sd^2); looks of noise sd_k in equal-probability bins; pass (risk) or detour.

    The bins keep P(y >= width) exact (discretize_fused_mean); outcome k's
    condition is its interval of the fused mean ``y``.
    """

    def __init__(self, *, mean: float, sd: float, noises: Sequence[float], look_costs: Sequence[float],
                 width: float, bins: int, pass_cost: float = 1.0, detour: float = 4.0,
                 crash: float = 30.0) -> None:
        self.noises, self.look_costs = list(noises), list(look_costs)
        self.width, self.n = width, bins
        self.pass_cost, self.detour, self.crash = pass_cost, detour, crash
        super().__init__(initial_belief=GaussianBelief([mean], [[sd * sd]]), sensor=_Look(self),
                         costs=_Costs(self), name="threshold")

    def actions(self, belief: Any, pose: Hashable) -> Sequence[Action]:
        return [Action(f"look{k}", k) for k in range(len(self.noises))]

    def decisions(self, belief: Any, pose: Hashable) -> Sequence[Decision]:
        return [Decision("pass"), Decision("detour")]

    def _posterior_sd(self, belief: Any, k: int) -> tuple[float, float, float]:
        mu, v0 = float(belief.mean[0]), float(belief.cov[0, 0])
        r = self.noises[k] ** 2
        return mu, math.sqrt(v0), math.sqrt(v0 * r / (v0 + r))

    def bins(self, belief: Any, action: Action, cuts: Sequence[float] | None) -> list[Outcome]:
        mu, s0, s1 = self._posterior_sd(belief, action.target)
        if cuts is None:
            probs, reps, edges = discretize_fused_mean(mu, s0, s1, self.n, threshold=self.width)
        else:
            _, _, own = discretize_fused_mean(mu, s0, s1, self.n, threshold=self.width)
            edges = np.unique(np.concatenate([own, np.asarray(cuts, dtype=float)]))
            probs, reps = fused_mean_cells(mu, s0, s1, edges, threshold=self.width)
        ends = [-math.inf, *np.asarray(edges).tolist(), math.inf]
        return [Outcome(float(p), GaussianBelief([float(m)], [[s1 * s1]]), None, f"y~{m:.4f}",
                        Condition.interval("y", ends[i], ends[i + 1], unit="m"))
                for i, (p, m) in enumerate(zip(probs, reps)) if p > 0]


@st.composite
def threshold_problems(draw: Any, **fixed: Any) -> dict[str, Any]:
    k = draw(st.integers(1, 2))
    kw = dict(
        mean=draw(st.floats(0.5, 0.8)), sd=draw(st.floats(0.01, 0.1)),
        noises=draw(st.lists(st.floats(0.005, 0.2), min_size=k, max_size=k)),
        look_costs=draw(st.lists(st.floats(0.05, 1.0), min_size=k, max_size=k)),
        width=draw(st.floats(0.5, 0.8)), bins=draw(st.integers(2, 8)),
    )
    kw.update(fixed)
    return kw


@settings(deadline=None)  # the profile's examples: 25 by default, 200 in CI
@given(threshold_problems(), st.integers(0, 2))
def test_threshold_problems_compress_share_and_evaluate_to_the_plans_cost(kw, horizon):
    problem = ThresholdProblem(**kw)
    plan = beliefplan.plan(problem, horizon=horizon)
    check_readable(problem, plan)
    # one look: the merged plan has at most one pass and one detour branch
    c = plan.compress()
    if isinstance(c.root, DecisionNode) and all(isinstance(b.node, LeafNode) for b in c.root.branches):
        assert len(c.root.branches) <= 2


def one_look_cost(plan: beliefplan.Plan, problem: ThresholdProblem) -> float:
    """Expected cost of a one-look plan on ``problem`` by quadrature over the fused mean (independent)."""
    root = plan.root
    assert isinstance(root, DecisionNode)
    k = root.action.target
    mu, s0, s1 = problem._posterior_sd(problem.initial_belief, k)
    spread = math.sqrt(s0 * s0 - s1 * s1)

    def cost_after(m: float, where: float) -> float:  # the branch that holds `where`, valued at m
        b = next(b for b in root.branches if b.when.contains_value(where))
        assert isinstance(b.node, LeafNode) and b.node.decision is not None
        if b.node.decision.name == "detour":
            return problem.detour
        return problem.pass_cost + problem.crash * float(stats.norm.cdf((problem.width - m) / s1))

    cuts = sorted({x for b in root.branches for x in b.when.cuts})
    pieces = [-math.inf, *cuts, math.inf]
    total = 0.0
    for lo, hi in zip(pieces, pieces[1:]):
        mid = (lo + hi) / 2 if math.isfinite(lo) and math.isfinite(hi) else (
            hi - 1 if math.isfinite(hi) else lo + 1 if math.isfinite(lo) else mu)
        def f(m: float, mid: float = mid) -> float:
            return float(stats.norm.pdf(m, mu, spread)) * cost_after(m, mid)

        total += integrate.quad(f, lo, hi, epsabs=1e-12, epsrel=1e-11, limit=200)[0]
    return problem.look_costs[k] + total


@settings(deadline=None)  # the profile's examples: 25 by default, 200 in CI
@given(threshold_problems(bins=6), st.floats(-0.05, 0.05), st.floats(0.5, 2.0))
def test_a_plan_evaluated_for_another_width_and_noise_equals_the_integral(kw, shift, noise_factor):
    made = ThresholdProblem(**{**kw, "look_costs": [0.01] * len(kw["noises"])})
    plan = beliefplan.plan(made, horizon=1).compress()
    if not isinstance(plan.root, DecisionNode):
        return
    other = ThresholdProblem(**{**kw, "look_costs": [0.01] * len(kw["noises"]), "width": kw["width"] + shift,
                                "noises": [x * noise_factor for x in kw["noises"]]})
    ev = beliefplan.evaluate(other, plan)
    assert ev.expected_cost == pytest.approx(one_look_cost(plan, other), rel=1e-7, abs=1e-8)
    # where the problem's own bins hold the plan's cuts (only the width moved), the plan is one of
    # the plans the search ranked, so it is never better than the problem's own optimum; with other
    # cuts it may be (the own optimum decides per own bin only), which is why this is conditional
    if ev.cut_actions == 0:
        assert ev.expected_cost >= beliefplan.plan(other, horizon=1).expected_cost - 1e-9


def test_an_outcome_a_problem_cannot_cut_is_named():
    kw = dict(mean=0.65, sd=0.05, noises=[0.02], look_costs=[0.01], width=0.67, bins=6)
    plan = beliefplan.plan(ThresholdProblem(**kw), horizon=1).compress()
    assert len(plan.root.branches) == 2

    class NoCutLook(_Look):
        def outcomes_cut(self, belief, pose, action, cuts):
            return None

    class NoCut(ThresholdProblem):
        def __init__(self, **kw):
            super().__init__(**kw)
            self.sensor = NoCutLook(self)

    # equal-probability bins of the fused mean do not move with the width, but they do with the noise
    assert beliefplan.evaluate(NoCut(**{**kw, "width": 0.64}), plan).cut_actions == 0
    with pytest.raises(OutsidePlan, match=r"straddles .* cannot cut"):
        beliefplan.evaluate(NoCut(**{**kw, "noises": [0.03]}), plan)
    assert beliefplan.evaluate(ThresholdProblem(**{**kw, "noises": [0.03]}), plan).cut_actions == 1


# ----------------------------------------------------- registered domains


@pytest.mark.parametrize("name", [n for n in domain_names() if n != "pomdp-file"] + ["pomdp-file"])
def test_every_registered_domain_evaluates_its_own_plan_to_its_cost(name, request):
    if name == "two-box":  # the shared default problem and its plan (horizon 3)
        problem, plan = request.getfixturevalue("two_box"), request.getfixturevalue("two_box_plan")
        assert plan.root.horizon == min(problem.default_horizon, 4)
    else:
        params = {"path": "domains/data/tiger.95.pomdp"} if name == "pomdp-file" else {}
        if name == "rock-sample":  # RockSample(4,4): 0.05 s; the default (7,8)'s plan at horizon 3
            params = {"n": 4, "k": 4}  # is as small (4 nodes, cost 0) and took 3.5 s to make
        problem = beliefplan.make(name, **params)
        plan = beliefplan.plan(problem, horizon=min(problem.default_horizon, 4))
    for version in (plan, plan.compress(), plan.policy_graph()):
        assert beliefplan.evaluate(problem, version).expected_cost == pytest.approx(
            plan.expected_cost, rel=1e-9, abs=1e-9)


def test_tiger_reset_policy_graph_compression():
    tiger = beliefplan.make("tiger-reset")
    plan = beliefplan.plan(tiger, horizon=50)
    graph = plan.policy_graph()
    comp = graph.compression()
    assert comp["tree_nodes"] > 10**12 > comp["plan_nodes"] >= comp["graph_nodes"]
    assert beliefplan.evaluate(tiger, graph).expected_cost == pytest.approx(plan.expected_cost, abs=1e-9)
    g = graph.to_networkx()
    assert g.number_of_nodes() == comp["graph_nodes"]
    assert graph.to_dot().startswith('digraph "')


# -------------------------------------------------------------- executor


def test_executor_follows_tiger_and_names_a_measurement_outside_the_plan():
    tiger = beliefplan.make("tiger")
    ex = beliefplan.plan(tiger, horizon=3).executor()
    assert ex.action.name == "listen" and not ex.done
    assert ex.observe("hear-left").name == "listen"
    assert ex.observe(Reading(name="hear-left")).name == "open-right" and ex.done
    with pytest.raises(OutsidePlan, match="has ended"):
        ex.observe("hear-left")
    ex.reset()
    with pytest.raises(OutsidePlan, match="'growl'.*outside every branch.*hear-left; hear-right"):
        ex.observe("growl")
    with pytest.raises(beliefplan.InvalidProblem, match="cannot read the measurement"):
        ex.observe(object())


def test_executor_needs_a_value_where_branches_differ_by_interval():
    kw = dict(mean=0.65, sd=0.05, noises=[0.02], look_costs=[0.01], width=0.62, bins=6)
    plan = beliefplan.plan(ThresholdProblem(**kw), horizon=1).compress()
    ex = plan.executor()
    t = next(x for b in plan.root.branches for x in b.when.cuts)
    assert ex.branch_for(t).node.decision.name == "pass"  # bins are closed below
    assert ex.branch_for(t - 1e-9).node.decision.name == "detour"
    with pytest.raises(OutsidePlan, match="has no value.*depend on y.*give the measured value"):
        ex.observe(Reading())


def test_simulate_runs_compressed_and_json_plans_through_the_executor():
    tiger = beliefplan.make("tiger")
    plan = beliefplan.plan(tiger, horizon=4)
    again = plan_from_dict(json.loads(dumps(plan.compress().to_dict())))
    a = beliefplan.simulate(tiger, plan, episodes=3000, seed=5)
    b = beliefplan.simulate(tiger, plan.policy_graph(), episodes=3000, seed=5)
    assert a.mean_cost == b.mean_cost and a.leaf_counts == b.leaf_counts
    assert abs(a.z_score) < 4
    assert again.root.belief is None and beliefplan.evaluate(tiger, again).expected_cost == pytest.approx(
        plan.expected_cost, abs=1e-9)


def test_plan_json_errors_name_the_node():
    good = json.loads(dumps(beliefplan.plan(beliefplan.make("tiger"), horizon=2).to_dict()))
    bad = json.loads(json.dumps(good))
    bad["nodes"][0]["outcomes"][0]["node"] = 999
    with pytest.raises(beliefplan.InvalidProblem, match="names no known node|does not contain"):
        plan_from_dict(bad)
    cyc = json.loads(json.dumps(good))
    cyc["nodes"][1]["outcomes"] = [{"probability": 1.0, "label": "x", "node": 0}]
    cyc["nodes"][1]["type"] = "decision"
    cyc["nodes"][1]["action"] = "listen"
    with pytest.raises(beliefplan.InvalidProblem, match="cycle"):
        plan_from_dict(cyc)
    with pytest.raises(beliefplan.InvalidProblem, match="'nodes' list"):
        plan_from_dict({"root": 0})


def test_a_decision_the_problem_does_not_offer_is_costed_and_counted():
    narrow = beliefplan.make("two-box", robot_width=0.45)  # narrower than every hypothesis gap
    passing = beliefplan.plan(narrow, horizon=3)
    assert str(passing.first_action) == "pass"
    wide = beliefplan.make("two-box", robot_width=0.62)  # Fig. 2 b: the gap may be too narrow to pass
    ev = beliefplan.evaluate(wide, passing)
    assert ev.unoffered_mass == pytest.approx(1.0)
    own = beliefplan.plan(wide, horizon=3)
    assert beliefplan.evaluate(wide, own).unoffered_mass == 0.0
    assert beliefplan.evaluate(narrow, passing).unoffered_mass == 0.0
    assert ev.to_dict()["unoffered_mass"] == pytest.approx(1.0)
