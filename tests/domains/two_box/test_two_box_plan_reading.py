"""The two-box plan as people read it and robots execute it: compressed branches with their
conditions on the fused gap, readings from the simulation and from a rendered stereo pair,
outcomes cut at another plan's branch points, and the robustness of a plan to the robot width."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import beliefplan
from beliefplan.conditions import Condition
from beliefplan.errors import InvalidProblem, OutsidePlan
from beliefplan.plans.executor import select
from beliefplan.plans.plan import DecisionNode, LeafNode
from benchmarks.studies.two_box.robustness import RobustnessRow, robustness, robustness_table
from domains.two_box import Look
from domains.two_box.sensor import GAP


@pytest.fixture(scope="module")
def problem(two_box):
    return two_box


@pytest.fixture(scope="module")
def default_plan(two_box_plan):
    return two_box_plan


@pytest.fixture(scope="module")
def compressed(default_plan):
    return default_plan.compress()


def _key(hypothesis):
    return Condition.interval(GAP, hypothesis=hypothesis).discrete


# ------------------------------------------------------------------ the compressed plan
COMBINATIONS = {f"L{i}-R{j}" for i in (1, 2) for j in (1, 2, 3)}  # every accepted cluster


def _leaf_or_look(node):
    return node.decision.name if isinstance(node, LeafNode) else "look"


def _l1_r1_cells(branches):
    """The L1-R1 branches' (interval, what follows) in the order of the gap, checked contiguous
    from -inf to +inf."""
    cells = sorted((b.condition.intervals, _leaf_or_look(b.node)) for b in branches
                   if b.condition.hypothesis == "L1-R1")
    ivs = [iv for (iv,), _ in cells]
    assert ivs[0][0] == -math.inf and ivs[-1][1] == math.inf
    assert all(p[1] == q[0] for p, q in zip(ivs, ivs[1:])), ivs
    return ivs, [k for _, k in cells]


def test_the_compressed_plan_looks_again_on_l1_r1_readings_in_a_band(problem, default_plan,
                                                                     compressed):
    """One look, then a decision per reported combination, except for L1-R1 readings in a band
    just above the robot width (24 bins): those look again from one other viewpoint, and
    decide there for every report.  L1-R1 detours below the band and passes above it."""
    w = problem.scenario.robot_width
    root = compressed.root
    assert isinstance(root, DecisionNode) and root.action.name.startswith("look@")
    assert math.isclose(sum(b.probability for b in root.branches), 1.0, abs_tol=1e-12)
    assert compressed.expected_cost == pytest.approx(default_plan.expected_cost, abs=1e-12)
    again = root.action_cost + sum(b.probability * b.node.expected_cost for b in root.branches)
    assert again == pytest.approx(compressed.expected_cost, abs=1e-12)
    assert compressed.tree_size() < default_plan.tree_size()

    by = {}
    for b in root.branches:
        c = b.condition
        assert c is not None and c.variable == GAP and c.unit == "m"
        by.setdefault(c.hypothesis, []).append((c.intervals, _leaf_or_look(b.node)))
    assert set(by) == COMBINATIONS
    for h in ("L1-R2", "L1-R3", "L2-R1", "L2-R2"):
        assert by[h] == [(((-math.inf, math.inf),), "pass")]
    # R3 (disparity 68.09 px) with L2 makes the gap narrower than the robot: detour, unmeasured
    assert by["L2-R3"] == [(((-math.inf, math.inf),), "detour")]
    narrow = next(h for h in problem.initial_belief.hypotheses if h.label == "L2-R3")
    assert narrow.gap_mean == pytest.approx(0.495, abs=5e-4)
    assert narrow.gap_mean < w

    ivs, kinds = _l1_r1_cells(root.branches)
    assert kinds[0] == "detour" and kinds[-1] == "pass" and set(kinds[1:-1]) == {"look"}, kinds
    band = (ivs[0][1], ivs[-1][0])
    # the plan looks again on L1-R1 only when the fused gap is measured a little wider than
    # the robot, and passes unseen again above that
    assert w < band[0] < band[1] < w + 0.02
    seconds = [b.node for b in root.branches if isinstance(b.node, DecisionNode)]
    assert len({n.action for n in seconds}) == 1 and seconds[0].action != root.action
    for n in seconds:
        assert all(isinstance(c.node, LeafNode) for c in n.branches), "two looks at most"
        assert math.isclose(sum(c.probability for c in n.branches), 1.0, abs_tol=1e-12)
        assert {c.condition.hypothesis for c in n.branches} == COMBINATIONS
        assert n.expected_cost == pytest.approx(
            n.action_cost + sum(c.probability * c.node.expected_cost for c in n.branches),
            abs=1e-12)
        (lo, t), (t2, hi) = _l1_r1_cells(n.branches)[0]
        assert _l1_r1_cells(n.branches)[1] == ["detour", "pass"]
        # after two looks the gap is known better: the plan passes closer to the robot width
        assert w < t < band[0]


def test_compressed_json_has_the_structured_fields_on_every_outcome(compressed):
    d = json.loads(json.dumps(compressed.to_dict()))
    looks = [n for n in d["nodes"] if n["type"] == "decision"]
    outs = [o for n in looks for o in n["outcomes"]]
    assert len(outs) == sum(len(n.branches) for n in compressed.nodes()
                            if isinstance(n, DecisionNode))
    assert len(looks) > 1, "the default looks again for some readings"
    for n in looks:
        assert {o["hypothesis"] for o in n["outcomes"]} == COMBINATIONS
    for o in outs:
        assert {"hypothesis", "variable", "interval", "unit"} <= set(o), o
        assert o["variable"] == "d" and o["unit"] == "m" and len(o["interval"]) == 2


def test_the_executor_refuses_an_unknown_combination(problem, compressed):
    ex = compressed.executor(problem)
    with pytest.raises(OutsidePlan, match="L9-R9"):
        ex.observe(beliefplan.Reading("L9-R9", 0.7))
    with pytest.raises(OutsidePlan, match="L9-R9"):
        ex.observe(("L9-R9", 0.7))
    assert ex.node is compressed.root, "a refused reading does not move the run"
    assert ex.observe(("L1-R1", 0.70)).name == "pass"


@pytest.mark.parametrize("bad", [object(), 3 + 4j, [0.6], None], ids=["object", "complex", "list", "None"])
def test_a_measurement_the_problem_cannot_read_is_named(problem, compressed, bad):
    ex = compressed.executor(problem)
    with pytest.raises(InvalidProblem, match="cannot read the measurement") as info:
        ex.observe(bad)
    assert repr(bad) in str(info.value)


# ------------------------------------------------------------------ readings
def test_a_step_reads_the_report_and_the_fused_gap(problem, default_plan):
    rng = np.random.default_rng(11)
    action, b, pose = default_plan.first_action, problem.initial_belief, problem.initial_pose
    for _ in range(4):
        world = problem.capability(beliefplan.Simulator).sample_world(rng)
        st = problem.capability(beliefplan.Simulator).step(world, b, pose, action, rng)
        r = st.reading
        assert r is not None and r.label is None, "structured readings only"
        assert r.name in COMBINATIONS and 0.3 < r.value < 2.0
        pr = problem.sensor.prediction_for(b, action, r.name)
        k = pr.classify(r.value)
        assert st.label == pr.labels[k] and pr.conditions()[k].matches(r)


@pytest.mark.parametrize("episodes", [10, pytest.param(40, marks=pytest.mark.slow)])
def test_simulating_the_compressed_plan_is_simulating_the_plan(problem, default_plan, compressed,
                                                              episodes):
    """The same seed takes the same branches: realized costs equal episode by episode."""
    full = beliefplan.simulate(problem, default_plan, episodes=episodes, seed=7)
    comp = beliefplan.simulate(problem, compressed, episodes=episodes, seed=7)
    assert np.array_equal(full.costs, comp.costs)
    assert full.events == comp.events
    assert comp.planned_cost == default_plan.expected_cost
    assert abs(comp.z_score) < 4.0, comp.to_dict()
    leaves = sum(1 for n in compressed.nodes() if isinstance(n, LeafNode))
    assert sum(comp.leaf_counts.values()) == episodes and len(comp.leaf_counts) <= leaves


def test_a_rendered_pair_picks_the_branch_the_simulation_picks(problem, compressed):
    """A robot's loop: the pair from the cameras at the viewpoint goes to the executor."""
    root = compressed.root
    action, b, pose = root.action, problem.initial_belief, problem.initial_pose
    rng = np.random.default_rng(5)
    seen = set()
    sim = problem.capability(beliefplan.Simulator)
    for e in range(8):
        world = sim.sample_world(rng)
        st = sim.step(world, b, pose, action, np.random.default_rng(100 + e))
        want = select(root, st.reading)
        pair = sim.render_pair(world, action, np.random.default_rng(100 + e))
        ex = compressed.executor(problem)
        # a decision, or the second look of an L1-R1 reading in the band
        nxt = want.node.decision if isinstance(want.node, LeafNode) else want.node.action
        assert ex.observe(pair) is nxt
        assert ex.history[-1].branch is want and ex.history[-1].reading == st.reading
        ex.reset()
        ex.observe(problem.sensor.look_at(pair, action, b))  # the matched pair, as a Look
        assert ex.history[-1].branch is want
        seen.add(want.text)
    assert len(seen) >= 2


def test_a_pair_needs_the_viewpoint_and_the_belief(problem, compressed):
    action = compressed.root.action
    world = problem.capability(beliefplan.Simulator).sample_world(np.random.default_rng(2))
    other = next(a for a in problem.all_actions if a.target != action.target)
    pair = problem.capability(beliefplan.Simulator).render_pair(world, other, 1)
    with pytest.raises(InvalidProblem, match="taken at pose"):
        problem.sensor.reading(problem.initial_belief, problem.initial_pose, action, pair)
    with pytest.raises(InvalidProblem, match="without the plan's belief"):
        pair = problem.capability(beliefplan.Simulator).render_pair(world, action, 1)
        problem.sensor.reading(None, problem.initial_pose, action, pair)
    looked = Look(("L1", "R2"), (np.zeros(2), np.array([0.9, 0.0])), ("clean", "clean"))
    r = problem.sensor.reading(None, problem.initial_pose, action, looked)
    assert (r.name, r.value) == ("L1-R2", pytest.approx(0.9))
    with pytest.raises(InvalidProblem, match=r"viewpoint \(9\.0, 9\.0\)"):
        problem.sensor.reading(problem.initial_belief, problem.initial_pose,
                        beliefplan.Action("look@far", (9.0, 9.0)), pair)


def test_readings_pass_through(problem, compressed):
    root = compressed.root
    b, x, a = root.belief, root.pose, root.action
    r = beliefplan.Reading("L2-R1", 0.8)
    assert problem.sensor.reading(b, x, a, r) is r
    assert problem.sensor.reading(b, x, a, ("L2-R1", 0.8)) == r
    assert problem.sensor.reading(b, x, a, {"name": "L2-R1", "value": 0.8}) == r
    assert problem.sensor.reading(b, x, a, "L2-R1") == beliefplan.Reading("L2-R1")


# ------------------------------------------------------------------ cutting outcomes
def _cases(problem, default_plan):
    b0, x0 = problem.initial_belief, problem.initial_pose
    actions = [default_plan.first_action, *problem.all_actions[::9]]
    later = [o.belief for o in problem.outcomes(b0, x0, problem.all_actions[3])][::2]
    return [(b, a) for b in (b0, *later) for a in actions]


def test_cut_outcomes_sum_to_one_and_keep_the_pass_probability(problem, default_plan):
    w = problem.scenario.robot_width
    x0 = problem.initial_pose
    cuts = {_key("L1-R1"): (0.58, 0.6, 0.6155, 0.64), _key("L2-R1"): (0.8,), _key("L2-R2"): (1.2, 1.4),
            _key("L7-R7"): (0.5,), ("L1-R2", (), "w"): (0.1,)}
    for b, a in _cases(problem, default_plan):
        outs = problem.sensor.outcomes_cut(b, x0, a, cuts)
        assert outs is not None
        assert sum(o.probability for o in outs) == pytest.approx(1.0, abs=1e-12)
        lhs = sum(o.probability * o.belief.p_pass(w) for o in outs)
        assert lhs == pytest.approx(b.p_pass(w), abs=1e-12)
        # every outcome lies in one cell between the cuts
        for o in outs:
            pts = cuts.get(o.condition.discrete, ())
            (lo, hi), = o.condition.intervals
            assert not any(lo < p < hi for p in pts), (o.condition.text(), pts)
        # a report not named keeps its outcomes
        plain = [o for o in problem.outcomes(b, x0, a) if o.condition.hypothesis == "L1-R2"]
        same = [o for o in outs if o.condition.hypothesis == "L1-R2"]
        assert [(o.probability, o.belief, o.label, o.condition) for o in same] == \
               [(o.probability, o.belief, o.label, o.condition) for o in plain]


def _tail(h, w):
    """min(P(gap >= w), P(gap < w)) under the hypothesis's normal."""
    from scipy.special import ndtr

    p = float(ndtr((h.gap_mean - w) / math.sqrt(h.gap_var)))
    return min(p, 1.0 - p)


def test_cutting_at_the_own_edges_reproduces_the_outcomes(problem, default_plan):
    """Probabilities, conditions and the pass probability to 1e-12; the representatives too
    where they are defined by more than rounding.

    A representative keeps P(gap >= W | bin) exact; in a bin where that is below about 1e-8
    (the bins far from W), both beliefplan.beliefs.discretize_fused_mean and fused_mean_cells get it
    from a difference rounded to nothing, and their representatives differ (by up to 1.6 mm
    here) while both give the probability to rounding.
    """
    w = problem.scenario.robot_width
    x0 = problem.initial_pose
    n = problem.scenario.outcome_bins

    def mean_tol(h, tail):
        # The representative is t + s1 * ndtri(q) with q = P(gap < W, bin) / P(bin), the
        # numerator a difference of two bivariate normal CDF values near 1, each rounded to
        # about eps = 2.2e-16.  So q carries an absolute error of about n * eps (P(bin) = 1/n),
        # and in the tail ndtri turns it into s1 * n * eps / (|z| q) on the mean.  Relative to
        # that scale, s1 / q, the two computations agree to 1e-15 * n (measured: 24 bins, L1-R1,
        # q = 1.1e-7, s1 = 1.5 mm differ by 1.5e-11 m, 20 times below this tolerance; 6 bins
        # differed by at most 3.5e-13 m, so abs=1e-12 passed with 6 bins but not with 24).
        return 1e-12 + 1e-15 * n * math.sqrt(h.gap_var) / tail

    for b, a in _cases(problem, default_plan):
        outs = problem.outcomes(b, x0, a)
        cuts = {}
        for o in outs:
            cuts.setdefault(o.condition.discrete, set()).update(o.condition.cuts)
        cuts = {k: tuple(sorted(v)) for k, v in cuts.items() if v}
        cut = problem.sensor.outcomes_cut(b, x0, a, cuts)
        assert len(cut) == len(outs)
        for o, c in zip(outs, cut):
            assert c.probability == pytest.approx(o.probability, abs=1e-12)
            assert c.condition.same_as(o.condition) and c.label == o.label
            assert c.pose == o.pose
            assert c.belief.p_pass(w) == pytest.approx(o.belief.p_pass(w), abs=1e-12)
            for h, g in zip(o.belief.hypotheses, c.belief.hypotheses, strict=True):
                assert (g.label, g.gap_var) == (h.label, h.gap_var)
                assert g.weight == pytest.approx(h.weight, abs=1e-12)
                assert g.p_pass(w) == pytest.approx(h.p_pass(w), abs=1e-12)
                tail = _tail(h, w)
                if tail >= 1e-7:
                    assert g.gap_mean == pytest.approx(h.gap_mean, abs=mean_tol(h, tail))


def test_cut_points_within_round_off_of_an_edge_add_no_cell(problem, default_plan):
    b, x0, a = problem.initial_belief, problem.initial_pose, default_plan.first_action
    outs = problem.outcomes(b, x0, a)
    edges = [c for o in outs if o.condition.hypothesis == "L1-R1" for c in o.condition.cuts]
    t = sorted(set(edges))[2]
    cut = problem.sensor.outcomes_cut(b, x0, a, {_key("L1-R1"): (t * (1 + 1e-14),)})
    assert len(cut) == len(outs)


def test_a_bad_cut_is_named(problem, default_plan):
    b, x0, a = problem.initial_belief, problem.initial_pose, default_plan.first_action
    with pytest.raises(InvalidProblem, match="inf"):
        problem.sensor.outcomes_cut(b, x0, a, {_key("L1-R1"): (math.inf,)})
    with pytest.raises(InvalidProblem, match="'x'"):
        problem.sensor.outcomes_cut(b, x0, a, {_key("L1-R1"): ("x",)})


# ------------------------------------------------------------------ robustness to the width
@pytest.fixture(scope="module")
def rows():
    """The fixed 0.61 m plan on a 0.60 m robot and on its own width (every width of the study:
    the slow twin of the test below)."""
    return robustness(0.61, [0.6, 0.61])


def test_the_fixed_plan_on_its_own_width_costs_what_it_planned(rows, default_plan):
    own = next(r for r in rows if r.width == 0.61)
    assert own.evaluated_cost == pytest.approx(own.own_cost, abs=1e-9)
    assert own.own_cost == pytest.approx(default_plan.expected_cost, abs=1e-9)
    assert own.regret == pytest.approx(0.0, abs=1e-9)


def _no_width_does_better(rows) -> None:
    for r in rows:
        assert r.error is None, r
        if r.own_exact:
            assert r.regret >= -1e-9, r
    # widths whose own bins straddle the plan's threshold needed cutting
    assert any(r.cut_actions for r in rows)


def test_no_width_does_better_with_the_fixed_plan_than_with_its_own(rows):
    assert [r.width for r in rows] == [0.6, 0.61]
    _no_width_does_better(rows)


@pytest.mark.slow
def test_no_width_of_the_study_does_better_with_the_fixed_plan_than_with_its_own():
    rows = robustness(0.61)
    assert [r.width for r in rows] == [round(0.55 + 0.01 * k, 2) for k in range(11)]
    _no_width_does_better(rows)


def test_an_evaluation_error_is_reported_in_its_row(monkeypatch):
    def refuse(problem, plan, **kw):
        raise OutsidePlan("the plan's action 'look@(-0.50,0.50)' is not available")

    monkeypatch.setattr(beliefplan, "evaluate", refuse)
    (row,) = robustness(0.61, [0.6], horizon=1)  # (one look deep: the row is under test, not the plan)
    assert row.evaluated_cost is None and row.regret is None
    assert "OutsidePlan" in row.error and "look@(-0.50,0.50)" in row.error
    assert "error: OutsidePlan" in robustness_table([row])


def test_robustness_names_a_bad_width():
    with pytest.raises(InvalidProblem, match="-0.6"):
        robustness(-0.6, [0.6])
    with pytest.raises(InvalidProblem, match="robot_width"):
        robustness(0.61, [0.6], robot_width=0.6)
    assert RobustnessRow(0.6, 1.0, True, "pass", 1.5).regret == 0.5
