"""The ``.pomdpx`` reader: random factored models against a brute-force flattening, the given models
against their ``.pomdp`` twins, mixed observability, and one-line errors for malformed files."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from pomdpx_writer import random_factored

import beliefplan
from beliefplan.errors import ParseError
from domains.pomdp_file import data_path, parse_pomdpx, read_model, read_pomdp, read_pomdpx
from domains.pomdp_file.pomdpx import MAX_TABLE_CELLS

#: The standard models of issue 21 (outside the repository; tests that need them skip without).
MODELS = Path(__file__).resolve().parents[3].parent / "shared" / "pomdp-models"
needs_models = pytest.mark.skipif(not MODELS.is_dir(), reason=f"the standard models are not in {MODELS}")


def _dense(mats) -> np.ndarray:
    return np.stack([m.toarray() for m in mats])


# ----------------------------------------------------------- against a brute-force flattening
_FEW = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
_MANY = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check_flat_model_is_the_product_of_the_tables(m):
    flat = parse_pomdpx(m.text().encode(), path="random.pomdpx").flatten(carry_observed="never")
    want = m.flat()
    np.testing.assert_allclose(_dense(flat.T), want["T"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(_dense(flat.O), want["O"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(flat.reward, want["R"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(flat.start, want["start"], rtol=0, atol=1e-12)
    assert flat.discount == m.discount
    # the model reads the same through the domain, rewards as negative costs
    problem = flat.to_pomdp()
    np.testing.assert_allclose(problem.C, -want["R"], atol=1e-9)


@_FEW
@given(random_factored())
def test_the_flat_model_is_the_product_of_the_tables(m):
    check_flat_model_is_the_product_of_the_tables(m)


@pytest.mark.slow
@_MANY
@given(random_factored())
def test_the_flat_model_is_the_product_of_the_tables_many(m):
    check_flat_model_is_the_product_of_the_tables(m)


@_FEW
@given(random_factored())
def test_carried_observations_reveal_the_fully_observed_variables(m):
    check_carried_observations(m)


@pytest.mark.slow
@_MANY
@given(random_factored())
def test_carried_observations_reveal_the_fully_observed_variables_many(m):
    check_carried_observations(m)


def check_carried_observations(m):
    """With ``carry_observed`` the flat observation pins x' down; "auto" carries only where needed."""
    spec = parse_pomdpx(m.text().encode(), path="random.pomdpx")
    plain = spec.flatten(carry_observed="never")
    auto = spec.flatten(carry_observed="auto")
    always = spec.flatten(carry_observed="always")
    observed = [k for k, (_, _, full) in enumerate(m.svars) if full]
    if not observed:
        assert plain.observed is None and not always.carried
        return
    x = plain.observed
    assert x is not None
    for flat in (always, auto if auto.carried else None):
        if flat is None:
            continue
        # every observation column belongs to one x': the column of (o, x') is zero elsewhere
        for Oa, Pa in zip(flat.O, plain.O):
            Oa = Oa.toarray()
            for col in range(Oa.shape[1]):
                assert np.unique(x[Oa[:, col] > 0]).size <= 1
            # summed over x', the carried observation is the file's
            base = np.zeros_like(Pa.toarray())
            for col, name in enumerate(flat.observations):
                o = plain.observations.index(name.split("|")[0])
                base[:, o] += Oa[:, col]
            np.testing.assert_allclose(base, Pa.toarray(), atol=1e-12)
    if not auto.carried:  # then x' = g(x, a, o) on the support, checked by brute force
        want = m.flat()
        for a in range(want["T"].shape[0]):
            for s, _, o in zip(*np.nonzero(want["T"][a][:, :, None] * want["O"][a][None, :, :])):
                # every s2 reachable with o from any state of the same x has the same x'
                others = np.nonzero(want["T"][a][x == x[s]].sum(axis=0) * want["O"][a][:, o])[0]
                assert np.unique(x[others]).size == 1


# ----------------------------------------------------------- the given models
def test_the_shipped_tiger_pomdpx_is_tiger_95():
    a = read_pomdp(data_path("tiger.95.pomdp")).sparse_arrays()
    b = read_pomdpx(data_path("tiger.95.pomdpx")).sparse_arrays()
    for x, y in ((a.T, b.T), (a.O, b.O)):
        np.testing.assert_array_equal(_dense(x), _dense(y))
    np.testing.assert_array_equal(a.C, b.C)
    np.testing.assert_array_equal(a.start, b.start)
    assert a.discount == b.discount and b.observed is None


def _twin(name: str):
    return read_pomdp(MODELS / f"{name}.pomdp"), read_pomdpx(MODELS / f"{name}.pomdpx")


def _differences(a, b) -> list[tuple[int, int]]:
    """The (action, state) rows where the two models' transitions differ by more than 1e-12."""
    out = []
    for k, (x, y) in enumerate(zip(a.sparse_arrays().T, b.sparse_arrays().T)):
        d = abs(x - y).tocoo()
        out += [(k, int(r)) for r in np.unique(d.row[d.data > 1e-12])]
    return out


def _assert_same_but_T(a, b) -> None:
    A, B = a.sparse_arrays(), b.sparse_arrays()
    assert (A.n_states, A.n_actions, A.n_observations) == (B.n_states, B.n_actions, B.n_observations)
    names = [[x.name for x in m.actions(m.initial_belief, None)] for m in (a, b)]
    if not names[0][0].isdigit():  # a .pomdp that numbers its actions is compared by index
        assert names[0] == names[1]
    np.testing.assert_allclose(_dense(A.O), _dense(B.O), rtol=0, atol=1e-12)
    np.testing.assert_allclose(A.C, B.C, rtol=0, atol=1e-12)
    np.testing.assert_allclose(A.start, B.start, rtol=0, atol=1e-12)
    assert A.discount == B.discount


@needs_models
@pytest.mark.parametrize("name", ["Tiger", "Hallway2"])
def test_each_twin_gives_the_same_model(name):
    """States, actions and observations in the same order (the .pomdp numbers what the .pomdpx names)."""
    a, b = _twin(name)
    _assert_same_but_T(a, b)
    assert _differences(a, b) == []


#: Where the two TagAvoid files that SARSOP ships disagree: the target's move out of these states
#: (robot cell, target cell) under the four moves; Catch agrees.  Each pair is (the .pomdp's, the
#: .pomdpx's) probabilities of the target's end cells, read from the files themselves, e.g.
#: TagAvoid.pomdp lines 2657-2659 ("T: North : s589 : s579 0.25" ...) against TagAvoid.pomdpx
#: lines 8178-8189 ("* Srv3rh9 Ttv3th9 Ttv3th9" 0.6 ...).
TAG_DISAGREES = {
    589: ({"Ttv4th9": 0.25, "Ttv3th8": 0.25, "Ttv3th9": 0.5},
          {"Ttv4th9": 0.2, "Ttv3th8": 0.2, "Ttv3th9": 0.6}),
    773: ({"Ttv2th5": 0.2, "Ttv1th5": 0.6, "Ttv1th7": 0.2}, {"Ttv2th5": 0.2, "Ttv1th5": 0.6, "Ttv0th5": 0.2}),
    834: ({"Ttv2th6": 0.2, "Ttv1th5": 0.2, "Ttv1th6": 0.4, "Ttv1th7": 0.2},
          {"Ttv2th6": 0.4, "Ttv1th5": 0.2, "Ttv1th6": 0.2, "Ttv1th7": 0.2}),
    837: ({"Ttv1th6": 1 / 6, "Ttv0th5": 1 / 6, "Ttv0th6": 0.5, "Ttv0th7": 1 / 6},
          {"Ttv1th6": 0.2, "Ttv0th5": 0.2, "Ttv0th6": 0.4, "Ttv0th7": 0.2}),
}


@needs_models
@pytest.mark.slow
def test_the_tagavoid_twins_agree_but_where_the_two_files_differ():
    """Same states (robot-major), actions, observations, rewards and start; the transitions agree in
    every row but the 16 where the files themselves disagree (TAG_DISAGREES)."""
    a, b = _twin("TagAvoid")
    _assert_same_but_T(a, b)
    assert b.state_names[:2] == ("Srv4rh0,Ttv4th0", "Srv4rh0,Ttv4th1") and a.state_names[:2] == ("s0", "s1")
    assert _differences(a, b) == [(k, s) for k in range(4) for s in sorted(TAG_DISAGREES)]
    for s, (in_pomdp, in_pomdpx) in TAG_DISAGREES.items():
        for model, want in ((a, in_pomdp), (b, in_pomdpx)):
            row = model.sparse_arrays().T[0][s]  # North: the robot's move is the same in both
            got = {b.state_names[c].split(",")[1]: v for c, v in zip(row.indices, row.data)}
            assert got == pytest.approx(want, abs=1e-6)


@needs_models
@pytest.mark.slow
@pytest.mark.parametrize("name", ["RockSample_7_8", "RockSample_11_11", "TagAvoid", "Hallway2", "Tiger"])
def test_every_given_pomdpx_loads(name):
    t0 = time.perf_counter()
    m = read_model(MODELS / f"{name}.pomdpx")
    assert time.perf_counter() - t0 < 60
    arrays = m.sparse_arrays()
    want = {"RockSample_7_8": (50 * 2**8, 13, 2), "RockSample_11_11": (122 * 2**11, 16, 2),
            "TagAvoid": (870, 5, 30), "Hallway2": (92, 5, 17), "Tiger": (2, 3, 2)}[name]
    assert (arrays.n_states, arrays.n_actions, arrays.n_observations) == want
    if name.startswith("RockSample") or name == "TagAvoid":
        assert arrays.observed is not None and arrays.observed.shape == (want[0],)
    else:
        assert arrays.observed is None


# ----------------------------------------------------------- malformed files
_GOOD = data_path("tiger.95.pomdpx").read_text()


def _edit(old: str, new: str) -> str:
    assert old in _GOOD, old
    return _GOOD.replace(old, new, 1)


def _line(text: str, needle: str) -> int:
    return text[: text.index(needle)].count("\n") + 1


_BAD = [  # (id, text, the line (None: any), words in the message)
    ("truncated", _GOOD[: _GOOD.index("<ObsFunction>") + 40], None, ["truncated XML", "<ObsFunction>"]),
    ("not-xml", "discount: 0.95\n", 1, ["malformed XML"]),
    ("empty", "", 1, ["no XML element"]),
    ("doctype", '<?xml version="1.0"?>\n<!DOCTYPE lol [<!ENTITY a "aaaaaaaaaa">]>\n<pomdpx>&a;</pomdpx>',
     2, ["document type declaration"]),
    ("undefined-entity", _edit("<Discount>0.95</Discount>", "<Discount>&a;</Discount>"), None,
     ["undefined entity"]),
    ("wrong-root", "<pomdp/>", 1, ["root element is <pomdp>"]),
    ("unknown-var", _edit("<Parent>act tiger_1</Parent>", "<Parent>act tiger_2</Parent>"), None,
     ["unknown variable 'tiger_2'", "<CondProb> in <ObsFunction>"]),
    ("unknown-value", _edit("<Instance>listen *</Instance>", "<Instance>shout *</Instance>"), None,
     ["'shout'", "not a value of act", "<Func>"]),
    ("not-one", _edit("0.85 0.15 0.15 0.85", "0.85 0.15 0.15 0.75"), None,
     ["probabilities of hear given act=listen, tiger_1=tiger-right sum to 0.9", "expected 1"]),
    ("wrong-count", _edit("0.85 0.15 0.15 0.85", "0.85 0.15 0.15"), None,
     ["<ProbTable> has 3 numbers, expected 4"]),
    ("wrong-instance", _edit("<Instance>listen - -</Instance><ProbTable>0.85", "<Instance>listen -</Instance>"
                             "<ProbTable>0.85"), None, ["<Instance> 'listen -' has 2 words, expected 3"]),
    ("no-start",
     _GOOD[: _GOOD.index("  <InitialStateBelief>")] + _GOOD[_GOOD.index("  <StateTransitionFunction>"):],
     None, ["missing <InitialStateBelief>", "start belief"]),
    ("not-a-number", _edit("0.85 0.15 0.15 0.85", "0.85 0.l5 0.15 0.85"), None,
     ["expected a number", "'0.l5'"]),
    ("nan", _edit("0.85 0.15 0.15 0.85", "nan 0.15 0.15 0.85"), None, ["'nan'"]),
    ("huge-reward", _edit("<ValueTable>-1</ValueTable>", "<ValueTable>1e400</ValueTable>"), None,
     ["'1e400'", "out of range"]),
    ("bad-probability", _edit("0.85 0.15 0.15 0.85", "1.85 -0.85 0.15 0.85"), None,
     ["'1.85'", "not in [0, 1]"]),
    ("dd", _edit('<Parameter type="TBL">\n        <Entry><Instance>listen - -</Instance><ProbTable>identity',
                 '<Parameter type="DD">\n        <Entry><Instance>listen - -</Instance><ProbTable>identity'),
     None,
     ['type="DD"', "not supported"]),
    ("bad-discount", _edit("<Discount>0.95</Discount>", "<Discount>1.5</Discount>"), None,
     ["<Discount>", "(0, 1]"]),
    ("twice", _edit('<RewardVar vname="payoff"/>', '<RewardVar vname="hear"/>'), None,
     ["'hear' is declared twice"]),
    ("bad-identity", _edit("<Instance>listen - -</Instance><ProbTable>identity",
                           "<Instance>listen * -</Instance><ProbTable>identity"), None, ["'identity' needs"]),
    ("wrong-parent-kind", _edit("<Parent>act tiger_1</Parent>", "<Parent>act tiger_0</Parent>"), None,
     ["parent 'tiger_0' is a state variable's vnamePrev"]),
    ("missing-row", _edit("<Entry><Instance>open-right * *</Instance><ProbTable>0.5</ProbTable></Entry>", ""),
     None,
     ["no <Entry> gives the probabilities of tiger_1 given act=open-right, tiger_0=tiger-left"]),
]


@pytest.mark.parametrize(("case", "text", "line", "words"), _BAD, ids=[c[0] for c in _BAD])
def test_a_malformed_file_is_one_parse_error_naming_the_file_the_line_and_the_element(case, text, line,
                                                                                     words):
    with pytest.raises(ParseError) as info:
        parse_pomdpx(text.encode(), path="bad.pomdpx").flatten()
    msg = str(info.value)
    assert msg.startswith("bad.pomdpx:") and "\n" not in msg, msg
    assert info.value.line is not None and (line is None or info.value.line == line), msg
    for w in words:
        assert w in msg, msg


def test_the_line_of_an_error_is_the_element_that_has_it():
    text = _edit("0.85 0.15 0.15 0.85", "0.85 0.15 0.15 0.75")
    with pytest.raises(ParseError) as info:
        parse_pomdpx(text.encode(), path="bad.pomdpx").flatten()
    assert info.value.line == _line(text, "0.85 0.15 0.15 0.75")


def test_a_table_too_large_is_refused_before_it_is_built():
    vars_ = "".join(f'<StateVar vnamePrev="v{k}_0" vnameCurr="v{k}_1"><NumValues>16</NumValues></StateVar>'
                    for k in range(7))
    parents = " ".join(f"v{k}_0" for k in range(7))
    text = (f"<pomdpx><Discount>0.9</Discount><Variable>{vars_}<ActionVar vname='a'><NumValues>1</NumValues>"
            "</ActionVar><RewardVar vname='r'/></Variable><InitialStateBelief></InitialStateBelief>"
            f"<StateTransitionFunction><CondProb><Var>v0_1</Var><Parent>{parents}</Parent><Parameter>"
            "</Parameter></CondProb></StateTransitionFunction><RewardFunction/></pomdpx>")
    assert 16**8 > MAX_TABLE_CELLS
    t0 = time.perf_counter()
    with pytest.raises(ParseError, match=r"its table has 4,294,967,296 cells, more than the limit"):
        parse_pomdpx(text.encode(), path="big.pomdpx")
    assert time.perf_counter() - t0 < 1


def test_too_many_flat_states_are_refused_before_the_flat_model_is_built():
    vars_ = "".join(f'<StateVar vnamePrev="v{k}_0" vnameCurr="v{k}_1"><NumValues>64</NumValues></StateVar>'
                    for k in range(4))
    tables = "".join(f"<CondProb><Var>v{k}_{t}</Var><Parent>null</Parent><Parameter><Entry><Instance>-"
                     "</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb>"
                     for t in (0,) for k in range(4))
    trans = tables.replace("_0</Var>", "_1</Var>")
    text = (f"<pomdpx><Discount>0.9</Discount><Variable>{vars_}<ActionVar vname='a'><NumValues>2</NumValues>"
            f"</ActionVar><RewardVar vname='r'/></Variable><InitialStateBelief>{tables}</InitialStateBelief>"
            f"<StateTransitionFunction>{trans}</StateTransitionFunction><RewardFunction/></pomdpx>")
    spec = parse_pomdpx(text.encode(), path="wide.pomdpx")
    with pytest.raises(ParseError, match=r"^wide.pomdpx: the state variables make 16,777,216 flat states"):
        spec.flatten()


def test_the_command_line_plans_a_pomdpx_like_a_pomdp(tmp_path, capsys):
    from beliefplan.cli import main

    assert main(["plan", str(data_path("tiger.95.pomdpx")), "--horizon", "3", "--json"]) == 0
    got = capsys.readouterr().out
    assert main(["plan", str(data_path("tiger.95.pomdp")), "--horizon", "3", "--json"]) == 0
    want = capsys.readouterr().out
    import json

    a, b = json.loads(got), json.loads(want)
    assert a["expected_reward"] == pytest.approx(b["expected_reward"], abs=1e-12)
    assert a["first_action"] == b["first_action"]
    bad = tmp_path / "bad.POMDPX"
    bad.write_text(_edit("0.85 0.15 0.15 0.85", "0.85 0.15 0.15 0.75"))
    assert main(["plan", str(bad), "--horizon", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"beliefplan: error: {bad}:"), err
    missing = tmp_path / "none.pomdpx"
    assert main(["plan", str(missing)]) == 2
    assert "no such .pomdpx file" in capsys.readouterr().err


def test_a_plan_of_the_tiger_pomdpx_has_the_tiger_values():
    a = beliefplan.plan(read_pomdp(data_path("tiger.95.pomdp")), horizon=5)
    b = beliefplan.plan(read_pomdpx(data_path("tiger.95.pomdpx")), horizon=5)
    assert b.expected_reward == pytest.approx(a.expected_reward, abs=1e-12)
