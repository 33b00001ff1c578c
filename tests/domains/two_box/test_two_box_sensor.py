"""The two-box second look: calibration on the real matcher, reports weighed by eq. 1-2, and the
martingale that makes the planner's bounds admissible, each against an independent computation."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="union-attr"
from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

import beliefplan
from beliefplan import InvalidProblem, ParseError
from beliefplan.measurement import bin_index
from beliefplan.plans import DecisionNode, LeafNode
from beliefplan.termination import DETOUR, PASS
from domains.two_box import TwoBoxProblem, make_two_box
from domains.two_box.calibrate import calibrate
from domains.two_box.calibration import (
    DEFAULT_CALIBRATION_PATH,
    Calibration,
    describe,
    scenario_fingerprint,
)
from domains.two_box.scenario import load_scenario


@pytest.fixture(scope="module")
def problem(two_box):
    return two_box


def _posteriors(problem, belief, action):
    outs = problem.sensor.outcomes(belief, problem.initial_pose, action)
    return outs


def test_default_scenario_uses_the_shipped_calibration(problem):
    cal = problem.calibration
    assert cal is not None
    assert cal.fingerprint == scenario_fingerprint(problem.scenario)
    shipped = Calibration.load(DEFAULT_CALIBRATION_PATH)
    assert cal.fingerprint == shipped.fingerprint
    assert cal.worlds_per_combination == problem.scenario.calibration_worlds
    # every allowed viewpoint (27) was calibrated on 16 worlds per combination, and there are
    # six combinations (L1-L2 x R1-R3): 96 looks per viewpoint and feature
    assert len(cal.points) == len(problem.viewpoints.points) == 27
    assert cal.labels == (("L1", "L2"), ("R1", "R2", "R3"))
    combos = len(problem.initial_belief.hypotheses)
    assert combos == len(cal.labels[0]) * len(cal.labels[1]) == 6
    for side in (0, 1):
        k = len(cal.labels[side])
        assert cal.counts[side].shape == (27, k, k)
        assert np.all(cal.counts[side].sum(axis=(1, 2)) == combos * cal.worlds_per_combination)
    text = describe(cal)
    assert "wrong" in text and "viewpoints" in text


def test_fingerprint_ignores_planning_values_only():
    s = load_scenario()
    fp = scenario_fingerprint(s)
    for k, v in (("robot_width", 0.58), ("search_spacing", 0.5), ("delta", 0.1),
                 ("outcome_bins", 4), ("horizon", 2)):
        assert scenario_fingerprint(s.with_overrides(**{k: v})) == fp, k
    for k, v in (("stripe_count", 2.5), ("rig_baseline", 0.3), ("image_noise", 2.0),
                 ("right_box_x_min", 0.31)):
        assert scenario_fingerprint(s.with_overrides(**{k: v})) != fp, k


def test_confusion_rows_are_smoothed_probabilities(problem):
    cal = problem.calibration
    for side in (0, 1):
        for p in cal.points[:10]:
            c = cal.confusion(side, p)
            assert np.allclose(c.sum(axis=1), 1.0) and np.all(c > 0)
            raw = cal.counts[side][cal.nearest(p)]
            assert np.allclose(c, (raw + 0.5) / (raw + 0.5).sum(axis=1, keepdims=True))


def test_report_probabilities_are_bayes_over_reports(problem):
    """Outcome probabilities and posterior weights against a plain enumeration (eq. 1-2)."""
    b = problem.initial_belief
    cal = problem.calibration
    for action in problem.all_actions[::7]:
        outs = problem.sensor.outcomes(b, problem.initial_pose, action)
        assert math.isclose(sum(o.probability for o in outs), 1.0, abs_tol=1e-12)
        cl, cr = cal.confusion(0, action.target), cal.confusion(1, action.target)
        L, R = cal.labels
        for o in outs:
            rep = o.label.split(" ")[0]
            a, c = rep.split("-")
            lik = {h.label: cl[L.index(h.left), L.index(a)] * cr[R.index(h.right), R.index(c)]
                   for h in b.hypotheses}
            z = sum(h.weight * lik[h.label] for h in b.hypotheses)
            got = {h.label: h.weight for h in o.belief.hypotheses}
            for h in b.hypotheses:
                assert got[h.label] == pytest.approx(h.weight * lik[h.label] / z, abs=1e-12)
        by_report: dict[str, float] = {}
        for o in outs:
            r = o.label.split(" ")[0]
            by_report[r] = by_report.get(r, 0.0) + o.probability
        for a, c in itertools.product(L, R):
            want = sum(h.weight * cl[L.index(h.left), L.index(a)] * cr[R.index(h.right), R.index(c)]
                       for h in b.hypotheses)
            assert by_report[f"{a}-{c}"] == pytest.approx(want, abs=1e-12)


def test_pass_probability_is_a_martingale_over_every_look(problem):
    """E over a look's outcomes of P(gap >= W) equals the prior's, which makes the bounds admissible."""
    w = problem.scenario.robot_width
    beliefs = [problem.initial_belief]
    first = problem.sensor.outcomes(problem.initial_belief, problem.initial_pose,
                                    problem.all_actions[5])
    beliefs += [o.belief for o in first]
    for b in beliefs:
        for action in problem.all_actions[::4]:
            outs = problem.sensor.outcomes(b, problem.initial_pose, action)
            lhs = sum(o.probability * o.belief.p_pass(w) for o in outs)
            assert lhs == pytest.approx(b.p_pass(w), abs=1e-12)


def test_a_real_distance_falls_in_its_bin_closed_below(problem):
    """The simulation maps a fused distance to its outcome with beliefplan.measurement.bin_index."""
    b = problem.initial_belief
    action = beliefplan.plan(problem, horizon=problem.scenario.horizon).first_action
    preds = problem.sensor.predict(b, action)
    split = [pr for pr in preds if pr.edges]
    assert split, "the reported L1-R1 is split into bins"
    for pr in split:
        for k, e in enumerate(pr.edges):
            assert pr.classify(e) == k + 1 == bin_index(pr.edges, e)
            assert pr.classify(np.nextafter(e, -np.inf)) == k
        assert pr.classify(-np.inf) == 0 and pr.classify(np.inf) == len(pr.labels) - 1
    for pr in preds:
        assert problem.sensor.prediction_for(b, action, pr.label) is not None
        assert problem.sensor.prediction_for(b, action, pr.label).label == pr.label
    likeliest = max(preds, key=lambda pr: sum(pr.probs)).label
    assert problem.sensor.prediction_for(b, action, "L9-R9").label == likeliest


def test_a_step_returns_its_events_and_keeps_nothing_on_the_problem(problem):
    rng = np.random.default_rng(3)
    world = problem.capability(beliefplan.Simulator).sample_world(rng)
    action = problem.all_actions[0]
    before = dict(vars(problem))
    sim = problem.capability(beliefplan.Simulator)
    st = sim.step(world, problem.initial_belief, problem.initial_pose, action, rng)
    assert st.world is world and st.cost == problem.action_cost(
        problem.initial_belief, problem.initial_pose, action)
    assert {e.split(" ")[0] for e in st.events} >= {"left", "right"}
    assert sum(e.startswith("resolved-") for e in st.events) == 1
    assert st.label in {o.label for o in problem.sensor.outcomes(
        problem.initial_belief, problem.initial_pose, action)}
    assert not hasattr(problem, "sim_counts") and vars(problem).keys() == before.keys()


def test_ideal_sensor_reports_the_truth():
    p = make_two_box(calibration_worlds=0)
    assert p.calibration is None
    for o in p.sensor.outcomes(p.initial_belief, p.initial_pose, p.all_actions[0]):
        assert len(o.belief.hypotheses) == 1
        assert o.belief.hypotheses[0].label == o.label.split(" ")[0]


def _check_bounds_on_the_exact_plan(p, horizon: int) -> None:
    """Every node of the exhaustive DP's plan is at least the problem's lower bounds."""
    exact = beliefplan.plan(p, horizon=horizon, hill_climb=False, memoize=False,
                            branch_and_bound=False)
    checked = 0
    stack = [exact.root]
    while stack:
        node = stack.pop()
        if isinstance(node, DecisionNode):
            hints = p.capability(beliefplan.SearchHints)
            assert hints.lower_bound(node.belief, node.pose, node.horizon) <= node.expected_cost + 1e-12
            alb = hints.action_lower_bound(node.belief, node.pose, node.action, node.horizon)
            assert alb <= node.expected_cost + 1e-12
            checked += 1
            stack.extend(b.node for b in node.branches)
    assert checked >= 1
    full = beliefplan.plan(p, horizon=horizon)
    assert full.expected_cost == pytest.approx(exact.expected_cost, abs=1e-9)
    assert full.stats.actions_evaluated < exact.stats.actions_evaluated


@pytest.mark.parametrize("bins, horizon", [(6, 3), (24, 2)])
def test_bounds_are_admissible_on_the_exact_plan(bins, horizon):
    """Over the five coarse viewpoints with x <= 0, z <= 1 (they hold the coarse grid's best
    look): two looks with 6 bins (1 s), one look with the default's 24 (0.5 s; two looks with 24
    bins take 12 s, and the whole coarse grid longer: both marked slow).  The bounds rest on the
    martingale of P(pass) over the bins, which holds for any number of them."""
    _check_bounds_on_the_exact_plan(
        make_two_box(search_spacing=0.5, search_x_min=-1.0, search_x_max=0.0,
                     search_z_min=0.0, search_z_max=1.0, outcome_bins=bins), horizon)


@pytest.mark.slow
def test_bounds_are_admissible_on_the_exact_plan_with_24_bins_and_two_looks():
    _check_bounds_on_the_exact_plan(
        make_two_box(search_spacing=0.5, search_x_min=-1.0, search_x_max=0.0,
                     search_z_min=0.0, search_z_max=1.0), 3)


@pytest.mark.slow
def test_bounds_are_admissible_on_the_exact_plan_over_the_coarse_grid():
    """Every coarse viewpoint, two looks, with 12 bins (the martingale holds for any count; 24 bins
    over the whole grid took 143 s, and 24 bins with two looks are checked above)."""
    _check_bounds_on_the_exact_plan(make_two_box(search_spacing=0.5, outcome_bins=12), 3)


def test_calibrate_is_deterministic_and_round_trips(tmp_path):
    p = make_two_box(search_x_min=-1.0, search_x_max=0.0, search_z_min=0.25, search_z_max=0.5,
                     search_spacing=0.5, calibration_worlds=0)
    pieces = (p.scenario, p.initial_belief, p.viewpoints)
    n = len(p.viewpoints.points)
    assert 1 <= n <= 6
    seen = []
    a = calibrate(*pieces, worlds_per_combination=2, seed=3, processes=1,
                  progress=lambda d, n: seen.append((d, n)))
    b = calibrate(*pieces, worlds_per_combination=2, seed=3, processes=2)
    assert seen[-1] == (n, n)
    for side in (0, 1):
        assert np.array_equal(a.counts[side], b.counts[side])
        # n viewpoints x 6 combinations (L1-L2 x R1-R3) x 2 worlds each
        assert a.counts[side].sum() == n * len(p.initial_belief.hypotheses) * 2 == n * 6 * 2
    f = tmp_path / "cal.json"
    a.save(f)
    c = Calibration.load(f)
    assert c.fingerprint == a.fingerprint and np.array_equal(c.counts[1], a.counts[1])
    q = make_two_box(search_x_min=-1.0, search_x_max=0.0, search_z_min=0.25, search_z_max=0.5,
                     search_spacing=0.5, calibration_worlds=0)
    q2 = TwoBoxProblem(q.scenario, q.view, q.viewpoints, calibration=c)
    assert q2.calibration is c and q2.sensor.calibration is c
    assert TwoBoxProblem.from_scenario(q.scenario, view=q.view, calibration=c).calibration is c
    with pytest.raises(InvalidProblem, match="worlds_per_combination must be a whole number >= 1"):
        calibrate(*pieces, worlds_per_combination=0)
    with pytest.raises(InvalidProblem, match="processes must be a whole number >= 1, got 0"):
        calibrate(*pieces, worlds_per_combination=1, processes=0)


def test_bad_calibration_files_are_named(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text("{not json")
    with pytest.raises(ParseError, match="bad.json: line 1"):
        Calibration.load(f)
    good = json.loads(DEFAULT_CALIBRATION_PATH.read_text())
    for mutate, match in ((lambda d: d.update(version=99), "version 99"),
                          (lambda d: d.pop("counts"), "not a two-box calibration"),
                          (lambda d: d["counts"][0].pop(), "counts\\[0\\] has shape")):
        d = json.loads(json.dumps(good))
        mutate(d)
        f.write_text(json.dumps(d))
        with pytest.raises(ParseError, match=match):
            Calibration.load(f)


def test_views_out_of_the_matchers_disparity_range_are_excluded(problem):
    s, vp = problem.scenario, problem.viewpoints
    for q in vp.points:
        rig = vp.rig.looking_at(q, vp.look_at)
        for mix in (problem.view.left_mixture, problem.view.right_mixture):
            for comp in mix.components:
                assert s.disparity_min <= rig.disparity(comp.mean) <= s.disparity_max


def test_a_wrong_report_can_change_the_decision(problem, two_box_plan):
    """The calibrated model knows that "L1-R2" may really be the narrow L1-R1."""
    w = problem.scenario.robot_width
    plan = two_box_plan
    wide = [b for b in plan.root.branches if b.label.startswith("L1-R2")]
    assert wide and wide[0].node.decision == PASS
    hyps = {h.label: h for h in wide[0].node.belief.hypotheses}
    assert 0.0 < hyps["L1-R1"].weight < 0.1
    assert wide[0].node.belief.p_pass(w) < 1.0 - 1e-6
    # a root branch ends in a decision, or (24 bins, L1-R1 in a band) in a second look
    assert any(isinstance(b.node, LeafNode) and b.node.decision == DETOUR
               for b in plan.root.branches)


_SMALL = ["--param", "search_x_min=-1.0", "--param", "search_x_max=0.0",
          "--param", "search_z_min=0.25", "--param", "search_z_max=0.5",
          "--param", "search_spacing=0.5"]


def test_calibrate_cli_writes_the_file_and_the_picture(tmp_path, capsys):
    from beliefplan.cli import main

    out, png = tmp_path / "cal.json", tmp_path / "cal.png"
    rc = main(["two-box-calibrate", *_SMALL, "--worlds", "1", "--seed", "2", "--processes", "1",
               "--out", str(out), "--plot", str(png), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "wrong" in text and str(out) in text
    cal = Calibration.load(out)
    assert cal.worlds_per_combination == 1 and cal.seed == 2
    assert png.stat().st_size > 10_000
    for argv, needle in ((["--worlds", "0"], "--worlds"), (["--seed", "-1"], "--seed"),
                         (["--param", "robot_width=-1"], "robot_width"),
                         (["--out", str(tmp_path / "no" / "c.json")], "no directory"),
                         (["--plot", str(tmp_path / "c.docx")], "unknown picture format 'docx'"),
                         (["--plot", str(tmp_path / "no" / "c.png")], "does not exist")):
        assert main(["two-box-calibrate", *_SMALL, *argv, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1, err
    assert not (tmp_path / "no").exists()


def test_plot_calibration(problem, tmp_path):
    from domains.two_box.plots import plot_calibration, wrong_report_probability

    e = wrong_report_probability(problem)
    assert e.shape == (len(problem.viewpoints.points),) and np.all((0 < e) & (e < 1))
    f = tmp_path / "c.png"
    plot_calibration(problem, str(f))
    assert f.stat().st_size > 10_000
    with pytest.raises(ValueError, match="no calibration"):
        plot_calibration(make_two_box(calibration_worlds=0), str(tmp_path / "x.png"))


@pytest.mark.slow
def test_simulate_agrees_with_plan_over_1000_episodes(problem):
    """The calibrated model against rendered and matched second looks (about 50 s)."""
    plan = beliefplan.plan(problem, horizon=problem.scenario.horizon)
    res = beliefplan.simulate(problem, plan, episodes=1000, seed=201)
    assert abs(res.z_score) < 3.0, res.to_dict()
    wrong = res.events.get("resolved-wrong", 0) / 1000
    assert wrong < 0.053 + 3 * math.sqrt(0.053 * 0.947 / 1000), "the calibrated rate is not low"


def _check_missing_viewpoints_are_added(problem, tmp_path, monkeypatch, **area) -> None:
    cal = problem.calibration
    assert cal.covers(problem.viewpoints.points) and cal.spacing == 0.25
    assert not cal.covers(np.array([[3.0, 0.0]]))
    # a finer grid: only the viewpoints more than one spacing from the shipped ones are run
    monkeypatch.setenv("BELIEFPLAN_CACHE", str(tmp_path))
    s = load_scenario(search_spacing=0.125, **area)
    ideal = TwoBoxProblem.from_scenario(s, calibration=False)
    missing = cal.uncovered(ideal.viewpoints.points)
    assert 0 < len(missing) < 10
    seen = []
    finer = TwoBoxProblem.from_scenario(s, view=ideal.view,
                                        progress=lambda d, n: seen.append((d, n)))
    assert seen[-1] == (len(missing), len(missing))
    assert finer.calibration.covers(finer.viewpoints.points)
    assert len(finer.calibration.points) == len(cal.points) + len(missing)
    # ... and cached: the next problem computes nothing
    again = TwoBoxProblem.from_scenario(s, view=ideal.view,
                                        progress=lambda d, n: pytest.fail("recomputed"))
    assert np.array_equal(again.calibration.counts[1], finer.calibration.counts[1])


_ROW = dict(search_x_min=-1.0, search_x_max=0.0, search_z_min=0.25, search_z_max=0.25)


def test_a_calibration_serves_its_area_and_missing_viewpoints_are_added(problem, tmp_path,
                                                                          monkeypatch, quick_calibrate):
    """On one row of the finer grid (seven viewpoints, one of them uncovered), with the look stood
    in for: only the uncovered viewpoint is run, merged and cached.  On the real matcher (about
    2 s) and over the whole finer grid (three uncovered, calibrated in worker processes): slow."""
    _check_missing_viewpoints_are_added(problem, tmp_path, monkeypatch, **_ROW)
    assert [len(c) for c in quick_calibrate] == [1]


@pytest.mark.slow
def test_a_calibration_serves_its_area_on_the_real_matcher(problem, tmp_path, monkeypatch):
    _check_missing_viewpoints_are_added(problem, tmp_path, monkeypatch, **_ROW)


@pytest.mark.slow
def test_a_calibration_serves_the_whole_finer_grid(problem, tmp_path, monkeypatch):
    _check_missing_viewpoints_are_added(problem, tmp_path, monkeypatch)
