"""The observation direction (issue 13 part 6): a look is a point and a heading.

``pan_count`` pans ``pan_step`` degrees apart around the heading towards the
gap; every pose is tested for exclusion with its own heading.  The tests
compare independent computations: the vectorized exclusion test against the
rig's own per-pose projection, a rotated world against the original, the
plans with and without pans (a superset of looks can only help an exact
search), and a plan's expectation against its evaluation.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beliefplan
from beliefplan.errors import InvalidProblem, ParseError
from beliefplan.plans.plan import DecisionNode
from domains.two_box import TwoBoxProblem, load_scenario
from domains.two_box.calibration import Calibration
from domains.two_box.viewpoints import position
from sensors.stereo import StereoRig, occludes, rotation, worst_case_resolves
from sensors.stereo.render import Box


@pytest.fixture(scope="module")
def flat():
    """The ideal-sensor problem with the paper's one heading."""
    return TwoBoxProblem.from_scenario(load_scenario(calibration_worlds=0), calibration=False)


@pytest.fixture(scope="module")
def panned():
    """The same with three headings, 10 degrees apart."""
    s = load_scenario(calibration_worlds=0, pan_count=3, pan_step=10.0)
    return TwoBoxProblem.from_scenario(s, calibration=False)


# ------------------------------------------------------------------ the scenario
def test_pan_offsets_are_centred_on_the_gap():
    assert load_scenario().pan_offsets == (0.0,)
    assert load_scenario(pan_count=3, pan_step=7.5).pan_offsets == (-7.5, 0.0, 7.5)
    assert load_scenario(pan_count=2, pan_step=10).pan_offsets == (-5.0, 5.0)


@pytest.mark.parametrize("kw, words", [
    ({"pan_count": 0}, "pan_count must be a whole number in [1, 9], got 0"),
    ({"pan_count": 2.5}, "pan_count must be a whole number"),
    ({"pan_step": 0}, "pan_step must be a finite number in (0, 90], got 0"),
    ({"pan_step": float("nan")}, "pan_step"),
    ({"pan_count": 9, "pan_step": 30}, "turn the rig 120 degrees from the gap; at most 90"),
    ({"pan_count": 9, "search_spacing": 0.05},
     "headings at 2,501 grid points are 22,509 poses to test; the limit is 3,000"),
])
def test_bad_pans_are_refused_in_our_words(kw, words):
    with pytest.raises(InvalidProblem) as exc:
        load_scenario(**kw)
    assert words in str(exc.value)


# ------------------------------------------------------------------ the poses
def test_one_heading_is_the_paper(flat, panned):
    """The pan-0 poses of the panned problem are the one-heading problem's, with its masks."""
    a, b = flat.viewpoints, panned.viewpoints
    assert list(a.pans) == [0.0] and list(b.pans) == [-10.0, 0.0, 10.0]
    zero = b.pan_of == 0
    assert np.array_equal(b.points[zero], a.points)
    assert np.array_equal(b.poses[zero], a.poses)
    for m in ("ambiguous", "occluded", "invisible"):
        assert np.array_equal(getattr(b, m).reshape(-1, 3)[:, 1], getattr(a, m))
    assert [t for t in b.targets if len(t) == 2] == a.targets
    assert all(len(t) == 3 and t[2] in (-10.0, 10.0) for t in b.targets if len(t) != 2)


def test_headings_turn_by_the_pan(panned):
    vp = panned.viewpoints
    towards = np.arctan2(*(vp.look_at - vp.points).T)
    assert np.allclose(vp.poses[:, 2] - towards, np.radians(vp.pan_of), atol=1e-12)


def test_each_allowed_pose_sees_every_hypothesis(panned):
    """Against the rig's own projection, pose by pose: both features' hypotheses in both images,
    in front, within the matcher's disparity range; every excluded-as-invisible pose fails it."""
    s, vp = panned.scenario, panned.viewpoints
    means = [c.mean for mix in (panned.view.left_mixture, panned.view.right_mixture)
             for c in mix.components]

    def sees(pose):
        rig = vp.rig.with_pose(tuple(pose))
        for m in means:
            if not rig.visible(m):
                return False
            x, z = rig.to_local(m)
            if not s.disparity_min <= s.rig_baseline * s.rig_focal_px / z <= s.disparity_max:
                return False
        return True

    assert all(sees(p) for p in vp.poses)
    bad = vp.grid_poses[vp.invisible]
    assert len(bad) and not any(sees(p) for p in bad)


def test_some_point_is_allowed_at_one_heading_only(panned):
    """The heading matters: there are points allowed at some pans and excluded at others."""
    vp = panned.viewpoints
    allowed = vp.allowed.reshape(-1, len(vp.pans))
    assert np.any(allowed.any(axis=1) & ~allowed.all(axis=1))


_angle = st.floats(-math.pi, math.pi)


@settings(max_examples=25, deadline=None)
@given(phi=_angle, pan=st.floats(-0.3, 0.3))
def test_worst_case_test_is_invariant_under_rotating_the_world(phi, pan):
    """Rotating T, F, their covariances, the viewpoints and their headings together leaves the
    worst-case test unchanged (it uses the given headings, not a fixed direction)."""
    rig = StereoRig()
    t, f = np.array([-0.3, 2.8]), np.array([-0.45, 3.4])
    ct, cf = np.diag([1e-4, 9e-4]), np.array([[2e-4, 1e-4], [1e-4, 16e-4]])
    pts = np.array([[-0.5, 0.5], [0.25, 1.0], [-1.0, 0.0], [1.0, 1.75]])
    heads = np.arctan2(*(np.array([0.0, 2.83]) - pts).T) + pan
    r = rotation(phi)  # rig-frame -> world for heading phi: a rotation of the plane

    def rot(v):
        return v @ r.T

    a = worst_case_resolves(t, f, cf, pts, rig, cov_T=ct, headings=heads)
    b = worst_case_resolves(rot(t), rot(f), r @ cf @ r.T, rot(pts), rig, cov_T=r @ ct @ r.T,
                            headings=heads + phi)
    assert np.array_equal(a.resolves, b.resolves)
    finite = np.isfinite(a.min_distance)
    assert np.array_equal(finite, np.isfinite(b.min_distance))
    assert np.allclose(a.min_distance[finite], b.min_distance[finite], rtol=1e-7)


def test_default_headings_are_towards_the_point():
    rig = StereoRig()
    t, f = np.array([-0.3, 2.8]), np.array([-0.45, 3.4])
    pts = np.array([[-0.5, 0.5], [0.25, 1.0], [-1.0, 0.0]])
    a = worst_case_resolves(t, f, 1e-4 * np.eye(2), pts, rig)
    b = worst_case_resolves(t, f, 1e-4 * np.eye(2), pts, rig, headings=np.arctan2(*(t - pts).T))
    assert np.array_equal(a.min_distance, b.min_distance)
    box = [Box(0.2, 0.6, 1.5, 1.9)]
    assert np.array_equal(occludes(pts, box, t, rig=rig),
                          occludes(pts, box, t, rig=rig, headings=np.arctan2(*(t - pts).T)))
    with pytest.raises(InvalidProblem, match="headings of shape"):
        worst_case_resolves(t, f, 1e-4 * np.eye(2), pts, rig, headings=[0.0, 1.0])


# ------------------------------------------------------------------ actions and costs
def test_a_panned_look_costs_what_the_look_at_its_point_costs(panned):
    p = panned
    b, pose = p.initial_belief, p.initial_pose
    by_name = {a.name: a for a in p.all_actions}
    a0, a1 = by_name["look@(-0.75,0.50)"], by_name["look@(-0.75,0.50,pan-10)"]
    assert a1.target == (-0.75, 0.5, -10.0) and position(a1.target) == a0.target
    assert p.action_cost(b, pose, a0) == p.action_cost(b, pose, a1)
    # after a look the robot is at the point, whatever the heading; no look from there is offered
    outs = p.outcomes(b, pose, a1)
    assert {o.pose for o in outs} == {(-0.75, 0.5)}
    assert not [a for a in p.actions(b, (-0.75, 0.5)) if position(a.target) == (-0.75, 0.5)]


def test_targets_read_back_from_json(panned):
    vp = panned.viewpoints
    for i, t in enumerate(vp.targets):
        assert vp.index_of(tuple(json.loads(json.dumps(list(t))))) == i
    assert vp.index_of((-0.75, 0.5, 0.0)) == vp.index_of((-0.75, 0.5))
    with pytest.raises(InvalidProblem, match="not an allowed observation point"):
        vp.index_of((-0.75, 0.5, 3.0))


def test_hill_climbing_neighbours_turn_one_step(panned):
    g = panned.capability(beliefplan.SearchHints).viewpoint_graph()
    by_name = {a.name: a for a in panned.all_actions}
    a = by_name["look@(-0.75,0.50,pan-10)"]
    names = {n.name for n in g.neighbors(a)}
    assert "look@(-0.75,0.50)" in names and "look@(-0.75,0.50,pan+10)" not in names
    assert "look@(-1.00,0.50,pan-10)" in names and "look@(-1.00,0.50,pan+10)" not in names
    assert "look@(-1.00,0.50,pan+10)" in by_name and "look@(-0.25,0.50,pan-10)" not in names


# ------------------------------------------------------------------ plans
@pytest.mark.parametrize("horizon", [2, pytest.param(3, marks=pytest.mark.slow, id="3-the-scenario's")])
def test_more_headings_never_cost_more(flat, panned, horizon):
    """An exact search over a superset of looks: the panned plan is no dearer, and its expected
    cost is what beliefplan.evaluate finds by walking it (the scenario's horizon 3: slow)."""
    assert flat.scenario.horizon == panned.scenario.horizon == 3
    a = beliefplan.plan(flat, horizon=horizon)
    b = beliefplan.plan(panned, horizon=horizon)
    assert b.expected_cost <= a.expected_cost + 1e-9
    ev = beliefplan.evaluate(panned, b)
    assert abs(ev.expected_cost - b.expected_cost) < 1e-9
    assert isinstance(b.root, DecisionNode)


@pytest.mark.parametrize("width", [pytest.param(0.58, marks=pytest.mark.slow), 0.61,
                                   pytest.param(0.63, marks=pytest.mark.slow)])
def test_more_headings_never_cost_more_for_other_widths(flat, panned, width):
    fa = TwoBoxProblem(flat.scenario.with_overrides(robot_width=width), flat.view, flat.viewpoints)
    fb = TwoBoxProblem(panned.scenario.with_overrides(robot_width=width), panned.view,
                       panned.viewpoints)
    ca = beliefplan.plan(fa, horizon=2).expected_cost
    cb = beliefplan.plan(fb, horizon=2).expected_cost
    assert cb <= ca + 1e-9


# ------------------------------------------------------------------ calibration rows per pan
def _cal(points, pans):
    n = len(points)
    counts = (np.full((n, 2, 2), 8.0), np.full((n, 2, 2), 8.0))
    counts[0][:, 0, 1] = np.arange(n)  # distinguishable rows
    return Calibration(np.asarray(points, float), (("L1", "L2"), ("R1", "R2")), counts, 16, 0,
                       "f" * 16, {}, 0.25, pans)


def test_calibration_serves_a_look_only_from_its_own_pan():
    cal = _cal([[0.0, 0.5], [0.0, 0.5], [0.25, 0.5]], [0.0, 10.0, 0.0])
    assert cal.nearest((0.0, 0.5)) == 0 and cal.nearest((0.0, 0.5, 10.0)) == 1
    assert cal.nearest((0.25, 0.5, 10.0)) == 1  # the nearest of its pan
    assert not np.array_equal(cal.confusion(0, (0.0, 0.5)), cal.confusion(0, (0.0, 0.5, 10.0)))
    assert list(cal.uncovered([[0.0, 0.5], [0.0, 0.5]], [10.0, -10.0])) == [1]
    assert cal.covers([[0.0, 0.5]]) and not cal.covers([[0.0, 0.5]], [-10.0])
    with pytest.raises(InvalidProblem, match="no look with pan -10"):
        cal.nearest((0.0, 0.5, -10.0))


def test_calibration_files_keep_their_pans():
    cal = _cal([[0.0, 0.5], [0.0, 0.5]], [0.0, -10.0])
    back = Calibration.from_dict(json.loads(json.dumps(cal.to_dict())))
    assert list(back.pans) == [0.0, -10.0]
    assert "pans" not in _cal([[0.0, 0.5]], None).to_dict()  # the paper's files are unchanged
    assert list(Calibration.from_dict(_cal([[0.0, 0.5]], None).to_dict()).pans) == [0.0]
    merged = cal.merge(_cal([[0.25, 0.5]], [10.0]))
    assert list(merged.pans) == [0.0, -10.0, 10.0]
    for bad, words in (([0.0], "pans must be 2 finite angles"), ([0.0, float("nan")], "pans must"),
                       ([0.0, 120.0], "in [-90, 90] degrees"), ("x", "not a two-box calibration")):
        d = cal.to_dict()
        d["pans"] = bad
        with pytest.raises(ParseError, match=words.replace("[", r"\[").replace("]", r"\]")):
            Calibration.from_dict(d)


# ------------------------------------------------------------------ the calibrated looks
@pytest.fixture(scope="module")
def calibrated():
    """The default scenario with three headings: the shipped ``data/pans-calibration.json``."""
    return TwoBoxProblem.from_scenario(load_scenario(pan_count=3, pan_step=10.0))


def test_turned_looks_have_the_shipped_calibration(calibrated):
    from domains.two_box.calibrate import SHIPPED_CALIBRATION_PATHS

    p = calibrated
    cal = p.calibration
    assert cal.covers(p.viewpoints.points, p.viewpoints.pan_of)
    assert sorted(set(cal.pans.tolist())) == [-10.0, 0.0, 10.0]
    assert len(cal.points) == len(p.viewpoints.points) == 79
    assert Calibration.load(SHIPPED_CALIBRATION_PATHS[-1]).to_dict() == cal.to_dict()
    # its pan-0 rows are the default's (a look at the paper's heading is the same look)
    default = Calibration.load(SHIPPED_CALIBRATION_PATHS[0])
    for pt, c in zip(default.points, default.counts[1]):
        assert np.array_equal(cal.counts[1][cal.nearest(tuple(pt))], c)


@pytest.mark.parametrize("count", [1, pytest.param(3, marks=pytest.mark.slow)])
def test_shipped_turned_rows_are_what_the_look_reports(calibrated, count):
    """Turned rows measured again on the real renderer and matcher give the same counts (one row,
    about 3 s; three rows: slow)."""
    from domains.two_box.calibrate import calibrate

    p = calibrated
    vp, cal, s = p.viewpoints, p.calibration, p.scenario
    rows = [i for i, pan in enumerate(vp.pan_of) if pan != 0][:: 17][:count]
    again = calibrate(s, p.initial_belief, vp, worlds_per_combination=s.calibration_worlds,
                      seed=s.calibration_seed, processes=1, indices=rows)
    for k, i in enumerate(rows):
        j = cal.nearest(vp.targets[i])
        assert cal.pans[j] == vp.pan_of[i] != 0
        for side in (0, 1):
            assert np.array_equal(again.counts[side][k], cal.counts[side][j]), (vp.targets[i], side)


@pytest.mark.slow  # about 17 s: plans the calibrated three-heading problem and the default
def test_the_calibrated_plan_uses_a_turned_look(calibrated):
    """With the calibrated sensor the heading matters a little: some branch looks turned,
    and the plan is no dearer than the one-heading default."""
    p = beliefplan.plan(calibrated, horizon=calibrated.scenario.horizon)
    default = TwoBoxProblem.from_scenario(load_scenario())
    assert p.expected_cost <= beliefplan.plan(default, horizon=3).expected_cost + 1e-9
    names = []

    def walk(n):
        if isinstance(n, DecisionNode):
            names.append(n.action.name)
            for b in n.branches:
                walk(b.node)

    walk(p.root)
    assert any("pan" in n for n in names)


@pytest.mark.slow
def test_plan_and_simulation_agree_with_turned_looks_only():
    """Only the two turned headings (pans -10 and +10: ``pan_count=2, pan_step=20``): every look
    is rendered and matched from a turned rig, and the planned cost is within 4 standard errors
    of the simulated mean."""
    prob = TwoBoxProblem.from_scenario(load_scenario(pan_count=2, pan_step=20.0))
    assert set(prob.viewpoints.pan_of.tolist()) == {-10.0, 10.0}
    p = beliefplan.plan(prob, horizon=prob.scenario.horizon)
    assert "pan" in p.root.action.name
    r = beliefplan.simulate(prob, p, episodes=400, seed=5)
    assert abs(r.mean_cost - p.expected_cost) <= 4 * r.stderr, (p.expected_cost, r.mean_cost,
                                                                 r.stderr)


# ------------------------------------------------------------------ the study and the file
def test_pans_come_from_the_scenario_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[pan]\ncount = 3\nstep = 7.5\n", encoding="utf-8")
    assert load_scenario(f).pan_offsets == (-7.5, 0.0, 7.5)
    f.write_text("[pan]\ncount = 5\nstep = 50\n", encoding="utf-8")
    with pytest.raises(InvalidProblem, match=r"s\.toml:2: two-box: pan_count=5 pans pan_step=50"):
        load_scenario(f)


@pytest.mark.slow  # about 35 s: the plan's paths against the turned looks
def test_turned_probability_against_the_plan_paths(panned):
    """The study's walker against plots.plan_paths, which lists every path with its looks."""
    from benchmarks.studies.two_box.pan_study import format_table, pan_study, turned_probability
    from domains.two_box.plots import plan_paths

    p = beliefplan.plan(panned, horizon=panned.scenario.horizon)
    by_paths = sum(g["probability"] for g in plan_paths(p) if any(len(t) > 2 for t in g["points"]))
    assert abs(turned_probability(p) - by_paths) < 1e-12 and by_paths > 0.99
    rows = pan_study([(1, 10.0), (3, 10.0)])
    assert [(r.pan_count, r.sensor) for r in rows] == [(1, "ideal"), (1, "calibrated"),
                                                        (3, "ideal"), (3, "calibrated")]
    assert rows[2].allowed == ((-10.0, 25), (0.0, 27), (10.0, 27))
    assert abs(rows[2].expected_cost - p.expected_cost) < 1e-12
    table = format_table(rows, seconds=False)
    assert table.count("\n") == 5 and "| -10, 0, +10 | ideal | 25, 27, 27 |" in table
