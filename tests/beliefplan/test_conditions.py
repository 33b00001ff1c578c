"""Conditions and readings: the structured part of outcomes and branches."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from beliefplan import Condition, InvalidProblem, Reading
from beliefplan.conditions import as_reading

INF = math.inf


def test_intervals_are_sorted_and_touching_ones_joined():
    c = Condition(variable="d", intervals=((0.7, INF), (0.2, 0.5), (0.5, 0.6)))
    assert c.intervals == ((0.2, 0.6), (0.7, INF))
    assert c.cuts == (0.2, 0.6, 0.7)
    assert c.text() == "0.2 <= d < 0.6 or d >= 0.7"


@pytest.mark.parametrize("bad", [((0.5, 0.5),), ((1.0, 0.0),), ((math.nan, 1.0),)])
def test_an_empty_or_nan_interval_is_refused(bad):
    with pytest.raises(InvalidProblem, match=r"lo < hi"):
        Condition(variable="d", intervals=bad)


def test_text_reads_like_the_paper():
    assert Condition.interval("d", 0.6155, hypothesis="L1-R1", unit="m").text() == "L1-R1, d >= 0.6155 m"
    assert Condition.interval("d", hi=0.6155, hypothesis="L1-R1", unit="m").text() == "L1-R1, d < 0.6155 m"
    assert Condition.interval("d", hypothesis="L2-R2", unit="m").text() == "L2-R2"
    assert Condition.from_label("a|b").text() == "a or b"
    assert Condition().text() == "any"


def test_covers_overlaps_and_matches():
    whole = Condition.interval("d", hypothesis="H")
    low = Condition.interval("d", hi=0.6, hypothesis="H")
    mid = Condition.interval("d", 0.5, 0.7, hypothesis="H")
    assert whole.covers(low) and whole.covers(mid) and not low.covers(mid)
    assert low.overlaps(mid) and mid.overlaps(low)
    assert not low.overlaps(Condition.interval("d", 0.6, hypothesis="H"))  # [lo, hi) halves only touch
    assert not whole.covers(Condition.interval("d", hypothesis="G"))
    assert low.matches(Reading("H", 0.59)) and not low.matches(Reading("H", 0.6))
    assert not low.matches(Reading("G", 0.1)) and not low.matches(Reading("H"))
    assert whole.matches(Reading("H"))  # the value does not matter when the whole line is covered
    obs = Condition(observation=("a", "b"))
    assert obs.covers(Condition(observation=("a",))) and not Condition(observation=("a",)).covers(obs)
    assert obs.matches(Reading("b")) and obs.matches(Reading("a|b")) and not obs.matches(Reading("c"))


def test_union_needs_the_same_discrete_part():
    a = Condition.interval("d", hi=0.6, hypothesis="H", unit="m")
    b = Condition.interval("d", 0.6, 0.9, hypothesis="H", unit="m")
    assert a.union(b).intervals == ((-INF, 0.9),)
    with pytest.raises(InvalidProblem, match="cannot merge"):
        a.union(Condition.interval("d", hypothesis="G"))


@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(0.01, 5)), min_size=1, max_size=5),
       st.sampled_from([None, "H"]))
def test_dict_round_trip(pieces, hyp):
    c = Condition(hypothesis=hyp, variable="y", intervals=tuple((a, a + w) for a, w in pieces), unit="m")
    again = Condition.from_dict(c.to_dict())
    assert again.same_as(c) and again.unit == "m"
    assert again.key() == c.key()


def test_from_dict_reads_infinite_ends_and_refuses_junk():
    c = Condition.from_dict({"hypothesis": "H", "variable": "d", "interval": ["-inf", 0.6], "unit": "m"})
    assert c.intervals == ((-INF, 0.6),)
    with pytest.raises(InvalidProblem, match="interval end must be a number"):
        Condition.from_dict({"variable": "d", "interval": ["low", 0.6]})
    with pytest.raises(InvalidProblem, match="pairs"):
        Condition.from_dict({"variable": "d", "intervals": [[1, 2, 3]]})


def test_as_reading_takes_what_a_control_loop_has():
    assert as_reading("hear-left") == Reading(name="hear-left")
    assert as_reading(0.62) == Reading(value=0.62)
    assert as_reading(("L1-R1", 0.62)) == Reading("L1-R1", 0.62)
    assert as_reading({"hypothesis": "L1-R1", "value": 0.62}) == Reading("L1-R1", 0.62)
    for bad in (object(), True, [1, 2]):
        with pytest.raises(InvalidProblem, match="cannot read the measurement"):
            as_reading(bad)
    with pytest.raises(InvalidProblem, match="must be a finite number"):
        Reading("x", math.nan)


def test_a_rectangle_holds_both_ranges():
    cell = Condition(variable="x", intervals=((0.0, 1.0),), unit="m",
                     also=(Condition.interval("y", 2.0, 3.0, unit="m"),))
    assert cell.text() == "0 <= x < 1 m, 2 <= y < 3 m"
    assert cell.matches(Reading(value=0.5, values={"y": 2.5}))
    assert not cell.matches(Reading(value=0.5, values={"y": 3.5}))
    assert not cell.matches(Reading(value=0.5))  # y unknown
    assert cell.matches(Reading(values={"x": 0.5, "y": 2.0}))
    wider = Condition(variable="x", intervals=((0.0, 2.0),), also=(Condition.interval("y", 2.0, 4.0),))
    assert wider.covers(cell) and not cell.covers(wider)
    other_row = Condition(variable="x", intervals=((0.0, 1.0),), also=(Condition.interval("y", 3.0, 4.0),))
    assert not cell.overlaps(other_row) and cell.discrete != other_row.discrete
    right = Condition(variable="x", intervals=((1.0, 2.0),), unit="m",
                      also=(Condition.interval("y", 2.0, 3.0, unit="m"),))
    assert cell.union(right).intervals == ((0.0, 2.0),)  # merged along x in the same y row
    with pytest.raises(InvalidProblem, match="cannot merge"):
        cell.union(other_row)
    again = Condition.from_dict(cell.to_dict())
    assert again.same_as(cell) and again.to_dict()["also"] == [{"variable": "y", "interval": [2.0, 3.0],
                                                                "unit": "m"}]
    with pytest.raises(InvalidProblem, match="one range"):
        Condition(variable="x", also=(Condition.interval("x"),))
    with pytest.raises(InvalidProblem, match="named variables only"):
        Condition(variable="x", also=(Condition(hypothesis="H"),))


_END = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5))


@given(_END, _END, st.one_of(st.none(), st.sampled_from(["L1-R1", "x"])), st.sampled_from(["", "m"]),
       st.one_of(st.none(), st.sampled_from(["d", "y"])))
def test_interval_builds_what_the_constructor_builds(lo, hi, hypothesis, unit, variable):
    """``Condition.interval`` skips ``__post_init__``: it must give the same condition (equal, same
    hash and text) or the same error as the checked constructor."""
    def built(make):
        try:
            return make()
        except InvalidProblem as exc:
            return str(exc)

    fast = built(lambda: Condition.interval(variable, lo, hi, hypothesis=hypothesis, unit=unit))
    checked = built(lambda: Condition(hypothesis=hypothesis, variable=variable, intervals=((lo, hi),),
                                      unit=unit))
    assert fast == checked
    if isinstance(fast, Condition):
        assert hash(fast) == hash(checked) and str(fast) == str(checked)
        assert fast.intervals == checked.intervals and type(fast.intervals[0][0]) is float
