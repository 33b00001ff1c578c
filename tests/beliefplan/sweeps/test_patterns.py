"""Canonical patterns of plans (beliefplan.sweeps.patterns): numbers out, branch order irrelevant."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type,attr-defined,union-attr"
from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import pomdp_specs

import beliefplan
from beliefplan.conditions import Condition
from beliefplan.interfaces import Action, Decision
from beliefplan.plans.io import plan_from_dict
from beliefplan.plans.plan import Branch, DecisionNode, LeafNode, Plan, PlanStats
from beliefplan.sweeps.patterns import action_kind, pattern

INF = math.inf


def _leaf(name: str | None) -> LeafNode:
    return LeafNode(None, None, 0, 0.0, None if name is None else Decision(name), "decided")


def _look(at: str, branches: list[tuple[Condition, object]]) -> DecisionNode:
    return DecisionNode(None, None, 1, 0.0, Action(f"look@{at}", at), 1.0,
                        tuple(Branch(1.0 / len(branches), c.text(), n, c) for c, n in branches))


def _plan(root: object) -> Plan:
    return Plan(root=root, expected_cost=0.0, bound=0.0, stats=PlanStats(), options=None)


def _gap_plan(at: str, lo: float, hi: float) -> Plan:
    """Look; detour below ``lo``, look again between ``lo`` and ``hi``, pass above ``hi``."""
    again = _look(at, [(Condition(hypothesis="H", variable="d", intervals=((-INF, hi),)), _leaf("detour")),
                       (Condition(hypothesis="H", variable="d", intervals=((hi, INF),)), _leaf("pass"))])
    return _plan(_look(at, [
        (Condition(hypothesis="H", variable="d", intervals=((-INF, lo),)), _leaf("detour")),
        (Condition(hypothesis="H", variable="d", intervals=((lo, hi),)), again),
        (Condition(hypothesis="H", variable="d", intervals=((hi, INF),)), _leaf("pass")),
    ]))


def test_a_hand_made_plan_has_its_known_pattern() -> None:
    # each sub-plan once: the tie for "else" goes to the first in text order (detour)
    assert pattern(_gap_plan("(0,1)", 0.6, 0.7)) == (
        "look -> {H, d>=t2: pass; H, t1<=d<t2: look -> {H, d>=t1: pass; else: detour}; else: detour}")
    assert pattern(_plan(_leaf("pass"))) == "pass"
    assert pattern(_plan(_leaf(None))) == "stop"


def test_plans_that_differ_only_in_numbers_share_a_pattern() -> None:
    assert pattern(_gap_plan("(0,1)", 0.6, 0.7)) == pattern(_gap_plan("(2,3)", 0.55, 0.9))
    assert pattern(_gap_plan("(0,1)", 0.6, 0.7), poses=True) != pattern(_gap_plan("(2,3)", 0.6, 0.7),
                                                                         poses=True)
    # tiger: other accuracies and costs, the same listen-then-open plan
    a = beliefplan.plan(beliefplan.make("tiger", accuracy=0.8, listen_cost=2.0), horizon=2)
    b = beliefplan.plan(beliefplan.make("tiger", accuracy=0.9, listen_cost=0.5), horizon=2)
    assert a.expected_cost != b.expected_cost
    assert pattern(a) == pattern(b) == "listen -> {hear-left: open-right; else: open-left}"


def test_branch_order_does_not_matter() -> None:
    plan = _gap_plan("(0,1)", 0.6, 0.7)
    root = plan.root
    flipped = dataclasses.replace(root, branches=tuple(reversed(root.branches)))
    assert pattern(_plan(flipped)) == pattern(plan)
    tiger = beliefplan.plan(beliefplan.make("tiger"), horizon=3)
    r = tiger.root
    assert pattern(_plan(dataclasses.replace(r, branches=tuple(reversed(r.branches))))) == pattern(tiger)


def test_action_kind_drops_the_pose() -> None:
    assert action_kind("look@(-0.50,0.50)") == "look"
    assert action_kind("look@(-0.50,0.50)", poses=True) == "look@(-0.50,0.50)"
    assert action_kind("listen") == "listen"


def test_max_depth_cuts_deep_sub_plans() -> None:
    tiger = beliefplan.plan(beliefplan.make("tiger"), horizon=4)
    assert pattern(tiger, max_depth=1) == "listen -> listen -> ..."
    assert pattern(tiger, max_depth=0) == "listen -> ..."


@given(pomdp_specs(decisions=True), st.integers(1, 3))
def test_random_pomdp_patterns_are_stable_under_compress_and_json(spec, horizon: int) -> None:
    plan = beliefplan.plan(spec.build(), horizon=horizon)
    p = pattern(plan)
    compressed = plan.compress()
    assert pattern(compressed) == p
    assert pattern(compressed.compress()) == p
    # what a sweep's row stores, read back
    assert pattern(plan_from_dict(compressed.to_dict())) == p
    assert pattern(plan_from_dict(plan.to_dict())) == p


# Over every accepted LDH cluster (the default) the right corner has R3 too, and L2-R3 is a
# gap of 0.495 m: the robots for which it matters look and detour on it.  With 24 bins, the
# exact gap and the decision cuts (the defaults) the paper's width looks a second time on L1-R1
# readings in a band just above the width, up to the cut where P(gap >= W) reaches 0.95; the
# second look passes on L1-R1 measured wide enough, and on the other reports where the fused
# belief allows it (more of them in the band's widest cell).
_SECOND_LOOK = "look -> {L1-R1, d>=t1: pass; L1-R2: pass; L2-R2: pass; else: detour}"
_SECOND_LOOK_WIDE = "look -> {L1-R1, d<t1: detour; L2-R3: detour; else: pass}"
_AT_061 = ("look -> {L1-R1, d<t1: detour; "
           f"L1-R1, t1<=d<t2: {_SECOND_LOOK}; "
           f"L1-R1, t2<=d<t3: {_SECOND_LOOK_WIDE}; L2-R3: detour; else: pass}}")


@pytest.mark.parametrize("width, expected", [
    (0.48, "pass"),  # narrow: passes without looking
    (0.55, "look -> {L2-R3: detour; else: pass}"),  # detour only on the narrow L2-R3 gap
    # the paper's case: detour if L1-R1 is measured narrow, look again in a band, and on L2-R3
    (0.61, _AT_061),
    # wide: L1-R1 detours unless measured above the cut where P(gap >= W) reaches 0.95 (without
    # the cuts, the bin holding that reading averaged below 0.95, and L1-R1 always detoured)
    (0.62, "look -> {L1-R1, d<t1: detour; L2-R3: detour; else: pass}"),
], ids=["0.48-pass", "0.55-look", "0.61-look-twice", "0.62-look"])
def test_two_box_patterns_at_a_few_widths(width: float, expected: str, request) -> None:
    p = beliefplan.make("two-box", robot_width=width)
    if width == p.scenario.robot_width == request.getfixturevalue("two_box").scenario.robot_width:
        plan = request.getfixturevalue("two_box_plan")  # the default problem's, planned once
    else:
        plan = beliefplan.plan(p, horizon=p.default_horizon)
    assert pattern(plan) == expected
    assert pattern(plan_from_dict(plan.compress().to_dict())) == expected


@pytest.mark.parametrize("width, expected", [
    (0.60, "pass"),  # narrow: passes without looking
    (0.61, "look -> {L1-R1, d<t1: detour; else: pass}"),  # the paper's case (Fig. 12)
    (0.62, "look -> {L1-R1: detour; else: pass}"),  # wide: detour whenever the boxes are L1-R1
])
def test_two_box_patterns_with_two_hypotheses_per_corner_and_six_bins(width: float,
                                                                      expected: str) -> None:
    """The paper's configuration, ``max_hypotheses=2, outcome_bins=6, exact_gap=0,
    decision_cuts=0`` (the old defaults: R3 dropped, 6 bins, the linearized gap of eq. 4, no
    cuts), gives the old one-look patterns back."""
    p = beliefplan.make("two-box", robot_width=width, max_hypotheses=2, outcome_bins=6,
                        exact_gap=0, decision_cuts=0)
    plan = beliefplan.plan(p, horizon=p.default_horizon)
    assert pattern(plan) == expected
    assert pattern(plan_from_dict(plan.compress().to_dict())) == expected


def test_two_box_two_hypotheses_and_six_bins_with_the_exact_gap_look_twice_at_the_paper_width(
) -> None:
    """With the exact gap (the default) the same cap and bins, without the cuts, look again at
    0.61 m on one band bin of L1-R1 readings."""
    p = beliefplan.make("two-box", robot_width=0.61, max_hypotheses=2, outcome_bins=6,
                        decision_cuts=0)
    plan = beliefplan.plan(p, horizon=p.default_horizon)
    expected = ("look -> {L1-R1, d<t1: detour; L1-R1, t1<=d<t2: "
                "look -> {L1-R1, d<t1: detour; L2-R1: detour; else: pass}; else: pass}")
    assert pattern(plan) == expected
    assert pattern(plan_from_dict(plan.compress().to_dict())) == expected
