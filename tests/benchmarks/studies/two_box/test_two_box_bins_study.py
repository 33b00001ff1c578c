"""The measurement-bins study of the two-box plan (benchmarks/studies/two_box/bins_study.py)."""

from __future__ import annotations

import math

import pytest

from beliefplan import InvalidProblem
from benchmarks.studies.two_box.bins_study import (
    SENSORS,
    BinsRow,
    bins_study,
    bins_table,
    comparison_table,
    convergence,
    nested_check,
    verdict,
)
from domains.two_box import load_scenario


@pytest.fixture(scope="module", params=[
    pytest.param(("ideal",), id="ideal"),  # 6 plans, about 4 s
    pytest.param(("ideal", "calibrated"), marks=pytest.mark.slow, id="ideal-calibrated"),
])
def study(request) -> tuple[tuple[str, ...], list[BinsRow], list[BinsRow]]:
    """The sensors, and the study of 4, 6 and 24 bins with the decision cuts and without them."""
    sensors = request.param
    return (sensors, bins_study([4, 6, 24], sensors=sensors),
            bins_study([4, 6, 24], sensors=sensors, decision_cuts=0))


def test_rows_are_finite_and_exact(study):
    sensors, rows, _ = study
    assert [(r.sensor, r.bins) for r in rows] == [(s, n) for s in sensors for n in (4, 6, 24)]
    for r in rows:
        assert math.isfinite(r.expected_cost) and r.exact
        assert 1 <= r.looks_likeliest <= r.looks_worst <= 3
        assert 1.0 <= r.expected_looks <= r.looks_worst
        assert 0.0 <= r.p_look_again <= 1.0
        assert r.pattern.startswith("look -> ") and r.first_action.startswith("look@")
        assert 0.0 <= r.unoffered_on_finest <= 1.0


def test_the_study_s_calibrated_sensor_is_the_default_problem():
    """The cheap twin of the next test: the calibrated 24 bins are ``make_two_box()``'s problem."""
    assert SENSORS["calibrated"] == {}
    assert load_scenario().outcome_bins == 24


@pytest.mark.slow
def test_the_default_is_the_24_calibrated_bins(two_box, two_box_plan):
    (row,) = bins_study([24], sensors=("calibrated",))
    assert two_box.scenario.outcome_bins == 24
    assert abs(row.expected_cost - two_box_plan.expected_cost) < 1e-9
    assert row.looks_worst == 2 and 0.0 < row.p_look_again < 0.1


def test_a_one_look_plan_on_the_finest_bins_keeps_its_cost_but_may_break_the_risk_rule(study):
    """After one look the plan decides, and a decision's cost is linear in P(gap >= W), which the
    finer cells split exactly (a martingale): the cost on the finest bins is the plan's own.  (A
    plan that looks again is not: its second look's sub-plan meets other posteriors.)  What
    changes is whether its passes are still allowed there: without the decision cuts, 6
    bins pass on more than 1 % of the probability where the finer bins forbid it (1.5 % ideal,
    more calibrated); with them, on less than 0.2 %.
    """
    sensors, rows, uncut_rows = study
    for r in rows + uncut_rows:
        assert math.isfinite(r.on_finest)
        if r.looks_worst == 1:
            assert abs(r.on_finest - r.expected_cost) < 1e-9, r
    for sensor in sensors:
        six = next(r for r in uncut_rows if (r.sensor, r.bins) == (sensor, 6))
        assert six.unoffered_on_finest > 0.01
        six_cut = next(r for r in rows if (r.sensor, r.bins) == (sensor, 6))
        assert six_cut.unoffered_on_finest < 0.002
        for rs in (rows, uncut_rows):
            finest = next(r for r in rs if (r.sensor, r.bins) == (sensor, 24))
            assert finest.unoffered_on_finest == 0.0


def test_the_cuts_bring_coarse_bins_close_to_fine_ones(study):
    """With the cuts, 4 and 6 bins are within 0.005 s of 24 for both sensors; without them the
    calibrated 6 bins are 0.02 s below 24 (the cost of a forbidden risk)."""
    sensors, rows, uncut_rows = study
    for sensor in sensors:
        by = {r.bins: r for r in rows if r.sensor == sensor}
        assert abs(by[4].expected_cost - by[24].expected_cost) < 0.005, sensor
        assert abs(by[6].expected_cost - by[24].expected_cost) < 0.005, sensor
    if "calibrated" in sensors:  # (the slow parametrization)
        by = {r.bins: r for r in uncut_rows if r.sensor == "calibrated"}
        assert by[24].expected_cost - by[6].expected_cost > 0.02
    table = comparison_table(rows, uncut_rows)
    assert table.count("\n") == 1 + len(rows)
    with pytest.raises(InvalidProblem, match="same sensors and bin counts"):
        comparison_table(rows, uncut_rows[:-1])


@pytest.mark.slow
def test_from_12_bins_with_the_cuts_every_cost_is_within_a_millisecond_of_64():
    """The claim of the scenario's docstring: with the decision cuts (the default), from 12 bins
    every cost of both sensors is within 0.001 s of 64 bins', and the default's plan breaks the
    risk rule on 64 bins with probability below 0.001.  Without the cuts the calibrated cost at 24
    bins is more than 0.005 s off (docs/two-box.md, "How many measurement bins")."""
    rows = bins_study([12, 16, 20, 24, 32, 48, 64])
    for sensor in ("ideal", "calibrated"):
        mine = [r for r in rows if r.sensor == sensor]
        finest = mine[-1]
        for r in mine:
            assert abs(r.expected_cost - finest.expected_cost) < 0.001, r
            assert abs(r.on_finest - finest.expected_cost) < 0.001, r
            assert r.unoffered_on_finest < 0.001, r
    uncut = {r.bins: r for r in bins_study([24, 64], sensors=("calibrated",), decision_cuts=0)}
    assert abs(uncut[24].expected_cost - uncut[64].expected_cost) > 0.005
    assert convergence(rows, 0.001) == {"ideal": 12, "calibrated": 12}


@pytest.mark.parametrize("sensor, bins, looks, cost, tol", [
    pytest.param("calibrated", 6, 1, 7.84098, 1e-5, id="calibrated-6-fig12"),
    pytest.param("calibrated", 4, 2, 7.930, 5e-4, marks=pytest.mark.slow, id="calibrated-4"),
    pytest.param("ideal", 6, 2, 7.789, 5e-4, marks=pytest.mark.slow, id="ideal-6"),
])
def test_the_brief_s_shapes_under_the_first_release_s_model(sensor, bins, looks, cost, tol):
    """With two hypotheses per corner and the linearized gap (the first release): 4 calibrated bins
    look twice (7.930), 6 calibrated bins are Fig. 12 (7.841), 6 ideal bins look twice (7.789)."""
    (r,) = bins_study([bins], sensors=(sensor,), max_hypotheses=2, exact_gap=0, decision_cuts=0)
    assert r.looks_worst == looks and abs(r.expected_cost - cost) < tol


def test_nested_bins_need_not_lower_the_cost_without_the_cuts():
    """Without the decision cuts, 8 -> 16 ideal bins (nested) cost more: the coarse plan passes
    where Fig. 2 forbids it.

    Finer bins are a finer information structure, but "pass" is allowed only
    where P(gap >= W) >= 1 - delta in the bin; the coarse plan, evaluated on
    the finer bins, is as cheap as before but makes a pass the finer problem
    does not offer.
    """
    (r,) = nested_check([(8, 16)], sensors=("ideal",), decision_cuts=0)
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
    assert "within 0.005 s from 16 bins" in text and "the default 8 bins: -0.10000 s" in text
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


@pytest.mark.parametrize("sensors", [
    pytest.param(("ideal",), id="ideal"),
    pytest.param(("ideal", "calibrated"), marks=pytest.mark.slow, id="ideal-calibrated"),
])
def test_with_the_cuts_the_first_nested_refinements_do_not_raise_the_cost(sensors):
    """With the cuts no cell of the first look straddles a threshold: 4 -> 8 and 8 -> 16 bins cost
    the same or less, and the coarse plan stays within the finer problem's rule (up to the second
    look, whose cuts depend on the first reading)."""
    for r in nested_check([(4, 8), (8, 16)], sensors=sensors):
        assert r.fine_cost <= r.coarse_cost + 1e-9, r
        assert r.unoffered_mass < 1e-3, r
