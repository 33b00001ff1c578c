"""beliefplan.decompose: exact on series fields, bounded elsewhere, lazily re-planned, and its baselines."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beliefplan
from beliefplan import InvalidProblem, SearchHints, Simulator
from beliefplan.decompose import (
    BASELINES,
    REPLAN,
    Factors,
    LazyBranch,
    LazyPlan,
    baselines,
    hindsight_bound,
    hindsight_costs,
    plan_decomposed,
)
from beliefplan.decompose.compose import Composer
from beliefplan.planner import PlannerOptions
from domains.gap_field import make_gap_field


@st.composite
def small_fields(draw, layouts=("series", "parallel", "delaunay"), most_gaps=2):
    """Random small gap fields that the joint-belief planner solves in about a second."""
    layout = draw(st.sampled_from(layouts))
    gaps = draw(st.integers(1, most_gaps))
    kw = dict(layout=layout, gaps=gaps, seed=draw(st.integers(0, 10_000)), looks=draw(st.integers(1, 2)),
              bins=draw(st.integers(1, 3)), viewpoints=draw(st.integers(0, 2)),
              observation_time=draw(st.sampled_from([0.0, 0.5, 1.0, 3.0])),
              belief=draw(st.sampled_from(["gaussian", "mixture"])),
              blocking_min=draw(st.sampled_from([0.0, 0.2])), blocking_max=draw(st.sampled_from([0.8, 1.0])))
    extra = draw(st.integers(0, 3))
    if layout == "delaunay":
        kw.update(nodes=draw(st.integers(6, 14)), extent=draw(st.sampled_from([30.0, 60.0, 100.0])))
    else:
        kw["nodes"] = (3 * gaps + 1 if layout == "series" else 2 * gaps + 3) + extra
    return kw


def _build(kw):
    try:
        return make_gap_field(**kw)
    except InvalidProblem as e:  # a Delaunay draw with fewer edges than gaps: another field
        assert "can be uncertain" in str(e) or "triangulation" in str(e)
        return None


def _both(kw):
    p = _build(kw)
    if p is None:
        return None, None, None
    mono = beliefplan.plan(p, horizon=p.default_horizon)
    dec = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
    return p, mono, dec


def _check_series(kw):
    p, mono, dec = _both(kw)
    if p is None:
        return
    assert dec.stats.series and dec.bound == 0.0 and dec.exact
    assert dec.expected_cost == pytest.approx(mono.expected_cost, rel=1e-9, abs=1e-9)
    ev = beliefplan.evaluate(p, dec)
    assert ev.expected_cost == pytest.approx(mono.expected_cost, rel=1e-9, abs=1e-9)


@settings(max_examples=6)
@given(small_fields(layouts=("series",), most_gaps=2))
def test_on_series_fields_the_decomposition_is_the_joint_optimum(kw):
    _check_series(kw)


@pytest.mark.slow
@settings(max_examples=80)
@given(small_fields(layouts=("series",), most_gaps=4))
def test_on_series_fields_the_decomposition_is_the_joint_optimum_many(kw):
    _check_series(kw)


def _check_elsewhere(kw):
    p, mono, dec = _both(kw)
    if p is None:
        return
    opt = mono.expected_cost
    assert dec.expected_cost <= opt * 1.01 + 1e-9, (dec.expected_cost, opt)
    assert abs(dec.expected_cost - opt) <= dec.bound + 1e-9 * max(1.0, opt)
    assert dec.stats.hindsight <= opt + 1e-9 * max(1.0, opt)  # the hindsight value is a lower bound
    ev = beliefplan.evaluate(p, dec).expected_cost  # the lazy plan as followed: between both
    assert opt - 1e-9 * max(1.0, opt) <= ev <= dec.expected_cost + 1e-9 * max(1.0, opt)


@settings(max_examples=6)
@given(small_fields(layouts=("parallel", "delaunay"), most_gaps=2))
def test_elsewhere_the_decomposition_is_within_one_percent_and_its_bound(kw):
    _check_elsewhere(kw)


@pytest.mark.slow
@settings(max_examples=80)
@given(small_fields(layouts=("parallel", "delaunay"), most_gaps=3))
def test_elsewhere_the_decomposition_is_within_one_percent_and_its_bound_many(kw):
    _check_elsewhere(kw)


def _values(p, bnb: bool) -> list[float]:
    f = p.capability(Factors)
    c = Composer(p, f, PlannerOptions(horizon=f.steps, branch_and_bound=bnb))
    b, x = p.initial_belief, p.initial_pose
    live = f.live(b)
    return [c.chain(seq, b).entry(x).expected_cost for seq in itertools.permutations(live)]


@settings(max_examples=4)
@given(small_fields(most_gaps=2))
def test_branch_and_bound_in_the_subproblems_never_changes_a_value(kw):
    _check_bnb(kw)


@pytest.mark.slow
@settings(max_examples=40)
@given(small_fields(most_gaps=3))
def test_branch_and_bound_in_the_subproblems_never_changes_a_value_many(kw):
    _check_bnb(kw)


def _check_bnb(kw):
    p = _build(kw)
    if p is None:
        return
    assert _values(p, True) == pytest.approx(_values(p, False), rel=1e-12, abs=1e-12)


# ------------------------------------------------------------------ the hindsight bound
def _hindsight_by_enumeration(p, belief, pose):
    """E over every combination of the live gaps' passability of the shortest route (networkx, here)."""
    f = p.capability(Factors)
    live = list(f.live(belief))
    total = 0.0
    for bits in itertools.product((0, 1), repeat=len(live)):
        g = nx.DiGraph()
        for u, v, d in f.roadmap.edges(data=True):
            fac = d.get("factor")
            if fac is None or (fac in live and bits[live.index(fac)]):
                g.add_edge(u, v, w=d["cost"])
        weight = 1.0
        for i, bit in zip(live, bits):
            q = f.pass_probability(belief, i)
            weight *= q if bit else 1.0 - q
        total += weight * nx.shortest_path_length(g, pose, f.goal, weight="w")
    return total


@pytest.mark.parametrize("layout", ["series", "parallel", "delaunay"])
def test_the_hindsight_bound_is_the_enumerated_expectation(layout):
    p = make_gap_field(layout=layout, gaps=4, nodes=14 if layout != "delaunay" else 20, seed=3)
    f = p.capability(Factors)
    exact = _hindsight_by_enumeration(p, p.initial_belief, p.initial_pose)
    hb = hindsight_bound(f, p.initial_belief, p.initial_pose)
    assert hb.exact and hb.value == pytest.approx(exact, rel=1e-12)
    hints = p.capability(SearchHints)
    assert hints.hindsight(p.initial_belief, p.initial_pose) == pytest.approx(exact, rel=1e-12)
    short = hindsight_bound(f, p.initial_belief, p.initial_pose, budget=1)
    assert short.value <= exact + 1e-12


def test_hindsight_costs_are_each_worlds_shortest_route():
    p = make_gap_field(layout="delaunay", nodes=20, gaps=4, seed=1)
    f = p.capability(Factors)
    rng = np.random.default_rng(0)
    sim = p.capability(Simulator)
    worlds = [sim.sample_world(rng) for _ in range(5)]
    got = hindsight_costs(f, worlds, p.initial_pose)
    for w, c in zip(worlds, got):
        g = nx.DiGraph()
        for u, v, d in f.roadmap.edges(data=True):
            if d.get("factor") is None or sim.is_open(w, d["factor"]):
                g.add_edge(u, v, w=d["cost"])
        assert c == pytest.approx(nx.shortest_path_length(g, p.initial_pose, f.goal, weight="w"), rel=1e-12)


# ------------------------------------------------------------------ the lazy plan
def test_the_plan_is_made_as_it_is_reached_and_reads_as_any_plan(tmp_path):
    p = make_gap_field(layout="parallel", gaps=3, nodes=12, seed=3)
    plan = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
    assert isinstance(plan, LazyPlan) and plan.made() == 1
    assert all(isinstance(b, LazyBranch) and not b.made for b in plan.root.branches)
    short = plan.to_dict(max_depth=1)
    assert short["truncated"] == 1 and any(n.get("reason") == REPLAN for n in short["nodes"])
    json.dumps(short, allow_nan=False)
    text = plan.render(max_depth=1)
    assert text.startswith("plan for gap-field") and plan.made() > 1
    sim = beliefplan.simulate(p, plan, episodes=200, seed=2)
    assert math.isfinite(sim.mean_cost)
    ev = beliefplan.evaluate(p, plan)
    assert ev.expected_cost <= plan.expected_cost + 1e-9
    graph = plan.policy_graph()
    assert graph.expected_cost == pytest.approx(plan.expected_cost)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan.to_dict()), encoding="utf-8")
    back = beliefplan.load_plan(str(path))
    assert beliefplan.evaluate(p, back).expected_cost == pytest.approx(ev.expected_cost, rel=1e-12)
    assert plan.stats.decisions == plan.made()  # one planning per node made


def test_planning_again_only_keeps_a_cheaper_continuation():
    _check_replanning(make_gap_field(layout="parallel", gaps=2, nodes=9, seed=3))


@pytest.mark.slow
def test_planning_again_only_keeps_a_cheaper_continuation_on_four_gaps():
    _check_replanning(make_gap_field(layout="parallel", gaps=4, nodes=16, seed=3, viewpoints=2))


def _check_replanning(p):
    plan = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
    # every node's value bounds its subtree as followed (the lazy tree evaluated from it)
    for node in list(plan.nodes())[:40]:
        sub = replace(plan, root=node, _cache={})
        ev = beliefplan.evaluate(p, sub, belief=node.belief, pose=node.pose)
        assert ev.expected_cost <= node.expected_cost + 1e-9 * max(1.0, node.expected_cost)


def test_decompose_refuses_what_it_cannot_do():
    with pytest.raises(InvalidProblem, match="declares no factors"):
        beliefplan.plan(beliefplan.make("tiger"), horizon=2, decompose=True)
    field = make_gap_field(layout="series", gaps=2, nodes=7)
    with pytest.raises(InvalidProblem, match="do not apply"):
        beliefplan.plan(field, horizon=field.default_horizon, decompose=True, prune_below=0.1)
    with pytest.raises(InvalidProblem, match="horizon 1 is smaller"):
        beliefplan.plan(field, horizon=1, decompose=True)
    again = beliefplan.plan(field, horizon=99, decompose=True)
    assert plan_decomposed(field).expected_cost == again.expected_cost


def test_the_joint_search_refuses_too_many_live_factors_unless_given_a_budget():
    big = make_gap_field(layout="delaunay", nodes=40, seed=1)
    assert len(big.initial_belief.live) > big.capability(Factors).joint_limit
    with pytest.raises(InvalidProblem, match="decompose=True"):
        beliefplan.plan(big, horizon=big.default_horizon)
    budgeted = beliefplan.plan(big, horizon=big.default_horizon, node_budget=50)
    assert budgeted.stats.budget_exhausted and budgeted.bound > 0


# ------------------------------------------------------------------ baselines
def test_the_baselines():
    assert BASELINES == ("optimistic", "hindsight", "pessimistic", "monolithic")
    from beliefplan import cli

    assert cli._BASELINES == BASELINES
    p = make_gap_field(layout="series", gaps=2, nodes=7, seed=3)
    pess = baselines.pessimistic(p)
    assert pess.first_action.name == "detour"
    assert pess.expected_cost == pytest.approx(p.travel(p.initial_pose, p.sketch.goal))
    omt = baselines.optimistic(p)
    first = omt.first_action
    f = p.capability(Factors)
    i = next(iter(f.touches(first)))
    # OMT goes for the first gap of the shortest route, and looks from its mouth unless it may pass
    assert first.target == p.gaps[i].mouths[0]
    ev = beliefplan.evaluate(p, omt).expected_cost
    mono = baselines.monolithic(p)
    dec = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
    assert mono.expected_cost <= ev + 1e-9 and mono.expected_cost <= pess.expected_cost + 1e-9
    assert dec.expected_cost == pytest.approx(mono.expected_cost, rel=1e-9)
    h = baselines.hindsight(p, episodes=200, seed=1)
    assert h.mean_cost <= mono.expected_cost + 4 * h.stderr
    with pytest.raises(InvalidProblem, match="a value, not a plan"):
        baselines.baseline(p, "hindsight")
    with pytest.raises(InvalidProblem, match="unknown baseline"):
        baselines.baseline(p, "clairvoyant")
    with pytest.raises(InvalidProblem, match="declares no factors"):
        baselines.optimistic(beliefplan.make("tiger"))
