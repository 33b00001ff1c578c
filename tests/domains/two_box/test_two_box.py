"""The two-box domain: Fig. 12 structure, exclusion areas, matcher weights, scenario files,
exactness against exhaustive DP, and simulation (real rendering + matching) against the plan."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import beliefplan
from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.plans.plan import DecisionNode, LeafNode
from beliefplan.termination import DETOUR, PASS
from domains.two_box import TwoBoxBelief, TwoBoxProblem, load_scenario, make_two_box
from domains.two_box.plots import plan_paths


@pytest.fixture(scope="module")
def problem(two_box):
    return two_box


@pytest.fixture(scope="module")
def default_plan(two_box_plan):
    return two_box_plan


@pytest.fixture(scope="module")
def six_bins_plan():
    """The seven-branch one-look plan of Fig. 12's shape over every accepted cluster: 6 measurement
    bins (the default before the bin-count study of docs/two-box.md chose 24) and the linearized
    gap of eq. 4 (``exact_gap=0``; with the exact gap, the default since ab823d5, 6 bins look
    twice too), without the decision cuts (``decision_cuts=0``, the default since they came)."""
    p = make_two_box(outcome_bins=6, exact_gap=0, decision_cuts=0)
    return beliefplan.plan(p, horizon=p.scenario.horizon)


@pytest.fixture(scope="module")
def six_exact_bins_plan():
    """6 measurement bins with the default exact gap, without the decision cuts."""
    p = make_two_box(outcome_bins=6, decision_cuts=0)
    return beliefplan.plan(p, horizon=p.scenario.horizon)


def _leaves(node):
    """Every leaf under ``node`` (a plan node), depth first."""
    if isinstance(node, LeafNode):
        return [node]
    return [leaf for b in node.branches for leaf in _leaves(b.node)]


def test_registered_and_described():
    spec = beliefplan.registry()["two-box"]
    assert "pass" in spec.description and "detour" in spec.description


def test_fig12_structure_over_every_cluster_with_six_bins(six_bins_plan):
    """With 6 bins, the linearized gap and no decision cuts: one look, then a
    decision per reported combination (Fig. 12), over every accepted cluster: L1-L2 x R1-R3.  The
    narrow L2-R3 gap (R3 at disparity 68.09 px) detours."""
    plan = six_bins_plan
    root = plan.root
    assert isinstance(root, DecisionNode) and root.action.name.startswith("look@")
    assert all(isinstance(b.node, LeafNode) for b in root.branches), "one observation only"
    assert math.isclose(sum(b.probability for b in root.branches), 1.0, abs_tol=1e-9)
    pairs = {(b.label.split(" ")[0], b.node.decision.name) for b in root.branches}
    assert pairs == {("L1-R1", "pass"), ("L1-R1", "detour"), ("L1-R2", "pass"),
                     ("L1-R3", "pass"), ("L2-R1", "pass"), ("L2-R2", "pass"),
                     ("L2-R3", "detour")}
    assert len(plan_paths(plan)) == 7
    assert math.isclose(plan.expected_cost, 7.886319695840825, rel_tol=1e-12)
    assert plan.notes == (), "nothing is dropped by default"


def _l1_r1_kinds(plan):
    """The plan's L1-R1 root branches, in the order of the gap, and what each does: ``detour``,
    ``pass`` or ``look`` (a second look)."""
    l1r1 = [b for b in plan.root.branches if b.label.startswith("L1-R1")]
    kinds = ["look" if isinstance(b.node, DecisionNode) else b.node.decision.name for b in l1r1]
    return l1r1, kinds


def _check_second_look(root, b):
    """``b``'s second look: another viewpoint, a decision for every report; L1-R1 detours below
    a threshold and passes above it, and the narrow L2-R3 detours."""
    second = b.node
    assert second.action.name.startswith("look@") and second.action != root.action
    assert all(isinstance(c.node, LeafNode) for c in second.branches), "two looks at most"
    assert math.isclose(sum(c.probability for c in second.branches), 1.0, abs_tol=1e-9)
    assert {c.node.decision.name for c in second.branches} == {"pass", "detour"}
    inner = [c.node.decision.name for c in second.branches if c.label.startswith("L1-R1")]
    assert inner[0] == "detour" and inner[-1] == "pass", inner
    assert inner == sorted(inner, key=["detour", "pass"].index), inner
    assert all(c.node.decision.name == "detour" for c in second.branches
               if c.label.startswith("L2-R3"))


def test_the_default_plan_looks_again_on_l1_r1_readings_in_a_band(problem, default_plan,
                                                                   six_exact_bins_plan):
    """24 bins, the exact gap and the decision cuts (the defaults): one look; L1-R1 readings
    below 0.6132 m detour, those in the band 0.6132-0.6165 m (four cells) look again from one
    other viewpoint, those above pass; L2-R3 detours and every other report passes at once.  The
    band ends at the cut where P(gap >= W) reaches 1 - delta, inside an equal-probability bin
    (0.6157-0.6168 m), which the plan without the cuts had to look again on whole: 7.89162
    against 7.89657.  More than 6 uncut bins' 7.87478, which pass on readings finer bins show to
    be too risky (docs/two-box.md, "How many measurement bins")."""
    root = default_plan.root
    assert isinstance(root, DecisionNode) and root.action.name == "look@(-0.50,0.50)"
    assert root.action == six_exact_bins_plan.root.action
    assert math.isclose(sum(b.probability for b in root.branches), 1.0, abs_tol=1e-9)
    assert {b.label.split(" ")[0] for b in root.branches} == {f"L{i}-R{j}" for i in (1, 2)
                                                             for j in (1, 2, 3)}
    again = [b for b in root.branches if isinstance(b.node, DecisionNode)]
    assert all(b.label.startswith("L1-R1") for b in again)  # only the ambiguous gap, again
    assert len(again) == 4, [b.label for b in again]
    assert len({b.node.action for b in again}) == 1
    assert again[0].node.action.name == "look@(-1.00,0.75)"
    for b in again:
        _check_second_look(root, b)
    # the looks again are one band of readings between those that detour and those that pass
    l1r1, kinds = _l1_r1_kinds(default_plan)
    assert len(l1r1) == problem.scenario.outcome_bins + 1 == 25  # one decision cut
    assert kinds[0] == "detour" and kinds[-1] == "pass"
    assert kinds == sorted(kinds, key=["detour", "look", "pass"].index), kinds
    (low, _), = again[0].condition.intervals
    (_, high), = again[-1].condition.intervals
    assert (round(low, 4), round(high, 4)) == (0.6132, 0.6165)
    w = problem.scenario.robot_width
    assert w < low < high < w + 0.01, (w, low, high)  # just above the robot width
    for b in root.branches:
        if not b.label.startswith("L1-R1"):
            assert isinstance(b.node, LeafNode)
            want = "detour" if b.label.startswith("L2-R3") else "pass"
            assert b.node.decision.name == want, b.label
    assert math.isclose(default_plan.expected_cost, 7.89162448660547, rel_tol=1e-12)
    uncut = make_two_box(decision_cuts=0)
    uncut_plan = beliefplan.plan(uncut, horizon=uncut.scenario.horizon)
    assert math.isclose(uncut_plan.expected_cost, 7.8965700306123425, rel_tol=1e-12)
    assert default_plan.expected_cost > six_exact_bins_plan.expected_cost
    assert default_plan.notes == (), "nothing is dropped by default"


def test_six_bins_with_the_exact_gap_look_again_on_one_l1_r1_bin(problem, six_exact_bins_plan,
                                                                 six_bins_plan):
    """``outcome_bins=6`` with the exact gap (the default), no cuts: L1-R1 detours below 0.6125 m, looks
    again from the same other viewpoint as 24 bins on 0.6125-0.6157 m and passes above; 7.87478,
    below the linearized gap's one-look 7.88632 (whose P(pass | L1-R1) is too low)."""
    plan = six_exact_bins_plan
    root = plan.root
    again = [b for b in root.branches if isinstance(b.node, DecisionNode)]
    assert [b.text for b in again] == ["L1-R1, 0.6125 <= d < 0.6157 m"]
    assert again[0].node.action.name == "look@(-1.00,0.75)"
    _check_second_look(root, again[0])
    _, kinds = _l1_r1_kinds(plan)
    assert kinds == ["detour"] * 4 + ["look", "pass"], kinds
    for b in root.branches:
        if not b.label.startswith("L1-R1"):
            want = "detour" if b.label.startswith("L2-R3") else "pass"
            assert b.node.decision.name == want, b.label
    assert math.isclose(plan.expected_cost, 7.8747784580515745, rel_tol=1e-12)
    assert plan.expected_cost < six_bins_plan.expected_cost
    assert plan.notes == ()


def test_a_cap_of_two_and_six_bins_reproduce_fig12(problem, six_bins_plan):
    """The paper's configuration, ``max_hypotheses=2, outcome_bins=6, exact_gap=0, decision_cuts=0``
    (the defaults before the bins study, the exact gap and the cuts), drops R3 and gives back
    Fig. 12: one look, five branches, expected cost 7.84098 (7.88632 over every cluster), and a
    note naming R3.  (Its calibration is shipped beside the default's.)  With the exact gap the
    same cap and bins look again (7.82657); with the cuts, its pass bin (which straddled 0.95) is
    split: 7.85769."""
    p = make_two_box(max_hypotheses=2, outcome_bins=6, exact_gap=0, decision_cuts=0)
    plan = beliefplan.plan(p, horizon=p.scenario.horizon)
    assert math.isclose(plan.expected_cost, 7.8409822956194954, rel_tol=1e-12)  # as before the change
    assert plan.expected_cost < six_bins_plan.expected_cost
    root = plan.root
    assert root.action == six_bins_plan.root.action
    assert all(isinstance(b.node, LeafNode) for b in root.branches)
    pairs = {(b.label.split(" ")[0], b.node.decision.name) for b in root.branches}
    assert pairs == {("L1-R1", "pass"), ("L1-R1", "detour"), ("L1-R2", "pass"),
                     ("L2-R1", "pass"), ("L2-R2", "pass")}
    assert len(plan_paths(plan)) == 5
    assert int(p.viewpoints.allowed.sum()) == 53
    assert int(problem.viewpoints.allowed.sum()) == 27  # more hypotheses, more ambiguous views
    assert len(plan.notes) == 1 and "R: disparity 68.09 px (weight 0.169)" in plan.notes[0]
    exact = make_two_box(max_hypotheses=2, outcome_bins=6, decision_cuts=0)
    exact_plan = beliefplan.plan(exact, horizon=exact.scenario.horizon)
    assert math.isclose(exact_plan.expected_cost, 7.826566819123537, rel_tol=1e-12)
    assert [b.text for b in exact_plan.root.branches if isinstance(b.node, DecisionNode)] == [
        "L1-R1, 0.6125 <= d < 0.6157 m"]
    cut = make_two_box(max_hypotheses=2, outcome_bins=6, exact_gap=0)
    cut_plan = beliefplan.plan(cut, horizon=cut.scenario.horizon)
    assert math.isclose(cut_plan.expected_cost, 7.857694111067881, rel_tol=1e-12)
    assert len(cut_plan.root.branches) == len(root.branches) + 1


def test_json_labels_outcomes_and_leaves(default_plan):
    d = json.loads(json.dumps(default_plan.to_dict()))
    nodes = d["nodes"]
    outs = nodes[d["root"]]["outcomes"]
    assert {o["label"].split(",")[0] for o in outs} == {f"L{i}-R{j}" for i in (1, 2)
                                                      for j in (1, 2, 3)}
    # a root outcome ends in a decision or in a second look whose outcomes all do
    decisions = set()
    for o in outs:
        n = nodes[o["node"]]
        if n["type"] == "decision":
            assert n["action"].startswith("look@")
            kids = [nodes[c["node"]] for c in n["outcomes"]]
            assert {k["type"] for k in kids} == {"leaf"}
            decisions |= {k["decision"] for k in kids}
        else:
            decisions.add(n["decision"])
    assert decisions == {"pass", "detour"}
    # each label states the outcome's interval, as the text rendering does (issue 23)
    assert [o["label"] for o in outs] == [b.text for b in default_plan.root.branches]
    assert any(", d < " in o["label"] or " <= d < " in o["label"] or ", d >= " in o["label"] for o in outs)
    assert d["notes"] == []


def test_decisions_follow_fig2(problem, default_plan, six_bins_plan, six_exact_bins_plan):
    """Every leaf of the plan, after one look or two, passes only where Fig. 2 allows it."""
    w, delta = problem.scenario.robot_width, problem.scenario.delta
    for plan in (default_plan, six_bins_plan, six_exact_bins_plan):
        leaves = _leaves(plan.root)
        assert {leaf.decision.name for leaf in leaves} == {"pass", "detour"}
        for leaf in leaves:
            if leaf.decision.name == "pass":
                assert leaf.belief.p_pass(w) >= 1 - delta
    p0 = problem.initial_belief.p_pass(w)
    assert delta < p0 < 1 - delta, "the first look alone must not decide"


def test_decisions_are_the_threshold_rule_of_fig2(problem, default_plan):
    """The problem's decisions are beliefplan.ThresholdRule's, with the scenario's delta."""
    w = problem.scenario.robot_width
    rule = beliefplan.ThresholdRule(problem.scenario.delta)
    assert problem.rule == rule
    h = problem.initial_belief.hypotheses[0]
    narrow = TwoBoxBelief([h._replace(weight=1.0, gap_mean=w - 0.1)])  # case (c): detour
    beliefs = [problem.initial_belief, narrow] + [b.node.belief for b in default_plan.root.branches]
    assert {rule.final_decision(b.p_pass(w)) for b in beliefs} == {None, PASS,
                                                                   DETOUR}
    for b in beliefs:
        p = b.p_pass(w)
        assert tuple(problem.decisions(b, problem.initial_pose)) == rule.decisions(p)
        assert problem.final_decision(b, problem.initial_pose) == rule.final_decision(p)


def test_the_constructor_takes_pieces_and_renders_nothing(problem, default_plan, monkeypatch):
    """from_scenario renders, matches and calibrates; the constructor only ties the pieces."""
    import domains.two_box.problem as module

    def refuse(*args, **kwargs):
        raise AssertionError("the constructor must not render, match or calibrate")

    monkeypatch.setattr(module, "first_view", refuse)
    monkeypatch.setattr(module, "load_calibration", refuse)
    again = TwoBoxProblem(problem.scenario, problem.view, problem.viewpoints,
                          calibration=problem.calibration)
    plan = beliefplan.plan(again, horizon=again.default_horizon)
    assert plan.expected_cost == default_plan.expected_cost
    assert plan.first_action == default_plan.first_action
    ideal = TwoBoxProblem(problem.scenario, problem.view, problem.viewpoints)
    assert ideal.calibration is None and ideal.sensor.calibration is None
    # a given view is not rendered again, and False is the ideal sensor
    assert TwoBoxProblem.from_scenario(problem.scenario, view=problem.view,
                                       calibration=False).calibration is None
    with pytest.raises(InvalidProblem, match="calibration must be a Calibration"):
        TwoBoxProblem.from_scenario(problem.scenario, view=problem.view, calibration="shipped")


def test_exclusion_areas(problem, default_plan):
    vp = problem.viewpoints
    assert vp.ambiguous.any() and vp.allowed.any()
    chosen = default_plan.root.action.target
    i = int(np.argmin(np.linalg.norm(vp.grid_points - np.array(chosen), axis=1)))
    assert vp.allowed[i]
    # the line of sight through L1 and L2 (it passes the start's left lens): from a view
    # with a lens on it the false match may fall where the first one did, so it is excluded
    sc = problem.scenario
    mix = problem.view.left_mixture
    a, b = (np.asarray(c.mean) for c in mix.components)
    u = (a - b) / np.linalg.norm(a - b)

    def off_line(q):
        rel = q - b
        return abs(rel[0] * u[1] - rel[1] * u[0])

    on_line = []
    for i, q in enumerate(vp.grid_points):
        rig = vp.rig.looking_at(q, vp.look_at)
        in_range = sc.disparity_min < rig.disparity(b) < sc.disparity_max  # F' can be matched
        if in_range and min(off_line(c) for c in rig.lens_centers()) < 0.03:
            on_line.append(i)
    assert on_line
    assert vp.ambiguous[on_line].all()
    # the observation points offered to the planner are exactly the allowed ones
    offered = {a.target for a in problem.actions(problem.initial_belief, (-9.0, -9.0))}
    allowed = {(round(float(x), 6), round(float(z), 6)) for x, z in vp.grid_points[vp.allowed]}
    assert offered == allowed


def _vote_shares(feature):
    """The weights the matcher's votes give: each accepted cluster's votes over all accepted."""
    votes = sorted((c.votes for c in feature.clusters if c.accepted), reverse=True)
    return [v / sum(votes) for v in votes]


def test_weights_come_from_the_matcher(problem):
    b = problem.initial_belief
    wl = dict(zip(problem.view.left_mixture.labels, problem.view.left_mixture.weights))
    wr = dict(zip(problem.view.right_mixture.labels, problem.view.right_mixture.weights))
    for h in b.hypotheses:
        assert math.isclose(h.weight, wl[h.left] * wr[h.right], rel_tol=1e-12)
    # every accepted cluster is a hypothesis, weighted by its share of the accepted votes:
    # left 39 and 25 votes (of 64), right 39, 25 and 13 (of 77; R3 at disparity 68.09 px)
    left, right = _vote_shares(problem.view.left), _vote_shares(problem.view.right)
    assert len(left) == 2 and len(right) == 3 and not math.isclose(left[0], 0.5)
    assert [w for _, w in problem.view.left.hypotheses] == pytest.approx(left, rel=1e-12)
    assert [w for _, w in problem.view.right.hypotheses] == pytest.approx(right, rel=1e-12)
    assert right == pytest.approx([39 / 77, 25 / 77, 13 / 77], rel=1e-12)
    assert problem.view.right.hypotheses[2][0] == pytest.approx(68.09, abs=0.005)
    expected = {f"L{i + 1}-R{j + 1}": wi * wj for i, wi in enumerate(left)
                for j, wj in enumerate(right)}
    assert {h.label: h.weight for h in b.hypotheses} == pytest.approx(expected, rel=1e-12)
    assert problem.view.dropped == {}
    # other stripes, other clusters: other labels and weights, again the matcher's votes
    other = make_two_box(stripe_count=2.5, calibration_worlds=0)  # weights only: no calibration
    ol, orr = _vote_shares(other.view.left), _vote_shares(other.view.right)
    assert (len(ol), len(orr)) != (len(left), len(right))
    assert {h.label: h.weight for h in other.initial_belief.hypotheses} == pytest.approx(
        {f"L{i + 1}-R{j + 1}": wi * wj for i, wi in enumerate(ol) for j, wj in enumerate(orr)},
        rel=1e-12)
    # capped at two per feature, both have the labels of Fig. 12 but other weights
    capped = make_two_box(max_hypotheses=2, calibration_worlds=0)
    other2 = make_two_box(stripe_count=2.5, max_hypotheses=2, calibration_worlds=0)
    labels = [h.label for h in capped.initial_belief.hypotheses]
    assert labels == ["L1-R1", "L1-R2", "L2-R1", "L2-R2"]
    assert [h.label for h in other2.initial_belief.hypotheses] == labels
    assert not np.allclose([h.weight for h in other2.initial_belief.hypotheses],
                           [h.weight for h in capped.initial_belief.hypotheses])
    # the cap keeps the two heaviest clusters, renormalized: right 39 and 25 of 64
    assert [w for _, w in capped.view.right.hypotheses] == pytest.approx([39 / 64, 25 / 64])


def test_scenario_toml_and_errors(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[robot]\nwidth = 0.55\n[search]\nspacing = 0.5\n[planning]\ndelta = 0.1\n")
    s = load_scenario(f)
    assert (s.robot_width, s.search_spacing, s.delta) == (0.55, 0.5, 0.1)
    assert load_scenario(f, robot_width=0.6).robot_width == 0.6
    p = beliefplan.make("two-box", scenario=str(f), search_spacing=0.5)
    assert p.scenario.robot_width == 0.55
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nwidth = 1\n")
    with pytest.raises(ParseError, match="invalid TOML"):
        load_scenario(bad)
    bad.write_text("[robot]\nheight = 1\n")
    with pytest.raises(ParseError, match="robot_height"):
        load_scenario(bad)
    with pytest.raises(ParseError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(InvalidProblem, match=r"two-box: robot_width must be a finite number in "
                                             r"\(0, 100\], got -1.0"):
        load_scenario(robot_width=-1.0)
    with pytest.raises(InvalidProblem, match=r"delta must be a finite number in \(0, 0.5\), got 0.7"):
        load_scenario(delta=0.7)
    with pytest.raises(InvalidProblem, match=r"outcome_bins must be a whole number in \[1, 64\], "
                                             r"got 2.5"):
        load_scenario(outcome_bins=2.5)
    assert load_scenario(outcome_bins=4.0).outcome_bins == 4
    with pytest.raises(InvalidProblem, match="robot_width must be a finite number .* got 'wide'"):
        load_scenario(robot_width="wide")
    with pytest.raises(InvalidProblem, match=r"stripe_low must be a finite number in \[0, 255\]"):
        load_scenario(stripe_low=300)
    bad.write_text("[robot]\nwidth = -0.5\n")
    with pytest.raises(InvalidProblem, match="bad.toml:2: two-box: robot_width .* got -0.5"):
        load_scenario(bad)
    with pytest.raises(InvalidProblem, match="no parameter 'nonsense'"):
        beliefplan.make("two-box", nonsense=1)
    with pytest.raises(InvalidProblem, match="left box must lie left"):
        load_scenario(left_box_x_max=0.5)


def test_roadmap_is_networkx_and_costs_consistent(problem):
    import networkx as nx

    r = problem.roadmap
    assert isinstance(r.graph, nx.Graph) and "passage-in" in r.graph
    x = (problem.scenario.start_x, problem.scenario.start_z)
    assert r.pass_cost(x) < r.detour_cost(x) < r.blocked_cost(x)


@pytest.mark.parametrize("area", [
    pytest.param(dict(search_x_min=-1.0, search_x_max=0.0), id="4-viewpoints"),  # 0.7 s exhaustive
    pytest.param({}, marks=pytest.mark.slow, id="9-viewpoints"),  # 4 s
])
def test_full_planner_matches_exhaustive_on_coarse_grid(area):
    p = make_two_box(search_spacing=0.5, **area)
    full = beliefplan.plan(p, horizon=2)
    exact = beliefplan.plan(p, horizon=2, hill_climb=False, memoize=False, branch_and_bound=False)
    assert exact.exact
    assert full.expected_cost == pytest.approx(exact.expected_cost, abs=1e-9)
    assert full.first_action == exact.first_action
    assert full.stats.actions_evaluated < exact.stats.actions_evaluated


def _check_simulation(problem, plan, episodes: int) -> None:
    res = beliefplan.simulate(problem, plan, episodes=episodes, seed=7)
    assert abs(res.z_score) < 4.0, res.to_dict()
    # the second look resolves the correspondences in nearly every episode
    c = res.events
    assert c.get("resolved-true", 0) >= 0.9 * episodes
    # one count per look of each kind: status and correctness per feature, the combination
    looks = c.get("resolved-true", 0) + c.get("resolved-wrong", 0)
    assert looks >= episodes  # the default plan looks once or twice in every episode
    for side in ("left", "right"):
        assert sum(c.get(f"{side} {st}", 0) for st in ("clean", "split", "lost")) == looks
        assert c.get(f"{side} right", 0) + c.get(f"{side} wrong", 0) == looks
    assert res.to_dict()["events"] == c


def test_simulate_agrees_with_plan(problem, default_plan):
    """Rendered second views, matched by LDH, followed through the plan (50 episodes, about 2 s;
    the 200-episode run is marked slow)."""
    _check_simulation(problem, default_plan, 50)


@pytest.mark.slow
def test_simulate_agrees_with_plan_over_200_episodes(problem, default_plan):
    """As above over 200 episodes (about 8 s)."""
    _check_simulation(problem, default_plan, 200)
