"""Decision cuts: a look's bins also cut where the posterior P(gap >= W) crosses delta and 1 - delta.

Each claim of ``TwoBoxScenario.decision_cuts`` and ``sensor.decision_cuts`` is
checked against an independent computation: the posterior's pass probability
at a reading, rebuilt from the predicted belief with its fused mean replaced.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr

import beliefplan
from beliefplan import InvalidProblem
from domains.two_box import make_two_box
from domains.two_box.belief import TwoBoxBelief
from domains.two_box.sensor import decision_cuts

SMALL = dict(search_spacing=0.5, search_x_min=-1.0, search_x_max=0.0, search_z_min=0.0,
             search_z_max=1.0)


def _p_pass_at(pr, reading: float, width: float) -> float:
    """The posterior P(gap >= W) after reading ``reading`` under report ``pr.label``."""
    b = pr.beliefs[0]
    hyps = [h._replace(gap_mean=reading) if h.label == pr.label else h for h in b.hypotheses]
    return TwoBoxBelief(hyps, b.pose_var).p_pass(width)


def _crossing(pr, lo: float, hi: float, t: float, width: float) -> float:
    """The reading in [lo, hi] where the posterior P(pass) is ``t``, by bisection."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _p_pass_at(pr, mid, width) < t else (lo, mid)
    return 0.5 * (lo + hi)


def _check_look(problem, belief, action) -> int:
    """Every cell of every report lies on one side of delta and of 1 - delta; the cells keep the
    report's probability and the martingale of P(pass).  Returns the number of cuts seen."""
    s = problem.scenario
    w = s.robot_width
    preds = problem.sensor.predict(belief, action)
    lhs = 0.0
    cuts_seen = 0
    for pr in preds:
        lhs += sum(p * b.p_pass(w) for p, b in zip(pr.probs, pr.beliefs))
        if not pr.edges:
            continue
        ends = [pr.edges[0] - 1.0, *pr.edges, pr.edges[-1] + 1.0]
        ps = [_p_pass_at(pr, e, w) for e in ends]
        assert all(a <= b + 1e-12 for a, b in zip(ps, ps[1:])), "P(pass) grows with the reading"
        prior = next(h for h in belief.hypotheses if h.label == pr.label)
        fused = next(h for h in pr.beliefs[0].hypotheses if h.label == pr.label)
        spread = math.sqrt(prior.gap_var - fused.gap_var)  # the reading: N(mu, s0^2 - s1^2)
        for t in (s.delta, 1.0 - s.delta):
            for k, (lo, hi) in enumerate(zip(ps, ps[1:])):
                if lo < t - 1e-9 and hi > t + 1e-9:
                    # allowed only where (almost) no reading falls beyond the crossing
                    m = _crossing(pr, ends[k], ends[k + 1], t, w)
                    z = (m - prior.gap_mean) / spread
                    assert min(ndtr(z), ndtr(-z)) < 1e-12, (pr.label, t, lo, hi, z)
            cuts_seen += sum(abs(p - t) < 1e-9 for p in ps)
        assert all(p > 0.0 for p in pr.probs), "no empty outcome"
        # a cell's belief is its average: between the posteriors at its ends
        cell = [b.p_pass(w) for b in pr.beliefs]
        assert all(ps[k] - 1e-9 <= c <= ps[k + 1] + 1e-9 for k, c in enumerate(cell))
    assert lhs == pytest.approx(belief.p_pass(w), abs=1e-12)
    assert sum(sum(pr.probs) for pr in preds) == pytest.approx(1.0, abs=1e-12)
    return cuts_seen


@pytest.fixture(scope="module")
def cut_problem(two_box):
    """``make_two_box(decision_cuts=1)``: the default problem."""
    assert two_box.scenario.decision_cuts == 1
    return two_box


def test_the_cuts_are_where_the_posterior_meets_the_thresholds(cut_problem):
    s = cut_problem.scenario
    b = cut_problem.initial_belief
    seen = 0
    for action in cut_problem.all_actions[::3]:
        seen += _check_look(cut_problem, b, action)
    assert seen > 0, "some look's posterior crosses a threshold inside its reading range"
    # the closed form against the posterior it solves for, with the other hypotheses' weights
    action = beliefplan.plan(cut_problem, horizon=1).first_action
    for pr in cut_problem.sensor.predict(b, action):
        if not pr.edges:
            continue
        fused = next(h for h in pr.beliefs[0].hypotheses if h.label == pr.label)
        rest = [(h.weight, h) for h in pr.beliefs[0].hypotheses if h.label != pr.label]
        prior = next(h for h in b.hypotheses if h.label == pr.label)
        ms = decision_cuts(prior, fused.weight, rest, fused.gap_var, s.robot_width, s.delta)
        ps = sorted(_p_pass_at(pr, m, s.robot_width) for m in ms)
        assert ps == pytest.approx([t for t in (s.delta, 1 - s.delta)
                                    if _p_pass_at(pr, -1.0, s.robot_width) < t
                                    < _p_pass_at(pr, 2.0, s.robot_width)], abs=1e-9)
        assert all(m in pr.edges for m in ms)


def test_unreachable_thresholds_give_no_cut():
    from domains.two_box.belief import Hypothesis

    h = Hypothesis("L1-R1", 0.5, "L1", "R1", (0.0, 3.0), (1e-4, 0.0, 1e-4), (0.6, 3.0),
                   (1e-4, 0.0, 1e-4), 0.6, 2e-4)
    sure = h._replace(label="L2-R2", gap_mean=5.0)  # passes for certain
    # half the weight passes for certain: P(pass) is at least 0.5, never delta
    cuts = decision_cuts(h, 0.5, [(0.5, sure)], 1e-4, 0.61, 0.05)
    assert len(cuts) == 1
    assert 0.5 * h._replace(gap_mean=cuts[0], gap_var=1e-4).p_pass(0.61) + 0.5 == pytest.approx(0.95)
    assert decision_cuts(h, 0.0, [(1.0, sure)], 1e-4, 0.61, 0.05) == []


def test_the_cut_plan_is_exact_and_evaluates_to_its_cost(cut_problem, two_box_plan):
    plan = two_box_plan  # at the default horizon
    assert plan.root.horizon == cut_problem.default_horizon
    assert plan.exact
    ev = beliefplan.evaluate(cut_problem, plan.compress())
    assert ev.expected_cost == pytest.approx(plan.expected_cost, abs=1e-9)
    assert ev.unoffered_mass == 0.0


def test_decision_cuts_are_planning_only_and_checked():
    from domains.two_box.calibration import scenario_fingerprint
    from domains.two_box.scenario import TwoBoxScenario

    assert scenario_fingerprint(TwoBoxScenario()) == scenario_fingerprint(
        TwoBoxScenario(decision_cuts=1 - TwoBoxScenario.decision_cuts))
    with pytest.raises(InvalidProblem, match="decision_cuts"):
        make_two_box(decision_cuts=2)


@settings(max_examples=12, deadline=None)
@given(delta=st.floats(0.01, 0.4), bins=st.integers(1, 12), look=st.integers(0, 10),
       ideal=st.booleans())
def test_no_cell_straddles_a_threshold_on_random_problems(delta, bins, look, ideal):
    """Over random risk levels, bin counts and looks, on the first look and on every belief it
    leads to: the cells never straddle delta or 1 - delta, and P(pass) stays a martingale."""
    p = make_two_box(decision_cuts=1, delta=delta, outcome_bins=bins,
                     **({"calibration_worlds": 0} if ideal else {}), **SMALL)
    action = p.all_actions[look % len(p.all_actions)]
    _check_look(p, p.initial_belief, action)
    for o in p.sensor.outcomes(p.initial_belief, p.initial_pose, action)[:4]:
        for second in p.all_actions[::2]:
            if second is not action:
                _check_look(p, o.belief, second)


def test_cuts_do_not_change_a_single_bin():
    """With one bin per report there is nothing to cut: the option changes nothing."""
    a = make_two_box(outcome_bins=1, decision_cuts=0, **SMALL)
    b = make_two_box(outcome_bins=1, decision_cuts=1, **SMALL)
    pa = beliefplan.plan(a, horizon=a.default_horizon)
    pb = beliefplan.plan(b, horizon=b.default_horizon)
    assert math.isclose(pa.expected_cost, pb.expected_cost, abs_tol=1e-12)


def test_with_motion_noise_the_cuts_solve_the_noisy_pass_probability():
    """With a sideways error at the gap the pass probability is P(gap - 2|e| >= W) (issue 13 part 1)."""
    from domains.two_box.belief import Hypothesis, pass_probability

    h = Hypothesis("L1-R1", 0.7, "L1", "R1", (0.0, 3.0), (1e-4, 0.0, 1e-4), (0.6, 3.0),
                   (1e-4, 0.0, 1e-4), 0.62, 4e-4)
    other = h._replace(label="L1-R2", gap_mean=0.55, gap_var=1e-4)
    lat = 4e-5
    cuts = decision_cuts(h, 0.7, [(0.3, other)], 1e-4, 0.61, 0.05, lat)
    assert len(cuts) == 1  # 0.3 of the weight almost never passes: P(pass) <= 0.7 < 0.95
    got = 0.7 * float(pass_probability(cuts[0], 1e-4, 0.61, lat)) + 0.3 * other.p_pass(0.61, lat)
    assert got == pytest.approx(0.05, abs=1e-9)
    assert cuts[0] > decision_cuts(h, 0.7, [(0.3, other)], 1e-4, 0.61, 0.05)[0]
