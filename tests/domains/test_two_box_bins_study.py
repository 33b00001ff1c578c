"""The measurement-bins study of the two-box plan (domains/two_box/bins_study.py)."""

from __future__ import annotations

import math

import pytest

import beliefplan
from beliefplan import InvalidProblem
from domains.two_box import make_two_box
from domains.two_box.bins_study import (
    BinsRow,
    bins_study,
    bins_table,
    convergence,
    nested_check,
    verdict,
)


@pytest.fixture(scope="module")
def rows() -> list[BinsRow]:
    return bins_study([4, 6], sensors=("ideal", "calibrated"))


def test_rows_are_finite_and_exact(rows):
    assert [(r.sensor, r.bins) for r in rows] == [("ideal", 4), ("ideal", 6),
                                                   ("calibrated", 4), ("calibrated", 6)]
    for r in rows:
        assert math.isfinite(r.expected_cost) and r.exact
        assert 1 <= r.looks_likeliest <= r.looks_worst <= 3
        assert 1.0 <= r.expected_looks <= r.looks_worst
        assert 0.0 <= r.p_look_again <= 1.0
        assert r.pattern.startswith("look -> ") and r.first_action.startswith("look@")


def test_six_calibrated_bins_are_the_default_plan(rows):
    default = make_two_box()
    plan = beliefplan.plan(default, horizon=default.default_horizon)
    six = next(r for r in rows if (r.sensor, r.bins) == ("calibrated", 6))
    assert abs(six.expected_cost - plan.expected_cost) < 1e-9
    assert abs(six.expected_cost - 7.84098) < 1e-5
    assert six.looks_worst == 1 and six.p_look_again == 0.0


def test_the_brief_s_shapes(rows):
    """4 calibrated bins look twice; 6 ideal bins look twice (7.789)."""
    by = {(r.sensor, r.bins): r for r in rows}
    assert by["calibrated", 4].looks_worst == 2 and abs(by["calibrated", 4].expected_cost - 7.930) < 5e-4
    assert by["ideal", 6].looks_worst == 2 and abs(by["ideal", 6].expected_cost - 7.789) < 5e-4


def test_nested_bins_need_not_lower_the_cost():
    """8 -> 16 ideal bins (nested) cost more: the coarse plan passes where Fig. 2 forbids it.

    Finer bins are a finer information structure, but "pass" is allowed only
    where P(gap >= W) >= 1 - delta in the bin; the coarse plan, evaluated on
    the finer bins, is as cheap as before but makes a pass the finer problem
    does not offer.
    """
    (r,) = nested_check([(8, 16)], sensors=("ideal",))
    assert r.fine_cost > r.coarse_cost + 1e-3
    assert abs(r.coarse_on_fine - r.coarse_cost) < 1e-9
    assert r.unoffered_mass > 0.01


def test_convergence_and_verdict():
    def row(n, cost):
        return BinsRow("s", n, cost, True, 1, 1, 1.0, 0.0, "look@(0,0)", "look -> pass", 0.0)

    rows = [row(4, 8.0), row(8, 7.9), row(16, 7.996), row(32, 7.999), row(64, 8.0)]
    assert convergence(rows, 0.005) == {"s": 16}
    assert convergence(rows, 0.0) == {"s": None}  # 32 is off: only the finest itself
    assert convergence(rows, 0.2) == {"s": 4}
    text = verdict(rows, (0.005,), default_bins=8)
    assert "within 0.005 s from 16 bins" in text and "8 bins: -0.10000 s" in text
    assert "| s | 4 | 8.00000 |" in bins_table(rows) and "* A: `look -> pass`" in bins_table(rows)


def test_bad_input():
    with pytest.raises(InvalidProblem, match="positive whole number"):
        bins_study([0])
    with pytest.raises(InvalidProblem, match="unknown sensor"):
        bins_study([4], sensors=("perfect",))
    with pytest.raises(InvalidProblem, match="sets outcome_bins itself"):
        bins_study([4], outcome_bins=8)
    with pytest.raises(InvalidProblem, match="not nested"):
        nested_check([(4, 6)])
    with pytest.raises(InvalidProblem, match="tolerance"):
        convergence([], -1.0)
