"""The newer commands' edges (issue 23): usage errors, values a domain forbids, labels, budgets.

Each class of bad input has a test here; the random ones are in
``test_cli_fuzz_newer.py``.  Runs go through :func:`cli_contract.run_main` (in
this process) unless the process itself is under test.
"""

from __future__ import annotations

import json
import math

import pytest
from cli_contract import assert_contract, run_main, strict_json

import beliefplan
from beliefplan.conditions import Condition, Reading
from beliefplan.errors import BeliefPlanError, InvalidProblem


# ------------------------------------------------------------------ usage errors: one prefix
@pytest.mark.parametrize("args", [
    ("plan", "tiger", "--no-such-flag"),
    ("plan", "tiger", "--horizon", "x"),
    ("simulate", "tiger"),
    ("no-such-command",),
    ("evaluate", "tiger"),
    ("two-box", "figures"),
    ("two-box", "nope"),
    (),
], ids=lambda a: "-".join(a) or "nothing")
def test_a_usage_error_is_one_line_with_one_prefix(args):
    proc = run_main(*args)
    assert proc.returncode == 2
    assert_contract(proc, args)
    line = proc.stderr.strip()
    assert line.startswith("beliefplan: error: ") and line.count("beliefplan:") == 1, line
    assert "error: beliefplan" not in line, line


def test_the_sub_command_is_named_once_in_its_usage_error():
    proc = run_main("simulate", "tiger")
    assert proc.stderr.strip() == ("beliefplan: error: simulate: the following arguments are required: "
                                   "--episodes, --seed")


# ------------------------------------------------------------------ readings must be finite
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan], ids=["inf", "-inf", "nan"])
def test_a_non_finite_reading_is_refused_whatever_its_sign(value):
    with pytest.raises(InvalidProblem, match="finite number"):
        Reading(value=value)
    with pytest.raises(InvalidProblem, match="finite number"):
        Reading(name="x", values=(("d", value),))


@pytest.fixture(scope="module")
def corridor_plan():
    problem = beliefplan.make("corridor")
    return beliefplan.plan(problem, horizon=2)


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan], ids=["inf", "-inf", "nan"])
def test_the_executor_refuses_infinite_measurements_of_both_signs(corridor_plan, value):
    ex = corridor_plan.executor()
    assert ex.branch_for(0.5) is not None  # a finite value is read
    with pytest.raises(InvalidProblem, match="finite number"):
        ex.observe(value)
    assert ex.node is corridor_plan.root  # the run did not move


# ------------------------------------------------------------------ ranges that overflow
@pytest.mark.parametrize("spec", ["accuracy=-1e308:1e308", "accuracy=-1.7e308:1.7e308",
                                  "accuracy=-1e308:1e308:1e307",
                                  "accuracy=-99999999999999999999:99999999999999999999"])
def test_a_range_whose_width_overflows_is_refused_in_our_words(tmp_path, spec):
    out = tmp_path / "sweep"
    args = ("sweep", "tiger", "--param", spec, "--samples", "2", "--seed", "1", "--out", str(out))
    proc = run_main(*args)
    assert_contract(proc, args)
    assert proc.returncode == 2
    assert "accuracy" in proc.stderr and "internal error" not in proc.stderr, proc.stderr
    assert not out.exists()


# ------------------------------------------------------------------ two-box figures' viewpoint
@pytest.mark.parametrize("viewpoint, says", [
    ("1e9,1e9", "within [-1000, 1000] m"),
    ("-2000,0", "within [-1000, 1000] m"),
    ("-0.5,3.0", "inside the left box"),
])
def test_a_viewpoint_outside_the_world_or_inside_a_box_is_refused_before_any_rendering(tmp_path, viewpoint,
                                                                                       says):
    args = ("two-box", "figures", "--only", "fig10", f"--viewpoint={viewpoint}", "--out", str(tmp_path / "f"))
    proc = run_main(*args)
    assert_contract(proc, args)
    assert proc.returncode == 2 and says in proc.stderr and "--viewpoint" in proc.stderr, proc.stderr
    assert not (tmp_path / "f").exists()


def test_the_viewpoint_check_is_the_domains_own():
    from domains.two_box.figures import check_viewpoint
    from domains.two_box.scenario import load_scenario

    s = load_scenario(None)
    assert check_viewpoint(s, (-0.5, 0.5)) == (-0.5, 0.5)
    for bad in ((1e9, 1e9), (math.nan, 0.0), (0.0, -1001.0)):
        with pytest.raises(InvalidProblem, match="viewpoint"):
            check_viewpoint(s, bad)


# ------------------------------------------------------------------ one label style
def _labels_and_texts(plan):
    d = strict_json(json.dumps(plan.to_dict()))
    labels = [o["label"] for n in d["nodes"] if n["type"] == "decision" for o in n["outcomes"]]
    texts = [Condition.from_dict(o).text() for n in d["nodes"] if n["type"] == "decision"
             for o in n["outcomes"]]
    return labels, texts


def test_a_plans_json_labels_each_outcome_with_the_interval_the_text_states(corridor_plan):
    for shown in (corridor_plan, corridor_plan.compress()):
        labels, texts = _labels_and_texts(shown)
        assert labels and labels == texts
        rendered = shown.render(expand=True)
        assert all(lab in rendered for lab in labels)


def test_the_label_survives_a_round_trip_through_json(tmp_path, corridor_plan):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(corridor_plan.compress().to_dict()))
    again = beliefplan.load_plan(path)
    assert [b.label for b in again.root.branches] == [b.text for b in corridor_plan.compress().root.branches]


def test_our_errors_stay_ours():
    assert issubclass(InvalidProblem, BeliefPlanError)
