"""The scenario's ``max_hypotheses``: what a cap drops is named in the plan's notes (text, JSON,
read back), and :func:`domains.two_box.vision.cap_hypotheses` keeps the heaviest hypotheses
renormalized, in the ratios the matcher's votes gave them.

The plans here use the ideal sensor (``calibration_worlds=0``) and look one step ahead: the
notes come from the first view, not from the calibration or the depth of the search, and no
calibration has to be computed for the capped scenario.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

import beliefplan
from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.plans.io import plan_from_dict
from domains.two_box import make_two_box
from domains.two_box.vision import cap_hypotheses
from sensors.stereo.hypotheses import Feature

#: What the cap of two drops from the default first view: the right corner's third cluster.
DROPPED_R3 = "R: disparity 68.09 px (weight 0.169)"


def _plan(**overrides):
    p = make_two_box(calibration_worlds=0, **overrides)
    return p, beliefplan.plan(p, horizon=1)


@pytest.fixture(scope="module")
def capped():
    return _plan(max_hypotheses=2)


@pytest.fixture(scope="module")
def default():
    return _plan()


# ------------------------------------------------------------------ (a) the note
def test_a_cap_of_two_names_the_dropped_r3_hypothesis(capped):
    problem, plan = capped
    assert dict(problem.view.dropped) == {"R": ((pytest.approx(68.09, abs=0.005),
                                                 pytest.approx(13 / 77, rel=1e-12)),)}
    assert len(plan.notes) == 1
    (note,) = plan.notes
    assert note.startswith("max_hypotheses dropped ") and DROPPED_R3 in note
    assert "L:" not in note, "the left corner has only two clusters: nothing dropped there"
    lines = plan.render().splitlines()
    assert lines[0].startswith("plan for two-box: expected cost ")
    assert lines[1] == f"note: {note}", "the note comes right under the first line"
    assert sum(line.startswith("note: ") for line in lines) == 1
    d = json.loads(json.dumps(plan.to_dict()))
    assert d["notes"] == [note]
    # the capped belief is Fig. 12's: two hypotheses per corner, the right renormalized
    assert [h.label for h in problem.initial_belief.hypotheses] == ["L1-R1", "L1-R2",
                                                                   "L2-R1", "L2-R2"]
    assert problem.notes() == (note,)


def test_the_default_drops_nothing_and_has_no_note(default):
    problem, plan = default
    assert problem.view.dropped == {} and problem.view.dropped_text() is None
    assert plan.notes == () and problem.notes() == ()
    assert "note:" not in plan.render()
    assert plan.to_dict()["notes"] == []
    assert len(problem.initial_belief.hypotheses) == 6


def test_a_cap_that_drops_nothing_has_no_note():
    """The matcher accepts three clusters at most here: a cap of three keeps them all."""
    problem, plan = _plan(max_hypotheses=3)
    assert problem.view.dropped == {} and plan.notes == ()


def test_the_cli_prints_the_note(capsys):
    from beliefplan.cli import main

    code = main(["plan", "two-box", "--horizon", "1", "--param", "max_hypotheses=2",
                 "--param", "calibration_worlds=0"])
    out = capsys.readouterr().out
    assert code == 0
    lines = out.splitlines()
    assert lines[1].startswith("note: max_hypotheses dropped ") and DROPPED_R3 in lines[1]


# ------------------------------------------------------------------ (b) read back
def test_the_notes_survive_a_json_round_trip(capped, tmp_path):
    _, plan = capped
    text = json.dumps(plan.to_dict())
    again = plan_from_dict(json.loads(text))
    assert again.notes == plan.notes
    path = tmp_path / "plan.json"
    path.write_text(text, encoding="utf-8")
    loaded = beliefplan.load_plan(path)
    assert loaded.notes == plan.notes
    assert loaded.render().splitlines()[1] == f"note: {plan.notes[0]}"
    # as the CLI writes it: the plan under "plan"
    wrapped = tmp_path / "cli.json"
    wrapped.write_text(json.dumps({"plan": plan.to_dict()}), encoding="utf-8")
    assert beliefplan.load_plan(wrapped).notes == plan.notes
    assert plan_from_dict(json.loads(json.dumps(again.to_dict()))).notes == plan.notes


def test_a_plan_without_notes_reads_as_none(default):
    _, plan = default
    d = plan.to_dict()
    del d["notes"]  # plans written before notes existed
    assert plan_from_dict(d).notes == ()


@pytest.mark.parametrize("bad", ["max_hypotheses dropped R3", {"note": "x"}, 3, None,
                                 ["fine", 7], [["nested"]]], ids=repr)
def test_notes_that_are_not_a_list_of_strings_are_refused(capped, tmp_path, bad):
    _, plan = capped
    d = json.loads(json.dumps(plan.to_dict()))
    d["notes"] = bad
    with pytest.raises(InvalidProblem, match=r"the plan's 'notes' must be a list of strings, got "):
        plan_from_dict(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    with pytest.raises(ParseError, match=r"'notes' must be a list of strings") as info:
        beliefplan.load_plan(path)
    assert str(path) in str(info.value)


# ------------------------------------------------------------------ (c) cap_hypotheses
@st.composite
def features(draw):
    """A feature with 1-6 hypotheses, heaviest first, weights summing to one (as the matcher's)."""
    n = draw(st.integers(1, 6))
    votes = sorted(draw(st.lists(st.floats(0.5, 500.0), min_size=n, max_size=n)), reverse=True)
    disparities = draw(st.lists(st.floats(1.0, 120.0), min_size=n, max_size=n, unique=True))
    total = sum(votes)
    hyps = tuple((d, v / total) for d, v in zip(disparities, votes))
    return Feature(row=draw(st.integers(0, 50)), col=draw(st.integers(0, 600)), hypotheses=hyps,
                   candidates=(1, 2), contrast=3.5)


@given(features(), st.one_of(st.none(), st.integers(1, 8)))
def test_cap_hypotheses_renormalizes_and_keeps_the_ratios(feature, cap):
    out, dropped = cap_hypotheses(feature, cap)
    hyps = feature.hypotheses
    k = len(hyps) if cap is None else min(cap, len(hyps))
    kept = out.hypotheses
    assert len(kept) == k
    assert [d for d, _ in kept] == [d for d, _ in hyps[:k]], "the heaviest, in their order"
    assert math.isclose(sum(w for _, w in kept), 1.0, rel_tol=1e-12)
    share = sum(w for _, w in hyps[:k])
    for (_, w), (_, w0) in zip(kept, hyps[:k]):
        assert math.isclose(w, w0 / share, rel_tol=1e-12)  # every ratio w_i / w_j is kept
    for (_, a), (_, b) in zip(kept, kept[1:]):
        assert a >= b
    # the dropped ones, with their weights before the cap
    assert dropped == hyps[k:]
    assert math.isclose(share + sum(w for _, w in dropped), 1.0, rel_tol=1e-12)
    # nothing else about the feature changes
    assert (out.row, out.col, out.candidates, out.contrast) == \
           (feature.row, feature.col, feature.candidates, feature.contrast)
    if not dropped:
        assert out is feature
