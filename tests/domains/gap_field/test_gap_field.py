"""The gap-field domain: parameters, layouts, gaps, the model of eq. 3, the paper as its one-gap case."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from parameter_fuzz import assert_refused_by_name_or_planned, inside, wild_parameters
from scipy import integrate, stats

import beliefplan
from beliefplan import InvalidProblem
from beliefplan.decompose import Factors, check_series
from domains.gap_field import DETOUR, GapBelief, make_gap_field
from domains.gap_field.gaps import build_gaps
from domains.gap_field.layouts import GapSketch, Sketch
from domains.gap_field.params import GapFieldParams


# ------------------------------------------------------------------ parameters
@pytest.mark.parametrize("params, names", [
    ({"layout": "hexagon"}, "layout"),
    ({"belief": "uniform"}, "belief"),
    ({"nodes": 1}, "nodes"),
    ({"nodes": 5000}, "nodes"),
    ({"gaps": -1}, "gaps"),
    ({"robot_width": float("nan")}, "robot_width"),
    ({"delta": 0.5}, "delta"),
    ({"bins": 0}, "bins"),
    ({"looks": 9}, "looks"),
    ({"seed": "abc"}, "seed"),
    ({"layout": "series", "gaps": 4, "nodes": 10}, "nodes"),
    ({"layout": "two-box", "gaps": 2}, "gaps"),
    ({"blocking_min": 0.8, "blocking_max": 0.2}, "blocking_min"),
    ({"layout": "delaunay", "nodes": 10, "gaps": 40}, "gaps"),
], ids=["layout", "belief", "nodes-low", "nodes-high", "gaps", "nan-width", "delta", "bins", "looks", "seed",
        "series-nodes", "two-box-gaps", "blocking", "delaunay-gaps"])
def test_bad_parameters_are_one_line_errors_naming_them(params, names):
    with pytest.raises(InvalidProblem) as info:
        make_gap_field(**params)
    text = str(info.value)
    assert text.startswith("gap-field: ") and names in text and "\n" not in text


_RANGES = {
    "layout": inside(0, 2, integer=True).map(lambda k: ("series", "parallel", "delaunay")[k]),
    "gaps": inside(1, 3, integer=True),
    "nodes": inside(2, 14, integer=True),
    "seed": inside(0, 50, integer=True),
    "robot_width": inside(0.05, 10.0),
    "delta": inside(1e-9, 0.4999),
    "observation_time": inside(0.0, 1e6),
    "time_per_meter": inside(1e-3, 1e6),
    "prior_std": inside(1e-3, 10.0),
    "bins": inside(1, 4, integer=True),
    "looks": inside(0, 2, integer=True),
    "viewpoints": inside(0, 3, integer=True),
    "look_range": inside(1e-3, 1e4),
    "mouth_distance": inside(0.05, 10.0),
    "extent": inside(2.0, 1e5),
}


def _refused_by_name_or_planned(params):
    """parameter_fuzz's contract; a field with more live gaps than the joint search takes plans decomposed."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            field = make_gap_field(**params)
        except InvalidProblem as e:
            assert str(e).startswith("gap-field: ") and any(n in str(e) for n in params), str(e)
            return
        if len(field.initial_belief.live) > field.capability(Factors).joint_limit:
            plan = beliefplan.plan(field, horizon=field.default_horizon, decompose=True)
        else:
            assert_refused_by_name_or_planned("gap-field", lambda **kw: field, params)
            return
    assert math.isfinite(plan.expected_cost)


@settings(max_examples=8)
@given(wild_parameters(_RANGES))
def test_any_parameters_are_refused_by_name_or_plan_to_a_finite_cost(params):
    _refused_by_name_or_planned(params)


@pytest.mark.slow
@settings(max_examples=150)
@given(wild_parameters(_RANGES))
def test_any_parameters_are_refused_by_name_or_plan_to_a_finite_cost_many(params):
    _refused_by_name_or_planned(params)


# ------------------------------------------------------------------ layouts
def test_delaunay_follows_the_recipe_of_aksakalli_et_al():
    shares = []
    for seed in range(8):
        p = make_gap_field(layout="delaunay", nodes=40, seed=seed, viewpoints=0)
        pts = p.positions[:40]
        d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
        assert {p.sketch.start, p.sketch.goal} == set(np.unravel_index(np.argmax(d), d.shape))
        assert pts.min() >= 1.0 and pts.max() <= 100.0
        from scipy.spatial import Delaunay

        tri = Delaunay(pts)
        edges = {tuple(sorted((int(s[a]), int(s[(a + 1) % 3])))) for s in tri.simplices for a in range(3)}
        shares.append(len(p.gaps) / len(edges))
        # every node reaches the goal on the certain roadmap (bridges stay certain)
        assert np.all(np.isfinite(p.dist[:, p.sketch.goal]))
    assert 0.2 < float(np.mean(shares)) < 0.3  # 0.25, less the bridges kept certain (8 draws of ~110 edges)


def test_each_prior_blocks_with_its_blocking_probability():
    for belief in ("gaussian", "mixture"):
        p = make_gap_field(layout="delaunay", nodes=12, belief=belief, seed=2, viewpoints=1)
        for g in p.gaps:
            blocked = sum(h.weight * stats.norm.cdf(p.W, h.mean, math.sqrt(h.var)) for h in g.hypotheses)
            assert blocked == pytest.approx(g.blocking, abs=1e-9)
        qs = [g.blocking for g in p.gaps]
        assert min(qs) >= 0.0 and max(qs) <= 1.0


def test_series_fields_declare_and_verify_their_cut_nodes():
    p = make_gap_field(layout="series", gaps=3, nodes=16)
    f = p.capability(Factors)
    assert check_series(f) is None
    # a viewpoint moved into the next room breaks it, and the check says so
    bad = f.poses

    def poses(i: int) -> set:
        return bad(i) | ({f.series[0][1]} if i == 0 else set())

    from dataclasses import replace

    assert "outside its region" in check_series(replace(f, poses=poses))
    assert check_series(make_gap_field(layout="parallel").capability(Factors)) is not None  # no series


# ------------------------------------------------------------------ gaps
def _one_gap_sketch(points):
    s = Sketch("delaunay", [(0.0, -20.0), (0.0, 20.0), (0.0, -1.0), (0.0, 1.0)],
               ["start", "goal", "mouth", "mouth"], [(0, 2), (3, 1), (0, 1)], [], 0, 1)
    for q in points:
        s.add(q, "viewpoint")
    s.gaps.append(GapSketch((2, 3), (0.0, 0.0), (0.0, 1.0), False, 2.0, 2.0, candidates=None))
    return s


def test_viewpoints_exclude_views_along_the_walls_and_far_ones():
    pts = [(0.0, -5.0), (0.0, -10.0), (0.0, -20.0), (6.0, -0.3), (3.5, 0.0), (0.0, 80.0)]
    p = GapFieldParams(layout="delaunay", nodes=4, viewpoints=10, look_range=60.0)
    gap = build_gaps(p, _one_gap_sketch(pts))[0]
    ok = set(gap.viewpoints)
    assert {2, 3, 4, 5, 6} <= ok  # the mouths and the views in line with the gap
    assert gap.excluded[7] == "occluded"  # nearly along the walls: the near wall hides the far corner
    assert gap.excluded[8] == "behind"  # beside the walls: the corners seen edge-on
    assert gap.excluded[9] == "far"  # beyond look_range
    # the look's noise grows with the distance (the quantization covariance of section V.A)
    noise = [float(gap.noise_at(v)[0]) for v in (2, 4, 5, 6)]
    assert noise == sorted(noise) and noise[-1] > 20 * noise[0]


def test_mixture_viewpoints_must_resolve_the_correspondences():
    p = make_gap_field(layout="series", gaps=1, nodes=12, belief="mixture", seed=4)
    g = p.gaps[0]
    assert [h.label for h in g.hypotheses] == ["L1-R1", "L1-R2", "L2-R1", "L2-R2"]
    assert sum(h.weight for h in g.hypotheses) == pytest.approx(1.0)
    ambiguous = {n for n, r in g.excluded.items() if r == "ambiguous"}
    assert g.viewpoints and ambiguous
    # the same views of a gaussian gap are allowed: the worst-case test of Figs. 9-10 excluded them
    gaussian = make_gap_field(layout="series", gaps=1, nodes=12, seed=4, viewpoints=100).gaps[0]
    assert ambiguous <= set(gaussian.viewpoints)


@pytest.mark.slow
def test_mixture_viewpoints_of_the_two_box_geometry_exclude_ambiguous_ones():
    p = make_gap_field(layout="two-box", belief="mixture")
    g = p.gaps[0]
    assert "ambiguous" in set(g.excluded.values()) and g.viewpoints


# ------------------------------------------------------------------ the model
def test_fig2_decides_which_actions_a_gap_offers():
    p = make_gap_field(layout="series", gaps=1, nodes=4)
    b = p.initial_belief
    wide = b.replace(0, GapBelief([(None, 1.0, 0.9, 0.01)]))
    narrow = GapBelief([(None, 1.0, 0.3, 0.01)])
    unsure = b.replace(0, GapBelief([(None, 1.0, 0.6, 0.01)]))
    x = p.initial_pose
    assert {a.name.split("@")[0] for a in p.actions(wide, x)} == {"cross"}
    assert {d.name for d in p.decisions(wide, x)} == {"detour", "pass@g0"}
    assert {a.name.split("@")[0] for a in p.actions(unsure, x)} == {"look"}
    assert [d.name for d in p.decisions(unsure, x)] == ["detour"]
    assert p.settle(narrow).done == "ruled out"  # case (c): never looked at again
    assert p.settle(GapBelief([(None, 1.0, 0.6, 0.01)], looks=p.params.looks)).done == "ruled out"


def test_a_one_look_plan_costs_what_a_plain_computation_says():
    """Known answer: one gap, one look, computed here by quadrature over the fused width."""
    p = make_gap_field(layout="series", gaps=1, nodes=4, looks=1, bins=3, seed=7)
    (label, _, mu, var), = p.initial_belief.gaps[0].hypotheses
    W, delta, x, goal = p.W, p.params.delta, p.initial_pose, p.sketch.goal
    g = p.gaps[0]
    near, far = g.mouths
    through = g.sketch.pass_length * p.tpm
    best = p.travel(x, goal)
    for v in g.viewpoints:
        R = float(g.noise_at(v)[0])
        s1 = math.sqrt(1 / (1 / var + 1 / R))
        spread = math.sqrt(var - s1 * s1)
        edges = [mu + spread * stats.norm.ppf(k / 3) for k in (1, 2)]
        for c in (W + s1 * stats.norm.ppf(delta), W - s1 * stats.norm.ppf(delta)):
            tail = stats.norm.cdf(c, mu, spread)
            if 1e-9 <= tail <= 1 - 1e-9:
                edges.append(c)
        ends = [-math.inf, *sorted(edges), math.inf]
        value = p.travel(x, v) + p.params.observation_time
        for lo, hi in zip(ends, ends[1:]):
            mass = stats.norm.cdf(hi, mu, spread) - stats.norm.cdf(lo, mu, spread)
            a, b = max(lo, mu - 12 * spread), min(hi, mu + 12 * spread)
            def density(m: float, spread: float = spread, s1: float = s1) -> float:
                return stats.norm.pdf(m, mu, spread) * stats.norm.sf(W, m, s1)

            opened = integrate.quad(density, a, b, epsabs=1e-14, epsrel=1e-12)[0] if a < b else 0.0
            q = opened / mass if mass > 0 else 0.0
            detour = p.travel(v, goal)
            cell = detour
            if q >= 1 - delta:
                cell = min(detour, p.travel(v, near) + through + q * p.travel(far, goal)
                           + (1 - q) * p.travel(near, goal))
            value += mass * cell
        best = min(best, value)
    plan = beliefplan.plan(p, horizon=p.default_horizon)
    assert plan.expected_cost == pytest.approx(best, rel=1e-9)


def test_a_crossing_and_a_pass_cost_the_same_to_the_bit():
    p = make_gap_field(layout="series", gaps=2, nodes=7, seed=3)
    b = p.initial_belief.replace(0, GapBelief([(None, 1.0, 0.8, 0.004)]))
    x = p.initial_pose
    cross = next(a for a in p.actions(b, x) if a.name == "cross@g0")
    pass_ = next(d for d in p.decisions(b, x) if d.name == "pass@g0")
    total = 0.0
    for o in p.outcomes(b, x, cross):
        total += o.probability * p.decision_cost(o.belief, o.pose, DETOUR)
    assert p.action_cost(b, x, cross) + total == p.decision_cost(b, x, pass_)


def test_a_looks_outcomes_split_each_hypothesis_over_the_whole_line():
    p = make_gap_field(layout="delaunay", nodes=20, gaps=4, belief="mixture", seed=5)
    b, x = p.initial_belief, p.initial_pose
    checked = 0
    for i in b.live:
        prior = b.gaps[i]
        for a in p.gap_actions(b, i):
            outs = p.outcomes(b, x, a)
            assert sum(o.probability for o in outs) == pytest.approx(1.0, abs=1e-12)
            if not a.name.startswith("look"):
                continue
            checked += 1
            for label, weight, _, _ in prior.hypotheses:
                mine = [o for o in outs if o.condition.hypothesis == label]
                assert sum(o.probability for o in mine) == pytest.approx(weight, abs=1e-12)
                ivs = sorted(iv for o in mine for iv in o.condition.intervals)
                assert ivs[0][0] == -math.inf and ivs[-1][1] == math.inf
                assert all(math.isclose(u[1], v[0], rel_tol=1e-12) for u, v in zip(ivs, ivs[1:]))
                for o in mine:
                    post = o.belief.gaps[i]
                    assert post.done or (post.looks == prior.looks + 1 and len(post.hypotheses) == 1)
    assert checked


def test_the_reading_of_a_measured_width_selects_its_branch():
    p = make_gap_field(layout="series", gaps=1, nodes=5, seed=7)
    plan = beliefplan.plan(p, horizon=p.default_horizon)
    if not plan.first_action.name.startswith("look"):
        pytest.skip("this field's plan does not look")
    ex = plan.executor(p)
    node = plan.root
    for z in (0.3, 0.6, 0.9):
        r = p.sensor.reading(node.belief, node.pose, node.action, z)
        hits = [b for b in node.branches if b.when.matches(r)]
        assert len(hits) == 1
    ex.observe(0.9)


def test_a_look_cut_for_another_plan_keeps_its_probabilities():
    p = make_gap_field(layout="series", gaps=1, nodes=5, seed=7)
    b, x = p.initial_belief, p.initial_pose
    look = next(a for a in p.actions(b, x) if a.name.startswith("look"))
    own = p.outcomes(b, x, look)
    key = beliefplan.Condition.interval("d").discrete
    cut = p.sensor.outcomes_cut(b, x, look, {key: (0.55, 0.61)})
    assert sum(o.probability for o in cut) == pytest.approx(1.0, abs=1e-12)
    assert len(cut) > len(own)
    for point in (0.55, 0.61):  # no cell straddles a cut point
        assert not any(lo < point < hi and not math.isclose(point, lo)
                       for o in cut for lo, hi in o.condition.intervals)
    plan = beliefplan.plan(p, horizon=p.default_horizon)
    assert beliefplan.evaluate(p, plan).expected_cost == pytest.approx(plan.expected_cost, rel=1e-12)


def test_simulation_agrees_with_the_plan_for_one_look():
    p = make_gap_field(layout="series", gaps=2, nodes=9, looks=1, seed=1)
    plan = beliefplan.plan(p, horizon=p.default_horizon)
    sim = beliefplan.simulate(p, plan, episodes=1500, seed=4)
    assert abs(sim.z_score) < 4


def test_the_plot_draws_the_field_and_the_plan(tmp_path):
    p = make_gap_field(layout="series", gaps=1, nodes=5, seed=7)
    plan = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
    out = tmp_path / "field.png"
    p.plot_plan(plan, str(out))
    assert out.stat().st_size > 10_000


@pytest.mark.slow
def test_the_plot_draws_a_delaunay_field_and_its_lazy_plan(tmp_path):
    p = make_gap_field(layout="delaunay", nodes=20, gaps=3)
    plan = beliefplan.plan(p, horizon=p.default_horizon, decompose=True)
    out = tmp_path / "field.png"
    p.plot_plan(plan, str(out))
    assert out.stat().st_size > 10_000


# ------------------------------------------------------------------ the paper as the one-gap case
def _shape(plan) -> str:
    from beliefplan.sweeps.patterns import pattern

    return pattern(plan).replace("pass@g0", "pass")


@pytest.mark.slow
def test_the_two_box_geometry_gives_the_two_box_plan_structure():
    # the paper's configuration of the two-box domain (beliefplan.sweeps.patterns' example: Fig. 12)
    two_box = beliefplan.make("two-box", max_hypotheses=2, outcome_bins=6, exact_gap=0, decision_cuts=0)
    field = make_gap_field(layout="two-box", belief="mixture", looks=1, robot_width=0.598)
    expected = _shape(beliefplan.plan(two_box, horizon=two_box.default_horizon))
    assert expected == "look -> {L1-R1, d<t1: detour; else: pass}"
    mono = beliefplan.plan(field, horizon=field.default_horizon)
    dec = beliefplan.plan(field, horizon=field.default_horizon, decompose=True)
    assert _shape(mono) == expected
    assert dec.expected_cost == pytest.approx(mono.expected_cost, rel=1e-12, abs=1e-12)


@pytest.mark.slow
def test_the_two_box_geometry_looks_once_then_passes_or_detours_by_combination_and_width():
    field = make_gap_field(layout="two-box", belief="mixture", looks=1, robot_width=0.598)
    mono = beliefplan.plan(field, horizon=field.default_horizon)
    dec = beliefplan.plan(field, horizon=field.default_horizon, decompose=True)
    assert _shape(mono) == "look -> {L1-R1, d<t1: detour; else: pass}"
    assert dec.expected_cost == pytest.approx(mono.expected_cost, rel=1e-12, abs=1e-12)


# ------------------------------------------------------------------ sweeps and rules
def test_a_sweep_and_its_rules_work_on_the_gap_field(tmp_path):
    from beliefplan.sweeps.rules import fit_rules, read_sweep
    from beliefplan.sweeps.run import sweep

    res = sweep("gap-field", ["layout=series", "gaps=1", "nodes=5", "seed=7", "looks=1",
                              "robot_width=0.45,0.6,0.75", "observation_time=0.5,3"],
                out=tmp_path / "sweep", workers=0)
    assert res.errors == 0 and res.total == 6
    rows, meta = read_sweep(tmp_path / "sweep")
    patterns = {r["pattern"] for r in rows}
    assert len(patterns) >= 2 and all(r["status"] == "ok" for r in rows)
    rules = fit_rules(rows, meta, max_depth=2)
    assert rules.tree and set(rules.parameters) == {"robot_width", "observation_time"}
