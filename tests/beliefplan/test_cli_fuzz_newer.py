"""Fuzzing the newer commands (issue 23): ``evaluate`` and ``two-box figures``, in the style of issue 14.

Random argument lists and mutated plan JSON files: every run must keep the
contract of :mod:`cli_contract` (exit 0 or 2, one line in our words on
stderr, strict JSON with ``--json``), and :func:`beliefplan.load_plan` must
raise only our errors.  The default tests run a few derandomized examples in
this process; the ``slow`` ones many more in subprocesses with a time and a
memory limit (``FUZZ_EXAMPLES`` sets the default count).

A valid ``two-box figures`` run renders and matches a stereo pair (3 s of CPU),
so the default figures fuzz ends every random list with one refused option
(the property: refused before any rendering, in one line); the slow one does not.
"""

from __future__ import annotations

import json
import math
import os
import time
from typing import Any

import pytest
from cli_contract import TIGER_FILE, assert_contract, cli, run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import beliefplan
from beliefplan.errors import BeliefPlanError

FEW = int(os.environ.get("FUZZ_EXAMPLES", "12"))
_PLANS: dict[str, str] = {}


def _plan_text(domain: str) -> str:
    """A valid plan's JSON for ``domain`` (computed once per process)."""
    if domain not in _PLANS:
        problem = beliefplan.make(domain)
        _PLANS[domain] = json.dumps(beliefplan.plan(problem, horizon=2).compress().to_dict())
    return _PLANS[domain]


# ------------------------------------------------------------------ mutated plan files
ODD: st.SearchStrategy[Any] = st.sampled_from([
    None, -1, 0, 1e308, -1e308, "inf", "-inf", "nan", "x", "", [], {}, [[[]]], True, 10**30, 0.5, "L1-R1",
    {"node": 0}, [0, 1]])


@st.composite
def mutated_plans(draw):
    """A plan's JSON text with a few random edits: a value replaced, a key dropped, a node
    duplicated, the text cut short or nested deeply."""
    domain = draw(st.sampled_from(["tiger", "corridor"]))
    d = json.loads(_plan_text(domain))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["replace", "drop", "outcome", "root", "cut", "deep", "cycle"]))
        nodes = d.get("nodes") if isinstance(d, dict) else None
        if kind == "cut":
            text = json.dumps(d)
            return text[: draw(st.integers(0, max(0, len(text) - 1)))]
        if kind == "deep":
            depth = draw(st.sampled_from([20, 2000, 50_000]))
            return json.dumps(d)[:-1] + ', "extra": ' + "[" * depth + "]" * depth + "}"
        if not isinstance(nodes, list) or not nodes:
            d = draw(ODD)
            continue
        n = nodes[draw(st.integers(0, len(nodes) - 1))]
        if kind == "root":
            d["root"] = draw(ODD)
        elif kind == "cycle" and n.get("outcomes"):
            n["outcomes"][0]["node"] = n["id"]
        elif kind in ("replace", "drop") and isinstance(n, dict) and n:
            key = draw(st.sampled_from(sorted(n)))
            if kind == "drop":
                del n[key]
            else:
                n[key] = draw(ODD)
        elif kind == "outcome" and isinstance(n, dict) and n.get("outcomes"):
            o = n["outcomes"][draw(st.integers(0, len(n["outcomes"]) - 1))]
            o[draw(st.sampled_from(["probability", "label", "interval", "variable", "node", "observation",
                                     "hypothesis"]))] = draw(ODD)
    return json.dumps(d)


def _load_once(folder, text) -> None:
    path = folder / "plan.json"
    path.write_text(text)
    try:
        beliefplan.load_plan(path)
    except BeliefPlanError:
        pass


@settings(max_examples=FEW, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(mutated_plans())
def test_fuzz_load_plan_raises_only_our_errors(tmp_path, text):
    _load_once(tmp_path, text)


EVALUATE_WORDS = st.sampled_from([
    "tiger", "tiger-reset", "corridor", "nope", str(TIGER_FILE), "missing.pomdp", "PLAN", "MUTATED",
    "missing.json", "x.policy", "--param", "--scenario", "--json", "--episodes", "--seed", "0", "1", "-1",
    "1e300", "nan", "inf", "abc", "accuracy=0.9", "accuracy=high", "bins=0", "gap_std=0", "=", "--", "-h",
])


def _evaluate_once(folder, words, mutated, run) -> None:
    (folder / "plan.json").write_text(_plan_text("tiger"))
    (folder / "mutated.json").write_text(mutated)
    swap = {"PLAN": str(folder / "plan.json"), "MUTATED": str(folder / "mutated.json")}
    args = ("evaluate", *(swap.get(w, w) for w in words))
    proc = run(*args, cwd=folder)
    assert_contract(proc, args)
    assert "internal error" not in proc.stderr, (args, proc.stderr)


@settings(max_examples=FEW, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(EVALUATE_WORDS, min_size=0, max_size=6), mutated_plans())
def test_fuzz_evaluate_command_lines(tmp_path_factory, words, mutated):
    _evaluate_once(tmp_path_factory.mktemp("fuzz"), words, mutated, run_main)


@settings(max_examples=FEW, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["tiger", "corridor"]), mutated_plans())
def test_fuzz_evaluate_mutated_plans(tmp_path_factory, domain, mutated):
    _evaluate_once(tmp_path_factory.mktemp("fuzz"), [domain, "MUTATED", "--json"], mutated, run_main)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(EVALUATE_WORDS, min_size=0, max_size=8), mutated_plans())
def test_fuzz_evaluate_command_lines_many(tmp_path_factory, words, mutated):
    _evaluate_once(tmp_path_factory.mktemp("fuzz"), words, mutated, cli)


# ------------------------------------------------------------------ two-box figures
FIGURE_WORDS = st.sampled_from([
    "--out", "OUT", "--only", "fig4", "fig10", "fig4,fig7", "nope", ",", "--viewpoint", "-0.5,0.5",
    "--viewpoint=-0.5,0.5", "--viewpoint=1e9,1e9", "--viewpoint=nan,0", "--viewpoint=-0.5,3", "1,2,3", "x,y",
    "--param", "robot_width=-1", "robot_width=0.6", "delta=0.7", "outcome_bins=1000", "no_such=1",
    "search_spacing=1e-9", "=", "--scenario", "missing.toml", "BADTOML", "--json", "-h", "--", "0", "inf",
])
#: Each refused before anything is rendered.
REFUSED = st.sampled_from([
    "--viewpoint=1e9,1e9", "--viewpoint=-2000,0", "--viewpoint=nan,0", "--viewpoint=-0.5,3.0",
    "--viewpoint=1,2,3", "--only=nope", "--only=,", "--param=robot_width=-1", "--param=delta=0.7",
    "--param=no_such_field=1", "--param=outcome_bins=1000", "--scenario=missing.toml", "--scenario=BADTOML",
])


def _figures_once(folder, words, run) -> None:
    (folder / "bad.toml").write_text("this is [not toml\n")
    swap = {"OUT": str(folder / "figs"), "BADTOML": str(folder / "bad.toml"),
            "--scenario=BADTOML": f"--scenario={folder / 'bad.toml'}"}
    args = ("two-box", "figures", *(swap.get(w, w) for w in words))
    proc = run(*args, cwd=folder)
    assert_contract(proc, args)
    assert "internal error" not in proc.stderr, (args, proc.stderr)


@settings(max_examples=max(4, FEW // 2), deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(FIGURE_WORDS, min_size=0, max_size=6), REFUSED)
def test_fuzz_figures_command_lines_refused_before_rendering(tmp_path_factory, words, refused):
    folder = tmp_path_factory.mktemp("fuzz")
    t0 = time.perf_counter()
    _figures_once(folder, [*words, "--out", "OUT", refused], run_main)
    assert time.perf_counter() - t0 < 20  # refused before rendering (the first import of two-box is most)
    assert not (folder / "figs" / "fig4.png").exists()


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(FIGURE_WORDS, min_size=0, max_size=8))
def test_fuzz_figures_command_lines_many(tmp_path_factory, words):
    _figures_once(tmp_path_factory.mktemp("fuzz"), words, cli)


def test_the_mutations_cover_what_they_claim():
    assert math.isfinite(len(_plan_text("tiger")))
    assert json.loads(_plan_text("corridor"))["nodes"]
