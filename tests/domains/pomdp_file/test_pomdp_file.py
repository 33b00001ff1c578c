"""Tests of the Cassandra ``.pomdp`` reader (the package domains/pomdp_file)."""

from __future__ import annotations

import math
import os
import tempfile
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import beliefplan
from beliefplan.errors import BeliefPlanError, ParseError
from domains.pomdp_file import (
    MAX_ABS_VALUE,
    MAX_ACTIONS,
    MAX_BOUND_WORK,
    MAX_FILE_BYTES,
    MAX_MEMORY,
    MAX_NONZEROS,
    MAX_OBSERVATIONS,
    MAX_STATES,
    PomdpSpec,
    data_path,
    make_pomdp_file,
    memory_needed,
    nonzero_budget,
    parse_pomdp,
    read_pomdp,
)

TIGER = data_path("tiger.95.pomdp")
MACHINE = data_path("machine-repair.pomdp")


def parse(text: str, path: str | None = None) -> PomdpSpec:
    return parse_pomdp(textwrap.dedent(text), path=path)


HEAD2 = """\
discount: 0.9
values: reward
states: a b
actions: go stay
observations: x y
"""


# --------------------------------------------------------------- the forms
def test_counts_give_index_names_and_cost_values():
    spec = parse(
        """
        discount: 0.5
        values: cost
        states: 3
        actions: 2
        observations: 1
        T: * identity
        O: * uniform
        R: 1 : 2 : * : * 4.5
        """
    )
    assert spec.states == ("0", "1", "2")
    assert spec.actions == ("0", "1")
    assert spec.observations == ("0",)
    assert spec.values == "cost" and not spec.rewards
    assert spec.discount == 0.5
    np.testing.assert_array_equal(spec.cost, [[0, 0, 0], [0, 0, 4.5]])
    m = spec.to_pomdp()
    assert not m.rewards and np.array_equal(m.C, spec.cost)


def test_names_entries_rows_and_matrices():
    spec = parse(
        HEAD2
        + """
        T: go : a : b 1.0
        T: go : b
        0.25 0.75
        T: stay
        1 0
        0 1
        O: go
        0.5 0.5
        0.1 0.9
        O: stay : a : x 1
        O: stay : b : y 1.0
        R: go : a : b : x 3
        R: go : b : a
        1 2
        R: stay : a
        1 2
        3 4
        """
    )
    np.testing.assert_array_equal(spec.T[0], [[0, 1], [0.25, 0.75]])
    np.testing.assert_array_equal(spec.T[1], np.eye(2))
    np.testing.assert_array_equal(spec.O[0], [[0.5, 0.5], [0.1, 0.9]])
    np.testing.assert_array_equal(spec.O[1], np.eye(2))
    assert spec.R[0, 0, 1, 0] == 3 and spec.R[0, 0, 1, 1] == 0
    np.testing.assert_array_equal(spec.R[0, 1, 0], [1, 2])
    np.testing.assert_array_equal(spec.R[1, 0], [[1, 2], [3, 4]])
    # r(a, s) = sum_s' T(s, a, s') sum_o O(s', a, o) R(s, a, s', o), written out by hand
    r_go_a = 1.0 * (0.1 * 3 + 0.9 * 0)  # go from a lands in b, which shows x w.p. 0.1
    r_go_b = 0.25 * (0.5 * 1 + 0.5 * 2) + 0.75 * 0
    r_stay_a = 1.0 * (1.0 * 1 + 0.0 * 2)  # stay in a, observe x
    np.testing.assert_allclose(spec.immediate, [[r_go_a, r_go_b], [r_stay_a, 0.0]])
    np.testing.assert_allclose(spec.cost, -spec.immediate)
    assert spec.rewards


def test_wildcards_identity_uniform_and_override_order():
    spec = parse(
        HEAD2
        + """
        T: * uniform
        T: stay identity        # overrides the wildcard for 'stay'
        T: go : * : a 1         # sets column a ...
        T: go : * : b 0         # ... and clears b for every start state
        O: * : * uniform
        O: go : * : x 0.75
        O: go : * : y 0.25
        R: * : * : * : * -1
        R: * : b : * : * 2      # later entries win
        """
    )
    np.testing.assert_array_equal(spec.T[0], [[1, 0], [1, 0]])
    np.testing.assert_array_equal(spec.T[1], np.eye(2))
    np.testing.assert_array_equal(spec.O[0], [[0.75, 0.25], [0.75, 0.25]])
    np.testing.assert_array_equal(spec.O[1], np.full((2, 2), 0.5))
    np.testing.assert_array_equal(spec.immediate, [[-1, 2], [-1, 2]])


def test_layout_is_free_and_comments_are_ignored():
    spec = parse(
        """
        # a comment line
        discount:0.9 values:reward   # two on a line
        states:a b actions:go
        observations:
          x
        T:go:a:b 1 T:go:b:b
        1.0
        O:go
        uniform R:go:*:*:* 5
        """
    )
    np.testing.assert_array_equal(spec.T[0], [[0, 1], [0, 1]])
    np.testing.assert_array_equal(spec.cost, [[-5, -5]])


def test_indices_may_name_declared_entities():
    spec = parse(HEAD2 + "T: 0 identity\nT: 1 : 1 : 0 1\nT: stay : a : a 1\nO: * uniform\n")
    np.testing.assert_array_equal(spec.T[1], [[1, 0], [1, 0]])


@pytest.mark.parametrize(
    ("start", "expected"),
    [
        ("", [1 / 3, 1 / 3, 1 / 3]),
        ("start: uniform", [1 / 3, 1 / 3, 1 / 3]),
        ("start: 0.2 0.3 0.5", [0.2, 0.3, 0.5]),
        ("start: c", [0, 0, 1]),
        ("start include: a c", [0.5, 0, 0.5]),
        ("start exclude: a", [0, 0.5, 0.5]),
        ("start include: 1", [0, 1, 0]),
    ],
)
def test_start_forms(start, expected):
    head = "discount: 1\nstates: a b c\nactions: 1\nobservations: 1\n"
    text = f"{head}{start}\nT: 0 identity\nO: 0 uniform\n"
    np.testing.assert_allclose(parse_pomdp(text).start, expected)


def test_rows_are_renormalized_within_tolerance():
    spec = parse(HEAD2 + "T: * \n0.333333 0.666666\n0 1\nO: * uniform\n")
    assert abs(spec.T[0, 0].sum() - 1.0) < 1e-15
    read_only = spec.T
    with pytest.raises(ValueError):
        read_only[0, 0, 0] = 1.0


# ------------------------------------------------------------ the examples
def test_tiger_file_arrays_match_the_published_problem():
    spec = parse_pomdp(TIGER.read_text(), path=TIGER)
    assert spec.name == "tiger.95"
    assert spec.actions == ("listen", "open-left", "open-right")
    assert spec.discount == 0.95 and spec.rewards
    np.testing.assert_array_equal(spec.immediate, [[-1, -1], [-100, 10], [10, -100]])


def test_read_and_make_name_the_problem_after_the_stem():
    m = read_pomdp(TIGER)
    assert isinstance(m, beliefplan.DiscretePOMDP) and m.name == "tiger.95" and m.rewards
    assert m.D is None
    m2 = beliefplan.make("pomdp-file", path=str(MACHINE))
    assert m2.name == "machine-repair" and not m2.rewards
    assert make_pomdp_file(path=str(MACHINE)).discount == 0.9
    spec = beliefplan.registry()["pomdp-file"]
    assert spec.description.startswith("A finite POMDP read from a Cassandra .pomdp file")


def _exact_dp(T, O, r, gamma, b, h, best):  # noqa: E741
    """Finite-horizon value over every observation sequence (V_0 = 0), no memo."""
    if h == 0:
        return 0.0
    values = []
    for a in range(T.shape[0]):
        pred = b @ T[a]
        v = float(b @ r[a])
        for o in range(O.shape[2]):
            joint = pred * O[a][:, o]
            p = joint.sum()
            if p > 0:
                v += gamma * p * _exact_dp(T, O, r, gamma, joint / p, h - 1, best)
        values.append(v)
    return best(values)


# The tiger problem as published (Kaelbling, Littman & Cassandra 1998), typed in by hand.
_TIGER_T = np.array([np.eye(2), np.full((2, 2), 0.5), np.full((2, 2), 0.5)])
_TIGER_O = np.array([[[0.85, 0.15], [0.15, 0.85]], np.full((2, 2), 0.5), np.full((2, 2), 0.5)])
_TIGER_R = np.array([[-1.0, -1.0], [-100.0, 10.0], [10.0, -100.0]])


@pytest.mark.parametrize("h", range(1, 7))
def test_tiger_known_answer_and_tiger_reset(h):
    want = _exact_dp(_TIGER_T, _TIGER_O, _TIGER_R, 0.95, np.array([0.5, 0.5]), h, max)
    got = beliefplan.plan(read_pomdp(TIGER), horizon=h, hill_climb=False)
    assert got.expected_reward == pytest.approx(want, abs=1e-9)
    ref = beliefplan.plan(beliefplan.make("tiger-reset"), horizon=h, hill_climb=False)
    assert got.expected_cost == pytest.approx(ref.expected_cost, abs=1e-9)


def test_tiger_file_equals_tiger_reset_arrays():
    a, b = read_pomdp(TIGER), beliefplan.make("tiger-reset")
    for name in ("T", "O", "C"):  # tiger-reset computes 1 - 0.85
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-15)
    assert a.discount == b.discount and a.state_names == b.state_names


@pytest.mark.parametrize("h", [1, 3, 5])
def test_machine_repair_known_answer_in_costs(h):
    T = np.array([[[0.9, 0.1], [0, 1]], [[0.9, 0.1], [0, 1]], [[1, 0], [1, 0]]])
    O = np.array([np.full((2, 2), 0.5), [[0.8, 0.2], [0.3, 0.7]], np.full((2, 2), 0.5)])  # noqa: E741
    c = np.array([[0.0, 10.0], [1.0, 1.0], [4.0, 4.0]])
    want = _exact_dp(T, O, c, 0.9, np.array([0.8, 0.2]), h, min)
    got = beliefplan.plan(read_pomdp(MACHINE), horizon=h, hill_climb=False)
    assert got.expected_cost == pytest.approx(want, abs=1e-9)
    assert got.expected_reward is None


# ------------------------------------------------- round trip (hypothesis)
_RESERVED = {"discount", "values", "states", "actions", "observations", "start"}
_RESERVED |= {"T", "O", "R", "uniform", "identity", "include", "exclude"}
_names = st.builds(
    lambda head, tail: head + tail,
    st.sampled_from("abcxyzTOR"),
    st.text(alphabet="ab01_-T", max_size=4),
).filter(lambda s: s not in _RESERVED)


@st.composite
def _stochastic(draw, rows, cols):
    w = draw(hnp.arrays(np.int64, (rows, cols), elements=st.integers(0, 6))).astype(float)
    w[np.arange(rows), draw(hnp.arrays(np.int64, rows, elements=st.integers(0, cols - 1)))] += 1
    return w / w.sum(axis=1, keepdims=True)


@st.composite
def random_pomdps(draw):
    S, A, Z = draw(st.integers(1, 4)), draw(st.integers(1, 3)), draw(st.integers(1, 3))
    named = draw(st.booleans())

    def names(n):
        if not named:
            return tuple(str(i) for i in range(n))
        return tuple(draw(st.lists(_names, min_size=n, max_size=n, unique=True)))

    values = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
    return {
        "states": names(S),
        "actions": names(A),
        "observations": names(Z),
        "named": named,
        "discount": draw(st.integers(1, 100)) / 100,
        "values": draw(st.sampled_from(["reward", "cost"])),
        "start": draw(_stochastic(1, S))[0],
        "T": np.array([draw(_stochastic(S, S)) for _ in range(A)]),
        "O": np.array([draw(_stochastic(S, Z)) for _ in range(A)]),
        "R": draw(hnp.arrays(np.float64, (A, S, S, Z), elements=values)),
        "forms": {k: draw(st.sampled_from(["entry", "row", "matrix"])) for k in "TOR"},
        "junk_first": draw(st.booleans()),
        "compact": draw(st.booleans()),
    }


def write_pomdp(p) -> str:
    """Write ``p`` (from :func:`random_pomdps`) as .pomdp text in the chosen forms."""
    sep = ":" if p["compact"] else " : "
    st_, ac, ob = p["states"], p["actions"], p["observations"]
    decl = (lambda n: " ".join(n)) if p["named"] else (lambda n: str(len(n)))
    row = " ".join
    out = [
        f"discount: {p['discount']!r}",
        f"values: {p['values']}",
        f"states: {decl(st_)}",
        f"actions: {decl(ac)}",
        f"observations: {decl(ob)}",
        "start: " + row(repr(float(v)) for v in p["start"]),
    ]
    if p["junk_first"]:  # overridden below: later entries win
        out += ["T: * uniform", "O: * : * uniform", "R: * : * : * : * 12345", "# junk done"]
    for table, cols in (("T", st_), ("O", ob)):
        arr, form = p[table], p["forms"][table]
        for a, an in enumerate(ac):
            if form == "matrix":
                out.append(f"{table}{sep}{an}")
                out += [row(repr(float(v)) for v in r) for r in arr[a]]
                continue
            for s, sn in enumerate(st_):
                if form == "row":
                    out.append(f"{table}{sep}{an}{sep}{sn}")
                    out.append(row(repr(float(v)) for v in arr[a, s]))
                else:
                    out += [
                        f"{table}{sep}{an}{sep}{sn}{sep}{cn} {float(arr[a, s, c])!r}"
                        for c, cn in enumerate(cols)
                    ]
    form = p["forms"]["R"]
    for a, an in enumerate(ac):
        for s, sn in enumerate(st_):
            if form == "matrix":
                out.append(f"R{sep}{an}{sep}{sn}")
                out += [row(repr(float(v)) for v in r) for r in p["R"][a, s]]
                continue
            for s2, s2n in enumerate(st_):
                if form == "row":
                    out.append(f"R{sep}{an}{sep}{sn}{sep}{s2n}")
                    out.append(row(repr(float(v)) for v in p["R"][a, s, s2]))
                else:
                    out += [
                        f"R{sep}{an}{sep}{sn}{sep}{s2n}{sep}{on} {float(p['R'][a, s, s2, o])!r}"
                        for o, on in enumerate(ob)
                    ]
    return "\n".join(out) + "\n"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_pomdps())
def test_write_then_parse_round_trips(p):
    spec = parse_pomdp(write_pomdp(p), path="random.pomdp")
    assert (spec.states, spec.actions, spec.observations) == (
        p["states"],
        p["actions"],
        p["observations"],
    )
    assert spec.discount == p["discount"] and spec.values == p["values"]
    for name in ("start", "T", "O"):
        np.testing.assert_allclose(getattr(spec, name), p[name], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(spec.R, p["R"])
    m = spec.to_pomdp()
    r = np.einsum("ast,ato,asto->as", p["T"], p["O"], p["R"])
    np.testing.assert_allclose(m.C, -r if p["values"] == "reward" else r, atol=1e-9)


# ----------------------------------------------------------- malformed files
_GOOD = """\
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: tiger-left tiger-right
T: listen
identity
T: open-left uniform
T: open-right uniform
O: listen
0.85 0.15
0.15 0.85
O: open-left : * uniform  O: open-right uniform
R: listen : * : * : * -1
"""


def _lines():
    return _GOOD.splitlines()


def _edit(line, new):
    lines = _lines()
    lines[line - 1] = new
    return "\n".join(lines) + "\n"


def test_good_base_text_parses():
    parse_pomdp(_GOOD)


_BAD = [  # (id, text, expected line or None for the last line, words in the message)
    ("bad-number", _edit(11, "0.85 0.l5"), 11, ["'0.l5'", "expected a number"]),
    ("bad-discount", _edit(1, "discount: 0.9x"), 1, ["'0.9x'", "discount"]),
    ("row-too-long", _edit(12, "0.15 0.80 0.05"), 12, ["row of 3 numbers", "expected 2"]),
    ("row-too-short", _edit(11, "0.85"), 11, ["row of 1 number in", "expected 2"]),
    ("too-many", _edit(12, "0.15 0.85 0.1 0.9"), 12, ["too many numbers", "found 6"]),
    (
        "unknown-state",
        _edit(14, "R: listen : tiger-middle : * : * -1"),
        14,
        ["unknown state 'tiger-middle'", "tiger-left"],
    ),
    ("unknown-action", _edit(8, "T: open-middle uniform"), 8, ["unknown action 'open-middle'"]),
    (
        "unknown-observation",
        _edit(14, "R: listen : * : * : heard-it -1"),
        14,
        ["unknown observation 'heard-it'"],
    ),
    (
        "not-summing",
        _edit(12, "0.15 0.80"),
        12,
        ["O: listen : tiger-right", "sums to", "must sum to 1"],
    ),
    (
        "row-never-given",
        _GOOD.replace("T: open-right uniform\n", "T: open-right : tiger-left uniform\n"),
        None,
        ["T: open-right : tiger-right", "never given"],
    ),
    ("probability-range", _edit(11, "1.5 -0.5"), 11, ["'1.5'", "not in [0, 1]"]),
    ("missing-discount", _edit(1, "# no discount"), 6, ["missing 'discount:'"]),
    ("missing-states", _edit(3, ""), 6, ["missing 'states:'"]),
    ("truncated-matrix", _edit(12, "0.15"), 12, ["truncated 2x2 matrix", "found 3"]),
    ("truncated-entry", _GOOD + "R: listen : *", 15, ["unexpected end of file"]),
    ("values", _edit(2, "values: utility"), 2, ["'utility'", "'reward' or 'cost'"]),
    ("index-range", _edit(6, "T: 7 identity"), 6, ["action index 7 out of range"]),
    ("bad-section-preamble", _edit(6, "Q: listen"), 6, ["unknown section 'Q:'"]),
    ("bad-section-body", _GOOD + "Q: listen\n", 15, ["found 'Q'", "expected a section"]),
    ("late-preamble", _GOOD + "states: 4\n", 15, ["'states' after the first"]),
    ("dup-name", _edit(3, "states: tiger-left tiger-left"), 3, ["declared twice"]),
    ("bad-word", _edit(7, "uniformly"), 7, ["'uniformly'", "expected a number"]),
]


@pytest.mark.parametrize(("text", "line", "words"), [c[1:] for c in _BAD], ids=[c[0] for c in _BAD])
def test_malformed_files_name_line_and_token(text, line, words):
    with pytest.raises(ParseError) as info:
        parse_pomdp(text, path="bad.pomdp")
    err = info.value
    assert err.path == "bad.pomdp"
    if line is None:
        line = len(text.splitlines())
    assert err.line == line, str(err)
    msg = str(err)
    assert msg.startswith(f"bad.pomdp:{line}:")
    for w in words:
        assert w in msg, msg


def test_empty_text_reports_missing_preamble():
    with pytest.raises(ParseError, match="missing 'discount:'"):
        parse_pomdp("# nothing here\n")


def test_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "nope.pomdp"
    with pytest.raises(ParseError) as info:
        beliefplan.make("pomdp-file", path=str(missing))
    assert info.value.path == str(missing) and str(missing) in str(info.value)
    with pytest.raises(BeliefPlanError):
        make_pomdp_file(path=42)


def test_read_from_a_written_file(tmp_path):
    f = tmp_path / "two.pomdp"
    f.write_text(HEAD2 + "T: * identity\nO: * uniform\nR: go : * : * : * 1\n")
    m = read_pomdp(f)
    assert m.name == "two"
    p = beliefplan.plan(m, horizon=3, hill_climb=False)
    assert p.expected_reward == pytest.approx(1 + 0.9 + 0.81)
    assert math.isclose(p.discount, 0.9)


def test_crlf_line_endings_and_tabs():
    text = HEAD2.replace("\n", "\r\n").replace(" ", "\t") + "T:\t*\tidentity\r\nO: * uniform\r\n"
    np.testing.assert_array_equal(parse_pomdp(text).T[0], np.eye(2))


@pytest.mark.parametrize("name", ["tiger.95.pomdp", "machine-repair.pomdp"])
def test_example_files_pass_the_conformance_checks(name):
    testing = pytest.importorskip("beliefplan.testing")
    testing.check_domain(read_pomdp(data_path(name)))


# ------------------------------------- limits, bad numbers and bad bytes (issue 14)
def _peak_bytes(fn) -> int:
    """The most memory Python allocated while ``fn()`` ran."""
    tracemalloc.start()
    try:
        fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize(
    ("count", "shown"),
    [
        ("100000000", "100000000"),
        ("99999999999999999999999", "99999999999999999999999"),
        ("2000000", "2000000"),
        ("9" * 5000, "(5000 digits)"),
    ],
)
def test_a_huge_count_fails_at_its_line_before_anything_is_built(count, shown):
    text = f"discount: 0.9\n# the states\nstates: {count}\nactions: 3\nobservations: 2\nT: * identity\n"
    err = None

    def parse_it():
        nonlocal err
        with pytest.raises(ParseError) as info:
            parse_pomdp(text, path="big.pomdp")
        err = info.value

    assert _peak_bytes(parse_it) < 2**20  # no names, no arrays
    assert err is not None and err.line == 3
    msg = str(err)
    assert msg.startswith("big.pomdp:3: states: ") and shown in msg
    assert f"limit of {MAX_STATES:,} states" in msg


@pytest.mark.parametrize(
    ("kind", "limit"), [("actions", MAX_ACTIONS), ("observations", MAX_OBSERVATIONS)]
)
def test_each_count_has_its_limit(kind, limit):
    head = "discount: 0.9\nstates: 1\nactions: 1\nobservations: 1\n".replace(
        f"{kind}: 1", f"{kind}: {limit + 1}"
    )
    with pytest.raises(ParseError, match=rf"^x.pomdp:\d: {kind}: {limit + 1} is more than the limit"):
        parse_pomdp(head + "T: * identity\n", path="x.pomdp")


def test_a_model_too_large_fails_at_the_line_that_makes_it_so():
    # 20,000 states are allowed alone; with 64 actions and 64 observations the model needs
    # more than MAX_MEMORY with the fewest non-zeros a file can have
    assert memory_needed(20_000, 1, 1) <= MAX_MEMORY < memory_needed(20_000, 64, 64)
    text = "discount: 0.9\nstates: 20000\nobservations: 64\nactions: 64\nT: * identity\n"
    with pytest.raises(ParseError) as info:
        _peak_bytes(lambda: parse_pomdp(text, path="big.pomdp"))
    msg = str(info.value)
    assert info.value.line == 4 and msg.startswith("big.pomdp:4: actions: 64 makes the model too large")
    assert "20,000 states, 64 actions, 64 observations need about 5.39 GiB with the fewest non-zeros" in msg
    assert "more than the limit of 1 GiB" in msg
    names = " ".join(f"s{i}" for i in range(20_000))  # a list of names is checked the same way
    with pytest.raises(ParseError, match=r"^big.pomdp:4: states: 20000 names makes the model too large"):
        parse_pomdp(f"discount: 0.9\nactions: 64\nobservations: 64\nstates: {names}\n", path="big.pomdp")


def test_planning_too_slow_fails_at_the_line_that_makes_it_so():
    text = "discount: 0.9\nstates: 2000\nobservations: 1\nactions: 1000\nT: * identity\n"
    assert 1000 * 1000 * 2000 > MAX_BOUND_WORK
    with pytest.raises(ParseError, match=r"^big.pomdp:4: actions: 1000 makes planning too slow: 2,000 "
                                         r"states, 1,000 actions, 1 observations make the planner's "
                                         r"bounds 2,000,000,000 multiply-adds per step"):
        parse_pomdp(text, path="big.pomdp")


def test_memory_needed_counts_by_hand():
    S, A, Z = 5, 3, 2  # small: the planner's dense products and bounds count too
    entries = S * (A * (10 + 7 * Z) + Z * Z + 10) + A * A * Z + A * S * (2 * S * Z + S + Z + 2)
    assert memory_needed(S, A, Z) == 8 * entries
    S, A, Z = 20_000, 5, 30  # large: the planner works sparse
    assert memory_needed(S, A, Z) == 8 * (S * (A * (10 + 7 * Z) + Z * Z + 10) + A * A * Z)
    assert memory_needed(1, 10_000, 256) > MAX_MEMORY  # branch-and-bound's A^2 Z alone: 191 GiB
    assert memory_needed(2, 3, 2) < memory_needed(3, 3, 2) < memory_needed(3, 4, 2) < memory_needed(3, 4, 3)


def test_too_many_non_zeros_fail_at_the_entry_that_makes_them():
    n = 3500  # 3,500 x 3,500 = 12.25 million cells: more than the room this shape leaves
    budget = nonzero_budget(n, 1, 1)
    assert 2 * n < budget < n * n
    head = f"discount: 0.9\nstates: {n}\nactions: 1\nobservations: 1\n"
    text = head + "T: * identity\nT: * uniform\n"
    with pytest.raises(ParseError) as info:
        _peak_bytes(lambda: parse_pomdp(text, path="dense.pomdp"))
    msg = str(info.value)
    assert info.value.line == 6
    assert msg.startswith("dense.pomdp:6: T: this entry makes the T and O tables hold")
    assert f"12,250,000 numbers, more than the {budget:,} non-zeros this file's shape leaves room for" in msg
    # cells count as they come, and a row-level entry that replaces rows gives their numbers back
    ok = head + "T: * identity\n" * 50 + "O: * uniform\n"
    assert parse_pomdp(ok).nnz == 2 * n
    cells = head + "T: 0 : * : 0 0.5\n"
    with pytest.raises(ParseError, match=r"^c.pomdp:\d+: T: this entry makes the T and O tables hold"):
        parse_pomdp(cells + "T: 0 : * : 1 0.5\n" * (budget // n), path="c.pomdp")
    assert nonzero_budget(2, 3, 2) == MAX_NONZEROS


@pytest.mark.parametrize("word", ["1e400", "-1e400", "1e101", "-1e101", "1e308"])
@pytest.mark.parametrize(
    "entry",
    ["R: listen : * : * : * {w}", "R: listen : * : *\n0 {w}", "R: listen : tiger-left\n1 2\n3 {w}"],
    ids=["entry", "row", "matrix"],
)
def test_a_reward_beyond_the_limit_fails_at_its_token(word, entry):
    text = _GOOD + entry.format(w=word) + "\n"
    line = text.splitlines().index(next(x for x in text.splitlines() if word in x)) + 1
    with pytest.raises(ParseError) as info:
        parse_pomdp(text, path="bad.pomdp")
    assert info.value.line == line
    assert str(info.value).startswith(f"bad.pomdp:{line}:") and f"'{word}' is out of range" in str(info.value)


def test_a_reward_at_the_limit_is_read_and_planned():
    m = read_pomdp_text(_GOOD.replace("-1\n", f"{MAX_ABS_VALUE:g}\n"))  # listening pays 1e100
    plan = beliefplan.plan(m, horizon=3)
    assert plan.expected_reward == pytest.approx(MAX_ABS_VALUE * (1 + 0.95 + 0.95**2), rel=1e-12)


@pytest.mark.parametrize("word", ["1e400", "-1e400", "nan", "inf", "-inf", "1.5", "-0.5"])
@pytest.mark.parametrize(
    "where",
    ["O: listen : tiger-left : tiger-left {w}", "O: listen : tiger-left\n{w} 0.5",
     "O: listen\n0.5 0.5\n0.5 {w}", "T: listen : tiger-left : tiger-right {w}", "start: {w} 0.5"],
    ids=["entry", "row", "matrix", "T-entry", "start"],
)
def test_a_probability_that_is_not_finite_or_outside_0_1_fails_at_its_token(word, where):
    text = _GOOD + where.format(w=word) + "\n"
    if where.startswith("start"):
        text = _GOOD.replace("T: listen\n", where.format(w=word) + "\nT: listen\n")
    line = next(i for i, x in enumerate(text.splitlines(), 1) if word in x.split())
    with pytest.raises(ParseError) as info:
        parse_pomdp(text, path="bad.pomdp")
    assert info.value.line == line and str(info.value).startswith(f"bad.pomdp:{line}:"), str(info.value)
    assert f"'{word}'" in str(info.value)


def test_a_start_entry_just_below_zero_is_clipped_like_a_row():
    spec = parse_pomdp(_GOOD.replace("T: listen\n", "start: 1.000005 -0.000005\nT: listen\n"))
    assert spec.start.tolist() == [1.0, 0.0]
    assert spec.to_pomdp().initial_belief.probs.tolist() == [1.0, 0.0]


@pytest.mark.parametrize("index", ["99999999999999999999", "9" * 5000])
def test_a_huge_index_is_out_of_range(index):
    with pytest.raises(ParseError, match=r"^bad.pomdp:15: action index .* out of range"):
        parse_pomdp(_GOOD + f"T: {index} identity\n", path="bad.pomdp")


def read_pomdp_text(text: str):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "t.pomdp"
        path.write_text(text)
        return read_pomdp(path)


def test_non_utf8_bytes_name_the_file_the_line_and_the_offset(tmp_path):
    f = tmp_path / "latin1.pomdp"
    data = _GOOD.encode().replace(b"R: listen", b"R: l\xe9sten")
    f.write_bytes(data)
    with pytest.raises(ParseError) as info:
        read_pomdp(f)
    offset = data.index(b"\xe9")
    assert info.value.path == str(f) and info.value.line == 14
    assert str(info.value) == f"{f}:14: not UTF-8 text: byte 0xe9 at offset {offset} cannot be decoded"


def test_a_bom_and_old_mac_line_ends_are_read(tmp_path):
    f = tmp_path / "mac.pomdp"
    f.write_bytes(b"\xef\xbb\xbf" + _GOOD.replace("\n", "\r").encode())
    np.testing.assert_array_equal(read_pomdp(f).T[0], np.eye(2))
    f.write_bytes(b"\xef\xbb\xbf" + _edit(11, "0.85 0.l5").replace("\n", "\r").encode())
    with pytest.raises(ParseError, match=r":11: expected a number"):
        read_pomdp(f)


def test_only_newlines_count_as_line_ends():
    """Form feeds and Unicode line separators are blanks, as an editor shows them: lines stay right."""
    text = _edit(11, "0.85 0.l5").replace("observations:", "observations:\x0c\x1c\u2028\x85")
    with pytest.raises(ParseError, match=r"^11: expected a number"):
        parse_pomdp(text)


def test_empty_folder_device_and_too_large_files_are_parse_errors(tmp_path):
    empty = tmp_path / "empty.pomdp"
    empty.write_bytes(b"\n  # only a comment\n")
    with pytest.raises(ParseError, match=rf"^{empty}:1: empty file"):
        read_pomdp(empty)
    folder = tmp_path / "folder.pomdp"
    folder.mkdir()
    with pytest.raises(ParseError, match=rf"^{folder}: is a folder, not a .pomdp file$"):
        read_pomdp(folder)
    big = tmp_path / "big.pomdp"
    with open(big, "wb") as fh:
        fh.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(ParseError, match=rf"^{big}: the file is larger than the limit of 16 MiB"):
        read_pomdp(big)
    if os.path.exists("/dev/zero"):  # endless: refused without reading (issue 23: regular files only)
        with pytest.raises(ParseError, match="is a device, not a .pomdp file"):
            read_pomdp("/dev/zero")


@pytest.mark.parametrize(
    ("case", "says"),
    [
        ("states-1e8", ":13: states: 100000000 is more than the limit of 1,000,000 states"),
        ("states-1e23", ":13: states: 99999999999999999999999 is more than the limit"),
        ("states-2e6", ":13: states: 2000000 is more than the limit"),
        ("reward-1e400", ":39: a value for R: '1e400' is out of range"),
        ("latin-1", ":37: not UTF-8 text: byte 0xe9 at offset"),
        ("empty", ":1: empty file"),
    ],
)
def test_the_cases_of_the_issue_give_one_line_on_the_command_line(tmp_path, capsys, case, says):
    from beliefplan.cli import main

    text = TIGER.read_bytes()
    data = {
        "states-1e8": text.replace(b"states: tiger-left tiger-right", b"states: 100000000"),
        "states-1e23": text.replace(b"states: tiger-left tiger-right", b"states: 99999999999999999999999"),
        "states-2e6": text.replace(b"states: tiger-left tiger-right", b"states: 2000000"),
        "reward-1e400": text.replace(b"-100", b"1e400", 1),
        "latin-1": text.replace(b"R: listen", b"R: l\xe9sten"),
        "empty": b"",
    }[case]
    f = tmp_path / f"{case}.pomdp"
    f.write_bytes(data)
    t0 = time.perf_counter()
    assert main(["plan", str(f), "--horizon", "2"]) == 2
    assert time.perf_counter() - t0 < 10
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"beliefplan: error: {f}{says}"), err


#: The corners of docs/pomdp-files.md ("Limits"): (S, A, Z, how the observations are given).
CORNERS = [(1_000_000, 1, 1, "uniform"), (628_000, 3, 2, "one"), (1843, 1, 256, "rows"),
           (46_310, 16, 16, "one"), (1, 10_000, 1, "uniform"), (2, 691, 256, "rows"),
           (1000, 1000, 1, "uniform"), (2351, 1, 1, "uniform T")]


def corner_file(path: Path, S: int, A: int, Z: int, kind: str) -> None:
    """A file of this shape: ``T`` the identity with some changed rows (or uniform), rewards on 100
    states and actions, observations uniform, one, or rows that tell the states apart."""
    lines = [f"discount: 0.95\nstates: {S}\nactions: {A}\nobservations: {Z}"]
    if kind == "uniform T":
        lines.append("T: * uniform")
    else:
        lines.append("T: * identity")
        lines += [f"T: 0 : {s} : {s} 0\nT: 0 : {s} : {(s + 1) % S} 1" for s in range(min(S, 100))]
    rng = np.random.default_rng(0)
    if kind == "rows":  # observations that tell the states apart: every outcome a new belief
        for a in range(A):
            lines.append(f"O: {a}")
            rows = np.round(rng.dirichlet(np.ones(Z), size=S), 6) + 1e-6
            lines += [" ".join(f"{p:.6g}" for p in row / row.sum()) for row in rows]
    elif kind == "one":
        lines.append("O: * : * : 0 1.0")
    else:
        lines.append("O: * uniform")
    lines += [f"R: * : {s} : * : * {s % 7}" for s in range(min(S, 100))]
    lines += [f"R: {a} : * : * : * {a % 5}" for a in range(min(A, 100))]
    path.write_text("\n".join(lines) + "\n")


def test_the_corners_are_at_the_limits():
    from domains.pomdp_file.limits import BYTES_PER_NONZERO

    def fits(S, A, Z):
        return memory_needed(S, A, Z) + BYTES_PER_NONZERO * 2 * A * S <= MAX_MEMORY

    for S, A, Z, kind in CORNERS:
        assert fits(S, A, Z) and S <= MAX_STATES and A <= MAX_ACTIONS and A * A * S * Z <= MAX_BOUND_WORK
        nnz = (S * S if kind == "uniform T" else A * S + 2 * min(S, 100))  # the T rows and the cells
        nnz += A * S * (Z if kind in ("uniform", "rows") else 1)
        assert nnz <= nonzero_budget(S, A, Z), (S, A, Z, nnz, nonzero_budget(S, A, Z))


@pytest.mark.slow
@pytest.mark.parametrize(("S", "A", "Z", "kind"), CORNERS, ids=[f"{c[0]}-{c[1]}-{c[2]}" for c in CORNERS])
def test_a_file_at_the_limits_is_read_and_planned_within_seconds_and_2_gib(tmp_path, S, A, Z, kind):
    """The measurements of docs/pomdp-files.md ("Limits"), each with the largest count the limits allow."""
    from cli_contract import cli

    f = tmp_path / "limit.pomdp"
    corner_file(f, S, A, Z, kind)
    t0 = time.perf_counter()
    proc = cli("plan", str(f), "--horizon", "2", "--json", timeout=120)  # in 2 GiB of address space
    assert proc.returncode == 0, proc.stderr
    assert time.perf_counter() - t0 < 90
