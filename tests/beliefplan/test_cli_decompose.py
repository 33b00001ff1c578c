"""The command line's --decompose and --baseline: output, strict JSON, one-line errors."""

from __future__ import annotations

import json
import os

import pytest

from beliefplan.cli import main

FIELD = ("gap-field", "--param", "layout=parallel", "--param", "gaps=2", "--param", "nodes=9",
         "--param", "seed=3")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_decompose_prints_the_first_decisions(capsys):
    code, out, _ = run(capsys, "plan", *FIELD, "--decompose")
    assert code == 0 and out.startswith("plan for gap-field: expected cost")
    assert "decomposed: " in out and "bound" in out
    code, out, _ = run(capsys, "plan", *FIELD, "--decompose", "--json", "--depth", "1")
    d = json.loads(out)
    assert d["truncated"] == 1 and d["first_action"] and d["stats"]["decisions"] >= 1
    assert any(n.get("reason") == "re-plan" for n in d["nodes"])


def test_simulate_decompose_and_every_baseline(capsys):
    means = {}
    for extra in (("--decompose",), ("--baseline", "optimistic"), ("--baseline", "pessimistic"),
                  ("--baseline", "hindsight"), ("--baseline", "monolithic")):
        code, out, _ = run(capsys, "simulate", *FIELD, "--episodes", "100", "--seed", "5", "--json", *extra)
        assert code == 0
        means[extra[-1]] = json.loads(out)["mean_cost"]
    assert means["hindsight"] <= min(means.values()) + 1e-9
    code, out, _ = run(capsys, "simulate", *FIELD, "--episodes", "50", "--seed", "5",
                       "--baseline", "hindsight")
    assert code == 0 and "hindsight lower bound" in out


@pytest.mark.parametrize("argv", [
    ("plan", *FIELD, "--decompose", "--prune", "0.1"),
    ("simulate", *FIELD, "--episodes", "5", "--seed", "1", "--decompose", "--baseline", "optimistic"),
    ("simulate", *FIELD, "--episodes", "5", "--seed", "1", "--baseline", "clairvoyant"),
    ("simulate", "tiger", "--episodes", "5", "--seed", "1", "--baseline", "optimistic"),
    ("plan", "tiger", "--horizon", "2", "--decompose"),
    ("plan", "gap-field", "--param", "layout=delaunay", "--param", "nodes=40"),
], ids=["decompose-prune", "decompose-baseline", "unknown-baseline", "no-factors-baseline",
        "no-factors-decompose", "too-many-gaps"])
def test_errors_are_one_line_and_exit_2(capsys, argv, tmp_path):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        code, out, err = run(capsys, *argv)
    finally:
        os.chdir(cwd)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("beliefplan: ") and "Traceback" not in err
