"""Motion uncertainty in the two-box world (issue 13, section III of Miura & Shirai).

The model (docs/motion.md): a position error growing as a random walk in the
distance driven enters P2 of a look (both corners shifted by the same error)
and the pass test (gap - W >= 2 |e_lat|).  Each test compares two independent
computations: Monte Carlo against the closed forms, the joint fusion against
its limits, the motion code path at vanishing noise against the paper's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import beliefplan
from beliefplan.beliefs import normal_bin_edges
from beliefplan.errors import InvalidProblem
from beliefplan.plans.plan import DecisionNode, LeafNode
from domains.two_box import TwoBoxBelief, TwoBoxProblem, load_scenario
from domains.two_box.belief import cov_matrix, pass_probability
from domains.two_box.calibration import scenario_fingerprint
from domains.two_box.sensor import motion_cells
from domains.two_box.simulation import look, look_from, refuse_with_pose

#: ``beliefplan plan two-box --param outcome_bins=6 --param exact_gap=0 --param decision_cuts=0``:
#: the paper's 6 bins and linearized gap (eq. 4), without the cuts, over every accepted cluster,
#: one look and seven branches (section VI; Fig. 12 itself also caps max_hypotheses at 2).
PAPER_COST = 7.88632
#: The motion study's k = 0 row: 6 bins and the defaults otherwise (the exact gap since ab823d5,
#: the decision cuts), a second look on one band of L1-R1 readings (7.8747784580515745 without
#: the cuts).
STUDY_COST = 7.893610188713111


@pytest.fixture(scope="module")
def paper():
    """The motion study's base problem (benchmarks/studies/two_box/motion_study.py): 6 bins, the defaults
    otherwise (so the exact gap and the decision cuts); the paper's linearized gap and bins are
    ``exact_gap=0, decision_cuts=0`` on top."""
    return TwoBoxProblem.from_scenario(load_scenario(outcome_bins=6))


def with_noise(paper: TwoBoxProblem, k: float, **kw) -> TwoBoxProblem:
    """The base problem with motion noise ``k`` (and ``kw``), reusing its first view, viewpoints
    and calibration (``exact_gap`` is planning-only: the calibration is the same)."""
    s = paper.scenario.with_overrides(motion_noise=k, **kw)
    return TwoBoxProblem(s, paper.view, paper.viewpoints, calibration=paper.calibration)


# ------------------------------------------------------------------ zero noise is the paper
def test_zero_noise_is_the_paper(paper):
    """k = 0 (the default) with the paper's configuration, 6 bins and the linearized gap
    (``outcome_bins=6, exact_gap=0, decision_cuts=0``), gives its plan: one look, then a
    decision per report, 7.88632."""
    assert paper.scenario.motion_noise == 0.0
    eq4 = with_noise(paper, 0.0, exact_gap=0, decision_cuts=0)
    assert (eq4.scenario.outcome_bins, eq4.scenario.exact_gap, eq4.scenario.decision_cuts) == (6, 0, 0)
    p = beliefplan.plan(eq4, horizon=eq4.scenario.horizon)
    assert abs(p.expected_cost - PAPER_COST) < 5e-6
    root = p.root
    assert isinstance(root, DecisionNode) and root.action.name == "look@(-0.50,0.50)"
    assert all(isinstance(b.node, LeafNode) for b in root.branches)
    assert not any("motion" in n for n in eq4.notes())
    assert eq4.initial_belief.pose_var == 0.0


@pytest.mark.parametrize("horizon", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_vanishing_noise_takes_the_motion_path_to_the_same_plan(paper, horizon):
    """k = 1e-9 runs the joint 4-d fusion and the Owen's-T bins; the plan and cost are k = 0's."""
    base = beliefplan.plan(paper, horizon=horizon)
    tiny = beliefplan.plan(with_noise(paper, 1e-9), horizon=horizon)
    assert abs(tiny.expected_cost - base.expected_cost) < 1e-7
    assert tiny.root.action == base.root.action
    assert [b.probability for b in tiny.root.branches] == pytest.approx(
        [b.probability for b in base.root.branches], abs=1e-6)


# ------------------------------------------------------------------ P2 against Monte Carlo
def test_p2_is_pose_error_plus_quantization_monte_carlo(paper):
    """The look's P2 of both corners, and the fused gap variance, against a Monte Carlo.

    Sampled: a pose error e ~ N(0, v I), the corners seen from the true pose
    (projecting p - e from the nominal pose is projecting p from nominal + e),
    columns with the rig's pixel noise, triangulated with the nominal pose.
    Predicted: [[Q_L + vI, vI], [vI, Q_R + vI]] and the sensor's var1.
    """
    k = 0.02
    prob = with_noise(paper, k)
    vp = prob.viewpoints
    i = int(np.argmin(np.linalg.norm(vp.points - np.array([-0.5, 0.5]), axis=1)))
    b = prob.initial_belief
    h = next(x for x in b.hypotheses if x.label == "L1-R1")
    rig = vp.rig_at(i)
    v = k * k * math.dist(prob.initial_pose, tuple(vp.points[i]))
    rng = np.random.default_rng(7)
    n = 200_000
    x = np.concatenate([rng.multivariate_normal(h.left_mean, cov_matrix(h.left_cov), n),
                        rng.multivariate_normal(h.right_mean, cov_matrix(h.right_cov), n)], axis=1)
    e = rng.normal(0.0, math.sqrt(v), (n, 2))
    ys = []
    for side in (0, 1):
        xl, xr = rig.project(x[:, 2 * side:2 * side + 2] - e)
        sig = rig.pixel_sigma
        ys.append(rig.triangulate(xl + rng.normal(0, sig, n), xr + rng.normal(0, sig, n)))
    y = np.concatenate(ys, axis=1)
    err_cov = np.cov((y - x).T)
    ql = np.linalg.inv(prob.sensor.information[h.left][i])
    qr = np.linalg.inv(prob.sensor.information[h.right][i])
    eye = np.eye(2)
    want = np.block([[ql + v * eye, v * eye], [v * eye, qr + v * eye]])
    scale = np.sqrt(np.outer(np.diag(want), np.diag(want)))
    assert np.all(np.abs(err_cov - want) <= 0.03 * scale)
    # the linear posterior variance of the gap from the sample moments
    g = h.direction
    gap = x @ np.concatenate([-g, g])
    c = np.cov(np.column_stack([gap, y]).T)
    mc_var1 = c[0, 0] - c[0, 1:] @ np.linalg.solve(c[1:, 1:], c[1:, 0])
    st = prob.sensor.grid_stats(b, prob.initial_pose)[b.hypotheses.index(h)]
    assert st.pose_var[i] == pytest.approx(v, rel=1e-12)
    assert st.var1[i] == pytest.approx(mc_var1, rel=0.03)


def test_joint_fusion_limits(paper):
    """v -> 0: the paper's separate fusions; v -> inf: the corners' difference only is measured."""
    b, pose = paper.initial_belief, paper.initial_pose
    sen = paper.sensor
    exact = sen.grid_stats(b, pose)
    small = with_noise(paper, 1e-9).sensor.grid_stats(b, pose)
    for a, c in zip(exact, small):
        np.testing.assert_allclose(c.var1, a.var1, rtol=1e-9)
        np.testing.assert_allclose(c.pl, a.pl, rtol=1e-8, atol=1e-16)
        np.testing.assert_allclose(c.pr, a.pr, rtol=1e-8, atol=1e-16)
    big = with_noise(paper, 1.0, start_x=paper.scenario.start_x)
    far = TwoBoxBelief.trusted(b.hypotheses, 1e2)  # a robot that has lost its position
    for h, st in zip(b.hypotheses, big.sensor.grid_stats(far, pose)):
        pd = cov_matrix(h.left_cov) + cov_matrix(h.right_cov)
        qd = np.linalg.inv(sen.information[h.left]) + np.linalg.inv(sen.information[h.right])
        post = np.linalg.inv(np.linalg.inv(pd) + np.linalg.inv(qd))
        g = h.direction
        np.testing.assert_allclose(st.var1, np.einsum("i,nij,j->n", g, post, g), rtol=1e-5)


@pytest.mark.parametrize("plan_ks", [
    pytest.param((0.0, 0.005, 0.05), id="3-plans"),
    pytest.param((0.0, 0.002, 0.005, 0.01, 0.02, 0.05), marks=pytest.mark.slow, id="6-plans"),
])
def test_growing_noise_never_makes_a_look_more_informative(paper, plan_ks):
    """Fused gap variance at every viewpoint and the plan's cost never fall as k grows."""
    b, pose = paper.initial_belief, paper.initial_pose
    ks = [0.0, 1e-3, 3e-3, 0.01, 0.03, 0.1]
    var1 = [np.stack([st.var1 for st in with_noise(paper, k).sensor.grid_stats(b, pose)])
            for k in ks]
    for lo, hi in zip(var1, var1[1:]):
        assert np.all(hi >= lo * (1 - 1e-12))
    costs = [beliefplan.plan(with_noise(paper, k), horizon=2).expected_cost for k in plan_ks]
    assert all(b_ >= a_ - 1e-9 for a_, b_ in zip(costs, costs[1:])), costs


# ------------------------------------------------------------------ the pass test
def test_pass_probability_monte_carlo():
    """P(X - 2|e| >= W) in closed form (Owen's T) against sampling."""
    rng = np.random.default_rng(3)
    n = 2_000_000
    for mu, sd, w, s in ((0.62, 0.01, 0.61, 0.004), (0.60, 0.02, 0.61, 0.01), (0.7, 0.005, 0.61, 0.03)):
        xs = rng.normal(mu, sd, n) - 2 * np.abs(rng.normal(0, s, n))
        mc = np.mean(xs >= w)
        assert abs(pass_probability(mu, sd * sd, w, s * s) - mc) < 4 * math.sqrt(mc * (1 - mc) / n) + 1e-6
    assert pass_probability(0.62, 1e-4, 0.61) == 0.5 * math.erfc((0.61 - 0.62) / math.sqrt(2e-4))


def test_motion_bins_keep_the_pass_probability_a_martingale():
    """Each bin's representative has the bin's mean pass probability; they average to the prior's."""
    mu, var0, w = 0.605, 0.012 ** 2, 0.61
    var1 = np.array([0.004, 0.008, 0.0119]) ** 2
    lv = np.array([2e-5, 1e-4, 1e-6])
    tau = np.sqrt(var0 - var1)
    edges = mu + tau[:, None] * normal_bin_edges(6)[1:-1]
    probs, reps, avg = motion_cells(mu, var0, var1, lv, edges, w)
    np.testing.assert_allclose(probs, 1 / 6, rtol=1e-12)
    f0 = pass_probability(mu, var0, w, lv)
    np.testing.assert_allclose((probs * pass_probability(reps, var1[:, None], w, lv[:, None])).sum(1),
                               f0, atol=1e-12)
    rng = np.random.default_rng(5)
    n = 1_000_000
    m = rng.normal(mu, tau[1], n)
    ok = m + rng.normal(0, math.sqrt(var1[1]), n) - 2 * np.abs(rng.normal(0, math.sqrt(lv[1]), n)) >= w
    cell = np.searchsorted(edges[1], m, side="right")
    for j in range(6):
        sel = ok[cell == j]
        assert abs(sel.mean() - avg[1, j]) < 4 * math.sqrt(max(avg[1, j] * (1 - avg[1, j]), 1e-4) / sel.size)


def test_pass_probability_is_a_martingale_over_every_look(paper):
    """Sum over a look's outcomes of P(o) P(pass | b_o, y) is P(pass | b, y), at two levels."""
    prob = with_noise(paper, 0.02)
    b, x = prob.initial_belief, prob.initial_pose
    k2 = 0.02 ** 2
    for _ in range(2):
        for a in prob.actions(b, x)[::3]:
            y = a.target
            outs = prob.sensor.outcomes(b, x, a)
            moved = TwoBoxBelief.trusted(b.hypotheses, b.pose_var + k2 * math.dist(x, y))
            assert {o.belief.pose_var for o in outs} == {moved.pose_var}
            got = sum(o.probability * prob.costs.p_pass(o.belief, y) for o in outs)
            assert got == pytest.approx(prob.costs.p_pass(moved, y), abs=1e-11)
        a = prob.actions(b, x)[len(prob.actions(b, x)) // 2]
        o = max(prob.sensor.outcomes(b, x, a), key=lambda o: o.probability)
        b, x = o.belief, a.target


def test_lateral_error_only_grows_along_a_path(paper):
    """The pass-time variance from the viewpoint is never below that from the start (the bounds' premise)."""
    prob = with_noise(paper, 0.05)
    b, x = prob.initial_belief, prob.initial_pose
    here = prob.costs.lateral_var(b, x)
    pv, lv = prob.sensor.motion_vars(b, x)
    assert np.all(lv >= here - 1e-15)
    assert here == pytest.approx(0.05 ** 2 * math.dist(x, prob.roadmap.pos["gap"]))


@pytest.mark.parametrize("area", [
    pytest.param(dict(search_x_min=-1.0, search_x_max=0.0), id="one-row-of-x"),
    pytest.param({}, marks=pytest.mark.slow, id="the-search-area"),
])
def test_branch_and_bound_is_exact_with_motion_noise(paper, area):
    """The admissible bounds hold with the motion pass test: the same cost with and without them."""
    prob = TwoBoxProblem.from_scenario(
        load_scenario(motion_noise=0.02, search_spacing=0.5, outcome_bins=4, **area), calibration=False)
    on = beliefplan.plan(prob, horizon=2)
    off = beliefplan.plan(prob, horizon=2, branch_and_bound=False, hill_climb=False)
    assert on.expected_cost == pytest.approx(off.expected_cost, abs=1e-9)


def test_realized_pass_uses_the_true_pose_error(paper):
    """Gap 0.62 for W = 0.61: fits with a sideways error of 4 mm, not of 6 mm (gap - W >= 2|e|)."""
    prob = with_noise(paper, 0.01)
    g = prob.roadmap.pos["gap"]
    pose = (g[0], g[1] - 1.0)  # 1 m before the gap: the leg adds k * 1 m^0.5 * final_leg
    world = {"combo": "L1-R1", "left": np.array([-0.31, 2.83]), "right": np.array([0.31, 2.83])}
    passes = prob.roadmap.pass_cost(pose)
    blocked = prob.roadmap.blocked_cost(pose)
    d = beliefplan.Decision("pass")
    for ex, leg, want in ((0.004, 0.0, passes), (0.006, 0.0, blocked), (0.0, 0.45, passes),
                          (0.0, 0.55, blocked), (0.0, -0.55, blocked), (0.003, 0.5, blocked)):
        w = {**world, "pose_error": np.array([ex, 0.03]), "final_leg": np.array([leg, -2.0])}
        assert prob.capability(beliefplan.Simulator).realized_decision_cost(w, pose, d) == pytest.approx(want)


# ------------------------------------------------------------------ the simulated look
def test_look_from_the_nominal_pose_is_the_look(paper):
    """No pose error and no pose variance: look_from is look (same pair, same report)."""
    b = paper.initial_belief
    world = b.sample(np.random.default_rng(1))
    rig = paper.viewpoints.rig_at(0)
    a = look(paper.scenario, rig, world, b, np.random.default_rng(2))
    c = look_from(paper.scenario, rig, world, b, np.random.default_rng(2), (0.0, 0.0), 0.0)
    assert a.reported == c.reported and a.status == c.status
    for m, n in zip(a.means, c.means):
        np.testing.assert_array_equal(m, n)


def test_joint_refusion_recovers_the_measurement(paper):
    """With a negligible pose variance the joint refusion gives back the separately fused corners.

    refuse_with_pose recovers each measured point from its fused one and fuses
    both again: the round trip is the identity when v -> 0 (and the corners
    were uncorrelated), which checks the recovery.
    """
    b = paper.initial_belief
    rig = paper.viewpoints.rig_at(3)
    for seed in range(3):
        world = b.sample(np.random.default_rng(seed))
        seen = look(paper.scenario, rig, world, b, np.random.default_rng(seed + 10))
        again = refuse_with_pose(rig, seen, b, 1e-16)
        for m, n in zip(seen.means, again.means):
            np.testing.assert_allclose(n, m, atol=1e-9)


def test_simulation_moves_the_pose_error(paper):
    """A simulated step adds the move's error to the world; without noise the world has none."""
    prob = with_noise(paper, 0.02)
    rng = np.random.default_rng(4)
    world = prob.capability(beliefplan.Simulator).sample_world(rng)
    assert np.all(world["pose_error"] == 0) and world["final_leg"].shape == (2,)
    a = prob.actions(prob.initial_belief, prob.initial_pose)[0]
    st = prob.capability(beliefplan.Simulator).step(world, prob.initial_belief, prob.initial_pose, a, rng)
    assert np.any(st.world["pose_error"] != 0) and np.all(world["pose_error"] == 0)
    assert "pose_error" not in paper.capability(beliefplan.Simulator).sample_world(np.random.default_rng(4))


# ------------------------------------------------------------------ the field
@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf"), 2.0, "fast"])
def test_motion_noise_validation(bad):
    with pytest.raises(InvalidProblem, match="motion_noise") as exc:
        load_scenario(motion_noise=bad)
    assert "motion_noise" in getattr(exc.value, "fields", ("motion_noise",))


def test_notes_and_fingerprint(paper):
    """The approximations are printed with the plan; the paper's calibration fingerprint is unchanged."""
    prob = with_noise(paper, 0.01)
    notes = prob.notes()
    assert any("motion noise 0.01" in n and "docs/motion.md" in n for n in notes)
    s0 = paper.scenario
    assert scenario_fingerprint(s0) == scenario_fingerprint(s0.with_overrides(motion_noise=0.0))
    assert scenario_fingerprint(s0) != scenario_fingerprint(s0.with_overrides(motion_noise=0.01))
    # the planning-only fields still do not enter it
    assert scenario_fingerprint(s0.with_overrides(motion_noise=0.01)) == \
        scenario_fingerprint(s0.with_overrides(motion_noise=0.01, delta=0.1))


def test_cli_param(capsys):
    """`beliefplan plan two-box --param motion_noise=...` plans with the noise and prints the note."""
    from beliefplan.cli import main

    assert main(["plan", "two-box", "--param", "motion_noise=0.05", "--param",
                 "calibration_worlds=0"]) == 0
    out = capsys.readouterr().out
    assert "motion noise 0.05" in out and "expected cost" in out


def test_motion_study_rows(paper):
    """The study's row at k = 0: 6 bins and the defaults otherwise (the exact gap, the cuts), so
    the plan of ``--param outcome_bins=6``: a first look at (-0.50,0.50), a second on one band of
    L1-R1 readings (two looks, 16 paths), 7.89361; and a simulated mean."""
    from benchmarks.studies.two_box.motion_study import format_table, motion_study

    (row,) = motion_study([0.0], episodes=4, seed=1, outcome_bins=6)
    assert (row.first, row.looks, row.paths) == ("look@(-0.50,0.50)", 2, 16)
    assert math.isclose(row.expected_cost, STUDY_COST, rel_tol=1e-12)
    assert math.isclose(row.expected_cost,
                        beliefplan.plan(paper, horizon=paper.scenario.horizon).expected_cost,
                        rel_tol=1e-12)
    assert math.isfinite(row.mean_cost)
    (dry,) = motion_study([0.0], episodes=0, nominal=True, outcome_bins=6)
    assert math.isnan(dry.mean_cost) and dry.expected_cost == row.expected_cost
    table = format_table([row, dry])
    assert table.count("\n") == 3 and "| 0 | look@(-0.50,0.50) | 2 | 16 |" in table


# ------------------------------------------------------------------ plan against simulation
@pytest.mark.slow
@pytest.mark.parametrize("k", [0.0, 0.002, 0.003, 0.01])
def test_plan_and_simulation_agree(paper, k):
    """The planned expected cost is within 4 standard errors of the simulated mean.

    The simulation renders every look from the true, perturbed pose and
    realizes the pass with the true pose error; the calibration of the noisy
    problems is measured from perturbed poses (cached after the first run).
    """
    prob = paper if k == 0 else TwoBoxProblem.from_scenario(
        paper.scenario.with_overrides(motion_noise=k))
    p = beliefplan.plan(prob, horizon=prob.scenario.horizon)
    r = beliefplan.simulate(prob, p, episodes=300, seed=11)
    # a plan that detours at once has no spread: then the costs must be equal
    assert abs(r.mean_cost - p.expected_cost) <= 4 * r.stderr + 1e-9, \
        (k, p.expected_cost, r.mean_cost, r.stderr)
