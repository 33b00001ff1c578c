"""The Plan object: JSON form, networkx form, rendering, paths and tree consistency."""

from __future__ import annotations

import json
import math
from typing import Any

import networkx as nx
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import ViewpointSpec, pomdp_specs, viewpoint_specs

import beliefplan
from beliefplan.plans import DecisionNode, LeafNode

STATS_KEYS = {"nodes_expanded", "memo_hits", "pruned", "seconds"}


@st.composite
def plans(draw: Any) -> tuple[Any, Any]:
    spec = draw(st.one_of(pomdp_specs(), viewpoint_specs()))
    problem = spec.build()
    prune = draw(st.sampled_from([0.0, 0.0, 0.2]))
    return problem, beliefplan.plan(problem, horizon=draw(st.integers(0, 3)), prune_below=prune)


def _check_dict(plan: Any) -> list[int]:
    """The flat node list: ids are indices, children come later, and every node is reachable."""
    d = plan.to_dict()
    json.dumps(d, allow_nan=False)  # JSON-serializable as it is
    assert {"expected_cost", "expected_reward", "first_action", "bound", "stats", "root", "nodes"} <= set(d)
    assert STATS_KEYS <= set(d["stats"])
    assert d["expected_cost"] == pytest.approx(plan.expected_cost)
    first = plan.first_action
    assert d["first_action"] == (None if first is None else first.name)
    nodes = d["nodes"]
    assert d["root"] == 0 and [n["id"] for n in nodes] == list(range(len(nodes)))
    assert len(nodes) == len(list(plan.nodes()))
    children: list[int] = []
    for n in nodes:
        assert n["type"] in ("leaf", "decision")
        if n["type"] == "decision":
            assert math.isclose(sum(o["probability"] for o in n["outcomes"]), 1.0, abs_tol=1e-9)
            for o in n["outcomes"]:
                assert 0 < o["node"] < len(nodes) and o["node"] != n["id"]
                children.append(o["node"])
    assert set(children) | {0} == set(range(len(nodes))), "every node is reachable from the root"
    return [c for c in children if children.count(c) > 1]


def test_tiger_plan_dict_shares_nodes_by_reference() -> None:
    plan = beliefplan.plan(beliefplan.make("tiger"), horizon=4)
    shared = _check_dict(plan)
    assert shared, "listen L-R and R-L reach the same belief: memo shares the subplan"
    d = json.loads(json.dumps(plan.to_dict()))
    assert d["expected_reward"] is None and d["first_action"] == "listen"
    reset = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=3).to_dict()
    assert reset["expected_reward"] == pytest.approx(-reset["expected_cost"])


def _shares_a_child(plan: Any) -> bool:
    """Whether two outcomes of one action lead to the same (memoized) node."""
    return any(
        len({id(b.node) for b in n.branches}) < len(n.branches)
        for n in plan.nodes()
        if isinstance(n, DecisionNode)
    )


def _check_graph(plan: Any) -> None:
    g = plan.to_networkx()
    assert nx.is_directed_acyclic_graph(g)
    kinds = nx.get_node_attributes(g, "kind")
    assert set(kinds.values()) <= {"decision", "chance", "leaf"}
    for n, kind in kinds.items():
        out = list(g.out_edges(n, data=True))
        if kind == "leaf":
            assert not out
        elif kind == "decision":
            assert len(out) == 1 and kinds[out[0][1]] == "chance"
        else:
            assert math.isclose(sum(e["probability"] for _, _, e in out), 1.0, abs_tol=1e-9)
    roots = [n for n in g if g.in_degree(n) == 0]
    assert len(roots) == 1


def _check_paths(plan: Any) -> None:
    paths = plan.paths()
    assert math.isclose(sum(p for p, _, _ in paths), 1.0, abs_tol=1e-9)
    assert all(isinstance(leaf, LeafNode) for _, _, leaf in paths)


def _check_tree(plan: Any, problem: Any) -> None:
    """Every node's value is eq. 3 applied to its children (pruned leaves aside)."""
    g = plan.discount
    for n in plan.nodes():
        if isinstance(n, DecisionNode):
            assert n.action_cost == pytest.approx(problem.action_cost(n.belief, n.pose, n.action))
            kids = sum(b.probability * b.node.expected_cost for b in n.branches)
            assert n.expected_cost == pytest.approx(n.action_cost + g * kids, abs=1e-9)
        elif n.reason in ("decided", "best-decision", "horizon") and n.decision is not None:
            cost = problem.decision_cost(n.belief, n.pose, n.decision)
            assert n.expected_cost == pytest.approx(cost, abs=1e-9)


@given(plans())
def test_plan_forms_are_consistent_on_random_problems(case: tuple[Any, Any]) -> None:
    problem, plan = case
    _check_dict(plan)
    _check_graph(plan)
    _check_paths(plan)
    _check_tree(plan, problem)
    text = plan.render()
    assert isinstance(text, str)
    if plan.first_action is not None:
        assert plan.first_action.name in text


def test_tiger_render_paths_and_graph() -> None:
    plan = beliefplan.plan(beliefplan.make("tiger"), horizon=3)
    text = plan.render()
    assert "listen" in text.splitlines()[1]
    assert str(plan) == text
    _check_graph(plan)
    _check_paths(plan)
    first_steps = {labels[0] for _, labels, _ in plan.paths()}
    assert first_steps == {"listen:hear-left", "listen:hear-right"}


def test_exact_flag_follows_what_the_search_did() -> None:
    tiger = beliefplan.make("tiger")
    # no viewpoint graph: hill-climbing cannot restrict anything
    assert beliefplan.plan(tiger, horizon=2).exact
    assert beliefplan.plan(tiger, horizon=2, hill_climb=False).exact
    assert not beliefplan.plan(tiger, horizon=4, prune_below=0.3).exact


def test_networkx_keeps_outcomes_that_share_a_node() -> None:
    # an uninformative look at a certain belief: both outcomes reach the same posterior
    spec = ViewpointSpec(
        kind="path", size=(5,), start=0, goal=1, accuracy=(0.5, 1.0, 1.0, 1.0, 1.0),
        prior=(0.0, 1.0), look_cost=0.0, move_cost=1.0, right_cost=0.0, wrong_cost=5.0,
        threshold=None, discount=0.75,
    )  # fmt: skip
    plan = beliefplan.plan(spec.build(), horizon=1)
    assert isinstance(plan.root, DecisionNode) and len(plan.root.branches) == 2
    assert _shares_a_child(plan)
    g = plan.to_networkx()
    chance = next(n for n, k in g.nodes(data="kind") if k == "chance")
    edges = list(g.out_edges(chance, data=True))
    assert sum(e["probability"] for _, _, e in edges) == pytest.approx(1.0)
    assert {lab for _, _, e in edges for lab in e["label"].split("|")} == {"saw-0", "saw-1"}


def test_paths_refuses_too_many() -> None:
    plan = beliefplan.plan(beliefplan.make("tiger"), horizon=6)
    with pytest.raises(ValueError, match="paths"):
        plan.paths(max_paths=3)


def test_save_figure_without_an_extension_writes_png_and_leaves_nothing_else(tmp_path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beliefplan.plotting import save_figure

    fig = plt.figure()
    save_figure(fig, tmp_path / "picture")
    plt.close(fig)
    assert [p.name for p in tmp_path.iterdir()] == ["picture"]
    assert (tmp_path / "picture").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
