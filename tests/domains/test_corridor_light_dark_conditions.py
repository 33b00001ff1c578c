"""Corridor and light-dark outcomes as conditions: intervals, readings, executors, cuts."""

# Relaxed for now (issue 20 part 5): this test reaches domain attributes and optional fields of
# objects the API types broadly (a registry Problem, a plan's X | None); its asserts check them.
# mypy: disable-error-code="arg-type,union-attr"
from __future__ import annotations

import math

import numpy as np
import pytest

import beliefplan
from beliefplan import Condition, GaussianBelief, Reading
from beliefplan.errors import InvalidProblem
from beliefplan.plans.compress import post_order
from beliefplan.plans.plan import DecisionNode
from domains.corridor import Corridor
from domains.light_dark import LightDark


def _nodes(plan) -> list[DecisionNode]:
    return [n for n in post_order(plan.root) if isinstance(n, DecisionNode)]


def _situations(problem, horizon: int = 2):
    """(belief, pose, action) at the root for every action and at every node of a small plan."""
    b, x = problem.initial_belief, problem.initial_pose
    out = [(b, x, a) for a in problem.actions(b, x)]
    plan = beliefplan.plan(problem, horizon=horizon)
    out += [(n.belief, n.pose, n.action) for n in _nodes(plan)]
    return out


PROBLEMS = {
    "corridor": lambda: Corridor(),
    "corridor-bins2": lambda: Corridor(bins=2, gap_std=0.3),
    "light-dark": lambda: LightDark(),
    "light-dark-motion": lambda: LightDark(motion_noise=0.2, spacing=2.0),
    "light-dark-4x4": lambda: LightDark(n_outcomes=4, spacing=2.0),
}


def _tiles(intervals: list[tuple[float, float]]) -> bool:
    ivs = sorted(intervals)
    return (ivs[0][0] == -math.inf and ivs[-1][1] == math.inf
            and all(a[1] == b[0] for a, b in zip(ivs, ivs[1:])))


@pytest.fixture(scope="module", params=sorted(PROBLEMS))
def situation(request):
    problem = PROBLEMS[request.param]()
    return request.param, problem, _situations(problem)


def test_every_outcome_has_a_condition_with_variable_and_interval(situation) -> None:
    name, problem, cases = situation
    for b, x, a in cases:
        outs = problem.outcomes(b, x, a)
        for o in outs:
            c = o.condition
            assert isinstance(c, Condition), (name, a, o.label)
            assert c.variable == ("w" if name.startswith("corridor") else "x") and c.unit == "m"
            assert len(c.intervals) == 1 and c.cuts  # one finite end at least (bins >= 2)
            assert o.belief.mean.size  # the posterior is there
        if name.startswith("corridor"):
            # the posterior mean lies in the bin: the interval is on the posterior mean's scale
            for o in outs:
                assert o.condition.contains_value(float(o.belief.mean[0]))
        else:
            for o in outs:  # the estimate (target + posterior offset) lies in its cell
                est = np.asarray(a.target) + o.belief.mean
                assert o.condition.contains_value(float(est[0]))
                (y_cell,) = o.condition.also  # the rectangle's other side: y in its cell
                assert y_cell.variable == "y" and y_cell.unit == "m" and y_cell.contains_value(float(est[1]))


def test_the_intervals_of_one_actions_outcomes_tile_the_line(situation) -> None:
    name, problem, cases = situation
    for b, x, a in cases:
        outs = problem.outcomes(b, x, a)
        groups: dict[tuple, list[tuple[float, float]]] = {}
        for o in outs:
            groups.setdefault(o.condition.discrete, []).extend(o.condition.intervals)
        if name.startswith("corridor"):
            assert list(groups) == [Condition.interval("w").discrete]
        else:  # one group per y cell; the cells' names come from edges that tile y
            n = problem.n_outcomes
            assert len(groups) == n and all(len(v) == n for v in groups.values())
            bins = problem.position_sensor.predict(b, x, a)
            ys = [-math.inf, *bins.edges[1].tolist(), math.inf]
            assert all(lo < hi for lo, hi in zip(ys, ys[1:]))
        for ivs in groups.values():
            assert _tiles(ivs), (name, a, ivs)


def _inside(interval, rng) -> float:
    lo, hi = interval
    if not (math.isfinite(lo) or math.isfinite(hi)):
        lo, hi = -10.0, 10.0
    lo = lo if math.isfinite(lo) else hi - 1.0
    hi = hi if math.isfinite(hi) else lo + 1.0
    return float(rng.uniform(lo, hi))


def _reading_inside(problem, branch_condition: Condition, rng) -> Reading:
    """A reading inside the condition: its variable in its first interval, every ``also`` range too."""
    others = {c.variable: _inside(c.intervals[0], rng) for c in branch_condition.also}
    return Reading(value=_inside(branch_condition.intervals[0], rng), values=others)


@pytest.mark.parametrize("name", ["corridor", "light-dark"])
def test_the_executor_fed_a_reading_picks_the_branch_that_holds_its_value(name: str) -> None:
    problem = PROBLEMS[name]()
    plan = beliefplan.plan(problem, horizon=3)
    rng = np.random.default_rng(7)
    for p in (plan, plan.compress()):
        ex = p.executor()
        root = p.root
        for branch in root.branches:
            for iv in branch.when.intervals:
                cond = Condition(observation=branch.when.observation, variable=branch.when.variable,
                                 intervals=(iv,), unit=branch.when.unit, also=branch.when.also)
                for _ in range(5):
                    r = _reading_inside(problem, cond, rng)
                    assert ex.branch_for(r) is branch
        # readings drawn on the whole line fall in exactly one branch
        for v in rng.normal(float(root.branches[0].when.cuts[0]), 2.0, size=50):
            # one y inside each y cell of the branches (corridor: no y)
            ys = {_inside(b.when.also[0].intervals[0], rng) if b.when.also else None for b in root.branches}
            for y in ys:
                r = Reading(value=float(v), values={} if y is None else {"y": y})
                hits = [b for b in root.branches if b.when.matches(r)]
                assert len(hits) == 1 and ex.branch_for(r) is hits[0]
                assert hits[0].when.contains_value(float(v))


def test_light_dark_executor_reads_a_raw_position_through_the_problem() -> None:
    problem = LightDark()
    plan = beliefplan.plan(problem, horizon=2)
    ex = plan.executor(problem)
    root = plan.root
    rng = np.random.default_rng(3)
    target = np.asarray(root.action.target, float)
    prior = problem.position_sensor.prior_cov(root.belief, root.pose, root.action.target)
    for _ in range(30):
        z = target + rng.normal(0.0, 1.0, size=2)
        post, _ = GaussianBelief(np.zeros(2), prior).update(
            beliefplan.GaussianLikelihood(z - target, np.eye(2) * problem.noise_sd(target[0]) ** 2))
        est = target + post.mean
        b = ex.branch_for(z.tolist())
        assert b.when.contains_value(float(est[0]))
        bins = problem.position_sensor.predict(root.belief, root.pose, root.action)
        ys = [-math.inf, *bins.edges[1].tolist(), math.inf]
        j = int(beliefplan.measurement.bin_index(bins.edges[1], float(est[1])))
        assert b.when.range_of("y") == ((ys[j], ys[j + 1]),)
    with pytest.raises(InvalidProblem, match="needs the plan's belief"):
        problem.sensor.reading(None, root.pose, root.action, [1.0, 2.0])


@pytest.mark.parametrize("name", ["corridor", "light-dark"])
def test_step_reading_is_matched_by_the_outcome_of_its_label(name: str) -> None:
    problem = PROBLEMS[name]()
    rng = np.random.default_rng(5)
    b, x = problem.initial_belief, problem.initial_pose
    acts = problem.actions(b, x)
    for _ in range(100):
        a = acts[int(rng.integers(len(acts)))]
        world = problem.capability(beliefplan.Simulator).sample_world(rng)
        st = problem.capability(beliefplan.Simulator).step(world, b, x, a, rng)
        assert st.reading is not None and st.reading.value is not None
        hits = [o.label for o in problem.outcomes(b, x, a) if o.condition.matches(st.reading)]
        assert hits == [st.label]


@pytest.mark.parametrize("name, episodes", [
    pytest.param("corridor", 3000, id="corridor"),
    pytest.param("light-dark", 500, id="light-dark"),  # 2 ms an episode
    pytest.param("light-dark", 3000, marks=pytest.mark.slow, id="light-dark-3000"),
])
def test_simulating_the_compressed_plan_agrees_with_its_expected_cost(name: str, episodes: int) -> None:
    problem = beliefplan.make(name)
    plan = beliefplan.plan(problem, horizon=problem.default_horizon)
    small = plan.compress()
    res = beliefplan.simulate(problem, small, episodes=episodes, seed=2024)
    assert abs(res.mean_cost - plan.expected_cost) < 4 * res.stderr, res
    assert res.planned_cost == pytest.approx(plan.expected_cost, rel=1e-12)


def _own_cuts(outs) -> dict:
    cuts: dict = {}
    for o in outs:
        cuts.setdefault(o.condition.discrete, set()).update(o.condition.cuts)
    return {k: tuple(sorted(v)) for k, v in cuts.items()}


def test_outcomes_cut_at_the_own_edges_reproduces_the_outcomes(situation) -> None:
    name, problem, cases = situation
    for b, x, a in cases:
        outs = problem.outcomes(b, x, a)
        cut = problem.sensor.outcomes_cut(b, x, a, _own_cuts(outs))
        assert cut is not None
        mine = {o.label: o for o in outs}
        assert sorted(o.label for o in cut) == sorted(mine)
        for o in cut:
            q = mine[o.label]
            assert o.probability == pytest.approx(q.probability, abs=1e-12)
            np.testing.assert_allclose(o.belief.mean, q.belief.mean, rtol=0, atol=1e-12)
            np.testing.assert_allclose(o.belief.cov, q.belief.cov, rtol=0, atol=1e-12)
            assert o.pose == q.pose and o.condition.same_as(q.condition)
        assert problem.sensor.outcomes_cut(b, x, a, {}) is not None


def test_outcomes_cut_elsewhere_cuts_inside_the_outcomes_and_keeps_bayes(situation) -> None:
    name, problem, cases = situation
    rng = np.random.default_rng(19)
    for b, x, a in cases[:12]:
        outs = problem.outcomes(b, x, a)
        own = _own_cuts(outs)
        key = sorted(own)[int(rng.integers(len(own)))]
        lo, hi = own[key][0], own[key][-1]
        width = max(hi - lo, 0.1)
        extra = tuple(sorted(rng.uniform(lo - width, hi + width, size=3).tolist()))
        cut = problem.sensor.outcomes_cut(b, x, a, {key: extra, ("elsewhere", (), "q"): (0.0,)})
        assert cut is not None
        assert len(cut) == len(outs) + 3
        assert len({o.label for o in cut}) == len(cut)
        assert sum(o.probability for o in cut) == pytest.approx(1.0, abs=1e-12)
        for o in cut:
            holders = [q for q in outs if q.condition.covers(o.condition)]
            assert len(holders) == 1
            if o.condition.discrete == key:  # no cell straddles a cut
                assert not any(lo_ < c < hi_ for (lo_, hi_) in o.condition.intervals for c in extra)
        # Bayes: the cut outcomes' posteriors average back to each original outcome's
        for q in outs:
            parts = [o for o in cut if q.condition.covers(o.condition)]
            p = sum(o.probability for o in parts)
            assert p == pytest.approx(q.probability, abs=1e-12)
            mean = sum(o.probability * o.belief.mean for o in parts) / p
            # conditional means: the parts' posteriors average to the bin's (the Kalman mean is linear)
            np.testing.assert_allclose(mean, q.belief.mean, atol=1e-9)


def test_light_dark_outcomes_cut_is_none_without_axis_aligned_bins() -> None:
    problem = LightDark()
    b = GaussianBelief([0.0, 0.0], [[1.0, 0.3], [0.3, 0.5]])
    a = problem.actions(b, problem.start)[0]
    outs = problem.outcomes(b, problem.start, a)
    assert all(o.condition is None for o in outs)
    assert problem.sensor.outcomes_cut(b, problem.start, a, {}) is None
