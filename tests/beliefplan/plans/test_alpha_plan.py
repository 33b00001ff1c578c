"""Infinite-horizon plans: plan(horizon=None), the executor, evaluation, the controller and policy files."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from cli_contract import run_main

import beliefplan
from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.plans.alpha import AlphaPlan, load_alpha_plan
from beliefplan.plans.policy_xml import read_policy_vectors, write_policy


@pytest.fixture(scope="module")
def tiger_plan() -> tuple[object, AlphaPlan]:
    p = beliefplan.make("tiger-reset")
    plan = beliefplan.plan(p, horizon=None, time_budget=10, target_gap=1e-2)
    assert isinstance(plan, AlphaPlan)  # an infinite horizon's plan
    return p, plan


def test_plan_reports_both_bounds(tiger_plan):
    _, r = tiger_plan
    assert isinstance(r, AlphaPlan)
    assert r.bound <= 1e-2 and r.expected_reward == r.lower and r.expected_cost == -r.lower
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert d["bound"] == pytest.approx(r.upper - r.lower) and d["first_action"] == "listen"
    for k in ("backups", "vectors", "beliefs", "seconds"):
        assert k in d["stats"]


def test_executor_tracks_the_belief(tiger_plan):
    _, r = tiger_plan
    ex = r.executor()
    assert ex.action.name == "listen"
    ex.observe("hear-left")
    assert ex.belief[0] == pytest.approx(0.85)
    assert ex.observe("hear-left").name == "open-right"
    with pytest.raises(beliefplan.errors.OutsidePlan):
        ex.observe("a roar")


def test_evaluate_simulates_within_the_confidence_interval(tiger_plan):
    p, r = tiger_plan
    ev = beliefplan.evaluate(p, r, episodes=2000, seed=3)
    assert ev.ci95[0] <= r.lower + ev.tail and r.lower - ev.tail <= ev.ci95[1]


def test_controller_is_closed_under_its_edges(tiger_plan):
    _, r = tiger_plan
    g = r.policy_graph()
    assert not g.truncated and g.graph_nodes >= 3
    nxg = g.to_networkx()
    for i in nxg.nodes:  # every expanded node's outgoing probabilities sum to one
        out = sum(d["probability"] for _, _, d in nxg.out_edges(i, data=True))
        assert out == pytest.approx(1.0)
    assert "digraph" in g.to_dot()
    assert r.policy_graph(max_nodes=1).truncated


def test_policy_file_round_trip_is_exact(tiger_plan, tmp_path):
    p, r = tiger_plan
    f = tmp_path / "t.policy"
    r.write_policy(f)
    back = load_alpha_plan(f, p)
    for a, b in zip(r.policy.vectors, back.policy.vectors):
        assert np.array_equal(a, b)
    assert back.lower == r.lower


@pytest.mark.parametrize(
    "text,match",
    [
        ('<Policy><AlphaVector vectorLength="2" numObsValue="1" numVectors="1">', "not well-formed"),
        ("<Other/>", "root element"),
        ("<Policy/>", "no <AlphaVector>"),
        (
            '<Policy><AlphaVector vectorLength="2" numObsValue="1"><Vector action="0" obsValue="0">1 2 3</Vector>'  # noqa: E501
            "</AlphaVector></Policy>",
            "#1: 3 numbers, expected 2",
        ),
        (
            '<Policy><AlphaVector vectorLength="2" numObsValue="1"><Vector action="7" obsValue="0">1 2</Vector>'  # noqa: E501
            "</AlphaVector></Policy>",
            "action=7 out of range",
        ),
        (
            '<Policy><AlphaVector vectorLength="2" numObsValue="1"><Vector action="0" obsValue="0">1 x</Vector>'  # noqa: E501
            "</AlphaVector></Policy>",
            "not a number",
        ),
        (
            '<Policy><AlphaVector vectorLength="2" numObsValue="1"><Vector obsValue="0">1 2</Vector>'
            "</AlphaVector></Policy>",
            "no attribute 'action'",
        ),
    ],
    ids=["truncated", "root", "no-alpha", "length", "action", "number", "attribute"],
)
def test_malformed_policy_files_name_the_file_and_element(tmp_path, text, match):
    f = tmp_path / "bad.policy"
    f.write_text(text)
    with pytest.raises(ParseError, match=match) as exc:
        read_policy_vectors(f, n_actions=3, group_sizes=[2])
    assert "bad.policy" in str(exc.value)


def test_write_then_read_vectors(tmp_path):
    V = [np.array([[1.0, 0.1 + 0.2], [2.0, -1e300]])]
    write_policy(tmp_path / "v.policy", V, [np.array([0, 2])])
    W, A = read_policy_vectors(tmp_path / "v.policy")
    assert np.array_equal(W[0], V[0]) and list(A[0]) == [0, 2]


def test_infinite_horizon_needs_a_discount_below_one():
    with pytest.raises(InvalidProblem, match="discount below 1"):
        beliefplan.plan(beliefplan.make("tiger"), horizon=None, time_budget=1)
    with pytest.raises(InvalidProblem, match="target_gap"):
        beliefplan.plan(beliefplan.make("tiger-reset"), horizon=2, target_gap=0.1)


def _cli(*args: str) -> subprocess.CompletedProcess:
    """``beliefplan ARGS`` in this process (the subprocess contract is tested in tests/beliefplan)."""
    return run_main(*args)


def test_cli_writes_a_policy_and_reads_it_back(tmp_path):
    f = tmp_path / "t.policy"
    out = _cli(
        "plan",
        "tiger-reset",
        "--horizon",
        "inf",
        "--time-budget",
        "5",
        "--target-gap",
        "0.05",
        "--policy",
        str(f),
        "--json",
    )
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["bound"] <= 0.05 and f.exists()
    ev = _cli("evaluate", "tiger-reset", str(f), "--episodes", "300", "--json")
    assert ev.returncode == 0, ev.stderr
    assert json.loads(ev.stdout)["episodes"] == 300
    bad = tmp_path / "bad.policy"
    bad.write_text("<Policy>")
    err = _cli("evaluate", "tiger-reset", str(bad))
    assert err.returncode == 2 and len(err.stderr.strip().splitlines()) == 1 and "bad.policy" in err.stderr
    err = _cli("plan", "tiger-reset", "--horizon", "3", "--policy", str(f))
    assert err.returncode == 2 and "--horizon inf" in err.stderr
